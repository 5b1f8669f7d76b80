// End-to-end: when the server goes away, the page says so plainly, and picks up where it was when the server
// answers again. A real outage: this test starts its own `ictrl serve` (the binary the runner uses, see
// helpers.ictrlBin), kills it under the loaded page and starts it again on the same address.

import assert from 'node:assert/strict';
import fs from 'node:fs';
import os from 'node:os';
import path from 'node:path';
import { after, before, describe, test } from 'node:test';

import { ARTIFACTS, launch, openClient, openPage, screenshot, settle, startServer } from './helpers.mjs';

// what a browser reports for requests to a server that is not there (refused, or cut by the kill)
const NETWORK_FAILURE = /net::ERR_(CONNECTION_REFUSED|CONNECTION_RESET|CONNECTION_CLOSED|EMPTY_RESPONSE|FAILED)/;

describe('server unreachable', () => {
  let browser;
  let page;
  let errors;
  let server;
  let scratch;

  const serve = (addr) => startServer({
    addr, checkpoints: path.join(scratch, 'checkpoints'), recordings: path.join(scratch, 'recordings'),
    log: path.join(ARTIFACTS, 'server-down.log'),
  });

  before(async () => {
    scratch = fs.mkdtempSync(path.join(os.tmpdir(), 'ictrl-server-down-'));
    fs.mkdirSync(path.join(scratch, 'checkpoints'));
    fs.mkdirSync(path.join(scratch, 'recordings'));
    fs.mkdirSync(ARTIFACTS, { recursive: true });
    server = await serve('127.0.0.1:0');
    browser = await launch();
    ({ page, errors } = await openPage(browser));
  });

  after(async () => {
    await browser?.close();
    await server?.stop();
    if (scratch) fs.rmSync(scratch, { recursive: true, force: true });
  });

  test('a banner says the server cannot be reached, and goes when it answers again', { timeout: 120_000 }, async () => {
    await openClient(page, '', server.url);
    assert.equal(await page.textContent('#server-status'), 'server connected');
    assert.equal(await page.isHidden('#banner'), true);
    assert.deepEqual(errors, [], 'console errors before the outage');

    const { addr } = server;
    await server.stop('SIGKILL');
    await page.fill('#motion-search', 'walk'); // any request
    await page.waitForSelector('#banner:not([hidden])', { timeout: 10_000 });
    assert.match(await page.textContent('#banner'), /Cannot reach the ictrl server/);
    assert.equal(await page.textContent('#server-status'), 'server unreachable');
    await settle(page, 200);
    await screenshot(page, '13-server-unreachable');

    server = await serve(addr); // same address: the page's origin
    await page.waitForSelector('#banner', { state: 'hidden', timeout: 30_000 });
    assert.equal(await page.textContent('#server-status'), 'server connected');
    // it catches up on what failed: the search that was typed during the outage
    await page.waitForFunction(() => /matching “walk”/.test(document.querySelector('#motion-count').textContent), null, { timeout: 20_000 });
    assert.ok(await page.locator('#motion-list li').count() > 0, 'the library lists the search results');
    await settle(page, 200);
    await screenshot(page, '14-server-back');

    const unexpected = errors.filter((e) => !NETWORK_FAILURE.test(e));
    assert.deepEqual(unexpected, [], 'errors other than failed connections during the outage');
  });
});
