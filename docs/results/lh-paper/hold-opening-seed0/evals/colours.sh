#!/usr/bin/env bash
# Unseen colours (paper Table 1) for one agent: the mode on evaluation seeds
# 0-2 with the pixel detector, and on seed 0 with the noisy ground-truth
# detector, NO and AO starts, 50 episodes each; the JSON lines go to
# AGENT/../evals/colours.jsonl. Usage: colours.sh sh|lh AGENT_DIR
set -eu
cd /work/main
X=${X:-runs/s36/explorllm-b8db6a7}
T=$1
A=$2
E=$(dirname $A)/evals
mkdir -p $E
rm -f $E/colours.jsonl
for i in no ao; do
  for s in 0 1 2; do
    $X eval $A --task $T --init $i --colors unseen --episodes 50 --detector pixel --seed $s --json --save $E/colours.jsonl > /dev/null
  done
  $X eval $A --task $T --init $i --colors unseen --episodes 50 --detector gt --json --save $E/colours.jsonl > /dev/null
done
