#!/usr/bin/env bash
# Paper Table 3 with the kept SH agent (seed 1 of the instructed hold head):
# the Socratic and Inner Monologue planners split the LH instruction into SH
# commands that the agent executes, with the mode and with sampled retries
# after a missed pick (debug build of the commit that let the planner modes
# take --sample-after-miss). LH-NO, 50 episodes, pixel detector.
set -eu
cd "$(dirname "$0")/../../../../.."
X=${X:-/root/.cache/explorllm/target/debug/explorllm}
D=docs/results/sh-research/hold01-instructed-seed1
rm -f $D/evals/planners.jsonl
for m in socratic inner-monologue; do
  for split in "--colors seen --letters seen" "--colors unseen --letters seen" "--colors seen --letters unseen"; do
    for s in 0 1 2; do
      for extra in "" "--sample-after-miss"; do
        $X eval $D/agent --mode $m --task lh --init no $split --episodes 50 --detector pixel --seed $s $extra --json --save $D/evals/planners.jsonl > /dev/null
      done
    done
  done
done
