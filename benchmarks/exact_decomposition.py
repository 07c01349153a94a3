"""The exact decomposition on generated instances of the benchmark maps.

    python benchmarks/exact_decomposition.py [--tasks 8,10,12,14,16] [--time-limit 60]

For random-32-32-10, room-32-32-4, maze-32-32-2 and warehouse-10-20-10-2-1, with 8 to 16 tasks
(seed 1; battery 120 on the 32x32 maps, 300 on the warehouse; robots = tasks): status, proof
(how an optimum is proven), cost, bound, gap, iterations, MILP calls and seconds, then the
largest task count proven optimal within the time limit on each map.
"""

from __future__ import annotations

import argparse
import sys
import time

from _common import print_table, shared_map

import exact
import mrta
from mrta.generate import generate_instance

MAPS = {"random-32-32-10.map": 120, "room-32-32-4.map": 120, "maze-32-32-2.map": 120,
        "warehouse-10-20-10-2-1.map": 300}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--tasks", default="8,10,12,14,16")
    ap.add_argument("--time-limit", type=float, default=60.0)
    ap.add_argument("--seed", type=int, default=1)
    args = ap.parse_args()
    rows, largest = [], {}
    for name, battery in MAPS.items():
        for n in [int(x) for x in args.tasks.split(",")]:
            inst = generate_instance(map_path=shared_map(name), tasks=n, robots=n,
                                     battery=battery, seed=args.seed)
            t0 = time.perf_counter()
            sol = exact.solve(inst, time_limit=args.time_limit)
            seconds = time.perf_counter() - t0
            if sol.status.has_solution and not mrta.validate(inst, sol).feasible:
                raise SystemExit(f"{inst.name}: invalid solution")
            if sol.status == mrta.Status.OPTIMAL and seconds <= args.time_limit:
                largest[name] = max(largest.get(name, 0), n)
            print(f"  {name} {n} tasks: {sol.status} {sol.objective} bound {sol.bound} "
                  f"({seconds:.1f} s)", file=sys.stderr, flush=True)
            rows.append([name, n, str(sol.status), sol.proof, sol.objective, sol.bound,
                         None if sol.gap is None else f"{100 * sol.gap:.2f}%",
                         sol.robots_used, sol.collisions, sol.stats.get("iterations"),
                         sol.stats.get("milp_calls"), round(seconds, 2)])
    print_table(["map", "tasks", "status", "proof", "cost", "bound", "gap", "robots", "collisions",
                 "iterations", "milp calls", "seconds"], rows)
    for name in MAPS:
        print(f"{name}: largest task count proven optimal within {args.time_limit:g} s: "
              f"{largest.get(name, 'none')}")


if __name__ == "__main__":
    main()
