#!/usr/bin/env bash
# Runs every test: the host workspace (which builds the Wasm plugins of
# plugins/ on first use) and the native tests of the plugins workspace.
set -euo pipefail
cd "$(dirname "$0")/.."
. scripts/env.sh
scripts/setup.sh
cargo test --workspace
CARGO_TARGET_DIR=plugins/target cargo test --manifest-path plugins/Cargo.toml -p explorllm-reference-core
