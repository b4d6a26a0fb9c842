#!/usr/bin/env python3
"""The two-arms criterion of docs/reproduction.md section 10, applied to the modes and
summary CSVs `vplanet reproduce` writes (one pair per seed).

    python3 docs/data/two_arms_criterion.py docs/data/seeds_n1m_s{1,2,3}
    python3 docs/data/two_arms_criterion.py --plot docs/img/seeds_a2_relative.png docs/data/seeds_n1m_s{1,2,3}

Each argument is a prefix (PREFIX_modes.csv and PREFIX_summary.csv) or an output
directory of `vplanet reproduce` ending in "/" (DIR/modes.csv, DIR/summary.csv), whose
name ends in the seed (`_s3`, `-s3`). Prints, per delta,
the seeds that form two arms and the mean and range of A2 max, its time, r50(8) and
dLz/Lz0 over the seeds, as a Markdown table.
"""
import csv
import re
import sys
from collections import defaultdict


def two_arms_at(row):
    z = [float(row[f"Z{m}"]) for m in (1, 2, 3, 4)]
    return (
        float(row["a2"]) >= 10.0 * float(row["a2_floor"])
        and int(row["dominant_m"]) == 2
        and z[1] >= 2.0 * max(z[0], z[2], z[3])
    )


def forms_two_arms(rows):
    """Two or more consecutive snapshots with 4 <= t <= 8 meet the criterion."""
    run = 0
    for row in sorted(rows, key=lambda r: float(r["time"])):
        t = float(row["time"])
        if not 4.0 - 1e-9 <= t <= 8.0 + 1e-9:
            continue
        run = run + 1 if two_arms_at(row) else 0
        if run >= 2:
            return True
    return False


def plot(path, series):
    """A2(t) per delta, one line per seed, with the 10-floor line of the criterion
    (matplotlib, only for this figure)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    deltas = sorted(series, key=float)
    fig, axes = plt.subplots(1, len(deltas), figsize=(4 * len(deltas), 3.4), sharey=True)
    for ax, d in zip(axes, deltas):
        for seed, rows in sorted(series[d].items()):
            rows = sorted(rows, key=lambda r: float(r["time"]))
            t = [float(r["time"]) for r in rows]
            a2 = [float(r["a2"]) for r in rows]
            label = f"seed {seed}" + (" (two arms)" if forms_two_arms(rows) else "")
            ax.plot(t, a2, marker="o", markersize=3, label=label)
        floor = float(next(iter(series[d].values()))[0]["a2_floor"])
        ax.axhline(10 * floor, color="grey", linestyle="--", linewidth=1, label="10 floors")
        ax.axvspan(4, 8, color="grey", alpha=0.08)
        ax.set_title(f"relative δ = {d}")
        ax.set_xlabel("t")
        ax.legend(fontsize=8, loc="upper left")
    axes[0].set_ylabel("A2 (within r90)")
    fig.suptitle("isolated, 4 nested levels, 128³, 1M, NGP, vacuum surface: three seeds per δ")
    fig.tight_layout()
    fig.savefig(path, dpi=110)


def load(prefixes):
    """Per delta: each seed's modes rows (`series[d][seed]`), and each seed's run
    summary with whether it forms two arms (`per_delta[d]`)."""
    series = defaultdict(dict)
    per_delta = defaultdict(list)
    for prefix in prefixes:
        modes = defaultdict(list)
        sep = "" if prefix.endswith("/") else "_"
        seed = re.search(r"s(\d+)/?$", prefix)
        seed = seed.group(1) if seed else prefix
        with open(f"{prefix}{sep}modes.csv") as f:
            for row in csv.DictReader(f):
                modes[row["delta"]].append(row)
        for d, rows in modes.items():
            series[d][seed] = rows
        with open(f"{prefix}{sep}summary.csv") as f:
            for row in csv.DictReader(f):
                d = row["delta"]
                per_delta[d].append(
                    {
                        "arms": forms_two_arms(modes[d]),
                        "a2_max": float(row["a2_max"]),
                        "t_a2_max": float(row["t_a2_max"]),
                        "r50": float(row["r50_end"]),
                        "dlz": float(row["dLz_over_Lz0"]),
                        "seed": seed,
                    }
                )
    return series, per_delta


def print_table(per_delta):
    """The Markdown table of section 10: per delta the seeds with two arms and the
    mean and range of A2 max, its time, r50(8) and dLz/Lz0."""
    print("| relative δ | seeds with two arms | A2 max: mean (range) | t(A2 max): mean (range) | r50(8): mean (range) | ΔL_z / L_z(0) at 8: mean (range) |")
    print("| --- | --- | --- | --- | --- | --- |")
    for d in sorted(per_delta, key=float):
        runs = per_delta[d]

        def stat(key, fmt):
            v = [r[key] for r in runs]
            return f"{sum(v) / len(v):{fmt}} ({min(v):{fmt}}–{max(v):{fmt}})"

        arms = [r["seed"] for r in runs if r["arms"]]
        print(
            f"| {d} | {len(arms)} of {len(runs)} ({', '.join(arms) or 'none'}) | "
            f"{stat('a2_max', '.3f')} | {stat('t_a2_max', '.2f')} | {stat('r50', '.3f')} | "
            f"{stat('dlz', '.2e')} |"
        )


def main(prefixes):
    plot_path = None
    if prefixes[:1] == ["--plot"]:
        plot_path, prefixes = prefixes[1], prefixes[2:]
    series, per_delta = load(prefixes)
    print_table(per_delta)

    if plot_path:
        plot(plot_path, series)


if __name__ == "__main__":
    main(sys.argv[1:])
