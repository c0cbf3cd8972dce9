#!/usr/bin/env bash
# After the LH run with the search of letter picks (runs/s49/lh-l-s1: the best
# LH config + the search from the take-off on, residual_argmax_picks =
# "letters", seed 1, 100 000 steps; `./explorllm train lh-l-s1.toml --out
# lh-l-s1 --quiet`, release build of e4ec828): keep its config, logs and
# exported agent under docs/results/lh-paper/DEST and evaluate the export
# (LH, 50 episodes, pixel detector): the mode on NO and AO at evaluation
# seeds 0-2, traced; the mode with retries sampled after a miss at seeds
# 0-2; sampled actions and noisy ground truth (seed 0); unseen colours and
# letters on NO (the mode, seed 0); qmap of the first grasp (after 0 places).
# Usage: final.sh [RUN] [DEST]
set -u
cd /work/main
X=runs/s49/explorllm
S=runs/s49/${1:-lh-l-s1}
D=docs/results/lh-paper/${2:-hold-opening-argmax-letters-seed1}
A=$D/agent
mkdir -p $D/evals
cp $S/config.toml $S/episodes.csv $S/metrics.csv $S/eval.csv $S/final.json $S/done.json runs/s49/lh-l-s1.toml $D/
[ -d $A ] || $X export $S --out $A
rm -f $D/evals/*.jsonl $D/evals/*.jsonl.gz
for i in no ao; do
  for s in 0 1 2; do
    $X eval $A --task lh --init $i --episodes 50 --detector pixel --seed $s --json --save $D/evals/mode.jsonl --trace $D/evals/trace-mode-$i-$s.jsonl > /dev/null
    gzip -f $D/evals/trace-mode-$i-$s.jsonl
    $X eval $A --task lh --init $i --episodes 50 --detector pixel --seed $s --sample-after-miss --json --save $D/evals/sample-after-miss.jsonl > /dev/null
  done
  $X eval $A --task lh --init $i --episodes 50 --detector pixel --stochastic --json --save $D/evals/sampled.jsonl > /dev/null
  $X eval $A --task lh --init $i --episodes 50 --detector gt --json --save $D/evals/noisy-gt.jsonl > /dev/null
done
for split in "--colors unseen" "--letters unseen"; do
  $X eval $A --task lh --init no $split --episodes 50 --detector pixel --json --save $D/evals/splits.jsonl > /dev/null
done
T=$(mktemp -d)
$X qmap $A --task lh --episodes 50 --after-places 0 --out $T/qmap 2>/dev/null > $T/lines.jsonl
tail -1 $T/lines.jsonl > $D/evals/qmap-after0-summary.json
rm -rf $T
cp runs/s49/final.sh $D/evals/commands.sh
cp runs/s49/check.sh $D/check.sh
K=docs/results/lh-paper/hold-opening-seed1 bash runs/s49/check.sh $D > $D/check.out
