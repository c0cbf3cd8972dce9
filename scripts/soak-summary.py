#!/usr/bin/env python3
"""Summarises a soak run's RSS series (from scripts/rss-sampler.sh).

Usage: scripts/soak-summary.py RSS.csv RUN_DIR [--full-after-step N]
Prints a Markdown table (one row per 5 minutes) and the memory statistics
after the replay buffer is full: min, max, mean, and the least-squares slope
in MiB per hour. RUN_DIR's checkpoints (loop.json) and eval.csv give the
steps reached.
"""
import csv
import sys


def main():
    rss_path, run = sys.argv[1], sys.argv[2]
    full_after_min = float(sys.argv[3]) if len(sys.argv) > 3 else 15.0
    rows = list(csv.DictReader(open(rss_path)))
    t = [int(r["elapsed_s"]) / 60 for r in rows]
    mib = [int(r["rss_kib"]) / 1024 for r in rows]
    print("| minute | UTC | RSS (MiB) |\n|---|---|---|")
    for i, r in enumerate(rows):
        if i % 5 == 0 or i == len(rows) - 1:
            print(f"| {t[i]:.0f} | {r['utc']} | {mib[i]:.1f} |")
    sel = [(x, y) for x, y in zip(t, mib) if x >= full_after_min]
    xs, ys = [x for x, _ in sel], [y for _, y in sel]
    n = len(xs)
    mx, my = sum(xs) / n, sum(ys) / n
    slope = sum((x - mx) * (y - my) for x, y in zip(xs, ys)) / sum((x - mx) ** 2 for x in xs)
    half = n // 2
    print()
    print(f"samples: {len(rows)} over {t[-1]:.0f} min; after minute {full_after_min:.0f} "
          f"(buffer full): {n} samples, RSS min {min(ys):.1f} MiB, max {max(ys):.1f} MiB, "
          f"mean {my:.1f} MiB; first half mean {sum(ys[:half]) / half:.1f} MiB, "
          f"second half mean {sum(ys[half:]) / (n - half):.1f} MiB; "
          f"least-squares slope {slope * 60:+.2f} MiB/hour")
    evals = list(csv.DictReader(open(f"{run}/eval.csv")))
    print(f"periodic evaluations: {len(evals)} (steps {', '.join(e['step'] for e in evals)})")


if __name__ == "__main__":
    main()
