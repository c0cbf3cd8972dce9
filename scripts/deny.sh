#!/usr/bin/env bash
# Dependency checks with cargo-deny (deny.toml): licences, bans and sources
# of both workspaces (host and plugins/), and RustSec advisories when the
# advisory database can be fetched. Installs cargo-deny into ~/.cargo/bin
# the first time (`cargo install cargo-deny --locked`: about 12 minutes on
# a loaded 2-core machine, then cached).
#
# Without network access to github.com the advisory database cannot be
# fetched: the advisories check is then skipped with a notice, and the
# other checks still run. If cargo-deny cannot be installed at all, the
# checks are skipped with a notice, unless EXPLORLLM_REQUIRE_DENY=1.
set -euo pipefail
cd "$(dirname "$0")/.."
. scripts/env.sh

if ! command -v cargo-deny >/dev/null 2>&1; then
    echo "deny: installing cargo-deny (cargo install cargo-deny --locked; takes minutes, once)"
    start=$(date +%s)
    # Its own target directory, so the shared one keeps the project's builds.
    if ! CARGO_TARGET_DIR="$HOME/.cache/explorllm/cargo-deny-build" \
        cargo install cargo-deny --locked --quiet; then
        echo "deny: NOTICE: cargo-deny could not be installed; licence, ban, source and advisory checks NOT run." >&2
        [ "${EXPLORLLM_REQUIRE_DENY:-0}" = 1 ] && exit 1
        exit 0
    fi
    echo "deny: installed cargo-deny in $(( $(date +%s) - start )) s"
fi

for manifest in Cargo.toml plugins/Cargo.toml; do
    # cargo-deny reads every crate of the lock file, those of other targets
    # (Windows, macOS) too, which a Linux build never downloads; fetch them.
    if ! cargo fetch --manifest-path "$manifest" --quiet; then
        echo "deny: NOTICE: cargo fetch failed for $manifest; the offline checks below may fail for crates not yet downloaded." >&2
    fi
    echo "== cargo deny check licenses bans sources ($manifest)"
    cargo deny --offline --manifest-path "$manifest" check licenses bans sources
done

if cargo deny fetch db >/dev/null 2>&1; then
    for manifest in Cargo.toml plugins/Cargo.toml; do
        echo "== cargo deny check advisories ($manifest)"
        cargo deny --offline --manifest-path "$manifest" check advisories
    done
else
    echo "deny: NOTICE: the RustSec advisory database (github.com/RustSec/advisory-db) cannot be fetched" >&2
    echo "deny:         from this machine; the advisories check was NOT run. Licences, bans and sources were." >&2
fi
