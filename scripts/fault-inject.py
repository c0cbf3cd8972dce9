#!/usr/bin/env python3
"""Fault injection for `explorllm train`: SIGKILL at random points, resume, compare.

For each trial a fresh run is started, killed with SIGKILL one or more times
(at a random moment, or -- with the pause hook -- while a checkpoint or log
file is being written), resumed with `--resume` until it finishes, and then
compared with an uninterrupted reference run of the same config and seed:
episodes.csv, eval.csv and metrics.csv (minus the wall-clock rows) must be
identical, final.json must give the same evaluations, and the final
checkpoint must load (loop.json parses, its step is the budget).

The pause hook: with EXPLORLLM_FAULT_PAUSE_MS set, every atomic write of the
run (checkpoint files, the `latest` pointer, final.json, done.json) pauses
between writing its temporary file and renaming it; in `write` mode the
script polls the run folder and kills the process as soon as a temporary
file or checkpoint folder appears, i.e. inside a write.

Usage:
  scripts/fault-inject.py --bin BIN --config CFG --trials 20 --out DIR [--mode random|write|mixed]
Writes DIR/trials.csv and prints a table.
"""
import argparse
import csv
import json
import os
import random
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

WALL_ROWS = ("time/steps_per_s",)


def run_until_done(bin_, cfg, out, env, kill_plan, rng, mode, poll=0.005):
    """Runs `train` (resuming) until done.json exists; kills per kill_plan.

    kill_plan: number of kills to inflict. Returns (kills, where) with one
    note per kill.
    """
    notes = []
    sessions = 0
    while True:
        args = [bin_, "train", str(cfg), "--out", str(out), "--quiet"]
        if sessions > 0:
            args.append("--resume")
        sessions += 1
        p = subprocess.Popen(args, env=env, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)
        killed = False
        if len(notes) < kill_plan:
            kind = mode if mode != "mixed" else rng.choice(["random", "write"])
            start = time.monotonic()
            if kind == "random":
                delay = rng.uniform(0.05, env_budget_s(env))
                while p.poll() is None and time.monotonic() - start < delay:
                    time.sleep(poll)
                if p.poll() is None:
                    p.send_signal(signal.SIGKILL)
                    killed = True
                    notes.append(f"random@{time.monotonic() - start:.2f}s")
            else:
                # Skip a random number of writes, then kill inside the next one.
                skip = rng.randint(0, 6)
                seen = set()
                while p.poll() is None:
                    tmp = [x for x in list_tmp(out) if x not in seen]
                    if tmp:
                        if skip == 0:
                            p.send_signal(signal.SIGKILL)
                            killed = True
                            notes.append("in-write:" + tmp[0])
                            break
                        skip -= 1
                        seen.update(tmp)
                    time.sleep(poll)
        _, err = p.communicate()
        if killed:
            continue
        if p.returncode != 0:
            raise RuntimeError(f"train exited {p.returncode}: {err.decode()[-2000:]}")
        if (out / "done.json").exists():
            return notes, sessions


def env_budget_s(env):
    return float(env.get("FAULT_KILL_WINDOW_S", "3"))


def list_tmp(out):
    found = []
    for d in (out, out / "checkpoints"):
        try:
            for name in os.listdir(d):
                if name.endswith(".tmp"):
                    found.append(f"{d.name}/{name}")
        except FileNotFoundError:
            pass
    return found


def read_rows(path, drop_wall=False):
    with open(path, newline="") as f:
        rows = list(csv.reader(f))
    if drop_wall:
        rows = [r for r in rows if len(r) < 2 or r[1] not in WALL_ROWS]
    return rows


def final_evals(out):
    data = json.loads((out / "final.json").read_text())
    keep = ("task", "init", "episodes", "success_rate", "low_level_error_rate", "mean_return", "train_step")
    return [{k: r.get(k) for k in keep} for r in data]


def compare(ref, out):
    problems = []
    for name, drop in (("episodes.csv", False), ("eval.csv", False), ("metrics.csv", True)):
        a, b = read_rows(ref / name, drop), read_rows(out / name, drop)
        if a != b:
            first = next((i for i, (x, y) in enumerate(zip(a, b)) if x != y), min(len(a), len(b)))
            problems.append(f"{name}: {len(b)} rows vs {len(a)}, first difference at row {first}")
    if final_evals(ref) != final_evals(out):
        problems.append("final.json evaluations differ")
    loop = json.loads((out / "checkpoints" / "final" / "loop.json").read_text())
    ref_loop = json.loads((ref / "checkpoints" / "final" / "loop.json").read_text())
    if loop["step"] != ref_loop["step"] or loop["episode"] != ref_loop["episode"]:
        problems.append(f"final checkpoint at step {loop['step']} episode {loop['episode']}, "
                        f"reference {ref_loop['step']} {ref_loop['episode']}")
    if not (out / "checkpoints" / "final" / "learner.bin").stat().st_size:
        problems.append("final learner.bin is empty")
    return problems


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--bin", required=True)
    ap.add_argument("--config", required=True, type=Path)
    ap.add_argument("--trials", type=int, default=20)
    ap.add_argument("--out", required=True, type=Path)
    ap.add_argument("--mode", default="mixed", choices=["random", "write", "mixed"])
    ap.add_argument("--max-kills", type=int, default=3, help="kills per trial: 1..N")
    ap.add_argument("--pause-ms", type=int, default=30, help="EXPLORLLM_FAULT_PAUSE_MS for write kills")
    ap.add_argument("--seed", type=int, default=1)
    args = ap.parse_args()
    rng = random.Random(args.seed)
    if args.out.exists():
        shutil.rmtree(args.out)
    args.out.mkdir(parents=True)
    env = dict(os.environ)
    env["EXPLORLLM_FAULT_PAUSE_MS"] = str(args.pause_ms)
    env.setdefault("RAYON_NUM_THREADS", "1")

    ref = args.out / "reference"
    t0 = time.monotonic()
    run_until_done(args.bin, args.config, ref, env, 0, rng, "random")
    ref_s = time.monotonic() - t0
    env["FAULT_KILL_WINDOW_S"] = str(max(ref_s * 0.9, 0.2))
    print(f"reference run: {ref_s:.1f} s", flush=True)

    rows = []
    for t in range(args.trials):
        out = args.out / f"trial-{t:02d}"
        kills = rng.randint(1, args.max_kills)
        t1 = time.monotonic()
        try:
            notes, sessions = run_until_done(args.bin, args.config, out, env, kills, rng, args.mode)
            problems = compare(ref, out)
        except Exception as e:  # a failed resume is a finding, not a crash of the script
            notes, sessions, problems = [], 0, [f"error: {e}"]
        verdict = "ok" if not problems else "FAIL: " + "; ".join(problems)
        rows.append([t, len(notes), sessions, " ".join(notes), f"{time.monotonic() - t1:.1f}", verdict])
        print(f"trial {t:2d}: {len(notes)} kill(s) [{' '.join(notes)}], {sessions} sessions: {verdict}", flush=True)
        if not problems:
            shutil.rmtree(out)
    with open(args.out / "trials.csv", "w", newline="") as f:
        w = csv.writer(f)
        w.writerow(["trial", "kills", "sessions", "where", "seconds", "verdict"])
        w.writerows(rows)
    bad = [r for r in rows if r[-1] != "ok"]
    print(f"{len(rows) - len(bad)}/{len(rows)} trials resumed to the reference result; "
          f"{sum(r[1] for r in rows)} kills in total")
    sys.exit(1 if bad else 0)


if __name__ == "__main__":
    main()
