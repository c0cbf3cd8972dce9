#!/bin/bash
# After the final_pool = false SH runs: the mode (again, for its grasp
# counts), sampled actions and noisy ground truth on NO and AO; traces of
# the mode.
set -u
B=/work/main/runs/bin/explorllm-s17b   # release build of 34f58c7
cd /work/main/runs/s17
mkdir -p evals
for s in "$@"; do
  R=nopool-s$s
  for i in no ao; do
    $B eval $R --init $i --episodes 50 --detector pixel --json --save evals/mode.jsonl --trace evals/trace-$R-$i.jsonl > /dev/null
    $B eval $R --init $i --episodes 50 --detector pixel --stochastic --json --save evals/sampled.jsonl > /dev/null
    $B eval $R --init $i --episodes 50 --detector gt --json --save evals/noisy-gt.jsonl > /dev/null
  done
done
echo done
