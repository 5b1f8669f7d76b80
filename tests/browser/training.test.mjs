// End-to-end: the training dashboard against a running `ictrl serve` (ICTRL_URL): start a short training job on
// one clip, see a point appear on its curves and the job finish with a checkpoint that is then listed; evaluate
// that checkpoint and see its report; start a long job and cancel it. The checkpoint stays on the server: the client test plays it (tests/browser/run.mjs
// runs this file first).

import assert from 'node:assert/strict';
import { after, before, describe, test } from 'node:test';

import { getJson, launch, openClient, openPage, pickMotion, screenshot, serverUrl, settle, until } from './helpers.mjs';

const CHARTS = ['#chart-return', '#chart-rewards', '#chart-rates', '#chart-sps', '#chart-losses'];
// Two PPO iterations of the server's default 32 environments × 64 steps: two points on each curve.
const SHORT_JOB_STEPS = 4096;

describe('training dashboard', () => {
  let browser;
  let page;
  let errors;
  let motion;
  let robot;
  const started = [];

  const jobState = (id) => page.textContent(`#job-table tr[data-job="${id}"] .state`);

  /** Fills the new-job form (train, the selected motion, no DR) and starts it; returns the job id. */
  async function startTraining(budget, unit) {
    await page.check('input[name="job-kind"][value="train"]');
    // the robot with the fewest joints: the quickest to train, and the one the client test plays
    await page.selectOption('#job-robot', robot);
    await page.selectOption('#job-motions', 'selected');
    assert.match(await page.textContent('#job-motions-summary'), new RegExp(motion.id));
    await page.selectOption('#job-budget-unit', unit);
    await page.fill('#job-budget', String(budget));
    await page.uncheck('#job-dr');
    // the method: the DeepMimic and AMP baselines have no δ and start every episode at a random frame; back to
    // I-CTRL
    assert.equal(await page.inputValue('#job-method'), 'ictrl');
    await page.selectOption('#job-method', 'deepmimic');
    assert.equal(await page.inputValue('#job-rsi'), '1');
    assert.ok(await page.isDisabled('#job-delta-legs'), 'δ does not apply to DeepMimic');
    await page.selectOption('#job-method', 'amp');
    assert.equal(await page.inputValue('#job-rsi'), '1');
    assert.ok(await page.isDisabled('#job-delta-legs'), 'δ does not apply to AMP');
    assert.ok(await page.isDisabled('#job-root-follow'), "AMP's task reward is the root-following term");
    await page.selectOption('#job-method', 'ictrl');
    assert.equal(await page.inputValue('#job-rsi'), '0');
    assert.ok(!(await page.isDisabled('#job-delta-legs')), 'δ applies to I-CTRL');
    assert.ok(!(await page.isDisabled('#job-root-follow')), 'the keep-up reward is an I-CTRL weight');
    // a δ of its own for the legs: the player must pick it up when it plays the checkpoint (client test)
    await page.fill('#job-delta-legs', '25');
    // training with reference noise: each episode draws σ from [0, 4°]
    await page.fill('#job-ref-noise', '4');
    // failed episodes redraw their motion (the scheduler's option, on by default; set on every start since the
    // form keeps it between jobs)
    await page.check('#job-aps-redraw');
    // the root-deviation rule's distance, sent whether or not the rule is on (the job's spec records it)
    await page.fill('#job-root-dev-factor', '2');
    // the root-following reward's weight (I-CTRL's keep-up term), sent as the run's reward weight
    await page.fill('#job-root-follow', '0.5');
    const before = await page.textContent('#job-form-status');
    await page.click('#job-start');
    await page.waitForFunction((b) => {
      const t = document.querySelector('#job-form-status').textContent;
      return t !== b && /^Job \S+ started\.$|^Could not/.test(t);
    }, before, { timeout: 30_000 });
    const status = await page.textContent('#job-form-status');
    const m = status.match(/^Job (\S+) started\.$/);
    assert.ok(m, status);
    started.push(m[1]);
    await page.waitForSelector(`#job-table tr[data-job="${m[1]}"]`);
    assert.equal(await page.textContent('#job-title'), `Job ${m[1]}`);
    const { spec } = await getJson(`/api/jobs/${m[1]}`);
    assert.equal(spec.ref_noise_deg, 4, JSON.stringify(spec));
    assert.equal(spec.root_deviation_factor, 2, JSON.stringify(spec));
    assert.equal(spec.reward_weights?.root_follow, 0.5, JSON.stringify(spec));
    return m[1];
  }

  before(async () => {
    serverUrl();
    motion = await pickMotion();
    robot = (await getJson('/api/robots')).sort((a, b) => a.dof - b.dof)[0].name;
    browser = await launch();
    ({ page, errors } = await openPage(browser));
  });

  after(async () => {
    // leave no job running on the server
    for (const id of started) await fetch(`${serverUrl()}/api/jobs/${id}/cancel`, { method: 'POST' }).catch(() => {});
    await browser?.close();
  });

  test('start a short training job, see a curve point appear and its checkpoint listed', { timeout: 600_000 }, async () => {
    await openClient(page);
    await page.fill('#motion-search', motion.texts[0]);
    await page.waitForSelector(`#motion-list li[data-motion="${motion.id}"]`, { timeout: 20_000 });
    await page.click(`#motion-list li[data-motion="${motion.id}"]`);
    await page.click('#tab-train');
    assert.ok(await page.isChecked('#job-aps-redraw'), 'failed episodes redraw their motion by default (the recipe)');
    const id = await startTraining(SHORT_JOB_STEPS, 'steps');

    const withPoints = await until(() => page.evaluate((ids) => ids.find((c) => Number(document.querySelector(c).dataset.points) > 0), CHARTS),
      { timeoutMs: 500_000, intervalMs: 1000, what: 'a point on a training curve' });
    // logged every iteration (the return and the rates only once episodes have ended)
    for (const c of ['#chart-rewards', '#chart-sps', '#chart-losses']) {
      await page.waitForFunction((sel) => Number(document.querySelector(sel).dataset.points) > 0, c, { timeout: 10_000 });
    }
    assert.match(await page.getAttribute('#chart-rewards', 'data-series'), /total/, 'the reward terms are plotted');
    assert.ok(await page.locator('#aps tbody tr').count() >= 1, 'the APS priorities are shown');
    await page.locator(withPoints).scrollIntoViewIfNeeded();
    await settle(page, 300);
    await screenshot(page, '09-training-curve');

    // the job runs to its budget and leaves a checkpoint, listed with its robot
    await page.waitForFunction((j) => /done|failed|cancelled/.test(document.querySelector(`#job-table tr[data-job="${j}"] .state`)?.textContent ?? ''),
      id, { timeout: 500_000, polling: 1000 });
    assert.equal(await jobState(id), 'done');
    const job = await getJson(`/api/jobs/${id}`);
    assert.ok(job.global_step >= SHORT_JOB_STEPS, `the job ran ${job.global_step} steps`);
    assert.ok(job.checkpoint, 'the job reports its checkpoint');
    const row = `#ckpt-table tr[data-checkpoint="${job.checkpoint}"]`;
    await page.waitForSelector(row, { timeout: 20_000 });
    assert.match(await page.textContent(row), new RegExp(robot));
    const listed = (await getJson('/api/checkpoints')).find((c) => c.id === job.checkpoint);
    assert.equal(listed?.robot, robot);
    assert.equal(listed?.observation, 'v2', 'a new run trains on the current observation');
    assert.equal(listed?.method, 'ictrl', 'the form trained I-CTRL');
    const detail = await getJson(`/api/checkpoints/${job.checkpoint}`);
    assert.equal(detail.config?.env?.ref_noise_max_deg, 4, 'the form\'s reference noise reached the run');
    assert.equal(detail.config?.aps?.redraw_on_failure, true, 'the form\'s redraw rule reached the run');
    assert.ok(await page.locator(`#job-checkpoint option[value="${job.checkpoint}"]`).count() === 1, 'it can be evaluated');
    await page.locator(row).scrollIntoViewIfNeeded();
    await settle(page, 300);
    await screenshot(page, '10-training-done');
  });

  test('evaluate the checkpoint and see its report', { timeout: 300_000 }, async () => {
    const checkpoint = (await getJson(`/api/jobs/${started[0]}`)).checkpoint;
    assert.ok(checkpoint, 'the training job left a checkpoint');
    await page.check('input[name="job-kind"][value="eval"]');
    await page.selectOption('#job-robot', robot);
    await page.selectOption('#job-checkpoint', checkpoint);
    await page.selectOption('#job-motions', 'selected');
    for (const x of await page.locator('input[name="job-noise"]').all()) {
      if ((await x.getAttribute('value')) === '0') await x.check(); else await x.uncheck();
    }
    await page.fill('#job-episodes', '1');
    const before = await page.textContent('#job-form-status');
    await page.click('#job-start');
    await page.waitForFunction((b) => {
      const t = document.querySelector('#job-form-status').textContent;
      return t !== b && /^Job \S+ started\.$|^Could not/.test(t);
    }, before, { timeout: 30_000 });
    const id = (await page.textContent('#job-form-status')).match(/^Job (\S+) started\.$/)?.[1];
    assert.ok(id, await page.textContent('#job-form-status'));
    started.push(id);
    await page.waitForFunction((j) => /done|failed|cancelled/.test(document.querySelector(`#job-table tr[data-job="${j}"] .state`)?.textContent ?? ''),
      id, { timeout: 280_000, polling: 1000 });
    assert.equal(await jobState(id), 'done');

    const job = await getJson(`/api/jobs/${id}`);
    assert.equal(job.kind, 'eval');
    assert.equal(job.report.levels.length, 1);
    assert.equal(job.report.levels[0].noise_deg, 0);
    // the job view shows the report's means; the checkpoint list shows the new evaluation
    await page.waitForSelector('#job-latest .job-report table', { timeout: 20_000 });
    assert.match(await page.textContent('#job-latest'), /living_rate/);
    const row = `#ckpt-table tr[data-checkpoint="${checkpoint}"]`;
    await page.waitForFunction((r) => /living/.test(document.querySelector(r)?.textContent ?? ''), row, { timeout: 20_000 });
    assert.equal(typeof (await getJson('/api/checkpoints')).find((c) => c.id === checkpoint)?.eval?.living_rate, 'number');
    await page.click(`${row} button:has-text("report")`);
    await page.waitForFunction((c) => {
      const box = document.querySelector('#ckpt-report');
      return !box.hidden && box.textContent.includes(`Checkpoint ${c}`) && !/loading…/.test(box.textContent);
    }, checkpoint, { timeout: 20_000 });
    assert.match(await page.textContent('#ckpt-report'), /living_rate/);
    await settle(page, 300);
    await screenshot(page, '11-checkpoint-evaluated');
  });

  test('cancel a running job', { timeout: 180_000 }, async () => {
    const id = await startTraining(60, 'minutes');
    await page.waitForFunction((j) => document.querySelector(`#job-table tr[data-job="${j}"] .state`)?.textContent === 'running',
      id, { timeout: 60_000 });
    await page.waitForSelector('#job-cancel:not([disabled])', { timeout: 10_000 });
    await page.click('#job-cancel');
    await page.waitForFunction((j) => /cancelled|done|failed/.test(document.querySelector(`#job-table tr[data-job="${j}"] .state`)?.textContent ?? ''),
      id, { timeout: 120_000 });
    assert.equal(await jobState(id), 'cancelled');
    assert.equal((await getJson(`/api/jobs/${id}`)).state, 'cancelled');
    await page.waitForSelector('#job-cancel[disabled]', { timeout: 10_000 });
    await settle(page, 300);
    await screenshot(page, '12-training-cancelled');
  });

  test('no console errors', () => {
    assert.deepEqual(errors, []);
  });
});
