// The player page in Chromium (web/dist/dynmesh-player.html): for each .dmc given, every
// frame shown once with per-frame normals on; prints the mean milliseconds a frame of the
// worker's decoding and of the normals (DynmeshPlayer.decodeTime, normalsTime; Chromium's
// clock has a 0.1 ms grain, so small meshes read high).
// Run: bash scripts/setup-browser.sh; node js/bench/normals-chromium.mjs a.dmc [b.dmc ...]
import { copyFileSync, mkdtempSync, rmSync } from 'node:fs';
import { tmpdir } from 'node:os';
import { basename, dirname, join } from 'node:path';
import { fileURLToPath } from 'node:url';
import { launchChromium, serve } from '../../tests/browser/browser.mjs';

const root = join(dirname(fileURLToPath(import.meta.url)), '..', '..');
const dir = mkdtempSync(join(tmpdir(), 'dynmesh-normals-'));
copyFileSync(join(root, 'web', 'dist', 'dynmesh-player.html'), join(dir, 'index.html'));
const files = process.argv.slice(2).map((p, i) => {
  copyFileSync(p, join(dir, `${i}.dmc`));
  return [basename(p), `${i}.dmc`];
});
const server = await serve(dir);
const browser = await launchChromium();
try {
  console.log('file                      vertices  frames  decode ms/frame  normals ms/frame');
  for (const [name, file] of files) {
    const page = await browser.newPage({ viewport: { width: 800, height: 560 } });
    await page.goto(`${server.url}?url=${file}&autoplay=0`);
    await page.waitForFunction(() => ['ready', 'error'].includes(globalThis.dynmeshPage?.state));
    const r = await page.evaluate(async () => {
      const p = dynmeshPage.player;
      if (!p) throw new Error(dynmeshPage.error);
      p.normals = true;
      let decode = 0;
      let normals = 0;
      for (let i = 0; i < p.frameCount; i++) {
        await p.seek(i);
        decode += p.decodeTime;
        normals += p.normalsTime;
      }
      return { v: p.stream.vertexCount, n: p.frameCount, decode: decode / p.frameCount, normals: normals / p.frameCount };
    });
    console.log(`${name.padEnd(25)} ${String(r.v).padStart(8)} ${String(r.n).padStart(7)} ${r.decode.toFixed(3).padStart(16)} ${r.normals.toFixed(3).padStart(17)}`);
    await page.close();
  }
} finally {
  await browser.close();
  await server.close();
  rmSync(dir, { recursive: true, force: true });
}
