#!/usr/bin/env python3
"""Single predictors against per-vertex choices among them, with the choice sent (session 9).

Usage (numpy only; reads the datasets read-only, writes only stdout):
    python bench/switch_oracle.py [SEQ ...]        (from the project root)
SEQ default: the gall captures, cow, houdini, the lowpoly cat, the chicken and dance (folders of
../shared/datasets, read as bench/predictor_oracle.py reads them).

Predictions of frame t >= 2 from the original positions (breadth-first order, MN = mean of the
coded neighbours, PG = mean of the vertex's parallelograms with coded corners, else MN, R = the
Kabsch rotation of bench/predictor_oracle.py, d_k = P_t-k - MN P_t-k):
  rot      MN_t + R d1                     (mvrot)
  mvavg    MN_t + d1
  mvavg2   MN_t + 2 d1 - d2                (full second order; the codec's weighs it 3/4)
  rotmv2   MN_t + R (2 d1 - d2)
  elprot   PG_t + R (P_t-1 - PG_t-1)       (a rotated Lorenzo predictor over all parallelograms)
  pg       PG_t                            (spatial)
"single": 3 x the zero-order entropy of each one's residuals rounded to diag / 2^b, bits per
vertex and frame. A choice among K of them: each vertex takes the one with the smallest cost
proxy sum_axes (2 log2(1 + |q|) + [q != 0]); figures are H0 of the chosen residuals + H0 of the
choices (what sending the choice would cost, order-0) against the best single one.
"""
import os, sys
import numpy as np
sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import predictor_oracle as po

SEQS = ['gall_dog', 'gall_dance', 'gall_handstand', 'cow_elastic_cowheavy', 'houdini_vellum_ssdr',
        'lowpoly_cat_run', 'chicken_crossing', 'dance_briceno']
SETS = [('rot', 'mvavg2'), ('rot', 'elprot'), ('rot', 'mvavg2', 'elprot', 'rotmv2')]


def analyse(name, P, tris):
    T, nv, _ = P.shape
    g = po.build(nv, tris)
    diag = float(np.linalg.norm(P.reshape(-1, 3).max(0) - P.reshape(-1, 3).min(0)))
    MN, PG, sel = g['MN'], g['PG'], g['nN'] >= 1
    E = {}
    for t in range(2, T):
        X2, Xp, Xc = P[t - 2], P[t - 1], P[t]
        R = po.kabsch(Xp[g['Sidx']], Xc[g['Sidx']], g['W'])[0]
        d1, d2 = Xp - MN(Xp), X2 - MN(X2)
        preds = dict(rot=MN(Xc) + po.rot(R, d1), mvavg=MN(Xc) + d1, mvavg2=MN(Xc) + 2 * d1 - d2,
                     rotmv2=MN(Xc) + po.rot(R, 2 * d1 - d2), elprot=PG(Xc) + po.rot(R, Xp - PG(Xp)),
                     pg=PG(Xc))
        for k, p in preds.items():
            E.setdefault(k, []).append((Xc - p)[sel])
    out = []
    for b in (12, 15):
        s = diag / 2 ** b
        Q = {k: np.rint(np.concatenate(v) / s) for k, v in E.items()}
        h = {k: 3 * po.qent(v * s, s) for k, v in Q.items()}
        best = min(h, key=h.get)
        out.append('%d bits single: ' % b + ', '.join('%s %.2f' % kv for kv in sorted(h.items(), key=lambda kv: kv[1])))
        cost = {k: (2 * np.log2(1 + np.abs(v)) + (v != 0)).sum(1) for k, v in Q.items()}
        for keys in SETS:
            ch = np.stack([cost[k] for k in keys], 1).argmin(1)
            chosen = np.stack([Q[k] for k in keys], 1)[np.arange(len(ch)), ch]
            hq = 3 * po.qent(chosen * s, s)
            _, cnt = np.unique(ch, return_counts=True)
            p = cnt / cnt.sum()
            hc = float(-(p * np.log2(p)).sum())
            out.append('%d bits %s: %.2f + %.2f = %.2f against %s %.2f'
                       % (b, ' or '.join(keys), hq, hc, hq + hc, best, h[best]))
    print(name + '\n' + '\n'.join('  ' + o for o in out), flush=True)


if __name__ == '__main__':
    po.run_each(analyse, sys.argv[1:], SEQS)
