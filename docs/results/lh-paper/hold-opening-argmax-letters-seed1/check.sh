#!/usr/bin/env bash
# The LH run with the search of letter picks (lh-l-s1) against the kept run
# without the search (docs/results/lh-paper/hold-opening-seed1): the switch
# (first metrics row with learner/residual_argmax_on > 0), the first
# episodes.csv row that differs, and the searched rows after the switch
# (learner/argmax_rows: share of the batch; argmax_distance_px).
# Usage, from the repository root: check.sh RUN_OR_KEPT_FOLDER, e.g.
# docs/results/lh-paper/hold-opening-argmax-letters-seed1.
R=${1:-runs/s49/lh-l-s1}
K=${K:-docs/results/lh-paper/hold-opening-seed1}
python3 - "$R" "$K" <<'P'
import sys, csv
r, k = sys.argv[1], sys.argv[2]
on = [(int(s), float(v)) for s, n, v in (l.rstrip('\n').split(',') for l in list(open(f'{r}/metrics.csv'))[1:]) if n == 'learner/residual_argmax_on']
sw = next((s for s, v in on if v > 0), None)
print('switch: first metrics row with the search on:', sw, '(last row', on[-1] if on else None, ')')
a = [l for l in open(f'{r}/episodes.csv')]
b = [l for l in open(f'{k}/episodes.csv')]
d = next((i for i, (x, y) in enumerate(zip(a, b)) if x != y), None)
if d is None:
    print(f'episodes.csv: all {min(len(a), len(b)) - 1} common rows identical (run has {len(a) - 1})')
else:
    print(f'episodes.csv: identical up to row {d - 1}; first difference in the episode ending at step {a[d].split(",")[0]}')
for name in ['learner/argmax_rows', 'learner/argmax_distance_px']:
    v = [(int(s), float(x)) for s, n, x in (l.rstrip('\n').split(',') for l in list(open(f'{r}/metrics.csv'))[1:]) if n == name]
    if v:
        print(f'{name}: {len(v)} rows from step {v[0][0]} to {v[-1][0]}, mean {sum(x for _, x in v) / len(v):.4f}, min {min(x for _, x in v):.4f}, max {max(x for _, x in v):.4f}')
    else:
        print(f'{name}: never logged')
P
