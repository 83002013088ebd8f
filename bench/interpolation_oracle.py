#!/usr/bin/env python3
"""How much could a layered (coarse-to-fine) vertex order gain? An optimistic bound.

Usage (numpy only; reads the datasets read-only, writes only stdout):
    python bench/interpolation_oracle.py [SEQ ...]        (from the project root)
SEQ default: gall_dog gall_dance gall_handstand houdini_vellum_ssdr cow_elastic_cowheavy
lowpoly_cat_run (folders of ../shared/datasets, read as bench/predictor_oracle.py reads them).

In the codec's breadth-first order a vertex is predicted from its *coded* neighbours, which
lie on one side of it. A layered order predicts the vertices of each finer level from a
coarser level that surrounds them. This script predicts EVERY vertex as if its whole
neighbourhood were decoded (no causal order can do that for all vertices, so it bounds any
layered order from above), all from the original positions (no quantisation feedback):
  rot(coded)  mvrot-style: mean of the coded neighbours at t + R (P_t-1(v) - that mean at t-1),
              R the Kabsch rotation of the coded rotation support (bench/predictor_oracle.py)
  1-ring rot  the same with all neighbours, R fitted over the 1- and 2-ring (up to 16 vertices)
  LS          least-squares weights (fitted per frame on the frame itself) over 1-ring rot and
              five more non-causal predictions: the rotated 2-ring mean, mvavg over the 1-ring,
              the 1-ring mean, the 2-ring mean, the mean parallelogram
Figures: 3 x the zero-order entropy of the residuals rounded to diag / 2^b, bits per vertex and
frame, frames 1 and later. Order-0 savings overstate what the context coder gains (about half,
docs/results/beyond-the-paper.md, session 7).
"""
import os, sys
import numpy as np
sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import predictor_oracle as po

SEQS = ['gall_dog', 'gall_dance', 'gall_handstand', 'houdini_vellum_ssdr', 'cow_elastic_cowheavy',
        'lowpoly_cat_run']


def analyse(name, P, tris):
    T, nv, _ = P.shape
    g = po.build(nv, tris)
    diag = float(np.linalg.norm(P.reshape(-1, 3).max(0) - P.reshape(-1, 3).min(0)))
    MN, MA, sel = g['MN'], g['MA'], g['nN'] >= 1
    adj = [set(a) for a in g['adj']]
    ring2 = [sorted(set(u for w in adj[v] for u in adj[w]) - adj[v] - {v}) for v in range(nv)]
    adj = g['adj']
    M2 = po.Op([v for v in range(nv) for _ in ring2[v]], [u for v in range(nv) for u in ring2[v]],
               [1.0 / len(ring2[v]) for v in range(nv) for _ in ring2[v]], nv)
    K = po.KS
    Sidx = np.tile(np.arange(nv)[:, None], (1, K)); W = np.zeros((nv, K))
    for v in range(nv):
        S = (adj[v] + ring2[v])[:K]; Sidx[v, :len(S)] = S; W[v, :len(S)] = 1
    E = {k: [] for k in ('rot', 'ring', 'ls')}
    for t in range(1, T):
        Xp, Xc = P[t - 1], P[t]
        R = po.kabsch(Xp[g['Sidx']], Xc[g['Sidx']], g['W'])[0]
        Ra = po.kabsch(Xp[Sidx], Xc[Sidx], W)[0]
        rot = MN(Xc) + po.rot(R, Xp - MN(Xp))
        ring = MA(Xc) + po.rot(Ra, Xp - MA(Xp))
        feats = [M2(Xc) + po.rot(Ra, Xp - M2(Xp)), MA(Xc) + Xp - MA(Xp), MA(Xc), M2(Xc), g['PG'](Xc)]
        y = (Xc - ring).reshape(-1)
        X = np.stack([(f - ring).reshape(-1) for f in feats], 1)
        w = np.linalg.lstsq(X, y, rcond=None)[0]
        E['rot'].append((Xc - rot)[sel]); E['ring'].append((Xc - ring)[sel])
        E['ls'].append((y - X @ w).reshape(nv, 3)[sel])
    out = []
    for b in (12, 15):
        s = diag / 2 ** b
        h = {k: 3 * po.qent(np.concatenate(v), s) for k, v in E.items()}
        out.append('%d bits: rot(coded) %.2f, 1-ring rot %.2f, LS %.2f (saves %.2f)'
                   % (b, h['rot'], h['ring'], h['ls'], h['rot'] - h['ls']))
    print(name + ': ' + '; '.join(out), flush=True)


if __name__ == '__main__':
    po.run_each(analyse, sys.argv[1:], SEQS)
