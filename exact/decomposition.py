"""Exact by decomposition: master (routing relaxation, partitions cheapest first) and
sub-problem (the best paths for one partition), closed by no-good cuts. docs/exact.md argues
why the bound is a bound.

Loop: take the cheapest partition P not yet excluded; its routing value v(P) is a lower bound
on every solution that uses P or any partition not yet tried. If v(P) >= incumbent, the
incumbent is optimal. Otherwise solve P's sub-problem: the space-time planner first (if it
reaches v(P), that is P's exact value); else the time-expanded MILP restricted to P's robots
and tasks, with the incumbent as cutoff, gives P's exact value or proves P cannot beat the
incumbent. Then exclude P and repeat.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from typing import Any

import numpy as np

import milp
from exact.cbs import GiveUp, settle
from exact.master import Master, Partition
from exact.priced import solve_priced
from milp import build, extract, solve_model, start_vector
from milp.model import OutOfTime, estimate
from milp.solver import routing_incumbent
from mrta.instance import Instance
from mrta.planner import planned_solution
from mrta.progress import OnProgress, Progress
from mrta.routes import PathBook
from mrta.routing_bound import MAX_TASKS, routing_optimum, simple_bound, subset_tours
from mrta.routing_bound import tour_order as order_of
from mrta.solution import Route, Solution, Status
from mrta.validate import certify

TOL = 1e-6
# HiGHS does not watch the clock in every phase; past this many columns a restricted MILP can
# overrun the time limit by minutes, so such a partition is left unresolved (bound v(P))
MAX_SUBPROBLEM_COLUMNS = 150_000


def solve(instance: Instance, *, seed: int | None = None, time_limit: float | None = 60.0,
          on_progress: OnProgress | None = None, threads: int | None = None,
          log: bool = False, bound_only: bool = False) -> Solution:
    """Prove the optimum by decomposition, or return the best solution with a proven bound.

    Parameters
    ----------
    time_limit
        wall-clock seconds for the whole loop (None: until proven).
    on_progress
        called with a :class:`mrta.progress.Progress` at each new best validated plan.
    threads, log
        HiGHS' threads and log, for the master and the restricted MILPs.
    bound_only
        only the proven lower bound, no proof search: ``feasible`` with the plan at hand
        (the routing optimum's paths up to 16 tasks, hga's beyond) or ``no_solution``.
    seed
        ignored: the method is deterministic.
    """
    del seed
    t0 = time.perf_counter()
    deadline = None if time_limit is None else t0 + time_limit
    inst = instance
    stats: dict[str, Any] = {"iterations": 0, "planner_exact": 0, "milp_calls": 0}
    if inst.n_tasks > MAX_TASKS:
        return solve_priced(inst, t0, time_limit, on_progress, threads, bound_only, stats)
    if bound_only:
        return _bound_only(inst, t0, deadline, stats, on_progress)
    tours = subset_tours(inst)
    tried: list[Partition] = []
    book = PathBook(inst)
    best: Solution | None = None
    best_cost = float("inf")
    open_bound = float("inf")  # least proven bound of partitions left unresolved at the limit
    last_value = -float("inf")  # the master's last partition: every untried one costs more
    bound: float | None = None
    # the cheapest partition by dynamic programming over subsets; the set-partitioning MILP
    # is built only if the loop has to go on past it
    try:
        first = routing_optimum(inst, tours, deadline=deadline)
        pending: Partition | None = Partition(first.cost, first.subsets)
        floor = first.cost  # the cheapest partition: a bound on every solution
    except ValueError:
        pending, floor = None, float("inf")
    except TimeoutError:  # not even the cheapest partition in time: a quick plan, no proof
        return _out_of_time(inst, t0, stats, on_progress)
    master: Master | None = None
    while True:
        if best_cost <= floor + TOL * max(1.0, floor):
            bound = floor  # the incumbent meets the routing relaxation itself
            break
        if pending is not None:
            p: Partition | None = pending
            pending = None
        else:
            if master is None:
                master = Master(inst, threads=threads, tours=tours)
                for done in tried:
                    master.exclude(done)
            left = None if deadline is None else max(0.0, deadline - time.perf_counter())
            p = master.next(time_limit=left)
            if p is None and master.timed_out:
                bound = min(max(master.last_bound, last_value), open_bound, best_cost)
                break
            if p is None and master.failed is not None:
                # no claim from HiGHS: what the partitions returned so far prove
                bound = min(last_value, open_bound, best_cost)
                stats["message"] = (f"the master MILP stopped with HiGHS status "
                                    f"{master.failed!r}; the bound is what the partitions "
                                    "tried so far prove")
                break
        stats["iterations"] += 1
        if p is None:  # proven by the master: every partition tried
            bound = min(best_cost, open_bound)
            break
        last_value = max(last_value, p.value)
        if p.value >= best_cost - TOL * max(1.0, best_cost):
            bound = min(p.value, open_bound, best_cost)
            break
        if deadline is not None and time.perf_counter() > deadline and best is not None:
            bound = min(p.value, open_bound)
            break  # (without a plan yet, P's planner still runs: quick, and then a plan)
        sol, exact_value, lower = _subproblem(inst, tours[1], book, p, best_cost, deadline,
                                              stats, threads, log)
        if sol is not None and float(sol.objective or 0) < best_cost - 1e-9:
            best, best_cost = sol, float(sol.objective or 0)
            if on_progress is not None:
                on_progress(Progress(step=stats["iterations"], best=best_cost,
                                     robots=best.robots_used, collisions=best.collisions,
                                     plan=_constant(best)))
        if not exact_value:
            open_bound = min(open_bound, lower)  # P may still hide something down to ``lower``
        tried.append(p)
        if master is not None:
            master.exclude(p)
    runtime = time.perf_counter() - t0
    stats["master_columns"] = None if master is None else len(master.columns)
    if np.isfinite(floor):  # the routing relaxation bounds everything, whatever else is known
        bound = floor if bound is None or not np.isfinite(bound) else max(bound, floor)
    if best is None:
        proven = not np.isfinite(floor)  # no partition at all within battery and fleet
        bound = None if bound is None or not np.isfinite(bound) else bound
        return Solution(inst.name, "exact", Status.INFEASIBLE if proven else Status.NO_SOLUTION,
                        bound=bound, runtime_s=runtime, stats=stats)
    if bound is None or not np.isfinite(bound):
        bound = simple_bound(inst)
    bound = min(bound, best_cost)
    status, proof = Status.FEASIBLE, None
    if best_cost - bound <= TOL * max(1.0, best_cost):
        # the enumeration's argument, also when its first partition (the routing relaxation's
        # optimum) already settles it: stats["meets_routing_bound"] says which
        status, proof = Status.OPTIMAL, "decomposition"
        stats["meets_routing_bound"] = bool(best_cost <= floor + TOL * max(1.0, floor))
    best.status, best.bound, best.runtime_s, best.stats = status, bound, runtime, stats
    best.method, best.proof = "exact", proof
    return best


def _constant(sol: Solution) -> Callable[[], Solution]:
    """``Progress.plan`` for a plan already validated."""
    return lambda: sol


def _subproblem(inst: Instance, table: np.ndarray, book: PathBook, p: Partition,
                incumbent: float, deadline: float | None, stats: dict[str, Any],
                threads: int | None, log: bool) -> tuple[Solution | None, bool, float]:
    """(best solution found for P, whether P's value is now known exactly, P's lower bound)."""
    orders = [order_of(inst, table, s) for s in p.subsets]
    planned = planned_solution(inst, orders, "exact", book)
    cost = float(planned.objective or 0)
    if cost <= p.value + TOL * max(1.0, p.value):
        stats["planner_exact"] += 1
        return planned, True, cost
    settled = _settle(inst, p, orders, min(incumbent, cost), deadline, stats)
    if settled is not None:
        sol, _ = settled
        if sol is not None:
            return sol, True, float(sol.objective or 0)
        return planned, True, min(incumbent, cost)
    # the restricted MILP: the same robots and tasks; orders, paths and collisions free
    tasks = [frozenset(j - 1 for j in r) for r in orders]
    cutoff = min(incumbent, cost) + TOL * max(1.0, min(incumbent, cost))
    opts = milp.Options()
    size = estimate(inst, options=opts, assignment=tasks, cutoff=True, floor=True)
    left = None if deadline is None else deadline - time.perf_counter()
    need = size.prepare_seconds("highspy") + size.overrun_seconds("highspy")
    if size.columns > MAX_SUBPROBLEM_COLUMNS or (left is not None and need > left):
        stats["milp_skipped"] = stats.get("milp_skipped", 0) + 1
        return planned, False, p.value
    try:
        model = build(inst, options=opts, assignment=tasks, cutoff=cutoff, floor=p.value,
                      deadline=deadline)
    except OutOfTime:
        stats["milp_skipped"] = stats.get("milp_skipped", 0) + 1
        return planned, False, p.value
    start = start_vector(model, planned, ordered=True) if cost <= cutoff else None
    highs_deadline = None if deadline is None else deadline - size.overrun_seconds("highspy")
    raw = solve_model(model, backend="highspy", deadline=highs_deadline, threads=threads,
                      log=log, start=start)
    stats["milp_calls"] += 1
    status, x, bound = raw["status"], raw["x"], raw["bound"]
    if status == Status.OPTIMAL and x is not None:
        sol = certify(inst, Solution(inst.name, "exact", Status.FEASIBLE,
                                     extract(model, x)))
        return sol, True, float(sol.objective or 0)
    if status == Status.INFEASIBLE:  # nothing for P at or below the cutoff
        return planned, True, cutoff
    lower = max(p.value, bound if bound is not None else p.value)
    if status == Status.FEASIBLE and x is not None:
        sol = certify(inst, Solution(inst.name, "exact", Status.FEASIBLE, extract(model, x)))
        if float(sol.objective or 0) < cost:
            return sol, False, lower
    return planned, False, lower


def _settle(inst: Instance, p: Partition, orders: list[list[int]], cutoff: float,
            deadline: float | None, stats: dict[str, Any]
            ) -> tuple[Solution | None, bool] | None:
    """The partition's collision sub-problem by conflict-based search (:mod:`exact.cbs`):
    (its best plan if one costs less than ``cutoff``, else None; True), or None when the
    search gave up (then the restricted MILP is tried)."""
    if not getattr(inst, "pass_through", True):
        return None  # the low level does not model the no-pass-through rule
    try:
        _, paths, _ = settle(inst, orders, cutoff, deadline)
    except GiveUp as why:
        stats["cbs_gave_up"] = stats.get("cbs_gave_up", 0) + 1
        stats.setdefault("cbs_why", str(why))
        return None
    stats["cbs_calls"] = stats.get("cbs_calls", 0) + 1
    if paths is None:
        return None, True
    cell_routes = [[inst.tasks[j - 1] for j in _served(inst, path, r)]
                   for path, r in zip(paths, orders, strict=True)]
    sol = certify(inst, Solution(inst.name, "exact", Status.FEASIBLE, [
        Route(tuple(c), tuple(q)) for c, q in zip(cell_routes, paths, strict=True)]))
    return sol, True


def _served(inst: Instance, path: list[int], tasks: list[int]) -> list[int]:
    """The order in which a path serves its tasks (points): where it first stays s steps."""
    s = inst.service_time
    cell_of = {inst.tasks[j - 1]: j for j in tasks}
    order: list[int] = []
    t = 0
    while t < len(path):
        j = cell_of.get(path[t])
        if j is not None and j not in order and path[t: t + s + 1] == [path[t]] * (s + 1):
            order.append(j)
            t += s + 1 if s else 1
            continue
        t += 1
    return order


def _out_of_time(inst: Instance, t0: float, stats: dict[str, Any],
                 on_progress: OnProgress | None) -> Solution:
    """The time ran out in the routing relaxation: nearest-neighbour tours along shortest
    legs (planned where they collide), with the simple count bound."""
    stats["message"] = ("the time limit ran out in the routing relaxation: the plan is the "
                        "nearest-neighbour tours', the bound a simple count")
    bound = simple_bound(inst)
    sol = routing_incumbent(inst)
    runtime = time.perf_counter() - t0
    if sol is None:
        return Solution(inst.name, "exact", Status.NO_SOLUTION, bound=bound, runtime_s=runtime,
                        stats=stats)
    sol.method, sol.status = "exact", Status.FEASIBLE
    sol.bound, sol.runtime_s, sol.stats = min(bound, float(sol.objective or 0)), runtime, stats
    if on_progress is not None:
        on_progress(Progress(step=0, best=sol.objective, robots=sol.robots_used,
                             collisions=sol.collisions, plan=_constant(sol)))
    return sol


def _bound_only(inst: Instance, t0: float, deadline: float | None, stats: dict[str, Any],
                on_progress: OnProgress | None) -> Solution:
    """Up to 16 tasks the bound is the routing relaxation's optimum (subset dynamic
    programming); its partition's planned paths are the plan at hand."""
    try:
        first = routing_optimum(inst, deadline=deadline)
    except ValueError:
        stats["message"] = "bound only: no set of tours fits the battery and the fleet"
        return Solution(inst.name, "exact", Status.INFEASIBLE,
                        runtime_s=time.perf_counter() - t0, stats=stats)
    except TimeoutError:
        return _out_of_time(inst, t0, stats, on_progress)
    sol = planned_solution(inst, first.routes, "exact")
    if on_progress is not None:
        on_progress(Progress(step=0, best=sol.objective, robots=sol.robots_used,
                             collisions=sol.collisions, plan=_constant(sol)))
    stats["message"] = (f"bound only: the routing relaxation's optimum {first.cost:g} is the "
                        "proven bound; the plan is its partition's paths, not searched further")
    sol.method, sol.status, sol.proof = "exact", Status.FEASIBLE, None
    sol.bound = min(first.cost, float(sol.objective or 0))
    sol.runtime_s, sol.stats = time.perf_counter() - t0, stats
    return sol
