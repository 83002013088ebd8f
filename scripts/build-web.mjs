// The second half of scripts/build-web.sh (which builds the wasm first): bundles the page
// (web/player.mjs with three.js) and the worker with esbuild, inlines them and the wasm
// into web/index.html, and stamps the result with a hash of every source web/SOURCES names.
import { createRequire } from 'node:module';
import { readFileSync, writeFileSync, mkdirSync, readdirSync, statSync } from 'node:fs';
import { join, dirname, relative } from 'node:path';
import { fileURLToPath } from 'node:url';

const root = join(dirname(fileURLToPath(import.meta.url)), '..');
const esbuild = createRequire(join(root, 'js', 'package.json'))('esbuild');

// 64-bit FNV-1a of a file's bytes with CRLF read as LF (a checkout's line endings do not
// count); the Rust test computes the same
function fnv(bytes) {
  let h = 0xcbf29ce484222325n;
  const prime = 0x100000001b3n;
  const mask = (1n << 64n) - 1n;
  for (let i = 0; i < bytes.length; i++) {
    if (bytes[i] === 0x0d && bytes[i + 1] === 0x0a) continue;
    h = ((h ^ BigInt(bytes[i])) * prime) & mask;
  }
  return h.toString(16).padStart(16, '0');
}

function sources() {
  const out = [];
  const walk = (p) => {
    if (statSync(p).isDirectory()) for (const n of readdirSync(p)) walk(join(p, n));
    else out.push(relative(root, p).split('\\').join('/'));
  };
  for (const line of readFileSync(join(root, 'web', 'SOURCES'), 'utf8').split('\n')) {
    const l = line.trim();
    if (l && !l.startsWith('#')) walk(join(root, l));
  }
  return [...new Set(out)].sort();
}

const bundle = async (entry) => {
  const r = await esbuild.build({
    entryPoints: [join(root, entry)],
    bundle: true,
    format: 'iife',
    platform: 'browser',
    target: 'es2022',
    minify: true,
    write: false,
    legalComments: 'none',
    nodePaths: [join(root, 'js', 'node_modules')],
    logOverride: { 'empty-import-meta': 'silent' },
  });
  return r.outputFiles[0].text;
};

const worker = await bundle('js/dynmesh-worker.mjs');
const page = await bundle('web/player.mjs');
const wasm = readFileSync(join(root, 'target', 'wasm32-unknown-unknown', 'wasm', 'dynmesh_wasm.wasm'));
const b64 = (b) => Buffer.from(b).toString('base64');
// a script's text may not hold "</script"; in JavaScript "<\/script" means the same
const script = (js) => `<script>${js.replace(/<\/script/gi, '<\\/script')}</script>`;

let html = readFileSync(join(root, 'web', 'index.html'), 'utf8');
html = html.replace(/<!--DYNMESH-DEV[\s\S]*?<!--\/DYNMESH-DEV-->\n?/, '');
const inline = [
  // `dynmesh demo` fills this element with a stream (base64) to open at start
  '<script id="dynmesh-data" type="application/octet-stream" data-name=""></script>',
  script(`globalThis.DYNMESH_INLINE={wasm:"${b64(wasm)}",worker:"${b64(worker)}"};`),
  script(page),
].join('\n');
if (!html.includes('<!--DYNMESH-INLINE-->')) throw new Error('web/index.html has no <!--DYNMESH-INLINE--> marker');
html = html.replace('<!--DYNMESH-INLINE-->', () => inline);
const stamp = sources().map((p) => `${fnv(readFileSync(join(root, p)))} ${p}`);
html = html.replace('<!doctype html>\n', () => `<!doctype html>\n<!-- dynmesh-web-sources (scripts/build-web.sh; FNV-1a 64 of each)\n${stamp.join('\n')}\n-->\n`);
mkdirSync(join(root, 'web', 'dist'), { recursive: true });
writeFileSync(join(root, 'web', 'dist', 'dynmesh-player.html'), html);
console.log(`web/dist/dynmesh-player.html: ${html.length} bytes (wasm ${wasm.length}, worker ${worker.length}, page ${page.length}), ${stamp.length} sources`);
