#!/usr/bin/env bash
# Paper Table 3 with the 60 000-step agents of seed 2, with the search from the
# take-off on and without it (runs/s47): the Socratic and Inner Monologue planners split the LH
# instruction into SH commands that the agent executes with the mode. LH-NO,
# 50 episodes, pixel detector, evaluation seeds 0-2, seen objects, unseen
# colours, unseen letters. Lines in DIR/evals/planners.jsonl.
# Usage: planners.sh DIR (e.g. docs/results/sh-research/argmax-after-takeoff-s2-60k)
set -eu
cd /work/main
X=${X:-runs/s47/explorllm}
D=$1
rm -f $D/evals/planners.jsonl
for m in socratic inner-monologue; do
  for split in "--colors seen --letters seen" "--colors unseen --letters seen" "--colors seen --letters unseen"; do
    for s in 0 1 2; do
      $X eval $D/agent --mode $m --task lh --init no $split --episodes 50 --detector pixel --seed $s --json --save $D/evals/planners.jsonl > /dev/null
    done
  done
done
cp runs/s47/planners.sh $D/evals/planners.sh
