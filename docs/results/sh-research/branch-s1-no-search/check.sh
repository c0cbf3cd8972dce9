#!/usr/bin/env bash
# The branch of the search run's seed 1 (runs/s44/out-s1, the best SH config
# with the search from the take-off on; its switch came at 37 190 steps) at
# its 35 003-step checkpoint, without the search, to 45 000 steps:
#   cd runs/s46 && grep -v '^residual_argmax' ../s44/out-s1/config.toml \
#     | sed 's/^name = .*/name = "branch-s1-no-search"/' > b-s1.toml
#   ./explorllm-ade65ba train b-s1.toml --out b-s1 \
#     --branch-from ../s44/out-s1/checkpoints/step-000000035003 --quiet
# (release build of a690a58's tree; the binary's name is the hash the commit had before its message was reworded). This compares it with the kept run of the
# same config trained from step 0 without the search
# (docs/results/sh-research/hold01-instructed-seed1). Usage, from the
# repository root: bash docs/results/sh-research/branch-s1-no-search/check.sh
# (episodes.csv: the first nine columns; the kept run predates the tenth,
# opening_places, always 0 in SH)
set -u
B=${B:-runs/s46/b-s1}
K=docs/results/sh-research/hold01-instructed-seed1
cmp -s <(cut -d, -f1-9 $B/episodes.csv) <(cut -d, -f1-9 $K/episodes.csv) && echo "episodes.csv: the same $(($(wc -l < $B/episodes.csv) - 1)) episodes" || echo "episodes.csv: differs"
cmp -s $B/eval.csv $K/eval.csv && echo "eval.csv: the same" || echo "eval.csv: differs"
python3 - "$B/final.json" "$K/final.json" <<'P'
import json, sys
def strip(p):
    j = json.load(open(p))
    for r in j:
        r.pop("wall_s", None); r.pop("checkpoint", None)
    return j
a, b = (strip(p) for p in sys.argv[1:])
print("final.json:", "the same" if a == b else "differs",
      "(" + ", ".join(f"{r['init']} {r['success_rate']:.2f}" for r in a) + ")")
P
cmp -s $B/agent/learner.bin $K/agent/learner.bin && echo "agent/learner.bin: the same bytes (networks, entropy coefficients, generators, counters at 45 000 steps)" || echo "agent/learner.bin: differs"
diff <(grep -v 'steps_per_s\|residual_argmax_on' $B/metrics.csv) <(grep -v 'steps_per_s\|residual_argmax_on' $K/metrics.csv) > /dev/null && echo "metrics.csv: the same but for the search switch's rows (0, copied from the source's logs up to the branch, and the row at 35 500 whose window began before it)" || echo "metrics.csv: differs"
