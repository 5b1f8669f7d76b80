// End-to-end: bringing your own motion in the browser, against a running `ictrl serve` (ICTRL_URL). A BVH file
// (a shipped clip with Mixamo's joint names, as a Blender export names them) is dropped on the library: the
// upload, what was detected and the retargeting quality on every robot are shown, the clip is selected and plays;
// a broken file shows the parser's message with its line and changes nothing; the clip is deleted again.

import assert from 'node:assert/strict';
import fs from 'node:fs';
import path from 'node:path';
import { after, before, describe, test } from 'node:test';

import { REPO, getJson, launch, openClient, openPage, screenshot, serverUrl, settle, until } from './helpers.mjs';

/** The shipped walk with Mixamo joint names (`mixamorig:` prefix, three spine joints). */
function mixamoWalk() {
  const data = process.env.ICTRL_DATA || path.join(REPO, '..', 'shared');
  const text = fs.readFileSync(path.join(data, 'motions', 'cmu', '07_01.bvh'), 'utf8');
  const spine = { LowerBack: 'Spine', Spine: 'Spine1', Spine1: 'Spine2' };
  return text.replace(/^(\s*)(ROOT|JOINT) (\S+)\s*$/gm, (_, indent, kind, name) => `${indent}${kind} mixamorig:${spine[name] ?? name}`);
}

/** Drops a file with `text` on the library's drop zone, as a drag from the desktop does. */
async function dropFile(page, name, text) {
  await page.evaluate(([n, t]) => {
    const dt = new DataTransfer();
    dt.items.add(new File([t], n, { type: 'application/octet-stream' }));
    const zone = document.querySelector('#motion-drop');
    for (const type of ['dragover', 'drop']) zone.dispatchEvent(new DragEvent(type, { dataTransfer: dt, bubbles: true, cancelable: true }));
  }, [name, text]);
}

describe('bring your own motion', () => {
  let browser;
  let page;
  let errors;
  let robots;
  const text = mixamoWalk();
  const id = 'user_dropped_walk';

  before(async () => {
    serverUrl();
    robots = await getJson('/api/robots');
    browser = await launch();
    // The broken file's 422 is provoked on purpose.
    ({ page, errors } = await openPage(browser, { ignore: [/api\/motions\?file_name=broken\.bvh/] }));
    await openClient(page);
    await until(async () => (await page.locator('#motion-list li').count()) > 0, { what: 'the motion list' });
  });

  after(async () => {
    await browser?.close();
  });

  test('drop a BVH: progress, what was detected, the quality on every robot', { timeout: 180_000 }, async () => {
    const before = await page.locator('#motion-list li').count();
    await dropFile(page, 'Dropped Walk.bvh', text);
    await page.waitForSelector('#motion-upload:not([hidden])');
    await page.waitForFunction((n) => document.querySelectorAll('#motion-quality tbody tr').length === n, robots.length, { timeout: 150_000 });
    await page.waitForFunction(() => /Retargeted onto/.test(document.querySelector('#motion-upload-progress')?.textContent ?? ''));
    const upload = await page.textContent('#motion-upload');
    assert.match(upload, new RegExp(`Added ${id}`), upload);
    assert.match(upload, /Read as mixamo joint names, up \+Y, unit cmu/, upload);
    assert.match(upload, /frame 0 dropped/, upload);
    const rows = await page.$$eval('#motion-quality tbody tr', (trs) => trs.map((tr) => [tr.dataset.robot, ...[...tr.cells].map((c) => c.textContent)]));
    assert.deepEqual(rows.map((r) => r[0]), robots.map((r) => r.name), 'one row per robot');
    for (const [robot, , limb, limits] of rows) {
      assert.match(limb, /^\d+\.\d° \/ \d+°$/, `${robot}: limb error shown (${limb})`);
      assert.equal(limits, '0', `${robot}: no joint-limit violations`);
    }
    assert.equal(await page.locator('#motion-list li').count(), before + 1, 'the library lists the new clip');
    const li = page.locator(`#motion-list li[data-motion="${id}"]`);
    assert.equal(await li.getAttribute('aria-selected'), 'true', 'the new clip is selected');
    assert.match(await li.textContent(), /yours/);
    await settle(page, 200);
    await screenshot(page, '20-user-motion-added');
  });

  test('the dropped clip plays', { timeout: 120_000 }, async () => {
    await page.selectOption('#ro-policy', 'zero');
    await page.waitForSelector('#ro-start:not([disabled])');
    await page.click('#ro-start');
    await page.waitForFunction(() => Number(document.querySelector('#hud')?.dataset.framesReceived ?? 0) >= 10, null, { timeout: 90_000 });
    const rollouts = await getJson('/api/rollouts');
    assert.ok(rollouts.some((r) => (r.spec?.motion ?? r.motion) === id), `a rollout of ${id}: ${JSON.stringify(rollouts).slice(0, 300)}`);
    await settle(page, 200);
    await screenshot(page, '21-user-motion-playing');
  });

  test('a broken file shows the parser message with its line and changes nothing', { timeout: 60_000 }, async () => {
    const before = await page.locator('#motion-list li').count();
    const cut = text.split('\n').slice(0, 30).join('\n');
    await dropFile(page, 'broken.bvh', cut);
    await page.waitForSelector('#motion-upload.error');
    const message = await page.textContent('#motion-upload-error');
    assert.match(message, /^broken\.bvh: BVH line 31: /, message);
    assert.equal(await page.locator('#motion-list li').count(), before, 'nothing was added');
    await screenshot(page, '22-user-motion-refused');
  });

  test('the clip can be deleted again', { timeout: 60_000 }, async () => {
    await page.click(`#motion-list li[data-motion="${id}"]`);
    page.once('dialog', (d) => d.accept());
    await page.click('#motion-delete');
    await page.waitForFunction((m) => !document.querySelector(`#motion-list li[data-motion="${m}"]`), id);
    const mine = await getJson('/api/motions?user=true');
    assert.deepEqual(mine, []);
  });

  test('no console errors in the whole session', () => {
    assert.deepEqual(errors, []);
  });
});
