#!/usr/bin/env bash
# After an SH run in runs/s44/NAME (the best config with the search held back until
# 0.9 of the last 100 training episodes succeeded, out-sN; release build with
# residual_argmax_after_success, `explorllm train sh-tk-sN.toml --out out-sN --quiet`):
# export the agent and evaluate it from the export, 50 episodes, pixel detector
# unless said: the mode and the mode with retries sampled after a miss on
# evaluation seeds 0-2, sampled actions and noisy ground truth (seed 0),
# unseen colours and letters (the mode, seed 0), every step of the mode's
# episodes (`--trace`, gzipped; `scripts/trace-summary.py` takes them apart), and the critic's best
# residual against the mode's (`qmap`, 50 scenes, near the mode within 3 px).
# Usage: after.sh NAME (out-s0, out-s1, out-s3; kept as
# docs/results/sh-research/argmax-after-takeoff-sN)
set -u
N=$1
cd /work/main
X=${X:-runs/s44/explorllm}
R=runs/s44/$N
D=docs/results/sh-research/argmax-after-takeoff-${N#out-}
A=$D/agent
Q=docs/results/sh-research/qmap-argmax-after-takeoff-${N#out-}
mkdir -p $D/evals $Q
[ -d $A ] || $X export $R --out $A
rm -f $D/evals/*.jsonl $D/evals/*.jsonl.gz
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
cp $R/{config.toml,done.json,episodes.csv,eval.csv,final.json,metrics.csv} $D/
cp runs/s44/sh-tk-${N#out-}.toml $D/
cp runs/s44/after.sh $D/evals/commands.sh
date -u +%FT%TZ > runs/s44/after-$N.done
