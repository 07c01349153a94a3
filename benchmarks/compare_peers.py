"""mrta's GAs beside the peers (PyVRP, OR-Tools on the routing relaxation) at equal budgets.

    python benchmarks/compare_peers.py [--budgets 10,60] [--tasks 40,100,200,400]
                               [--maps random-32-32-20,warehouse-10-20-10-2-1]
                               [--methods hga,ga,pyvrp,ortools] [--csv OUT.csv]

Every method runs once (seed 1) through ``mrta.methods.run(name, inst, seed=1,
time_limit=T)`` on each instance and budget; the GAs also stop at their own generation limits.
Per row: status, cost, its routing part (fixed + distance: the cost without the collision
penalty), collisions, robots, the time of the first plan the method reported (its first
progress event with a plan), the wall time, and the cost as a ratio to pyvrp's on the same
instance and budget. The full run (2 maps x 4 sizes x 70 s x 4 methods) takes about 40 min.
The maps are read from ../shared/maps.
"""

from __future__ import annotations

import argparse
import csv
import time
from dataclasses import dataclass
from typing import Any

from _common import print_table, shared_map

import mrta
import mrta.methods
from mrta.progress import Progress
from mrta.study.generate import generate_instance


@dataclass(frozen=True)
class MapSetting:
    """How the instances on one map are made: every one is feasible (the robots are at least
    the battery's lower bound, every task can be served within the battery)."""

    battery: int
    allow_wait: bool
    min_robots: int

    def robots(self, tasks: int) -> int:
        return max(self.min_robots, tasks // 10)


MAPS = {
    "random-32-32-20": MapSetting(battery=120, allow_wait=False, min_robots=5),
    "warehouse-10-20-10-2-1": MapSetting(battery=300, allow_wait=True, min_robots=10),
}
COLUMNS = ("map", "tasks", "budget", "method", "status", "cost", "routing", "collisions",
           "robots", "first_plan_s", "wall_s", "ratio")


def instance(map_name: str, tasks: int) -> mrta.Instance:
    setting = MAPS[map_name]
    return generate_instance(
        map_path=shared_map(f"{map_name}.map"), tasks=tasks, robots=setting.robots(tasks),
        battery=setting.battery, seed=1, allow_wait=setting.allow_wait,
        name=f"{map_name}-t{tasks}")


def describe(inst: mrta.Instance) -> str:
    return (f"{inst.name}: {inst.width}x{inst.height}, {inst.connectivity}-connected, depot "
            f"{inst.depot + 1}, {inst.n_tasks} tasks, {inst.robots} robots, battery "
            f"{inst.battery}, service {inst.service_time}, allow_wait "
            f"{str(inst.allow_wait).lower()}, conflicts {','.join(inst.conflicts)}, costs "
            f"{inst.fixed_cost:g}/{inst.distance_cost:g}/{inst.penalty:g}, generate seed 1")


def run(method: str, inst: mrta.Instance, budget: float) -> dict[str, Any]:
    """One run through the method registry, timed, with its first reported plan."""
    first: list[float] = []
    started = time.perf_counter()

    def heard(event: Progress) -> None:
        if not first and event.plan is not None:
            first.append(time.perf_counter() - started)

    sol = mrta.methods.run(method, inst, seed=1, time_limit=budget, on_progress=heard)
    wall = time.perf_counter() - started
    report = mrta.validate(inst, sol) if sol.status.has_solution else None
    if report is not None and not report.feasible:
        raise RuntimeError(f"{method} returned an infeasible plan: {report.violations[0]}")
    cost = report.cost if report else None
    return {"status": str(sol.status), "cost": cost,
            "routing": None if report is None else cost - inst.penalty * report.collisions,
            "collisions": report.collisions if report else None,
            "robots": report.robots_used if report else None,
            "first_plan_s": first[0] if first else None, "wall_s": wall}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--budgets", default="10,60", help="seconds, comma-separated (default 10,60)")
    ap.add_argument("--tasks", default="40,100,200,400",
                    help="task counts (default 40,100,200,400)")
    ap.add_argument("--maps", default=",".join(MAPS), help=f"maps among {', '.join(MAPS)}")
    ap.add_argument("--methods", default="hga,ga,pyvrp,ortools", help="methods, in this order")
    ap.add_argument("--csv", metavar="OUT", help="also write the rows to this CSV file")
    args = ap.parse_args()
    budgets = [float(b) for b in args.budgets.split(",")]
    sizes = [int(n) for n in args.tasks.split(",")]
    maps = args.maps.split(",")
    methods = args.methods.split(",")
    unknown = [m for m in maps if m not in MAPS]
    if unknown:
        ap.error(f"unknown map {unknown[0]}: choose among {', '.join(MAPS)}")
    rows: list[dict[str, Any]] = []
    for map_name in maps:
        for tasks in sizes:
            inst = instance(map_name, tasks)
            print(describe(inst), flush=True)
            for budget in budgets:
                block = [{"map": map_name, "tasks": tasks, "budget": budget, "method": m,
                          **run(m, inst, budget)} for m in methods]
                base = next((r["cost"] for r in block if r["method"] == "pyvrp"), None)
                for r in block:
                    r["ratio"] = None if base is None or r["cost"] is None else r["cost"] / base
                print_table(COLUMNS, [[r[c] for c in COLUMNS] for r in block])
                print(flush=True)
                rows += block
    if args.csv:
        with open(args.csv, "w", newline="", encoding="utf-8") as fh:
            writer = csv.DictWriter(fh, COLUMNS)
            writer.writeheader()
            writer.writerows(rows)
        print(f"wrote {args.csv}")


if __name__ == "__main__":
    main()
