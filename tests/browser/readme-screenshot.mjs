#!/usr/bin/env node
// The README's picture: the player with a trained checkpoint next to its reference ghost, mid-motion.
//
//   ICTRL_URL=http://127.0.0.1:8080 node tests/browser/readme-screenshot.mjs [CHECKPOINT] [MOTION] [FRAME]
//
// Drives a running `ictrl serve` (whose checkpoints folder holds CHECKPOINT, default bruce-walk) through Debian's
// chromium: picks the checkpoint's robot, searches MOTION (default cmu_07_01) by its text, plays it at half speed,
// pauses at FRAME (default 90) and writes docs/screenshots/player-CHECKPOINT.png. Not a test: it checks only
// that each step happened.

import fs from 'node:fs';
import path from 'node:path';

import { REPO, getJson, launch, openClient, openPage, recordWebSockets, settle, until } from './helpers.mjs';

const [checkpoint = 'bruce-walk', motionId = 'cmu_07_01', frameArg = '90'] = process.argv.slice(2);
const stopAt = Number(frameArg);
const out = path.join(REPO, 'docs', 'screenshots', `player-${checkpoint}.png`);

const ckpt = await getJson(`/api/checkpoints/${encodeURIComponent(checkpoint)}`);
const motion = await getJson(`/api/motions/${encodeURIComponent(motionId)}`);
const browser = await launch();
try {
  const { page, errors } = await openPage(browser);
  const ws = recordWebSockets(page);
  await openClient(page);
  await page.selectOption('#robot-select', ckpt.robot);
  await page.waitForFunction(() => document.querySelector('#viewer-loading').hidden, null, { timeout: 90_000 });
  await page.fill('#motion-search', motion.texts[0]);
  await page.click(`#motion-list li[data-motion="${motion.id}"]`, { timeout: 20_000 });
  await page.waitForFunction((id) => [...document.querySelectorAll('#ro-policy option')].some((o) => o.value === id),
    checkpoint, { timeout: 20_000 });
  await page.selectOption('#ro-policy', checkpoint);
  await page.selectOption('#play-speed', '0.5');
  await page.click('#ro-start');
  await until(() => ws.received.some((r) => r.msg.type === 'frame' && r.msg.frame >= stopAt),
    { timeoutMs: 120_000, what: `frame ${stopAt}` }).catch(async (e) => {
    const last = ws.received.filter((r) => r.msg.type === 'frame').at(-1)?.msg;
    await page.screenshot({ path: out.replace(/\.png$/, '-failed.png') });
    throw new Error(`${e.message}; last frame ${last?.frame ?? 'none'} (${ws.receivedCount} messages); see ${out.replace(/\.png$/, '-failed.png')}`);
  });
  await page.click('#play-toggle');
  await settle(page, 600);
  fs.mkdirSync(path.dirname(out), { recursive: true });
  await page.screenshot({ path: out });
  if (errors.length) console.error(`page errors:\n${errors.join('\n')}`);
  console.log(`wrote ${path.relative(REPO, out)} (${ckpt.robot}, ${motion.id}, paused after frame ${stopAt})`);
} finally {
  await browser.close();
}
