#!/usr/bin/env node
// Runs the browser end-to-end tests against a real `ictrl serve`, in one command:
//
//   node tests/browser/run.mjs [--docs] [test files...]
//
// It builds nothing: the binary is $ICTRL_BIN, else target/debug/ictrl under $CARGO_TARGET_DIR when that is set,
// else <repo>/target/debug/ictrl (`cargo build -p ictrl-server` makes it). It starts
// `ictrl serve --addr 127.0.0.1:0` with fresh, empty checkpoint and recording folders (so no trained policy from
// elsewhere is used: the training test makes its own checkpoint through the API), waits for the
// "ictrl listening on http://ADDR" line, runs `node --test` on each browser test file in turn with ICTRL_URL (and
// ICTRL_BIN, for the outage test's own server) set, stops the server and exits non-zero when a test failed.
//
// Screenshots of each step land in tests/artifacts/screenshots/ (emptied first, with the downloads and logs of
// earlier runs in tests/artifacts/); with --docs they are also
// copied to docs/screenshots/ for the README, when every test passed. The servers' output is kept in
// tests/artifacts/server.log.

import { spawn } from 'node:child_process';
import fs from 'node:fs';
import os from 'node:os';
import path from 'node:path';
import { fileURLToPath } from 'node:url';

import { ARTIFACTS, REPO, SCREENSHOTS, ictrlBin, startServer } from './helpers.mjs';

const HERE = path.dirname(fileURLToPath(import.meta.url));
const DOCS_SCREENSHOTS = path.join(REPO, 'docs', 'screenshots');
const SERVER_LOG = path.join(ARTIFACTS, 'server.log');
// Order matters: training first (it leaves a checkpoint the client test plays), then the client, then the
// outage. One file at a time: on 2 cores the physics, the training and the software renderer share them.
const DEFAULT_TESTS = ['training.test.mjs', 'client.test.mjs', 'motions.test.mjs', 'baselines.test.mjs', 'server-down.test.mjs'];

function fail(message) {
  console.error(`tests/browser/run.mjs: ${message}`);
  process.exit(2);
}

const args = process.argv.slice(2);
if (args.includes('--help') || args.includes('-h')) {
  console.log('usage: node tests/browser/run.mjs [--docs] [test files...]\n'
    + `  test files     default: ${DEFAULT_TESTS.join(' ')} (in tests/browser/)\n`
    + '  --docs         also copy the screenshots to docs/screenshots/ when every test passed\n'
    + '  ICTRL_BIN      the ictrl binary (default: $CARGO_TARGET_DIR/debug/ictrl, else target/debug/ictrl)\n'
    + '  CHROMIUM_PATH  the browser (default /usr/bin/chromium)');
  process.exit(0);
}
const docs = args.includes('--docs');
const unknown = args.filter((a) => a.startsWith('-') && a !== '--docs');
if (unknown.length) fail(`unknown option ${unknown.join(' ')} (see --help)`);
const named = args.filter((a) => !a.startsWith('-'));
const tests = (named.length ? named : DEFAULT_TESTS).map((t) => (fs.existsSync(t) ? path.resolve(t) : path.join(HERE, t)));
for (const t of tests) if (!fs.existsSync(t)) fail(`no test file ${t}`);

let bin;
try { bin = ictrlBin(); } catch (e) { fail(e.message); }

fs.rmSync(SCREENSHOTS, { recursive: true, force: true });
fs.mkdirSync(SCREENSHOTS, { recursive: true });
fs.rmSync(SERVER_LOG, { force: true });
for (const f of fs.readdirSync(ARTIFACTS)) if (/\.(rrd|log)$/.test(f)) fs.rmSync(path.join(ARTIFACTS, f)); // earlier runs'
const scratch = fs.mkdtempSync(path.join(os.tmpdir(), 'ictrl-browser-'));
const checkpoints = path.join(scratch, 'checkpoints');
const recordings = path.join(scratch, 'recordings');
fs.mkdirSync(checkpoints);
fs.mkdirSync(recordings);

let server = null;
let testProcess = null;
function cleanup() {
  for (const child of [testProcess, server?.child]) {
    if (child && child.exitCode === null && child.signalCode === null) child.kill('SIGKILL');
  }
  fs.rmSync(scratch, { recursive: true, force: true });
}
process.on('exit', cleanup);
for (const sig of ['SIGINT', 'SIGTERM']) process.on(sig, () => process.exit(130));

/** `node --test FILE` with ICTRL_URL set; resolves to its exit code. */
function runTestFile(file, url) {
  const argv = ['--test', `--test-reporter=${process.env.TEST_REPORTER ?? 'spec'}`, file];
  return new Promise((resolve) => {
    testProcess = spawn(process.execPath, argv, { cwd: REPO, stdio: 'inherit', env: { ...process.env, ICTRL_URL: url, ICTRL_BIN: bin } });
    testProcess.on('exit', (code, signal) => resolve(signal ? 1 : code ?? 1));
  });
}

/** Each file in its own `node --test`, in the given order (node would sort them); returns the failed ones. */
async function runTests(url) {
  const failed = [];
  for (const file of tests) {
    console.log(`\n# ${path.relative(REPO, file)}`);
    if (await runTestFile(file, url) !== 0) failed.push(path.relative(REPO, file));
  }
  return failed;
}

const started = Date.now();
let code = 1;
try {
  server = await startServer({ bin, checkpoints, recordings, log: SERVER_LOG });
  console.log(`ictrl serve at ${server.url} (${path.relative(REPO, bin).startsWith('..') ? bin : path.relative(REPO, bin)}; `
    + `checkpoints and recordings in ${scratch}; log in ${path.relative(REPO, SERVER_LOG)})`);
  const failed = await runTests(server.url);
  code = failed.length ? 1 : 0;
  if (failed.length) console.error(`\nfailed: ${failed.join(', ')}`);
  if (server.child.exitCode !== null || server.child.signalCode !== null) {
    console.error(`the server died during the tests (see ${path.relative(REPO, SERVER_LOG)})`);
    code = code || 1;
  }
} catch (e) {
  console.error(`tests/browser/run.mjs: ${e.message}`);
  code = 1;
} finally {
  await server?.stop();
}

const shots = fs.readdirSync(SCREENSHOTS).filter((f) => f.endsWith('.png')).sort();
console.log(`${shots.length} screenshots in ${path.relative(REPO, SCREENSHOTS)}/${shots.length ? `: ${shots.join(', ')}` : ''}`);
if (docs) {
  if (code === 0) {
    fs.mkdirSync(DOCS_SCREENSHOTS, { recursive: true });
    for (const f of fs.readdirSync(DOCS_SCREENSHOTS)) if (f.endsWith('.png')) fs.rmSync(path.join(DOCS_SCREENSHOTS, f));
    for (const f of shots) fs.copyFileSync(path.join(SCREENSHOTS, f), path.join(DOCS_SCREENSHOTS, f));
    console.log(`copied them to ${path.relative(REPO, DOCS_SCREENSHOTS)}/`);
  } else {
    console.error('--docs: some tests failed, so docs/screenshots/ is left as it was');
  }
}
console.log(`browser tests ${code === 0 ? 'passed' : 'FAILED'} in ${((Date.now() - started) / 1000).toFixed(0)} s`);
process.exit(code);
