"""Improve mrta-bench's best known plans and proven bounds (instances/bench/bks.csv).

    python benchmarks/improve_bks.py                       # every instance, the default budgets
    python benchmarks/improve_bks.py --tasks 10-40 --scale 4 --jobs 2   # longer runs, small ones
    python benchmarks/improve_bks.py --only random-32-32-20-100t-nowait-penalty --methods hga
    python benchmarks/improve_bks.py --merge reports/bench/*.csv   # fold in tables run elsewhere

Runs every method of its size's row of BUDGETS (or ``--methods``) on every chosen instance of
instances/bench/ through ``mrta compare`` (each plan checked by the validator), then merges the
results into bks.csv: an entry's best known cost is replaced only by a cheaper checked plan
(written to instances/bench/plans/INSTANCE.json) and its bound only by a higher proven one. A
bound above a checked plan's cost, or an entry whose instance file changed since (its content
hash), stops the script with the reason: both mean something is wrong, not a better result.
An entry is ``optimal`` where its bound meets its cost (within mrta.solution.tol).

``--merge TABLE ...`` runs nothing and folds in result tables of ``mrta compare`` made elsewhere
(e.g. ``reports/bench/``, or a suite run with a method of your own); rows of an instance whose
content hash is not the bench's are ignored.

The sweeps' own tables are kept in ``--work`` (default /tmp/mrta-bks), so a rerun of the same
command runs only what is missing. Prints one line per changed entry and the proven share.
"""

from __future__ import annotations

import argparse
import csv
import io
import shutil
import sys
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from _common import ROOT

from mrta.errors import MrtaError
from mrta.instance import read_instance
from mrta.solution import SOLVED, read_solution, tol
from mrta.study import bench, harness
from mrta.study.results import number, short_number
from mrta.validate import validate

BENCH = ROOT / "instances" / "bench"


@dataclass(frozen=True)
class Budget:
    low: int  # tasks, inclusive
    high: int
    time_limit: float
    methods: tuple[str, ...]
    bound_only: bool  # exact only proves a bound (its plan search is hopeless at this size)


# Per size: the methods and their time limit (seconds, seed 1). Exact gives a plan and a bound up
# to 100 tasks, only a bound beyond; the heuristics give the plans. At 41-100 tasks exact runs
# once more proving only a bound: its plan search (a collision-free one above all) takes time
# from the column generation, and the bound-only run's bound is often the higher.
BUDGETS = (
    Budget(1, 40, 30.0, ("exact", "hga"), False),
    Budget(41, 100, 30.0, ("exact", "hga", "pyvrp"), False),
    Budget(41, 100, 30.0, ("exact",), True),
    Budget(101, 400, 30.0, ("exact", "hga", "pyvrp"), True),
    Budget(401, 10**6, 60.0, ("exact", "hga", "pyvrp"), True),
)


def parse_range(text: str) -> tuple[int, int]:
    lo, _, hi = text.partition("-")
    return int(lo), int(hi or lo)


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--tasks", default="1-1000000", metavar="LO-HI",
                    help="only instances with this many tasks (default all)")
    ap.add_argument("--only", nargs="*", metavar="NAME", help="only these instances")
    ap.add_argument("--methods", help="comma list instead of each size's methods")
    ap.add_argument("--scale", type=float, default=1.0,
                    help="multiply every time limit (default 1: the budgets of BUDGETS)")
    ap.add_argument("--seeds", default="1", help="seeds of the seeded methods (default 1)")
    ap.add_argument("--jobs", type=int, default=1, help="runs at once (default 1)")
    ap.add_argument("--work", default="/tmp/mrta-bks", help="folder of the sweeps' tables")
    ap.add_argument("--merge", nargs="+", metavar="TABLE",
                    help="run nothing: merge these results tables of mrta compare")
    args = ap.parse_args()
    try:
        return improve(args)
    except MrtaError as exc:
        print(f"improve_bks: {exc}", file=sys.stderr)
        return 2


def improve(args: argparse.Namespace) -> int:
    lo, hi = parse_range(args.tasks)
    index = bench.read_index(BENCH)
    chosen = [r for r in index if lo <= int(r["tasks"]) <= hi
              and (not args.only or r["instance"] in args.only)]
    unknown = set(args.only or ()) - {r["instance"] for r in index}
    if unknown:
        raise MrtaError(f"--only: not in the bench: {', '.join(sorted(unknown))}")
    if args.merge:
        return report(merge(BENCH, index, [Path(t) for t in args.merge]))
    work = Path(args.work)
    work.mkdir(parents=True, exist_ok=True)
    seeds = harness.parse_seeds(args.seeds)
    tables = []
    for b in BUDGETS:
        group = [r for r in chosen if b.low <= int(r["tasks"]) <= b.high]
        if not group:
            continue
        names = args.methods.split(",") if args.methods else list(b.methods)
        limit = b.time_limit * args.scale
        out = work / f"bks-{b.low}-{b.high}-{limit:g}s{'-bound' if b.bound_only else ''}.csv"
        print(f"{len(group)} instances of {b.low}-{min(b.high, 1000)} tasks: "
              f"{', '.join(names)} at {limit:g} s -> {out}", file=sys.stderr)
        harness.compare([BENCH / r["file"] for r in group], names, seeds, out,
                        time_limit=limit, jobs=args.jobs,
                        params={"exact": {"bound_only": True}} if b.bound_only else None)
        tables.append(out)
    return report(merge(BENCH, index, tables))


def report(changed: list[str]) -> int:
    for line in changed:
        print(line)
    entries = bench.read_bks(BENCH)
    small = [e for e in entries.values() if int(e["tasks"]) <= 40]
    proven = sum(e["optimal"] == "true" for e in small)
    print(f"{len(changed)} entries changed; {len(entries)} entries, "
          f"{sum(e['optimal'] == 'true' for e in entries.values())} optimal "
          f"({proven} of {len(small)} up to 40 tasks)")
    return 0


def merge(folder: Path, index: list[dict[str, str]], tables: list[Path]) -> list[str]:
    """Fold the rows of ``tables`` into ``folder``'s bks.csv; returns a line per change."""
    by_name = {r["instance"]: r for r in index}
    entries = bench.read_bks(folder)
    for name, e in entries.items():
        if name in by_name and e["instance_hash"] != by_name[name]["instance_hash"]:
            raise MrtaError(f"bks.csv: {name} was found on another version of its instance "
                            f"(hash {e['instance_hash']}, the file's is "
                            f"{by_name[name]['instance_hash']}); remove its entry and plan")
    changes: list[str] = []
    for table in tables:
        for row in harness.ResultLog(table).rows():
            name = row["instance"]
            if name not in by_name or row["instance_hash"] != by_name[name]["instance_hash"]:
                continue
            e = entries.setdefault(name, _empty(by_name[name]))
            _take_plan(folder, e, row, table, folder / by_name[name]["file"], changes)
            _take_bound(e, row, changes)
    for name, e in entries.items():
        cost, bound = number(e["best_known"]), number(e["bound"])
        if cost is not None and bound is not None and bound > cost + tol(cost):
            raise MrtaError(f"{name}: bound {bound} above the checked plan's cost {cost}: a "
                            "bound is wrong; nothing written")
        e["optimal"] = str(cost is not None and bound is not None
                           and bound >= cost - tol(cost)).lower()
    order = [r["instance"] for r in index]
    write_bks(folder, [entries[n] for n in order if n in entries])
    return changes


def _empty(ix: dict[str, str]) -> dict[str, str]:
    e = {c: "" for c in bench.BKS_COLUMNS}
    e.update(instance=ix["instance"], tasks=ix["tasks"], collision_mode=ix["collision_mode"],
             instance_hash=ix["instance_hash"])
    return e


def _take_plan(folder: Path, e: dict[str, str], row: dict[str, str], table: Path,
               instance_file: Path, changes: list[str]) -> None:
    cost, old = number(row["objective"]), number(e["best_known"])
    if row["status"] not in SOLVED or cost is None or not row["solution_file"]:
        return
    if old is not None and cost >= old - tol(old):
        return
    source = table.parent / row["solution_file"]
    inst = read_instance(instance_file)
    sol = read_solution(source)
    report = validate(inst, sol)
    if not report.feasible or abs(report.cost - cost) > tol(cost):
        raise MrtaError(f"{source}: the plan does not check ({report.violations[:2]}, cost "
                        f"{report.cost} against the table's {cost})")
    plan = folder / bench.PLANS / f"{row['instance']}.json"
    plan.parent.mkdir(exist_ok=True)
    shutil.copyfile(source, plan)
    e.update(best_known=_cell(cost), best_method=row["method"],
             best_time_limit=row["time_limit"], best_seed=row["seed"],
             plan=f"{bench.PLANS}/{plan.name}")
    changes.append(f"{row['instance']}: best known {old} -> {_cell(cost)} ({row['method']}, "
                   f"{_limit(row)}, seed {row['seed'] or '-'})")


def _take_bound(e: dict[str, str], row: dict[str, str], changes: list[str]) -> None:
    values = [number(row["bound"])]
    if row["status"] == "optimal":
        values.append(number(row["objective"]))
    found = max((v for v in values if v is not None), default=None)
    old = number(e["bound"])
    if found is None or (old is not None and found <= old + tol(old)):
        return
    e.update(bound=_cell(found), bound_method=row["method"],
             bound_time_limit=row["time_limit"])
    changes.append(f"{row['instance']}: bound {old} -> {_cell(found)} ({row['method']}, "
                   f"{_limit(row)})")


def _cell(x: float) -> str:
    """A cost or bound as bks.csv writes it: rounded to 6 decimals, no trailing '.0'."""
    return short_number(round(float(x), 6))


def _limit(row: dict[str, str]) -> str:
    return f"{row['time_limit']} s" if row["time_limit"] else "no time limit"


def write_bks(folder: Path, entries: list[dict[str, Any]]) -> None:
    from mrta.files import write_text_atomic

    buf = io.StringIO()
    w = csv.DictWriter(buf, fieldnames=bench.BKS_COLUMNS, lineterminator="\n")
    w.writeheader()
    w.writerows(entries)
    write_text_atomic(bench.bks_path(folder), buf.getvalue())


if __name__ == "__main__":
    raise SystemExit(main())
