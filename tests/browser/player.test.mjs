// The player page (web/dist/dynmesh-player.html, the file `dynmesh demo` writes) in Chromium:
// it loads the Fox and the chicken (made with the CLI here), plays, seeks to given frames and
// holds the native decoder's positions bit for bit (`dynmesh decode` to PC2); a screenshot
// matches tests/browser/reference/*.png within a tolerance; a corrupt and a truncated file show
// an error on the page; the demo's page plays the Fox from the file system.
// DYNMESH_UPDATE_SCREENSHOTS=1 rewrites the references and docs/img/player.png; DYNMESH_CLI=path
// runs that dynmesh binary instead of this tree's.
// Run: bash scripts/setup-browser.sh; node --test tests/browser/
import { test, before, after } from 'node:test';
import assert from 'node:assert/strict';
import { execFileSync } from 'node:child_process';
import { copyFileSync, existsSync, mkdirSync, mkdtempSync, readFileSync, rmSync, writeFileSync } from 'node:fs';
import { tmpdir } from 'node:os';
import { dirname, join } from 'node:path';
import { fileURLToPath, pathToFileURL } from 'node:url';
import { launchChromium, serve } from './browser.mjs';

const here = dirname(fileURLToPath(import.meta.url));
const root = join(here, '..', '..');
const datasets = join(root, '..', 'shared', 'datasets');
const update = process.env.DYNMESH_UPDATE_SCREENSHOTS === '1';
const inputs = {
  fox: join(datasets, 'gltf_fox', 'original', 'Fox.glb'),
  chicken: join(datasets, 'chicken_crossing', 'chicken_crossing.pc2'),
};
const missing = Object.values(inputs).filter((p) => !existsSync(p));
if (missing.length && process.env.CI === 'true') throw new Error(`datasets missing under CI=true: ${missing.join(', ')}`);
const skip = missing.length ? `datasets missing (${missing.join(', ')}): skipped` : false;
if (skip) console.log(`# player.test.mjs: ${skip}`);

const VIEW = { width: 800, height: 560 };
let dir;
let server;
let browser;
const streams = {};

// the CLI: this tree's (cargo run --release), or $DYNMESH_CLI
const dynmesh = (...args) =>
  process.env.DYNMESH_CLI
    ? execFileSync(process.env.DYNMESH_CLI, args, { stdio: ['ignore', 'pipe', 'inherit'] })
    : execFileSync('cargo', ['run', '--release', '--quiet', '--locked', '-p', 'dynmesh-cli', '--', ...args], { cwd: root, stdio: ['ignore', 'pipe', 'inherit'] });

// the frames of a PC2 file (32-byte header, then float32 x, y, z)
function pc2(path) {
  const b = readFileSync(path);
  const vertices = b.readInt32LE(16);
  const frames = b.readInt32LE(28);
  const words = new Uint32Array(b.buffer.slice(b.byteOffset + 32, b.byteOffset + 32 + frames * vertices * 12));
  return { vertices, frames, frame: (i) => words.subarray(i * vertices * 3, (i + 1) * vertices * 3) };
}

before(async () => {
  if (skip) return;
  dir = mkdtempSync(join(tmpdir(), 'dynmesh-player-'));
  copyFileSync(join(root, 'web', 'dist', 'dynmesh-player.html'), join(dir, 'index.html'));
  for (const [name, input] of Object.entries(inputs)) {
    const dmc = join(dir, `${name}.dmc`);
    dynmesh('encode', input, '-o', dmc);
    dynmesh('decode', dmc, '-o', join(dir, `${name}.pc2`));
    streams[name] = { bytes: readFileSync(dmc), native: pc2(join(dir, `${name}.pc2`)) };
  }
  // a flipped bit a tenth into the frames: found when playback gets there
  const c = Uint8Array.from(streams.chicken.bytes);
  c[Math.floor(c.length / 10)] ^= 0x20;
  writeFileSync(join(dir, 'corrupt.dmc'), c);
  writeFileSync(join(dir, 'truncated.dmc'), streams.chicken.bytes.subarray(0, streams.chicken.bytes.length >> 1));
  dynmesh('encode', inputs.fox, '-o', join(dir, 'fox-compressed.glb'));
  dynmesh('decode', join(dir, 'fox-compressed.glb'), '-o', join(dir, 'fox-glb.pc2'));
  mkdirSync(join(dir, 'demo'));
  dynmesh('demo', '--write', join(dir, 'demo', 'fox.glb'));
  server = await serve(dir);
  browser = await launchChromium();
});

after(async () => {
  await browser?.close();
  await server?.close();
  if (dir) rmSync(dir, { recursive: true, force: true });
});

async function openPage(url) {
  const page = await browser.newPage({ viewport: VIEW });
  const errors = [];
  page.on('pageerror', (e) => errors.push(e.message));
  await page.goto(url);
  await page.waitForFunction(() => ['ready', 'error'].includes(globalThis.dynmeshPage?.state), null, { timeout: 60000 });
  return { page, errors };
}

// the positions the page's geometry holds after seeking to frame i, as float bits
const seek = (page, i) =>
  page.evaluate(async (i) => {
    await dynmeshPage.player.seek(i);
    const a = dynmeshPage.player.geometry.attributes.position.array;
    return Array.from(new Uint32Array(a.buffer, a.byteOffset, a.length));
  }, i);

// two animation frames: what was shown is on the canvas
const painted = (page) => page.evaluate(() => new Promise((r) => requestAnimationFrame(() => requestAnimationFrame(r))));

for (const name of ['fox', 'chicken']) {
  test(`the page plays the ${name} and holds the native decoder's frames`, { skip }, async () => {
    const { native } = streams[name];
    const { page, errors } = await openPage(`${server.url}?url=${name}.dmc&autoplay=0`);
    try {
      assert.equal(await page.evaluate(() => dynmeshPage.state), 'ready', await page.evaluate(() => dynmeshPage.error));
      const info = await page.evaluate(() => ({ n: dynmeshPage.stream.frameCount, v: dynmeshPage.stream.vertexCount }));
      assert.deepEqual(info, { n: native.frames, v: native.vertices });
      for (const i of [0, 7, native.frames - 1, 3, Math.floor(native.frames / 2)]) {
        assert.deepEqual(await seek(page, i), Array.from(native.frame(i)), `${name} frame ${i}`);
      }
      assert.match(await page.textContent('#frame'), new RegExp(`frame ${Math.floor(native.frames / 2) + 1} / ${native.frames}`));
      assert.match(await page.textContent('#sizes'), /raw \(\d+\.\d×\)/);
      // play: the frames move on by themselves, then pause holds them
      await page.click('#play');
      const start = await page.evaluate(() => dynmeshPage.frame);
      await page.waitForFunction((s) => dynmeshPage.frame !== s, start, { timeout: 10000 });
      await page.click('#play');
      assert.equal(await page.evaluate(() => dynmeshPage.player.playing), false);
      assert.match(await page.textContent('#decode'), /decode \d+\.\d\d ms\/frame/);
      assert.deepEqual(errors, []);
    } finally {
      await page.close();
    }
  });
}

test('the page plays the compressed Fox glTF (DYNMESH_vertex_animation) and holds the native frames', { skip }, async () => {
  const native = pc2(join(dir, 'fox-glb.pc2'));
  const { page, errors } = await openPage(`${server.url}?url=fox-compressed.glb&autoplay=0`);
  try {
    assert.equal(await page.evaluate(() => dynmeshPage.state), 'ready', await page.evaluate(() => dynmeshPage.error));
    for (const i of [0, 40, native.frames - 1, 7]) {
      // the stream's frame, and the primitive's positions holding it through vertexMap
      const got = await page.evaluate(async (i) => {
        const p = dynmeshPage.player;
        await p.seek(i);
        const f = await p.stream.decodeFrame(i);
        const pos = p.geometry.attributes.position.array;
        let mapped = true;
        p.vertexMap.forEach((s, j) => {
          for (let c = 0; c < 3; c++) if (pos[3 * j + c] !== f[3 * s + c]) mapped = false;
        });
        const bits = (a) => Array.from(new Uint32Array(a.buffer, a.byteOffset, a.length));
        return { mapped, stream: bits(f), primitive: bits(pos) };
      }, i);
      assert.ok(got.mapped, `frame ${i}: the positions are not the stream's through vertexMap`);
      const want = Array.from(native.frame(i));
      assert.deepEqual(want.length === got.stream.length ? got.stream : got.primitive, want, `compressed Fox frame ${i}`);
    }
    await page.click('#play');
    const start = await page.evaluate(() => dynmeshPage.frame);
    await page.waitForFunction((s) => dynmeshPage.frame !== s, start, { timeout: 10000 });
    assert.deepEqual(errors, []);
  } finally {
    await page.close();
  }
});

// mean absolute difference per channel and the share of pixels off by more than 48 in some
// channel, computed in the page from two PNGs
const compare = (page, a, b) =>
  page.evaluate(
    async ([a, b]) => {
      const pixels = async (b64) => {
        const img = new Image();
        img.src = `data:image/png;base64,${b64}`;
        await img.decode();
        const c = new OffscreenCanvas(img.width, img.height);
        const g = c.getContext('2d');
        g.drawImage(img, 0, 0);
        return { w: img.width, h: img.height, d: g.getImageData(0, 0, img.width, img.height).data };
      };
      const [x, y] = await Promise.all([pixels(a), pixels(b)]);
      if (x.w !== y.w || x.h !== y.h) return { size: `${x.w}x${x.h} against ${y.w}x${y.h}` };
      let sum = 0;
      let off = 0;
      for (let i = 0; i < x.d.length; i += 4) {
        let worst = 0;
        for (let k = 0; k < 3; k++) {
          const d = Math.abs(x.d[i + k] - y.d[i + k]);
          sum += d;
          worst = Math.max(worst, d);
        }
        if (worst > 48) off++;
      }
      return { mean: sum / ((x.d.length / 4) * 3), off: off / (x.d.length / 4) };
    },
    [a.toString('base64'), b.toString('base64')],
  );

for (const [name, file, frame] of [
  ['fox', 'fox.dmc', 40],
  ['chicken', 'chicken.dmc', 200],
  ['fox-glb', 'fox-compressed.glb', 40],
]) {
  test(`a screenshot of ${file} at frame ${frame} matches its reference`, { skip }, async () => {
    const { page } = await openPage(`${server.url}?url=${file}&autoplay=0`);
    try {
      await seek(page, frame);
      await painted(page);
      const shot = await page.locator('#view').screenshot();
      const ref = join(here, 'reference', `${name}-frame${frame}.png`);
      if (update || !existsSync(ref)) {
        mkdirSync(dirname(ref), { recursive: true });
        writeFileSync(ref, shot);
        if (!update) assert.fail(`${ref} was missing and is written now: look at it and commit it`);
      }
      const d = await compare(page, shot, readFileSync(ref));
      assert.equal(d.size, undefined, d.size);
      console.log(`# ${name} frame ${frame} against its reference: mean difference ${d.mean.toFixed(3)}, ${(d.off * 100).toFixed(2)}% of pixels off`);
      // software WebGL renders the same here; the slack is for another Chromium's rasteriser
      assert.ok(d.mean < 1.5 && d.off < 0.01, `${name}: mean difference ${d.mean.toFixed(3)}, ${(d.off * 100).toFixed(2)}% of pixels off`);
      // and the frame matters: another frame does not match
      await seek(page, 0);
      await painted(page);
      const other = await compare(page, await page.locator('#view').screenshot(), readFileSync(ref));
      assert.ok(other.mean > d.mean, 'frame 0 looks the same as the reference frame');
    } finally {
      await page.close();
    }
  });
}

test('the page opens a file from its picker and one dropped on it', { skip }, async () => {
  const p = await browser.newPage({ viewport: VIEW });
  try {
    await p.goto(`${server.url}?autoplay=0`);
    await p.waitForFunction(() => dynmeshPage.state === 'empty');
    await p.setInputFiles('#file', join(dir, 'chicken.dmc'));
    await p.waitForFunction(() => dynmeshPage.state === 'ready', null, { timeout: 60000 });
    assert.equal(await p.evaluate(() => dynmeshPage.stream.vertexCount), streams.chicken.native.vertices);
    assert.match(await p.textContent('#name'), /chicken\.dmc/);
    // a drop of the compressed Fox on the page
    await p.evaluate(async () => {
      const bytes = await (await fetch('fox-compressed.glb')).arrayBuffer();
      const dt = new DataTransfer();
      dt.items.add(new File([bytes], 'dropped-fox.glb'));
      window.dispatchEvent(new DragEvent('dragover', { dataTransfer: dt, cancelable: true }));
      window.dispatchEvent(new DragEvent('drop', { dataTransfer: dt, cancelable: true }));
    });
    await p.waitForFunction(() => dynmeshPage.state === 'ready' && /dropped-fox/.test(document.getElementById('name').textContent), null, { timeout: 60000 });
    assert.equal(await p.evaluate(() => dynmeshPage.players.length), 1);
  } finally {
    await p.close();
  }
});

test('a corrupt or truncated file shows an error on the page', { skip }, async () => {
  for (const [file, message] of [
    ['corrupt.dmc', /checksum|CRC|corrupt|invalid|bad/i],
    ['truncated.dmc', /truncated/],
  ]) {
    const { page } = await openPage(`${server.url}?url=${file}`);
    try {
      await page.waitForFunction(() => dynmeshPage.state === 'error', null, { timeout: 60000 });
      assert.ok(await page.isVisible('#error'), `${file}: the error is not shown`);
      assert.match(await page.textContent('#error'), message, file);
      // the page still opens a good file afterwards (the worker answers)
      await page.evaluate(() => dynmeshPage.open('fox.dmc', 'fox.dmc'));
      await page.waitForFunction(() => dynmeshPage.state === 'ready', null, { timeout: 60000 });
      assert.equal(await page.isVisible('#error'), false);
    } finally {
      await page.close();
    }
  }
});

test("the demo's page plays the Fox from the file system", { skip }, async () => {
  const { page, errors } = await openPage(pathToFileURL(join(dir, 'demo', 'fox.html')).href);
  try {
    assert.equal(await page.evaluate(() => dynmeshPage.state), 'ready', await page.evaluate(() => dynmeshPage.error));
    assert.equal(await page.evaluate(() => dynmeshPage.stream.vertexCount), streams.fox.native.vertices);
    assert.equal(await page.evaluate(() => dynmeshPage.player.playing), true);
    const start = await page.evaluate(() => dynmeshPage.frame);
    await page.waitForFunction((s) => dynmeshPage.frame !== s, start, { timeout: 10000 });
    assert.match(await page.textContent('#name'), /Fox, clip Survey/);
    if (update) {
      await page.click('#play'); // pause
      await page.setViewportSize({ width: 1000, height: 600 });
      await seek(page, 40);
      await painted(page);
      await page.screenshot({ path: join(root, 'docs', 'img', 'player.png') });
    }
    assert.deepEqual(errors, []);
  } finally {
    await page.close();
  }
});
