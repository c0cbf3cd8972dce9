#!/usr/bin/env bash
# The best LH config with the search from the take-off on
# (lh-x-s0.toml: examples/lh-paper-research-crop2-resent-a001-hold01-opening.toml
# plus the six residual_argmax_* keys of
# examples/sh-paper-research-crop2-resent-a001-hold01-instructed-argmax-after-takeoff.toml),
# seed 0, 100 000 steps: `cd runs/s46 && ./explorllm train lh-x-s0.toml
# --out lh-x-s0 --quiet` (release build of 0e6fdd3), 08:26-10:28 UTC on
# 2026-12-25. This compares it with the kept run of the same config
# without the search (docs/results/lh-paper/hold-opening-seed0). Usage,
# from the repository root:
# bash docs/results/lh-paper/hold-opening-argmax-after-takeoff-seed0/check.sh
set -u
B=${B:-runs/s46/lh-x-s0}
K=docs/results/lh-paper/hold-opening-seed0
for f in episodes.csv eval.csv; do
  cmp -s $B/$f $K/$f && echo "$f: the same ($(($(wc -l < $B/$f) - 1)) rows)" || echo "$f: differs"
done
python3 - "$B" "$K" <<'P'
import json, struct, sys
b, k = sys.argv[1:]
def strip(p):
    j = json.load(open(p))
    for r in j:
        r.pop("wall_s", None); r.pop("checkpoint", None)
    return j
a, c = strip(f"{b}/final.json"), strip(f"{k}/final.json")
print("final.json:", "the same" if a == c else "differs",
      "(" + ", ".join(f"{r['init']} {r['success_rate']:.2f}" for r in a) + ")")
def parts(p):
    x = open(p, "rb").read()
    n = struct.unpack("<Q", x[8:16])[0]
    return json.loads(x[16:16 + n]), x[16 + n:]
(m1, t1), (m2, t2) = parts(f"{b}/agent/learner.bin"), parts(f"{k}/agent/learner.bin")
print("agent/learner.bin arrays:", "the same" if t1 == t2 else "differ",
      "; manifest keys that differ:", sorted(x for x in m1 if m1[x] != m2.get(x)))
rows = [l for l in open(f"{b}/metrics.csv") if ",learner/argmax_rows," in l]
on = [l.strip() for l in open(f"{b}/metrics.csv") if ",learner/residual_argmax_on," in l and not l.strip().endswith(",0")]
print(f"search: switched on in the window ending {on[0].split(',')[0] if on else 'never'}; "
      f"rows searched logged {len(rows)} times (the SH runs log argmax_rows at every log step after their switch)")
P
