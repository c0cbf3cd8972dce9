#!/usr/bin/env bash
# The jitter agents' seen splits with sampled actions (--stochastic) and with
# the noisy ground-truth detector (the mode), evaluation seed 0, 50 episodes:
# the at-a-glance table's other columns, for all three jitter seeds (this one
# script wrote evals/{sampled,noisy-gt}.jsonl of jitter-seed0, -seed1 and
# -seed2). Debug build of fc73094.
set -eu
cd /work/main
X=${X:-runs/s35/explorllm-fc73094}
for S in 0 1 2; do
  D=docs/results/sh-research/jitter-seed$S
  rm -f $D/evals/sampled.jsonl $D/evals/noisy-gt.jsonl
  for i in no ao; do
    $X eval $D/agent --task sh --init $i --episodes 50 --detector pixel --stochastic --json --save $D/evals/sampled.jsonl > /dev/null
    $X eval $D/agent --task sh --init $i --episodes 50 --detector gt --json --save $D/evals/noisy-gt.jsonl > /dev/null
  done
done
