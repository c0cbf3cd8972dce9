#!/usr/bin/env bash
# After the LH run of the best LH config with the search from the take-off
# on (runs/s46/lh-x-s0: examples/lh-paper-research-crop2-resent-a001-hold01-opening.toml
# plus the SH example's residual_argmax_* keys, seed 0, 100 000 steps,
# trained with `./explorllm train lh-x-s0.toml --out lh-x-s0 --quiet` from
# runs/s46): keep the logs and the exported agent under
# docs/results/lh-paper/DEST and evaluate the agent from the export as the
# kept seed-0 run of the same config without the search was
# (docs/results/lh-paper/hold-opening-seed0): the mode on evaluation seeds
# 0-2 (traced on seed 0), sampled, noisy ground truth, retries sampled
# after a miss on seeds 0-2, unseen colours and letters (mode and sampled,
# NO), and qmap of the first, second and third grasp. 50 episodes, pixel
# detector unless said. Usage: lh-final.sh RUN DEST
set -u
cd /work/main
X=${X:-runs/s46/explorllm}
S=runs/s46/$1
D=docs/results/lh-paper/$2
A=$D/agent
mkdir -p $D/evals
cp $S/config.toml $S/episodes.csv $S/metrics.csv $S/eval.csv $S/final.json $S/done.json $D/
[ -d $A ] || $X export $S --out $A
rm -f $D/evals/*.jsonl $D/evals/*.jsonl.gz
# two streams side by side (each evaluation uses about one core), each
# saving into its own files, joined at the end
starts() {  # $1: no|ao, $2: the stream's file suffix
  local i=$1 x=$2
  for s in 0 1 2; do
    T=""; [ $s = 0 ] && T="--trace $D/evals/trace-lh-$i.jsonl"
    $X eval $A --task lh --init $i --episodes 50 --detector pixel --seed $s --json --save $D/evals/mode.$x $T > /dev/null
    $X eval $A --task lh --init $i --episodes 50 --detector pixel --seed $s --sample-after-miss --json --save $D/evals/sample-after-miss.$x > /dev/null
  done
  gzip -f $D/evals/trace-lh-$i.jsonl
  $X eval $A --task lh --init $i --episodes 50 --detector pixel --stochastic --json --save $D/evals/sampled.$x > /dev/null
  $X eval $A --task lh --init $i --episodes 50 --detector gt --json --save $D/evals/noisy-gt.$x > /dev/null
}
(
starts no a
for split in "--colors unseen" "--letters unseen"; do for st in "" "--stochastic"; do
  $X eval $A --task lh --init no $split $st --episodes 50 --detector pixel --json --save $D/evals/splits.a > /dev/null
done; done
) &
starts ao b
for n in 0 1 2; do
  T=$(mktemp -d)
  $X qmap $A --task lh --episodes 50 --after-places $n --out $T/q 2>/dev/null > $T/lines
  tail -1 $T/lines > $D/evals/qmap-after$n-summary.json
  head -n -1 $T/lines > $D/evals/qmap-after$n.md   # the Markdown table
  rm -rf $T
done
wait
for f in mode sample-after-miss sampled noisy-gt splits; do
  cat $D/evals/$f.a $D/evals/$f.b 2>/dev/null > $D/evals/$f.jsonl
  rm -f $D/evals/$f.a $D/evals/$f.b
done
cp runs/s46/lh-final.sh $D/evals/commands.sh
cp runs/s46/lh-x-s0.toml $D/
date -u +%FT%TZ
