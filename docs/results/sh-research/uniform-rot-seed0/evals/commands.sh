#!/usr/bin/env bash
# After an SH run of the instructed hold-head config with uniform residuals
# on 0.3 of the training picks and turned minibatches (rotation_augment;
# seed S; run folder runs/s37, release build of 98d3290: `explorllm-uni train sh-unirot-sS.toml --out unirot-sS --quiet`): export
# the agent and evaluate it from the export, 50 episodes, pixel detector
# unless said: the mode and the mode with retries sampled after a miss on
# evaluation seeds 0-2, sampled actions and noisy ground truth (seed 0),
# unseen colours and letters (the mode, seed 0), and the critic's and the hold
# head's best residual against the mode's (`qmap`, 50 scenes).
# Usage: after-unirot.sh S
set -u
S=$1
cd /work/main
X=${X:-runs/s37/explorllm-uni}
R=runs/s37/unirot-s$S
D=docs/results/sh-research/uniform-rot-seed$S
A=$D/agent
Q=docs/results/sh-research/qmap-uniform-rot-seed$S
mkdir -p $D/evals $Q
[ -d $A ] || $X export $R --out $A
rm -f $D/evals/*.jsonl
for i in no ao; do
  for s in 0 1 2; do
    $X eval $A --task sh --init $i --episodes 50 --detector pixel --seed $s --json --save $D/evals/mode.jsonl > /dev/null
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
cp $R/{config.toml,done.json,episodes.csv,eval.csv,final.json,metrics.csv} $D/
cp runs/s37/sh-unirot-s$S.toml $D/
cp runs/s37/after-unirot.sh $D/evals/commands.sh
date -u +%FT%TZ > runs/s37/after-unirot-s$S.done
