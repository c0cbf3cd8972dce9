#!/usr/bin/env bash
# After the LH hold-head + openings run: the final agent with the mode,
# sampled and noisy ground truth, traces of the mode, Q-maps of the first,
# second and third grasp, then other evaluation scenes and unseen splits.
set -u
# Run from the folder that holds the run (runs/s31 on the machine it ran on).
cd "$(dirname "$0")"
B=./explorllm-s31   # release build of 22fbaa2
R=${R:-lh-hold-opening-s0}
CK=${CK:-$R}   # a checkpoint folder of the run, or the run (its final agent)
mkdir -p lh-evals lh-traces
# two streams side by side (each evaluation uses about one core)
(
for i in no ao; do
  $B eval $CK --task lh --init $i --episodes 50 --detector pixel --json --trace lh-traces/mode-$i.jsonl --save lh-evals/mode.jsonl > /dev/null
  $B eval $CK --task lh --init $i --episodes 50 --detector pixel --stochastic --json --save lh-evals/sampled.jsonl > /dev/null
  $B eval $CK --task lh --init $i --episodes 50 --detector gt --json --save lh-evals/noisy-gt.jsonl > /dev/null
done
) &
for n in 0 1 2; do
  $B qmap $CK --task lh --episodes 50 --after-places $n --out qmap-$R-after$n 2>/dev/null > qmap-$R-after$n.lines.jsonl
  tail -1 qmap-$R-after$n.lines.jsonl > qmap-$R-after$n.summary.json
  head -n -1 qmap-$R-after$n.lines.jsonl > qmap-$R-after$n.scenes.jsonl
done
wait
date -u +%FT%TZ > post-hold-opening.part1.done
for i in no ao; do
  for s in 1 2; do
    $B eval $CK --task lh --init $i --episodes 50 --detector pixel --seed $s --json --save lh-evals/mode-evalseeds.jsonl > /dev/null
  done
done
for split in "--colors unseen" "--letters unseen"; do for st in "" "--stochastic"; do
  $B eval $CK --task lh --init no $split $st --episodes 50 --detector pixel --json --save lh-evals/splits.jsonl > /dev/null
done; done
date -u +%FT%TZ > post-hold-opening.done

# The final agent kept in the repository (evaluation-only export, 4 MB), and
# the six evaluations repeated from it (identical to mode/sampled/noisy-gt.jsonl
# but for the checkpoint path and wall time); a debug build of the export commit.
explorllm export lh-hold-opening-s0 --out hold-opening-seed0/agent
A=docs/results/lh-paper/hold-opening-seed0/agent
for i in no ao; do
  explorllm eval $A --task lh --init $i --episodes 50 --detector pixel --json
  explorllm eval $A --task lh --init $i --episodes 50 --detector pixel --stochastic --json
  explorllm eval $A --task lh --init $i --episodes 50 --detector gt --json
done

# The mode with a sampled action only right after a missed pick (not the
# paper's protocol): sample-after-miss.jsonl.
for i in no ao; do for s in 0 1 2; do
  explorllm eval $A --task lh --init $i --episodes 50 --detector pixel --seed $s --sample-after-miss --json --save sample-after-miss.jsonl
done; done
