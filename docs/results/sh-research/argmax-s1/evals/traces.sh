#!/usr/bin/env bash
# Every step of the kept agent's mode on evaluation seeds 0-2 (50 episodes,
# NO and AO), with the pixel detector (the same success rates as mode.jsonl)
# and with the noisy ground truth, for `scripts/trace-summary.py`. Release build of d7953e6, from the
# repository root (2026-12-24).
set -eu
A=docs/results/sh-research/argmax-s1
for i in no ao; do
  for s in 0 1 2; do
    explorllm eval $A/agent --task sh --init $i --episodes 50 --detector pixel --seed $s --json \
      --trace $A/evals/trace-mode-$i-$s.jsonl > /dev/null
    gzip -f $A/evals/trace-mode-$i-$s.jsonl
    explorllm eval $A/agent --task sh --init $i --episodes 50 --detector gt --seed $s --json \
      --trace $A/evals/trace-noisy-gt-$i-$s.jsonl > /dev/null
    gzip -f $A/evals/trace-noisy-gt-$i-$s.jsonl
  done
done
# Summary: python3 scripts/trace-summary.py $A/evals/trace-mode-*.jsonl.gz
