#!/usr/bin/env bash
# After a run in runs/s47/RUN reaches 60 000 steps (x-s2: seed 2 of the search
# from the take-off on, trained from the start with total_steps = 60000,
# `explorllm train x-s2.toml --out x-s2 --quiet --keep-checkpoints 0`; c-s2:
# the same seed without the search, branched from x-s2's 35 007-step
# checkpoint, before its switch, `explorllm train c-s2.toml --out c-s2
# --branch-from x-s2/checkpoints/step-000000035007 --quiet
# --keep-checkpoints 0`): keep the
# logs and the exported agent under docs/results/sh-research/DEST, evaluate
# the agent from the export (50 episodes, pixel detector unless said): the
# mode and the mode with retries sampled after a miss on evaluation seeds
# 0-2, traced; sampled actions and noisy ground truth (seed 0); unseen
# colours and letters (the mode, seed 0); and `qmap` (50 scenes).
# Every checkpoint's mode on evaluation seeds 0-2 is in RUN-evals.jsonl
# (watch.sh), copied as evals/checkpoints.jsonl.
# Usage: final.sh RUN DEST (e.g. x-s2 argmax-after-takeoff-s2-60k)
set -u
R=$1
cd /work/main
X=${X:-runs/s47/explorllm}
S=runs/s47/$R
D=docs/results/sh-research/$2
A=$D/agent
Q=docs/results/sh-research/qmap-$2
mkdir -p $D/evals $Q
cp $S/config.toml $S/episodes.csv $S/metrics.csv $S/eval.csv $S/final.json $S/done.json $D/
[ -f $S/branch.json ] && cp $S/branch.json $D/
[ -d $A ] || $X export $S --out $A
rm -f $D/evals/*.jsonl $D/evals/*.jsonl.gz
cp $S-evals.jsonl $D/evals/checkpoints.jsonl
for i in no ao; do
  for s in 0 1 2; do
    $X eval $A --task sh --init $i --episodes 50 --detector pixel --seed $s --json --save $D/evals/mode.jsonl --trace $D/evals/trace-mode-$i-$s.jsonl > /dev/null
    gzip -f $D/evals/trace-mode-$i-$s.jsonl
    $X eval $A --task sh --init $i --episodes 50 --detector pixel --seed $s --sample-after-miss --json --save $D/evals/sample-after-miss.jsonl > /dev/null
  done
  $X eval $A --task sh --init $i --episodes 50 --detector pixel --stochastic --json --save $D/evals/sampled.jsonl > /dev/null
  $X eval $A --task sh --init $i --episodes 50 --detector gt --json --save $D/evals/noisy-gt.jsonl > /dev/null
  $X eval $A --task sh --init $i --colors unseen --episodes 50 --detector pixel --json --save $D/evals/colours.jsonl > /dev/null
  $X eval $A --task sh --init $i --letters unseen --episodes 50 --detector pixel --json --save $D/evals/letters.jsonl > /dev/null
done
T=$(mktemp -d)
$X qmap $A --episodes 50 --out $T/qmap 2>/dev/null > $T/lines.jsonl
tail -1 $T/lines.jsonl > $Q/summary.json
head -n -1 $T/lines.jsonl > $Q/qmap.jsonl
cp "$(ls $T/qmap/*.png | head -1)" $Q/ 2>/dev/null || true
rm -rf $T
cp runs/s47/final.sh $D/evals/commands.sh
cp runs/s47/watch.sh $D/evals/watch.sh
