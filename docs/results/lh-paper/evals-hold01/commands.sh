#!/usr/bin/env bash
# After the LH hold-head run: sampled and noisy-ground-truth evaluations of the
# final agent, the kept checkpoints with the mode and sampled, traces of the
# mode, other evaluation scenes, and the first-pick Q-map. One JSON line per
# evaluation in lh-evals/*.jsonl.
set -u
cd "$(dirname "$0")"
B=./explorllm-s24   # release build of d13b8c3
R=lh-a001-hold01-s0
mkdir -p lh-evals lh-traces
for i in no ao; do
  $B eval $R --task lh --init $i --episodes 50 --detector pixel --json --trace lh-traces/mode-$i.jsonl --save lh-evals/mode.jsonl > /dev/null
  $B eval $R --task lh --init $i --episodes 50 --detector pixel --stochastic --json --save lh-evals/sampled.jsonl > /dev/null
  $B eval $R --task lh --init $i --episodes 50 --detector gt --json --save lh-evals/noisy-gt.jsonl > /dev/null
done
for i in no ao; do
  $B eval $R/checkpoints/step-* --task lh --init $i --episodes 50 --detector pixel --json --save lh-evals/checkpoints.jsonl > /dev/null
  $B eval $R/checkpoints/step-* --task lh --init $i --episodes 50 --detector pixel --stochastic --json --save lh-evals/checkpoints-sampled.jsonl > /dev/null
  for s in 1 2; do
    $B eval $R --task lh --init $i --episodes 50 --detector pixel --seed $s --json --save lh-evals/mode-evalseeds.jsonl > /dev/null
  done
done
$B qmap $R --task lh --episodes 50 --out qmap-$R 2>/dev/null | tail -1 > qmap-$R.summary.json
for split in "--colors unseen" "--letters unseen"; do for st in "" "--stochastic"; do
  $B eval $R --task lh --init no $split $st --episodes 50 --detector pixel --json --save lh-evals/splits.jsonl > /dev/null
done; done
date -u +%FT%TZ > post-lh.done

# Added after the run (a build of 5140619, whose qmap has --after-places):
# the scenes after the mode's first and second good place, and the critic
# choosing the residual (over a grid, or among the actor's own samples).
B2=$CARGO_TARGET_DIR/debug/explorllm
for n in 1 2; do
  $B2 qmap $R --task lh --episodes 50 --after-places $n --out qmap-$R-after$n | tail -1 > qmap-$R-after$n.summary.json
done
for i in no ao; do for sel in "--critic-grid 29" "--critic-samples 32"; do
  $B eval $R --task lh --init $i --episodes 50 --detector pixel $sel --json --save lh-evals/select.jsonl > /dev/null
done; done
for s in 1 2; do
  $B eval $R --task lh --init no --episodes 50 --detector pixel --critic-samples 32 --seed $s --json --save lh-evals/select.jsonl > /dev/null
done
