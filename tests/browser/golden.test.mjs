// In Chromium: every golden stream of every format version (testdata/golden/<version>/)
// decodes through the wasm module in a page (tests/browser/pages/golden.html, served from the
// repository root) to the hash its manifest pins, which the native decoder and Node give too;
// streams of external connectivity with the triangles of their sidecar, as js/test/ does (a
// sidecar of polygons is skipped there and here: the JS API takes triangles only); a corrupt
// and a truncated stream throw DynmeshError in the page with the native decoder's message,
// the one Node gets.
// Needs: bash scripts/setup-browser.sh, and
// cargo build -p dynmesh-wasm --target wasm32-unknown-unknown --profile wasm
import { test, before, after } from 'node:test';
import assert from 'node:assert/strict';
import { existsSync, readFileSync, readdirSync } from 'node:fs';
import { fileURLToPath } from 'node:url';
import { dirname, join } from 'node:path';
import { launchChromium, serve } from './browser.mjs';
import { load } from '../../js/dynmesh-wasm.mjs';

const root = join(dirname(fileURLToPath(import.meta.url)), '..', '..');
const wasmPath = join(root, 'target', 'wasm32-unknown-unknown', 'wasm', 'dynmesh_wasm.wasm');
const goldenRoot = join(root, 'testdata', 'golden');
const versions = readdirSync(goldenRoot).filter((v) => existsSync(join(goldenRoot, v, 'manifest.json'))).sort();
// { path: VERSION/NAME.dmc, hash, sidecar }
const files = versions.flatMap((v) =>
  JSON.parse(readFileSync(join(goldenRoot, v, 'manifest.json'), 'utf8')).files.map((e) => ({
    path: `${v}/${e.name}`,
    hash: e.hash,
    sidecar: existsSync(join(goldenRoot, v, e.name.replace(/\.dmc$/, '.faces'))),
  })),
);

let server;
let browser;
let page;
const pageErrors = [];

before(async () => {
  assert.ok(existsSync(wasmPath), `${wasmPath} is missing: cargo build -p dynmesh-wasm --target wasm32-unknown-unknown --profile wasm`);
  server = await serve(root);
  browser = await launchChromium();
  page = await browser.newPage();
  page.on('pageerror', (e) => pageErrors.push(e.message));
  await page.goto(server.url + 'tests/browser/pages/golden.html');
  await page.waitForFunction(() => window.golden !== undefined || document.getElementById('log').textContent !== 'loading', null, { timeout: 30000 });
  assert.deepEqual(pageErrors, [], 'the page failed to load');
  assert.ok(await page.evaluate(() => window.golden !== undefined), 'the page did not start');
});

after(async () => {
  await browser?.close();
  await server?.close();
});

test('every golden stream decodes in Chromium to its pinned hash, streamed and sought', async () => {
  assert.equal(versions[0], '1.0');
  assert.ok(files.filter((f) => f.path.startsWith('1.0/')).length >= 20);
  const paths = files.map((f) => f.path);
  const got = await page.evaluate(([p, s]) => window.golden.hashes(p, s), [paths, files.filter((f) => f.sidecar).map((f) => f.path)]);
  assert.deepEqual(Object.keys(got).sort(), [...paths].sort());
  let decoded = 0;
  for (const { path, hash, sidecar } of files) {
    if (got[path] === null && sidecar) continue; // faces other than triangles
    assert.equal(got[path].streamed, hash, `${path}, decoded as the response arrived`);
    assert.equal(got[path].sought, hash, `${path}, decoded by seeking from the last frame`);
    decoded++;
  }
  // at most the sidecars of polygons are skipped
  assert.ok(decoded >= files.length - files.filter((f) => f.sidecar).length + 3, `${decoded} of ${files.length} decoded`);
});

test('a truncated and a corrupt stream throw DynmeshError in the page, with the message Node gets', async () => {
  const dm = await load(readFileSync(wasmPath));
  const name = files[0].path;
  const bytes = readFileSync(join(goldenRoot, name));
  const inNode = (edited) => {
    try {
      dm.decode(edited);
    } catch (e) {
      return e.message;
    }
    return null;
  };
  const cut = bytes.length - 5;
  const truncated = await page.evaluate(([n, c]) => window.golden.error(n, { cut: c }), [name, cut]);
  assert.equal(truncated?.isDynmeshError, true, JSON.stringify(truncated));
  assert.equal(truncated.name, 'DynmeshError');
  assert.match(truncated.message, new RegExp(`^truncated stream: it ends at byte ${cut}\\b`));
  assert.equal(truncated.message, inNode(bytes.subarray(0, cut)));

  const at = bytes.length - 30;
  const corrupt = await page.evaluate(([n, a]) => window.golden.error(n, { at: a, flip: 4 }), [name, at]);
  assert.equal(corrupt?.isDynmeshError, true, JSON.stringify(corrupt));
  assert.match(corrupt.message, /^corrupt stream: checksum mismatch in chunk [A-Z]{4} at byte \d+$/);
  const flipped = Uint8Array.from(bytes);
  flipped[at] ^= 1 << 4;
  assert.equal(corrupt.message, inNode(flipped));
  assert.deepEqual(pageErrors, []);
});
