// End-to-end: the shipped baseline policies (DeepMimic and AMP on BRUCE walking) play in the browser. They
// output their PD targets themselves, so the player disables the δ controls for them and says why; a rollout of
// each streams frames that carry the method's own reward terms. This test starts its own `ictrl serve` on a
// scratch copy of the two shipped checkpoints.

import assert from 'node:assert/strict';
import fs from 'node:fs';
import os from 'node:os';
import path from 'node:path';
import { after, before, describe, test } from 'node:test';

import { ARTIFACTS, REPO, launch, openClient, openPage, recordWebSockets, screenshot, settle, startServer, until } from './helpers.mjs';

const BASELINES = [
  { id: 'bruce-walk-deepmimic', name: 'DeepMimic', term: 'dm_pose' },
  { id: 'bruce-walk-amp', name: 'AMP', term: 'root_follow' },
];
const MOTION = 'cmu_07_01';

describe('baseline policies', () => {
  let browser;
  let page;
  let errors;
  let ws;
  let server;
  let scratch;

  before(async () => {
    scratch = fs.mkdtempSync(path.join(os.tmpdir(), 'ictrl-baselines-'));
    for (const b of BASELINES) {
      fs.cpSync(path.join(REPO, 'checkpoints', b.id), path.join(scratch, 'checkpoints', b.id), { recursive: true });
    }
    fs.mkdirSync(path.join(scratch, 'recordings'));
    fs.mkdirSync(ARTIFACTS, { recursive: true });
    server = await startServer({
      checkpoints: path.join(scratch, 'checkpoints'), recordings: path.join(scratch, 'recordings'),
      log: path.join(ARTIFACTS, 'baselines.log'),
    });
    browser = await launch();
    ({ page, errors } = await openPage(browser));
    ws = recordWebSockets(page);
    await openClient(page, '', server.url);
  });

  after(async () => {
    await browser?.close();
    await server?.stop();
    if (scratch) fs.rmSync(scratch, { recursive: true, force: true });
  });

  for (const b of BASELINES) {
    test(`the ${b.name} policy plays with δ disabled`, { timeout: 120_000 }, async () => {
      await page.selectOption('#robot-select', 'bruce');
      await page.fill('#motion-search', MOTION);
      await page.click(`#motion-list li[data-motion="${MOTION}"]`);
      await page.waitForSelector('#motion-detail:not([hidden])');
      await page.selectOption('#ro-policy', b.id);
      for (const g of ['legs', 'torso', 'arms']) {
        assert.ok(await page.isDisabled(`#delta-${g}`), `δ ${g} does not apply to ${b.name}`);
      }
      assert.ok(await page.isDisabled('#delta-unbounded'));
      assert.match(await page.getAttribute('#delta-legs', 'title'), new RegExp(`${b.name} policy outputs its PD targets`));
      const before = ws.received.length;
      await page.click('#ro-start');
      const frames = () => ws.received.slice(before).filter((r) => /\/api\/rollouts\/[^/]+\/ws$/.test(r.url) && r.msg.type === 'frame');
      await until(() => frames().length >= 10, { timeoutMs: 90_000, what: `10 frames of the ${b.name} rollout` });
      const f = frames().at(-1).msg;
      assert.ok(f.reward_terms[b.term] > 0, `the frame carries ${b.term}: ${JSON.stringify(f.reward_terms)}`);
      assert.equal(f.reward_terms.joint, 0, 'I-CTRL\'s terms are not measured');
      await settle(page, 300);
      await screenshot(page, `30-${b.id}`);
      assert.deepEqual(errors, [], 'console errors');
    });
  }
});
