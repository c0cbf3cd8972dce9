#!/usr/bin/env bash
# The critic's best residual near the actor's mode (`qmap --local-px 3`)
# against the whole grid's best, for the kept SH agents: 50 scenes of
# evaluation seed 0, pixel detector, the first scene of each. Release build
# with the local measure (see the README section "Where the picks lie").
# Writes qmap-local/NAME.{summary.json,table.md,jsonl}; the per-scene PNGs
# are not kept, nor their paths.
# Usage (from the repository root): bash docs/results/sh-research/qmap-local/commands.sh gres-s0 gres-s1 ...
set -u
X=${X:-explorllm}
O=docs/results/sh-research/qmap-local
mkdir -p $O
for n in "$@"; do
  T=$(mktemp -d)
  $X qmap docs/results/sh-research/$n/agent --episodes 50 --local-px 3 --out $T/q 2>/dev/null > $T/lines.jsonl
  tail -1 $T/lines.jsonl > $O/$n.summary.json
  head -n -1 $T/lines.jsonl > $O/$n.table.md
  python3 -c "import json, sys; [print(json.dumps({k: v for k, v in json.loads(l).items() if k != 'png'}, ensure_ascii=False)) for l in open(sys.argv[1])]" $T/q/qmap.jsonl > $O/$n.jsonl
  rm -rf $T
done
