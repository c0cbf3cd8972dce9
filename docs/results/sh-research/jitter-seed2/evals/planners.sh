#!/usr/bin/env bash
# Paper Table 3 (Socratic Models + the SH agent) for a jitter agent: LH-NO,
# seen and unseen colours, the mode and retries sampled after a miss,
# evaluation seeds 0-2, 50 episodes, pixel detector (debug build of fc73094).
# Usage: planners.sh S (the training seed; agent in jitter-seedS/agent)
set -eu
cd /work/main
X=${X:-runs/s35/explorllm-fc73094}
D=docs/results/sh-research/jitter-seed$1
rm -f $D/evals/planners.jsonl
for split in "--colors seen" "--colors unseen"; do
  for s in 0 1 2; do
    for extra in "" "--sample-after-miss"; do
      $X eval $D/agent --mode socratic --task lh --init no $split --episodes 50 --detector pixel --seed $s $extra --json --save $D/evals/planners.jsonl > /dev/null
    done
  done
done
cp runs/s35/planners.sh $D/evals/planners.sh
