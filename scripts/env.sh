# Sourced by the other scripts: one cargo target directory outside the
# clone, so that repeated runs (and CI runs from fresh clones) are incremental.
export CARGO_TARGET_DIR="${CARGO_TARGET_DIR:-$HOME/.cache/explorllm/target}"
export CARGO_TERM_COLOR="${CARGO_TERM_COLOR:-never}"
