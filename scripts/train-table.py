#!/usr/bin/env python3
"""Training episodes of a run, per block of steps, as Markdown (Python 3, no packages).

Reads RUN/episodes.csv (written by `explorllm train`) and prints one row per
block of `--every` training steps (by the step an episode ended at): the
episodes that ended in it, their success rate, mean return, mean low-level
error steps and the share of exploration steps. Where the log has the
`opening_places` column (runs with `[task] opening_fraction`, from the build
that added it), the block is also split into plain episodes and opened ones
(the agent took over after the exploration policy had placed 1 or 2
letters): an opened episode has fewer letters left, so its success and
return are not comparable with a plain one's, and the plain columns are the
ones to compare with a run without openings.

usage: scripts/train-table.py RUN_DIR [--every STEPS]
"""
import argparse
import csv
import os
import signal
import sys


def rate(rows, key):
    return sum(float(r[key]) for r in rows) / len(rows) if rows else float("nan")


def steps_label(n):
    return f"{n // 1000}k" if n % 1000 == 0 else str(n)


def cell(rows, key, fmt):
    return format(rate(rows, key), fmt) if rows else "–"


def main():
    signal.signal(signal.SIGPIPE, signal.SIG_DFL)  # quiet under `| head`
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("run", help="a run folder of `explorllm train`")
    ap.add_argument("--every", type=int, default=10000, help="steps per row (default 10000)")
    a = ap.parse_args()
    if a.every <= 0:
        sys.exit("--every must be a positive number of steps")
    path = os.path.join(a.run, "episodes.csv")
    try:
        with open(path, newline="") as f:
            rows = list(csv.DictReader(f))
    except OSError as e:
        sys.exit(f"cannot read {path}: {e.strerror}; give a run folder of `explorllm train`")
    need = {"step", "success", "return", "length", "low_level_errors", "explore_steps"}
    if not rows or not need <= set(rows[0]):
        sys.exit(f"{path} has no episodes, or not the columns {sorted(need)}")
    split = "opening_places" in rows[0]
    blocks = {}
    for r in rows:
        blocks.setdefault((int(r["step"]) - 1) // a.every, []).append(r)
    head = "| steps | episodes | success | return | low-level errors | explore share |"
    line = "|---|---|---|---|---|---|"
    if split:
        head += " plain: episodes, success, return | opened: episodes, success, return |"
        line += "---|---|"
    print(head)
    print(line)
    for b, rs in sorted(blocks.items()):
        lo, hi = b * a.every, (b + 1) * a.every
        steps = sum(int(r["length"]) for r in rs)
        explore = sum(int(r["explore_steps"]) for r in rs) / max(steps, 1)
        out = (
            f"| {steps_label(lo)}–{steps_label(hi)} | {len(rs)} | {rate(rs, 'success'):.3f} "
            f"| {rate(rs, 'return'):.2f} | {rate(rs, 'low_level_errors'):.1f} | {explore:.3f} |"
        )
        if split:
            plain = [r for r in rs if r["opening_places"] in ("", "0")]
            opened = [r for r in rs if r["opening_places"] not in ("", "0")]
            for part in (plain, opened):
                out += (
                    f" {len(part)}, {cell(part, 'success', '.3f')}, {cell(part, 'return', '.2f')} |"
                )
        print(out)


if __name__ == "__main__":
    main()
