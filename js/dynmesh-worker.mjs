// The Web Worker that decodes for dynmesh.mjs (`new Worker(url, { type: 'module' })`).
import { serve } from './worker-core.mjs';

serve(self);
