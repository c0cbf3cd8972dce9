#!/usr/bin/env bash
# After the LH opening run: the final agent with the mode, sampled and noisy
# ground truth, traces of the mode, the kept checkpoints, other evaluation
# scenes, unseen splits, and Q-maps of the first, second and third grasp.
set -u
cd "$(dirname "$0")"
B=./explorllm-s25   # release build of d78ca56
R=${R:-lh-opening-s0}
mkdir -p lh-evals lh-traces
for i in no ao; do
  $B eval $R --task lh --init $i --episodes 50 --detector pixel --json --trace lh-traces/mode-$i.jsonl --save lh-evals/mode.jsonl > /dev/null
  $B eval $R --task lh --init $i --episodes 50 --detector pixel --stochastic --json --save lh-evals/sampled.jsonl > /dev/null
  $B eval $R --task lh --init $i --episodes 50 --detector gt --json --save lh-evals/noisy-gt.jsonl > /dev/null
done
for n in 0 1 2; do
  $B qmap $R --task lh --episodes 50 --after-places $n --out qmap-$R-after$n 2>/dev/null | tail -1 > qmap-$R-after$n.summary.json
done
for i in no ao; do
  $B eval $R/checkpoints/step-* --task lh --init $i --episodes 50 --detector pixel --json --save lh-evals/checkpoints.jsonl > /dev/null
  $B eval $R/checkpoints/step-* --task lh --init $i --episodes 50 --detector pixel --stochastic --json --save lh-evals/checkpoints-sampled.jsonl > /dev/null
  for s in 1 2; do
    $B eval $R --task lh --init $i --episodes 50 --detector pixel --seed $s --json --save lh-evals/mode-evalseeds.jsonl > /dev/null
  done
done
for split in "--colors unseen" "--letters unseen"; do for st in "" "--stochastic"; do
  $B eval $R --task lh --init no $split $st --episodes 50 --detector pixel --json --save lh-evals/splits.jsonl > /dev/null
done; done
date -u +%FT%TZ > post-opening.done
