// Static checks of web/ (no server, no browser): the page needs no Node and no network. Every import resolves
// to a file in the repository through the import map, web/vendor/ holds the versions web/package-lock.json pins,
// and nothing is loaded from another host.

import assert from 'node:assert/strict';
import { execFileSync } from 'node:child_process';
import fs from 'node:fs';
import path from 'node:path';
import { describe, test } from 'node:test';

import { REPO } from './helpers.mjs';

const WEB = path.join(REPO, 'web');
const read = (p) => fs.readFileSync(path.join(WEB, p), 'utf8');

function importMap() {
  const m = read('index.html').match(/<script type="importmap">([\s\S]*?)<\/script>/);
  assert.ok(m, 'index.html has an import map');
  return JSON.parse(m[1]).imports;
}

/** The URL path (relative to web/) a specifier in `fromFile` (relative to web/) resolves to. */
function resolve(spec, fromFile, imports) {
  if (spec.startsWith('.')) return path.posix.normalize(path.posix.join(path.posix.dirname(fromFile), spec));
  if (imports[spec]) return path.posix.normalize(imports[spec]);
  const prefix = Object.keys(imports).filter((k) => k.endsWith('/') && spec.startsWith(k)).sort((a, b) => b.length - a.length)[0];
  assert.ok(prefix, `bare import '${spec}' in ${fromFile} is not in the import map`);
  return path.posix.normalize(imports[prefix] + spec.slice(prefix.length));
}

const importsOf = (src) => [...src.matchAll(/(?:^|[\n;])\s*(?:import|export)\s*(?:[\w*{}\s,$]*?\s*from\s*)?['"]([^'"]+)['"]/g)].map((m) => m[1]);

describe('web/ is self-contained', () => {
  test('every module the page imports resolves to a file in web/', () => {
    const imports = importMap();
    const entry = read('index.html').match(/<script type="module" src="([^"]+)"/)[1];
    const seen = new Set();
    const queue = [entry];
    while (queue.length) {
      const file = queue.pop();
      if (seen.has(file)) continue;
      seen.add(file);
      assert.ok(fs.existsSync(path.join(WEB, file)), `${file} exists`);
      for (const spec of importsOf(read(file))) queue.push(resolve(spec, file, imports));
    }
    assert.ok(seen.has('vendor/three/build/three.module.js'));
    assert.ok(seen.has('vendor/urdf-loader/src/URDFLoader.js'));
    assert.ok(seen.has('vendor/uplot/dist/uPlot.esm.js'));
  });

  test('web/vendor/ holds the exact versions pinned in package.json and package-lock.json', () => {
    const pkg = JSON.parse(read('package.json'));
    const lock = JSON.parse(read('package-lock.json'));
    const manifest = JSON.parse(read('vendor/MANIFEST.json'));
    for (const [name, version] of Object.entries(pkg.dependencies)) {
      assert.match(version, /^\d+\.\d+\.\d+$/, `${name} is pinned exactly`);
      assert.equal(lock.packages[`node_modules/${name}`].version, version, `${name} in package-lock.json`);
      assert.equal(manifest.versions[name], version, `${name} in vendor/MANIFEST.json`);
      assert.equal(JSON.parse(read(`vendor/${name}/package.json`)).version, version, `vendored ${name}/package.json`);
    }
    for (const f of manifest.files) assert.ok(fs.existsSync(path.join(WEB, 'vendor', f)), `vendor/${f} exists`);
  });

  test('web/vendor/ is what scripts/vendor.mjs copies from node_modules', (t) => {
    if (!fs.existsSync(path.join(WEB, 'node_modules', 'three'))) {
      t.skip('web/node_modules is not installed (npm ci in web/)');
      return;
    }
    execFileSync(process.execPath, [path.join(WEB, 'scripts', 'vendor.mjs'), '--check'], { stdio: 'pipe' });
  });

  test('the page loads nothing from another host', () => {
    const sources = ['index.html', 'style.css', ...fs.readdirSync(path.join(WEB, 'src'), { recursive: true })
      .map((f) => `src/${f}`).filter((f) => fs.statSync(path.join(WEB, f)).isFile())];
    for (const file of sources) {
      const text = read(file).replace(/xmlns="http:\/\/www\.w3\.org\/2000\/svg"/g, '');
      const external = text.match(/(?:src|href)\s*=\s*["']?(?:https?:)?\/\/|url\(\s*["']?(?:https?:)?\/\/|from\s+["']https?:|fetch\(\s*["']https?:|@import\s+["']?https?:/);
      assert.equal(external, null, `${file} refers to another host: ${external?.[0]}`);
    }
  });
});
