#!/usr/bin/env bash
# Evaluates every checkpoint of runs/s45/x-sN as it appears (the s44 runs of the
# search from the take-off on, continued from their 40 001-step checkpoint to
# 60 000 steps with `--resume`): export, then the mode on NO and AO, evaluation
# seeds 0-2, 50 episodes, pixel detector. Lines in x-sN-evals.jsonl with the
# step in the file name of the export. Stops after the final checkpoint.
# The controls c-sN (the same seeds without the search, resumed from their
# last checkpoint before the switch) the same way.
# Usage: [MIN_STEP=N] watch.sh RUN START_CHECKPOINT (e.g. x-s1 step-000000040001);
# checkpoints before MIN_STEP are skipped.
cd /work/main/runs/s45
X=./explorllm
R=$1
seen=" $2 "
while true; do
  for c in $(ls $R/checkpoints 2>/dev/null | grep -E '^(step-|final$)' ); do
    case "$seen" in *" $c "*) continue;; esac
    if [ "$c" != final ] && [ $((10#${c#step-})) -lt ${MIN_STEP:-0} ]; then seen="$seen$c "; continue; fi
    sleep 20   # let the writer finish
    A=agents/$R-$c
    mkdir -p agents
    $X export $R/checkpoints/$c --out $A > /dev/null 2>&1 || { echo "export $c failed"; continue; }
    for i in no ao; do for e in 0 1 2; do
      $X eval $A --task sh --init $i --episodes 50 --detector pixel --seed $e --json --save $R-evals.jsonl > /dev/null 2>&1
    done; done
    echo "$c done $(date +%T)"
    seen="$seen$c "
  done
  case "$seen" in *" final "*) break;; esac
  sleep 30
done
