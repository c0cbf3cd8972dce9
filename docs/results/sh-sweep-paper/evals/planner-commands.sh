#!/bin/bash
# Table 3 of the paper-budget ε-sweep: every final agent through the planners.
set -u
B=/work/main/runs/bin/explorllm-s15
OUT=/work/main/docs/results/sh-sweep-paper/evals/planner.jsonl
export RAYON_NUM_THREADS=1
cd /work/main/runs/s12/sweep
for r in runs/eps*; do
  for m in socratic inner-monologue; do
    for init in no ao; do
      for split in "" "--colors unseen" "--letters unseen"; do
        nice -n 10 $B eval $r --mode $m --task lh --init $init $split --episodes 50 --detector pixel --json --save $OUT > /dev/null || echo "failed: $r $m $init $split"
      done
    done
  done
done
echo done
