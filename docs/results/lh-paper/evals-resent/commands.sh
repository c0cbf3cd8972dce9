#!/bin/bash
# After the LH rerun: sampled and noisy-GT evaluations of the final agent,
# the kept checkpoints with the mode, and the planners' CaP already saved.
set -u
B=/work/main/runs/bin/explorllm-s15
cd /work/main/runs/s13
for i in no ao; do
  $B eval lh-resent-s0 --task lh --init $i --episodes 50 --detector pixel --stochastic --json --save lh-evals/sampled.jsonl > /dev/null
  $B eval lh-resent-s0 --task lh --init $i --episodes 50 --detector gt --json --save lh-evals/noisy-gt.jsonl > /dev/null
  $B eval lh-resent-s0/checkpoints/step-* --task lh --init $i --episodes 50 --detector pixel --json --save lh-evals/checkpoints.jsonl > /dev/null
  $B eval lh-resent-s0/checkpoints/step-* --task lh --init $i --episodes 50 --detector pixel --stochastic --json --save lh-evals/checkpoints-sampled.jsonl > /dev/null
done
echo done
# the unseen splits, NO (splits.jsonl)
for split in "--colors unseen" "--letters unseen"; do for st in "" "--stochastic"; do
  $B eval lh-resent-s0 --task lh --init no $split $st --episodes 50 --detector pixel --json --save lh-evals/splits.jsonl > /dev/null
done; done
