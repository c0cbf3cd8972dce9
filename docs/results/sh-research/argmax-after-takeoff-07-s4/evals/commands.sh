#!/usr/bin/env bash
# After the SH run with the search from the take-off on switched at 0.7
# (runs/s50/sh-07-s4: the after-takeoff example with seed = 4 and
# residual_argmax_after_success = 0.7; `./explorllm train sh-07-s4.toml
# --out sh-07-s4 --quiet`, release build of e4ec828): keep its config, logs
# and exported agent under docs/results/sh-research/DEST, evaluate the export
# (SH, 50 episodes, pixel detector, the mode at evaluation seeds 0-2, NO and
# AO, traced; retries sampled after a miss at seed 0) and compare its
# episodes with the kept run without the search (hold01-instructed-seed4).
set -u
cd /work/main
X=runs/s50/explorllm
S=runs/s50/${1:-sh-07-s4}
D=docs/results/sh-research/${2:-argmax-after-takeoff-07-s4}
A=$D/agent
mkdir -p $D/evals
cp $S/config.toml $S/episodes.csv $S/metrics.csv $S/eval.csv $S/final.json $S/done.json runs/s50/sh-07-s4.toml $D/
[ -d $A ] || $X export $S --out $A
rm -f $D/evals/*.jsonl $D/evals/*.jsonl.gz
for i in no ao; do
  for s in 0 1 2; do
    $X eval $A --task sh --init $i --episodes 50 --detector pixel --seed $s --json --save $D/evals/mode.jsonl --trace $D/evals/trace-mode-$i-$s.jsonl > /dev/null
    gzip -f $D/evals/trace-mode-$i-$s.jsonl
  done
  $X eval $A --task sh --init $i --episodes 50 --detector pixel --sample-after-miss --json --save $D/evals/sample-after-miss.jsonl > /dev/null
done
cp runs/s50/final.sh $D/evals/commands.sh
cp runs/s50/check.sh $D/check.sh
bash runs/s50/check.sh $D > $D/check.out
