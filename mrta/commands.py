"""Commands that run solvers (solve, runs, plot); registered into the CLI's parser."""

from __future__ import annotations

import argparse
import json
import math
import statistics
import sys
from collections.abc import Callable
from pathlib import Path
from typing import Any

from mrta import methods
from mrta.errors import MrtaError
from mrta.instance import Instance, read_instance
from mrta.solution import Solution

REGISTER: list[Callable[[argparse._SubParsersAction], None]] = []

SPEC_COLUMNS = ["instance", "method", "seed", "status", "objective", "bound", "gap",
                "robots_used", "distance", "collisions", "runtime_s"]


def command(fn: Callable[[argparse._SubParsersAction], None]
            ) -> Callable[[argparse._SubParsersAction], None]:
    REGISTER.append(fn)
    return fn


def _cli() -> Any:
    from mrta import cli

    return cli


def ga_options(args: argparse.Namespace, method: str) -> dict[str, Any]:
    """GA parameters from the command line, over the method's own defaults."""
    from heuristics.hga import hga_params
    from heuristics.search import GAParams

    params = hga_params() if method == "hga" else GAParams()
    if args.generations is not None:
        params.generations = args.generations
    if args.population is not None:
        params.population = args.population
        params.elite = min(params.elite, args.population - 1)
    params.check()
    return {"params": params}


def method_options(args: argparse.Namespace, method: str) -> dict[str, Any]:
    if method in ("ga", "hga"):
        for key in ("gap", "threads", "warm_start", "backend", "log"):
            if getattr(args, key, None) is not None:
                flag = "--" + key.replace("_", "-")
                raise MrtaError(f"{flag} is for --method milp, not --method {method}")
        return ga_options(args, method)
    for key in ("generations", "population"):
        if getattr(args, key, None) is not None:
            raise MrtaError(f"--{key} is for the genetic algorithms, not --method {method}")
    opts: dict[str, Any] = {}
    keys = ("gap", "threads", "log", "backend") if method == "milp" else ("threads", "log")
    for key in ("gap", "warm_start", "backend"):
        if method != "milp" and getattr(args, key, None) is not None:
            raise MrtaError(f"--{key.replace('_', '-')} is for --method milp, not "
                            f"--method {method}")
    for key in keys:
        if getattr(args, key, None) is not None:
            opts[{"gap": "mip_rel_gap"}.get(key, key)] = getattr(args, key)
    if getattr(args, "warm_start", None):
        from mrta.solution import read_solution

        opts["warm_start"] = read_solution(args.warm_start)
    return opts


class Progress:
    """A tqdm bar over generations, shown only once a run has taken a second."""

    def __init__(self, total: int | None, label: str, enabled: bool):
        self.bar = None
        if enabled:
            from tqdm import tqdm

            self.bar = tqdm(total=total, desc=label, unit="gen", delay=1.0, leave=False,
                            file=sys.stderr)
        self.seen = 0

    def __call__(self, generation: int, best: float) -> None:
        if self.bar is not None:
            self.bar.update(generation - self.seen)
            self.seen = generation
            self.bar.set_postfix(best=f"{best:g}", refresh=False)

    def close(self) -> None:
        if self.bar is not None:
            self.bar.close()


def summary_lines(sol: Solution) -> list[str]:
    def fmt(x: float | None) -> str:
        return "-" if x is None else f"{x:g}"

    gap = sol.gap
    lines = [f"status       {sol.status}", f"cost         {fmt(sol.objective)}",
             f"bound        {fmt(sol.bound)}",
             f"gap          {'-' if gap is None else f'{100 * gap:.2f}%'}",
             f"robots       {fmt(sol.robots_used)}", f"distance     {fmt(sol.distance)} moves",
             f"collisions   {fmt(sol.collisions)}", f"seconds      {sol.runtime_s:.2f}"]
    if "message" in sol.stats:
        lines.append(f"message      {sol.stats['message']}")
    return lines


def add_solver_options(p: argparse.ArgumentParser) -> None:
    cli = _cli()
    p.add_argument("--time-limit", type=cli._positive_float, metavar="S",
                   help="wall-clock seconds for the search (default: none for the GAs, which "
                        "stop after their generations; 60 for milp and exact)")
    ga = p.add_argument_group("genetic algorithms (ga, hga)")
    ga.add_argument("--generations", type=cli._positive_int, metavar="G",
                    help="generations (default: 100 for ga, the paper's; 60 for hga)")
    ga.add_argument("--population", type=cli._positive_int, metavar="P",
                    help="population size (default: 50 for ga, the paper's; 20 for hga)")


# -- solve -----------------------------------------------------------------------------


@command
def _solve_parser(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser(
        "solve", help="solve an instance and write the solution",
        description="Solve an instance with one method, print a summary (status, cost, bound, "
                    "gap, robots, distance, collisions, seconds) and write the solution file. "
                    "Methods: " + "; ".join(f"{m.name}: {m.summary}"
                                            for m in methods.METHODS.values()) + ".")
    p.add_argument("instance", help="instance file (TOML)")
    p.add_argument("--method", default=methods.DEFAULT_METHOD, choices=sorted(methods.METHODS),
                   help=f"solver (default {methods.DEFAULT_METHOD})")
    p.add_argument("--seed", type=int, default=1, help="random seed (default 1)")
    p.add_argument("--out", metavar="SOLUTION.json",
                   help="write the solution here (default: <instance>.<method>.json in the "
                        "current folder)")
    p.add_argument("--quiet", action="store_true", help="no progress bar")
    add_solver_options(p)
    for register in MILP_OPTIONS:
        register(p)
    p.set_defaults(func=cmd_solve)


def add_milp_options(p: argparse.ArgumentParser) -> None:
    cli = _cli()
    g = p.add_argument_group("the MILP (milp)")
    g.add_argument("--gap", type=cli.number_type(float, lambda v: 0 <= v < 1,
                                                 "a number in [0, 1)"), metavar="G",
                   help="relative gap at which HiGHS stops and calls the result optimal "
                        "(default 1e-6)")
    g.add_argument("--threads", type=cli._positive_int, metavar="N", help="HiGHS threads")
    g.add_argument("--warm-start", metavar="SOLUTION.json",
                   help="a feasible solution (e.g. from --method hga) given to HiGHS as a MIP "
                        "start; uses the highspy back end")
    g.add_argument("--backend", choices=("cvxpy", "highspy"),
                   help="how HiGHS is called (default cvxpy; highspy with --warm-start)")
    g.add_argument("--log", action="store_true", default=None, help="print HiGHS' log")


MILP_OPTIONS: list[Callable[[argparse.ArgumentParser], None]] = [add_milp_options]


def cmd_solve(args: argparse.Namespace) -> int:
    inst = read_instance(args.instance)
    method = methods.get(args.method)
    opts = method_options(args, args.method)
    progress = None
    if args.method in ("ga", "hga"):
        total = opts["params"].generations
        progress = Progress(total, f"{args.method} {inst.name}", not args.quiet)
        opts["on_generation"] = progress
    time_limit = args.time_limit
    if time_limit is None and args.method in ("milp", "exact"):
        time_limit = 60.0
    try:
        sol = method.load()(inst, seed=args.seed, time_limit=time_limit, **opts)
    finally:
        if progress:
            progress.close()
    out = Path(args.out) if args.out else Path(f"{inst.name}.{args.method}.json")
    sol.write(out)
    seed = "" if method.deterministic else f", seed {args.seed}"
    print(f"{inst.name}: {args.method}{seed}")
    print("\n".join(summary_lines(sol)))
    print(f"wrote {out}")
    return 0


# -- runs ------------------------------------------------------------------------------


@command
def _runs_parser(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser(
        "runs", help="the paper's table: many seeded runs of a GA on one instance",
        description="Run a method with seeds 1..N (or --first-seed..) and print the paper's "
                    "statistics: mean, max, min and standard deviation of distance, total cost "
                    "and run time, and the robots used. One CSV row per run.")
    p.add_argument("instance", help="instance file (TOML)")
    p.add_argument("--method", default=methods.DEFAULT_METHOD, choices=["ga", "hga"])
    p.add_argument("--runs", type=_cli()._positive_int, default=30,
                   help="number of runs (default 30, the paper's)")
    p.add_argument("--first-seed", type=int, default=1, help="seed of the first run (default 1)")
    p.add_argument("--out", metavar="runs.csv", help="write one row per run here")
    p.add_argument("--quiet", action="store_true", help="no progress bar")
    add_solver_options(p)
    p.set_defaults(func=cmd_runs)


def solution_row(sol: Solution, **extra: Any) -> dict[str, Any]:
    row = {k: None if k == "gap" else getattr(sol, k) for k in SPEC_COLUMNS}
    row["status"] = str(sol.status)
    for key in ("generations", "best_generation"):
        if key in sol.stats:
            row[key] = sol.stats[key]
    row.update(extra)
    return row


def cmd_runs(args: argparse.Namespace) -> int:
    import pandas as pd
    from tqdm import tqdm

    inst = read_instance(args.instance)
    method = methods.get(args.method)
    opts = method_options(args, args.method)
    rows = []
    seeds = range(args.first_seed, args.first_seed + args.runs)
    for seed in tqdm(seeds, desc=f"{args.method} {inst.name}", unit="run", disable=args.quiet,
                     file=sys.stderr, leave=False):
        sol = method.load()(inst, seed=seed, time_limit=args.time_limit, **opts)
        rows.append(solution_row(sol, history=json.dumps([round(b, 6) for b, _ in sol.history]),
                                 history_mean=json.dumps([round(m, 6) for _, m in sol.history])))
    table = pd.DataFrame(rows)
    print_runs_table(inst, args.method, table)
    if args.out:
        table.to_csv(args.out, index=False)
        print(f"wrote {args.out}", file=sys.stderr)
    return 0


def runs_statistics(table: Any) -> list[tuple[str, float, float, float, float]]:
    """(quantity, mean, max, min, std) for distance, total cost and run time, as in the paper."""
    ok = table[table["status"].isin(["optimal", "feasible"])]
    out = []
    for label, col in (("distance", "distance"), ("total cost", "objective"),
                       ("run time s", "runtime_s")):
        v = [float(x) for x in ok[col]]
        if v:
            out.append((label, statistics.fmean(v), max(v), min(v),
                        statistics.stdev(v) if len(v) > 1 else 0.0))
    return out


def print_runs_table(inst: Instance, method: str, table: Any) -> None:
    print(f"{inst.name}: {method}, {len(table)} runs")
    print(f"{'':12s}{'mean':>10s}{'max':>10s}{'min':>10s}{'std':>10s}")
    for label, mean, hi, lo, sd in runs_statistics(table):
        print(f"{label:12s}{mean:10.2f}{hi:10.2f}{lo:10.2f}{sd:10.2f}")
    used = table["robots_used"].dropna().astype(int).value_counts().sort_index()
    print("robots used  " + ", ".join(f"{k}: {v} runs" for k, v in used.items()))
    print("collisions   " + ", ".join(
        f"{k}: {v} runs" for k, v in table["collisions"].dropna().astype(int)
        .value_counts().sort_index().items()))
    bad = table[~table["status"].isin(["optimal", "feasible"])]
    if len(bad):
        print(f"{len(bad)} runs without a solution")


# -- plot ------------------------------------------------------------------------------


@command
def _plot_parser(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("plot", help="figures from result tables",
                       description="Draw a figure from a CSV written by mrta runs or compare.")
    kinds = p.add_subparsers(dest="figure", required=True, metavar="FIGURE")
    conv = kinds.add_parser(
        "convergence", help="best cost per generation (the paper's Figure 2)",
        description="Best cost per generation of every run in a CSV from 'mrta runs' (thin "
                    "lines), the best run in bold with its population mean dashed.")
    conv.add_argument("csv", help="CSV written by mrta runs")
    conv.add_argument("--out", required=True, metavar="FILE.png", help="PNG, SVG or PDF file")
    conv.set_defaults(func=cmd_plot_convergence)


def read_table(path: str, needed: list[str]) -> Any:
    import pandas as pd

    try:
        table = pd.read_csv(path)
    except FileNotFoundError:
        raise MrtaError(f"{path}: file does not exist") from None
    except (pd.errors.ParserError, pd.errors.EmptyDataError, UnicodeDecodeError) as exc:
        raise MrtaError(f"{path}: not a readable CSV: {exc}") from None
    missing = [c for c in needed if c not in table.columns]
    if missing:
        raise MrtaError(f"{path}: expected columns {missing}; is it a table from mrta runs?")
    return table


def cmd_plot_convergence(args: argparse.Namespace) -> int:
    _cli()._check_out_suffix(args.out, (".png", ".svg", ".pdf"))
    table = read_table(args.csv, ["instance", "method", "seed", "objective", "history"])
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(7, 4.2))
    best_row = table.loc[table["objective"].astype(float).idxmin()]
    for _, row in table.iterrows():
        ax.plot(json.loads(row["history"]), color="0.75", lw=0.8)
    best = json.loads(best_row["history"])
    ax.plot(best, color="C0", lw=2.2, label=f"best run (seed {best_row['seed']}): best cost")
    if "history_mean" in table.columns and isinstance(best_row["history_mean"], str):
        mean = [m for m in json.loads(best_row["history_mean"]) if math.isfinite(m)]
        ax.plot(mean, color="C1", lw=1.2, ls="--", label="best run: population mean")
    ax.plot([], color="0.75", lw=0.8, label=f"all {len(table)} runs: best cost")
    ax.set_xlabel("generation")
    ax.set_ylabel("cost (fixed + distance + penalty)")
    ax.set_title(f"{best_row['instance']}: {best_row['method']} convergence")
    ax.legend()
    ax.grid(alpha=0.3)
    fig.savefig(args.out, dpi=150, bbox_inches="tight")
    plt.close(fig)
    print(f"wrote {args.out}", file=sys.stderr)
    return 0


# -- compare ---------------------------------------------------------------------------


@command
def _compare_parser(sub: argparse._SubParsersAction) -> None:
    cli = _cli()
    p = sub.add_parser(
        "compare", help="run methods on instances, write result and summary tables",
        description="Run every (instance, method, seed) once with the same time limit, check "
                    "each solution with the validator, append its row to the CSV at once and "
                    "its solution to the folder beside it (OUT.solutions/). Rerunning the same "
                    "command runs only what is missing. At the end the gap column is filled "
                    "against the best proven bound per instance and a summary per (instance, "
                    "method) is written to OUT.summary.csv and printed. Deterministic methods "
                    "(milp, exact) run once per instance.",
        epilog="Example: mrta compare instances/small/*.toml --methods milp,ga,hga --seeds 1-5 "
               "--out results.csv.  On a Dask cluster: start 'dask scheduler' and "
               "'dask worker tcp://HOST:8786' (with mrta installed), then add --scheduler "
               "tcp://HOST:8786.")
    p.add_argument("instances", nargs="+", help="instance files (TOML)")
    p.add_argument("--methods", default="milp,ga,hga",
                   help=f"comma list of {', '.join(sorted(methods.METHODS))} (default "
                        "milp,ga,hga)")
    p.add_argument("--seeds", default="1-30", help="seeds, as 1-30 or 1,2,5 (default 1-30)")
    p.add_argument("--time-limit", type=cli._positive_float, metavar="S",
                   help="the same wall-clock limit for every run (default: none; the GAs stop "
                        "after their generations, milp and exact until proven)")
    p.add_argument("--generations", type=cli._positive_int, metavar="G",
                   help="generations for ga and hga (default: their own)")
    p.add_argument("--population", type=cli._positive_int, metavar="P",
                   help="population for ga and hga (default: their own)")
    p.add_argument("--jobs", type=cli._positive_int, default=1, metavar="N",
                   help="runs at once on a local process pool (default 1)")
    p.add_argument("--scheduler", metavar="tcp://HOST:PORT",
                   help="send the runs to this Dask scheduler instead (needs mrta[dist])")
    p.add_argument("--out", required=True, metavar="results.csv", help="the result table")
    p.add_argument("--quiet", action="store_true", help="no progress bar")
    p.set_defaults(func=cmd_compare)


def cmd_compare(args: argparse.Namespace) -> int:
    import pandas as pd

    from mrta import harness

    names = [m.strip() for m in args.methods.split(",") if m.strip()]
    if not names:
        raise MrtaError("--methods: name at least one method")
    for name in names:
        methods.get(name)
    if args.jobs > 1 and args.scheduler:
        raise MrtaError("--jobs and --scheduler: choose one")
    seeds = harness.parse_seeds(args.seeds)
    params: dict[str, dict[str, Any]] = {}
    for name in ("ga", "hga"):
        opts = {k: getattr(args, k) for k in ("generations", "population")
                if getattr(args, k) is not None}
        if opts and name in names:
            params[name] = opts
    out = Path(args.out)
    if out.suffix.lower() != ".csv":
        raise MrtaError(f"--out {out}: expected a file ending in .csv")
    try:
        summary = harness.compare(args.instances, names, seeds, out, time_limit=args.time_limit,
                                  jobs=args.jobs, scheduler=args.scheduler, params=params,
                                  progress=not args.quiet)
    except KeyboardInterrupt:
        print(f"mrta compare: interrupted; finished runs are in {out}; rerun the same command "
              "to go on", file=sys.stderr)
        return 130
    table = pd.read_csv(summary)
    with pd.option_context("display.max_columns", None, "display.width", 200,
                           "display.float_format", "{:.4g}".format):
        print(table[["instance", "method", "runs", "solved", "optimal_hit_rate", "mean_cost",
                     "min_cost", "max_cost", "mean_gap", "max_gap", "mean_runtime_s"]]
              .to_string(index=False))
    print(f"wrote {out} and {summary}", file=sys.stderr)
    return 0


# -- more figures --------------------------------------------------------------------------


@command
def _plot_more(sub: argparse._SubParsersAction) -> None:
    """Adds 'gaps' and 'scaling' under 'plot' (the parser made by _plot_parser)."""
    plot = sub.choices["plot"]
    kinds = next(a for a in plot._actions if isinstance(a, argparse._SubParsersAction))
    gaps = kinds.add_parser("gaps", help="mean gap per instance and method",
                            description="Mean optimality gap (min to max as error bars) of "
                                        "each method on each instance of a compare table.")
    gaps.add_argument("csv", help="CSV written by mrta compare")
    gaps.add_argument("--out", required=True, metavar="FILE.png", help="PNG, SVG or PDF file")
    gaps.set_defaults(func=cmd_plot_gaps)
    sc = kinds.add_parser("scaling", help="runtime and gap against instance size",
                          description="Mean runtime (log scale) and mean gap of each method "
                                      "against the number of tasks, from a compare table.")
    sc.add_argument("csv", help="CSV written by mrta compare")
    sc.add_argument("--out", required=True, metavar="FILE.png", help="PNG, SVG or PDF file")
    sc.set_defaults(func=cmd_plot_scaling)


def _compare_table(path: str) -> Any:
    import pandas as pd

    t = read_table(path, ["instance", "method", "status", "objective", "gap", "runtime_s",
                          "tasks"])
    for c in ("objective", "gap", "runtime_s", "tasks"):
        t[c] = pd.to_numeric(t[c], errors="coerce")
    return t


def _figure() -> Any:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def cmd_plot_gaps(args: argparse.Namespace) -> int:
    _cli()._check_out_suffix(args.out, (".png", ".svg", ".pdf"))
    t = _compare_table(args.csv)
    plt = _figure()
    inst = list(dict.fromkeys(t["instance"]))
    meths = list(dict.fromkeys(t["method"]))
    fig, ax = plt.subplots(figsize=(max(6.0, 0.9 * len(inst) * max(1, len(meths)) / 2), 4.2))
    width = 0.8 / max(1, len(meths))
    for k, m in enumerate(meths):
        g = t[t["method"] == m].groupby("instance")["gap"]
        mean = g.mean().reindex(inst) * 100
        lo = (g.mean() - g.min()).reindex(inst) * 100
        hi = (g.max() - g.mean()).reindex(inst) * 100
        ax.bar([i + k * width for i in range(len(inst))], mean.fillna(0), width,
               yerr=[lo.fillna(0), hi.fillna(0)], capsize=2, label=m)
    ax.set_xticks([i + width * (len(meths) - 1) / 2 for i in range(len(inst))])
    ax.set_xticklabels(inst, rotation=30, ha="right", fontsize=8)
    ax.set_ylabel("gap to the best proven bound (%)")
    ax.set_title("Optimality gap per instance (bars: mean; whiskers: min to max over seeds)")
    ax.legend(title="method")
    ax.grid(axis="y", alpha=0.3)
    fig.savefig(args.out, dpi=150, bbox_inches="tight")
    plt.close(fig)
    print(f"wrote {args.out}", file=sys.stderr)
    return 0


def cmd_plot_scaling(args: argparse.Namespace) -> int:
    _cli()._check_out_suffix(args.out, (".png", ".svg", ".pdf"))
    t = _compare_table(args.csv)
    plt = _figure()
    fig, (a1, a2) = plt.subplots(1, 2, figsize=(10, 4))
    for m, g in t.groupby("method", sort=False):
        by = g.groupby("tasks")
        a1.plot(by["runtime_s"].mean(), "o-", label=m)
        a2.plot(by["gap"].mean() * 100, "o-", label=m)
    a1.set_yscale("log")
    a1.set_xlabel("tasks")
    a1.set_ylabel("mean run time (s, log scale)")
    a1.set_title("What proof costs: run time against size")
    a2.set_xlabel("tasks")
    a2.set_ylabel("mean gap to the best proven bound (%)")
    a2.set_title("How far from optimal")
    for a in (a1, a2):
        a.grid(alpha=0.3)
        a.legend(title="method")
    fig.savefig(args.out, dpi=150, bbox_inches="tight")
    plt.close(fig)
    print(f"wrote {args.out}", file=sys.stderr)
    return 0
