// End-to-end: when the server stops answering, the page says so plainly, and recovers when it answers again.
// The outage is simulated by failing the page's /api requests in the browser (the server keeps running).

import assert from 'node:assert/strict';
import { after, before, describe, test } from 'node:test';

import { launch, openClient, openPage, screenshot, serverUrl, settle } from './helpers.mjs';

describe('server unreachable', () => {
  let browser;
  let context;
  let page;
  let errors;

  before(async () => {
    serverUrl();
    browser = await launch();
    // the refused requests are the point of this test; anything else is still an error
    ({ context, page, errors } = await openPage(browser, { ignore: [/ERR_CONNECTION_REFUSED|net::ERR_FAILED|failed: net::/] }));
  });

  after(async () => {
    await browser?.close();
  });

  test('a banner says the server cannot be reached, and goes when it answers again', { timeout: 90_000 }, async () => {
    await openClient(page);
    await context.route('**/api/**', (route) => route.abort('connectionrefused'));
    await page.fill('#motion-search', 'walk'); // any request
    await page.waitForSelector('#banner:not([hidden])', { timeout: 10_000 });
    assert.match(await page.textContent('#banner'), /Cannot reach the ictrl server/);
    assert.equal(await page.textContent('#server-status'), 'server unreachable');
    await settle(page, 200);
    await screenshot(page, '11-server-unreachable');

    await context.unroute('**/api/**');
    await page.waitForSelector('#banner', { state: 'hidden', timeout: 20_000 });
    assert.equal(await page.textContent('#server-status'), 'server connected');
    assert.deepEqual(errors, []);
  });
});
