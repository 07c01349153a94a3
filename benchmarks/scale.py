"""hga beside PyVRP at scale (issue 11): quality, first-plan time, time limits and memory.

    python benchmarks/scale.py [--maps random-32-32-20,warehouse-10-20-10-2-1,Berlin_1_256,
                                      warehouse-20-40-10-2-2] [--sizes 100,200,400]
                               [--instances 2] [--budgets 60] [--methods hga,pyvrp,ortools]
                               [--csv reports/scale/scale.csv] [--skip-memory | --memory-only]

Quality rows: on each map and task count (by default random-32-32-20, warehouse-10-20-10-2-1
and Berlin_1_256 at 100, 200 and 400 tasks with a 60 s budget, warehouse-20-40-10-2-2 at 1000
tasks with 120 s), ``--instances K`` instances (generate seeds 1..K), and on each one every
method once through ``mrta.methods.run(name, inst, seed=1, time_limit=T)`` (compare_peers'
``run``). Per row: status, validated cost, its routing part (fixed + distance: the cost without
the collision penalty), collisions, robots, the time of the first reported plan, the wall time,
its overrun of the budget and the routing as a ratio to pyvrp's on the same instance and budget.

Memory rows: three instances made by ``mrta generate`` in a temporary folder and solved by
``python -m mrta solve`` in a child process, one at a time; the child's peak resident memory
comes from ``os.wait4`` (through a bare launcher: see ``LAUNCHER``) and its wall time includes
starting Python and reading the instance.

It prints each run as it finishes, one table per instance, the median ratios, the memory table
and the targets of issue 11, and writes the rows to ``--csv`` (default reports/scale/scale.csv),
the memory rows to memory.csv, the printed tables to table.txt and the figure
(reports/scale/figure.py) to scale.png, all three beside the CSV. The full run took 35 minutes
(at most about 51: reports/scale/README.md). The maps are read from ../shared/maps.
"""

from __future__ import annotations

import argparse
import contextlib
import csv
import io
import math
import statistics
import subprocess
import sys
import tempfile
import time
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from _common import ROOT, print_table, shared_map
from compare_peers import MAPS, MapSetting, run

import mrta
from mrta.study.generate import generate_instance

# The two maps that compare_peers does not use. Every instance below generates at 100-400
# tasks (Berlin) and 1000 tasks (warehouse-20-40) with robots = max(min_robots, tasks // 10).
SETTINGS = {
    **MAPS,
    "Berlin_1_256": MapSetting(battery=600, allow_wait=True, min_robots=10),
    "warehouse-20-40-10-2-2": MapSetting(battery=600, allow_wait=True, min_robots=20),
}
SIZES = {  # the default grid: map -> task counts
    "random-32-32-20": (100, 200, 400),
    "warehouse-10-20-10-2-1": (100, 200, 400),
    "Berlin_1_256": (100, 200, 400),
    "warehouse-20-40-10-2-2": (1000,),
}
OVERHEAD_S = 5.0  # per run beyond its budget: generating, planning paths, validating
REPORTS = ROOT / "reports" / "scale"
FIGURE = REPORTS / "figure.py"
COLUMNS = ("map", "tasks", "instance_seed", "budget", "method", "status", "cost", "routing",
           "collisions", "robots", "first_plan_s", "wall_s", "overrun_s", "ratio")
MEMORY_COLUMNS = ("case", "tasks", "robots", "method", "time_limit", "status", "cost",
                  "collisions", "generate_s", "generate_peak_mb", "wall_s", "peak_mb",
                  "target")
GB = 1000.0  # MB: peaks are in decimal megabytes (10**6 bytes)


def default_budget(tasks: int) -> float:
    return 120.0 if tasks >= 1000 else 60.0


def instance(map_name: str, tasks: int, seed: int) -> mrta.Instance:
    """compare_peers' instance, with the generate seed as an argument."""
    setting = SETTINGS[map_name]
    return generate_instance(
        map_path=shared_map(f"{map_name}.map"), tasks=tasks, robots=setting.robots(tasks),
        battery=setting.battery, seed=seed, allow_wait=setting.allow_wait,
        name=f"{map_name}-t{tasks}-s{seed}")


@dataclass(frozen=True)
class MemoryCase:
    """One instance made by ``mrta generate`` and solved in a child process."""

    name: str
    generate: tuple[str, ...]  # the arguments of ``mrta generate``
    tasks: int
    robots: int
    time_limit: float
    peak_gb: float  # target: the child's peak resident memory below this
    generate_s: float  # about what generating took once: for the estimate of the total only
    wall_s: float | None = None  # target: the child's wall time below this


def memory_cases() -> list[MemoryCase]:
    w = SETTINGS["warehouse-20-40-10-2-2"]
    return [
        MemoryCase("orz900d-t100", ("--map", str(shared_map("orz900d.map")), "--tasks", "100",
                                    "--robots", "30", "--battery", "8000", "--allow-wait",
                                    "--seed", "1"),
                   tasks=100, robots=30, time_limit=30, peak_gb=1.0, generate_s=2),
        MemoryCase("open-5000x5000-t3", ("--size", "5000x5000", "--tasks", "3", "--robots", "3",
                                         "--battery", "30000", "--allow-wait", "--seed", "1"),
                   tasks=3, robots=3, time_limit=10, peak_gb=2.0, wall_s=30, generate_s=12),
        MemoryCase("warehouse-20-40-10-2-2-t1000",
                   ("--map", str(shared_map("warehouse-20-40-10-2-2.map")), "--tasks", "1000",
                    "--robots", str(w.robots(1000)), "--battery", str(w.battery),
                    "--allow-wait", "--seed", "1"),
                   tasks=1000, robots=w.robots(1000), time_limit=120, peak_gb=3.0, generate_s=2),
    ]


class Report:
    """What is printed, kept for table.txt (rewritten after every table, so a killed run keeps
    the tables so far)."""

    def __init__(self, path: Path) -> None:
        self.path = path
        self.lines: list[str] = []

    def emit(self, text: str = "") -> None:
        print(text, flush=True)
        self.lines.append(text)
        self.path.write_text("\n".join(self.lines) + "\n", encoding="utf-8")

    def table(self, headers: Sequence[str], rows: Sequence[Sequence[object]]) -> None:
        buf = io.StringIO()
        with contextlib.redirect_stdout(buf):
            print_table(headers, rows)
        self.emit(buf.getvalue().rstrip("\n"))
        self.emit()


def write_csv(path: Path, columns: Sequence[str], rows: Sequence[dict[str, Any]]) -> None:
    with open(path, "w", newline="", encoding="utf-8") as fh:
        writer = csv.DictWriter(fh, columns)
        writer.writeheader()
        writer.writerows(rows)


def minutes(seconds: float) -> str:
    return f"{seconds / 60:.0f} min" if seconds >= 90 else f"{seconds:.0f} s"


def quality(grid: list[tuple[str, int, float]], seeds: range, methods: list[str],
            report: Report, csv_path: Path, started: float,
            estimate: float) -> list[dict[str, Any]]:
    """Every (map, tasks, budget) of the grid on every instance seed, every method once."""
    rows: list[dict[str, Any]] = []
    total = len(grid) * len(seeds) * len(methods)
    for map_name, tasks, budget in grid:
        for seed in seeds:
            try:
                inst = instance(map_name, tasks, seed)
            except mrta.InstanceError as err:
                report.emit(f"{map_name}, {tasks} tasks, seed {seed}: not generated: {err}")
                continue
            block = []
            for method in methods:
                try:
                    got = run(method, inst, budget)
                except RuntimeError as err:  # an infeasible plan: recorded, not tabled as one
                    print(err, flush=True)
                    got = dict.fromkeys(("cost", "routing", "collisions", "robots",
                                         "first_plan_s"), None)
                    got |= {"status": "invalid_plan", "wall_s": None}
                row = {"map": map_name, "tasks": tasks, "instance_seed": seed,
                       "budget": budget, "method": method, **got,
                       "overrun_s": None if got["wall_s"] is None else got["wall_s"] - budget}
                block.append(row)
                done = len(rows) + len(block)
                elapsed = time.perf_counter() - started
                print(f"[{done}/{total}] {inst.name} {budget:g} s {method}: {row['status']}, "
                      f"routing {_num(row['routing'])}, collisions {_num(row['collisions'])}, "
                      f"first plan {_num(row['first_plan_s'])} s, wall {_num(row['wall_s'])} s"
                      f" ({minutes(elapsed)} of about {minutes(estimate)})", flush=True)
            base = next((r["routing"] for r in block if r["method"] == "pyvrp"), None)
            for r in block:
                r["ratio"] = None if not base or r["routing"] is None else r["routing"] / base
            report.emit(f"## {inst.name}: {inst.width}x{inst.height}, {inst.n_tasks} tasks, "
                        f"{inst.robots} robots, battery {inst.battery}, allow_wait "
                        f"{str(inst.allow_wait).lower()}, generate seed {seed}, budget "
                        f"{budget:g} s")
            report.table(COLUMNS, [[r[c] for c in COLUMNS] for r in block])
            rows += block
            write_csv(csv_path, COLUMNS, rows)
    return rows


def summary(rows: list[dict[str, Any]], report: Report) -> None:
    """Per (map, tasks, budget) and method: the spread over the instances."""
    headers = ("map", "tasks", "budget", "method", "runs", "median_ratio", "min_ratio",
               "max_ratio", "max_collisions", "max_first_plan_s", "max_overrun_s")
    out = []
    for key in dict.fromkeys((r["map"], r["tasks"], r["budget"], r["method"]) for r in rows):
        group = [r for r in rows if (r["map"], r["tasks"], r["budget"], r["method"]) == key]
        ratios = [r["ratio"] for r in group if r["ratio"] is not None]
        out.append([*key, len(group), statistics.median(ratios) if ratios else None,
                    min(ratios, default=None), max(ratios, default=None),
                    _max(r["collisions"] for r in group),
                    _max(r["first_plan_s"] for r in group),
                    _max(r["overrun_s"] for r in group)])
    report.emit("## Routing over pyvrp's on the same instance and budget, over the instances")
    report.table(headers, out)


def memory(cases: list[MemoryCase], time_limit: float | None, report: Report,
           csv_path: Path) -> list[dict[str, Any]]:
    """Generate and solve each case in a child process; its peak memory from os.wait4."""
    rows: list[dict[str, Any]] = []
    with tempfile.TemporaryDirectory(prefix="mrta-scale-") as tmp:
        for case in cases:
            limit = case.time_limit if time_limit is None else time_limit
            toml, sol = Path(tmp) / f"{case.name}.toml", Path(tmp) / f"{case.name}.hga.json"
            gen = child(["generate", *case.generate, "--name", case.name, "--out", str(toml)],
                        Path(tmp) / f"{case.name}.generate.log")
            row: dict[str, Any] = {
                "case": case.name, "tasks": case.tasks, "robots": case.robots, "method": "hga",
                "time_limit": limit, "generate_s": gen["wall_s"],
                "generate_peak_mb": gen["peak_mb"],
                "target": f"peak < {case.peak_gb:g} GB"
                + ("" if case.wall_s is None else f", wall < {case.wall_s:g} s")}
            if gen["exit"] != 0:
                row |= {"status": f"generate exit {gen['exit']}: {gen['log']}"}
            else:
                got = child(["solve", str(toml), "--method", "hga", "--time-limit", f"{limit:g}",
                             "--quiet", "--out", str(sol)], Path(tmp) / f"{case.name}.solve.log")
                row |= {"wall_s": got["wall_s"], "peak_mb": got["peak_mb"]}
                if got["exit"] != 0 or not sol.exists():
                    row["status"] = f"solve exit {got['exit']}: {got['log']}"
                else:
                    plan = mrta.read_solution(sol)
                    report_ = mrta.validate(mrta.read_instance(toml), plan)
                    row |= {"status": str(plan.status) if report_.feasible else "invalid_plan",
                            "cost": report_.cost, "collisions": report_.collisions}
            rows.append(row)
            print(f"memory {case.name}: {row['status']}, generate {_num(row['generate_s'])} s, "
                  f"solve wall {_num(row.get('wall_s'))} s, peak {_num(row.get('peak_mb'))} MB",
                  flush=True)
            write_csv(csv_path, MEMORY_COLUMNS, rows)
    report.emit("## Memory: one child process each (`mrta generate`, then `python -m mrta "
                "solve`); peak resident MB (10^6 bytes), wall including start-up and reading")
    report.table(MEMORY_COLUMNS, [[r.get(c) for c in MEMORY_COLUMNS] for r in rows])
    return rows


# Linux carries the high-water mark of the address space a process replaces at exec into its
# ru_maxrss: a child forked from this process (hundreds of MB after the quality runs) would report
# at least this process's peak. So a bare interpreter (a few MB) starts each child and reports
# the child's own rusage from os.wait4, and its wall time, to a file.
LAUNCHER = """import os, sys, time
started = time.perf_counter()
pid = os.fork()
if pid == 0:
    os.execv(sys.argv[2], sys.argv[2:])
_, status, usage = os.wait4(pid, 0)
with open(sys.argv[1], "w") as out:
    print(usage.ru_maxrss, os.waitstatus_to_exitcode(status), time.perf_counter() - started,
          file=out)
"""


def child(args: list[str], log: Path) -> dict[str, Any]:
    """Run ``python -m mrta ARGS`` alone; its wall time, peak RSS (MB) and exit status."""
    rusage = log.with_suffix(".rusage")
    with open(log, "w", encoding="utf-8") as out:
        subprocess.run([sys.executable, "-S", "-c", LAUNCHER, str(rusage), sys.executable,
                        "-m", "mrta", *args], stdout=out, stderr=subprocess.STDOUT, check=True)
    maxrss, code, wall = rusage.read_text(encoding="utf-8").split()
    text = log.read_text(encoding="utf-8").strip().splitlines()
    return {"wall_s": float(wall), "peak_mb": int(maxrss) * 1024 / 1e6,  # ru_maxrss: KiB
            "exit": int(code), "log": text[-1] if text else ""}


def targets(rows: list[dict[str, Any]], mem: list[dict[str, Any]], report: Report) -> None:
    """Issue 11's targets against what this run measured ('-' where it measured nothing)."""
    hga = [r for r in rows if r["method"] == "hga"]
    lines = [("every run returns a validated plan (runs without one)",
              sum(r["cost"] is None for r in rows) if rows else None, 0.0)]
    for tasks, limit in ((400, 2.0), (1000, 10.0)):
        lines.append(check(f"hga's first plan within {limit:g} s at {tasks} tasks (slowest)",
                           [r["first_plan_s"] for r in hga if r["tasks"] == tasks], limit))
    for sizes, limit, budget in (((200, 400), 1.00, None), ((1000,), 1.01, 120.0)):
        ratios: dict[tuple, list[float]] = {}  # (map, tasks, budget) -> hga's ratios
        for r in hga:
            if r["tasks"] in sizes and (budget is None or r["budget"] == budget):
                ratios.setdefault((r["map"], r["tasks"], r["budget"]), []).append(r["ratio"])
        # a missing ratio (no plan from hga or from pyvrp) counts as a miss
        medians = [None if None in got else statistics.median(got) for got in ratios.values()]
        where = "-".join(map(str, sizes)) + " tasks" + (f" at {budget:g} s" if budget else "")
        lines.append(check(f"hga's routing <= {limit:.2f} x pyvrp's, {where} (largest median "
                           "per map, size and budget)", medians, limit))
    waits = {m for m, s in SETTINGS.items() if s.allow_wait}
    lines.append(check("zero collisions where waits are allowed (every method's plans)",
                       [r["collisions"] for r in rows
                        if r["map"] in waits and r["collisions"] is not None], 0))
    lines.append(check("wall <= budget x 1.1 + 1 s, every quality run (largest excess, s)",
                       [r["overrun_s"] - 0.1 * r["budget"] - 1 for r in rows
                        if r["overrun_s"] is not None], 0.0))
    for r in mem:
        case = next(c for c in memory_cases() if c.name == r["case"])
        lines.append(check(f"{case.name}: peak < {case.peak_gb:g} GB (MB)", [r.get("peak_mb")],
                           case.peak_gb * GB))
        if case.wall_s is not None:
            lines.append(check(f"{case.name}: solve wall < {case.wall_s:g} s",
                               [r.get("wall_s")], case.wall_s))
    report.emit("## Targets (issue 11)")
    report.table(("target", "measured", "kept"),
                 [(label, got, "-" if got is None else "yes" if got <= limit else "NO")
                  for label, got, limit in lines])


def check(label: str, values: list[Any], limit: float) -> tuple[str, Any, float]:
    """The worst of ``values`` against ``limit``: missing values (no plan, no run) fail."""
    if not values:
        return label, None, limit
    return label, (math.inf if None in values else max(values)), limit


def _max(values: Any) -> Any:
    got = [v for v in values if v is not None]
    return max(got) if got else None


def _num(v: object) -> str:
    return "-" if v is None else f"{v:.4g}" if isinstance(v, float) else str(v)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--maps", default=",".join(SIZES), help=f"among {', '.join(SETTINGS)}")
    ap.add_argument("--sizes", help="task counts for every map (default: 100,200,400; 1000 on "
                    "warehouse-20-40-10-2-2)")
    ap.add_argument("--instances", type=int, default=2, metavar="K",
                    help="instances per size, generate seeds 1..K (default 2)")
    ap.add_argument("--budgets", help="seconds, comma-separated, for every size (default: 60, "
                    "and 120 from 1000 tasks)")
    ap.add_argument("--methods", default="hga,pyvrp", help="methods (default hga,pyvrp)")
    ap.add_argument("--csv", type=Path, default=REPORTS / "scale.csv",
                    help="the quality rows; memory.csv, table.txt and scale.png are written "
                    "beside it (default reports/scale/scale.csv)")
    part = ap.add_mutually_exclusive_group()
    part.add_argument("--skip-memory", action="store_true", help="no memory rows")
    part.add_argument("--memory-only", action="store_true", help="only the memory rows")
    ap.add_argument("--memory-time-limit", type=float, metavar="S",
                    help="one time limit for every memory case (default theirs: 30, 10, 120)")
    args = ap.parse_args()
    maps = args.maps.split(",")
    unknown = [m for m in maps if m not in SETTINGS]
    if unknown:
        ap.error(f"unknown map {unknown[0]}: choose among {', '.join(SETTINGS)}")
    methods = args.methods.split(",")
    sizes = {m: [int(n) for n in args.sizes.split(",")] if args.sizes else SIZES.get(m, (100,))
             for m in maps}
    grid = [(m, n, b) for m in maps for n in sizes[m]
            for b in ([float(x) for x in args.budgets.split(",")] if args.budgets
                      else [default_budget(n)])]
    if args.memory_only:
        grid = []
    cases = [] if args.skip_memory else memory_cases()
    seeds = range(1, args.instances + 1)
    out = args.csv.parent
    out.mkdir(parents=True, exist_ok=True)
    report = Report(out / "table.txt")

    runs = len(grid) * len(seeds) * len(methods)
    estimate = (sum(b for *_, b in grid) * len(seeds) * len(methods) + OVERHEAD_S * runs
                + sum((args.memory_time_limit or c.time_limit) + c.generate_s + OVERHEAD_S
                      for c in cases))
    print(f"{runs} runs ({len(grid)} map x size x budget, {len(seeds)} instances, "
          f"{len(methods)} methods) and {len(cases)} memory cases: about {minutes(estimate)} "
          f"(the budgets plus about {OVERHEAD_S:g} s a run)", flush=True)
    started = time.perf_counter()
    rows = quality(grid, seeds, methods, report, args.csv, started, estimate) if grid else []
    if rows:
        summary(rows, report)
    mem = memory(cases, args.memory_time_limit, report, out / "memory.csv") if cases else []
    targets(rows, mem, report)
    report.emit(f"took {minutes(time.perf_counter() - started)}")
    if rows:
        png = out / "scale.png"
        subprocess.run([sys.executable, str(FIGURE), str(args.csv), "--out", str(png)],
                       check=True)
        print(f"wrote {args.csv}, {png}")
    if mem:
        print(f"wrote {out / 'memory.csv'}")
    print(f"wrote {report.path}")


if __name__ == "__main__":
    main()
