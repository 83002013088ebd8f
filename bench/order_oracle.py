#!/usr/bin/env python3
"""Does a coding order that surrounds each vertex better pay? An open-loop estimate.

Usage (numpy only; reads the datasets read-only, writes only stdout):
    python bench/order_oracle.py [SEQ ...]        (from the project root)
SEQ default: the sequences of bench/interpolation_oracle.py plus chicken_crossing and dance_briceno
(folders of ../shared/datasets, read as bench/predictor_oracle.py reads them).

The codec visits the vertices breadth first, so a vertex is predicted from the neighbours coded
before it, about half of its ring. This script compares that order with greedy orders that code
next the frontier vertex with the most coded neighbours (ties: the one reached first), so that
more of each ring is known when a vertex is predicted:
  bfs      breadth first (per component, from the lowest index)
  most     the frontier vertex with the most coded neighbours
  share    the frontier vertex with the largest share of its ring coded
Predictions, from the original positions (no quantisation feedback):
  mvavg    mean of the coded neighbours at t + (P_t-1(v) - that mean at t-1)
  rot      the same with the offset turned by the Kabsch rotation of the rotation support
           (bench/predictor_oracle.py)
Figures: 3 x the zero-order entropy of the residuals rounded to diag / 2^b, bits per vertex and
frame, frames 1 and later, all vertices with a coded neighbour; and the mean number of coded
neighbours. Order-0 savings overstate what the context coder gains (about half,
docs/results/beyond-the-paper.md, session 7).
"""
import heapq, os, sys
import numpy as np
sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import predictor_oracle as po

SEQS = ['gall_dog', 'gall_dance', 'gall_handstand', 'houdini_vellum_ssdr', 'cow_elastic_cowheavy',
        'lowpoly_cat_run', 'chicken_crossing', 'dance_briceno']


def greedy_positions(adj, key):
    """positions of a greedy order: per component from its lowest vertex, next the frontier vertex
    with the largest key(coded neighbours, valence), ties to the one reached first"""
    nv = len(adj)
    pos, coded, reached = -np.ones(nv, np.int64), np.zeros(nv, np.int64), {}
    k, tick = 0, 0
    for s in range(nv):
        if pos[s] >= 0:
            continue
        heap = [(0.0, tick, s)]; reached[s] = tick; tick += 1
        while heap:
            negkey, t, v = heapq.heappop(heap)
            if pos[v] >= 0 or negkey != -key(coded[v], len(adj[v])):
                continue                                  # coded, or a stale entry
            pos[v] = k; k += 1
            for w in adj[v]:
                if pos[w] < 0:
                    coded[w] += 1
                    if w not in reached:
                        reached[w] = tick; tick += 1
                    heapq.heappush(heap, (-key(coded[w], len(adj[w])), reached[w], w))
    return pos


ORDERS = {
    'bfs': po.bfs_positions,
    'most': lambda adj: greedy_positions(adj, lambda c, n: float(c)),
    'share': lambda adj: greedy_positions(adj, lambda c, n: c / max(n, 1)),
}


def analyse(name, P, tris):
    T, nv, _ = P.shape
    diag = float(np.linalg.norm(P.reshape(-1, 3).max(0) - P.reshape(-1, 3).min(0)))
    rows = []
    for oname, order in ORDERS.items():
        g = po.build(nv, tris, order)
        MN, sel = g['MN'], g['nN'] >= 1
        E = {'mvavg': [], 'rot': []}
        for t in range(1, T):
            Xp, Xc = P[t - 1], P[t]
            R = po.kabsch(Xp[g['Sidx']], Xc[g['Sidx']], g['W'])[0]
            E['mvavg'].append((Xc - MN(Xc) - (Xp - MN(Xp)))[sel])
            E['rot'].append((Xc - MN(Xc) - po.rot(R, Xp - MN(Xp)))[sel])
        h = {(k, b): 3 * po.qent(np.concatenate(v), diag / 2 ** b) for k, v in E.items() for b in (12, 15)}
        rows.append('%s (n %.2f): mvavg %.2f / %.2f, rot %.2f / %.2f'
                    % (oname, g['nN'][sel].mean(), h['mvavg', 12], h['mvavg', 15], h['rot', 12], h['rot', 15]))
    print(name + ' [12 / 15 bits]: ' + '; '.join(rows), flush=True)


if __name__ == '__main__':
    po.run_each(analyse, sys.argv[1:], SEQS)
