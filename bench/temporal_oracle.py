#!/usr/bin/env python3
"""Does a vertex's last residual predict its next one? An open-loop estimate (session 9, idea 9).

Usage (numpy only; reads the datasets read-only, writes only stdout):
    python bench/temporal_oracle.py [SEQ ...]        (from the project root)
SEQ default: gall_dog gall_dance cow_elastic_cowheavy houdini_vellum_ssdr lowpoly_cat_run
chicken_crossing dance_briceno (folders of ../shared/datasets, read as bench/predictor_oracle.py
reads them).

e_t(v) = P_t(v) - pred_rot(v), the rotation-compensated mvavg residual of bench/predictor_oracle.py
(original positions, breadth-first order, frames t >= 2). It is regressed, pooled over axes,
vertices and frames, on
  temporal   e_t-1(v), the same vertex's residual in the previous frame
  neighbour  the mean of e_t over the vertex's coded neighbours (what residual coding 3 takes off)
  both       the two together (least squares)
Figures: the weights and 3 x (H0(e) - H0(e - fit)) at step diag / 2^15, bits per vertex and frame.
Order-0 savings overstate what the context coder gains (about half, docs/results/beyond-the-paper.md,
session 7).
"""
import os, sys
import numpy as np
sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import predictor_oracle as po

SEQS = ['gall_dog', 'gall_dance', 'cow_elastic_cowheavy', 'houdini_vellum_ssdr', 'lowpoly_cat_run',
        'chicken_crossing', 'dance_briceno']
BITS = 15


def analyse(name, P, tris):
    T, nv, _ = P.shape
    g = po.build(nv, tris)
    MN, sel = g['MN'], g['nN'] >= 1
    diag = float(np.linalg.norm(P.reshape(-1, 3).max(0) - P.reshape(-1, 3).min(0)))
    step = diag / 2 ** BITS
    prev_e, now, last, nbr = None, [], [], []
    for t in range(1, T):
        Xp, Xc = P[t - 1], P[t]
        R = po.kabsch(Xp[g['Sidx']], Xc[g['Sidx']], g['W'])[0]
        e = Xc - MN(Xc) - po.rot(R, Xp - MN(Xp))
        if prev_e is not None:
            now.append(e[sel]); last.append(prev_e[sel]); nbr.append(MN(e)[sel])
        prev_e = e
    A, B, C = (np.concatenate(x).reshape(-1) for x in (now, last, nbr))
    h0 = po.qent(A, step)

    def saving(X):
        X = X.reshape(len(A), -1)
        w = np.linalg.lstsq(X, A, rcond=None)[0]
        return w, 3 * (h0 - po.qent(A - X @ w, step))
    (wt,), st = saving(B)
    (wn,), sn = saving(C)
    wb, sb = saving(np.stack([B, C], 1))
    print('%s: temporal w %.2f saves %.2f; neighbour w %.2f saves %.2f; both w %.2f %.2f saves %.2f'
          % (name, wt, st, wn, sn, wb[0], wb[1], sb), flush=True)


if __name__ == '__main__':
    po.run_each(analyse, sys.argv[1:], SEQS)
