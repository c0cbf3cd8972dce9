#!/usr/bin/env bash
# After an SH run of the instructed hold-head config with crop keypoints
# (seed S; run folder runs/s36, release build of the working tree at
# b8db6a7 + the keypoint op: `explorllm-kp-release train sh-kp-sS.toml --out
# kp-sS --quiet`): export the agent and evaluate it from the export, 50
# episodes, pixel detector unless said: the mode and the mode with retries
# sampled after a miss on evaluation seeds 0-2, sampled actions and noisy
# ground truth (seed 0), unseen colours (colours.sh: mode seeds 0-2, noisy
# ground truth seed 0) and unseen letters (mode and sampled, seed 0).
# Usage: after-kp.sh S
set -u
S=$1
cd /work/main
X=${X:-runs/s36/explorllm-kp-release}
R=runs/s36/kp-s$S
D=docs/results/sh-research/keypoints-seed$S
A=$D/agent
mkdir -p $D/evals
[ -d $A ] || $X export $R --out $A
rm -f $D/evals/{mode,sample-after-miss,sampled,noisy-gt,letters}.jsonl
for i in no ao; do
  for s in 0 1 2; do
    $X eval $A --task sh --init $i --episodes 50 --detector pixel --seed $s --json --save $D/evals/mode.jsonl > /dev/null
    $X eval $A --task sh --init $i --episodes 50 --detector pixel --seed $s --sample-after-miss --json --save $D/evals/sample-after-miss.jsonl > /dev/null
  done
  $X eval $A --task sh --init $i --episodes 50 --detector pixel --stochastic --json --save $D/evals/sampled.jsonl > /dev/null
  $X eval $A --task sh --init $i --episodes 50 --detector gt --json --save $D/evals/noisy-gt.jsonl > /dev/null
  for st in "" "--stochastic"; do
    $X eval $A --task sh --init $i --letters unseen --episodes 50 --detector pixel $st --json --save $D/evals/letters.jsonl > /dev/null
  done
done
X=$X bash runs/s36/colours.sh sh $A
cp $R/{config.toml,done.json,episodes.csv,eval.csv,final.json,metrics.csv} $D/
cp runs/s36/sh-kp-s$S.toml $D/
cp runs/s36/after-kp.sh $D/evals/commands.sh
cp runs/s36/colours.sh $D/evals/colours.sh
date -u +%FT%TZ > runs/s36/after-kp-s$S.done
