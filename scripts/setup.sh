#!/usr/bin/env bash
# Installs what building explorllm needs besides the stable Rust toolchain:
# the wasm32-wasip2 target for the plugins. Safe to run again.
set -euo pipefail

if ! command -v cargo >/dev/null 2>&1; then
    echo "error: cargo not found. Install Rust (stable, 1.95 or newer) with rustup first." >&2
    exit 1
fi
if command -v rustup >/dev/null 2>&1; then
    if ! rustup target list --installed | grep -qx wasm32-wasip2; then
        echo "setup: installing the wasm32-wasip2 target (rustup target add wasm32-wasip2)"
        if ! rustup target add wasm32-wasip2; then
            echo "error: could not install the wasm32-wasip2 target; the Wasm plugins cannot be built." >&2
            echo "       Run 'rustup target add wasm32-wasip2' by hand (it needs network access once)." >&2
            exit 1
        fi
    fi
else
    sysroot="$(rustc --print sysroot)"
    if [ ! -d "$sysroot/lib/rustlib/wasm32-wasip2" ]; then
        echo "error: rustup is missing and the wasm32-wasip2 target is not installed in $sysroot." >&2
        echo "       Install the target for this toolchain; the Wasm plugins cannot be built without it." >&2
        exit 1
    fi
fi
