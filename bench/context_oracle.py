#!/usr/bin/env python3
"""Would geometric quantities make better residual contexts? A simulation of the token cost.

Usage (numpy only; reads the datasets read-only, writes only stdout):
    python bench/context_oracle.py BITS [SEQ ...]          (from the project root)
SEQ default: houdini_vellum_ssdr cow_elastic_cowheavy gall_dog lowpoly_cat_run.

Residuals: mvrot-style prediction (bench/predictor_oracle.py's Kabsch rotation of the coded
support) from the original positions, rounded to diag / 2^BITS, frames 1 and later, in
breadth-first order. Contexts as the codec's rANS residual coding forms them (spec
residuals-rans.md; the activity of the coded neighbours' magnitudes with the previous axis,
7 levels, times 5 levels of the vertex's previous-frame magnitude, per axis). Token cost:
adaptive counts like the coder's (start 1, +32 a symbol, halved above 8192). Each candidate
splits every context in 2 or 3 by the quantiles of a per-vertex quantity, in steps:
  rotcorr    |R d - d|, how far the rotation moves the vertex's offset d from its neighbours
  procrustes the RMS residual of the support after its best rotation (non-rigid motion)
  offset     |d|, the local edge scale
  motion     the neighbours' mean motion from t-1 to t
Printed: the change of the estimated total (tokens + signs + escape bits); below 0 pays.
"""
import math, os, sys
import numpy as np
sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import predictor_oracle as po

SEQS = ['houdini_vellum_ssdr', 'cow_elastic_cowheavy', 'gall_dog', 'lowpoly_cat_run']


def adaptive_bits(models, tokens, nmodels, ntok=16):
    counts = [[1] * ntok for _ in range(nmodels)]
    tot = [ntok] * nmodels
    bits = 0.0
    for m, s in zip(models.tolist(), tokens.tolist()):
        c = counts[m]
        bits += math.log2(tot[m] / c[s])
        c[s] += 32; tot[m] += 32
        if tot[m] > 8192:
            for j in range(ntok):
                c[j] = (c[j] + 1) // 2
            tot[m] = sum(c)
    return bits


def bitlen(x):
    out = np.zeros(x.shape, np.int64); y = x.copy()
    while (y > 0).any():
        out += y > 0; y = y >> 1
    return out


def analyse(name, P, tris, b):
    T, nv, _ = P.shape
    g = po.build(nv, tris)
    order = np.argsort(g['pos'])                               # build()'s breadth-first order
    MN, n = g['MN'], g['nN']
    diag = float(np.linalg.norm(P.reshape(-1, 3).max(0) - P.reshape(-1, 3).min(0)))
    step = diag / 2 ** b
    res, feats = [], []
    for t in range(1, T):
        Xp, Xc = P[t - 1], P[t]
        A, B, W = Xp[g['Sidx']], Xc[g['Sidx']], g['W']
        R, _, _, _, ma, mb = po.kabsch(A, B, W)
        d = Xp - MN(Xp); now = MN(Xc)
        res.append(np.rint((Xc - now - po.rot(R, d)) / step).astype(np.int64))
        ns = np.maximum(W.sum(1), 1)
        Ac = (A - ma[:, None]) * W[..., None]; Bc = (B - mb[:, None]) * W[..., None]
        E = ((Bc - np.einsum('nij,nkj->nki', R, Ac)) ** 2).sum((1, 2)) / ns
        feats.append(np.stack([np.linalg.norm(po.rot(R, d) - d, axis=1), np.sqrt(E),
                               np.linalg.norm(d, axis=1), np.linalg.norm(now - MN(Xp), axis=1)], 1) / step)
    mag = np.minimum(np.abs(np.stack(res)), 65535)
    N = g['N']
    rows = np.repeat(np.arange(nv), [len(x) for x in N]); cols = np.array([u for x in N for u in x], np.int64)
    models, tokens, fv = [], [], []
    for t in range(T - 1):
        m = mag[t]; p = mag[t - 1] if t > 0 else np.zeros_like(m)
        sums = np.stack([np.bincount(rows, m[cols, a], nv) for a in range(3)], 1).astype(np.int64)
        act = np.stack([np.where(n > 0, 2 * sums[:, 0] // np.maximum(n, 1), 2 * p[:, 0]),
                        np.where(n > 0, (2 * sums[:, 1] + 2 * m[:, 0]) // (n + 1), 2 * p[:, 1]),
                        np.where(n > 0, (2 * sums[:, 2] + 2 * m[:, 1]) // (n + 1), 2 * p[:, 2])], 1)
        mod = (np.arange(3)[None, :] * 7 + np.minimum(bitlen(act), 6)) * 5 + np.minimum(bitlen(p), 4)
        models.append(mod[order]); tokens.append(np.minimum(m, 15)[order])
        fv.append(np.repeat(feats[t][order][:, None, :], 3, 1))
    models = np.concatenate(models).reshape(-1); tokens = np.concatenate(tokens).reshape(-1)
    fv = np.concatenate(fv).reshape(-1, 4)
    mm = mag.reshape(-1); esc = mm[mm >= 15]
    other = (tokens > 0).sum() + (2 * np.floor(np.log2(esc - 15 + 1))).sum() + 3.0 * len(esc)
    base = adaptive_bits(models, tokens, 105)
    total = base + other
    out = ['%s, %d bits: about %.3f bits a vertex and frame;' % (name, b, total / ((T - 1) * nv))]
    for fi, fname in enumerate(['rotcorr', 'procrustes', 'offset', 'motion']):
        for L in (2, 3):
            lev = np.searchsorted(np.quantile(fv[:, fi], [i / L for i in range(1, L)]), fv[:, fi])
            out.append('%s/%d %+.2f%%' % (fname, L, 100 * (adaptive_bits(models * L + lev, tokens, 105 * L) - base) / total))
    print(' '.join(out), flush=True)


if __name__ == '__main__':
    if len(sys.argv) < 2:
        sys.exit(__doc__)
    po.run_each(analyse, sys.argv[2:], SEQS, int(sys.argv[1]))
