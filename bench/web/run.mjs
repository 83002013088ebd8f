// Speed in the browser, side by side in one run (issue 28, item 7): the same frames decoded in
// Chromium by dynmesh's wasm decoder and by meshoptimizer's JavaScript decoder plus fzstd on
// the ship-grade meshopt+zstd coding of issue 29 (shipgrade.mjs), at equal KG error, with the
// native decoder's speed on the same .dmc measured in the same run.
//
//   bash scripts/setup-browser.sh && node bench/web/run.mjs [--data DIR] [--reps N]
//        [--sequences a,b] [--profiles default,fast] [--warmup SECONDS] [--json FILE]
//
// For each sequence (default: chicken_crossing and dance_briceno from ../shared/datasets):
// 1. `dynmesh encode NAME.pc2 -o NAME.dmc --profile P --order full` for each profile P
//    (default: the default and the fast profile, at 12 bits); for each:
// 2. the .dmc decoded by the wasm module in Node; its KG error against the input;
// 3. the meshopt step whose grid gives the same KG error (bisection; the grid is lossless
//    under meshopt, so its error is the rounding's), the ship-grade coding at that step,
//    decoded in Node to check its KG and the vertex order;
// 4. in Chromium (bench/web/index.html), both decoders one after the other (timing zstd's part),
//    untimed for --warmup seconds (3; V8 compiles hot wasm and JavaScript with its optimising
//    tier only after a while), then --reps whole decodes each (9) in three blocks; the last
//    frame's checksum must be the one Node got. Before, between and after the blocks,
//    `dynmesh-bench --decode NAME.dmc` (native, one thread, median of 9): its figure is the
//    median of those four runs.
// Prints a table and writes JSON (default target/web-bench/results.json). Throughputs are
// medians, in million vertex-frames per second.
import { execFileSync } from 'node:child_process';
import { existsSync, mkdirSync, readFileSync, writeFileSync } from 'node:fs';
import { fileURLToPath } from 'node:url';
import { dirname, join, relative, resolve } from 'node:path';
import { cpus, loadavg } from 'node:os';
import { MeshoptEncoder } from 'meshoptimizer/encoder';
import { MeshoptDecoder } from 'meshoptimizer/decoder';
import { init as zstdInit, compress as zstdCompress } from '@bokuweb/zstd-wasm';
import { decompress as zstdDecompress } from 'fzstd';
import { launchChromium, serve } from '../../tests/browser/browser.mjs';
import { load } from '../../js/dynmesh-wasm.mjs';
import { encodeShipGrade, decodeShipGrade, lowest, checksum } from './shipgrade.mjs';

const root = resolve(dirname(fileURLToPath(import.meta.url)), '..', '..');
const args = { data: join(root, '..', 'shared', 'datasets'), reps: 9, warmup: 3, sequences: ['chicken_crossing', 'dance_briceno'], profiles: ['default', 'fast'], json: join(root, 'target', 'web-bench', 'results.json') };
for (let i = 2; i < process.argv.length; i++) {
  const a = process.argv[i];
  const value = () => {
    if (i + 1 >= process.argv.length) throw new Error(`${a} needs a value`);
    return process.argv[++i];
  };
  if (a === '--data') args.data = resolve(value());
  else if (a === '--reps') args.reps = Number(value());
  else if (a === '--sequences') args.sequences = value().split(',');
  else if (a === '--profiles') args.profiles = value().split(',');
  else if (a === '--json') args.json = resolve(value());
  else if (a === '--warmup') args.warmup = Number(value());
  else throw new Error(`unknown argument ${a}; usage: node bench/web/run.mjs [--data DIR] [--reps N] [--sequences a,b] [--profiles default,fast] [--warmup SECONDS] [--json FILE]`);
}
if (!(args.reps >= 1)) throw new Error('--reps needs a positive count');
const out = join(root, 'target', 'web-bench');
mkdirSync(out, { recursive: true });
mkdirSync(dirname(args.json), { recursive: true });

const run = (cmd, argv) => execFileSync(cmd, argv, { cwd: root, encoding: 'utf8', stdio: ['ignore', 'pipe', 'inherit'] });
const cargo = (...argv) => run('cargo', argv);
const say = (s) => process.stderr.write(`${s}\n`);

function readPc2(path) {
  const b = readFileSync(path);
  if (b.length < 32 || b.toString('latin1', 0, 11) !== 'POINTCACHE2') throw new Error(`${path}: not a Point Cache 2 file`);
  const points = b.readInt32LE(16);
  const samples = b.readInt32LE(28);
  if (b.length !== 32 + points * samples * 12) throw new Error(`${path}: ${b.length} bytes, not 32 + ${points} x ${samples} x 12`);
  return { vertexCount: points, frameCount: samples, positions: new Float32Array(b.buffer.slice(b.byteOffset + 32, b.byteOffset + b.length)) };
}

function readObjTriangles(path) {
  const tris = [];
  for (const line of readFileSync(path, 'utf8').split('\n')) {
    if (!line.startsWith('f ')) continue;
    const c = line.trim().split(/\s+/).slice(1).map((t) => parseInt(t, 10) - 1);
    for (let i = 1; i + 1 < c.length; i++) tris.push(c[0], c[i], c[i + 1]);
  }
  return tris;
}

// KG error (Karni and Gotsman, crates/dynmesh/src/metrics.rs): 100 ||A - A'|| / ||A - E(A)||,
// E(A) each frame's centroid; `at(i)` is coordinate i of the decoded sequence.
function spreadOf(a, n) {
  let s = 0;
  for (let f = 0; f < a.length; f += 3 * n) {
    const c = [0, 0, 0];
    for (let i = f; i < f + 3 * n; i += 3) for (let k = 0; k < 3; k++) c[k] += a[i + k];
    for (let k = 0; k < 3; k++) c[k] /= n;
    for (let i = f; i < f + 3 * n; i += 3) for (let k = 0; k < 3; k++) s += (a[i + k] - c[k]) ** 2;
  }
  return s;
}
function kg(a, at, spread) {
  let e = 0;
  for (let i = 0; i < a.length; i++) e += (a[i] - at(i)) ** 2;
  return (100 * Math.sqrt(e)) / Math.sqrt(spread);
}
// the KG error of rounding to the grid origin + q * step (as float32, as decoded)
const kgOnGrid = (a, origin, step, spread) => kg(a, (i) => Math.fround(origin[i % 3] + Math.round((a[i] - origin[i % 3]) / step) * step), spread);

function matchStep(a, target, spread) {
  const origin = lowest(a);
  // uniform rounding error: KG = 100 sqrt(V F 3 step^2 / 12 / spread)
  const guess = (target / 100) * Math.sqrt((12 * spread) / a.length);
  let lo = guess / 2;
  let hi = guess * 2;
  for (let i = 0; i < 30; i++) {
    const mid = Math.sqrt(lo * hi);
    if (kgOnGrid(a, origin, mid, spread) < target) lo = mid;
    else hi = mid;
  }
  return lo;
}

const median = (xs) => {
  const s = [...xs].sort((x, y) => x - y);
  const m = s.length >> 1;
  return s.length % 2 ? s[m] : (s[m - 1] + s[m]) / 2;
};

say('building: dynmesh-cli and dynmesh-bench (release), dynmesh-wasm (wasm32)');
cargo('build', '--release', '-q', '-p', 'dynmesh-cli', '-p', 'dynmesh-bench');
cargo('build', '-q', '-p', 'dynmesh-wasm', '--target', 'wasm32-unknown-unknown', '--profile', 'wasm');
const wasmPath = join(root, 'target', 'wasm32-unknown-unknown', 'wasm', 'dynmesh_wasm.wasm');
const dm = await load(readFileSync(wasmPath));
await zstdInit();
await MeshoptEncoder.ready;
await MeshoptDecoder.ready;

const loadBefore = loadavg();
const prepared = [];
for (const name of args.sequences) {
  const dir = join(args.data, name);
  const pc2 = join(dir, `${name}.pc2`);
  if (!existsSync(pc2)) throw new Error(`${pc2} not found: the shared datasets are read from ${args.data} (--data DIR)`);
  const seq = readPc2(pc2);
  const tris = readObjTriangles(join(dir, `${name}.obj`));
  const n = seq.vertexCount;
  const vf = n * seq.frameCount;
  const spread = spreadOf(seq.positions, n);
  for (const profile of args.profiles) {
    const label = profile === 'default' ? name : `${name}, ${profile}`;
    const dmc = join(out, `${name}.${profile}.dmc`);
    say(`${label}: dynmesh encode --profile ${profile} --order full`);
    cargo('run', '--release', '-q', '-p', 'dynmesh-cli', '--', 'encode', pc2, '-o', dmc, '--profile', profile, '--order', 'full');
    const dmcBytes = readFileSync(dmc);
    const decoded = dm.decode(dmcBytes);
    if (decoded.info.vertexCount !== n || decoded.frames.length !== seq.frameCount) throw new Error(`${dmc}: decodes to ${decoded.info.vertexCount} x ${decoded.frames.length}, not ${n} x ${seq.frameCount}`);
    const dmKg = kg(seq.positions, (i) => decoded.frames[Math.floor(i / (3 * n))][i % (3 * n)], spread);
    const info = JSON.parse(run(join(root, 'target', 'release', 'dynmesh'), ['info', dmc, '--json'])).dmc;

    say(`${label}: meshopt step for KG ${dmKg.toFixed(4)}, ship-grade coding`);
    const step = matchStep(seq.positions, dmKg, spread);
    const ship = encodeShipGrade(seq.positions, n, tris, step, { MeshoptEncoder, zstdCompress });
    const framesPath = join(out, `${name}.${profile}.meshopt-zstd`);
    writeFileSync(framesPath, ship.frames);
    // decoded in Node: the error in the input's vertex order, and the last frame
    const all = new Float32Array(seq.positions.length);
    const last = new Float32Array(n * 3);
    decodeShipGrade(ship.frames, ship.meta, { MeshoptDecoder, zstdDecompress }, last, (t, f) => {
      for (let v = 0; v < n; v++) for (let k = 0; k < 3; k++) all[(f * n + v) * 3 + k] = t[ship.remap[v] * 3 + k];
    });
    const moKg = kg(seq.positions, (i) => all[i], spread);
    if (Math.abs(moKg - dmKg) > 0.01 * dmKg) throw new Error(`${label}: meshopt's KG ${moKg} is not dynmesh's ${dmKg}`);
    prepared.push({
      name: label, profile, n, frames: seq.frameCount, vf, dmc, framesPath, meta: ship.meta,
      sizes: { dmc: dmcBytes.length, dmcFrames: info.bytes_frames, meshoptFrames: ship.frames.length, meshoptIndices: ship.indices.length },
      kg: { dynmesh: dmKg, meshopt: moKg },
      steps: { dynmesh: info.step, meshopt: step },
      lastFrame: { dynmesh: checksum(decoded.frames[decoded.frames.length - 1]), meshopt: checksum(last) },
    });
  }
}

say(`Chromium: ${args.reps} decodes of each, alternating`);
const server = await serve(root);
const browser = await launchChromium();
let userAgent;
try {
  const page = await browser.newPage();
  const errors = [];
  page.on('pageerror', (e) => errors.push(e.message));
  await page.goto(`${server.url}bench/web/index.html`);
  await page.waitForFunction(() => window.bench !== undefined || document.getElementById('log').textContent !== 'loading');
  if (errors.length || !(await page.evaluate(() => window.bench !== undefined))) throw new Error(`the bench page failed: ${errors.join('; ')}`);
  for (const p of prepared) {
    const native = () => {
      say(`${p.name}: native, dynmesh-bench --decode`);
      const line = cargo('run', '--release', '-q', '-p', 'dynmesh-bench', '--', '--decode', p.dmc);
      const m = line.match(/([\d.]+) M vertex-frames\/s/);
      if (!m) throw new Error(`dynmesh-bench printed no throughput: ${line}`);
      return Number(m[1]);
    };
    // three blocks of browser decodes between four native runs, so that both see the
    // machine's load alike
    const nativeRuns = [native()];
    const times = { dynmesh: [], meshopt: [], zstd: [] };
    let warmupRounds = 0;
    for (let block = 0; block < 3; block++) {
      say(`${p.name}: in Chromium (${block + 1} of 3)`);
      const r = await page.evaluate((a) => window.bench.run(a), {
        dmc: relative(root, p.dmc), frames: relative(root, p.framesPath), meta: p.meta,
        reps: Math.ceil(args.reps / 3), warmup: block === 0 ? args.warmup : 0,
      });
      for (const codec of ['dynmesh', 'meshopt']) {
        if (r.lastFrame[codec] !== p.lastFrame[codec]) throw new Error(`${p.name}: ${codec}'s last frame in Chromium differs from Node's`);
      }
      userAgent = r.userAgent;
      warmupRounds += r.warmupRounds;
      for (const k of Object.keys(times)) times[k].push(...r.times[k]);
      nativeRuns.push(native());
    }
    const withoutZstd = times.meshopt.map((t, i) => t - times.zstd[i]);
    p.browser = { dynmesh: median(times.dynmesh), meshopt: median(times.meshopt), meshoptWithoutZstd: median(withoutZstd), times, warmupRounds };
    p.nativeRuns = nativeRuns;
    p.native = median(nativeRuns);
  }
} finally {
  await browser.close();
  await server.close();
}

const mvf = (vf, s) => vf / s / 1e6;
const bpvf = (bytes, vf) => (bytes * 8) / vf;
const rows = prepared.map((p) => {
  const wasm = mvf(p.vf, p.browser.dynmesh);
  const mo = mvf(p.vf, p.browser.meshopt);
  const moNoZstd = mvf(p.vf, p.browser.meshoptWithoutZstd);
  const moBytes = p.sizes.meshoptFrames + p.sizes.meshoptIndices;
  return {
    sequence: p.name, profile: p.profile, vertices: p.n, frames: p.frames,
    kg: p.kg, steps: p.steps,
    bytes: { dynmesh: p.sizes.dmc, dynmeshFrames: p.sizes.dmcFrames, meshopt: moBytes, meshoptFrames: p.sizes.meshoptFrames, meshoptIndices: p.sizes.meshoptIndices },
    bpvf: { dynmesh: bpvf(p.sizes.dmc, p.vf), meshopt: bpvf(moBytes, p.vf) },
    mvfPerSecond: { dynmeshWasm: wasm, meshoptJs: mo, meshoptJsWithoutZstd: moNoZstd, dynmeshNative: p.native, dynmeshNativeRuns: p.nativeRuns },
    wasmOverNative: wasm / p.native,
    // 30 frames a second in a quarter of one core: throughput / 120 vertices
    verticesAt30fpsQuarterCore: { dynmesh: Math.floor((wasm * 1e6) / 120), meshopt: Math.floor((mo * 1e6) / 120) },
    seconds: p.browser.times,
    warmupRounds: p.browser.warmupRounds,
    meshoptMeta: p.meta,
  };
});

const f = (x, d = 2) => x.toFixed(d);
const loadAverage = loadavg().map((x) => x.toFixed(1)).join(' ');
console.log(`\nChromium ${userAgent?.match(/Chrome\/[\d.]+/)?.[0] ?? ''}, medians of ${3 * Math.ceil(args.reps / 3)} whole decodes, M vertex-frames/s; load average ${loadAverage}\n`);
console.log('| sequence | V × F | KG dynmesh / meshopt | dynmesh wasm | meshopt+zstd JS (without zstd) | dynmesh native | wasm / native | dynmesh bytes (bpvf) | meshopt+zstd bytes (bpvf) | largest mesh at 30 fps in ¼ core, dynmesh / meshopt |');
console.log('|---|---|---|---|---|---|---|---|---|---|');
for (const r of rows) {
  console.log(`| ${r.sequence} | ${r.vertices} × ${r.frames} | ${f(r.kg.dynmesh, 3)} / ${f(r.kg.meshopt, 3)} | ${f(r.mvfPerSecond.dynmeshWasm)} | ${f(r.mvfPerSecond.meshoptJs)} (${f(r.mvfPerSecond.meshoptJsWithoutZstd)}) | ${f(r.mvfPerSecond.dynmeshNative, 1)} | ${f(r.wasmOverNative)} | ${r.bytes.dynmesh} (${f(r.bpvf.dynmesh)}) | ${r.bytes.meshopt} (${f(r.bpvf.meshopt)}) | ${r.verticesAt30fpsQuarterCore.dynmesh.toLocaleString('en')} / ${r.verticesAt30fpsQuarterCore.meshopt.toLocaleString('en')} |`);
}
writeFileSync(args.json, `${JSON.stringify({ userAgent, reps: args.reps, warmupSeconds: args.warmup, loadAverage: { before: loadBefore, after: loadavg() }, cpu: cpus()[0]?.model, rows }, null, 2)}\n`);
console.log(`\n${relative(process.cwd(), args.json) || args.json}`);
