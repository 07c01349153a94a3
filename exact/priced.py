"""Exact beyond the subset enumeration: branch-and-price on the routing relaxation
(:mod:`exact.branching`), each integral partition's collisions settled by conflict-based search
(:mod:`exact.cbs`), the incumbent from the hybrid GA. docs/exact.md argues the bound.
"""

from __future__ import annotations

import math
import time
from typing import Any

from exact.branching import Leaf, RoutingTree
from exact.cbs import GiveUp, settle
from mrta.grid import UNREACHABLE
from mrta.instance import Instance
from mrta.planner import planned_solution
from mrta.progress import OnProgress, Progress
from mrta.routes import PathBook
from mrta.routing_bound import simple_bound
from mrta.solution import Route, Solution, Status
from mrta.validate import certify

TOL = 1e-6
INCUMBENT_SHARE = 0.15  # of the time limit, for hga's plan,
INCUMBENT_PER_TASK = 0.1  # but at most this many seconds a task: at 40 tasks on
# random-32-32-20 hga's plan after 2 s is its plan after 18 s (626), which the tree needs


def ng_size(n_tasks: int) -> int:
    """ng-sets of 16 nearest tasks (root bound at 40 tasks: 611 with 8, 617 with 16, 617.04
    elementary), 8 beyond 150 tasks where the labelling's cost grows."""
    return 16 if n_tasks <= 150 else 8


def solve_priced(inst: Instance, t0: float, time_limit: float | None,
                 on_progress: OnProgress | None, threads: int | None, bound_only: bool,
                 stats: dict[str, Any]) -> Solution:
    """Branch-and-price: the proven bound, and the plan proven optimal or the best one found
    (with ``bound_only``: the bound within the time limit, no collision sub-problem)."""
    from heuristics import hga

    deadline = None if time_limit is None else t0 + time_limit
    budget = None if time_limit is None else min(INCUMBENT_SHARE * time_limit,
                                                 max(1.0, INCUMBENT_PER_TASK * inst.n_tasks))
    best: Solution | None = hga.solve(inst, seed=1, time_limit=budget)
    if best is not None and not best.status.has_solution:
        best = None
    best_cost = math.inf if best is None else float(best.objective or 0)

    def report(sol: Solution) -> None:
        if on_progress is not None:
            on_progress(Progress(step=stats.get("nodes", 0), best=float(sol.objective or 0),
                                 robots=sol.robots_used, collisions=sol.collisions,
                                 plan=lambda: sol))

    if best is not None:
        stats["incumbent"] = f"hga: {best_cost:g}"
        report(best)
    tree = RoutingTree(inst.paths.matrix, n_tasks=inst.n_tasks, service=inst.service_time,
                       battery=inst.battery, robots=inst.robots,
                       robots_lower=inst.robots_lower_bound(), fixed_cost=inst.fixed_cost,
                       distance_cost=inst.distance_cost, unreachable=UNREACHABLE,
                       incumbent=best_cost, threads=threads, ng_size=ng_size(inst.n_tasks))
    if best is not None:
        point = {c: k for k, c in enumerate(inst.tasks, start=1)}
        tree.master.add([[point[c] for c in r.tasks] for r in best.routes])
    book = PathBook(inst)
    seen: dict[frozenset[frozenset[int]], float] = {}
    open_bound = math.inf  # partitions whose collision sub-problem was left unsettled

    def leaf(lf: Leaf) -> float:
        nonlocal best, best_cost, open_bound
        key = frozenset(frozenset(r) for r in lf.routes)
        if key in seen:
            return seen[key]
        stats["partitions"] = stats.get("partitions", 0) + 1
        planned = planned_solution(inst, lf.routes, "exact", book, deadline=deadline)
        cost = float(planned.objective or 0)
        exact = cost <= lf.value + TOL * max(1.0, lf.value)
        if exact:
            stats["planner_exact"] = stats.get("planner_exact", 0) + 1
        if cost < best_cost - 1e-9:
            best, best_cost = planned, cost
            report(planned)
        if not exact and bound_only:  # no proof search: the partition keeps its value
            open_bound = min(open_bound, lf.value)
            cost = lf.value
        elif not exact:
            try:
                if not getattr(inst, "pass_through", True):
                    raise GiveUp("the low level does not model the no-pass-through rule")
                _, paths, _ = settle(inst, lf.routes, best_cost, deadline)
                stats["cbs_calls"] = stats.get("cbs_calls", 0) + 1
                if paths is not None:
                    sol = _plan(inst, lf.routes, paths)
                    if float(sol.objective or 0) < best_cost - 1e-9:
                        best, best_cost = sol, float(sol.objective or 0)
                        report(sol)
                    cost = float(sol.objective or 0)
                else:
                    cost = max(cost, best_cost)  # nothing of P below the incumbent
            except GiveUp as why:
                stats["cbs_gave_up"] = stats.get("cbs_gave_up", 0) + 1
                stats.setdefault("cbs_why", str(why))
                open_bound = min(open_bound, lf.value)
                cost = lf.value  # its region stays bounded by its routing value
        tree.improve(best_cost)
        seen[key] = cost
        return cost

    # bound_only: the same tree until the time limit (each open node's bound only rises),
    # with no collision sub-problem at the leaves
    bound, finished, message = tree.run(leaf, deadline)
    stats.update(tree.stats)
    # the count bound holds too, and is the better one while column generation is young
    bound = min(max(bound, simple_bound(inst)), open_bound, best_cost)
    runtime = time.perf_counter() - t0
    if best is None:
        stats["message"] = (message or "no plan found") + f"; proven bound {bound:g}"
        return Solution(inst.name, "exact", Status.NO_SOLUTION,
                        bound=bound if math.isfinite(bound) else None, runtime_s=runtime,
                        stats=stats)
    status, proof = Status.FEASIBLE, None
    if bound_only:
        stats["message"] = (f"bound only: branch-and-price on the routing relaxation proves "
                            f"{bound:g} (no collision sub-problem); the plan is the best at "
                            "hand, not proven")
    elif best_cost - bound <= TOL * max(1.0, best_cost):
        status, proof = Status.OPTIMAL, "decomposition"
        stats["message"] = ("proven optimal by branch-and-price on the routing relaxation "
                            "with collisions settled exactly")
    else:
        why = message or ("a partition's collision sub-problem was not settled"
                          if math.isfinite(open_bound) else "the search stopped")
        stats["message"] = f"not proven: {why}; proven bound {bound:g}"
    stats["branch_and_price_finished"] = finished
    best.method, best.status, best.bound, best.proof = "exact", status, bound, proof
    best.runtime_s, best.stats = runtime, {**stats}
    return best


def _plan(inst: Instance, routes: list[list[int]], paths: list[list[int]]) -> Solution:
    from exact.decomposition import _served

    cells = [[inst.tasks[j - 1] for j in _served(inst, p, r)] for p, r in
             zip(paths, routes, strict=True)]
    return certify(inst, Solution(inst.name, "exact", Status.FEASIBLE, [
        Route(tuple(c), tuple(q)) for c, q in zip(cells, paths, strict=True)]))

