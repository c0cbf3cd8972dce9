#!/usr/bin/env bash
# After the SH instructed hold-head run under a lighting jitter (seed 1; run
# folder runs/s34, debug build of fc73094: `explorllm-fc73094 train
# sh-jitter-s1.toml --out jitter-s1 --quiet`): export the agent and evaluate
# it from the export (no jitter in any evaluation: the run's
# [eval.sim_settings] colour_jitter = 0.0): the mode and the mode with
# retries sampled after a miss on evaluation seeds 0-2 (seen splits),
# unseen colours (colours.sh: mode seeds 0-2, noisy ground truth seed 0),
# unseen letters (mode, seed 0).
set -u
cd "$(dirname "$0")/../../../../.."
X=${X:-runs/s34/explorllm-fc73094}
R=runs/s34/jitter-s1
D=docs/results/sh-research/jitter-seed1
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
cp runs/s34/sh-jitter-s1.toml $D/
cp runs/s34/after.sh $D/evals/commands.sh
cp runs/s34/colours.sh $D/evals/colours.sh
date -u +%FT%TZ > runs/s34/after.done
