#!/bin/bash
# Paper Tables 1 and 3 for the best SH config (resent seed 4, 45k).
set -u
B=../bin/explorllm-s14
R=resent-s4   # the run folder (its logs: docs/results/sh-research/resent-seed4; the checkpoint is not committed)
export RAYON_NUM_THREADS=1
for init in no ao; do
  for split in "--colors unseen" "--letters unseen"; do
    for st in "" "--stochastic"; do
      nice -n 10 $B eval $R --init $init $split $st --episodes 50 --detector pixel --json --save tables-s4/splits.jsonl > /dev/null 2>>tables-s4/err.log
    done
  done
  for m in socratic inner-monologue; do
    for split in "" "--colors unseen" "--letters unseen"; do
      for st in "" "--stochastic"; do
        nice -n 10 $B eval $R --mode $m --task lh --init $init $split $st --episodes 50 --detector pixel --json --save tables-s4/planner.jsonl > /dev/null 2>>tables-s4/err.log
      done
    done
  done
done
echo done > tables-s4/DONE
