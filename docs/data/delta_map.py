#!/usr/bin/env python3
"""The δ map of docs/reproduction.md section 11: section 10's two-arms criterion
(docs/data/two_arms_criterion.py) applied per δ and configuration, the verdict on
"is δ = 0.5 special?", and the figure of the fraction of seeds with two arms and of
A2 max against δ.

    python3 docs/data/delta_map.py [--plot FILE] NAME=PREFIX,PREFIX,... [NAME=...]

Each NAME is a configuration; its PREFIXes are `vplanet reproduce` outputs as
two_arms_criterion.py reads them (PREFIX_modes.csv and PREFIX_summary.csv, or DIR/),
named by their seed (`_s3`, `-s3`); one configuration may gather its δ from several
(the paper's four from one set of runs, the others from another). Prints one Markdown
table per configuration and the verdict.
"""
import sys

from two_arms_criterion import load, print_table


def table(name, per_delta):
    print(f"\n**{name}**\n")
    print_table(per_delta)


def verdict(per_delta):
    """Section 10's rule: δ = 0.5 is special if its fraction of seeds with two arms is
    larger than every other δ's, or its smallest A2 max exceeds every other δ's
    largest (it exceeds them by more than the seeds' spread of both)."""
    half = per_delta.get("0.5")
    if not half:
        return "δ = 0.5 not run"
    frac = lambda runs: sum(r["arms"] for r in runs) / len(runs)
    others = {d: r for d, r in per_delta.items() if d != "0.5"}
    by_fraction = all(frac(half) > frac(r) for r in others.values())
    by_a2 = all(min(x["a2_max"] for x in half) > max(x["a2_max"] for x in r) for r in others.values())
    special = by_fraction or by_a2
    return (
        f"δ = 0.5 is {'special' if special else 'not special'}: its fraction "
        f"{frac(half):.2f} is {'above' if by_fraction else 'not above'} every other δ's "
        f"(those: {', '.join(f'{d} {frac(r):.2f}' for d, r in sorted(others.items(), key=lambda kv: float(kv[0])))}); "
        f"its A2 max range {'clears' if by_a2 else 'does not clear'} every other δ's"
    )


def plot(path, configs):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, (ax_f, ax_a) = plt.subplots(1, 2, figsize=(11, 4))
    for k, (name, per_delta) in enumerate(configs):
        ds = sorted(per_delta, key=float)
        x = [float(d) + 0.012 * (k - 0.5) for d in ds]
        frac = [sum(r["arms"] for r in per_delta[d]) / len(per_delta[d]) for d in ds]
        a2 = [[r["a2_max"] for r in per_delta[d]] for d in ds]
        mean = [sum(v) / len(v) for v in a2]
        lo = [m - min(v) for m, v in zip(mean, a2)]
        hi = [max(v) - m for m, v in zip(mean, a2)]
        ax_f.plot(x, frac, marker="o", label=name)
        ax_a.errorbar(x, mean, yerr=[lo, hi], marker="o", capsize=3, label=name)
    ax_f.set_xlabel("relative δ")
    ax_f.set_ylabel("fraction of seeds with two arms")
    ax_f.set_ylim(-0.05, 1.05)
    ax_a.set_xlabel("relative δ")
    ax_a.set_ylabel("A2 max over t ≤ 8 (mean, seed range)")
    for ax in (ax_f, ax_a):
        ax.axvline(0.5, color="grey", linestyle=":", linewidth=1)
        ax.legend(fontsize=8)
    seeds = sorted({len(runs) for _, per_delta in configs for runs in per_delta.values()})
    fig.suptitle(f"The δ map: 1M particles, 128³, {'-'.join(map(str, seeds))} seeds per δ, criterion of section 10")
    fig.tight_layout()
    fig.savefig(path, dpi=110)


def main(args):
    plot_path = None
    if args[:1] == ["--plot"]:
        plot_path, args = args[1], args[2:]
    configs = []
    for arg in args:
        name, prefixes = arg.split("=", 1)
        _, per_delta = load(prefixes.split(","))
        configs.append((name, per_delta))
        table(name, per_delta)
        print(f"\n{verdict(per_delta)}.")
    if plot_path:
        plot(plot_path, configs)


if __name__ == "__main__":
    main(sys.argv[1:])
