#!/usr/bin/env bash
# What swapping one plugin for its Wasm component costs, end to end: for each
# kind, the same short training run with the native plugin and then with the
# component, alternating, printing training steps per second (from the last
# row of metrics.csv: steps / session seconds, no periodic evaluation) and
# the CPU time per step (see `row` below).
# The per-call costs are `explorllm bench swap`. docs/plugin-costs.md holds
# the figures of one run and the command that produced them.
#
# Usage: scripts/bench-swaps.sh [STEPS] [OUT] [REPEATS]
#   (default 5000 runs/bench-swaps 3; the rapier3d row takes STEPS / 10)
# EXPLORLLM names the binary (default: the release build, built if missing).
set -euo pipefail
cd "$(dirname "$0")/.."
. scripts/env.sh
steps="${1:-5000}"
out="${2:-runs/bench-swaps}"
repeats="${3:-3}"
bin="${EXPLORLLM:-$CARGO_TARGET_DIR/release/explorllm}"
if [ ! -x "$bin" ]; then
    cargo build --release -p explorllm-cli
fi
CARGO_TARGET_DIR=plugins/target cargo build --quiet --manifest-path plugins/Cargo.toml --target wasm32-wasip2 --release
wasm="$PWD/plugins/target/wasm32-wasip2/release"
# glibc returns the heap's top to the kernel after frees (trim) and serves
# blocks above 128 KiB (a 224 x 224 frame) by mmap, so a run whose other
# allocations happen to keep the heap from shrinking skips ~100 µs of page
# faults per step and looks faster for reasons that are not the plugin's.
# Both sides run with the same fixed thresholds, so the ratio is the swap's.
# Set GLIBC_TUNABLES= (empty) to measure glibc's defaults.
export GLIBC_TUNABLES="${GLIBC_TUNABLES-glibc.malloc.mmap_threshold=4194304:glibc.malloc.trim_threshold=268435456}"
rm -rf "$out"
mkdir -p "$out"

# A toy-stack config (kinematic tabletop, noisy ground truth, rule policy,
# tabular learner), or the rapier one for the detector (pixels in training).
config() { # name sim detector policy algorithm epsilon [steps]
    local n="${7:-$steps}"
    cat > "$out/$1.toml" <<TOML
name = "$1"
[task]
task = "sh"
[train]
seed = 0
total_steps = $n
warmup_steps = $((n / 5))
epsilon = $6
learning_starts = 100
log_every = $((n / 4))
checkpoint_every = $n
window = 50
[eval]
every = 0
episodes = 1
inits = ["no"]
[sim]
plugin = "$2"
[detector]
plugin = "$3"
[policy]
plugin = "$4"
[algorithm]
plugin = "$5"
TOML
}

steps_per_s() { # run folder
    grep ',time/steps_per_s,' "$1/metrics.csv" | tail -1 | cut -d, -f3
}

echo "(medians of $repeats runs per side, native and wasm alternating; steps/s is wall-clock, µs/step is CPU time)"
echo "| kind | native | wasm | steps | native steps/s | wasm steps/s | native CPU µs/step | wasm CPU µs/step | CPU wasm ÷ native |"
echo "|---|---|---|---:|---:|---:|---:|---:|---:|"
median() { sort -g | awk '{v[NR]=$1} END {print v[int((NR+1)/2)]}'; }

# CPU seconds (user + system) of one training run.
cpu_s() { # config out
    local TIMEFORMAT='%U %S' t
    t=$( { time "$bin" train "$1" --out "$2" --quiet > /dev/null 2> "$2.err"; } 2>&1 ) || {
        echo "error: explorllm train $1 failed:" >&2
        cat "$2.err" >&2
        exit 1
    }
    [ -f "$2/done.json" ] || { echo "error: $2 did not finish" >&2; exit 1; }
    awk -v t="$t" 'BEGIN{split(t, a, " "); print a[1] + a[2]}'
}

# Runs the native and the Wasm config $repeats times each, alternating, and
# reports per side the median wall-clock steps/s and the CPU time per step:
# (CPU of the run - CPU of the same config cut to 1 step) / (steps - 1),
# which leaves out start-up (compiling components) and the final evaluation,
# and which a loaded machine disturbs far less than wall-clock time.
row() { # kind native-spec wasm-spec native-config wasm-config [steps]
    local n="${6:-$steps}" a=() b=() ca=() cb=() i side cfg
    for cfg in "$4" "$5"; do
        sed -e "s/^total_steps = .*/total_steps = 1/" -e "s/^warmup_steps = .*/warmup_steps = 0/" \
            "$out/$cfg.toml" > "$out/$cfg-1step.toml"
    done
    for i in $(seq 1 "$repeats"); do
        for side in 4 5; do
            cfg="${!side}"
            local full one
            full=$(cpu_s "$out/$cfg.toml" "$out/$cfg-$i")
            one=$(cpu_s "$out/$cfg-1step.toml" "$out/$cfg-1step-$i")
            local us
            us=$(awk -v f="$full" -v o="$one" -v n="$n" 'BEGIN{printf "%.1f", (f - o) * 1e6 / (n - 1)}')
            if [ "$side" = 4 ]; then
                a+=("$(steps_per_s "$out/$cfg-$i")"); ca+=("$us")
            else
                b+=("$(steps_per_s "$out/$cfg-$i")"); cb+=("$us")
            fi
        done
    done
    local ma mb pa pb
    ma=$(printf '%s\n' "${a[@]}" | median)
    mb=$(printf '%s\n' "${b[@]}" | median)
    pa=$(printf '%s\n' "${ca[@]}" | median)
    pb=$(printf '%s\n' "${cb[@]}" | median)
    echo "| $1 | \`$2\` | \`$3\` | $n | $(printf %.1f "$ma") | $(printf %.1f "$mb") | $pa | $pb | $(awk "BEGIN{printf \"%.2f\", $pb/$pa}") |"
}

toy_sim=builtin:toy-tabletop; toy_det=builtin:toy-ground-truth
toy_pol=builtin:toy-rule; toy_alg=builtin:toy-tabular
config sim-native "$toy_sim" "$toy_det" "$toy_pol" "$toy_alg" 0.2
config sim-wasm "wasm:$wasm/sim_kinematic.wasm" "$toy_det" "$toy_pol" "$toy_alg" 0.2
row sim "$toy_sim" wasm:sim_kinematic.wasm sim-native sim-wasm
config policy-native "$toy_sim" "$toy_det" "$toy_pol" "$toy_alg" 1.0
config policy-wasm "$toy_sim" "$toy_det" "wasm:$wasm/policy_rule.wasm" "$toy_alg" 1.0
sed -i 's/^warmup_steps = .*/warmup_steps = 0/' "$out/policy-native.toml" "$out/policy-wasm.toml"
row "policy (ε = 1, no warm-up)" "$toy_pol" wasm:policy_rule.wasm policy-native policy-wasm
config alg-native "$toy_sim" "$toy_det" "$toy_pol" "$toy_alg" 0.2
config alg-wasm "$toy_sim" "$toy_det" "$toy_pol" "wasm:$wasm/algorithm_tabular.wasm" 0.2
row algorithm "$toy_alg" wasm:algorithm_tabular.wasm alg-native alg-wasm
# The rapier3d scenes are slower: a tenth of the steps.
config det-native builtin:rapier-tabletop builtin:pixel "$toy_pol" "$toy_alg" 0.2 $((steps / 10))
config det-wasm builtin:rapier-tabletop "wasm:$wasm/detector_pixel.wasm" "$toy_pol" "$toy_alg" 0.2 $((steps / 10))
row "detector (rapier, pixels in training)" builtin:pixel wasm:detector_pixel.wasm det-native det-wasm $((steps / 10))
