"""Figures from result tables: convergence (the paper's Figure 2), gaps per instance, scaling
with instance size, performance profiles (Dolan and Moré 2002) and the primal gap over time
(Berthold 2013). Colours are Okabe-Ito's (colour-blind safe), each method also has its own
marker, and gaps are drawn in percent (the tables hold fractions)."""

from __future__ import annotations

import json
import math
from collections.abc import Mapping
from pathlib import Path
from typing import Any

from mrta.errors import MrtaError
from mrta.files import atomic_path
from mrta.solution import SOLVED, tol
from mrta.study.results import (
    best_known_costs,
    horizon,
    instance_key,
    instance_labels,
    primal_gap_curve,
    primal_integral,
    run_progress,
    with_gaps,
)
from mrta.study.stats import Profile

METHOD_COLOURS = ("#0072B2", "#E69F00", "#009E73", "#D55E00", "#CC79A7", "#56B4E9", "#000000",
                  "#F0E442")
MARKERS = ("o", "s", "^", "D", "v", "P", "X", "*")


def _plt() -> Any:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def method_style(i: int) -> dict[str, Any]:
    return {"color": METHOD_COLOURS[i % len(METHOD_COLOURS)], "marker": MARKERS[i % len(MARKERS)]}


def read_table(path: str, needed: list[str], made_by: str = "mrta runs") -> Any:
    import pandas as pd

    try:
        table = pd.read_csv(path)
    except FileNotFoundError:
        raise MrtaError(f"{path}: file does not exist") from None
    except (pd.errors.ParserError, pd.errors.EmptyDataError, UnicodeDecodeError) as exc:
        raise MrtaError(f"{path}: not a readable CSV: {exc}") from None
    missing = [c for c in needed if c not in table.columns]
    if missing:
        raise MrtaError(f"{path}: expected columns {missing}; is it a table from {made_by}?")
    return table




def natural_key(name: Any) -> list[Any]:
    """'grid6-t4' before 'grid10-t8': digits compare as numbers."""
    import re

    return [(0, int(p), "") if p.isdigit() else (1, 0, p)
            for p in re.split(r"(\d+)", str(name)) if p]


def _save(fig: Any, out: str | Path) -> None:
    """Write the figure whole or not at all (:mod:`mrta.files`; its format from the file's
    suffix), and close it."""
    fmt = Path(out).suffix.lstrip(".").lower() or None
    try:
        with atomic_path(out) as tmp:
            fig.savefig(tmp, dpi=150, bbox_inches="tight", format=fmt)
    finally:
        _plt().close(fig)


# -- convergence -----------------------------------------------------------------------------


def convergence(table: Any, out: str | Path, reference: Mapping[str, float] | None = None
                ) -> None:
    """Best cost per generation of every run (thin), their median, the best run in bold with
    its population mean dashed, and the optimum (or best proven bound) where known."""
    import numpy as np
    from matplotlib.ticker import MaxNLocator

    plt = _plt()
    t = table.copy()
    t["objective"] = t["objective"].astype(float)
    fig, ax = plt.subplots(figsize=(7.5, 4.4))
    histories = [json.loads(h) for h in t["history"] if isinstance(h, str)]
    for h in histories:
        ax.plot(h, color="0.78", lw=0.7, zorder=1)
    ax.plot([], color="0.78", lw=0.7, label=f"each of {len(histories)} runs: best cost")
    if histories:
        n = max(len(h) for h in histories)
        padded = np.array([h + [h[-1]] * (n - len(h)) for h in histories if h], dtype=float)
        ax.plot(np.median(padded, axis=0), color="black", lw=1.2, ls="-.", zorder=4,
                label="median over runs")
    best_row = t.loc[t["objective"].idxmin()]
    ax.plot(json.loads(best_row["history"]), color=METHOD_COLOURS[0], lw=2.4, zorder=3,
            label=f"best run (seed {best_row['seed']}): best cost")
    if "history_mean" in t.columns and isinstance(best_row["history_mean"], str):
        mean = [m for m in json.loads(best_row["history_mean"]) if math.isfinite(m)]
        ax.plot(mean, color=METHOD_COLOURS[1], lw=1.2, ls="--", zorder=2,
                label="best run: population mean")
    gapped = with_gaps(t, reference)
    names = list(dict.fromkeys(t["instance"]))
    for name in names:
        b = gapped.loc[gapped["instance"] == name, "best_bound"].dropna()
        if not len(b):
            continue
        bound = float(b.iloc[0])
        reached = (t.loc[t["instance"] == name, "objective"] <= bound + tol(bound)).sum()
        optimum = bool(reached) or (reference is not None and name in reference)
        what = "optimum" if optimum else "best proven bound"
        ax.axhline(bound, color=METHOD_COLOURS[2], lw=1.8, ls=":", zorder=5,
                   label=f"{what} {bound:g}" + (f" ({name})" if len(names) > 1 else "")
                   + (f"; {reached} of {len(t)} runs reach it" if optimum else ""))
    ax.xaxis.set_major_locator(MaxNLocator(integer=True, steps=[1, 2, 5, 10]))
    ax.set_xlabel("generation")
    ax.set_ylabel("cost (fixed + distance + collision penalty)")
    meths = ", ".join(dict.fromkeys(str(m) for m in t["method"]))
    ax.set_title(f"{', '.join(names)}: {meths} convergence over {len(t)} runs")
    ax.legend(fontsize=8, loc="upper left", bbox_to_anchor=(1.01, 1.0))
    ax.grid(alpha=0.3)
    _save(fig, out)


# -- gaps --------------------------------------------------------------------------------------


def gaps(table: Any, out: str | Path) -> list[str]:
    """Per instance and method: the mean gap (%) as a bar, min to max as a whisker, a marker at
    the mean so that a zero gap shows, and its value written; 'no bound' where no proven bound
    is known. Returns notes for the user."""
    import numpy as np
    from matplotlib.lines import Line2D
    from matplotlib.patches import Patch

    plt = _plt()
    row_inst = np.array(instance_labels(table), dtype=object)  # two contents: two instances
    inst = sorted(dict.fromkeys(row_inst), key=natural_key)
    meths = list(dict.fromkeys(table["method"]))
    width = 0.8 / max(1, len(meths))
    handles = []
    fig, ax = plt.subplots(figsize=(max(6.5, 0.35 * len(inst) * max(2, len(meths)) + 1.5), 4.6))
    top = 0.0
    cells: list[tuple[float, str, float]] = []  # (x, text, y)
    for k, m in enumerate(meths):
        style = method_style(k)
        xs, means, los, his, labels = [], [], [], [], []
        for i, name in enumerate(inst):
            g = table[(table["method"] == m).to_numpy() & (row_inst == name)]
            if not len(g):
                continue  # not run: nothing drawn
            x = i + (k - (len(meths) - 1) / 2) * width
            vals = g["gap"].dropna() * 100
            if not len(vals):
                cells.append((x, "no bound" if g["status"].isin(SOLVED).any() else "no plan", 0.0))
                continue
            xs.append(x)
            means.append(vals.mean())
            los.append(max(0.0, vals.mean() - vals.min()))  # rounding can make them -1e-17
            his.append(max(0.0, vals.max() - vals.mean()))
            labels.append(f"{vals.mean():.2g}" if vals.mean() else "0")
            top = max(top, vals.max())
        ax.bar(xs, means, width * 0.9, color=style["color"], alpha=0.85, zorder=2)
        handles.append((Patch(fc=style["color"], alpha=0.85),
                        Line2D([], [], ls="none", marker=style["marker"], color=style["color"],
                               mec="black", mew=0.6, ms=5)))
        ax.errorbar(xs, means, yerr=[los, his], fmt="none", ecolor="0.15", capsize=2, lw=0.8,
                    zorder=3)
        ax.plot(xs, means, ls="none", marker=style["marker"], color=style["color"], mec="black",
                mew=0.6, ms=5, zorder=4)
        for x, mean, hi, text in zip(xs, means, his, labels, strict=True):
            cells.append((x, text, mean + hi))
    top = top if top > 0 else 1.0
    for x, text, y in cells:
        grey = text in ("no bound", "no plan")
        ax.text(x, y + 0.02 * top, text, ha="center", va="bottom", rotation=90, fontsize=6.5,
                color="0.45" if grey else "0.1", zorder=5)
    ax.set_ylim(-0.04 * top, top * 1.25)
    ax.axhline(0, color="0.3", lw=0.8, zorder=1)
    ax.set_xticks(np.arange(len(inst)))
    ax.set_xticklabels(inst, rotation=30, ha="right", fontsize=8)
    ax.set_xlim(-0.6, len(inst) - 0.4)
    ax.set_ylabel("gap to the best proven bound (%)")
    ax.set_title("Optimality gap per instance: bar and marker at the mean over seeds, whisker "
                 "min to max,\nvalue written above (0 = optimal)", fontsize=10)
    ax.legend(handles, meths, title="method", fontsize=8, loc="upper left",
              bbox_to_anchor=(1.01, 1.0))
    ax.grid(axis="y", alpha=0.3)
    _save(fig, out)
    notes = []
    if table["gap"].isna().all():
        from mrta import methods

        notes.append("no instance has a proven bound, so no gap is known; add "
                     f"{methods.provers()} to the sweep, or give --reference FILE (a CSV with "
                     "instance and optimum or bound, such as instances/optima.csv)")
    return notes


# -- scaling ------------------------------------------------------------------------------------


def scaling(table: Any, out: str | Path) -> None:
    """Run time (log scale) and gap (%) against the number of tasks: per method the median over
    every run of every instance of that size, the band from min to max; methods set a little
    apart on the task axis so that equal values stay visible."""
    import numpy as np

    plt = _plt()
    t = table.copy()
    fig, (a1, a2) = plt.subplots(1, 2, figsize=(11, 4.4))
    sizes = sorted(int(x) for x in t["tasks"].dropna().unique())
    meths = list(dict.fromkeys(t["method"]))
    spacing = float(min(np.diff(sizes))) if len(sizes) > 1 else 1.0
    dodge = 0.5 * spacing / max(1, len(meths))
    t["_instance"] = [instance_key(r) for r in t.to_dict("records")]  # content, not name
    per_size = t.groupby("tasks")["_instance"].nunique()
    for k, m in enumerate(meths):
        style = method_style(k)
        g = t[t["method"] == m]
        off = (k - (len(meths) - 1) / 2) * dodge
        for ax, col, scale in ((a1, "runtime_s", 1.0), (a2, "gap", 100.0)):
            by = g.dropna(subset=[col]).groupby("tasks")[col]
            if not len(by):
                continue
            x = np.array(by.median().index, dtype=float) + off
            med, lo, hi = by.median() * scale, by.min() * scale, by.max() * scale
            ax.fill_between(x, lo, hi, color=style["color"], alpha=0.13, lw=0)
            ax.errorbar(x, med, yerr=[(med - lo).clip(lower=0), (hi - med).clip(lower=0)],
                        fmt="none", ecolor=style["color"],
                        alpha=0.6, lw=0.8, capsize=2)
            ax.plot(x, med, "-", marker=style["marker"], color=style["color"], label=m, ms=6,
                    mec="black", mew=0.5)
    a1.set_yscale("log")
    a1.set_ylabel("run time (s, log scale)")
    a1.set_title("What proof costs: run time against size")
    a2.set_ylabel("gap to the best proven bound (%)")
    a2.set_title("How far from optimal")
    many = bool(len(per_size)) and int(per_size.max()) > 1
    label = "tasks (instances per size: " + ", ".join(
        f"{int(s)}: {n}" for s, n in per_size.items()) + ")" if many else "tasks"
    for ax in (a1, a2):
        ax.set_xticks(sizes)
        ax.set_xlabel(label)
        ax.grid(alpha=0.3)
        ax.legend(title="method", fontsize=8)
    top = (t["gap"].max() * 100) if t["gap"].notna().any() else 1.0
    a2.set_ylim(-0.05 * max(top, 1.0), max(top, 1.0) * 1.1)
    fig.suptitle("Median over runs (and instances of a size), band and whiskers min to max; "
                 "methods set slightly apart on the task axis", fontsize=9, y=0.005, va="bottom")
    fig.subplots_adjust(bottom=0.17)
    _save(fig, out)


# -- performance profile ---------------------------------------------------------------------


def profile(prof: Profile, out: str | Path) -> None:
    """The performance profile (Dolan and Moré 2002) as steps: per method, the share of
    instances on which its cost (median over seeds) is within a factor tau of the best, on a
    log2 tau axis from 1 to the largest finite ratio x 1.05."""
    import numpy as np
    from matplotlib.ticker import FixedLocator, FuncFormatter, MaxNLocator, NullLocator

    plt = _plt()
    top = prof.largest_ratio() * 1.05
    fig, ax = plt.subplots(figsize=(7.0, 4.4))
    for k, m in enumerate(prof.methods):
        style = method_style(k)
        finite = sorted(r for r in prof.ratios[m] if math.isfinite(r))
        xs = np.array([1.0, *finite, top])
        ys = np.array([prof.rho(m, x) for x in xs])
        ax.step(xs, ys, where="post", color=style["color"], lw=1.8, label=m)
        ax.plot(xs[1:-1], ys[1:-1], ls="none", marker=style["marker"], color=style["color"],
                ms=4, mec="black", mew=0.4)
    ax.set_xscale("log", base=2)
    ax.set_xlim(1.0, top)
    # ticks at round numbers (1, 1.02, ...: 2^0.03 says nothing), powers of 2 where they fit
    ticks: list[float] = [2.0 ** k for k in range(math.floor(math.log2(top)) + 1)] if top >= 4 \
        else [float(t) for t in MaxNLocator(nbins=6).tick_values(1.0, top) if 1.0 <= t <= top]
    ax.xaxis.set_major_locator(FixedLocator(ticks))
    ax.xaxis.set_minor_locator(NullLocator())
    ax.xaxis.set_major_formatter(FuncFormatter(lambda x, _: f"{x:.3g}"))
    ax.set_ylim(-0.02, 1.02)
    ax.set_xlabel("tau: cost within a factor tau of the best (log2 scale)")
    ax.set_ylabel("share of instances")
    best = "the best known cost (or the best method's, if lower)" if prof.against_best_known \
        else "the best method's cost"
    ax.set_title(f"Performance profile on {len(prof.instances)} instance"
                 f"{'' if len(prof.instances) == 1 else 's'}"
                 f"{' against best known' if prof.against_best_known else ''}\n"
                 f"cost: median over seeds; ratio to {best}; unsolved: never within tau",
                 fontsize=9)
    ax.legend(title="method", fontsize=8, loc="lower right")
    ax.grid(alpha=0.3, which="both")
    _save(fig, out)


# -- primal gap over time --------------------------------------------------------------------


def integral(table: Any, out: str | Path, best_known: Mapping[str, float] | None = None,
             steps: int = 500) -> dict[str, float]:
    """Berthold's (2013) primal gap p(t) against time: per method, the median over its runs
    (every instance and seed) at each moment, the band between their quartiles; a run holds
    its last gap after its span (:func:`~mrta.study.results.horizon`). The gap is against each
    instance's best known cost (the table's lowest, or ``best_known``'s where lower). Returns
    each method's mean primal integral (s), which the legend shows too."""
    import numpy as np

    plt = _plt()
    rows = table.to_dict("records")
    known = best_known_costs(rows, best_known)
    runs: dict[str, list[tuple[list[tuple[float, float]], float | None, float]]] = {}
    for r in rows:
        span = horizon(r)
        if span is None:
            continue
        runs.setdefault(str(r["method"]), []).append(
            (run_progress(r), known.get(instance_key(r)), span))
    if not runs:
        raise MrtaError("no run has a time limit or a run time to draw")
    end = max(span for rs in runs.values() for _, _, span in rs)
    times = np.linspace(0.0, end, steps + 1)
    fig, ax = plt.subplots(figsize=(7.5, 4.4))
    means = {}
    for k, (m, rs) in enumerate(runs.items()):
        style = method_style(k)
        curves = np.array([primal_gap_curve(points, best, times) for points, best, _ in rs])
        means[m] = float(np.mean([primal_integral(points, best, span)
                                  for points, best, span in rs]))
        lo, mid, hi = np.quantile(curves, [0.25, 0.5, 0.75], axis=0)
        ax.fill_between(times, lo, hi, step="post", color=style["color"], alpha=0.15, lw=0)
        ax.step(times, mid, where="post", color=style["color"], lw=1.8,
                label=f"{m}: {len(rs)} runs, mean integral {means[m]:.3g} s")
    ax.set_xlim(0.0, end)
    ax.set_ylim(-0.02, 1.02)
    ax.set_xlabel("time since the run started (s)")
    ax.set_ylabel("primal gap p(t)")
    against = "best known cost" if best_known else "best cost in the table"
    ax.set_title(f"Primal gap against the {against} (Berthold 2013): median over each "
                 "method's runs,\nband between the quartiles; 1 before a first plan",
                 fontsize=9)
    ax.legend(fontsize=8, loc="upper right")
    ax.grid(alpha=0.3)
    _save(fig, out)
    return means
