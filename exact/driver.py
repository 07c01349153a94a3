"""Exact's one driver: a routing master hands integral partitions of the tasks to the one leaf
(:mod:`exact.leaf`) and proves the routing bound of the rest; the driver holds the incumbent,
reports progress, keeps the bound of the partitions left unsettled, and says what was proven.
docs/exact.md argues why the bound is a bound.

Routing masters (:class:`exact.partition.RoutingSearch`): ``"subset"``, partitions cheapest
first by the Held-Karp subset master (:mod:`exact.subset_master`, up to 16 tasks), and
``"branch-and-price"`` (:mod:`exact.branching`), whose first incumbent is hga's plan.
"""

from __future__ import annotations

import math
from typing import Any

from mrta.clock import FORBID_INCUMBENT_RETRY, INCUMBENT_SHARE, LEAF_SHARE, Budget, Deadline
from mrta.exact.branching import RoutingTree
from mrta.exact.leaf import settle_partition
from mrta.exact.partition import Leaf, RoutingSearch
from mrta.exact.subset_master import SubsetSearch
from mrta.grid import UNREACHABLE
from mrta.instance import Instance
from mrta.paths.routes import PathBook
from mrta.paths.routing_bound import MAX_TASKS, simple_bound
from mrta.progress import OnProgress, Progress
from mrta.solution import Solution, Status, at_most

STRATEGIES = ("subset", "branch-and-price")
# hga's incumbent: at most INCUMBENT_SHARE of the time limit, and at most this many seconds a
# task (at least 1 s): at 40 tasks on random-32-32-20 hga's plan after 2 s is its plan after
# 18 s (626), which the tree needs
INCUMBENT_PER_TASK = 0.1
QUICK_PLAN_S = 1.0  # the paths of the plan made when the limit came before any plan


def solve(instance: Instance, *, seed: int | None = None, time_limit: float | None = 60.0,
          on_progress: OnProgress | None = None, threads: int | None = None,
          log: bool = False, bound_only: bool = False) -> Solution:
    """Prove the optimum by decomposition, or return the best plan found with a proven bound.

    Parameters
    ----------
    time_limit
        wall-clock seconds for the whole run (None: until proven).
    on_progress
        called with a :class:`mrta.progress.Progress` at each new best validated plan.
    threads, log
        HiGHS' threads and log, for the routing master and the restricted MILPs.
    bound_only
        only the proven lower bound, no collision search: ``feasible`` with the plan at hand
        or ``no_solution``.
    seed
        ignored: the method is deterministic.
    """
    del seed
    strategy = "subset" if instance.n_tasks <= MAX_TASKS else "branch-and-price"
    return solve_with(strategy, instance, time_limit=time_limit, on_progress=on_progress,
                      threads=threads, log=log, bound_only=bound_only)


def solve_with(strategy: str, instance: Instance, *, time_limit: float | None = 60.0,
               on_progress: OnProgress | None = None, threads: int | None = None,
               log: bool = False, bound_only: bool = False) -> Solution:
    """:func:`solve` with the routing master named (one of :data:`STRATEGIES`)."""
    if strategy not in STRATEGIES:
        raise ValueError(f"unknown routing master {strategy!r}: one of {STRATEGIES}")
    if strategy == "subset" and instance.n_tasks > MAX_TASKS:
        raise ValueError(f"{instance.n_tasks} tasks: the subset master stops at {MAX_TASKS}")
    run = _Run(instance, Budget.starting_now(time_limit), on_progress, threads, log,
               bound_only)
    return run.solve(strategy)


def ng_size(n_tasks: int) -> int:
    """ng-sets of 16 nearest tasks (root bound at 40 tasks: 611 with 8, 617 with 16, 617.04
    elementary), 8 beyond 60 tasks, where the exact labelling with 16 rarely completes in
    time: bound_only at 30 s on mrta-bench's 100-task instances proved 2764 with 8 against 1292
    with 16 on warehouse-10-20-10-2-1 (battery 300; 2754 with 4), 7742 against 7554 on
    Berlin_1_256 (battery 600; 7642 with 4), and 1286 with either on random-32-32-20."""
    return 16 if n_tasks <= 60 else 8


# Up to this many tasks the incumbent's routes are the first columns with the singletons; above
# it they join once the root's column generation has ended. As first columns they make the LP's
# first optimum that plan, an integral and fully degenerate vertex with extreme duals: on
# random-32-32-20 with 400 tasks the LP's value did not move in 228 iterations; bound-only in
# 120 s, scale.py's Berlin_1_256 at 200 tasks proved 3732 with them first and 7194 without,
# warehouse-10-20-10-2-1 at 200 7484 and 7774, random-32-32-20 at 100 and 200 the same (952,
# 1550). Below, they help: warehouse-10-20-10-2-1 with 40 tasks (seed 3) proved in 95 s with
# them first and did not in 120 s with them after the root, random-32-32-20 with 60 (seed 1)
# in 99 s and not in 120 s.
FIRST_COLUMNS_TASKS = 100


class _Run:
    """One run's state: the incumbent, the bound of unsettled partitions, the figures."""

    def __init__(self, inst: Instance, budget: Budget, on_progress: OnProgress | None,
                 threads: int | None, log: bool, bound_only: bool):
        self.inst, self.budget, self.deadline = inst, budget, budget.deadline
        self.on_progress = on_progress
        self.threads, self.log, self.bound_only = threads, log, bound_only
        self.best: Solution | None = None
        self.best_cost = math.inf
        self.book = PathBook(inst)
        self.seen: dict[frozenset[frozenset[int]], float] = {}
        # partitions whose collision search ran out of its share of time: each with its floor
        self.unsettled: dict[frozenset[frozenset[int]], tuple[Leaf, float]] = {}
        self.stats: dict[str, Any] = {"partitions": 0, "planner_exact": 0, "cbs_calls": 0,
                                      "milp_calls": 0}
        self.search: RoutingSearch | None = None

    def offer(self, sol: Solution | None) -> None:
        """A validated plan: the incumbent if it is cheaper (never a dearer one)."""
        if sol is None or not sol.status.has_solution:
            return
        cost = float(sol.objective or 0)
        if cost < self.best_cost - 1e-9:
            self.best, self.best_cost = sol, cost
            if self.on_progress is not None:
                self.on_progress(Progress(step=self.stats["partitions"], best=cost,
                                          robots=sol.robots_used, collisions=sol.collisions,
                                          plan=lambda: sol))
        if self.search is not None:
            self.search.improve(self.target())

    @property
    def open_bound(self) -> float:
        """The least floor of the partitions left unsettled (no plan of theirs costs less)."""
        return min((lower for _, lower in self.unsettled.values()), default=math.inf)

    def target(self) -> float:
        """What the routing master need not search at or above: the incumbent, and with
        ``bound_only`` the least unsettled partition (no bound rises above it)."""
        return min(self.best_cost, self.open_bound) if self.bound_only else self.best_cost

    def leaf(self, lf: Leaf) -> float:
        """The one leaf (:func:`exact.leaf.settle_partition`) for the routing master: what the
        partition costs, or its proven lower bound when left unsettled. One partition's search
        gets at most :data:`LEAF_SHARE` of the time left, so that one hard partition does not
        starve the tree; :meth:`retry` takes the unsettled ones up again at the end."""
        key = frozenset(frozenset(r) for r in lf.routes)
        if key in self.seen:
            return self.seen[key]
        self.stats["partitions"] += 1
        return self.settle(key, lf, self.deadline.part(LEAF_SHARE))

    def settle(self, key: frozenset[frozenset[int]], lf: Leaf, deadline: Deadline) -> float:
        got = settle_partition(self.inst, lf.routes, lf.value, self.best_cost, deadline,
                               self.stats, book=self.book, search=not self.bound_only,
                               threads=self.threads, log=self.log)
        if got.exact:
            self.unsettled.pop(key, None)
        else:  # the partition may still hide a plan down to ``lower``
            self.unsettled[key] = (lf, got.lower)
        self.offer(got.plan)
        self.seen[key] = got.lower
        return got.lower

    def retry(self) -> None:
        """Each partition left unsettled once more, least floor first, with all the time left,
        while its floor is below the incumbent (a floor at it cannot lower the bound)."""
        if self.bound_only:
            return
        for key, (lf, lower) in sorted(self.unsettled.items(), key=lambda kv: kv[1][1]):
            if self.deadline.passed():
                return
            if not at_most(self.best_cost, lower):
                self.stats["leaf_retries"] = self.stats.get("leaf_retries", 0) + 1
                self.settle(key, lf, self.deadline)

    def master(self, strategy: str) -> RoutingSearch:
        inst = self.inst
        if strategy == "subset":
            return SubsetSearch(inst, self.best_cost, self.threads, self.log)
        tree = RoutingTree(inst.paths.matrix, n_tasks=inst.n_tasks, service=inst.service_time,
                           battery=inst.battery, robots=inst.robots,
                           robots_lower=inst.robots_lower_bound(), fixed_cost=inst.fixed_cost,
                           distance_cost=inst.distance_cost, unreachable=UNREACHABLE,
                           incumbent=self.best_cost, threads=self.threads,
                           ng_size=ng_size(inst.n_tasks), log=self.log)
        if self.best is not None:  # the incumbent's routes as columns (FIRST_COLUMNS_TASKS)
            point = {c: k for k, c in enumerate(inst.tasks, start=1)}
            routes = [tuple(point[c] for c in r.tasks) for r in self.best.routes]
            if inst.n_tasks <= FIRST_COLUMNS_TASKS:
                tree.master.add(routes)
            else:
                tree.after_root = routes
        return tree

    def incumbent(self) -> None:
        """hga's plan, within its share of the budget (forbid mode, unless ``bound_only``:
        once more, with :data:`FORBID_INCUMBENT_RETRY` of the time left, if the share ended
        without a plan; a bound-only run keeps its time for the bound)."""
        from mrta.heuristics import hga

        limit, n = self.budget.limit, self.inst.n_tasks
        seconds = None if limit is None else min(INCUMBENT_SHARE * limit,
                                                 max(1.0, INCUMBENT_PER_TASK * n))
        sol = hga.solve(self.inst, seed=1, time_limit=seconds)
        if (not sol.status.has_solution and self.inst.forbid and limit is not None
                and not self.bound_only):
            retry = FORBID_INCUMBENT_RETRY * self.deadline.left()
            if retry > 0.5:
                sol = hga.solve(self.inst, seed=1, time_limit=retry)
                self.stats["incumbent_retry"] = True
        if sol.status.has_solution:
            self.stats["incumbent"] = f"hga: {float(sol.objective or 0):g}"
        self.offer(sol)

    def solve(self, strategy: str) -> Solution:
        inst, stats = self.inst, self.stats
        if strategy == "branch-and-price":
            self.incumbent()
        search = self.search = self.master(strategy)
        bound, finished, message = search.run(self.leaf, self.deadline)
        self.retry()
        stats.update(search.stats)
        stats["routing_master"] = strategy
        stats[f"{strategy.replace('-', '_')}_finished"] = finished
        if self.best is None and finished and bound == math.inf:
            stats["message"] = (
                "no collision-free plan exists (collisions.mode = 'forbid'): every set of "
                "routes within the battery and the fleet was searched" if inst.forbid else
                "no set of routes within the battery and the fleet serves every task")
            return self.result(Status.INFEASIBLE, None, None)
        if self.best is None:  # a limit before any partition's plan: a quick plan, no proof
            self.offer(_quick_plan(inst))
        bound = max(simple_bound(inst), min(bound, self.open_bound))
        if self.best is None:
            stats["message"] = (message or "no plan found") + f"; proven bound {bound:g}"
            return self.result(Status.NO_SOLUTION, bound if math.isfinite(bound) else None,
                               None)
        bound = min(bound, self.best_cost)
        # the routing optimum, where the master knows it
        floor = search.floor if isinstance(search, SubsetSearch) else None
        if self.bound_only:
            stats["message"] = (f"bound only: {search.name} on the routing relaxation proves "
                                f"{bound:g} (no collision sub-problem); the plan is the best "
                                "at hand, not proven")
            return self.result(Status.FEASIBLE, bound, None)
        if at_most(self.best_cost, bound):
            stats["message"] = (f"proven optimal by {search.name} on the routing relaxation with "
                                "collisions settled exactly")
            if floor is not None:  # the plan costs the routing relaxation's optimum itself
                stats["meets_routing_bound"] = bool(at_most(self.best_cost, floor))
            return self.result(Status.OPTIMAL, bound, "decomposition")
        why = message or ("a partition's collision sub-problem was not settled"
                          if math.isfinite(self.open_bound) else "the search stopped")
        stats["message"] = f"not proven: {why}; proven bound {bound:g}"
        return self.result(Status.FEASIBLE, bound, None)

    def result(self, status: Status, bound: float | None, proof: str | None) -> Solution:
        runtime = self.budget.elapsed()
        if self.best is None:
            return Solution(self.inst.name, "exact", status, bound=bound, runtime_s=runtime,
                            stats=self.stats)
        best = self.best
        best.method, best.status, best.bound, best.proof = "exact", status, bound, proof
        best.runtime_s, best.stats = runtime, {**self.stats}
        return best


def _quick_plan(inst: Instance) -> Solution | None:
    """Nearest-neighbour tours along shortest legs, planned where they collide (for at most
    :data:`QUICK_PLAN_S` past the limit)."""
    from mrta.milp.solver import routing_incumbent

    sol = routing_incumbent(inst, Deadline.within(QUICK_PLAN_S))
    if sol is not None:
        sol.method = "exact"
    return sol
