// The WebAssembly decoder against the native one on every shared sequence
// (../shared/datasets beside the repository): each is encoded by the `dynmesh` CLI in the
// default and the fast profile, decoded natively to PC2 and by the wasm module, and the
// float32 bits of every frame must be the same. Without the data sets the test says so
// and skips; with CI=true their absence is a failure. Needs target/release/dynmesh (the
// release test stage of scripts/test.sh builds it) and the wasm module.
import { test } from 'node:test';
import assert from 'node:assert/strict';
import { execFileSync } from 'node:child_process';
import { existsSync, mkdtempSync, readFileSync, rmSync } from 'node:fs';
import { tmpdir } from 'node:os';
import { fileURLToPath } from 'node:url';
import { dirname, join } from 'node:path';
import { load } from '../dynmesh-wasm.mjs';

const root = join(dirname(fileURLToPath(import.meta.url)), '..', '..');
const datasets = join(root, '..', 'shared', 'datasets');
const cli = join(root, 'target', 'release', 'dynmesh');
const wasmPath = join(root, 'target', 'wasm32-unknown-unknown', 'wasm', 'dynmesh_wasm.wasm');

// the per-frame shared sequences (as crates/dynmesh-cli/tests/common.rs lists them)
const SEQUENCES = [
  'chicken_crossing',
  'cow_elastic_cowheavy',
  'dance_briceno',
  'dembones_bone_alembic',
  'houdini_vellum_ssdr',
  'horse_gallop_sumner/original',
  'gall_dance/original',
  'gall_dog/original',
  'gall_handstand/original',
  'lowpoly_cat_run/original/animation',
  'walking_cat_depraz/original/OBJ',
];

const missing = [datasets, cli].filter((p) => !existsSync(p));
const skip = missing.length > 0 && process.env.CI !== 'true' ? `not found: ${missing.join(', ')}` : false;

test('every shared sequence decodes in wasm to the native decoder\'s float32 bits', { skip }, async () => {
  assert.deepEqual(missing, [], `missing under CI=true: ${missing.join(', ')}`);
  const dm = await load(readFileSync(wasmPath));
  const dir = mkdtempSync(join(tmpdir(), 'dynmesh-shared-'));
  try {
    for (const rel of SEQUENCES) {
      for (const profile of ['default', 'fast']) {
        const what = `${rel} (${profile})`;
        const dmc = join(dir, 'a.dmc');
        const pc2 = join(dir, 'a.pc2');
        execFileSync(cli, ['encode', join(datasets, rel), '-o', dmc, '--profile', profile], { stdio: 'pipe' });
        execFileSync(cli, ['decode', dmc, '-o', pc2, '--threads', '1'], { stdio: 'pipe' });
        // PC2: a 32-byte header, then every frame's float32 x y z
        const native = readFileSync(pc2).subarray(32);
        const d = new dm.SeekDecoder(readFileSync(dmc));
        try {
          const n = d.frameLength;
          assert.equal(native.length, d.info.frameCount * n * 4, `${what}: PC2 size`);
          const frame = new Float32Array(n);
          for (let f = 0; f < d.info.frameCount; f++) {
            d.decodeFrame(f, frame);
            const bytes = Buffer.from(frame.buffer, frame.byteOffset, n * 4);
            const at = f * n * 4;
            assert.ok(bytes.equals(native.subarray(at, at + n * 4)), `${what}: frame ${f} differs`);
          }
        } finally {
          d.free();
        }
      }
    }
  } finally {
    rmSync(dir, { recursive: true, force: true });
  }
});
