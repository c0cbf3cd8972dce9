#!/usr/bin/env bash
# Seed 1 (run folder runs/s32): the config is the example with seed = 1 and name ...-opening-s1;
# trained with `explorllm train lh-hold-opening-s1.toml --out lh-hold-opening-s1 --quiet`.
# After the LH hold-head + openings run, seed 1: the final agent with the mode,
# sampled and noisy ground truth, traces of the mode, Q-maps of the first,
# second and third grasp, then other evaluation scenes and unseen splits.
set -u
cd "$(dirname "$0")"
B=./explorllm-s32   # release build of 22fbaa2 (the binary of seed 0's run)
R=${R:-lh-hold-opening-s1}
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
#!/usr/bin/env bash
# After seed 1's post-evals: export the agent and the sample-after-miss evals (debug build of bd58d97+).
set -u
cd /work/main
X=/root/.cache/explorllm/target/debug/explorllm
D=docs/results/lh-paper/hold-opening-seed1
mkdir -p $D/evals
$X export runs/s32/lh-hold-opening-s1 --out $D/agent
rm -f $D/evals/sample-after-miss.jsonl
for i in no ao; do for s in 0 1 2; do
  $X eval $D/agent --task lh --init $i --episodes 50 --detector pixel --seed $s --sample-after-miss --json --save $D/evals/sample-after-miss.jsonl > /dev/null
done; done
R=runs/s32/lh-hold-opening-s1
cp $R/{config.toml,done.json,episodes.csv,eval.csv,final.json,metrics.csv} $D/
cp runs/s32/lh-evals/*.jsonl $D/evals/
for n in 0 1 2; do
  cp runs/s32/qmap-lh-hold-opening-s1-after$n.summary.json $D/evals/qmap-after$n-summary.json
  cp runs/s32/qmap-lh-hold-opening-s1-after$n.lines.jsonl $D/evals/qmap-after$n.md   # qmap's stdout: Markdown table, then its JSON line
done
for i in no ao; do gzip -c runs/s32/lh-traces/mode-$i.jsonl > $D/evals/trace-lh-$i.jsonl.gz; done
date -u +%FT%TZ > runs/s32/after.done
