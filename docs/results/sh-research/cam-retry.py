"""Distance between a missed pick and the retry after it (same episode, consecutive
picks with nothing held), from an `eval --trace` file (plain or gzipped).

    python3 cam-retry.py traces-camera/seed0-d1c2-ao.jsonl.gz
"""
import gzip, json, sys, statistics
opener = gzip.open if sys.argv[1].endswith(".gz") else open
rows = [json.loads(l) for l in opener(sys.argv[1], "rt")]
rows = [r for r in rows if "episode" in r and r.get("primitive")]
d, held_after = [], 0
for a, b in zip(rows, rows[1:]):
    if a["episode"] == b["episode"] and a["primitive"] == "pick" and b["primitive"] == "pick" and not a["attached"]:
        dx = b["position_px"][0] - a["position_px"][0]; dy = b["position_px"][1] - a["position_px"][1]
        d.append((dx * dx + dy * dy) ** 0.5); held_after += b["attached"]
if d:
    q = statistics.quantiles(d, n=20) if len(d) > 1 else [d[0]] * 19
    print(f"retries {len(d)}, held {held_after}, distance median {statistics.median(d):.3f} px, p95 {q[18]:.3f}, max {max(d):.3f}")
