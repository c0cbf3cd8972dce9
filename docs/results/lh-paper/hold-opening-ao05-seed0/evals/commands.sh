#!/usr/bin/env bash
# After the LH hold head + openings run trained on NO and AO starts
# (ao_fraction = 0.5, seed 0; run folder runs/s33, release build of 22fbaa2:
# `explorllm-22fbaa2 train lh-hold-opening-ao05.toml --out lh-hold-opening-ao05 --quiet`):
# export the agent, then evaluate it from the export (debug build of this
# session's commits): the mode on evaluation seeds 0-2, sampled and noisy
# ground truth on seed 0, the mode with retries sampled after a miss on
# seeds 0-2, traces of the mode on seed 0.
set -u
cd /work/main
X=/root/.cache/explorllm/target/debug/explorllm
R=runs/s33/lh-hold-opening-ao05
D=docs/results/lh-paper/hold-opening-ao05-seed0
A=$D/agent
mkdir -p $D/evals
[ -d $A ] || $X export $R --out $A
rm -f $D/evals/{mode,sampled,noisy-gt,sample-after-miss}.jsonl
for i in no ao; do
  for s in 0 1 2; do
    $X eval $A --task lh --init $i --episodes 50 --detector pixel --seed $s --json --save $D/evals/mode.jsonl > /dev/null
    $X eval $A --task lh --init $i --episodes 50 --detector pixel --seed $s --sample-after-miss --json --save $D/evals/sample-after-miss.jsonl > /dev/null
  done
  $X eval $A --task lh --init $i --episodes 50 --detector pixel --stochastic --json --save $D/evals/sampled.jsonl > /dev/null
  $X eval $A --task lh --init $i --episodes 50 --detector gt --json --save $D/evals/noisy-gt.jsonl > /dev/null
  $X eval $A --task lh --init $i --episodes 50 --detector pixel --json --trace /tmp/trace-lh-$i.jsonl > /dev/null
  gzip -c /tmp/trace-lh-$i.jsonl > $D/evals/trace-lh-$i.jsonl.gz
done
cp $R/{config.toml,done.json,episodes.csv,eval.csv,final.json,metrics.csv} $D/
cp runs/s33/lh-hold-opening-ao05.toml $D/
cp runs/s33/after.sh $D/evals/commands.sh
date -u +%FT%TZ > runs/s33/after.done
