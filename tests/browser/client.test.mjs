// End-to-end: the browser client against a running `ictrl serve` (ICTRL_URL), in Debian's chromium.
// One page goes through what a researcher does, in order: load, see a robot, see all five, find a motion by its
// text, start a rollout, change δ while it plays, record it. Screenshots of each step go to
// tests/artifacts/screenshots/.

import assert from 'node:assert/strict';
import fs from 'node:fs';
import path from 'node:path';
import { after, before, describe, test } from 'node:test';

import {
  ARTIFACTS, getJson, imageStats, launch, openClient, openPage, pickMotion, recordWebSockets, screenshot, serverUrl,
  settle, until,
} from './helpers.mjs';

describe('browser client', () => {
  let browser;
  let page;
  let errors;
  let ws;
  let robots;
  let motion;
  let robotDetail;
  let policy;

  const rolloutFrames = () => ws.received.filter((r) => /\/api\/rollouts\/[^/]+\/ws$/.test(r.url) && r.msg.type === 'frame');

  before(async () => {
    serverUrl(); // fails here, with the reason, when ICTRL_URL is unset
    robots = await getJson('/api/robots');
    motion = await pickMotion();
    browser = await launch();
    ({ page, errors } = await openPage(browser));
    ws = recordWebSockets(page);
  });

  after(async () => {
    await browser?.close();
  });

  test('the page loads with no console errors', { timeout: 120_000 }, async () => {
    await openClient(page);
    robotDetail = await getJson(`/api/robots/${await page.inputValue('#robot-select')}`);
    await settle(page);
    await screenshot(page, '01-page-loaded');
    assert.deepEqual(errors, [], 'console errors while loading');
    const options = await page.$$eval('#robot-select option', (os) => os.map((o) => o.value));
    assert.deepEqual(options, robots.map((r) => r.name), 'the robot picker lists every robot');
    assert.equal(await page.textContent('#server-status'), 'server connected');
    const listed = await page.locator('#motion-list li').count();
    assert.ok(listed > 0, 'the motion library lists clips');
  });

  test('a robot renders, and two poses give different images', { timeout: 60_000 }, async () => {
    const meshes = await page.evaluate(() => {
      let n = 0;
      window.ictrl.viewer.exe.robot.traverse((o) => { if (o.isMesh) n++; });
      return n;
    });
    assert.ok(meshes > 0, 'the robot has meshes');
    const canvas = page.locator('#viewer-canvas');
    const first = await screenshot(canvas, '02-robot-default-pose');

    await page.click('.pose-panel summary');
    const sliders = page.locator('#pose-sliders input[type=range]');
    assert.equal(await sliders.count(), robotDetail.joints.length, 'one slider per actuated joint');
    for (let i = 0; i < Math.min(robotDetail.joints.length, 10); i++) {
      await sliders.nth(i).focus();
      await page.keyboard.press('End'); // each joint to its upper limit
    }
    await settle(page);
    const second = await screenshot(canvas, '03-robot-posed');
    await page.screenshot({ path: path.join(ARTIFACTS, 'screenshots', '03-robot-posed-page.png') });

    const { stats, changed } = await imageStats(page, [first, second]);
    assert.ok(stats[0].width > 200 && stats[0].height > 200, `canvas is ${stats[0].width}×${stats[0].height}`);
    assert.ok(stats[0].foreground > 0.03, `the canvas is not blank (${(stats[0].foreground * 100).toFixed(1)} % foreground)`);
    assert.ok(stats[0].colours > 50, `the canvas shows shading (${stats[0].colours} colours)`);
    assert.ok(changed[0] > 0.003, `two poses give different images (${(changed[0] * 100).toFixed(2)} % of pixels changed)`);

    await page.click('#pose-reset');
    await page.click('.pose-panel summary');
  });

  test('all the robots load from their URDFs and meshes, and one can be picked', { timeout: 300_000 }, async () => {
    const waitRobot = (name) => page.waitForFunction((n) => document.querySelector('#viewer').dataset.robot === n
      && document.querySelector('#viewer-loading').hidden, name, { timeout: 90_000 });
    // the robot used from here on: the one with the fewest joints (the fastest to simulate)
    const pick = [...robots].sort((a, b) => a.dof - b.dof)[0].name;
    // the picker
    const other = robots.find((r) => r.name !== pick && r.name !== robotDetail.name)?.name ?? pick;
    await page.selectOption('#robot-select', other);
    await waitRobot(other);

    // the line-up of all of them
    await page.click('#opt-lineup');
    await page.waitForFunction((n) => document.querySelector('#viewer').dataset.lineup === String(n)
      && document.querySelector('#viewer-loading').hidden, robots.length, { timeout: 220_000 });
    await settle(page, 500);
    await screenshot(page, '04-robots-lineup');
    const labels = await page.$$eval('.viewer-label', (ls) => ls.map((l) => l.dataset.robot));
    assert.deepEqual(labels, robots.map((r) => r.name));
    const meshCounts = await page.evaluate(() => window.ictrl.viewer.lineup.instances.map((inst) => {
      let n = 0;
      inst.robot.traverse((o) => { if (o.isMesh) n++; });
      return [inst.detail.name, n];
    }));
    for (const [name, n] of meshCounts) assert.ok(n > 0, `${name} has meshes`);
    assert.deepEqual(errors, [], 'console errors while loading the robots');

    // clicking a robot picks it
    const label = await page.locator(`.viewer-label[data-robot="${pick}"]`).boundingBox();
    for (const dy of [20, 40, 60, 90, 130]) {
      await page.mouse.click(label.x + label.width / 2, label.y + label.height + dy);
      if (await page.evaluate(() => !document.querySelector('.viewer-label'))) break;
    }
    await waitRobot(pick);
    assert.equal(await page.inputValue('#robot-select'), pick);
    robotDetail = await getJson(`/api/robots/${pick}`);
  });

  test('pick a motion by searching its text', { timeout: 60_000 }, async () => {
    const text = motion.texts[0];
    await page.fill('#motion-search', text);
    await page.waitForFunction((id) => [...document.querySelectorAll('#motion-list li')].slice(0, 3)
      .some((li) => li.dataset.motion === id), motion.id, { timeout: 20_000 });
    const marks = await page.locator('#motion-list li mark').count();
    assert.ok(marks > 0, 'the searched words are highlighted');
    await page.click(`#motion-list li[data-motion="${motion.id}"]`);
    await page.waitForSelector('#motion-detail:not([hidden])');
    assert.match(await page.textContent('#motion-detail'), new RegExp(motion.id));
    assert.ok((await page.textContent('#motion-detail')).includes(text), 'the detail shows the description');
    // A shipped clip has no delete button, and no stray "false" where it would be.
    assert.ok(!/\bfalse\b/.test(await page.textContent('#motion-detail')), 'no "false" in the motion detail');
    await page.waitForFunction(() => /^human preview:/.test(document.querySelector('#preview-status')?.textContent ?? ''),
      null, { timeout: 30_000 });
    await settle(page, 400);
    await screenshot(page, '05-motion-searched');
    assert.equal(await page.isEnabled('#ro-start'), true, 'a rollout can be started');
  });

  test('start a rollout and see frames arrive', { timeout: 120_000 }, async (t) => {
    // a checkpoint of this robot (the training test leaves one on the same server) makes the residual non-zero;
    // without one the rollout plays the reference with policy "zero"
    const checkpoints = (await getJson('/api/checkpoints')).filter((c) => c.robot === robotDetail.name);
    policy = checkpoints.sort((a, b) => (b.env_steps ?? 0) - (a.env_steps ?? 0))[0]?.id ?? 'zero';
    t.diagnostic(`policy ${policy}, motion ${motion.id}, robot ${robotDetail.name}`);
    await page.selectOption('#play-speed', '0.5'); // slower than real time: room to move a slider while it plays
    await page.selectOption('#ro-policy', policy);
    const trained = checkpoints.find((c) => c.id === policy)?.delta;
    if (trained) {
      // the δ controls follow the checkpoint: it plays with the δ it was trained with unless the user changes it
      for (const g of ['legs', 'torso', 'arms']) {
        if (trained[`${g}_deg`] != null) assert.equal(await page.inputValue(`#delta-${g}`), String(trained[`${g}_deg`]), `δ ${g}`);
      }
      t.diagnostic(`δ from the checkpoint: ${JSON.stringify(trained)}`);
    }
    await page.click('#ro-start');
    await until(() => rolloutFrames().length >= 10, { timeoutMs: 90_000, what: '10 rollout frames' });
    const f = rolloutFrames().at(-1).msg;
    const n = robotDetail.joints.length;
    assert.equal(f.ref.q.length, n, 'ref.q has one angle per joint');
    assert.equal(f.exe.q.length, n, 'exe.q has one angle per joint');
    assert.equal(f.q_des_minus_q_ref.length, n, 'q_des_minus_q_ref has one entry per joint');
    assert.equal(f.exe.root_quat_wxyz.length, 4);
    assert.equal(f.exe.root_pos.length, 3);
    assert.ok(f.frame >= 1 && f.frame < f.frames, `frame ${f.frame} of ${f.frames}`);
    // The HUD shows the newest frame that arrived. A short episode (a robot that falls) may already have ended by
    // now, so the check is that the client catches up with what was streamed, not that more frames keep coming.
    const last = rolloutFrames().at(-1).msg.frame;
    await page.waitForFunction((k) => Number(document.querySelector('#hud').dataset.frame) >= k, last, { timeout: 20_000 });
    assert.match(await page.getAttribute('#hud', 'data-state'), /^(playing|ended|paused)$/);
    const received = Number(await page.getAttribute('#hud', 'data-frames-received'));
    assert.ok(received >= 10, `the client counted ${received} frames`);
    await settle(page, 200);
    await screenshot(page, '06-rollout-streaming');
  });

  test('moving a δ slider bounds the streamed residual q_des − q_ref', { timeout: 120_000 }, async (t) => {
    const legs = new Set(robotDetail.joints.flatMap((j, i) => (j.group === 'legs' ? [i] : [])));
    assert.ok(legs.size > 0, `${robotDetail.name} has leg joints`);
    const sentBefore = ws.sent.length;
    const target = 5; // degrees: well below the default 30°
    await page.focus('#delta-legs');
    await page.keyboard.press('Home'); // 0°
    for (let k = 0; k < target; k++) await page.keyboard.press('ArrowRight'); // 1° steps
    assert.equal(await page.inputValue('#delta-legs'), String(target));
    assert.equal(await page.textContent('#delta-legs-out'), `${target}°`);
    const sent = await until(() => ws.sent.slice(sentBefore).findLast((s) => s.msg.type === 'set_delta' && s.msg.legs_deg === target),
      { timeoutMs: 5_000, what: 'a set_delta message' });
    assert.equal(typeof sent.msg.torso_deg, 'number');
    assert.equal(typeof sent.msg.arms_deg, 'number');
    // Play the episode again from its start (it may have ended already: a reference-only robot falls within
    // seconds), so that frames under the new bound arrive whatever the timing.
    const seenBefore = ws.receivedCount;
    await page.click('#play-restart');
    const bounded = () => rolloutFrames().filter((r) => r.msg.delta?.legs_deg === target);
    await until(() => ws.receivedCount - seenBefore >= 10 && bounded().length >= 10,
      { timeoutMs: 60_000, what: `10 frames with δ legs = ${target}°` });
    await page.waitForFunction((v) => document.querySelector('#stream-delta').dataset.legs === String(v), target, { timeout: 20_000 });

    const bound = (deg) => (deg === null ? Infinity : deg * Math.PI / 180 + 1e-9);
    let maxLegs = 0;
    for (const { msg } of bounded()) {
      const d = msg.delta;
      assert.equal(msg.q_des_minus_q_ref.length, robotDetail.joints.length);
      msg.q_des_minus_q_ref.forEach((r, i) => {
        const group = robotDetail.joints[i].group;
        assert.ok(Math.abs(r) <= bound(d[`${group}_deg`]),
          `frame ${msg.frame}: |q_des − q_ref| of ${robotDetail.joints[i].name} is ${(Math.abs(r) * 180 / Math.PI).toFixed(3)}°, above δ ${group} = ${d[`${group}_deg`]}°`);
        if (legs.has(i)) maxLegs = Math.max(maxLegs, Math.abs(r));
      });
    }
    t.diagnostic(`${bounded().length} frames at δ legs ${target}°: largest leg residual ${(maxLegs * 180 / Math.PI).toFixed(3)}°`);
    if (policy !== 'zero') assert.ok(maxLegs > 0, 'the trained policy moves the legs off the reference, within the bound');
    await settle(page, 200);
    await screenshot(page, '07-delta-changed');
  });

  test('record the rollout as .rrd and download it', { timeout: 240_000 }, async () => {
    await page.selectOption('#play-speed', '2'); // the recorded episode plays to its end
    const [download] = await Promise.all([
      page.waitForEvent('download', { timeout: 230_000 }),
      page.click('#ro-rrd'),
    ]);
    const name = download.suggestedFilename();
    assert.match(name, /\.rrd$/);
    const file = path.join(ARTIFACTS, name);
    await download.saveAs(file);
    const bytes = fs.readFileSync(file);
    assert.ok(bytes.length > 100, `the recording has ${bytes.length} bytes`);
    assert.equal(bytes.subarray(0, 4).toString('latin1'), 'RRF2', 'a rerun .rrd file starts with RRF2');
    // the file is that of a rollout created with "record": true that played to its end, under the bound set above
    const id = name.match(/_([^_]+)\.rrd$/)[1];
    const rollout = await getJson(`/api/rollouts/${id}`);
    assert.equal(rollout.spec.record, true);
    assert.equal(rollout.spec.delta.legs_deg, 5);
    assert.equal(rollout.status.state, 'done');
    assert.equal(rollout.status.recording, false);
    await page.waitForFunction(() => /recording downloaded/.test(document.querySelector('#ro-status').textContent), null, { timeout: 10_000 });
    await settle(page, 200);
    await screenshot(page, '08-recording-downloaded');
  });

  test('no console errors in the whole session', () => {
    assert.deepEqual(errors, []);
  });
});
