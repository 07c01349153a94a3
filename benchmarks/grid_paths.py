"""Time to build the shortest-path distance and routing matrices (depot + tasks).

    python benchmarks/grid_paths.py [--repeats 5]

Prints, per map and task count, the median seconds (grid neighbour table, move graph and
all shortest paths from the depot and the tasks) of each back end (the paper's
Floyd-Warshall only where the grid is small enough) and which one ``auto`` picks.
"""

from __future__ import annotations

import argparse
import statistics
import time

from _common import print_table, shared_map

from mrta.grid import Grid, shortest_paths
from mrta.study.generate import generate_instance

CASES = [("li2017-like 17x17", None, 10), ("random-32-32-20.map", "random-32-32-20.map", 40),
         ("warehouse-10-20-10-2-1.map", "warehouse-10-20-10-2-1.map", 100)]


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--repeats", type=int, default=5)
    args = ap.parse_args()
    rows = []
    for label, name, tasks in CASES:
        kw = {"map_path": shared_map(name)} if name else {"size": (17, 17)}
        inst = generate_instance(tasks=tasks, robots=tasks, battery=100_000, seed=1, **kw)
        free = int(inst.grid.free.sum())
        row: list[object] = [label, free, tasks]
        for method in ("floyd", "bfs", "auto"):
            if method == "floyd" and free > 3000:
                row.append(None)
                continue
            times = []
            for _ in range(args.repeats):
                t0 = time.perf_counter()  # from the free-cell mask: neighbours, graph, paths
                grid = Grid(inst.width, inst.height, inst.grid.free, inst.connectivity)
                sp = shortest_paths(grid, inst.points, method)
                times.append(time.perf_counter() - t0)
            row.append(statistics.median(times))
        row.append(sp.method)
        rows.append(row)
    print_table(["map", "free cells", "tasks", "floyd s", "bfs s", "auto s", "auto picks"], rows)


if __name__ == "__main__":
    main()
