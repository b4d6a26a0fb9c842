#!/usr/bin/env python3
"""The table of docs/cross-check.md: each run's answer to the two-arms criterion of
docs/reproduction.md section 10 (two_arms_criterion.py), when it first holds, how strong
the m = 2 mode gets, and the cloud's size and angular momentum, from the modes and
diagnostics CSVs that `vplanet reproduce` and `vplanet reproduce --from-snapshots` write.

    python3 docs/data/cross_check_table.py NAME=PREFIX ...

PREFIX_modes.csv and PREFIX_diagnostics.csv are read for each run (docs/data/cross_check/).
The criterion is applied to the snapshots at multiples of t = 0.5, the cadence it was
stated for (runs written every 0.1 would otherwise pass on two snapshots 0.1 apart).
"""
import csv
import os
import sys

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from two_arms_criterion import forms_two_arms, two_arms_at  # noqa: E402


def rows(path):
    with open(path, newline="") as f:
        return list(csv.DictReader(f))


def nearest(rs, t):
    return min(rs, key=lambda r: abs(float(r["time"]) - t))


def on_half_units(modes):
    """The snapshots at multiples of 0.5: the cadence the criterion was stated for."""
    return [r for r in modes if abs(float(r["time"]) * 2 - round(float(r["time"]) * 2)) < 1e-6]


def first_two_arms(modes):
    """The first time of two consecutive snapshots in 4 <= t <= 8 meeting the criterion."""
    run, first = 0, None
    for r in sorted(modes, key=lambda r: float(r["time"])):
        t = float(r["time"])
        if not 4.0 - 1e-9 <= t <= 8.0 + 1e-9:
            continue
        if two_arms_at(r):
            run += 1
            first = t if run == 1 else first
            if run >= 2:
                return first
        else:
            run = 0
    return None


def main(args):
    print(
        "| run | last t | two arms (section 10) | from t | A2 max / floor (at t) "
        "| A2 / floor at 4.5, at 6 | r50 at 4.5, at 6 | ΔL_z / L_z(0) at the last t |"
    )
    print("| --- | --- | --- | --- | --- | --- | --- | --- |")
    for arg in args:
        name, prefix = arg.rsplit("=", 1)
        modes = on_half_units(rows(prefix + "_modes.csv"))
        diag = rows(prefix + "_diagnostics.csv")
        floor = float(modes[0]["a2_floor"])
        last = max(float(r["time"]) for r in modes)
        peak = max(modes, key=lambda r: float(r["a2"]))
        at = [nearest(modes, t) for t in (4.5, 6.0)]
        lz0 = float(diag[0]["angular_momentum_z"])
        lz1 = float(max(diag, key=lambda r: float(r["time"]))["angular_momentum_z"])
        first = first_two_arms(modes)
        a2_at = ", ".join(
            f"{float(r['a2']) / floor:.1f}" if abs(float(r["time"]) - t) < 0.26 else "—"
            for r, t in zip(at, (4.5, 6.0))
        )
        r50_at = ", ".join(
            f"{float(r['r50']):.3f}" if abs(float(r["time"]) - t) < 0.26 else "—"
            for r, t in zip(at, (4.5, 6.0))
        )
        print(
            f"| {name} | {last:.1f} | {'yes' if forms_two_arms(modes) else 'no'} "
            f"| {'—' if first is None else f'{first:.1f}'} "
            f"| {float(peak['a2']) / floor:.1f} ({float(peak['time']):.1f}) "
            f"| {a2_at} | {r50_at} | {(lz1 - lz0) / lz0:+.2e} |"
        )


if __name__ == "__main__":
    main(sys.argv[1:])
