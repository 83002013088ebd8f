// The Node.js worker thread that decodes for dynmesh.mjs:
// new DynmeshWorker({ wasm, createWorker: () => new Worker(new URL('./dynmesh-node-worker.mjs', import.meta.url)) })
// with Worker from node:worker_threads.
import { parentPort } from 'node:worker_threads';
import { serve } from './worker-core.mjs';

serve(parentPort);
