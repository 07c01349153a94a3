"""The one leaf of exact: the collision sub-problem of one partition of the tasks into robot
routes, settled as far as its limits allow (docs/exact.md argues each claim).

1. The space-time planner (:func:`mrta.paths.plans.planned_solution`): if its plan costs the
   partition's routing value, that is the partition's exact value. Under
   ``collisions.mode = "forbid"`` it may find no collision-free paths (no plan, no proof).
2. Conflict-based search (:mod:`exact.cbs`): the partition's exact value, or the proof that
   nothing of it is cheaper than the cutoff (the incumbent, or the planner's plan); under
   forbid, with no cutoff, the proof that no collision-free plan of the partition exists
   (its value is then infinite: a no-good for the routing master).
3. Where the search gives up (too many task orders or nodes, or the no-pass-through rule it
   does not model): the time-expanded MILP restricted to the partition's robots and tasks
   (orders, paths, waits and collisions free), with the cutoff and the routing value as floor,
   if its size and the time left allow it.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

from mrta import milp
from mrta.clock import Deadline, OutOfTime
from mrta.exact.cbs import GiveUp, settle
from mrta.instance import Instance
from mrta.milp import build, extract, solve_model, start_vector
from mrta.milp.model import estimate
from mrta.paths.plans import planned_solution
from mrta.paths.routes import PathBook
from mrta.solution import Route, Solution, Status, at_most, tol
from mrta.validate import certify

# HiGHS does not watch the clock in every phase; past this many columns a restricted MILP can
# overrun the time limit by minutes, so such a partition is left unresolved (bound: its value)
MAX_SUBPROBLEM_COLUMNS = 150_000


@dataclass(frozen=True, slots=True)
class Settled:
    """What the leaf knows of one partition."""

    plan: Solution | None  # the best certified plan it found for the partition
    exact: bool  # the partition's value is known: ``lower`` (or nothing of it beats the cutoff)
    lower: float  # no plan of the partition costs less


def settle_partition(inst: Instance, routes: Sequence[Sequence[int]], value: float,
                     incumbent: float, deadline: Deadline, stats: dict[str, Any], *,
                     book: PathBook | None = None, search: bool = True,
                     threads: int | None = None, log: bool = False) -> Settled:
    """Settle the partition ``routes`` (task points 1..n) of routing value ``value`` against
    the plan at hand (``incumbent``, its cost): planner, conflict-based search, restricted MILP.
    ``search`` False stops after the planner (bound only). ``stats`` counts what ran."""
    planned = planned_solution(inst, routes, "exact", book, deadline=deadline)
    # forbid mode: None when the planner left a collision (no plan yet, not a proof)
    cost = math.inf if planned is None else float(planned.objective or 0)
    if planned is not None and at_most(cost, value):
        stats["planner_exact"] = stats.get("planner_exact", 0) + 1
        return Settled(planned, True, cost)
    if not search or deadline.passed():  # the partition keeps its routing value as its bound
        return Settled(planned, False, value)
    cutoff = min(incumbent, cost)
    lower = [value]  # what the search's rounds have proven: nothing of the partition below
    try:
        found = _by_search(inst, routes, planned, cutoff, deadline, stats, lower)
    except OutOfTime:
        stats["cbs_out_of_time"] = stats.get("cbs_out_of_time", 0) + 1
        return Settled(planned, False, max(lower))
    if found is not None:
        return found
    # the search gave up: what its finished rounds proved stays the partition's floor
    return _by_milp(inst, routes, max(lower), planned, cutoff, deadline, stats, threads, log)


def _by_search(inst: Instance, routes: Sequence[Sequence[int]], planned: Solution | None,
               cutoff: float, deadline: Deadline, stats: dict[str, Any],
               lower: list[float]) -> Settled | None:
    """Conflict-based search (:mod:`exact.cbs`), or None when it gives up; ``lower`` gets
    each value below which its rounds have proven nothing of the partition."""
    if not inst.pass_through:
        stats["cbs_skipped"] = stats.get("cbs_skipped", 0) + 1
        stats.setdefault("cbs_why", "the low level does not model the no-pass-through rule")
        return None
    try:
        _, paths, _ = settle(inst, routes, cutoff, deadline, proven=lower.append)
    except GiveUp as why:
        stats["cbs_gave_up"] = stats.get("cbs_gave_up", 0) + 1
        stats.setdefault("cbs_why", str(why))
        return None
    stats["cbs_calls"] = stats.get("cbs_calls", 0) + 1
    if paths is None:  # nothing of the partition below the cutoff
        return Settled(planned, True, cutoff)
    sol = certified_plan(inst, routes, paths)
    return Settled(sol, True, float(sol.objective or 0))


def _by_milp(inst: Instance, routes: Sequence[Sequence[int]], value: float,
             planned: Solution | None, cutoff: float, deadline: Deadline, stats: dict[str, Any],
             threads: int | None, log: bool) -> Settled:
    """The time-expanded MILP restricted to the partition: the same robots and tasks; orders,
    paths and collisions free; the cutoff and the routing value as rows."""
    tasks = [frozenset(j - 1 for j in r) for r in routes]
    cost = math.inf if planned is None else float(planned.objective or 0)
    limit = cutoff + tol(cutoff) if math.isfinite(cutoff) else None
    opts = milp.Options()
    size = estimate(inst, options=opts, assignment=tasks, cutoff=limit is not None, floor=True)
    need = size.prepare_seconds("highspy") + size.overrun_seconds("highspy")
    if size.columns > MAX_SUBPROBLEM_COLUMNS or need > deadline.left():
        stats["milp_skipped"] = stats.get("milp_skipped", 0) + 1
        return Settled(planned, False, value)
    try:
        model = build(inst, options=opts, assignment=tasks, cutoff=limit, floor=value,
                      deadline=deadline)
    except OutOfTime:
        stats["milp_skipped"] = stats.get("milp_skipped", 0) + 1
        return Settled(planned, False, value)
    start = (start_vector(model, planned, ordered=True)
             if planned is not None and (limit is None or cost <= limit) else None)
    highs_deadline = deadline.sooner(size.overrun_seconds("highspy"))
    raw = solve_model(model, backend="highspy", deadline=highs_deadline, threads=threads,
                      log=log, start=start)
    stats["milp_calls"] = stats.get("milp_calls", 0) + 1
    status, x, bound = raw["status"], raw["x"], raw["bound"]
    if status == Status.OPTIMAL and x is not None:
        sol = certify(inst, Solution(inst.name, "exact", Status.FEASIBLE, extract(model, x)))
        return Settled(sol, True, float(sol.objective or 0))
    if status == Status.INFEASIBLE:  # nothing of the partition at or below the cutoff
        return Settled(planned, True, cutoff)
    lower = max(value, bound if bound is not None else value)
    if status == Status.FEASIBLE and x is not None:
        sol = certify(inst, Solution(inst.name, "exact", Status.FEASIBLE, extract(model, x)))
        if float(sol.objective or 0) < cost:  # forbid: any plan beats no plan
            return Settled(sol, False, lower)
    return Settled(planned, False, lower)


def certified_plan(inst: Instance, routes: Sequence[Sequence[int]],
                   paths: Sequence[Sequence[int]]) -> Solution:
    """Paths (cells from t = 0, one per route of task points) as a validated plan, each
    route's tasks in the order its path serves them."""
    cells = [[inst.tasks[j - 1] for j in served_order(inst, p, r)]
             for p, r in zip(paths, routes, strict=True)]
    return certify(inst, Solution(inst.name, "exact", Status.FEASIBLE, [
        Route(tuple(c), tuple(q)) for c, q in zip(cells, paths, strict=True)]))


def served_order(inst: Instance, path: Sequence[int], tasks: Sequence[int]) -> list[int]:
    """The order in which a path serves its tasks (points): where it first stays s steps."""
    s = inst.service_time
    cell_of = {inst.tasks[j - 1]: j for j in tasks}
    path = list(path)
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
