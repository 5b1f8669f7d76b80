// End-to-end: the training dashboard against a running `ictrl serve` (ICTRL_URL): start a short training job on
// one clip, see a point appear on its curves, see it listed, cancel it.

import assert from 'node:assert/strict';
import { after, before, describe, test } from 'node:test';

import { launch, openClient, openPage, pickMotion, screenshot, serverUrl, settle, until } from './helpers.mjs';

const CHARTS = ['#chart-return', '#chart-rewards', '#chart-rates', '#chart-sps', '#chart-losses'];

describe('training dashboard', () => {
  let browser;
  let page;
  let errors;
  let motion;
  let jobId;

  before(async () => {
    serverUrl();
    motion = await pickMotion();
    browser = await launch();
    ({ page, errors } = await openPage(browser));
  });

  after(async () => {
    // leave no job running on the server
    if (jobId) await fetch(`${serverUrl()}/api/jobs/${jobId}/cancel`, { method: 'POST' }).catch(() => {});
    await browser?.close();
  });

  test('start a short training job and see a curve point appear', { timeout: 420_000 }, async () => {
    await openClient(page);
    await page.fill('#motion-search', motion.texts[0]);
    await page.waitForSelector(`#motion-list li[data-motion="${motion.id}"]`, { timeout: 20_000 });
    await page.click(`#motion-list li[data-motion="${motion.id}"]`);

    await page.click('#tab-train');
    await page.check('input[name="job-kind"][value="train"]');
    await page.selectOption('#job-motions', 'selected');
    assert.match(await page.textContent('#job-motions-summary'), new RegExp(motion.id));
    await page.selectOption('#job-budget-unit', 'steps');
    await page.fill('#job-budget', '4096');
    await page.uncheck('#job-dr');
    await page.click('#job-start');

    await page.waitForFunction(() => /^Job \S+ started\.$/.test(document.querySelector('#job-form-status').textContent),
      null, { timeout: 30_000 });
    jobId = (await page.textContent('#job-form-status')).match(/^Job (\S+) started\.$/)[1];
    await page.waitForSelector(`#job-table tr[data-job="${jobId}"]`);
    assert.equal(await page.textContent('#job-title'), `Job ${jobId}`);

    const withPoints = await until(() => page.evaluate((ids) => ids.find((id) => Number(document.querySelector(id).dataset.points) > 0), CHARTS),
      { timeoutMs: 400_000, intervalMs: 1000, what: 'a point on a training curve' });
    assert.ok(withPoints, 'a chart has a point');
    await page.locator(withPoints).scrollIntoViewIfNeeded();
    await settle(page, 300);
    await screenshot(page, '09-training-curve');
  });

  test('cancel the job', { timeout: 60_000 }, async () => {
    const state = await page.textContent(`#job-table tr[data-job="${jobId}"] .state`);
    if (state === 'running' || state === 'queued') {
      await page.click('#job-cancel');
      await page.waitForFunction((id) => /cancelled|done/.test(document.querySelector(`#job-table tr[data-job="${id}"] .state`)?.textContent ?? ''),
        jobId, { timeout: 30_000 });
    }
    const final = await page.textContent(`#job-table tr[data-job="${jobId}"] .state`);
    assert.match(final, /cancelled|done/);
    await settle(page, 300);
    await screenshot(page, '10-training-cancelled');
    jobId = null;
  });

  test('no console errors', () => {
    assert.deepEqual(errors, []);
  });
});
