#!/usr/bin/env bash
# After the SH run with the miss memory (the instructed hold head's config
# with [perception.settings] and [algorithm.settings] miss_memory = true,
# seed 1; run folder runs/s33mm, debug build of db8aae4:
# `./explorllm-db8aae4 train sh-missmem-s1.toml --out w01-instr-missmem-s1 --quiet`):
# its kept agent (the run's own agent/ export) with the mode on evaluation
# seeds 0-2, with retries sampled after a miss on 0-2, sampled and noisy
# ground truth on seed 0, and the other splits.
set -u
cd /work/main
X=runs/s33mm/explorllm-db8aae4
R=runs/s33mm/w01-instr-missmem-s1
D=docs/results/sh-research/missmem-seed1
mkdir -p $D/evals
cp -r $R/agent $D/agent
cp $R/{config.toml,done.json,episodes.csv,eval.csv,final.json,metrics.csv} $D/
A=$D/agent
rm -f $D/evals/*.jsonl
for i in no ao; do
  for s in 0 1 2; do
    $X eval $A --task sh --init $i --episodes 50 --detector pixel --seed $s --json --save $D/evals/mode.jsonl > /dev/null
    $X eval $A --task sh --init $i --episodes 50 --detector pixel --seed $s --sample-after-miss --json --save $D/evals/sample-after-miss.jsonl > /dev/null
  done
  $X eval $A --task sh --init $i --episodes 50 --detector pixel --stochastic --json --save $D/evals/sampled.jsonl > /dev/null
  $X eval $A --task sh --init $i --episodes 50 --detector gt --json --save $D/evals/noisy-gt.jsonl > /dev/null
  $X eval $A --task sh --init $i --episodes 50 --detector pixel --json --trace /tmp/mm-trace-$i.jsonl > /dev/null
  gzip -c /tmp/mm-trace-$i.jsonl > $D/evals/trace-sh-$i.jsonl.gz
  for split in "--colors unseen" "--letters unseen"; do
    $X eval $A --task sh --init $i $split --episodes 50 --detector pixel --json --save $D/evals/splits.jsonl > /dev/null
  done
done
cp runs/s33mm/sh-missmem-s1.toml $D/
cp runs/s33mm/after.sh $D/evals/commands.sh
date -u +%FT%TZ > runs/s33mm/after.done
