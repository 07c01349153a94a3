"""Forbid-mode instances that no plan can serve, found by two tasks alone.

    python benchmarks/full_round_trips.py [FILES...] [--time-limit 60]

A task whose round trip from the depot (moves there and back plus its service) equals the
battery can only be served by a robot that serves nothing else, leaves the depot at the first
step, never waits and never detours. Two such tasks are then served by two robots whose plans
are fixed up to the choice among equal shortest paths. If the instance cut down to those two
tasks (two robots, the same grid, battery and rules) has no collision-free plan, as exact
proves, then neither has the whole instance under ``collisions.mode = "forbid"``: a plan of it
would give one, by keeping those two robots.

Without FILES, every forbid instance of instances/bench (mrta-bench) is checked. It prints,
per instance, the tasks with a full round trip and each pair's answer from exact.
"""

from __future__ import annotations

import argparse
import dataclasses
import itertools
import sys
from pathlib import Path

import numpy as np
from _common import ROOT, print_table

import mrta


def full_round_trips(inst: mrta.Instance) -> list[int]:
    """The tasks (1..n) whose round trip from the depot takes the whole battery."""
    trip = inst.paths.matrix[0, 1:] + inst.paths.matrix[1:, 0] + inst.service_time
    return [int(j) + 1 for j in np.flatnonzero(trip == inst.battery)]


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("files", nargs="*", type=Path)
    ap.add_argument("--time-limit", type=float, default=60.0)
    args = ap.parse_args(argv)
    files = args.files or sorted((ROOT / "instances" / "bench").glob("*-forbid.toml"))
    rows = []
    for path in files:
        inst = mrta.read_instance(path)
        if not inst.forbid:
            continue
        full = full_round_trips(inst)
        verdicts = []
        for a, b in itertools.combinations(full, 2):
            sub = dataclasses.replace(inst, name=f"{inst.name}-tasks-{a}-{b}",
                                      tasks=(inst.tasks[a - 1], inst.tasks[b - 1]), robots=2)
            sol = mrta.solve(sub, "exact", time_limit=args.time_limit)
            verdicts.append(f"{a},{b}: {sol.status.value}")
        infeasible = any(v.endswith("infeasible") for v in verdicts)
        rows.append((inst.name, " ".join(map(str, full)) or "-", "; ".join(verdicts) or "-",
                     "no plan exists" if infeasible else "not shown"))
        print(f"{inst.name}: {rows[-1][3]}", file=sys.stderr, flush=True)
    print_table(("instance", "full round trips", "pairs (exact)", "verdict"), rows)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
