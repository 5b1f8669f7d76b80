// Shared pieces of the browser tests: the server URL, Debian's chromium through playwright-core, console-error
// collection, screenshots, image statistics (decoded by the browser itself, so no image library is needed) and
// a log of the WebSocket traffic.

import { spawn } from 'node:child_process';
import fs from 'node:fs';
import os from 'node:os';
import path from 'node:path';
import readline from 'node:readline';
import { createRequire } from 'node:module';
import { fileURLToPath } from 'node:url';

const HERE = path.dirname(fileURLToPath(import.meta.url));
export const REPO = path.resolve(HERE, '..', '..');
export const ARTIFACTS = path.join(REPO, 'tests', 'artifacts');
export const SCREENSHOTS = path.join(ARTIFACTS, 'screenshots');

// playwright-core is a devDependency of web/ (web/package-lock.json); resolve it from there.
const requireFromWeb = createRequire(path.join(REPO, 'web', 'package.json'));

export const CHROMIUM = process.env.CHROMIUM_PATH || '/usr/bin/chromium';
export const CHROMIUM_ARGS = [
  '--headless', '--no-sandbox', '--use-angle=swiftshader', '--enable-unsafe-swiftshader',
  '--disable-background-networking', '--disable-component-update', '--no-first-run',
];

/** The ictrl server under test, from ICTRL_URL (no trailing slash). */
export function serverUrl() {
  const url = process.env.ICTRL_URL;
  if (!url) {
    throw new Error('ICTRL_URL is not set. The browser tests drive a running `ictrl serve`: start it and run '
      + 'e.g. `ICTRL_URL=http://127.0.0.1:8080 node --test tests/browser/`.');
  }
  return url.replace(/\/+$/, '');
}

/**
 * The ictrl binary under test: $ICTRL_BIN, else target/debug/ictrl under $CARGO_TARGET_DIR when that is set, else
 * <repo>/target/debug/ictrl (what `cargo build -p ictrl-server` makes). Throws, saying how to get one, if missing.
 */
export function ictrlBin() {
  let bin;
  if (process.env.ICTRL_BIN) bin = path.resolve(process.env.ICTRL_BIN);
  else {
    const target = process.env.CARGO_TARGET_DIR ? path.resolve(REPO, process.env.CARGO_TARGET_DIR) : path.join(REPO, 'target');
    bin = path.join(target, 'debug', 'ictrl');
  }
  if (!fs.existsSync(bin)) {
    throw new Error(`no ictrl binary at ${bin}: build it with \`cargo build -p ictrl-server\` (same CARGO_TARGET_DIR) or set ICTRL_BIN`);
  }
  return bin;
}

/**
 * Starts `ictrl serve --addr ADDR [--checkpoints DIR] [--recordings DIR] --web <repo>/web` (cwd the repository, so
 * the data is found as ../shared) and resolves once it prints `ictrl listening on http://ADDR`, to
 * `{url, addr, child, stop()}`. Its stderr (and stdout) go to `log` (a path, appended) when given.
 * `stop()` sends Ctrl-C (the graceful shutdown; `stop('SIGKILL')` for a crash) and kills it if it is still there
 * after 5 s.
 */
export function startServer({ bin = ictrlBin(), addr = '127.0.0.1:0', checkpoints, recordings, userMotions, log, timeoutMs = 120_000 } = {}) {
  const argv = ['serve', '--addr', addr, '--web', path.join(REPO, 'web')];
  if (checkpoints) argv.push('--checkpoints', checkpoints);
  if (recordings) argv.push('--recordings', recordings);
  // Never the developer's own motions folder: a fresh one per server unless given.
  argv.push('--user-motions', userMotions ?? fs.mkdtempSync(path.join(os.tmpdir(), 'ictrl-user-motions-')));
  const out = log ? fs.createWriteStream(log, { flags: 'a' }) : null;
  out?.write(`$ ${bin} ${argv.join(' ')}\n`);
  const child = spawn(bin, argv, { cwd: REPO, stdio: ['ignore', 'pipe', 'pipe'], env: { RUST_LOG: 'info', ...process.env } });
  if (out) child.stderr.pipe(out, { end: false });
  else child.stderr.resume();
  const exited = new Promise((resolve) => child.once('exit', resolve));
  const stop = async (signal = 'SIGINT') => {
    if (child.exitCode === null && child.signalCode === null) {
      child.kill(signal);
      const timer = setTimeout(() => child.kill('SIGKILL'), 5000);
      await exited;
      clearTimeout(timer);
    }
  };
  return new Promise((resolve, reject) => {
    const where = log ? ` (see ${path.relative(REPO, log)})` : '';
    const timer = setTimeout(() => { stop(); reject(new Error(`ictrl serve printed no "ictrl listening on" line in ${timeoutMs / 1000} s${where}`)); }, timeoutMs);
    // keep reading stdout to the end, so that the server never blocks on a full pipe
    readline.createInterface({ input: child.stdout }).on('line', (line) => {
      out?.write(`${line}\n`);
      const m = line.match(/^ictrl listening on (http:\/\/(\S+))/);
      if (m) { clearTimeout(timer); resolve({ url: m[1], addr: m[2], child, stop }); }
    });
    child.once('error', (e) => { clearTimeout(timer); reject(e); });
    child.once('exit', (code, signal) => {
      clearTimeout(timer);
      reject(new Error(`ictrl serve exited (${signal ?? `code ${code}`}) before listening${where}`));
    });
  });
}

export async function launch() {
  let playwright;
  try {
    playwright = requireFromWeb('playwright-core');
  } catch {
    throw new Error('playwright-core is not installed: run `npm ci` in web/ (it downloads no browser).');
  }
  if (!fs.existsSync(CHROMIUM)) {
    throw new Error(`no chromium at ${CHROMIUM}: install Debian's (\`apt-get install -y chromium\`) or set CHROMIUM_PATH`);
  }
  return playwright.chromium.launch({ executablePath: CHROMIUM, args: CHROMIUM_ARGS });
}

/**
 * A page with its console errors and uncaught exceptions collected in `errors` (each a string).
 * `ignore` is a list of regexps for errors a test provokes on purpose.
 */
export async function openPage(browser, { ignore = [], viewport = { width: 1440, height: 900 } } = {}) {
  const context = await browser.newContext({ viewport, acceptDownloads: true, deviceScaleFactor: 1 });
  const page = await context.newPage();
  const errors = [];
  page.on('console', (msg) => {
    if (msg.type() !== 'error') return;
    const text = `${msg.text()} ${msg.location()?.url ?? ''}`.trim();
    if (!ignore.some((re) => re.test(text))) errors.push(`console.error: ${text}`);
  });
  page.on('pageerror', (err) => errors.push(`uncaught: ${err.message}`));
  page.on('requestfailed', (req) => {
    const text = `${req.method()} ${req.url()} failed: ${req.failure()?.errorText}`;
    if (!ignore.some((re) => re.test(text))) errors.push(text);
  });
  page.on('response', (res) => {
    const text = `${res.request().method()} ${res.url()} → ${res.status()}`;
    if (res.status() >= 400 && !ignore.some((re) => re.test(text))) errors.push(text);
  });
  return { context, page, errors };
}

/** Loads the client and waits until the robot list, the library and the first robot's meshes are in. */
export async function openClient(page, hash = '', base = serverUrl()) {
  await page.goto(`${base}/${hash}`);
  await page.waitForSelector('body[data-ready="true"]', { timeout: 90_000 });
  await page.waitForSelector('#viewer[data-ready="true"]', { timeout: 90_000 });
  await page.waitForFunction(() => document.querySelector('#viewer-loading').hidden, null, { timeout: 90_000 });
}

/** Saves a screenshot as tests/artifacts/screenshots/NAME.png (of `target`: the page or a locator). */
export async function screenshot(target, name) {
  fs.mkdirSync(SCREENSHOTS, { recursive: true });
  const file = path.join(SCREENSHOTS, `${name}.png`);
  return target.screenshot({ path: file });
}

/** Waits for the viewer to have drawn what it was asked to (two animation frames). */
export async function settle(page, ms = 300) {
  await page.evaluate(() => new Promise((r) => requestAnimationFrame(() => requestAnimationFrame(r))));
  await page.waitForTimeout(ms);
}

/**
 * Statistics of PNG screenshots, decoded in the page: for each image the fraction of pixels that differ from its
 * most common colour (`foreground`) and the number of distinct colours; for consecutive images the fraction of
 * pixels that changed (`changed`, per channel difference above 24).
 */
export async function imageStats(page, buffers) {
  return page.evaluate(async (pngs) => {
    const decode = async (b64) => {
      const img = new Image();
      img.src = `data:image/png;base64,${b64}`;
      await img.decode();
      const c = document.createElement('canvas');
      c.width = img.width;
      c.height = img.height;
      const g = c.getContext('2d');
      g.drawImage(img, 0, 0);
      return g.getImageData(0, 0, c.width, c.height);
    };
    const images = await Promise.all(pngs.map(decode));
    const stats = images.map((im) => {
      const counts = new Map();
      const d = im.data;
      for (let i = 0; i < d.length; i += 4) {
        const key = (d[i] >> 3) << 10 | (d[i + 1] >> 3) << 5 | (d[i + 2] >> 3);
        counts.set(key, (counts.get(key) ?? 0) + 1);
      }
      const top = Math.max(...counts.values());
      const n = d.length / 4;
      return { width: im.width, height: im.height, foreground: 1 - top / n, colours: counts.size };
    });
    const changed = [];
    for (let k = 1; k < images.length; k++) {
      const a = images[k - 1].data;
      const b = images[k].data;
      let diff = 0;
      for (let i = 0; i < a.length; i += 4) {
        if (Math.abs(a[i] - b[i]) > 24 || Math.abs(a[i + 1] - b[i + 1]) > 24 || Math.abs(a[i + 2] - b[i + 2]) > 24) diff++;
      }
      changed.push(diff / (a.length / 4));
    }
    return { stats, changed };
  }, buffers.map((b) => b.toString('base64')));
}

/**
 * Logs the page's WebSocket traffic: per socket URL the messages sent and received (parsed JSON; only the
 * last `keep` received are kept, all are counted).
 */
export function recordWebSockets(page, keep = 400) {
  const log = { sockets: [], sent: [], received: [], receivedCount: 0 };
  page.on('websocket', (ws) => {
    log.sockets.push(ws.url());
    ws.on('framesent', ({ payload }) => {
      try { log.sent.push({ url: ws.url(), msg: JSON.parse(payload) }); } catch { /* binary */ }
    });
    ws.on('framereceived', ({ payload }) => {
      let msg;
      try { msg = JSON.parse(payload); } catch { return; }
      log.receivedCount++;
      log.received.push({ url: ws.url(), msg, at: Date.now() });
      if (log.received.length > keep) log.received.splice(0, log.received.length - keep);
    });
  });
  return log;
}

/** Polls `fn` until it returns a truthy value (returned) or `timeoutMs` passes (throws with `what`). */
export async function until(fn, { timeoutMs = 30_000, intervalMs = 200, what = 'condition' } = {}) {
  const end = Date.now() + timeoutMs;
  let last;
  for (;;) {
    last = await fn();
    if (last) return last;
    if (Date.now() > end) throw new Error(`timed out after ${timeoutMs} ms waiting for ${what}`);
    await new Promise((r) => setTimeout(r, intervalMs));
  }
}

/** GET a JSON API path of the server under test (from Node, not the page). */
export async function getJson(apiPath) {
  const res = await fetch(`${serverUrl()}${apiPath}`);
  if (!res.ok) throw new Error(`GET ${apiPath} → ${res.status}: ${await res.text()}`);
  return res.json();
}

/**
 * A clip for rollouts: 5–20 s long (long enough to move a slider while it plays, short enough for CI), whose
 * first description no other clip shares (so searching it finds this clip), preferring walks.
 */
export async function pickMotion() {
  const motions = await getJson('/api/motions');
  const textCount = new Map();
  for (const m of motions) for (const t of m.texts ?? []) textCount.set(t, (textCount.get(t) ?? 0) + 1);
  const usable = motions.filter((m) => m.texts?.length && m.duration_s >= 5 && m.duration_s <= 20);
  const rank = (m) => (textCount.get(m.texts[0]) === 1 ? 0 : 2) + (m.category === 'walk' ? 0 : 1);
  usable.sort((a, b) => rank(a) - rank(b) || a.duration_s - b.duration_s);
  if (!usable.length) throw new Error('the motion library has no clip of 5–20 s with a description');
  return usable[0];
}
