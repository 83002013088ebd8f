#!/usr/bin/env python3
# Usage: .venv-bench/bin/python bench/draco_connectivity.py chicken_crossing cow_elastic_cowheavy ...
# (the venv bench/peers.sh creates has DracoPy). Estimates Draco's connectivity bytes.
# Draco edgebreaker connectivity bytes, estimated per mesh: total bytes of frame 0 at the
# coarsest position quantisation (1 bit) minus the same points coded as a point cloud at 1 bit.
import sys, struct, numpy as np, DracoPy
def read_obj_faces(path):
    faces=[]
    for line in open(path):
        if line.startswith('f '):
            idx=[int(t.split('/')[0])-1 for t in line.split()[1:]]
            for i in range(1,len(idx)-1): faces.append([idx[0],idx[i],idx[i+1]])
    return np.array(faces,dtype=np.uint32)
def read_pc2_frame0(path):
    b=open(path,'rb').read(); n=struct.unpack('<i',b[16:20])[0]
    return np.frombuffer(b[32:32+n*12],dtype=np.float32).reshape(n,3)
for name in sys.argv[1:]:
    d=f'/work/shared/datasets/{name}/{name}'
    pts=read_pc2_frame0(d+'.pc2'); faces=read_obj_faces(d+'.obj')
    for lvl in (7, 10):
        mesh=len(DracoPy.encode(pts,faces,quantization_bits=1,compression_level=lvl))
        cloud=len(DracoPy.encode(pts,None,quantization_bits=1,compression_level=lvl))
        mesh14=len(DracoPy.encode(pts,faces,quantization_bits=14,compression_level=lvl))
        cloud14=len(DracoPy.encode(pts,None,quantization_bits=14,compression_level=lvl))
        print(f"{name}: triangles {len(faces)} draco(level {lvl}) mesh@1bit {mesh} B = {mesh*8/len(faces):.2f} bits/tri; minus cloud@1bit {cloud} B -> {(mesh-cloud)*8/len(faces):.2f} bits/tri; at 14 bits mesh-cloud {(mesh14-cloud14)*8/len(faces):.2f}")
