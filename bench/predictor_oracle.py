#!/usr/bin/env python3
"""Linear-refinement oracle on top of the rotation-compensated mvavg predictor ("mvrot").

Usage (numpy only; reads the datasets read-only, writes only stdout):
    python predictor_oracle.py [--datasets DIR] [--mode rot|cheap|both] [--test] [SEQ ...]
DIR defaults to ../shared/datasets relative to the current directory (the project root).
SEQ default: gall_dog gall_dance gall_handstand cow_elastic_cowheavy houdini_vellum_ssdr
lowpoly_cat_run; any other folder holding NAME.pc2 + NAME.obj also works. Missing ones are skipped.

Setup.  Vertices are coded in BFS order (per component, from the lowest index, neighbours ascending);
N(v) = the already-coded neighbours of v, mean_N P = their mean. Only vertices with |N(v)| >= 1 count.
  d_k      = P_{t-k}(v) - mean_N P_{t-k}              (offset of v from its coded neighbours k frames ago)
  R        = Kabsch rotation (det +1) of the rotation support S(v) from frame t-1 to t. S(v) = N(v)
             first (<= 16), then earlier-coded vertices adjacent to N(v), latest first, up to 16 in all;
             centred on the support's own means. R = I if |S| < 3 or the cross-covariance has rank <= 1.
  pred_rot = mean_N P_t + R d1                          (the baseline; mvavg is the same with R = I)
  PG       = mean over v's parallelograms a + b - c (face (v,a,b) with a, b coded; opposite face (a,b,c)
             with c coded), falling back to mean_N if v has none.
Refinement: target y = P_t(v) - pred_rot, regressors x_k = feature_k - pred_rot, ONE weight vector
shared by x, y, z and all vertices of a frame:  P_t ~ pred_rot + sum_k w_k x_k.  All lengths are in
units of the bounding-box diagonal of the whole sequence.
  oracle   weights least-squares fitted on frame t itself (an encoder can transmit them as side
           information: ~16 bits per weight per frame);  "oracleQ" = those weights rounded to 1/256
           and clipped to int16 (|w| < 128).
  causal   weights fitted on frame t-1 (decoder can redo it), ridge RIDGE * rows * I added to X^T X
           (the reconstruction noise of a diag/2^15 step would add about that);  "causalQ" = rounded.
Entropy saving H<b> = 3 * (H0(round(e_rot/s)) - H0(round(e/s))), s = diag/2^b, zero-order entropy of all
coordinates pooled, averaged over frames: bits/vertex/frame.  b(x) = 3 log2(RMS_rot / RMS_x).
Oracle figures use frames t >= 2, causal ones t >= 3, each against pred_rot on the same frames.
Originals (not reconstructions) are used throughout, so quantisation feedback is ignored.

Modes.  rot   : the 14 candidate features FEATS_ROT (some need a second Kabsch fit, the Procrustes
                scale or an affine fit) plus the raw position set B of oracle.py;
        cheap : only features that are cheap once R is known (FEATS_CHEAP).
"""
import argparse, itertools, os, re, struct, sys, time
from collections import deque
import numpy as np

SEQS = ['gall_dog', 'gall_dance', 'gall_handstand', 'cow_elastic_cowheavy', 'houdini_vellum_ssdr',
        'lowpoly_cat_run']
KS = 16                    # rotation support size
RIDGE = 2.0 ** -30 / 12    # (step15 / diag)^2 / 12
WQ = 256                   # weight quantisation 1/WQ
FEATS_ROT = {
    'mvavg': 'mn_t + d1',
    'rotd2': 'pred_rot + R (d1 - R2 d2)      (R2 = fit t-2 -> t-1)',
    'rotd2lit': 'pred_rot + R d1 - R2 d2',
    'mvavg2': 'mn_t + 2 d1 - d2',
    'pg_t': 'PG_t (parallelogram at t)',
    'mn_t': 'mean_N P_t',
    'rot02': 'mn_t + R02 d2                  (R02 = fit t-2 -> t)',
    'elprot': 'PG_t + R (P_t-1(v) - PG_t-1)',
    'srot': 'suppmean_t + R (P_t-1(v) - suppmean_t-1)',
    'sim': 'mn_t + s R d1                  (Procrustes scale s)',
    'aff': 'mn_t + A d1                    (LS affine map of the support)',
    'constvel': '2 P_t-1(v) - P_t-2(v)',
    'prev': 'P_t-1(v)',
    'rotlap': 'mn_t + R (MA_t-1 - mn_t-1)    (MA = mean of all neighbours)',
}
FEATS_B = ['B_MN_t', 'B_X1', 'B_MN1', 'B_PG_t', 'B_PG1', 'B_MA1', 'B_X2', 'B_MN2', 'B_PG2', 'B_MA2']
FEATS_CHEAP = {
    'mvavg': 'mn_t + d1',
    'mvavg2': 'mn_t + 2 d1 - d2',
    'rotmv2': 'mn_t + R (2 d1 - d2)           (current R on the extrapolated offset)',
    'elprot': 'PG_t + R (P_t-1(v) - PG_t-1)',
    'pg_t': 'PG_t',
    'mn_t': 'mean_N P_t',
}


# ------------------------------------------------------------------ readers
def natkey(s):
    return [int(t) if t.isdigit() else t for t in re.split(r'(\d+)', s)]


def read_off(path):
    toks = []
    with open(path) as f:
        for line in f:
            toks.extend(line.split('#', 1)[0].split())
    assert toks[0] == 'OFF', path
    nv, nf = int(toks[1]), int(toks[2])
    V = np.array(toks[4:4 + 3 * nv], dtype=np.float64).reshape(nv, 3)
    i, faces = 4 + 3 * nv, []
    for _ in range(nf):
        k = int(toks[i]); faces.append([int(x) for x in toks[i + 1:i + 1 + k]]); i += 1 + k
    return V, faces


def read_obj(path):
    vs, faces = [], []
    with open(path) as f:
        for line in f:
            p = line.split()
            if p and p[0] == 'v':
                vs.append([float(x) for x in p[1:4]])
            elif p and p[0] == 'f':
                idx = [int(q.split('/')[0]) for q in p[1:]]
                faces.append([j - 1 if j > 0 else len(vs) + j for j in idx])
    return np.array(vs, dtype=np.float64), faces


def read_pc2(path):
    data = open(path, 'rb').read()
    assert data[:12] == b'POINTCACHE2\0', path
    npts, = struct.unpack('<i', data[16:20]); ns, = struct.unpack('<i', data[28:32])
    return np.frombuffer(data, '<f4', ns * npts * 3, 32).reshape(ns, npts, 3).astype(np.float64)


def fan(faces):
    return np.array([(f[0], f[k], f[k + 1]) for f in faces for k in range(1, len(f) - 1)], np.int64)


def load(name, ds):
    """-> (P (T,nv,3), triangles), or None if no readable frames.  NAME.pc2 + NAME.obj if present,
    else one .off/.obj per frame in original/ or original/animation/ (same connectivity required)."""
    d = os.path.join(ds, name)
    pc2, obj = os.path.join(d, name + '.pc2'), os.path.join(d, name + '.obj')
    if os.path.isfile(pc2) and os.path.isfile(obj):
        P = read_pc2(pc2); V0, F = read_obj(obj)
        assert V0.shape[0] == P.shape[1], name
        return P, fan(F)
    readers = {'.off': read_off, '.obj': read_obj}
    for fd in (os.path.join(d, 'original'), os.path.join(d, 'original', 'animation')):
        files = sorted([x for x in os.listdir(fd) if x[-4:] in readers], key=natkey) if os.path.isdir(fd) else []
        if len(files) > 2:
            meshes = [readers[x[-4:]](os.path.join(fd, x)) for x in files]
            assert all(F == meshes[0][1] for _, F in meshes), 'connectivity differs: ' + name
            return np.stack([V for V, _ in meshes]), fan(meshes[0][1])
    return None


def sequences(names, default, ds=os.path.join('..', 'shared', 'datasets')):
    """(name, P, triangles) for each of `names` (or `default`) found under `ds`; says which are
    skipped."""
    for name in names or default:
        data = load(name, ds) if os.path.isdir(os.path.join(ds, name)) else None
        if data is None:
            print('skipping %s: not found under %s' % (name, os.path.abspath(ds)), flush=True)
            continue
        yield name, data[0], data[1]


def run_each(analyse, names, default, *extra):
    """analyse(name, P, triangles, *extra) for each sequence of sequences(names, default), numpy's
    floating-point warnings off (degenerate fits are expected and handled)."""
    for name, P, tris in sequences(names, default):
        with np.errstate(all='ignore'):
            analyse(name, P, tris, *extra)


# ------------------------------------------------------------------ mesh: order, neighbours, operators
class Op:
    """sparse averaging operator: out[r] = sum_j w_j X[c_j]"""

    def __init__(self, rows, cols, w, n):
        self.r, self.c, self.w, self.n = np.array(rows, np.int64), np.array(cols, np.int64), np.array(w), n

    def __call__(self, X):
        return np.stack([np.bincount(self.r, self.w * X[self.c, a], self.n) for a in range(3)], 1)


def adjacency(nv, tris):
    """sorted neighbour lists of the triangles' edges"""
    adj = [set() for _ in range(nv)]
    for a, b, c in tris:
        for x, y in ((a, b), (b, c), (c, a)):
            if x != y:
                adj[x].add(y); adj[y].add(x)
    return [sorted(s) for s in adj]


def bfs_positions(adj):
    """coding position of each vertex in BFS order (per component, from the lowest index)"""
    nv = len(adj)
    pos, k = -np.ones(nv, np.int64), 0
    for s in range(nv):
        if pos[s] < 0:
            pos[s] = k; k += 1; q = deque([s])
            while q:
                for w in adj[q.popleft()]:
                    if pos[w] < 0:
                        pos[w] = k; k += 1; q.append(w)
    return pos


def build(nv, tris, order=bfs_positions):
    """the coded neighbours, rotation supports and averaging operators of the coding order
    `order(adj)` (positions by vertex; BFS by default)"""
    adj = adjacency(nv, tris)
    pos = order(adj)
    N = [[u for u in adj[v] if pos[u] < pos[v]] for v in range(nv)]
    tris = [tuple(int(i) for i in t3) for t3 in tris]
    edge_opp = {}
    for t3 in tris:
        if len(set(t3)) == 3:
            for x, y, z in (t3, t3[1:] + t3[:1], t3[2:] + t3[:2]):
                edge_opp.setdefault((min(x, y), max(x, y)), []).append(z)
    pg = [[] for _ in range(nv)]
    for t3 in tris:
        if len(set(t3)) == 3:
            for v, x, y in (t3, t3[1:] + t3[:1], t3[2:] + t3[:2]):
                if pos[x] < pos[v] and pos[y] < pos[v]:
                    pg[v] += [(x, y, z) for z in edge_opp[(min(x, y), max(x, y))] if z != v and pos[z] < pos[v]]
    mean_op = lambda L: Op([v for v in range(nv) for _ in L[v]], [u for v in range(nv) for u in L[v]],
                           [1.0 / len(L[v]) for v in range(nv) for _ in L[v]], nv)
    r, c, w = [], [], []
    for v in range(nv):
        if pg[v]:
            s = 1.0 / len(pg[v])
            for x, y, z in pg[v]:
                r += [v, v, v]; c += [x, y, z]; w += [s, s, -s]
        else:
            r += [v] * len(N[v]); c += N[v]; w += [1.0 / max(len(N[v]), 1)] * len(N[v])
    Sidx = np.tile(np.arange(nv)[:, None], (1, KS)); W = np.zeros((nv, KS))
    for v in range(nv):                                       # rotation support
        S = N[v][:KS]
        if len(S) < KS:
            inN = set(N[v])
            cand = {x for u in N[v] for x in adj[u] if pos[x] < pos[v] and x not in inN}
            S = S + sorted(cand, key=lambda x: -pos[x])[:KS - len(S)]
        Sidx[v, :len(S)] = S; W[v, :len(S)] = 1.0
    return dict(MN=mean_op(N), MA=mean_op(adj), PG=Op(r, c, w, nv), nN=np.array([len(x) for x in N]),
                pos=pos, adj=adj, N=N,
                Sidx=Sidx, W=W)


def kabsch(A, B, W):
    """A, B: (n,K,3) support points at frames a, b; W: (n,K) mask.  Returns R (n,3,3) with
    R (a - mean a) ~ (b - mean b), Procrustes scale, LS affine map M, degenerate flags, means."""
    ns = W.sum(1); nz = np.maximum(ns, 1)[:, None]
    ma = (A * W[..., None]).sum(1) / nz; mb = (B * W[..., None]).sum(1) / nz
    Ac = (A - ma[:, None]) * W[..., None]; Bc = (B - mb[:, None]) * W[..., None]
    H = np.einsum('nki,nkj->nij', Ac, Bc)
    U, s, Vt = np.linalg.svd(H)
    d = np.sign(np.linalg.det(U) * np.linalg.det(Vt)); d[d == 0] = 1.0
    D = np.zeros((len(ns), 3, 3)); D[:, 0, 0] = D[:, 1, 1] = 1; D[:, 2, 2] = d
    R = np.einsum('nji,njk,nlk->nil', Vt, D, U)               # V D U^T
    deg = (ns < 3) | ~(s[:, 0] > 0) | (s[:, 1] <= 1e-9 * s[:, 0]) | ~np.isfinite(s).all(1)
    R[deg] = np.eye(3)
    C = np.einsum('nki,nkj->nij', Ac, Ac); trC = np.trace(C, axis1=1, axis2=2)
    sc = (s[:, 0] + s[:, 1] + d * s[:, 2]) / np.where(trC > 0, trC, 1.0); sc[deg] = 1.0
    ev = np.linalg.eigvalsh(C)
    adeg = deg | (ns < 4) | ~(ev[:, 0] > 1e-6 * ev[:, 2])
    Cs = C.copy(); Cs[adeg] = np.eye(3)
    M = np.transpose(np.linalg.solve(Cs, H), (0, 2, 1)); M[adeg] = R[adeg]
    return R, sc, M, deg, ma, mb


def rot(R, x):
    return np.einsum('nij,nj->ni', R, x)


def selftest():
    rng = np.random.default_rng(1); n = 200
    A = rng.normal(size=(n, KS, 3)); W = np.ones((n, KS)); W[:50, 10:] = 0; W[50:60, 3:] = 0
    Q = np.linalg.qr(rng.normal(size=(n, 3, 3)))[0]; Q[np.linalg.det(Q) < 0] *= -1
    B = np.einsum('nij,nkj->nki', Q, A) + rng.normal(size=(n, 1, 3)) * 10
    R, sc, M, deg, _, _ = kabsch(A, B, W)
    Bm = B.copy(); Bm[..., 0] *= -1
    R3 = kabsch(A, Bm, W)[0]
    print('selftest: rigid max|R-Q| %.1e, |s-1| %.1e, max|M-Q| %.1e, deg %d; mirrored target det in [%.6f, %.6f]'
          % (np.abs(R - Q).max(), np.abs(sc - 1).max(), np.abs(M - Q).max(), deg.sum(),
             np.linalg.det(R3).min(), np.linalg.det(R3).max()))


# ------------------------------------------------------------------ statistics helpers
def qent(e, step):
    """zero-order entropy (bits/coordinate) of round(e/step), all coordinates pooled"""
    _, cnt = np.unique(np.rint(e.reshape(-1) / step).astype(np.int64), return_counts=True)
    p = cnt / cnt.sum()
    return float(-(p * np.log2(p)).sum())


def hsave(er, e, b):
    return 3 * (qent(er, 2.0 ** -b) - qent(e, 2.0 ** -b))


def bits(ratio):
    return 3 * np.log2(1 / ratio)


def qw(w):
    return np.clip(np.rint(w * WQ), -32768, 32767) / WQ    # int16 field in units of 1/WQ


def ridge_w(G, bvec, nrows):
    return np.linalg.solve(G + RIDGE * nrows * np.eye(len(bvec)), bvec)


# ------------------------------------------------------------------ analysis
def analyse(name, P, tris, mode):
    T, nv, _ = P.shape
    g = build(nv, tris)
    sel = g['nN'] >= 1
    diag = float(np.linalg.norm(P.reshape(-1, 3).max(0) - P.reshape(-1, 3).min(0)))
    names = list(FEATS_ROT) + FEATS_B if mode == 'rot' else list(FEATS_CHEAP)
    main = list(range(len(FEATS_ROT) if mode == 'rot' else len(names)))      # feature set of the main table
    extra = {}                                                                # rot mode: wider spans
    if mode == 'rot':
        extra = {'FB': list(range(len(names))), 'B': [0] + list(range(len(FEATS_ROT), len(names)))}
    base, fits = {}, {}

    def frame(t):
        if t not in base:
            X = P[t]; base[t] = dict(X=X, MN=g['MN'](X), MA=g['MA'](X), PG=g['PG'](X))
        return base[t]

    def fit(a, b):
        if (a, b) not in fits:
            fits[(a, b)] = kabsch(P[a][g['Sidx']], P[b][g['Sidx']], g['W'])
        return fits[(a, b)]

    def features(t, c, p, q, R, prot, d1, d2):
        if mode == 'cheap':
            return dict(mvavg=c['MN'] + d1, mvavg2=c['MN'] + 2 * d1 - d2, rotmv2=c['MN'] + rot(R, 2 * d1 - d2),
                        elprot=c['PG'] + rot(R, p['X'] - p['PG']), pg_t=c['PG'], mn_t=c['MN'])
        _, sc, M, _, ma, mb = fit(t - 1, t)
        R2, R02 = fit(t - 2, t - 1)[0], fit(t - 2, t)[0]
        return dict(mvavg=c['MN'] + d1, rotd2=prot + rot(R, d1 - rot(R2, d2)),
                    rotd2lit=prot + rot(R, d1) - rot(R2, d2), mvavg2=c['MN'] + 2 * d1 - d2, pg_t=c['PG'],
                    mn_t=c['MN'], rot02=c['MN'] + rot(R02, d2), elprot=c['PG'] + rot(R, p['X'] - p['PG']),
                    srot=mb + rot(R, p['X'] - ma), sim=c['MN'] + sc[:, None] * rot(R, d1),
                    aff=c['MN'] + rot(M, d1), constvel=2 * p['X'] - q['X'], prev=p['X'],
                    rotlap=c['MN'] + rot(R, p['MA'] - p['MN']),
                    B_MN_t=c['MN'], B_X1=p['X'], B_MN1=p['MN'], B_PG_t=c['PG'], B_PG1=p['PG'], B_MA1=p['MA'],
                    B_X2=q['X'], B_MN2=q['MN'], B_PG2=q['PG'], B_MA2=q['MA'])

    S = {}                      # sums of squared errors, keyed by estimator
    H = {}                      # per-frame entropy savings
    add = lambda d, k, v: d.setdefault(k, []).append(v)
    G, wo_all = {}, []
    for t in range(1, T):
        c, p = frame(t), frame(t - 1)
        R, _, _, deg, _, _ = fit(t - 1, t)
        d1 = p['X'] - p['MN']
        prot = c['MN'] + rot(R, d1)
        e_mv = (c['X'] - c['MN'] - d1)[sel] / diag; er = (c['X'] - prot)[sel] / diag
        add(S, 'mv1', (e_mv ** 2).sum()); add(S, 'rot1', (er ** 2).sum())
        add(H, 'rot_vs_mv14', hsave(e_mv, er, 14)); add(H, 'deg', deg[sel].mean())
        if t < 2:
            continue
        q = frame(t - 2)
        f = features(t, c, p, q, R, prot, d1, q['X'] - q['MN'])
        X = np.stack([(f[k] - prot)[sel] / diag for k in names], 2).reshape(-1, len(names))
        y = er.reshape(-1)
        G[t] = (X.T @ X, X.T @ y, y @ y)
        # oracle (lstsq on frame t itself), oracleQ; causal (ridge fit on t-1), causalQ
        wo = np.linalg.lstsq(X[:, main], y, rcond=None)[0]; wo_all.append(wo)
        ests = {'o': wo, 'oq': qw(wo)}
        if t >= 3:
            wc = ridge_w(G[t - 1][0][np.ix_(main, main)], G[t - 1][1][main], len(y))
            ests.update(c=wc, cq=qw(wc))
        for k, w in ests.items():
            e = y - X[:, main] @ w
            add(S, k, e @ e); add(S, 'rot_' + k, y @ y)
            for b in (12, 15):
                add(H, '%s%d' % (k, b), hsave(y, e, b))
        for k, cols in extra.items():
            e = y - X[:, cols] @ np.linalg.lstsq(X[:, cols], y, rcond=None)[0]
            add(S, 'o' + k, e @ e)
            if t >= 3:
                e = y - X[:, cols] @ ridge_w(G[t - 1][0][np.ix_(cols, cols)], G[t - 1][1][cols], len(y))
                add(S, 'c' + k, e @ e)
        for k in [k for k in base if k < t - 1]:
            del base[k]
        for k in [k for k in fits if k[0] < t - 1]:
            del fits[k]
    ratio = lambda a, b: float(np.sqrt(np.sum(S[a]) / np.sum(S[b])))
    res = dict(name=name, T=T, nv=nv, rot_mv=ratio('rot1', 'mv1'), **{k: float(np.mean(v)) for k, v in H.items()})
    for k in ('o', 'oq', 'c', 'cq'):
        res[k] = ratio(k, 'rot_' + k)
    for k in extra:
        res['o' + k] = ratio('o' + k, 'rot_o'); res['c' + k] = ratio('c' + k, 'rot_c')
    wo_all = np.array(wo_all)
    res['w_mean'], res['w_absmax'] = wo_all.mean(0), np.abs(wo_all).max()

    # ---- subset searches over the main features, from the per-frame Gram matrices
    nrows = 3 * int(sel.sum())
    frO, frC = sorted(G), [t for t in sorted(G) if t >= 3]

    def ratio_of(cols, kind):
        tot = den = 0.0
        for t in (frO if kind[0] == 'o' else frC):
            Gt, bt, yy = G[t]
            ix = np.ix_(cols, cols)
            if kind[0] == 'o':
                w = np.linalg.lstsq(Gt[ix], bt[cols], rcond=1e-13)[0]
            else:
                w = ridge_w(G[t - 1][0][ix], G[t - 1][1][cols], nrows)
            if kind.endswith('q'):
                w = qw(w)
            tot += yy - 2 * w @ bt[cols] + w @ Gt[ix] @ w; den += yy
        return float(np.sqrt(tot / den))

    chosen, res['greedy'] = [], []
    for _ in range(min(5, len(main))):
        best = min((i for i in main if i not in chosen), key=lambda i: ratio_of(chosen + [i], 'o'))
        chosen.append(best)
        res['greedy'].append((names[best], ratio_of(chosen, 'o'), ratio_of(chosen, 'c')))
    for m in (2, 3):
        best = min(itertools.combinations(main, m), key=lambda cols: ratio_of(list(cols), 'c'))
        res['best%d' % m] = ('+'.join(names[i] for i in best),) + tuple(
            ratio_of(list(best), k) for k in ('c', 'cq', 'o', 'oq'))
    den = sum(G[t][2] for t in frO)                          # each feature alone, fixed weight 1
    res['alone'] = [(names[i], np.sqrt(sum(G[t][2] - 2 * G[t][1][i] + G[t][0][i, i] for t in frO) / den))
                    for i in main]
    return res


# ------------------------------------------------------------------ report
def report(mode, out):
    feats = FEATS_ROT if mode == 'rot' else FEATS_CHEAP
    print('\n' + '=' * 118)
    print('MODE %s: refinement of pred_rot = mean_N P_t + R d1 by features (regressor = feature - pred_rot):' % mode)
    for k, v in feats.items():
        print('   %-9s %s' % (k, v))
    if mode == 'rot':
        print('   B set (oracle.py span): ' + ' '.join(FEATS_B) + '  (X=P(v), MN=mean_N, PG, MA at t, t-1, t-2)')
    print('Ratios are RMS(refined)/RMS(pred_rot); b_* = 3 log2(1/ratio) bits/v/f; H12/H15 = measured entropy '
          'saving at diag/2^12, /2^15 (bits/v/f);\nQ = weights rounded to 1/%d; side = %d weights x 16 bits '
          'per frame, in bits/v/f (cost of transmitting oracle weights).' % (WQ, len(feats), ))
    hdr = ('seq', 'frames', 'nv', 'rot/mv', 'b(rot)', 'H14rot', 'deg%', 'orc', 'b_orc', 'orcQ', 'b_orcQ', 'HoQ12',
           'HoQ15', 'side', 'cau', 'b_cau', 'Hc12', 'Hc15', 'cauQ', 'HcQ15')
    print(('%-21s' + ' %6s' * (len(hdr) - 1)) % hdr)
    for x in out:
        print(('%-21s %6d %6d' + ' %6.3f %6.2f %6.2f %6.2f' + ' %6.3f %6.2f' * 2 + ' %6.2f' * 3 + ' %6.3f' +
               ' %6.2f' * 3 + ' %6.3f %6.2f') % (
            x['name'], x['T'], x['nv'], x['rot_mv'], bits(x['rot_mv']), x['rot_vs_mv14'], 100 * x['deg'],
            x['o'], bits(x['o']), x['oq'], bits(x['oq']), x['oq12'], x['oq15'], 16.0 * len(feats) / x['nv'],
            x['c'], bits(x['c']), x['c12'], x['c15'], x['cq'], x['cq15']))
    if mode == 'rot':
        print('unquantised oracle entropy savings and wider spans (FB = FEATS+B, B = mvavg+B):')
        print('  %-21s %6s %6s %6s %6s %6s' % ('seq', 'Ho12', 'Ho15', '+B:orc', '+B:cau', 'Bonly'))
        for x in out:
            print('  %-21s %6.2f %6.2f %6.3f %6.3f %6.3f' % (x['name'], x['o12'], x['o15'], x['oFB'], x['cFB'], x['oB']))
    print('mean oracle weights (' + ' '.join(feats) + ')  and max |w| over frames:')
    for x in out:
        print('  %-21s ' % x['name'] + ' '.join('%6.3f' % v for v in x['w_mean']) + '   max|w| %.2f' % x['w_absmax'])
    print('greedy forward selection (oracle criterion): feature -> oracle/rot [causal/rot]')
    for x in out:
        print('  %-21s ' % x['name'] + ' | '.join('%s %.3f [%.3f]' % p for p in x['greedy']))
    print('best 2- and 3-feature subsets (causal criterion): causal, causalQ, oracle, oracleQ ratios to rot')
    for x in out:
        print('  %-21s ' % x['name'] + ' || '.join('%s %.3f %.3f %.3f %.3f' % x['best%d' % m] for m in (2, 3)))
    print('each feature alone as a fixed predictor (weight 1), RMS/RMS(rot):  ' + ' '.join('%8s' % k for k in feats))
    for x in out:
        print('  %-21s ' % x['name'] + ' '.join('%8.3f' % v for _, v in x['alone']))


def main():
    ap = argparse.ArgumentParser(description=__doc__.split('\n')[0])
    ap.add_argument('seqs', nargs='*', default=SEQS)
    ap.add_argument('--datasets', default=os.path.join('..', 'shared', 'datasets'))
    ap.add_argument('--mode', choices=('rot', 'cheap', 'both'), default='both')
    ap.add_argument('--test', action='store_true', help='run the Kabsch self test first')
    a = ap.parse_args()
    if a.test:
        selftest()
    modes = ('rot', 'cheap') if a.mode == 'both' else (a.mode,)
    out = {m: [] for m in modes}
    t0 = time.time()
    for n in a.seqs:
        if not os.path.isdir(os.path.join(a.datasets, n)):
            print('skipping %s: not found under %s' % (n, os.path.abspath(a.datasets)), flush=True)
            continue
        data = load(n, a.datasets)
        if data is None:
            print('skipping %s: no pc2+obj and no per-frame .off/.obj files' % n, flush=True)
            continue
        if data[0].shape[0] < 4:
            print('skipping %s: needs >= 4 frames' % n); continue
        for m in modes:
            out[m].append(analyse(n, data[0], data[1], m))
        print('analysed %-21s (%d frames, %d vertices) %.0f s' % (n, data[0].shape[0], data[0].shape[1],
                                                                  time.time() - t0), flush=True)
    for m in modes:
        if out[m]:
            report(m, out[m])


if __name__ == '__main__':
    main()
