#!/usr/bin/env bash
# Isolated over periodic step time (issue 16), isothermal NGP, for one or more vplanet
# binaries: each repetition runs every binary's periodic step and then its isolated
# step back to back, so each ratio compares two runs a few seconds apart (the host's
# speed drifts over minutes). Prints per binary the median times, the ratio of the
# medians, the median of the per-pair ratios and every ratio.
#
#   benches/ratio_isolated.sh REPS BIN [BIN ...]
set -euo pipefail
reps=$1; shift
for r in $(seq "$reps"); do
  for bin in "$@"; do
    for b in periodic isolated; do
      t=$("$bin" bench --steps 15 --set simulation.boundary=$b \
        --set simulation.model=isothermal --set simulation.kernel=ngp |
        awk '/^  total/ {print $2}')
      echo "$bin $b $t"
    done
  done
done | python3 -c '
import sys, statistics, collections
d = collections.defaultdict(list)
for line in sys.stdin:
    b, k, t = line.split()
    d[(b, k)].append(float(t))
for b in dict.fromkeys(k[0] for k in d):
    p, i = d[(b, "periodic")], d[(b, "isolated")]
    rs = [x / y for x, y in zip(i, p)]
    print(f"{b}: periodic {statistics.median(p):.2f} isolated {statistics.median(i):.2f} "
          f"ratio of medians {statistics.median(i) / statistics.median(p):.3f} "
          f"median of ratios {statistics.median(rs):.3f} ratios {[round(x, 3) for x in rs]}")
'
