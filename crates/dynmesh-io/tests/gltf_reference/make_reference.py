#!/usr/bin/env python3
"""Reference positions for the glTF bake tests, computed independently of the Rust code.

Reads glTF JSON + buffers with only numpy and the standard library, evaluates the
animation as the glTF 2.0 specification (and its skinning tutorial) writes it:

  jointMatrix(j) = inverse(global(meshNode)) @ global(joint_j) @ inverseBindMatrix_j
  skinned        = sum_i w_i * jointMatrix(j_i) @ p        (every JOINTS_n / WEIGHTS_n)
  world          = global(meshNode) @ skinned              (unskinned: global @ p)

with morph targets applied first (p = base + sum_k weight_k * target_k). It also
writes the synthetic file testdata/gltf/interp.gltf (STEP and CUBICSPLINE samplers,
a sparse morph target, normalized integer weights and rotations, a transformed skinned
mesh node), since none of the shared data sets uses STEP or CUBICSPLINE.

Output: testdata/gltf/<name>.ref.json with, per case, the file, clip, times, a subset
of the vertices (indices into the primitives concatenated in scene order) and their
positions. Only needed to regenerate the references; the Rust tests need no Python.

Usage (from the repository root):
  python3 crates/dynmesh-io/tests/gltf_reference/make_reference.py [DATASETS_DIR]
"""
import base64
import json
import os
import struct
import sys

import numpy as np

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.normpath(os.path.join(HERE, "..", "..", "..", ".."))
OUT = os.path.join(ROOT, "testdata", "gltf")

COMP = {5120: ("b", 1), 5121: ("B", 1), 5122: ("h", 2), 5123: ("H", 2), 5125: ("I", 4), 5126: ("f", 4)}
NCOMP = {"SCALAR": 1, "VEC2": 2, "VEC3": 3, "VEC4": 4, "MAT2": 4, "MAT3": 9, "MAT4": 16}


def load(path):
    data = open(path, "rb").read()
    blob = None
    if data[:4] == b"glTF":
        off = 12
        doc = None
        while off < len(data):
            n, kind = struct.unpack_from("<I4s", data, off)
            chunk = data[off + 8 : off + 8 + n]
            if kind == b"JSON":
                doc = json.loads(chunk)
            elif kind == b"BIN\0":
                blob = chunk
            off += 8 + n
    else:
        doc = json.loads(data)
    bufs = []
    for b in doc.get("buffers", []):
        uri = b.get("uri")
        if uri is None:
            bufs.append(blob)
        elif uri.startswith("data:"):
            bufs.append(base64.b64decode(uri.split(",", 1)[1]))
        else:
            bufs.append(open(os.path.join(os.path.dirname(path), uri), "rb").read())
    return doc, bufs


def read(doc, bufs, i):
    a = doc["accessors"][i]
    fmt, size = COMP[a["componentType"]]
    n = NCOMP[a["type"]]
    count = a["count"]
    out = np.zeros((count, n), dtype=np.float64)

    def raw(view_i, offset, cnt, stride_default):
        v = doc["bufferViews"][view_i]
        buf = bufs[v["buffer"]]
        start = v.get("byteOffset", 0) + offset
        stride = v.get("byteStride", stride_default)
        rows = []
        for k in range(cnt):
            rows.append(struct.unpack_from("<" + fmt * n, buf, start + k * stride))
        return np.array(rows, dtype=np.float64).reshape(cnt, n)

    def norm(x):
        if not a.get("normalized"):
            return x
        return {"b": lambda y: np.maximum(y / 127.0, -1), "B": lambda y: y / 255.0,
                "h": lambda y: np.maximum(y / 32767.0, -1), "H": lambda y: y / 65535.0}[fmt](x)

    if "bufferView" in a:
        out = norm(raw(a["bufferView"], a.get("byteOffset", 0), count, size * n))
    sp = a.get("sparse")
    if sp:
        ifmt, isize = COMP[sp["indices"]["componentType"]]
        iv = doc["bufferViews"][sp["indices"]["bufferView"]]
        ib = bufs[iv["buffer"]]
        istart = iv.get("byteOffset", 0) + sp["indices"].get("byteOffset", 0)
        idx = [struct.unpack_from("<" + ifmt, ib, istart + k * isize)[0] for k in range(sp["count"])]
        vals = norm(raw(sp["values"]["bufferView"], sp["values"].get("byteOffset", 0), sp["count"], size * n))
        out = out.copy()
        out[idx] = vals
    return out


def quat_to_mat(q):
    x, y, z, w = q
    return np.array([
        [1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
        [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
        [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)],
    ])


def trs_matrix(t, r, s):
    m = np.eye(4)
    m[:3, :3] = quat_to_mat(r) @ np.diag(s)
    m[:3, 3] = t
    return m


def slerp(a, b, t):
    d = float(np.dot(a, b))
    s = 1.0 if d >= 0 else -1.0
    ang = np.arccos(min(abs(d), 1.0))
    if ang < 1e-6:
        q = (1 - t) * a + s * t * b
    else:
        q = np.sin(ang * (1 - t)) / np.sin(ang) * a + s * np.sin(ang * t) / np.sin(ang) * b
    return q / np.linalg.norm(q)


def sample(times, values, interp, path, t):
    k = len(times)
    cubic = interp == "CUBICSPLINE"
    vals = values.reshape(k, 3, -1) if cubic else values.reshape(k, -1)
    v = (lambda i: vals[i, 1]) if cubic else (lambda i: vals[i])
    if t <= times[0]:
        return v(0)
    if t >= times[-1]:
        return v(k - 1)
    i = int(np.searchsorted(times, t, side="right")) - 1
    td = times[i + 1] - times[i]
    u = (t - times[i]) / td
    if interp == "STEP":
        return v(i)
    if interp == "LINEAR":
        if path == "rotation":
            return slerp(v(i), v(i + 1), u)
        return (1 - u) * v(i) + u * v(i + 1)
    p = ((2 * u**3 - 3 * u**2 + 1) * vals[i, 1] + td * (u**3 - 2 * u**2 + u) * vals[i, 2]
         + (-2 * u**3 + 3 * u**2) * vals[i + 1, 1] + td * (u**3 - u**2) * vals[i + 1, 0])
    if path == "rotation":
        p = p / np.linalg.norm(p)
    return p


def evaluate(doc, bufs, clip, t):
    nodes = doc.get("nodes", [])
    anim = doc["animations"][clip]
    local_trs = []
    for n in nodes:
        local_trs.append({
            "translation": np.array(n.get("translation", [0, 0, 0]), float),
            "rotation": np.array(n.get("rotation", [0, 0, 0, 1]), float),
            "scale": np.array(n.get("scale", [1, 1, 1]), float),
        })
    weights = {}
    animated = set()
    for ch in anim["channels"]:
        s = anim["samplers"][ch["sampler"]]
        times = read(doc, bufs, s["input"])[:, 0]
        values = read(doc, bufs, s["output"]).reshape(-1)
        node, path = ch["target"]["node"], ch["target"]["path"]
        val = sample(times, values, s.get("interpolation", "LINEAR"), path, t)
        if path == "weights":
            weights[node] = val
        else:
            local_trs[node][path] = val
            animated.add(node)
    parent = {}
    for i, n in enumerate(nodes):
        for c in n.get("children", []):
            parent[c] = i
    cache = {}

    def local(i):
        n = nodes[i]
        if "matrix" in n and i not in animated:
            return np.array(n["matrix"], float).reshape(4, 4).T
        d = local_trs[i]
        return trs_matrix(d["translation"], d["rotation"], d["scale"])

    def glob(i):
        if i not in cache:
            cache[i] = (glob(parent[i]) if i in parent else np.eye(4)) @ local(i)
        return cache[i]

    scene = doc["scenes"][doc.get("scene", 0)]
    order = []
    stack = list(reversed(scene["nodes"]))
    while stack:
        i = stack.pop()
        order.append(i)
        stack.extend(reversed(nodes[i].get("children", [])))
    out = []
    for i in order:
        n = nodes[i]
        if "mesh" not in n:
            continue
        mesh = doc["meshes"][n["mesh"]]
        w = weights.get(i)
        if w is None:
            w = np.array(n.get("weights", mesh.get("weights", [])), float)
        G = glob(i)
        for prim in mesh["primitives"]:
            p = read(doc, bufs, prim["attributes"]["POSITION"])
            for k, tg in enumerate(prim.get("targets", [])):
                if "POSITION" in tg and k < len(w):
                    p = p + w[k] * read(doc, bufs, tg["POSITION"])
            ph = np.hstack([p, np.ones((len(p), 1))])
            if "skin" in n:
                skin = doc["skins"][n["skin"]]
                joints = skin["joints"]
                if "inverseBindMatrices" in skin:
                    ibm = read(doc, bufs, skin["inverseBindMatrices"]).reshape(-1, 4, 4).transpose(0, 2, 1)
                else:
                    ibm = np.array([np.eye(4)] * len(joints))
                Ginv = np.linalg.inv(G)
                jm = np.array([Ginv @ glob(j) @ ibm[k] for k, j in enumerate(joints)])
                skinned = np.zeros_like(ph)
                s = 0
                while "JOINTS_%d" % s in prim["attributes"]:
                    J = read(doc, bufs, prim["attributes"]["JOINTS_%d" % s]).astype(int)
                    W = read(doc, bufs, prim["attributes"]["WEIGHTS_%d" % s])
                    for c in range(4):
                        skinned += W[:, c:c + 1] * np.einsum("vij,vj->vi", jm[J[:, c]], ph)
                    s += 1
                ph = skinned
            out.append((G @ ph.T).T[:, :3])
    return np.vstack(out)


def make_interp(path):
    """A small file exercising STEP, CUBICSPLINE, sparse and normalized accessors."""
    bin_ = bytearray()
    views, accs = [], []

    def add(arr, fmt, ctype, typ, normalized=False, minmax=False):
        while len(bin_) % 4:
            bin_.append(0)
        flat = np.asarray(arr).reshape(-1)
        data = struct.pack("<" + fmt * len(flat), *flat.tolist())
        views.append({"buffer": 0, "byteOffset": len(bin_), "byteLength": len(data)})
        bin_.extend(data)
        a = {"bufferView": len(views) - 1, "componentType": ctype, "count": len(flat) // NCOMP[typ], "type": typ}
        if normalized:
            a["normalized"] = True
        if minmax:
            m = np.asarray(arr, float).reshape(-1, NCOMP[typ])
            a["min"] = m.min(0).tolist()
            a["max"] = m.max(0).tolist()
        accs.append(a)
        return len(accs) - 1

    # a strip of 2 x 4 vertices along y, 6 triangles
    pos = [[x, y, 0.0] for y in range(4) for x in (0.0, 1.0)]
    idx = []
    for r in range(3):
        a, b, c, d = 2 * r, 2 * r + 1, 2 * r + 2, 2 * r + 3
        idx += [a, b, d, a, d, c]
    p_acc = add(pos, "f", 5126, "VEC3", minmax=True)
    i_acc = add(idx, "H", 5123, "SCALAR")
    joints = [[0, 1, 0, 0] for _ in pos]
    w = [[255 - 85 * (v // 2), 85 * (v // 2), 0, 0] for v in range(8)]
    j_acc = add(joints, "B", 5121, "VEC4")
    w_acc = add(w, "B", 5121, "VEC4", normalized=True)
    # joints 1 weights in a second set, all zero (a second set must be read and add nothing)
    j1 = add([[1, 0, 0, 0]] * 8, "B", 5121, "VEC4")
    w1 = add([[0, 0, 0, 0]] * 8, "f", 5126, "VEC4")
    ibm = np.array([np.eye(4), np.linalg.inv(trs_matrix([0, 1.5, 0], [0, 0, 0, 1], [1, 1, 1]))])
    ibm_acc = add(ibm.transpose(0, 2, 1), "f", 5126, "MAT4")
    # a sparse morph target: vertices 6 and 7 move along z
    sp_idx = add([6, 7], "H", 5123, "SCALAR")
    accs.pop()
    sp_val = add([[0, 0, 0.5], [0, 0, -0.25]], "f", 5126, "VEC3")
    accs.pop()
    accs.append({"componentType": 5126, "count": 8, "type": "VEC3", "min": [0, 0, -0.25], "max": [0, 0, 0.5],
                 "sparse": {"count": 2, "indices": {"bufferView": views.__len__() - 2, "componentType": 5123},
                            "values": {"bufferView": views.__len__() - 1}}})
    t_acc = len(accs) - 1
    # animation data
    k3 = add([0.0, 0.5, 1.0], "f", 5126, "SCALAR", minmax=True)
    # STEP translation of joint 0
    tr = add([[0, 0, 0], [0.25, 0, 0], [0.5, 0.1, 0]], "f", 5126, "VEC3")
    # CUBICSPLINE rotation of joint 1 as normalized int16: in, value, out per key
    def q(angle):
        return [0.0, 0.0, np.sin(angle / 2), np.cos(angle / 2)]
    rot = []
    for ang, tan in ((0.0, 0.2), (0.6, 0.5), (1.2, 0.0)):
        rot += [[0, 0, tan, 0], q(ang), [0, 0, tan, 0]]
    rot_i16 = (np.round(np.array(rot) * 32767)).astype(int)
    r_acc = add(rot_i16, "h", 5122, "VEC4", normalized=True)
    # LINEAR morph weights as normalized ubyte
    mw = add([0, 255, 128], "B", 5121, "SCALAR", normalized=True)
    # CUBICSPLINE scale of the static mesh's parent (3 keys x 3)
    sc = add([[0, 0, 0], [1, 1, 1], [1, 0, 0], [0, 0, 0], [1.5, 1, 1], [0, 0, 0], [-1, 0, 0], [1, 2, 1], [0, 0, 0]],
             "f", 5126, "VEC3")
    doc = {
        "asset": {"version": "2.0", "generator": "dynmesh make_reference.py"},
        "scene": 0,
        "scenes": [{"nodes": [0, 3, 4]}],
        "nodes": [
            {"name": "root", "children": [1], "translation": [0.0, 0.0, 1.0]},
            {"name": "j0", "children": [2]},
            {"name": "j1", "translation": [0.0, 1.5, 0.0]},
            # the skinned mesh node: its own transform must not move the mesh
            {"name": "skinned", "mesh": 0, "skin": 0, "translation": [5.0, 0.0, 0.0]},
            {"name": "parent", "children": [5], "rotation": [0.0, 0.0, 0.38268343, 0.92387953]},
            {"name": "static", "mesh": 1, "matrix": [1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1, 0, 2, 0, 0, 1],
             "weights": [0.5]},
        ],
        "skins": [{"joints": [1, 2], "inverseBindMatrices": ibm_acc}],
        "meshes": [
            {"name": "skinned", "primitives": [{"attributes": {"POSITION": p_acc, "JOINTS_0": j_acc, "WEIGHTS_0": w_acc,
                                                              "JOINTS_1": j1, "WEIGHTS_1": w1},
                                               "indices": i_acc, "targets": [{"POSITION": t_acc}]}],
             "weights": [0.0]},
            {"name": "static", "primitives": [{"attributes": {"POSITION": p_acc}, "indices": i_acc,
                                              "targets": [{"POSITION": t_acc}]}],
             "weights": [1.0]},
        ],
        "animations": [{"name": "mixed", "samplers": [
            {"input": k3, "output": tr, "interpolation": "STEP"},
            {"input": k3, "output": r_acc, "interpolation": "CUBICSPLINE"},
            {"input": k3, "output": mw, "interpolation": "LINEAR"},
            {"input": k3, "output": sc, "interpolation": "CUBICSPLINE"},
        ], "channels": [
            {"sampler": 0, "target": {"node": 1, "path": "translation"}},
            {"sampler": 1, "target": {"node": 2, "path": "rotation"}},
            {"sampler": 2, "target": {"node": 3, "path": "weights"}},
            {"sampler": 3, "target": {"node": 4, "path": "scale"}},
        ]}],
        "buffers": [{"byteLength": len(bin_),
                     "uri": "data:application/octet-stream;base64," + base64.b64encode(bytes(bin_)).decode()}],
        "bufferViews": views,
        "accessors": accs,
    }
    with open(path, "w") as f:
        json.dump(doc, f, indent=1)


def main():
    datasets = sys.argv[1] if len(sys.argv) > 1 else os.path.join(ROOT, "..", "shared", "datasets")
    os.makedirs(OUT, exist_ok=True)
    interp = os.path.join(OUT, "interp.gltf")
    make_interp(interp)
    cases = [
        # (name, file, clip, times): a key time, times between keys, the end
        ("fox", os.path.join(datasets, "gltf_fox/original/Fox.glb"), 0, [0.0, 1.0104, 3.4166667461395264]),
        ("fox_walk", os.path.join(datasets, "gltf_fox/original/Fox.glb"), 1, [0.3, 0.51]),
        ("cesiumman", os.path.join(datasets, "gltf_cesiumman/original/CesiumMan.glb"), 0, [0.0, 0.4321, 1.5]),
        ("morphstresstest", os.path.join(datasets, "gltf_morphstresstest/original/MorphStressTest.gltf"), 0,
         [0.0, 2.2222, 5.0]),
        ("morphstresstest_wave", os.path.join(datasets, "gltf_morphstresstest/original/MorphStressTest.gltf"), 2,
         [0.777]),
        ("simpleskin", os.path.join(datasets, "gltf_simpleskin/original/SimpleSkin.gltf"), 0, [0.0, 1.25, 3.7, 5.5]),
        ("interp", interp, 0, [0.0, 0.2, 0.5, 0.74, 1.0, 1.3]),
    ]
    for name, path, clip, times in cases:
        doc, bufs = load(path)
        frames = [evaluate(doc, bufs, clip, t) for t in times]
        n = len(frames[0])
        step = max(1, n // 300)
        verts = list(range(0, n, step))
        rel = os.path.relpath(path, ROOT) if name == "interp" else os.path.relpath(path, datasets)
        ref = {
            "file": rel,
            "in_datasets": name != "interp",
            "clip": clip,
            "times": times,
            "vertex_count": n,
            "vertices": verts,
            "positions": [[round(float(c), 7) for c in f[verts].reshape(-1)] for f in frames],
        }
        with open(os.path.join(OUT, name + ".ref.json"), "w") as f:
            json.dump(ref, f, separators=(",", ":"))
        print(name, n, "vertices,", len(verts), "kept,", len(times), "times")


if __name__ == "__main__":
    main()
