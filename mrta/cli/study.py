"""Commands over many runs: compare, and the figures drawn from result tables (plot)."""

from __future__ import annotations

import argparse
import sys
from typing import Any

from mrta import methods
from mrta.cli.args import (
    EXIT_INTERRUPTED,
    EXIT_OK,
    Commands,
    add_method_options,
    check_out,
    given_options,
    positive_int,
    show_progress,
)
from mrta.errors import MrtaError, interrupted
from mrta.study import bench, harness, plots, results, stats

REFERENCE_HELP = ("a CSV of known optima or proven bounds, with columns 'instance' and "
                  "'optimum' or 'bound' (instances/optima.csv is one; so is a bench's bks.csv); "
                  "gaps use the best of it and the bounds in the table. Instances are matched "
                  "by name")
BEST_KNOWN_HELP = ("a CSV of best known costs, with columns 'instance' and 'best_known' or "
                   "'optimum' (a bench's bks.csv, instances/optima.csv); the best cost of an "
                   "instance is then the lower of it and the best in the table. Instances are "
                   "matched by name")


def add_reference_option(p: argparse.ArgumentParser, help: str = REFERENCE_HELP) -> None:
    p.add_argument("--reference", metavar="FILE.csv", help=help)


def read_reference(args: argparse.Namespace) -> dict[str, float] | None:
    return results.read_reference(args.reference) if args.reference else None


def read_best_known(args: argparse.Namespace) -> dict[str, float] | None:
    return results.read_best_known(args.reference) if args.reference else None


def _plot_parsers(sub: Commands) -> None:
    """'plot' and its figures: convergence (from 'mrta runs'), gaps and scaling (from 'mrta
    compare')."""
    p = sub.add_parser("plot", help="figures from result tables",
                       description="Draw a figure from a CSV written by mrta runs or compare.")
    kinds = p.add_subparsers(dest="figure", required=True, metavar="FIGURE")

    def figure(name: str, made_by: str, func: Any, help: str, description: str,
               reference_help: str = REFERENCE_HELP) -> None:
        f = kinds.add_parser(name, help=help, description=description)
        f.add_argument("csv", help=f"CSV written by mrta {made_by}")
        f.add_argument("--out", required=True, metavar="FILE.png", help="PNG, SVG or PDF file")
        add_reference_option(f, reference_help)
        f.set_defaults(func=func)

    figure("convergence", "runs", cmd_plot_convergence,
           help="best cost per generation (the paper's Figure 2)",
           description="Best cost per generation of every run in a CSV from 'mrta runs' (thin "
                       "lines) and their median, the best run in bold with its population mean "
                       "dashed, and the optimum (or best proven bound) as a dotted line where "
                       "it is known: from --reference or a bound in the table.")
    figure("gaps", "compare", cmd_plot_gaps, help="gap (%%) per instance and method",
           description="Optimality gap in percent of each method on each instance of a compare "
                       "table: a bar and a marker at the mean over seeds (so a zero gap shows), "
                       "min to max as a whisker, the value written above; 'no bound' where no "
                       "proven bound is known. Gaps are recomputed from the table's bounds and "
                       "--reference.")
    figure("scaling", "compare", cmd_plot_scaling,
           help="run time and gap (%%) against instance size",
           description="Run time (s, log scale) and gap (%) of each method against the number "
                       "of tasks, from a compare table: the median over every run of every "
                       "instance of a size, min to max as a band; methods are set slightly "
                       "apart on the task axis so that equal values stay visible.")
    taus = ", ".join(f"{t:g}" for t in stats.PROFILE_TAUS)
    figure("profile", "compare", cmd_plot_profile,
           help="performance profile (Dolan and Moré 2002)",
           description="Performance profile of a compare table (Dolan and Moré 2002): for each "
                       "method, rho(tau) = the share of instances on which its cost is at most "
                       "tau times the best cost on that instance, drawn as steps on a log2 tau "
                       "axis from 1 to the largest finite ratio x 1.05. A stochastic method's "
                       "cost on an instance is its median over seeds (a seed without a plan "
                       "counting as infinitely dear); an instance a method did not solve is "
                       "never within any tau. The best cost is the best method's, or with "
                       "--reference the best known cost where lower (the title then says "
                       "'against best known'). Also prints rho at tau = "
                       f"{taus} per method to stdout, for a paper's table.",
           reference_help=BEST_KNOWN_HELP)
    figure("integral", "compare", cmd_plot_integral,
           help="primal gap against time (Berthold 2013)",
           description="Berthold's (2013) primal gap p(t) of each method against time, from "
                       "the progress column of a compare table: p is 0 at the best known cost, "
                       "1 before a first plan, else |best - incumbent| / max(|best|, "
                       "|incumbent|). Drawn: per method, the median over all its runs (every "
                       "instance and seed) at each moment, with the band between the quartiles; "
                       "the legend gives each method's mean primal integral (s). The best known "
                       "cost is the table's lowest per instance, or --reference's where lower.",
           reference_help=BEST_KNOWN_HELP)


def read_table(path: str, needed: list[str]) -> Any:

    return plots.read_table(path, needed)


def cmd_plot_convergence(args: argparse.Namespace) -> int:

    check_out(args.out, (".png", ".svg", ".pdf"))
    reference = read_reference(args)
    table = read_table(args.csv, ["instance", "method", "seed", "objective", "history"])
    if not table["objective"].notna().any():
        raise MrtaError(f"{args.csv}: no run has a cost to draw")
    plots.convergence(table, args.out, reference)
    print(f"wrote {args.out}", file=sys.stderr)
    return EXIT_OK


DEFAULT_SEEDS = "1-30"


def _compare_parser(sub: Commands) -> None:
    p = sub.add_parser(
        "compare", help="run methods on instances, write result and summary tables",
        description="Run every (instance, method, seed) once with the same time limit, check "
                    "each solution with the validator, append its row to the CSV at once and "
                    "its solution to the folder beside it (OUT.solutions/). Rerunning the same "
                    "command runs only what is missing. At the end the gap column is filled "
                    "against the best proven bound per instance (from any row, or from "
                    "--reference), bks_gap and primal_integral (Berthold 2013, seconds) "
                    "against the best known cost (the table's lowest, or --reference's "
                    "best_known or optimum where lower), a summary per (instance, method) is "
                    "written to OUT.summary.csv and each two methods are compared in "
                    "OUT.pairs.csv: two seeded methods on the same (instance, seed), a "
                    "deterministic method's one run against the other's median over seeds; "
                    "lower cost won, tied, lost; the Wilcoxon signed-rank test with Holm's "
                    "correction over all pairs; the median relative difference with a 95 % "
                    "bootstrap interval. Both are printed. Gaps are fractions in the CSVs "
                    "((cost - bound) / cost: 0.05 is 5 %) and percent in the printed tables, "
                    "whose headers say '%'. Deterministic methods "
                    f"({', '.join(m.name for m in methods.METHODS.values() if m.deterministic)}"
                    ") run once per instance. Two sweeps cannot write one table at once.",
        epilog="Example: mrta compare instances/small/*.toml --methods milp,ga,hga --seeds 1-5 "
               "--out results.csv.  On a Dask cluster: start 'dask scheduler' and "
               "'dask worker tcp://HOST:8786' (with mrta installed), then add --scheduler "
               "tcp://HOST:8786.")
    p.add_argument("instances", nargs="*", help="instance files (TOML), or none with --suite")
    suites = bench.describe_suites().replace("%", "%%")
    p.add_argument("--suite", metavar="NAME",
                   help="run the instances of this suite of the benchmark set instead of "
                        "instance files; --seeds and --time-limit default to the suite's and "
                        "--reference to the bench's bks.csv (an explicit flag wins). Suites: "
                        + suites)
    p.add_argument("--bench", metavar="DIR",
                   help="the benchmark folder for --suite (default: instances/bench here, "
                        "else that of the clone mrta runs from)")
    p.add_argument("--methods", default=",".join(methods.DEFAULT_COMPARE),
                   help=f"comma list of {', '.join(sorted(methods.METHODS))} (default "
                        f"{','.join(methods.DEFAULT_COMPARE)}; 'mrta methods' lists them)")
    p.add_argument("--seeds", default=None,
                   help="seeds (integers >= 0), as 1-30, 1,2,5 or both (1-3,7); each runs once "
                        f"(default {DEFAULT_SEEDS}, or the suite's)")
    add_method_options(p, per_method=True)
    p.add_argument("--jobs", type=positive_int, default=None, metavar="N",
                   help="runs at once on a local process pool (default 1, with --suite every "
                        "core; never more than the runs to do or the cores)")
    p.add_argument("--scheduler", metavar="tcp://HOST:PORT",
                   help="send the runs to this Dask scheduler instead (needs mrta[dist])")
    p.add_argument("--out", required=True, metavar="results.csv", help="the result table")
    add_reference_option(p, REFERENCE_HELP + "; its 'best_known' (or 'optimum') column gives the "
                         "best known costs of bks_gap and primal_integral (a table of best known "
                         "costs alone is a reference too; default with --suite: the bench's "
                         "bks.csv)")
    p.add_argument("--quiet", action="store_true",
                   help="no progress bar (there is none when stderr is not a terminal)")
    p.set_defaults(func=cmd_compare)


def cmd_compare(args: argparse.Namespace) -> int:
    import pandas as pd

    names = [m.strip() for m in args.methods.split(",") if m.strip()]
    if not names:
        raise MrtaError("--methods: name at least one method")
    params = given_options(args, names)
    for name in names:
        methods.get(name).available()
    if args.jobs is not None and args.jobs > 1 and args.scheduler:
        raise MrtaError("--jobs and --scheduler: choose one")
    jobs = args.jobs or (harness.usable_cores() if args.suite and not args.scheduler else 1)
    instances, seeds_text, time_limit, reference = _sweep_inputs(args)
    seeds = harness.parse_seeds(seeds_text)
    out = check_out(args.out, (".csv",))
    bounds, best_known = results.read_references(reference) if reference else (None, None)
    try:
        summary = harness.compare(instances, names, seeds, out, time_limit=time_limit,
                                  jobs=jobs, scheduler=args.scheduler, params=params,
                                  progress=show_progress(args), reference=bounds,
                                  best_known=best_known)
    except (KeyboardInterrupt, SystemError) as exc:  # Ctrl-C, maybe inside numba
        if not interrupted(exc):
            raise
        print(f"mrta compare: interrupted; finished runs are in {out}; rerun the same command "
              "to go on", file=sys.stderr)
        return EXIT_INTERRUPTED
    # names are text, whatever they look like: 'NA' or '1e3' is a name, not a missing value
    text = {"instance": str, "method": str}
    print_summary(pd.read_csv(summary, dtype=text, keep_default_na=False, na_values=[""]))
    pairs = results.pairs_path(out)
    print_pairs(pd.read_csv(pairs, keep_default_na=False, na_values=[""]))
    if pd.read_csv(out)["gap"].isna().all():
        print("note: no instance has a proven bound, so every gap is empty; add "
              f"{methods.provers()} to --methods, or give --reference FILE (e.g. "
              "instances/optima.csv)", file=sys.stderr)
    print(f"wrote {out}, {summary} and {pairs}", file=sys.stderr)
    return EXIT_OK


def _sweep_inputs(args: argparse.Namespace) -> tuple[list[str], str, float | None, str | None]:
    """The instance files, seeds, time limit and reference file of a compare: as given, or
    from ``--suite`` (an explicit flag wins over the suite's value)."""
    if args.suite is None:
        if args.bench is not None:
            raise MrtaError("--bench DIR: give it with --suite NAME")
        if not args.instances:
            raise MrtaError("give instance files (TOML) or --suite NAME")
        return (list(args.instances), args.seeds or DEFAULT_SEEDS, args.time_limit,
                args.reference)
    if args.instances:
        raise MrtaError(f"--suite {args.suite} and instance files ({args.instances[0]}, ...): "
                        "give one or the other")
    folder = bench.find_bench(args.bench)
    files = bench.suite_instances(args.suite, folder)
    if not files:
        raise MrtaError(f"--suite {args.suite}: no instance of {folder} is in it")
    suite = bench.SUITES[args.suite]
    reference = args.reference
    if reference is None:
        bks = bench.bks_path(folder)
        if bks.is_file():
            reference = str(bks)
        else:
            print(f"note: no {bks}: gaps only against the bounds in the table",
                  file=sys.stderr)
    time_limit = args.time_limit if args.time_limit is not None else suite.time_limit
    return [str(f) for f in files], args.seeds or suite.seeds, time_limit, reference


SUMMARY_PRINTED = {"instance": "instance", "method": "method", "runs": "runs",
                   "solved": "solved", "optimal_hit_rate": "optimal %", "mean_cost": "mean cost",
                   "min_cost": "min cost", "max_cost": "max cost", "mean_gap": "mean gap %",
                   "max_gap": "max gap %", "mean_bks_gap": "bks gap %",
                   "mean_runtime_s": "mean s", "mean_primal_integral": "primal int s"}


def print_summary(table: Any) -> None:
    """The summary table as text: rates and gaps in percent (the CSV holds fractions)."""
    import pandas as pd

    t = table[list(SUMMARY_PRINTED)].copy()
    for c in ("optimal_hit_rate", "mean_gap", "max_gap", "mean_bks_gap"):
        t[c] = pd.to_numeric(t[c], errors="coerce") * 100

    def fmt(x: Any) -> str:
        return "-" if pd.isna(x) else f"{x:.4g}"

    with pd.option_context("display.max_columns", None, "display.width", 200):
        print(t.rename(columns=SUMMARY_PRINTED).to_string(
            index=False, na_rep="-", formatters={v: fmt for k, v in SUMMARY_PRINTED.items()
                                     if k not in ("instance", "method", "runs", "solved")}))


def print_pairs(pairs: Any) -> None:
    """Each two methods, paired (:mod:`mrta.study.stats`), in words."""
    lines = stats.describe_pairs(pairs)
    if lines:
        print("\nmethods paired on (instance, seed), a deterministic method's run against the "
              "other's median over seeds; pairs with the lower cost;\n  effect: median of "
              "(a - b) / min(a, b), 95 % bootstrap CI; Wilcoxon signed-rank test on the cost "
              "differences, Holm-adjusted over all pairs of methods")
        for line in lines:
            print("  " + line)



def _compare_table(path: str, reference: dict[str, float] | None) -> Any:
    import pandas as pd


    t = read_table(path, ["instance", "method", "status", "objective", "bound", "gap",
                          "runtime_s", "tasks"])
    for c in ("objective", "bound", "gap", "runtime_s", "tasks"):
        t[c] = pd.to_numeric(t[c], errors="coerce")
    return results.with_gaps(t, reference)


def cmd_plot_gaps(args: argparse.Namespace) -> int:

    check_out(args.out, (".png", ".svg", ".pdf"))
    t = _compare_table(args.csv, read_reference(args))
    for note in plots.gaps(t, args.out):
        print(f"note: {note}", file=sys.stderr)
    print(f"wrote {args.out}", file=sys.stderr)
    return EXIT_OK


def cmd_plot_scaling(args: argparse.Namespace) -> int:

    check_out(args.out, (".png", ".svg", ".pdf"))
    t = _compare_table(args.csv, read_reference(args))
    if not t["tasks"].notna().any():
        raise MrtaError(f"{args.csv}: no row gives its instance's number of tasks")
    plots.scaling(t, args.out)
    print(f"wrote {args.out}", file=sys.stderr)
    return EXIT_OK


def cmd_plot_profile(args: argparse.Namespace) -> int:
    """Draw the performance profile and print its values at :data:`stats.PROFILE_TAUS`."""
    check_out(args.out, (".png", ".svg", ".pdf"))
    best_known = read_best_known(args)
    t = plots.read_table(args.csv, ["instance", "method", "status", "objective"],
                         "mrta compare")
    prof = stats.performance_profile(t, best_known)
    if not prof.instances:
        raise MrtaError(f"{args.csv}: no run to draw")
    plots.profile(prof, args.out)
    print_profile(prof)
    print(f"wrote {args.out}", file=sys.stderr)
    return EXIT_OK


def print_profile(prof: stats.Profile) -> None:
    """rho(tau) in percent per method at :data:`stats.PROFILE_TAUS`, one line a method."""
    against = "best known" if prof.against_best_known else "best in table"
    taus = stats.PROFILE_TAUS
    width = max(len("method"), *(len(m) for m in prof.methods))
    print(f"{'method':<{width}}  " + "  ".join(f"{f'tau={t:g}':>9}" for t in taus)
          + f"   (% of {len(prof.instances)} instances within tau x {against})")
    for m in prof.methods:
        print(f"{m:<{width}}  " + "  ".join(f"{100 * prof.rho(m, t):>9.1f}" for t in taus))


def cmd_plot_integral(args: argparse.Namespace) -> int:
    check_out(args.out, (".png", ".svg", ".pdf"))
    best_known = read_best_known(args)
    t = plots.read_table(args.csv, ["instance", "method", "status", "objective"],
                         "mrta compare")
    if "progress" not in t.columns:
        raise MrtaError(f"{args.csv}: no progress column (a table from an mrta before it "
                        "kept progress); rerun the sweep into a new --out")
    if not t["progress"].map(lambda v: isinstance(v, str) and bool(v)).any():
        raise MrtaError(f"{args.csv}: no run has progress to draw (no run found a plan)")
    try:
        plots.integral(t, args.out, best_known)
    except ValueError as exc:  # a progress cell mrta could not have written
        raise MrtaError(f"{args.csv}: a progress cell mrta could not have written ({exc})") \
            from None
    print(f"wrote {args.out}", file=sys.stderr)
    return EXIT_OK


def add_parsers(sub: Commands) -> None:
    """Plot (convergence, gaps, scaling, profile, integral) and compare."""
    _plot_parsers(sub)
    _compare_parser(sub)
