#!/bin/bash
# After the LH run trained on NO and AO starts (task.ao_fraction = 0.5):
# the final agent with the mode, sampled and with noisy ground truth on NO and
# AO, the kept checkpoints with the mode, and the unseen splits on NO and AO.
set -u
B=explorllm   # release build of 1c22b4a
R=lh-mix-s0
cd "${1:-.}"   # argument: the folder holding lh-mix-s0/ (default: here)
mkdir -p evals
for i in no ao; do
  $B eval $R --task lh --init $i --episodes 50 --detector pixel --json --save evals/mode.jsonl --trace evals/trace-lh-$i.jsonl > /dev/null
  $B eval $R --task lh --init $i --episodes 50 --detector pixel --stochastic --json --save evals/sampled.jsonl > /dev/null
  $B eval $R --task lh --init $i --episodes 50 --detector gt --json --save evals/noisy-gt.jsonl > /dev/null
  $B eval $R/checkpoints/step-* --task lh --init $i --episodes 50 --detector pixel --json --save evals/checkpoints.jsonl > /dev/null
  for split in "--colors unseen" "--letters unseen"; do
    t=$(echo $split | tr -d '-' | tr ' ' '-')
    $B eval $R --task lh --init $i $split --episodes 50 --detector pixel --json --save evals/unseen.jsonl --trace evals/trace-lh-$i-$t.jsonl > /dev/null
    $B eval $R --task lh --init $i $split --episodes 50 --detector pixel --stochastic --json --save evals/unseen.jsonl > /dev/null
  done
done
echo done
