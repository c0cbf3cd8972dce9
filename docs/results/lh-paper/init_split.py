"""Training episodes per start (NO / AO) of a run with task.ao_fraction (Python 3, no packages).

Recomputes each episode's start as explorllm's TaskSection::train_init does:
derive_seed(seed, "train-init", episode_index) >> 11, as a 53-bit uniform,
below ao_fraction -> AO. episodes.csv counts episodes from 1. Checked against the Rust function on
the first 40 episodes of seed 0 at fraction 0.5 (ANNNNAANNNNAANNAAANA...).
Runs written since episodes.csv has an `init` column give the start there;
the recomputed one is then checked against it.
usage: python3 init_split.py RUN SEED FRACTION [BIN_STEPS]
"""
import csv, sys

M = (1 << 64) - 1

def splitmix64(x):
    x = (x + 0x9E3779B97F4A7C15) & M
    x = ((x ^ (x >> 30)) * 0xBF58476D1CE4E5B9) & M
    x = ((x ^ (x >> 27)) * 0x94D049BB133111EB) & M
    return x ^ (x >> 31)

def derive_seed(seed, domain, k):
    h = splitmix64(seed)
    for b in domain.encode():
        h = splitmix64(h ^ b)
    return splitmix64(h ^ splitmix64(k))

def is_ao(seed, frac, k):
    return (derive_seed(seed, "train-init", k) >> 11) / float(1 << 53) < frac

run, seed, frac = sys.argv[1], int(sys.argv[2]), float(sys.argv[3])
bin_steps = int(sys.argv[4]) if len(sys.argv) > 4 else 10000
bins = {}
with open(f"{run}/episodes.csv") as f:
    for r in csv.DictReader(f):
        b = (int(r["step"]) - 1) // bin_steps
        init = "ao" if is_ao(seed, frac, int(r["episode"]) - 1) else "no"
        if r.get("init") and r["init"] != init:
            sys.exit(f"episode {r['episode']}: the log says {r['init']}, recomputed {init}")
        init = r.get("init") or init
        d = bins.setdefault(b, {"no": [0, 0, 0.0], "ao": [0, 0, 0.0]})[init]
        d[0] += 1
        d[1] += int(r["success"])
        d[2] += float(r["return"])
print("steps | NO episodes | NO success | NO return | AO episodes | AO success | AO return")
print("---|---|---|---|---|---|---")
for b in sorted(bins):
    n, a = bins[b]["no"], bins[b]["ao"]
    cell = lambda d: f"{d[0]} | {d[1]/d[0]:.2f} | {d[2]/d[0]:.2f}" if d[0] else "0 | | "
    print(f"{b*bin_steps//1000}-{(b+1)*bin_steps//1000}k | {cell(n)} | {cell(a)}")
