#!/usr/bin/env bash
# The main job. For now: set up, build the Wasm plugins and the CLI, and
# check every reference plugin under the sandbox limits.
set -euo pipefail
cd "$(dirname "$0")/.."
. scripts/env.sh
scripts/setup.sh
echo "== building the Wasm plugins (plugins/, target wasm32-wasip2)"
CARGO_TARGET_DIR=plugins/target cargo build --manifest-path plugins/Cargo.toml --target wasm32-wasip2 --release
echo "== building the CLI (dev profile: dependencies are optimised there too)"
cargo build -p explorllm-cli
bin="$CARGO_TARGET_DIR/debug/explorllm"
wasm=plugins/target/wasm32-wasip2/release
for p in sim_grid detector_colour policy_scripted algorithm_random; do
    echo "== explorllm plugins check $wasm/$p.wasm"
    "$bin" plugins check "$wasm/$p.wasm"
done
echo "== explorllm plugins list"
"$bin" plugins list
echo "== explorllm bench plugin (dev profile; report figures from a --release build)"
"$bin" bench plugin
