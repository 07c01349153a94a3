"""Collision-free plans at scale (issue 21): every method under ``collisions.mode = "forbid"`` on
the instances of reports/scale/, beside exact's proven bound.

    python benchmarks/forbid.py [--cases warehouse-10-20-10-2-1:200,warehouse-10-20-10-2-1:400,
                                         warehouse-20-40-10-2-2:1000]
                                [--methods hga,pyvrp,ortools] [--budget 60] [--big-budget 120]
                                [--seed 1] [--no-bound] [--no-relaxation]
                                [--out reports/forbid]
    python benchmarks/forbid.py --proofs [--seeds 1] [--proof-limit 120]

Each case is a map and a task count; its instance is benchmarks/scale.py's (the same generate
seed, robots and battery; waits allowed on the warehouse maps) with ``mode = "forbid"``. Each
method runs once through ``mrta.methods.run(name, inst, seed=1, time_limit=T)`` (T =
``--budget``, ``--big-budget`` at 1000 tasks and more). Per row: status, validated cost,
collisions (0 wherever there is a plan, or the script stops: a plan with a collision is
infeasible in this mode), robots, the seconds to the first collision-free plan reported, the
wall time, the gap to exact's lower bound, and ``over_relaxation``: cost / relaxation - 1,
where the relaxation is the routing cost (fixed + distance, the collisions' penalty taken off)
of the pyvrp method's plan in penalty mode at the same budget (its own row, ``pyvrp-relaxation``;
``--no-relaxation`` leaves it out): issue 21's yardstick, "the best collision-free-relaxation
routing that PyVRP finds at the same budget". ``routing`` and ``routing_robots`` are the
routing the plan was made from, before the loosening (:mod:`mrta.paths.loosen`) moved tasks
off the robots its paths left in a collision (fixed + distance along shortest legs; the
method's ``stats["routing_cost"]`` and ``stats["routing_robots"]``): cost over routing is what
the paths and the loosening cost, routing over the relaxation what the departure slack cost.
The bound is ``exact`` with ``bound_only`` (branch-and-price on the collision-free routing
relaxation, which bounds every plan in both modes) at the same budget; ``--no-bound`` leaves
it out.

It prints one table per case and writes the rows to ``--out``/forbid.csv and the printed tables
to table.txt beside it. The maps are read from ../shared/maps.

``--proofs``: issue 21's exact targets instead, exact (not bound-only) under forbid on
benchmarks/exact_decomposition.py's instances (robots = tasks, generate seeds ``--seeds``):
room-32-32-4 with 8 and 24 tasks (battery 120, no waits), warehouse-10-20-10-2-1 with 30 and
40 tasks (battery 300, waits), at ``--proof-limit`` seconds; rows to ``--out``/proofs.csv.
"""

from __future__ import annotations

import argparse
import contextlib
import csv
import io
import sys
import time
from pathlib import Path
from typing import Any

from _common import ROOT, print_table, shared_map
from scale import instance

import mrta
from mrta.progress import Progress
from mrta.study.generate import generate_instance

PROOFS = [("room-32-32-4", 8, 120, False), ("room-32-32-4", 24, 120, False),
          ("warehouse-10-20-10-2-1", 30, 300, True), ("warehouse-10-20-10-2-1", 40, 300, True)]

CASES = "warehouse-10-20-10-2-1:200,warehouse-10-20-10-2-1:400,warehouse-20-40-10-2-2:1000"
COLUMNS = ["map", "tasks", "instance_seed", "budget", "method", "status", "cost", "collisions",
           "robots", "first_free_s", "wall_s", "bound", "gap", "relaxation", "over_relaxation",
           "routing", "routing_robots"]
RELAXATION = "pyvrp-relaxation"  # the row of the pyvrp method's routing in penalty mode


def table_row(name: str, tasks: int, seed: int, budget: float, method: str,
              got: dict[str, Any]) -> dict[str, Any]:
    """One row of forbid.csv: the case, the method, and the run's figures in ``got``
    (None for a column it lacks)."""
    case = {"map": name, "tasks": tasks, "instance_seed": seed, "budget": budget,
            "method": method}
    return {k: case[k] if k in case else got.get(k) for k in COLUMNS}


def run(method: str, inst: mrta.Instance, budget: float, **options: Any) -> dict[str, Any]:
    """One run, timed, with the time of its first collision-free plan."""
    first: list[float] = []
    started = time.perf_counter()

    def heard(event: Progress) -> None:
        if not first and event.plan is not None and event.best is not None and not (
                event.collisions or 0):
            first.append(time.perf_counter() - started)

    sol = mrta.methods.run(method, inst, seed=1, time_limit=budget, on_progress=heard,
                           **options)
    wall = time.perf_counter() - started
    report = mrta.validate(inst, sol) if sol.status.has_solution else None
    if report is not None and not report.feasible:
        raise RuntimeError(f"{method} returned an infeasible plan: {report.violations[0]}")
    return {"status": str(sol.status), "cost": report.cost if report else None,
            "collisions": report.collisions if report else None,
            "robots": report.robots_used if report else None,
            "first_free_s": first[0] if first else None, "wall_s": wall, "bound": sol.bound,
            "message": sol.stats.get("message"), "routing": sol.stats.get("routing_cost"),
            "routing_robots": sol.stats.get("routing_robots")}


def proofs(seeds: list[int], limit: float, out: Path) -> None:
    """exact under forbid on the instances of issue 21's proof targets."""
    rows = []
    for name, tasks, battery, waits in PROOFS:
        for seed in seeds:
            inst = generate_instance(map_path=shared_map(f"{name}.map"), tasks=tasks,
                                     robots=tasks, battery=battery, seed=seed, allow_wait=waits,
                                     collision_mode="forbid", name=f"{name}-t{tasks}-s{seed}")
            got = run("exact", inst, limit)
            rows.append({"map": name, "tasks": tasks, "seed": seed, "waits": waits,
                         "limit": limit, **{k: got[k] for k in ("status", "cost", "bound",
                                                                "collisions", "wall_s")}})
            print(f"{inst.name} waits {waits}: {got['status']} cost {got['cost']} bound "
                  f"{got['bound']} in {got['wall_s']:.1f} s ({got['message']})", flush=True)
    with open(out / "proofs.csv", "w", newline="") as fh:
        writer = csv.DictWriter(fh, fieldnames=list(rows[0]))
        writer.writeheader()
        writer.writerows(rows)
    print_table(["map", "tasks", "seed", "status", "cost", "bound", "wall_s"],
                [[r["map"], r["tasks"], r["seed"], r["status"], r["cost"], r["bound"],
                  r["wall_s"]] for r in rows])
    print(f"\nwrote {out / 'proofs.csv'}")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--cases", default=CASES, help=f"map:tasks, comma-separated (default {CASES})")
    ap.add_argument("--methods", default="hga,pyvrp,ortools", help="methods (default hga,pyvrp,"
                    "ortools)")
    ap.add_argument("--budget", type=float, default=60.0, help="seconds a run (default 60)")
    ap.add_argument("--big-budget", type=float, default=120.0,
                    help="seconds a run at 1000 tasks or more (default 120)")
    ap.add_argument("--seed", type=int, default=1, help="generate seed (default 1)")
    ap.add_argument("--no-bound", action="store_true", help="no exact bound_only run")
    ap.add_argument("--no-relaxation", action="store_true",
                    help="no pyvrp run in penalty mode (the routing relaxation's yardstick)")
    ap.add_argument("--out", default=str(ROOT / "reports" / "forbid"), help="output folder")
    ap.add_argument("--proofs", action="store_true", help="exact's proof targets instead")
    ap.add_argument("--seeds", default="1", help="generate seeds of --proofs (default 1)")
    ap.add_argument("--proof-limit", type=float, default=120.0,
                    help="seconds of each --proofs run (default 120)")
    args = ap.parse_args()
    if args.proofs:
        out = Path(args.out)
        out.mkdir(parents=True, exist_ok=True)
        proofs([int(x) for x in args.seeds.split(",")], args.proof_limit, out)
        return
    cases = []
    for text in args.cases.split(","):
        name, _, tasks = text.partition(":")
        if not tasks.isdigit():
            ap.error(f"--cases: expected map:tasks, got {text!r}")
        cases.append((name, int(tasks)))
    methods = [m for m in args.methods.split(",") if m]
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    rows: list[dict[str, Any]] = []
    printed = io.StringIO()
    for name, tasks in cases:
        inst = instance(name, tasks, args.seed).variant(collision_mode="forbid")
        budget = args.big_budget if tasks >= 1000 else args.budget
        case_rows = []
        bound = None
        if not args.no_bound:
            got = run("exact", inst, budget, bound_only=True)
            bound = got["bound"]
            print(f"{inst.name}: exact bound_only {bound} in {got['wall_s']:.1f} s", flush=True)
        relaxation = None
        if not args.no_relaxation:
            penalty = inst.variant(collision_mode="penalty")
            got = run("pyvrp", penalty, budget)
            relaxation = got["cost"] - penalty.penalty * got["collisions"]
            print(f"{inst.name}: pyvrp's routing in penalty mode {relaxation:g} "
                  f"({got['robots']} robots, {got['collisions']} collisions)", flush=True)
            case_rows.append(table_row(
                name, tasks, args.seed, budget, RELAXATION,
                {**got, "cost": relaxation, "collisions": None, "first_free_s": None,
                 "bound": bound, "gap": None if not bound else (relaxation - bound) / relaxation,
                 "relaxation": relaxation, "over_relaxation": 0.0}))
        for method in methods:
            got = run(method, inst, budget)
            got["bound"] = bound
            cost = got["cost"]
            got["gap"] = (None if cost is None or not bound else (cost - bound) / cost)
            got["relaxation"] = relaxation
            got["over_relaxation"] = (None if cost is None or not relaxation
                                      else cost / relaxation - 1)
            row = table_row(name, tasks, args.seed, budget, method, got)
            print(f"  {method}: {row['status']} cost {cost} collisions {got['collisions']} "
                  f"first free {got['first_free_s']} wall {got['wall_s']:.1f} s"
                  + (f" ({got['message']})" if cost is None else ""), flush=True)
            case_rows.append(row)
        rows += case_rows
        buf = io.StringIO()
        with contextlib.redirect_stdout(buf):
            print(f"\n{inst.name} (forbid, waits {str(inst.allow_wait).lower()}, "
                  f"{inst.robots} robots, battery {inst.battery}, budget {budget:g} s, exact "
                  f"bound {bound})")
            print_table(["method", "status", "cost", "robots", "collisions", "first_free_s",
                         "wall_s", "gap", "over_relaxation", "routing", "routing_robots"],
                        [[r["method"], r["status"], r["cost"], r["robots"], r["collisions"],
                          r["first_free_s"], r["wall_s"], r["gap"], r["over_relaxation"],
                          r["routing"], r["routing_robots"]]
                         for r in case_rows])
        sys.stdout.write(buf.getvalue())
        printed.write(buf.getvalue())
    with open(out / "forbid.csv", "w", newline="") as fh:
        writer = csv.DictWriter(fh, fieldnames=COLUMNS)
        writer.writeheader()
        writer.writerows(rows)
    (out / "table.txt").write_text(printed.getvalue())
    print(f"\nwrote {out / 'forbid.csv'} and {out / 'table.txt'}")


if __name__ == "__main__":
    main()
