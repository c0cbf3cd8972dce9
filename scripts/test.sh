#!/usr/bin/env bash
# Runs every test: the host workspace (which builds the Wasm plugins of
# plugins/ on first use) and the native tests of the plugins workspace.
set -euo pipefail
cd "$(dirname "$0")/.."
. scripts/env.sh
scripts/setup.sh
# TensorBoard's own reader checks our event files (host/explorllm/tests/
# tensorboard_reader.rs); it lives in a virtual environment of its own.
venv="$HOME/.cache/explorllm/venv-tensorboard"
if [ ! -x "$venv/bin/python3" ] || ! "$venv/bin/python3" -c "import tensorboard" 2>/dev/null; then
    echo "test: installing tensorboard into $venv (for the event-file check)"
    if ! { python3 -m venv "$venv" && "$venv/bin/pip" install --quiet tensorboard; }; then
        echo "test: NOTICE: tensorboard could not be installed; the TensorBoard reader checks will be skipped." >&2
    fi
fi
[ -x "$venv/bin/python3" ] && export PATH="$venv/bin:$PATH"
cargo test --workspace
CARGO_TARGET_DIR=plugins/target cargo test --manifest-path plugins/Cargo.toml -p explorllm-reference-core
