#!/usr/bin/env bash
# What swapping one plugin for its Wasm component costs, end to end: for each
# kind, the same short training run with the native plugin and then with the
# component, back to back, printing training steps per second (from the last
# row of metrics.csv: steps / session seconds, no periodic evaluation).
# The per-call costs are `explorllm bench swap`. docs/plugin-costs.md holds
# the figures of one run and the command that produced them.
#
# Usage: scripts/bench-swaps.sh [STEPS] [OUT]   (default 2000 runs/bench-swaps)
# EXPLORLLM names the binary (default: the release build, built if missing).
set -euo pipefail
cd "$(dirname "$0")/.."
. scripts/env.sh
steps="${1:-2000}"
out="${2:-runs/bench-swaps}"
bin="${EXPLORLLM:-$CARGO_TARGET_DIR/release/explorllm}"
if [ ! -x "$bin" ]; then
    cargo build --release -p explorllm-cli
fi
CARGO_TARGET_DIR=plugins/target cargo build --quiet --manifest-path plugins/Cargo.toml --target wasm32-wasip2 --release
wasm="$PWD/plugins/target/wasm32-wasip2/release"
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

echo "| kind | native | wasm | steps | native steps/s | wasm steps/s | native ÷ wasm |"
echo "|---|---|---|---:|---:|---:|---:|"
row() { # kind native-spec wasm-spec native-config wasm-config [steps]
    "$bin" train "$out/$4.toml" --out "$out/$4" --quiet > /dev/null
    "$bin" train "$out/$5.toml" --out "$out/$5" --quiet > /dev/null
    local a b
    a=$(steps_per_s "$out/$4")
    b=$(steps_per_s "$out/$5")
    echo "| $1 | \`$2\` | \`$3\` | ${6:-$steps} | $(printf %.1f "$a") | $(printf %.1f "$b") | $(awk "BEGIN{printf \"%.2f\", $a/$b}") |"
}

toy_sim=builtin:toy-tabletop; toy_det=builtin:toy-ground-truth
toy_pol=builtin:toy-rule; toy_alg=builtin:toy-tabular
config sim-native "$toy_sim" "$toy_det" "$toy_pol" "$toy_alg" 0.2
config sim-wasm "wasm:$wasm/sim_kinematic.wasm" "$toy_det" "$toy_pol" "$toy_alg" 0.2
row sim "$toy_sim" wasm:sim_kinematic.wasm sim-native sim-wasm
config policy-native "$toy_sim" "$toy_det" "$toy_pol" "$toy_alg" 1.0
config policy-wasm "$toy_sim" "$toy_det" "wasm:$wasm/policy_rule.wasm" "$toy_alg" 1.0
row "policy (ε = 1)" "$toy_pol" wasm:policy_rule.wasm policy-native policy-wasm
config alg-native "$toy_sim" "$toy_det" "$toy_pol" "$toy_alg" 0.2
config alg-wasm "$toy_sim" "$toy_det" "$toy_pol" "wasm:$wasm/algorithm_tabular.wasm" 0.2
row algorithm "$toy_alg" wasm:algorithm_tabular.wasm alg-native alg-wasm
# The rapier3d scenes are slower: a quarter of the steps.
config det-native builtin:rapier-tabletop builtin:pixel "$toy_pol" "$toy_alg" 0.2 $((steps / 4))
config det-wasm builtin:rapier-tabletop "wasm:$wasm/detector_pixel.wasm" "$toy_pol" "$toy_alg" 0.2 $((steps / 4))
row "detector (rapier, pixels in training)" builtin:pixel wasm:detector_pixel.wasm det-native det-wasm $((steps / 4))
