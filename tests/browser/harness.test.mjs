// The harness itself: serve() serves a folder and nothing outside it, and launchChromium()
// starts a Chromium with WebAssembly and WebGL 2 (software, SwiftShader).
import { test } from 'node:test';
import assert from 'node:assert/strict';
import { fileURLToPath } from 'node:url';
import { dirname } from 'node:path';
import { launchChromium, serve } from './browser.mjs';

const here = dirname(fileURLToPath(import.meta.url));

test('serve() serves the folder, with types, and nothing outside it', async () => {
  const s = await serve(here);
  try {
    const ok = await fetch(s.url + 'browser.mjs');
    assert.equal(ok.status, 200);
    assert.match(ok.headers.get('content-type'), /^text\/javascript/);
    assert.match(await ok.text(), /export async function launchChromium/);
    assert.equal((await fetch(s.url + 'no-such-file.wasm')).status, 404);
    assert.equal((await fetch(s.url + '..%2f..%2fREADME.md')).status, 403);
    assert.equal((await fetch(s.url + 'browser.mjs', { method: 'POST' })).status, 405);
  } finally {
    await s.close();
  }
});

test('launchChromium() runs WebAssembly and WebGL 2', async () => {
  const browser = await launchChromium();
  try {
    const page = await browser.newPage();
    const got = await page.evaluate(() => {
      const gl = document.createElement('canvas').getContext('webgl2');
      return { wasm: typeof WebAssembly.instantiate, webgl2: gl !== null && gl.getParameter(gl.VERSION) };
    });
    assert.equal(got.wasm, 'function');
    assert.match(String(got.webgl2), /WebGL 2\.0/);
  } finally {
    await browser.close();
  }
});
