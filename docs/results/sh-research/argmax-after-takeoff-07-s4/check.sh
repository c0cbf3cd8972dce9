#!/usr/bin/env bash
# The SH run with the search switched at 0.7 (sh-07-s4) against the kept run
# without the search (docs/results/sh-research/hold01-instructed-seed4, an
# older build whose episodes.csv lacks the later opening_places column, so
# rows are compared on the columns both have): the switch (first metrics
# row with learner/residual_argmax_on > 0), the first episodes.csv row that
# differs, and the searched rows after the switch.
# Usage, from the repository root: check.sh RUN_OR_KEPT_FOLDER.
R=${1:-runs/s50/sh-07-s4}
K=${K:-docs/results/sh-research/hold01-instructed-seed4}
python3 - "$R" "$K" <<'P'
import sys
r, k = sys.argv[1], sys.argv[2]
rows = lambda f: [l.rstrip('\n').split(',') for l in open(f)]
m = rows(f'{r}/metrics.csv')[1:]
on = [(int(s), float(v)) for s, n, v in m if n == 'learner/residual_argmax_on']
sw = next((s for s, v in on if v > 0), None)
print('switch: first metrics row with the search on:', sw, '(last row', on[-1] if on else None, ')')
a, b = rows(f'{r}/episodes.csv'), rows(f'{k}/episodes.csv')
n = len(b[0])
assert a[0][:n] == b[0], (a[0], b[0])
d = next((i for i, (x, y) in enumerate(zip(a[1:], b[1:])) if x[:n] != y), None)
if d is None:
    print(f'episodes.csv: all {min(len(a), len(b)) - 1} common rows identical on the {n} common columns')
else:
    print(f'episodes.csv: identical on the {n} common columns up to row {d}; first difference in the episode ending at step {a[d + 1][0]}')
for name in ['learner/argmax_rows', 'learner/argmax_distance_px']:
    v = [(int(s), float(x)) for s, nm, x in m if nm == name]
    if v:
        print(f'{name}: {len(v)} rows from step {v[0][0]} to {v[-1][0]}, mean {sum(x for _, x in v) / len(v):.4f}, min {min(x for _, x in v):.4f}, max {max(x for _, x in v):.4f}')
    else:
        print(f'{name}: never logged')
P
