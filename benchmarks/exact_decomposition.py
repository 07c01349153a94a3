"""The exact decomposition on generated instances of the benchmark maps.

    python benchmarks/exact_decomposition.py [--tasks 8,10,12,14,16] [--time-limit 60]
        [--parts small,large,bounds] [--parts scale] [--parts proofs --seeds 1,2,3]
        [--parts long-proof --seeds 1]
        [--strategy subset|branch-and-price]

small: random-32-32-10, room-32-32-4, maze-32-32-2 and warehouse-10-20-10-2-1 with 8 to 16
tasks (seed 1; battery 120 on the 32x32 maps, 300 on the warehouse; robots = tasks) within
--time-limit. large (issue 12's targets): 24 tasks on room-32-32-4 (60 s), 30 on
warehouse-10-20-10-2-1 with waits (120 s), 40 on random-32-32-20 (120 s), by branch-and-price.
bounds: bound_only (120 s) on random-32-32-20 with 100, 200 and 400 tasks (battery 120,
robots = tasks), and on warehouse-10-20-10-2-1 and Berlin_1_256 with 100 and 200 tasks
(benchmarks/scale.py's instances: waits, batteries 300 and 600, robots = max(10, tasks // 10)):
the proven bound's ratio to the best known cost (the cheaper of exact's plan and PyVRP's in
30 s, both validated). --bound-maps picks the maps (default all three). Columns: status,
proof, cost, bound, gap, robots, collisions, iterations
(the subset master's partitions, or branch-and-price's column-generation iterations), nodes,
seconds; then the largest task count proven optimal on each map and the bounds' ratios.

--strategy names the routing master of every case it can run (``exact.driver.solve_with``;
the subset master up to 16 tasks only); without it, ``exact.solve`` chooses.

proofs (not in the default parts): issue 22's proof targets on every --seeds (default 1,2,3),
120 s each: warehouse-10-20-10-2-1 with waits, battery 300, 30 tasks with 6 robots and 40 with
8; random-32-32-20, battery 120, 60 tasks with 8 robots; then how many were proven.
long-proof (not in the default parts): issue 22's 600 s target, 100 tasks on random-32-32-20
(battery 120, 8 robots) on every --seeds, in the proofs table.

best-known (not in the default parts): the bounds part's instances solved by hga (its
patience unbounded, so it searches to the limit) and PyVRP (if the peers extra is there) with
--best-limit seconds (default 300) on every --best-seeds (default
1,2), each plan validated; where one is cheaper than the stored one it replaces it in
reports/exact/best-known/ (LABEL.json, and a row of best-known.csv with the instance's content
hash, method, seed and limit). The bounds part then takes, as the best known cost, the cheapest
of its own run's plan, PyVRP's in 30 s and the stored plan (validated again on the instance it
builds; a stored plan of another instance, by content hash, is ignored with a warning, and one
that fails the validator stops the run). Issue 22 measures the bounds "against the best known
plan (any method, any budget)".

scale (not in the default parts; 13 minutes measured): every instance of the scale benchmark's
table (reports/scale/scale.csv, written by benchmarks/scale.py) rebuilt, its bound_only bound
in 30 s checked against the routing part of every hga and PyVRP plan the table holds for it
(a routing cost is at least the routing optimum, which is at least the bound); a bound above
any of them stops the run with an error.
"""

from __future__ import annotations

import argparse
import csv
import subprocess
import sys
import time
from pathlib import Path

from _common import ROOT, print_table, shared_map

import mrta
from mrta import exact
from mrta.exact.driver import STRATEGIES, solve_with
from mrta.files import atomic_open
from mrta.paths.routing_bound import MAX_TASKS
from mrta.solution import read_solution, tol
from mrta.study.generate import generate_instance

MAPS = {"random-32-32-10.map": 120, "room-32-32-4.map": 120, "maze-32-32-2.map": 120,
        "warehouse-10-20-10-2-1.map": 300}


LARGE = [("room-32-32-4.map", 24, 120, False, 60.0),
         ("warehouse-10-20-10-2-1.map", 30, 300, True, 120.0),
         ("random-32-32-20.map", 40, 120, False, 120.0)]
BOUNDS = [("random-32-32-20.map", n, 120) for n in (100, 200, 400)]  # (map, tasks, battery)
# issue 22's warehouse and Berlin bound targets, on scale.py's instances of those maps
SCALE_BOUNDS = [("warehouse-10-20-10-2-1", n) for n in (100, 200)] + [
    ("Berlin_1_256", n) for n in (100, 200)]
BOUND_LIMIT = 120.0
BEST_KNOWN = ROOT / "reports" / "exact" / "best-known"
UNTIL_LIMIT = 10**9  # hga's patience in the best-known part: it runs to the time limit
BEST_COLUMNS = ["label", "tasks", "instance_hash", "cost", "method", "seed", "time_limit",
                "commit"]
# issue 22's proof targets: (map, tasks, battery, waits, limit, robots), on every --seeds
PROOFS = [("warehouse-10-20-10-2-1.map", 30, 300, True, 120.0, 6),
          ("warehouse-10-20-10-2-1.map", 40, 300, True, 120.0, 8),
          ("random-32-32-20.map", 60, 120, False, 120.0, 8)]
LONG_PROOFS = [("random-32-32-20.map", 100, 120, False, 600.0, 8)]  # issue 22's 600 s target


def run(name: str, n: int, battery: int, wait: bool, limit: float, seed: int,
        bound_only: bool = False, strategy: str | None = None, robots: int | None = None,
        inst: mrta.Instance | None = None) -> tuple[list[object], mrta.Solution, float]:
    """One exact run on the generated instance (or on ``inst``, given)."""
    if inst is None:
        inst = generate_instance(map_path=shared_map(name), tasks=n, robots=robots or n,
                                 battery=battery, seed=seed, allow_wait=wait)
    t0 = time.perf_counter()
    if strategy is None or (strategy == "subset" and n > MAX_TASKS):
        sol = exact.solve(inst, time_limit=limit, bound_only=bound_only)
    else:
        sol = solve_with(strategy, inst, time_limit=limit, bound_only=bound_only)
    seconds = time.perf_counter() - t0
    if sol.status.has_solution and not mrta.validate(inst, sol).feasible:
        raise SystemExit(f"{inst.name}: invalid solution")
    print(f"  {name} {n} tasks{' waits' if wait else ''}: {sol.status} {sol.objective} bound "
          f"{sol.bound} ({seconds:.1f} s) {sol.stats.get('message', '')}", file=sys.stderr,
          flush=True)
    iterations = sol.stats.get("cg_iterations", sol.stats.get("iterations"))
    row = [name, f"{n}{' w' if wait else ''}", limit, str(sol.status), sol.proof, sol.objective,
           sol.bound, None if sol.gap is None else f"{100 * sol.gap:.2f}%", sol.robots_used,
           sol.collisions, iterations, sol.stats.get("nodes"), round(seconds, 2)]
    return row, sol, seconds


def bound_instances(maps: str, seed: int) -> list[tuple[str, int, mrta.Instance]]:
    """The bounds part's instances of ``maps`` (comma-separated names): (map, tasks, instance)."""
    from scale import instance

    bound_maps = set(maps.split(","))
    out = [(name, n, generate_instance(map_path=shared_map(name), tasks=n, robots=n,
                                       battery=battery, seed=seed))
           for name, n, battery in BOUNDS if name.removesuffix(".map") in bound_maps]
    out += [(name, n, instance(name, n, seed)) for name, n in SCALE_BOUNDS if name in bound_maps]
    return out


def label_of(name: str, n: int, seed: int) -> str:
    return f"{name.removesuffix('.map')}-{n}t-s{seed}"


def read_best_known(folder: Path) -> dict[str, dict[str, str]]:
    path = folder / "best-known.csv"
    if not path.exists():
        return {}
    with path.open(newline="") as f:
        return {row["label"]: row for row in csv.DictReader(f)}


def stored_best(folder: Path, table: dict[str, dict[str, str]], label: str,
                inst: mrta.Instance) -> tuple[float, str] | None:
    """The stored best known plan of ``label`` (``table``: :func:`read_best_known` of
    ``folder``): (its cost, who found it), validated on ``inst``; None where there is none or
    it was made for another instance (a warning)."""
    row = table.get(label)
    if row is None:
        return None
    if row["instance_hash"] != inst.content_hash():
        print(f"  {label}: the stored best known plan is of another instance (content hash "
              f"{row['instance_hash']}, this one {inst.content_hash()}): ignored",
              file=sys.stderr)
        return None
    sol = read_solution(folder / f"{label}.json")
    report = mrta.validate(inst, sol)
    cost = float(row["cost"])
    where = folder / f"{label}.json"
    if not report.feasible:
        raise SystemExit(f"{where}: the stored best known plan fails the validator: "
                         + "; ".join(str(v) for v in report.violations))
    if abs(report.cost - cost) > tol(cost):
        raise SystemExit(f"{where}: the stored best known plan costs {report.cost:g} by the "
                         f"validator, not {cost:g} as best-known.csv says")
    return cost, f"{row['method']} seed {row['seed']} in {float(row['time_limit']):g} s"


def improve_best_known(folder: Path, instances: list[tuple[str, int, mrta.Instance]],
                       generate_seed: int, limit: float, seeds: list[int],
                       methods: list[str]) -> None:
    """Long runs of hga and PyVRP on ``instances``; a cheaper validated plan replaces the stored
    one (module doc, best-known)."""
    from mrta.methods import get

    if "pyvrp" in methods:
        try:
            get("pyvrp").available()
        except mrta.MrtaError as e:
            print(f"  pyvrp left out: {e}", file=sys.stderr)
            methods = [m for m in methods if m != "pyvrp"]
    commit = subprocess.run(["git", "rev-parse", "--short", "HEAD"], cwd=ROOT,
                            capture_output=True, text=True).stdout.strip()
    folder.mkdir(parents=True, exist_ok=True)
    table = read_best_known(folder)
    for name, n, inst in instances:
        label = label_of(name, n, generate_seed)
        for method in methods:
            for seed in seeds:
                t0 = time.perf_counter()
                # hga's patience would end it long before the limit: the whole limit here
                options = ({"patience": UNTIL_LIMIT, "ils_patience": UNTIL_LIMIT}
                           if method == "hga" else {})
                sol = mrta.solve(inst, method, seed=seed, time_limit=limit, **options)
                if not sol.status.has_solution or not mrta.validate(inst, sol).feasible:
                    print(f"  {label} {method} seed {seed}: {sol.status}", file=sys.stderr)
                    continue
                cost = float(sol.objective or 0)
                old = table.get(label)
                better = (old is None or old["instance_hash"] != inst.content_hash()
                          or cost < float(old["cost"]) - tol(cost))
                print(f"  {label} {method} seed {seed}: {cost:g} in "
                      f"{time.perf_counter() - t0:.0f} s{' (best known)' if better else ''}",
                      file=sys.stderr, flush=True)
                if better:
                    sol.write(folder / f"{label}.json")
                    table[label] = {"label": label, "tasks": str(n),
                                    "instance_hash": inst.content_hash(), "cost": f"{cost:g}",
                                    "method": method, "seed": str(seed),
                                    "time_limit": f"{limit:g}", "commit": commit}
                    write_best_known(folder, table)
    for label, row in sorted(table.items()):
        print(f"{label}: best known {row['cost']} ({row['method']} seed {row['seed']}, "
              f"{row['time_limit']} s, at {row['commit']})")


def write_best_known(folder: Path, table: dict[str, dict[str, str]]) -> None:
    with atomic_open(folder / "best-known.csv", newline="") as f:
        w = csv.DictWriter(f, fieldnames=BEST_COLUMNS, lineterminator="\n")
        w.writeheader()
        for label in sorted(table):
            w.writerow(table[label])


def peer_cost(inst: mrta.Instance) -> float | None:
    """PyVRP's validated plan (30 s) as a second known cost, if the peers extra is there."""
    try:
        from mrta.peers import pyvrp_peer
    except ImportError:
        return None
    sol = pyvrp_peer.solve(inst, seed=1, time_limit=30.0)
    if not sol.status.has_solution or not mrta.validate(inst, sol).feasible:
        return None
    print(f"  pyvrp {inst.name}: {sol.objective}", file=sys.stderr, flush=True)
    return float(sol.objective or 0)


SCALE_LIMIT = 30.0


def scale_check() -> None:
    """The bound against every plan of the scale benchmark's table (see the docstring)."""
    from scale import instance

    plans: dict[tuple[str, int, int], list[tuple[float, str]]] = {}
    with open(ROOT / "reports" / "scale" / "scale.csv") as f:
        for row in csv.DictReader(f):
            if row["routing"]:
                key = (row["map"], int(row["tasks"]), int(row["instance_seed"]))
                plans.setdefault(key, []).append(
                    (float(row["routing"]), f"{row['method']} {row['budget']} s"))
    rows = []
    for (name, n, seed), found in sorted(plans.items()):
        inst = instance(name, n, seed)
        sol = exact.solve(inst, time_limit=SCALE_LIMIT, bound_only=True)
        least, who = min(found)
        print(f"  {name} {n} tasks seed {seed}: bound {sol.bound}, least routing {least} "
              f"({who})", file=sys.stderr, flush=True)
        if sol.bound is None or sol.bound > least + 1e-6:
            raise SystemExit(f"{inst.name}: bound {sol.bound} above {who}'s routing {least}")
        rows.append([name, n, seed, sol.bound, least, who, len(found),
                     f"{sol.bound / least:.4f}"])
    print_table(["map", "tasks", "seed", "bound", "least routing", "by", "plans",
                 "bound / least"], rows)
    print(f"{sum(r[6] for r in rows)} plans on {len(rows)} instances: no bound above a plan's "
          "routing cost")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--tasks", default="8,10,12,14,16")
    ap.add_argument("--time-limit", type=float, default=60.0)
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--seeds", default="1,2,3", help="the proofs part's generate seeds")
    ap.add_argument("--parts", default="small,large,bounds")
    ap.add_argument("--bound-maps", default="random-32-32-20,warehouse-10-20-10-2-1,Berlin_1_256",
                    help="the bounds part's maps (default all three)")
    ap.add_argument("--best-limit", type=float, default=300.0,
                    help="the best-known part's seconds per run (default 300)")
    ap.add_argument("--best-seeds", default="1,2", help="the best-known part's method seeds")
    ap.add_argument("--best-methods", default="hga,pyvrp",
                    help="the best-known part's methods (default hga,pyvrp; pyvrp left out "
                         "without the peers extra)")
    ap.add_argument("--best-known", type=Path, default=BEST_KNOWN,
                    help="the folder of the best known plans (default reports/exact/best-known)")
    ap.add_argument("--strategy", choices=STRATEGIES, default=None,
                    help="the routing master (default: exact.solve's choice)")
    args = ap.parse_args()
    parts = set(args.parts.split(","))
    if "scale" in parts:
        scale_check()
    rows, largest, ratios = [], {}, []
    cases = []
    if "small" in parts:
        cases += [(name, int(n), battery, False, args.time_limit) for name, battery in MAPS.items()
                  for n in args.tasks.split(",")]
    if "large" in parts:
        cases += LARGE
    for name, n, battery, wait, limit in cases:
        row, sol, seconds = run(name, n, battery, wait, limit, args.seed,
                                strategy=args.strategy)
        rows.append(row)
        if sol.status == mrta.Status.OPTIMAL and seconds <= limit:
            largest[name] = max(largest.get(name, 0), n)
    bound_set = (bound_instances(args.bound_maps, args.seed)
                 if parts & {"best-known", "bounds"} else [])
    if "best-known" in parts:
        improve_best_known(args.best_known, bound_set,
                           args.seed, args.best_limit, [int(x) for x in args.best_seeds.split(",")],
                           args.best_methods.split(","))
    if "bounds" in parts:
        stored_table = read_best_known(args.best_known)
        for name, n, inst in bound_set:
            row, sol, _ = run(name, n, inst.battery, inst.allow_wait, BOUND_LIMIT, args.seed,
                              bound_only=True, strategy=args.strategy, inst=inst)
            rows.append(row)
            known = {"exact's plan": sol.objective, "PyVRP's in 30 s": peer_cost(inst)}
            stored = stored_best(args.best_known, stored_table, label_of(name, n, args.seed),
                                 inst)
            if stored is not None:
                known[f"stored {stored[1]}"] = stored[0]
            source, best = min(((k, c) for k, c in known.items() if c is not None),
                               key=lambda kc: kc[1])
            if sol.bound is not None:
                ratios.append((f"{name.removesuffix('.map')} {n} tasks", sol.bound / best, best,
                               source))
    proofs = []
    targets = (PROOFS if "proofs" in parts else []) + (LONG_PROOFS if "long-proof" in parts
                                                       else [])
    if targets:
        for name, n, battery, wait, limit, fleet in targets:
            for seed in (int(x) for x in args.seeds.split(",")):
                row, sol, seconds = run(name, n, battery, wait, limit, seed,
                                        strategy=args.strategy, robots=fleet)
                proofs.append([row[0], row[1], seed, fleet, *row[2:]])
    if rows:
        print_table(["map", "tasks", "limit", "status", "proof", "cost", "bound", "gap",
                     "robots", "collisions", "iterations", "nodes", "seconds"], rows)
    if proofs:
        print_table(["map", "tasks", "seed", "fleet", "limit", "status", "proof", "cost",
                     "bound", "gap", "robots", "collisions", "iterations", "nodes", "seconds"],
                    proofs)
        proven = sum(1 for r in proofs if r[5] == str(mrta.Status.OPTIMAL) and r[-1] <= r[4])
        print(f"proofs: {proven} of {len(proofs)} proven optimal within their limit")
    for name in sorted(largest):
        print(f"{name}: largest task count proven optimal within its limit: {largest[name]}")
    for label, ratio, best, source in ratios:
        print(f"{label}: proven bound / best known cost ({best:g}, {source}; the cheapest of "
              f"exact's plan, PyVRP's and the stored one) = {ratio:.4f}")


if __name__ == "__main__":
    main()
