#!/usr/bin/env python3
"""Transform coding across frames against the codec's predictive scheme: a first oracle.

Usage (numpy only; reads the datasets read-only, writes only stdout):
    python bench/transform_oracle.py [SEQ ...]          (from the project root)
SEQ default: gall_dog gall_dance gall_handstand.

Both from the original positions, 3 x the zero-order entropy of residuals rounded to
diag / 2^b, averaged over the F frames (bits a vertex and frame); the transform is
orthonormal, so the same step gives the same squared error.
  predictive  frame 0 by the mean of the vertex's parallelograms, frames 1 and later by
              mvrot (the coded neighbours' mean + the Kabsch-rotated offset), as the codec
  DCT + mean  each vertex's F positions through an orthonormal DCT-II; coefficient 0 (the
              mean shape) predicted by the mean parallelogram, the others by the coded
              neighbours' mean of the same coefficient
  DCT + pg    the same with every coefficient predicted by the mean parallelogram
"""
import os, sys
import numpy as np
sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import predictor_oracle as po

SEQS = ['gall_dog', 'gall_dance', 'gall_handstand']


def dct_matrix(T):
    n = np.arange(T)
    M = np.cos(np.pi * (n[None, :] + 0.5) * n[:, None] / T) * np.sqrt(2.0 / T)
    M[0] /= np.sqrt(2.0)
    return M


def analyse(name, P, tris):
    T, nv, _ = P.shape
    g = po.build(nv, tris)
    sel = g['nN'] >= 1
    diag = float(np.linalg.norm(P.reshape(-1, 3).max(0) - P.reshape(-1, 3).min(0)))
    MN, PG = g['MN'], g['PG']
    predictive = [(P[0] - PG(P[0]))[sel]]
    for t in range(1, T):
        R = po.kabsch(P[t - 1][g['Sidx']], P[t][g['Sidx']], g['W'])[0]
        predictive.append((P[t] - MN(P[t]) - po.rot(R, P[t - 1] - MN(P[t - 1])))[sel])
    C = np.einsum('kt,tvc->kvc', dct_matrix(T), P)
    by_mean = [(C[0] - PG(C[0]))[sel]] + [(C[k] - MN(C[k]))[sel] for k in range(1, T)]
    by_pg = [(C[k] - PG(C[k]))[sel] for k in range(T)]
    out = []
    for b in (12, 15):
        s = diag / 2 ** b
        h = [np.mean([3 * po.qent(r, s) for r in rs]) for rs in (predictive, by_mean, by_pg)]
        out.append('%d bits: predictive %.2f, DCT + mean %.2f, DCT + pg %.2f' % (b, *h))
    print(name + ': ' + '; '.join(out), flush=True)


if __name__ == '__main__':
    po.run_each(analyse, sys.argv[1:], SEQS)
