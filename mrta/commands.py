"""Commands that run solvers (solve, runs, compare), draw figures (plot) and plans (draw,
animate, steps); registered into the CLI's parser."""

from __future__ import annotations

import argparse
import json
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


def show_progress(args: argparse.Namespace) -> bool:
    """Progress bars only on a terminal, and not with --quiet (logs get no carriage returns)."""
    return not args.quiet and sys.stderr.isatty()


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
    p.add_argument("--quiet", action="store_true",
                   help="no progress bar (there is none when stderr is not a terminal)")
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
        bar = ProgressBar(method, total, f"{method.name} {inst.name}", show_progress(args))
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
    p.add_argument("--quiet", action="store_true",
                   help="no progress bar (there is none when stderr is not a terminal)")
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
    for seed in tqdm(seeds, desc=f"{args.method} {inst.name}", unit="run",
                     disable=not show_progress(args), file=sys.stderr, leave=False):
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
                    "lines) and their median, the best run in bold with its population mean "
                    "dashed, and the optimum (or best proven bound) as a dotted line where it "
                    "is known: from --reference or a bound in the table.")
    conv.add_argument("csv", help="CSV written by mrta runs")
    conv.add_argument("--out", required=True, metavar="FILE.png", help="PNG, SVG or PDF file")
    add_reference_option(conv)
    conv.set_defaults(func=cmd_plot_convergence)


REFERENCE_HELP = ("a CSV of known optima or proven bounds, with columns 'instance' and "
                  "'optimum' or 'bound' (instances/optima.csv is one); gaps use the best of it "
                  "and the bounds in the table. Instances are matched by name")


def add_reference_option(p: argparse.ArgumentParser) -> None:
    p.add_argument("--reference", metavar="FILE.csv", help=REFERENCE_HELP)


def _reference(args: argparse.Namespace) -> dict[str, float] | None:
    from mrta import harness

    return harness.read_reference(args.reference) if args.reference else None


def read_table(path: str, needed: list[str]) -> Any:
    from mrta import plots

    return plots.read_table(path, needed)


def cmd_plot_convergence(args: argparse.Namespace) -> int:
    from mrta import plots

    _cli()._check_out_suffix(args.out, (".png", ".svg", ".pdf"))
    reference = _reference(args)
    table = read_table(args.csv, ["instance", "method", "seed", "objective", "history"])
    if not table["objective"].notna().any():
        raise MrtaError(f"{args.csv}: no run has a cost to draw")
    plots.convergence(table, args.out, reference)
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
                    "against the best proven bound per instance (from any row, or from "
                    "--reference), a summary per (instance, method) is written to "
                    "OUT.summary.csv and each two methods are compared on the same instances "
                    "and seeds (lower cost won, tied, lost; the Wilcoxon signed-rank test) in "
                    "OUT.pairs.csv; both are printed. Gaps are fractions in the CSVs "
                    "((cost - bound) / cost: 0.05 is 5 %) and percent in the printed tables, "
                    "whose headers say '%'. Deterministic methods "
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
    add_reference_option(p)
    p.add_argument("--quiet", action="store_true",
                   help="no progress bar (there is none when stderr is not a terminal)")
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
    reference = _reference(args)
    try:
        summary = harness.compare(args.instances, names, seeds, out, time_limit=args.time_limit,
                                  jobs=args.jobs, scheduler=args.scheduler, params=params,
                                  progress=show_progress(args), reference=reference)
    except KeyboardInterrupt:
        print(f"mrta compare: interrupted; finished runs are in {out}; rerun the same command "
              "to go on", file=sys.stderr)
        return 130
    print_summary(pd.read_csv(summary))
    pairs = harness.pairs_path(out)
    print_pairs(pd.read_csv(pairs, keep_default_na=False, na_values=[""]))
    if pd.read_csv(out)["gap"].isna().all():
        print("note: no instance has a proven bound, so every gap is empty; add "
              f"{methods.provers()} to --methods, or give --reference FILE (e.g. "
              "instances/optima.csv)", file=sys.stderr)
    print(f"wrote {out}, {summary} and {pairs}", file=sys.stderr)
    return 0


SUMMARY_PRINTED = {"instance": "instance", "method": "method", "runs": "runs",
                   "solved": "solved", "optimal_hit_rate": "optimal %", "mean_cost": "mean cost",
                   "min_cost": "min cost", "max_cost": "max cost", "mean_gap": "mean gap %",
                   "max_gap": "max gap %", "mean_runtime_s": "mean s"}


def print_summary(table: Any) -> None:
    """The summary table as text: rates and gaps in percent (the CSV holds fractions)."""
    import pandas as pd

    t = table[list(SUMMARY_PRINTED)].copy()
    for c in ("optimal_hit_rate", "mean_gap", "max_gap"):
        t[c] = pd.to_numeric(t[c], errors="coerce") * 100

    def fmt(x: Any) -> str:
        return "-" if pd.isna(x) else f"{x:.4g}"

    with pd.option_context("display.max_columns", None, "display.width", 200):
        print(t.rename(columns=SUMMARY_PRINTED).to_string(
            index=False, na_rep="-", formatters={v: fmt for k, v in SUMMARY_PRINTED.items()
                                     if k not in ("instance", "method", "runs", "solved")}))


def print_pairs(pairs: Any) -> None:
    """Each two methods, paired on (instance, seed), in words."""
    from mrta import stats

    lines = stats.describe_pairs(pairs)
    if lines:
        print("\nmethods paired on (instance, seed): runs with the lower cost, Wilcoxon "
              "signed-rank test on the cost differences")
        for line in lines:
            print("  " + line)


# -- more figures --------------------------------------------------------------------------


@command
def _plot_more(sub: argparse._SubParsersAction) -> None:
    """Adds 'gaps' and 'scaling' under 'plot' (the parser made by _plot_parser)."""
    plot = sub.choices["plot"]
    kinds = next(a for a in plot._actions if isinstance(a, argparse._SubParsersAction))
    gaps = kinds.add_parser(
        "gaps", help="gap (%%) per instance and method",
        description="Optimality gap in percent of each method on each instance of a compare "
                    "table: a bar and a marker at the mean over seeds (so a zero gap shows), "
                    "min to max as a whisker, the value written above; 'no bound' where no "
                    "proven bound is known. Gaps are recomputed from the table's bounds and "
                    "--reference.")
    gaps.add_argument("csv", help="CSV written by mrta compare")
    gaps.add_argument("--out", required=True, metavar="FILE.png", help="PNG, SVG or PDF file")
    add_reference_option(gaps)
    gaps.set_defaults(func=cmd_plot_gaps)
    sc = kinds.add_parser(
        "scaling", help="run time and gap (%%) against instance size",
        description="Run time (s, log scale) and gap (%) of each method against the number of "
                    "tasks, from a compare table: the median over every run of every instance "
                    "of a size, min to max as a band; methods are set slightly apart on the "
                    "task axis so that equal values stay visible.")
    sc.add_argument("csv", help="CSV written by mrta compare")
    sc.add_argument("--out", required=True, metavar="FILE.png", help="PNG, SVG or PDF file")
    add_reference_option(sc)
    sc.set_defaults(func=cmd_plot_scaling)


def _compare_table(path: str, reference: dict[str, float] | None) -> Any:
    import pandas as pd

    from mrta import plots

    t = read_table(path, ["instance", "method", "status", "objective", "bound", "gap",
                          "runtime_s", "tasks"])
    for c in ("objective", "bound", "gap", "runtime_s", "tasks"):
        t[c] = pd.to_numeric(t[c], errors="coerce")
    return plots.with_gaps(t, reference)


def cmd_plot_gaps(args: argparse.Namespace) -> int:
    from mrta import plots

    _cli()._check_out_suffix(args.out, (".png", ".svg", ".pdf"))
    t = _compare_table(args.csv, _reference(args))
    for note in plots.gaps(t, args.out):
        print(f"note: {note}", file=sys.stderr)
    print(f"wrote {args.out}", file=sys.stderr)
    return 0


def cmd_plot_scaling(args: argparse.Namespace) -> int:
    from mrta import plots

    _cli()._check_out_suffix(args.out, (".png", ".svg", ".pdf"))
    t = _compare_table(args.csv, _reference(args))
    if not t["tasks"].notna().any():
        raise MrtaError(f"{args.csv}: no row gives its instance's number of tasks")
    plots.scaling(t, args.out)
    print(f"wrote {args.out}", file=sys.stderr)
    return 0


# -- plans: draw, animate, steps ---------------------------------------------------------------


def _read_plan(args: argparse.Namespace) -> tuple[Instance, Solution]:
    """The instance and the solution, checked: an infeasible plan is one line, exit 2."""
    from mrta.animate import check_plan
    from mrta.solution import read_solution

    inst = read_instance(args.instance)
    sol = read_solution(args.solution)
    check_plan(inst, sol, args.solution)
    return inst, sol


@command
def _plan_parsers(sub: argparse._SubParsersAction) -> None:
    """'draw', 'animate' and 'steps'."""
    dr = sub.add_parser("draw", help="draw an instance and optionally a solution's paths",
                        description=(
        "Draw the grid with a key (depot: gray with a black frame; tasks: pale amber; blocked "
        "cells: dark gray) and, with a solution, each robot's path in its own colour-blind-safe "
        "colour (Okabe-Ito) with arrows for direction, the visit order at each task (1, 2, ... "
        "per robot), waits (w = steps) and collisions (X, with their time steps). The solution "
        "is checked first: an infeasible one is refused with its first violation (exit 2; "
        "'mrta check' lists them all)."))
    dr.add_argument("instance", help="instance file (TOML)")
    dr.add_argument("solution", nargs="?", help="solution file (JSON), optional")
    dr.add_argument("--out", required=True, metavar="FILE.png", help="PNG, SVG or PDF file")
    dr.add_argument("--numbers", action=argparse.BooleanOptionalAction, default=None,
                    help="write each cell's serial number (default: on grids up to 400 cells)")
    dr.set_defaults(func=cmd_draw)

    an = sub.add_parser(
        "animate", help="a plan as a movie: one frame per time step (GIF, MP4 or HTML)",
        description="Animate a solution one frame per time step: obstacles, depot and tasks "
                    "(a task turns gray with its visit order once served), each robot in its "
                    "own colour-blind-safe colour (Okabe-Ito) with a short trail and its whole "
                    "route faint, what each robot does, collisions marked where and when they "
                    "happen, a time counter and the running cost (fixed cost per robot that "
                    "has left + distance cost per move so far + penalty per collision so "
                    "far). The solution is checked first: an infeasible one is refused with "
                    "its first violation (exit 2; 'mrta check' lists them all).",
        epilog="Formats by --out's suffix: .gif (Pillow), .mp4 (needs ffmpeg on PATH), .html "
               "(one self-contained page with a slider). A plan longer than --max-frames "
               "steps is drawn at evenly spaced steps, and the command says so. Example: mrta "
               "animate instances/paper/li2017-open.toml reports/paper/exact.json --out plan.gif")
    an.add_argument("instance", help="instance file (TOML)")
    an.add_argument("solution", help="solution file (JSON)")
    an.add_argument("--out", required=True, metavar="plan.gif|plan.mp4|plan.html",
                    help="GIF, MP4 or HTML file")
    an.add_argument("--fps", type=_cli()._positive_int, default=4,
                    help="frames (time steps) per second (default 4)")
    an.add_argument("--max-frames", type=_cli()._positive_int, default=500, metavar="N",
                    help="at most N frames; a longer plan is drawn at N evenly spaced steps "
                         "(default 500)")
    an.add_argument("--dpi", type=_cli()._positive_float, default=80.0,
                    help="pixels per inch of the frames (default 80)")
    an.set_defaults(func=cmd_animate)

    st = sub.add_parser(
        "steps", help="a plan step by step as CSV: robot, t, cell, row, column, event, task",
        description="Write one CSV row per used robot and time step, from t = 0 at the depot "
                    "to its return: robot (1-based, in the solution's route order), t, cell "
                    "(serial number), row and column (0-based), event (start: at the depot at "
                    "t = 0; move; wait; serve: a service step; return: the step back onto the "
                    "depot) and task (the task's serial number on the step that arrives at it "
                    "and on its service steps, else empty). Robots that never leave the depot "
                    "have no rows. The solution is checked first.")
    st.add_argument("instance", help="instance file (TOML)")
    st.add_argument("solution", help="solution file (JSON)")
    st.add_argument("--out", metavar="steps.csv", help="write here (default: stdout)")
    st.set_defaults(func=cmd_steps)


def cmd_draw(args: argparse.Namespace) -> int:
    from mrta.draw import draw

    out = check_out(args.out, (".png", ".svg", ".pdf"))
    if args.solution:
        inst, sol = _read_plan(args)
        draw(inst, sol, out, numbers=args.numbers)
    else:
        draw(read_instance(args.instance), None, out, numbers=args.numbers)
    print(f"wrote {args.out}", file=sys.stderr)
    return 0


def cmd_animate(args: argparse.Namespace) -> int:
    from mrta import animate

    check_out(args.out, animate.FORMATS)
    animate.check_writer(args.out)
    inst, sol = _read_plan(args)
    horizon = animate.timeline(inst, sol).horizon
    if horizon > args.max_frames:
        every = (horizon - 1) / max(1, args.max_frames - 1)
        print(f"note: the plan has {horizon} time steps, more than --max-frames "
              f"{args.max_frames}: drawing {args.max_frames} evenly spaced steps (about every "
              f"{every:.3g}); --max-frames {horizon} draws every step", file=sys.stderr)
    steps = animate.animate(inst, sol, args.out, fps=args.fps, max_frames=args.max_frames,
                            dpi=args.dpi)
    print(f"wrote {args.out}: {len(steps)} frames, t = 0..{horizon - 1}, {args.fps} fps",
          file=sys.stderr)
    return 0


def cmd_steps(args: argparse.Namespace) -> int:
    from mrta import animate

    if args.out:
        check_out(args.out, (".csv",))
    inst, sol = _read_plan(args)
    animate.write_steps(animate.timeline(inst, sol), args.out)
    if args.out:
        print(f"wrote {args.out}", file=sys.stderr)
    return 0
