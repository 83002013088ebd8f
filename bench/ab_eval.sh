#!/bin/bash
# Side-by-side speed of two or more dynmesh builds on one sequence: runs
# `BIN eval SEQ OPTS --json` N times per build, alternating builds, and prints the
# median and best encode and decode throughput (M vertex-frames/s) and the stream sizes
# (which must agree when a change keeps the output).
#
# usage: N=5 bash bench/ab_eval.sh SEQ "EVAL OPTIONS" BIN1 BIN2 [BIN...]
# e.g.:  N=5 bash bench/ab_eval.sh ../shared/datasets/chicken_crossing "--threads 1" \
#            /tmp/dynmesh-before target/release/dynmesh
set -euo pipefail
SEQ=$1; OPTS=$2; shift 2; N=${N:-5}
for _ in $(seq "$N"); do
  for b in "$@"; do
    # shellcheck disable=SC2086
    "$b" eval "$SEQ" $OPTS --json 2>/dev/null | python3 -c "
import json, sys
d = json.load(sys.stdin)
print('$b', d['encode_vertex_frames_per_second'] / 1e6, d['decode_vertex_frames_per_second'] / 1e6, d['bytes'])"
  done
done | python3 -c "
import statistics as st, sys
runs = {}
for line in sys.stdin:
    b, e, d, n = line.split()
    runs.setdefault(b, []).append((float(e), float(d), n))
for b, v in runs.items():
    e = [x[0] for x in v]; d = [x[1] for x in v]
    sizes = sorted(set(x[2] for x in v))
    print(f'{b}: encode median {st.median(e):.3f} best {max(e):.3f}   '
          f'decode median {st.median(d):.3f} best {max(d):.3f}   bytes {\" \".join(sizes)}')
"
