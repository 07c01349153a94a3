"""Commands that run solvers (solve, runs, plot); registered into the CLI's parser."""

from __future__ import annotations

import argparse
import json
import math
import os
import re
import statistics
import sys
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

from mrta import methods
from mrta.errors import MrtaError
from mrta.instance import Instance, read_instance
from mrta.progress import Progress
from mrta.solution import Solution, Status

REGISTER: list[Callable[[argparse._SubParsersAction], None]] = []

EXIT_INTERRUPTED = 130

SPEC_COLUMNS = ["instance", "method", "seed", "status", "objective", "bound", "gap",
                "robots_used", "distance", "collisions", "runtime_s"]


def command(fn: Callable[[argparse._SubParsersAction], None]
            ) -> Callable[[argparse._SubParsersAction], None]:
    REGISTER.append(fn)
    return fn


def _cli() -> Any:
    from mrta import cli

    return cli


# -- method options from the registry ------------------------------------------------------


def add_method_options(p: argparse.ArgumentParser, *, per_method: bool = False) -> None:
    """``--time-limit``, one flag per option any method declares, and ``--option KEY=VALUE``.

    The flags are generated from :mod:`mrta.methods`: a flag given for a method that does not
    declare it is an error naming both. With ``per_method``, ``--option`` also takes
    ``METHOD.KEY=VALUE`` (compare runs several methods).
    """
    cli = _cli()
    p.add_argument("--time-limit", type=cli._positive_float, metavar="S",
                   help="wall-clock seconds for the whole run (default: the method's own; "
                        "see 'mrta methods')")
    target = "METHOD.KEY=VALUE or KEY=VALUE" if per_method else "KEY=VALUE"
    p.add_argument("-o", "--option", action="append", default=[], metavar=target,
                   help="a method option, e.g. -o generations=200 (repeatable; 'mrta methods' "
                        "lists every method's options)")
    g = p.add_argument_group("method options (each applies to the methods that declare it; "
                             "'mrta methods' lists them)")
    for name, owners in methods.all_options().items():
        opt = owners[0][1]
        where = "; ".join(f"{m.name}: default {o.describe_default()}" for m, o in owners)
        kwargs: dict[str, Any] = {"dest": f"opt_{name}", "default": None,
                                  "help": f"{opt.help} ({where})"}
        if opt.kind is bool:
            kwargs["action"] = argparse.BooleanOptionalAction
        else:
            kwargs["type"] = _flag_type(opt)
            kwargs["metavar"] = opt.metavar or ("|".join(opt.choices) if opt.choices
                                                else opt.kind.__name__.upper())
        g.add_argument(opt.flag, **kwargs)


def _flag_type(opt: methods.Option) -> Callable[[str], Any]:
    def parse(text: str) -> Any:
        try:
            return opt.coerce(opt.parse_text(text))
        except ValueError as exc:
            raise argparse.ArgumentTypeError(f"{exc}, got {text!r}") from None

    return parse


def given_options(args: argparse.Namespace, names: list[str]) -> dict[str, dict[str, Any]]:
    """Per method in ``names``: the options the command line gives it, checked.

    A flag that none of the methods declares, or (with one method) a flag it does not
    declare, is an error naming the method and the option.
    """
    out: dict[str, dict[str, Any]] = {n: {} for n in names}
    chosen = [methods.get(n) for n in names]
    for name, owners in methods.all_options().items():
        value = getattr(args, f"opt_{name}", None)
        if value is None:
            continue
        takers = [m for m in chosen if name in m.defaults()]
        if not takers:
            flag = owners[0][1].flag
            who = ", ".join(m.name for m, _ in owners)
            raise methods.OptionError(f"{flag} is an option of {who}, not of "
                                      f"{', '.join(names)}")
        for m in takers:
            out[m.name][name] = value
    for item in getattr(args, "option", []):
        key, sep, text = item.partition("=")
        if not sep or not key.strip():
            raise methods.OptionError(f"--option {item!r}: expected KEY=VALUE")
        key = key.strip()
        meth, dot, key_only = key.rpartition(".")
        if dot:
            if meth not in names:
                raise methods.OptionError(f"--option {item!r}: method {meth!r} is not among "
                                          f"{', '.join(names)}")
            takers = [methods.get(meth)]
            takers[0].option(key_only)
            key = key_only
        else:
            takers = [m for m in chosen if key in m.defaults()]
            if not takers and len(chosen) == 1:
                chosen[0].option(key)  # raises, listing the method's options
            if not takers:
                raise methods.OptionError(f"--option {item!r}: none of {', '.join(names)} has "
                                          f"an option {key!r}")
        for m in takers:
            out[m.name][key] = text
    return {n: methods.get(n).check_options(o) for n, o in out.items()}


class ProgressBar:
    """A tqdm bar over a method's steps, shown once a run has taken a second; it keeps the
    last :class:`~mrta.progress.Progress`, whose ``plan`` an interrupted run writes."""

    def __init__(self, method: methods.Method, total: int | None, label: str, enabled: bool):
        self.bar = None
        self.last: Progress | None = None
        if enabled:
            from tqdm import tqdm

            self.bar = tqdm(total=total, desc=label, unit=method.progress_unit, delay=1.0,
                            leave=False, file=sys.stderr)
        self.seen = 0

    def __call__(self, event: Progress) -> None:
        if event.plan is not None or self.last is None:
            self.last = event
        if self.bar is not None:
            self.bar.update(max(0, event.step - self.seen))
            self.seen = max(self.seen, event.step)
            info = {"best": "-" if event.best is None else f"{event.best:g}"}
            if event.robots is not None:
                info["robots"] = str(event.robots)
            if event.collisions is not None:
                info["collisions"] = str(event.collisions)
            self.bar.set_postfix(info, refresh=False)

    def best_plan(self) -> Solution | None:
        """The best plan so far (checked, ``feasible``), or None."""
        if self.last is None or self.last.plan is None:
            return None
        sol = self.last.plan()
        sol.status = Status.FEASIBLE
        sol.proof = None
        sol.stats["interrupted"] = True
        return sol

    def close(self) -> None:
        if self.bar is not None:
            self.bar.close()


def summary_lines(sol: Solution, inst: Instance | None = None) -> list[str]:
    def fmt(x: float | None) -> str:
        return "-" if x is None else f"{x:g}"

    gap = sol.gap
    status = str(sol.status) + (f" (proof: {sol.proof})" if sol.proof else "")
    collisions = fmt(sol.collisions)
    if inst is not None and sol.collisions:
        collisions += f" (penalty {inst.penalty * sol.collisions:g} paid)"
    lines = [f"status       {status}", f"cost         {fmt(sol.objective)}",
             f"bound        {fmt(sol.bound)}",
             f"gap          {'-' if gap is None else f'{100 * gap:.2f}%'}",
             f"robots       {fmt(sol.robots_used)}", f"distance     {fmt(sol.distance)} moves",
             f"collisions   {collisions}",
             f"seconds      {0.0 if sol.runtime_s is None else sol.runtime_s:.2f}"]
    if sol.stats.get("fallback"):
        lines.append(f"fallback     {sol.stats['fallback']}")
    if "message" in sol.stats:
        lines.append(f"message      {sol.stats['message']}")
    return lines


def safe_name(text: str, limit: int = 80) -> str:
    """A file-name stem from an instance name: letters, digits, '.', '_' and '-' only."""
    stem = re.sub(r"[^A-Za-z0-9._-]+", "_", text).strip("._")[:limit]
    return stem or "instance"


def check_out(path: str, suffixes: tuple[str, ...]) -> Path:
    """An output file whose folder exists and is writable, checked before any work."""
    out = Path(path)
    if out.suffix.lower() not in suffixes:
        raise MrtaError(f"--out {path}: expected a file ending in {', '.join(suffixes)}")
    folder = out.parent if str(out.parent) else Path(".")
    if not folder.is_dir():
        raise MrtaError(f"--out {path}: the folder {str(folder)!r} does not exist")
    if out.is_dir():
        raise MrtaError(f"--out {path}: is a folder")
    if not os.access(folder, os.W_OK):
        raise MrtaError(f"--out {path}: the folder {str(folder)!r} is not writable")
    return out


# -- solve -----------------------------------------------------------------------------


@command
def _solve_parser(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser(
        "solve", help="solve an instance and write the solution",
        description="Solve an instance with one method, print a summary (status and proof, "
                    "cost, bound, gap, robots, distance, collisions, seconds) and write the "
                    "solution file. Ctrl-C writes the best plan found so far and exits 130. "
                    "Methods: " + "; ".join(f"{m.name}: {m.summary}"
                                            for m in methods.METHODS.values()) + ".",
        epilog="Examples: mrta solve g.toml; mrta solve g.toml --method milp --time-limit 30 "
               "--no-symmetry; mrta solve g.toml --method hga -o generations=200.")
    p.add_argument("instance", help="instance file (TOML)")
    p.add_argument("--method", default=methods.DEFAULT_METHOD, choices=sorted(methods.METHODS),
                   help=f"solver (default {methods.DEFAULT_METHOD}; 'mrta methods' lists them)")
    p.add_argument("--seed", type=int, default=1, help="random seed (default 1)")
    p.add_argument("--out", metavar="SOLUTION.json",
                   help="write the solution here (default: <instance>.<method>.json in the "
                        "current folder)")
    p.add_argument("--quiet", action="store_true", help="no progress bar")
    add_method_options(p)
    p.set_defaults(func=cmd_solve)


def cmd_solve(args: argparse.Namespace) -> int:
    method = methods.get(args.method)
    opts = given_options(args, [method.name])[method.name]
    method.available()
    if args.out:
        out = check_out(args.out, (".json",))
    inst = read_instance(args.instance)
    if not args.out:
        out = Path(f"{safe_name(inst.name)}.{method.name}.json")
    bar = None
    if method.progress:
        total = opts.get("generations", method.defaults().get("generations"))
        bar = ProgressBar(method, total, f"{method.name} {inst.name}", not args.quiet)
    seed = "" if method.deterministic else f", seed {args.seed}"
    t0 = time.perf_counter()
    try:
        sol = method.run(inst, seed=args.seed, time_limit=args.time_limit, on_progress=bar,
                         **opts)
    except KeyboardInterrupt:
        best = bar.best_plan() if bar is not None else None
        if bar is not None:
            bar.close()
        if best is None:
            print("mrta solve: interrupted before a plan was found; nothing written",
                  file=sys.stderr)
            return EXIT_INTERRUPTED
        best.runtime_s = time.perf_counter() - t0
        best.write(out)
        print(f"{inst.name}: {method.name}{seed} (interrupted: the best plan so far)")
        print("\n".join(summary_lines(best, inst)))
        print(f"wrote {out}")
        return EXIT_INTERRUPTED
    finally:
        if bar is not None:
            bar.close()
    sol.write(out)
    print(f"{inst.name}: {method.name}{seed}")
    print("\n".join(summary_lines(sol, inst)))
    print(f"wrote {out}")
    return 0


# -- methods ---------------------------------------------------------------------------


@command
def _methods_parser(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("methods", help="list the methods with their options and defaults",
                       description="Every method mrta knows (built in or registered), what it "
                                   "can claim, its default budget and its options with types "
                                   "and defaults. Give an option as --NAME VALUE or -o "
                                   "NAME=VALUE to solve, runs or compare.")
    p.add_argument("name", nargs="?", help="one method only")
    p.set_defaults(func=cmd_methods)


def cmd_methods(args: argparse.Namespace) -> int:
    chosen = [methods.get(args.name)] if args.name else None
    sys.stdout.write(methods.describe(chosen))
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
    p.add_argument("--method", default=methods.DEFAULT_METHOD, choices=sorted(methods.METHODS),
                   help=f"method (default {methods.DEFAULT_METHOD})")
    p.add_argument("--runs", type=_cli()._positive_int, default=30,
                   help="number of runs (default 30, the paper's)")
    p.add_argument("--first-seed", type=int, default=1, help="seed of the first run (default 1)")
    p.add_argument("--out", metavar="runs.csv", help="write one row per run here")
    p.add_argument("--quiet", action="store_true", help="no progress bar")
    add_method_options(p)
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

    method = methods.get(args.method)
    opts = given_options(args, [method.name])[method.name]
    method.available()
    if args.out:
        check_out(args.out, (".csv",))
    inst = read_instance(args.instance)
    rows = []
    seeds = range(args.first_seed, args.first_seed + args.runs)
    for seed in tqdm(seeds, desc=f"{args.method} {inst.name}", unit="run", disable=args.quiet,
                     file=sys.stderr, leave=False):
        sol = method.run(inst, seed=seed, time_limit=args.time_limit, **opts)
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
    import pandas as pd

    ok = table[table["status"].isin(["optimal", "feasible"])]
    out = []
    for label, col in (("distance", "distance"), ("total cost", "objective"),
                       ("run time s", "runtime_s")):
        v = [float(x) for x in ok[col] if x is not None and not pd.isna(x)]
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
                    f"({', '.join(m.name for m in methods.METHODS.values() if m.deterministic)}"
                    ") run once per instance. Two sweeps cannot write one table at once.",
        epilog="Example: mrta compare instances/small/*.toml --methods milp,ga,hga --seeds 1-5 "
               "--out results.csv.  On a Dask cluster: start 'dask scheduler' and "
               "'dask worker tcp://HOST:8786' (with mrta installed), then add --scheduler "
               "tcp://HOST:8786.")
    p.add_argument("instances", nargs="+", help="instance files (TOML)")
    p.add_argument("--methods", default=",".join(methods.DEFAULT_COMPARE),
                   help=f"comma list of {', '.join(sorted(methods.METHODS))} (default "
                        f"{','.join(methods.DEFAULT_COMPARE)}; 'mrta methods' lists them)")
    p.add_argument("--seeds", default="1-30", help="seeds, as 1-30 or 1,2,5 (default 1-30)")
    add_method_options(p, per_method=True)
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
    params = given_options(args, names)
    for name in names:
        methods.get(name).available()
    if args.jobs > 1 and args.scheduler:
        raise MrtaError("--jobs and --scheduler: choose one")
    seeds = harness.parse_seeds(args.seeds)
    out = check_out(args.out, (".csv",))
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
