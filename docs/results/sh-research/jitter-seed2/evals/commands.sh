#!/usr/bin/env bash
# After an SH instructed hold-head run under a lighting jitter (seed S; run
# folder runs/s35, debug build of fc73094, the binary of the seed-1 run:
# `explorllm-fc73094 train sh-jitter-sS.toml --out jitter-sS --quiet`):
# export the agent and evaluate it from the export (no jitter in any
# evaluation: the run's [eval.sim_settings] colour_jitter = 0.0): the mode
# and the mode with retries sampled after a miss on evaluation seeds 0-2
# (seen splits), unseen colours (colours.sh: mode seeds 0-2, noisy ground
# truth seed 0), unseen letters (mode, seed 0). Usage: after.sh S
set -u
S=$1
cd /work/main
X=${X:-runs/s35/explorllm-fc73094}
R=runs/s35/jitter-s$S
D=docs/results/sh-research/jitter-seed$S
A=$D/agent
mkdir -p $D/evals
[ -d $A ] || $X export $R --out $A
rm -f $D/evals/{mode,sample-after-miss,letters}.jsonl
for i in no ao; do
  for s in 0 1 2; do
    $X eval $A --task sh --init $i --episodes 50 --detector pixel --seed $s --json --save $D/evals/mode.jsonl > /dev/null
    $X eval $A --task sh --init $i --episodes 50 --detector pixel --seed $s --sample-after-miss --json --save $D/evals/sample-after-miss.jsonl > /dev/null
  done
  $X eval $A --task sh --init $i --letters unseen --episodes 50 --detector pixel --json --save $D/evals/letters.jsonl > /dev/null
done
X=$X bash runs/s34/colours.sh $A
cp $R/{config.toml,done.json,episodes.csv,eval.csv,final.json,metrics.csv} $D/
cp runs/s35/sh-jitter-s$S.toml $D/
cp runs/s35/after.sh $D/evals/commands.sh
cp runs/s34/colours.sh $D/evals/colours.sh
date -u +%FT%TZ > runs/s35/after-s$S.done
