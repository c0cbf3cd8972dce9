#!/usr/bin/env bash
# After the SH rerun (seed 1 of the hold01-instructed config): compare its
# final evaluation with the documented one, export the agent, and measure the
# mode with sampled retries after a miss. The run: release build of 22fbaa2,
# `explorllm train sh-instr-s1.toml --out w01-instr-s1 --quiet` (the example
# config with seed = 1), killed at 37.5k with the session, continued with
# `--resume` from its 35k checkpoint. Export and evaluations: debug build of
# 452d37a.
set -u
cd /work/main
X=/root/.cache/explorllm/target/debug/explorllm
R=runs/s32sh/w01-instr-s1
D=docs/results/sh-research/hold01-instructed-seed1
python3 - <<'PY' > runs/s32sh/compare.txt
import json
def rows(p):
    d=json.load(open(p)); out=[]
    for r in d:
        r=dict(r); r.pop('checkpoint',None); r.pop('wall_s',None); out.append(r)
    return out
a=rows('docs/results/sh-research/hold01-instructed-seed1/final.json')
b=rows('runs/s32sh/w01-instr-s1/final.json')
for x,y in zip(a,b):
    print(x['init'], x['success_rate'], y['success_rate'], 'identical' if x==y else 'DIFFERENT')
PY
$X export $R --out $D/agent
mkdir -p $D/evals
rm -f $D/evals/mode.jsonl $D/evals/sample-after-miss.jsonl
for i in no ao; do for s in 0 1 2; do
  $X eval $D/agent --task sh --init $i --episodes 50 --detector pixel --seed $s --json --save $D/evals/mode.jsonl > /dev/null
  $X eval $D/agent --task sh --init $i --episodes 50 --detector pixel --seed $s --sample-after-miss --json --save $D/evals/sample-after-miss.jsonl > /dev/null
done; done
cp runs/s32sh/after.sh $D/evals/commands.sh
date -u +%FT%TZ > runs/s32sh/after.done
