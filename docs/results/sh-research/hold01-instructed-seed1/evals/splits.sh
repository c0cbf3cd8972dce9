#!/usr/bin/env bash
# Paper Table 1's other columns with the kept SH agent: unseen colours and
# unseen letters, SH-NO and SH-AO, the mode and sampled retries after a miss
# (evaluation seed 0, 50 episodes, pixel detector).
set -eu
cd "$(dirname "$0")/../../../../.."
X=${X:-/root/.cache/explorllm/target/debug/explorllm}
D=docs/results/sh-research/hold01-instructed-seed1
rm -f $D/evals/splits.jsonl
for split in "--colors unseen" "--letters unseen"; do
  for i in no ao; do
    for extra in "" "--sample-after-miss"; do
      $X eval $D/agent --task sh --init $i $split --episodes 50 --detector pixel $extra --json --save $D/evals/splits.jsonl > /dev/null
    done
  done
done
