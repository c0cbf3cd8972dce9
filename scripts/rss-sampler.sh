#!/usr/bin/env bash
# Samples the resident set size of a process every INTERVAL seconds into a
# CSV (elapsed_s,utc,rss_kib,vsz_kib,threads[,step]) until the process ends.
# With RUN_DIR (an `explorllm train --out` folder) it also records the step
# of the last finished episode (from RUN_DIR/episodes.csv).
# Usage: scripts/rss-sampler.sh PID OUT.csv [INTERVAL_S] [RUN_DIR]
set -euo pipefail
pid="$1"
out="$2"
interval="${3:-60}"
run="${4:-}"
header="elapsed_s,utc,rss_kib,vsz_kib,threads"
[ -n "$run" ] && header="$header,step"
echo "$header" > "$out"
start=$(date +%s)
while kill -0 "$pid" 2>/dev/null; do
    line=$(ps -o rss=,vsz=,nlwp= -p "$pid" 2>/dev/null || true)
    [ -z "$line" ] && break
    read -r rss vsz nlwp <<< "$line"
    now=$(date +%s)
    row="$((now - start)),$(date -u +%H:%M:%S),$rss,$vsz,$nlwp"
    if [ -n "$run" ]; then
        row="$row,$(tail -n 1 "$run/episodes.csv" 2>/dev/null | cut -d, -f1)"
    fi
    echo "$row" >> "$out"
    sleep "$interval"
done
