#!/usr/bin/env python3
"""Takes apart the episodes of `explorllm eval --trace FILE` (Python 3, no packages).

For each trace file (plain or .gz) it prints, as Markdown:
- success, and the failed episodes by cause: a low-level error (a pick that did
  not attach, a place that missed), or only high-level errors, split into a
  pick of another letter than the instruction's (SH), a pick whose slot is
  the right letter but whose suction point lay on a bowl (the
  simulator classes that as high-level: the object under the cup is not a
  letter), a pick of a bowl's slot, a place in a bowl of the wrong colour,
  and a place with nothing held (the wrong primitive);
- first attempts: the first pick of an episode and the first pick after each
  successful place, and how often they attach, also split by the letter's
  place in the episode (the first letter moved, the second, ...: later grasps
  see moved letters and filled bowls, which the first scene does not show);
- repeats: of the picks that follow a missed pick, how many act at exactly the
  same pixel (a deterministic actor and detector see the same observation);
- per letter, the first attempts' attach rate and the median distance of the
  residual from the detected centre, for held and missed picks.

With --pool the files are read as one (e.g. the evaluation seeds 0-2 of one
agent and start), and one summary is printed for all of them.

usage: scripts/trace-summary.py [--pool] TRACE.jsonl[.gz]...
"""
import collections
import gzip
import json
import math
import sys


def load(path):
    opener = gzip.open if path.endswith(".gz") else open
    with opener(path, "rt") as f:
        rows = [json.loads(line) for line in f if line.strip()]
    episodes = collections.defaultdict(list)
    for r in rows:
        key = (r.get("checkpoint"), r["init"], r["colors"], r["letters"], r["stochastic"], r["episode"])
        episodes[key].append(r)
    return list(episodes.values())


def is_letter(label):
    return " letter " in label


def cause(ep):
    if any(r["success"] for r in ep):
        return "success"
    if any(r["error"] == "low-level" for r in ep):
        return "low-level error"
    kinds = set()
    held = False
    for r in ep:
        # A place empties the cup; a pick while holding is the wrong
        # primitive and leaves the held letter where it is.
        was_held = held
        held = r["primitive"] == "pick" and (held or r["attached"])
        if r["error"] != "high-level":
            continue
        if r["primitive"] == "place":
            kinds.add("place in a wrong bowl" if was_held else "place with nothing held")
        elif r.get("goal_pick") and r["label"] != r["goal_pick"]:
            kinds.add("pick of another letter's slot than the instruction's")
        elif is_letter(r["label"]):
            kinds.add("pick of a letter's slot, suction on a bowl")
        else:
            kinds.add("pick of a bowl's slot")
    return "high-level: " + " + ".join(sorted(kinds)) if kinds else "no error, out of steps"


def median(xs):
    xs = sorted(xs)
    return xs[len(xs) // 2] if xs else float("nan")


def summary(paths):
    eps = [e for p in paths for e in load(p)]
    print(f"### {' + '.join(paths)}\n")
    causes = collections.Counter(cause(e) for e in eps)
    print("| episodes | cause |\n|---|---|")
    for c, n in causes.most_common():
        print(f"| {n} | {c} |")
    first = collections.defaultdict(lambda: [0, 0, [], []])
    by_order = collections.defaultdict(lambda: [0, 0])
    after_miss = [0, 0]
    for ep in eps:
        fresh, prev, placed = True, None, 0
        for r in ep:
            if r["primitive"] == "pick":
                if fresh and is_letter(r["label"]):
                    d = first[r["label"].split()[-1]]
                    d[0] += 1
                    d[1] += r["attached"]
                    (d[2] if r["attached"] else d[3]).append(math.hypot(*r["residual_px"]))
                    o = by_order[placed + 1]
                    o[0] += 1
                    o[1] += r["attached"]
                fresh = False
                if prev is not None and prev["primitive"] == "pick" and not prev["attached"]:
                    after_miss[0] += 1
                    after_miss[1] += prev["position_px"] == r["position_px"]
            elif r["error"] == "none":
                fresh = True
                placed += 1
            prev = r
    n = sum(d[0] for d in first.values())
    ok = sum(d[1] for d in first.values())
    print(f"\nFirst attempts: {n}, attached {ok / max(n, 1):.2f}. "
          f"Picks after a missed pick: {after_miss[0]}, at the same pixel: "
          f"{after_miss[1] / max(after_miss[0], 1):.2f}.\n")
    print("| letter | first attempts | attached | median residual, held | median residual, missed |")
    print("|---|---|---|---|---|")
    for letter, d in sorted(first.items()):
        print(f"| {letter} | {d[0]} | {d[1] / d[0]:.2f} | {median(d[2]):.1f} px | {median(d[3]):.1f} px |")
    print("\n| letter's place in the episode | first attempts | attached |\n|---|---|---|")
    for k, (m, a) in sorted(by_order.items()):
        print(f"| {k} | {m} | {a / m:.2f} |")
    print()


if __name__ == "__main__":
    args = sys.argv[1:]
    if not args or "-h" in args or "--help" in args:
        print(__doc__)
        sys.exit(0 if args else 2)
    pool = "--pool" in args
    paths = [a for a in args if a != "--pool"]
    unknown = [a for a in paths if a.startswith("-")]
    if unknown:
        sys.exit(f"unknown option {unknown[0]}: the only option is --pool (see --help)")
    if not paths:
        sys.exit("no trace file given (see --help)")
    for group in [paths] if pool else [[p] for p in paths]:
        summary(group)
