#!/usr/bin/env bash
# Evaluates every checkpoint of runs/s47/x-s2 as it appears (seed 2 of the
# search from the take-off on, trained from the start to 60 000 steps):
# export, then the mode on NO and AO, evaluation seeds 0-2, 50 episodes,
# pixel detector. Lines in x-s2-evals.jsonl with the step in the file name of
# the export. Stops after the final checkpoint. The control c-s2 (the same
# seed without the search, branched from x-s2's 35 007-step checkpoint,
# before its switch, with `train --branch-from`) the same way.
# Usage: [MIN_STEP=N] watch.sh RUN START_CHECKPOINT (e.g. x-s2 "");
# checkpoints before MIN_STEP are skipped.
cd /work/main/runs/s47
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
