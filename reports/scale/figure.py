"""The scale figure from benchmarks/scale.py's CSV: routing ratio and first-plan time by size.

    python reports/scale/figure.py reports/scale/scale.csv --out reports/scale/scale.png

Left: each method's routing cost over pyvrp's on the same instance and budget, against the task
count; right: the time of its first plan (log scale). Lines are medians over the instances and
maps of each task count, bands their minimum to maximum. With one budget per task count a line
is a method; otherwise a method at one budget.
"""

from __future__ import annotations

import argparse
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import pandas as pd
from matplotlib.ticker import NullLocator


def budgets_title(rows: pd.DataFrame) -> str:
    by_budget = rows.groupby("budget")["tasks"].unique()
    parts = [f"{b:g} s at {', '.join(str(t) for t in sorted(ts))} tasks"
             for b, ts in by_budget.items()]
    return "budget " + "; ".join(parts)


def draw(rows: pd.DataFrame, out: Path) -> None:
    one_budget = bool((rows.groupby("tasks")["budget"].nunique() == 1).all())
    keys = ["method"] if one_budget else ["method", "budget"]
    sizes = sorted(rows["tasks"].unique())
    fig, (left, right) = plt.subplots(1, 2, figsize=(11, 4.5))
    colour = {m: f"C{k}" for k, m in enumerate(rows["method"].unique())}
    dashes = dict(zip(sorted(rows["budget"].unique()), ("-", "--", ":", "-."), strict=False))
    for key, group in rows.groupby(keys, sort=False):
        method, budget = key if len(keys) == 2 else (key[0], None)
        label = method if budget is None else f"{method}, {budget:g} s"
        style = {"color": colour[method], "linestyle": dashes.get(budget, "-")}
        for ax, column in ((left, "ratio"), (right, "first_plan_s")):
            if column == "ratio" and method == "pyvrp":
                continue  # 1 by definition: the dashed reference line
            stats = group.groupby("tasks")[column].agg(["median", "min", "max"]).dropna()
            ax.plot(stats.index, stats["median"], marker="o", label=label, **style)
            ax.fill_between(stats.index, stats["min"], stats["max"], alpha=0.15,
                            color=style["color"], linewidth=0)
    left.axhline(1.0, color="black", linewidth=0.8, linestyle=(0, (1, 3)), label="pyvrp")
    left.set_ylabel("routing cost / pyvrp's (same instance, budget)")
    left.set_title("routing cost ratio to PyVRP")
    right.set_yscale("log")
    right.set_ylabel("first plan (s, log scale)")
    right.set_title("time to the first plan")
    for ax in (left, right):
        ax.set_xscale("log")
        ax.set_xticks(sizes, [str(n) for n in sizes])
        ax.xaxis.set_minor_locator(NullLocator())
        ax.set_xlabel("tasks")
        ax.grid(True, alpha=0.3)
        ax.legend()
    fig.suptitle(f"{budgets_title(rows)}\nlines: median over the maps and instances of each "
                 "size; bands: min to max", fontsize=10)
    fig.tight_layout()
    fig.savefig(out, dpi=120)
    plt.close(fig)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("csv", type=Path, help="benchmarks/scale.py's CSV")
    ap.add_argument("--out", type=Path, default=Path(__file__).with_name("scale.png"),
                    help="the PNG (default reports/scale/scale.png)")
    args = ap.parse_args()
    draw(pd.read_csv(args.csv), args.out)
    print(f"wrote {args.out}")


if __name__ == "__main__":
    main()
