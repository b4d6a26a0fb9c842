#!/usr/bin/env bash
# Interleaved step timing of two vplanet binaries on the same machine, in the same run
# (issue 16): on a loaded machine only a side-by-side comparison means anything.
#
#   benches/compare_step.sh OLD_BIN NEW_BIN [REPS=9 [STEPS=15 [-- extra bench args]]]
#
# For every kernel (ngp, cic, tsc) with the kinetic model, and NGP with the isothermal
# model, periodic boundaries, runs OLD then NEW REPS times alternately
# (`vplanet bench`, its text table: binaries from before `--json` print it too), and prints the median over the REPS runs of each binary's
# per-run medians, per phase, with the load average before and after.
set -euo pipefail
old=$1; new=$2; reps=${3:-9}; steps=${4:-15}
shift $(( $# < 4 ? $# : 4 )); [[ ${1:-} == -- ]] && shift
cases=("kinetic ngp" "kinetic cic" "kinetic tsc" "isothermal ngp")
out=$(mktemp -d)
echo "load average before: $(cut -d' ' -f1-3 /proc/loadavg)"
for c in "${cases[@]}"; do
  set -- $c "$@"
  model=$1; kernel=$2; shift 2
  for r in $(seq "$reps"); do
    for b in old new; do
      bin=$old; [[ $b == new ]] && bin=$new
      "$bin" bench --steps "$steps" --set simulation.boundary=periodic \
        --set simulation.model="$model" --set simulation.kernel="$kernel" "$@" \
        > "$out/$model-$kernel-$b-$r.txt"
    done
  done
done
echo "load average after: $(cut -d' ' -f1-3 /proc/loadavg)"
python3 - "$out" "$reps" <<'PY'
import statistics, sys, glob, os

def parse(path):
    """The bench table: '  label  value' lines after the header."""
    ph = {}
    for line in open(path):
        if line.startswith("  ") and len(line) > 20:
            label, value = line[:21].strip(), line[21:].split()[0]
            ph[label] = float(value)
    return ph

out, reps = sys.argv[1], int(sys.argv[2])
phases = ["interp+kick+drift", "deposit", "FFT", "inverse FFT", "gradient+pressure", "total"]
print(f"medians of {reps} interleaved runs (each a median over its steps), ms")
print(f"{'case':<16} {'bin':<4} " + " ".join(f"{p:>17}" for p in phases) + f" {'cpu/step':>9}")
for case in ["kinetic-ngp", "kinetic-cic", "kinetic-tsc", "isothermal-ngp"]:
    for b in ["old", "new"]:
        runs = [parse(f) for f in sorted(glob.glob(os.path.join(out, f"{case}-{b}-*.txt")))]
        if not runs:
            continue
        med = lambda k: statistics.median(r[k] for r in runs)
        cpu = statistics.median(r.get("CPU per step", float("nan")) for r in runs)
        print(f"{case:<16} {b:<4} " + " ".join(f"{med(p):17.2f}" for p in phases) + f" {cpu:9.1f}")
PY
