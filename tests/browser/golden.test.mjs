// In Chromium: every golden stream of format 1.0 decodes through the wasm module in a page
// (tests/browser/pages/golden.html, served from the repository root) to the hash its manifest
// pins, which the native decoder and Node give too; a corrupt and a truncated stream throw
// DynmeshError in the page with the native decoder's message, the one Node gets.
// Needs: bash scripts/setup-browser.sh, and
// cargo build -p dynmesh-wasm --target wasm32-unknown-unknown --profile wasm
import { test, before, after } from 'node:test';
import assert from 'node:assert/strict';
import { existsSync, readFileSync } from 'node:fs';
import { fileURLToPath } from 'node:url';
import { dirname, join } from 'node:path';
import { launchChromium, serve } from './browser.mjs';
import { load } from '../../js/dynmesh-wasm.mjs';

const root = join(dirname(fileURLToPath(import.meta.url)), '..', '..');
const wasmPath = join(root, 'target', 'wasm32-unknown-unknown', 'wasm', 'dynmesh_wasm.wasm');
const goldenDir = join(root, 'testdata', 'golden', '1.0');
const manifest = JSON.parse(readFileSync(join(goldenDir, 'manifest.json'), 'utf8')).files;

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
  assert.ok(manifest.length >= 20);
  const got = await page.evaluate(() => window.golden.hashes());
  assert.deepEqual(Object.keys(got).sort(), manifest.map((e) => e.name).sort());
  for (const { name, hash } of manifest) {
    assert.equal(got[name].streamed, hash, `${name}, decoded as the response arrived`);
    assert.equal(got[name].sought, hash, `${name}, decoded by seeking from the last frame`);
  }
});

test('a truncated and a corrupt stream throw DynmeshError in the page, with the message Node gets', async () => {
  const dm = await load(readFileSync(wasmPath));
  const name = manifest[0].name;
  const bytes = readFileSync(join(goldenDir, name));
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
