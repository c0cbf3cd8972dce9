#!/usr/bin/env bash
# The main job, from a fresh machine, without network or API key:
#  1. set up (wasm32-wasip2 target), build the Wasm plugins and the CLI;
#  2. check every reference plugin under the sandbox limits;
#  3. generate and select the short-horizon LLM exploration policies from the
#     shipped offline cassettes (hand-written answers, not model recordings);
#  4. train a short-horizon ExploRLLM agent (ε = 0.2) and plain SAC (ε = 0)
#     with the quick budget of examples/sh-quick.toml;
#  5. evaluate both and CaP (the selected policy alone) on SH-NO and SH-AO
#     with the pixel detector;
#  6. write the report folder runs/main/sweep/report: tables (Markdown, JSON),
#     training curves (PNG), and rendered episode frames with the affordance
#     maps overlaid (runs/main/sweep/report/frames).
# Steps are idempotent: a second run skips finished training runs.
set -euo pipefail
cd "$(dirname "$0")/.."
. scripts/env.sh
scripts/setup.sh
echo "== building the Wasm plugins (plugins/, target wasm32-wasip2)"
CARGO_TARGET_DIR=plugins/target cargo build --manifest-path plugins/Cargo.toml --target wasm32-wasip2 --release
echo "== building the CLI"
# The dev profile (dependencies and the hot crates optimised) is the one the
# tests build too, so the main job and the tests share one compilation.
cargo build -p explorllm-cli
bin="$CARGO_TARGET_DIR/debug/explorllm"
wasm=plugins/target/wasm32-wasip2/release
for p in sim_grid detector_colour policy_scripted algorithm_random; do
    echo "== explorllm plugins check $wasm/$p.wasm"
    "$bin" plugins check "$wasm/$p.wasm"
done
out=runs/main
echo "== explorllm policies generate --task sh (offline cassettes)"
"$bin" policies generate --task sh --episodes 20 --out "$out/policies"
echo "== explorllm sweep examples/sh-quick.toml --eps 0,0.2 --seeds 0..1"
"$bin" sweep examples/sh-quick.toml --eps 0,0.2 --seeds 0..1 --out "$out/sweep"
mkdir -p "$out/sweep/evals"
rm -f "$out/sweep/evals/cap.jsonl"
for init in no ao; do
    echo "== explorllm eval --mode cap --init $init"
    "$bin" eval examples/sh-quick.toml --mode cap --init "$init" --episodes 20 --json \
        --save "$out/sweep/evals/cap.jsonl"
done
echo "== explorllm report $out/sweep"
"$bin" report "$out/sweep"
echo "== explorllm frames (episodes of the selected policy, affordance maps overlaid)"
"$bin" frames examples/sh-quick.toml --episodes 2 --out "$out/sweep/report/frames"
echo "== done: see $out/sweep/report/report.md"
