// The bench page: decodes the same frames with dynmesh's wasm decoder (js/dynmesh-wasm.mjs,
// SeekDecoder.decodeFrame in order, as a player calls it) and with meshoptimizer's own
// JavaScript decoder plus fzstd (shipgrade.mjs), one after the other in every round; gives the
// seconds of each whole decode, and of the zstd part of meshopt's. Both decoders start from
// the file's bytes in memory and end with every frame as float32 positions.
import { load } from '../../js/dynmesh-wasm.mjs';
import { MeshoptDecoder } from './node_modules/meshoptimizer/meshopt_decoder.mjs';
import { decompress } from './node_modules/fzstd/esm/index.mjs';
import { decodeShipGrade, checksum } from './shipgrade.mjs';

const root = new URL('../../', import.meta.url);
const log = document.getElementById('log');
const bytesOf = async (url) => {
  const r = await fetch(new URL(url, root));
  if (!r.ok) throw new Error(`${url}: HTTP ${r.status}`);
  return new Uint8Array(await r.arrayBuffer());
};
const dm = await load(await bytesOf('target/wasm32-unknown-unknown/wasm/dynmesh_wasm.wasm'));
await MeshoptDecoder.ready;
// the seconds of the last zstd decompression: the part of meshopt's decode a player would
// pay once, on loading
let zstdSeconds = 0;
const codecs = {
  MeshoptDecoder,
  zstdDecompress: (bytes, out) => {
    const t0 = performance.now();
    const raw = decompress(bytes, out);
    zstdSeconds = (performance.now() - t0) / 1000;
    return raw;
  },
};

function decodeDynmesh(bytes, target) {
  const d = new dm.SeekDecoder(bytes);
  const n = d.info.frameCount;
  for (let i = 0; i < n; i++) d.decodeFrame(i, target);
  d.free();
}

window.bench = {
  /** Times `reps` whole decodes of each, alternating, after untimed ones for at least
   * `warmup` seconds (and 3 of each) while the engine tiers the code up; returns seconds. */
  async run({ dmc, frames, meta, reps, warmup }) {
    const dmcBytes = await bytesOf(dmc);
    const frameBytes = await bytesOf(frames);
    const target = new Float32Array(meta.vertexCount * 3);
    const times = { dynmesh: [], meshopt: [], zstd: [] };
    const check = {};
    const once = {
      dynmesh: () => decodeDynmesh(dmcBytes, target),
      meshopt: () => decodeShipGrade(frameBytes, meta, codecs, target, () => {}),
    };
    const start = performance.now();
    let warm = 0;
    while (warm < 3 || performance.now() - start < warmup * 1000) {
      for (const name of Object.keys(once)) once[name]();
      warm++;
      log.textContent = `${dmc}: warming up, ${warm}`;
      await new Promise((ok) => setTimeout(ok, 0));
    }
    for (let r = 0; r < reps; r++) {
      for (const name of Object.keys(once)) {
        target.fill(0);
        const t0 = performance.now();
        once[name]();
        const t = (performance.now() - t0) / 1000;
        times[name].push(t);
        if (name === 'meshopt') times.zstd.push(zstdSeconds);
        check[name] = checksum(target);
        log.textContent = `${dmc}: round ${r + 1} of ${reps}, ${name} ${t.toFixed(3)} s`;
        await new Promise((ok) => setTimeout(ok, 0));
      }
    }
    return { times, warmupRounds: warm, lastFrame: check, userAgent: navigator.userAgent };
  },
};
log.textContent = 'ready';
