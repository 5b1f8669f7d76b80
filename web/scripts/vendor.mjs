#!/usr/bin/env node
// Copies the ES modules the client imports from node_modules into web/vendor/, so `ictrl serve` needs no Node.
//
//   cd web && npm ci && npm run vendor          # refresh web/vendor/ from package-lock.json
//   node scripts/vendor.mjs --check             # exit 1 if web/vendor/ differs from node_modules
//
// Starting from the entry points below, it follows every static `import`/`export ... from` and copies exactly
// the files reached, keeping each package's own layout (vendor/<package>/<path>), plus each package's licence
// and package.json.
// Bare specifiers must be ones the import map in index.html maps; the script checks that too.

import fs from 'node:fs';
import path from 'node:path';
import { fileURLToPath } from 'node:url';

const WEB = path.resolve(path.dirname(fileURLToPath(import.meta.url)), '..');
const NODE_MODULES = path.join(WEB, 'node_modules');
const VENDOR = path.join(WEB, 'vendor');

/** What the client imports (package-relative paths). */
const ENTRY_POINTS = [
  'three/build/three.module.js',
  'three/examples/jsm/controls/OrbitControls.js',
  'urdf-loader/src/URDFLoader.js',
  'uplot/dist/uPlot.esm.js',
];
/** Non-module files the page needs. */
const EXTRA_FILES = ['uplot/dist/uPlot.min.css'];
/** Licence and version of each package (urdf-loader ships no LICENSE file; its package.json says Apache-2.0). */
const LICENSES = ['three/LICENSE', 'three/package.json', 'urdf-loader/package.json', 'uplot/LICENSE', 'uplot/package.json'];

/** Bare specifier → package-relative path, mirroring the import map in index.html. */
function resolveBare(spec) {
  if (spec === 'three') return 'three/build/three.module.js';
  for (const prefix of ['three/examples/jsm/', 'three/addons/']) {
    if (spec.startsWith(prefix)) return 'three/examples/jsm/' + spec.slice(prefix.length);
  }
  if (spec === 'urdf-loader') return 'urdf-loader/src/URDFLoader.js';
  if (spec === 'uplot') return 'uplot/dist/uPlot.esm.js';
  throw new Error(`unmapped bare import '${spec}': add it to resolveBare() and to the import map in index.html`);
}

/** Static import/export specifiers of one module (comments such as ` * @three_import import ...` are skipped). */
function importsOf(source) {
  const re = /(?:^|[\n;])\s*(?:import|export)\s*(?:[\w*{}\s,$]*?\s*from\s*)?['"]([^'"]+)['"]/g;
  const out = [];
  for (const m of source.matchAll(re)) out.push(m[1]);
  return out;
}

function collect() {
  const seen = new Set();
  const queue = [...ENTRY_POINTS];
  while (queue.length) {
    const rel = queue.pop();
    if (seen.has(rel)) continue;
    seen.add(rel);
    const file = path.join(NODE_MODULES, rel);
    if (!fs.existsSync(file)) throw new Error(`${rel} not found in node_modules: run \`npm ci\` in web/ first`);
    if (!rel.endsWith('.js')) continue;
    for (const spec of importsOf(fs.readFileSync(file, 'utf8'))) {
      const target = spec.startsWith('.') ? path.posix.join(path.posix.dirname(rel), spec) : resolveBare(spec);
      queue.push(target);
    }
  }
  return [...seen, ...EXTRA_FILES, ...LICENSES].sort();
}

function packageVersions() {
  const lock = JSON.parse(fs.readFileSync(path.join(WEB, 'package-lock.json'), 'utf8'));
  const out = {};
  for (const name of ['three', 'urdf-loader', 'uplot']) out[name] = lock.packages[`node_modules/${name}`].version;
  return out;
}

function listVendor(dir = VENDOR, base = '') {
  if (!fs.existsSync(dir)) return [];
  return fs.readdirSync(dir, { withFileTypes: true }).flatMap((e) =>
    e.isDirectory() ? listVendor(path.join(dir, e.name), base + e.name + '/') : [base + e.name]);
}

const files = collect();
const manifest = JSON.stringify({ generated_by: 'web/scripts/vendor.mjs', versions: packageVersions(), files }, null, 2) + '\n';

if (process.argv.includes('--check')) {
  const problems = [];
  for (const rel of files) {
    const dst = path.join(VENDOR, rel);
    if (!fs.existsSync(dst)) problems.push(`missing ${rel}`);
    else if (!fs.readFileSync(dst).equals(fs.readFileSync(path.join(NODE_MODULES, rel)))) problems.push(`differs ${rel}`);
  }
  const expected = new Set([...files, 'MANIFEST.json']);
  for (const rel of listVendor()) if (!expected.has(rel)) problems.push(`not needed ${rel}`);
  const current = fs.existsSync(path.join(VENDOR, 'MANIFEST.json')) ? fs.readFileSync(path.join(VENDOR, 'MANIFEST.json'), 'utf8') : '';
  if (current !== manifest) problems.push('MANIFEST.json out of date');
  if (problems.length) {
    console.error(`web/vendor/ is out of date (run \`npm run vendor\` in web/):\n  ${problems.join('\n  ')}`);
    process.exit(1);
  }
  console.log(`web/vendor/ matches node_modules (${files.length} files)`);
} else {
  fs.rmSync(VENDOR, { recursive: true, force: true });
  let bytes = 0;
  for (const rel of files) {
    const dst = path.join(VENDOR, rel);
    fs.mkdirSync(path.dirname(dst), { recursive: true });
    fs.copyFileSync(path.join(NODE_MODULES, rel), dst);
    bytes += fs.statSync(dst).size;
  }
  fs.writeFileSync(path.join(VENDOR, 'MANIFEST.json'), manifest);
  console.log(`vendored ${files.length} files, ${(bytes / 1e6).toFixed(2)} MB, into web/vendor/`);
}
