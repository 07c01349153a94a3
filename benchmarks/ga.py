"""The paper's GA against the hybrid GA, over many seeds, at the same wall-clock budget.

    python benchmarks/ga.py [--seeds 30] [--budget-40 3] [--budget-60 6]

On li2017-open each GA runs with its defaults (the paper's 50 x 100 for ga), and the mean gap
is to the optimum that ``exact`` proves. On the generated instances both get the same budget in
seconds and run until it ends (hga also stops after 25 generations without improvement); no
proven bound is known for them (more than 16 tasks). Prints median run time, mean / best /
worst cost, mean collisions, runs at the best cost, and the mean gap where a bound is known.
"""

from __future__ import annotations

import argparse
import statistics
import sys
from typing import Any

from _common import ROOT, print_table, shared_map

import mrta
from mrta import exact
from mrta.heuristics import ga, hga
from mrta.heuristics.hga import hga_params
from mrta.heuristics.search import GAParams
from mrta.study.generate import generate_instance

UNLIMITED = 10**9


def cases(args: argparse.Namespace) -> list[tuple[mrta.Instance, float | None, float | None]]:
    """(instance, budget in seconds or None for the defaults, known lower bound)."""
    paper = mrta.read_instance(ROOT / "instances" / "paper" / "li2017-open.toml")
    r40 = generate_instance(map_path=shared_map("random-32-32-20.map"), tasks=40, robots=20,
                            battery=150, seed=1, name="random-32-32-20-t40")
    w60 = generate_instance(map_path=shared_map("warehouse-10-20-10-2-1.map"), tasks=60,
                            robots=30, battery=400, seed=1, allow_wait=True,
                            conflicts=("vertex", "swap"), name="warehouse-t60-wait-swap")
    bound = exact.solve(paper, time_limit=60)  # proven: li2017-open's optimum
    paper_bound = bound.bound if bound.status == mrta.Status.OPTIMAL else None
    everything = [(paper, None, paper_bound), (r40, args.budget_40, None),
                  (w60, args.budget_60, None)]
    return [c for c in everything if not args.instances or c[0].name in args.instances]


def run(module: Any, inst: mrta.Instance, seed: int, budget: float | None) -> mrta.Solution:
    if budget is None:
        return module.solve(inst, seed=seed)
    params = hga_params() if module is hga else GAParams()
    params.generations = UNLIMITED
    return module.solve(inst, seed=seed, params=params, time_limit=budget)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--seeds", type=int, default=30)
    ap.add_argument("--budget-40", type=float, default=3.0)
    ap.add_argument("--budget-60", type=float, default=6.0)
    ap.add_argument("--instances", nargs="*", help="only these instance names")
    args = ap.parse_args()
    rows = []
    for inst, budget, bound in cases(args):
        for name, module in (("ga", ga), ("hga", hga)):
            sols = []
            for seed in range(1, args.seeds + 1):
                sol = run(module, inst, seed, budget)
                if not mrta.validate(inst, sol).feasible:
                    sys.exit(f"{name} seed {seed} on {inst.name}: invalid solution")
                sols.append(sol)
                print(f"  {inst.name} {name} seed {seed}: {sol.objective:g} "
                      f"({sol.runtime_s:.2f} s)", file=sys.stderr)
            costs = [float(s.objective) for s in sols if s.objective is not None]
            mean = statistics.fmean(costs)
            rows.append([inst.name, name, "defaults" if budget is None else f"{budget:g} s",
                         statistics.median(float(s.runtime_s or 0) for s in sols), mean,
                         min(costs), max(costs),
                         statistics.fmean(float(s.collisions or 0) for s in sols),
                         sum(c == min(costs) for c in costs),
                         None if bound is None else f"{100 * (mean - bound) / mean:.2f}%"])
    print_table(["instance", "method", "budget", "median s", "mean cost", "best", "worst",
                 "mean coll.", "runs at best", "mean gap"], rows)
    by = {(r[0], r[1]): r[4] for r in rows}
    for inst, budget, _ in cases(args):
        if budget is None:
            continue
        g, h = by[(inst.name, "ga")], by[(inst.name, "hga")]
        print(f"{inst.name}: hga mean cost {100 * (g - h) / g:.1f}% below ga")


if __name__ == "__main__":
    main()
