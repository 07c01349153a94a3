"""From routes to a checked plan, in either collision mode: :func:`planned_solution`, which
every method that routes first (hga, the peers, exact's leaf, milp's incumbents) calls."""

from __future__ import annotations

from collections.abc import Sequence

from mrta.clock import NEVER, Deadline
from mrta.instance import Instance
from mrta.paths.free import settle
from mrta.paths.loosen import first_caps, loosen, stuck_robots, tighten
from mrta.paths.planner import plan_all, total_collisions
from mrta.paths.routes import PathBook, Routes
from mrta.paths.stagger import stagger
from mrta.solution import Route, Solution, Status
from mrta.validate import certify

ATTEMPT_SHARE = 0.25  # loosened_solution: share of the time left one planning attempt may take


def planned_solution(inst: Instance, routes: Sequence[Sequence[int]], method: str,
                     book: PathBook | None = None, deadline: Deadline = NEVER
                     ) -> Solution | None:
    """Routes (task points 1..n, in order) along shortest legs, departures staggered where
    waits are allowed (:mod:`mrta.paths.stagger`), re-planned by the space-time planner where they
    still collide (until ``deadline``); checked by the validator (objective = its cost).

    Under ``collisions.mode = "forbid"`` the paths are made collision-free
    (:func:`mrta.paths.free.collision_free`), and None says that they could not be by
    ``deadline``; in penalty mode there is always a plan."""
    return _planned(inst, routes, method, book or PathBook(inst), deadline)[0]


def loosened_solution(inst: Instance, routes: Sequence[Sequence[int]], method: str,
                      book: PathBook | None = None, deadline: Deadline = NEVER
                      ) -> tuple[Solution, Routes] | None:
    """:func:`planned_solution`, and under ``collisions.mode = "forbid"``, where the paths
    keep a collision, the routes of the robots left in it loosened and planned again
    (:mod:`mrta.paths.loosen`) until they are collision-free: the plan and
    the routes it serves (other than ``routes`` where they were loosened), or None when no
    stuck route can be loosened within the fleet or ``deadline`` comes first. Each attempt
    has at most :data:`ATTEMPT_SHARE` of the time left, so that a hard repair leaves time to
    loosen."""
    book = book or PathBook(inst)
    current = [list(r) for r in routes]
    caps = first_caps(inst, current)
    while True:
        attempt = deadline if deadline.at is None else Deadline.within(
            ATTEMPT_SHARE * deadline.left())
        sol, paths = _planned(inst, current, method, book, attempt)
        if sol is not None:
            return sol, current
        if not inst.forbid or deadline.passed():
            return None
        stuck = stuck_robots(inst, current, paths)
        tighten(inst, current, caps, stuck)
        loosened = loosen(inst, current, caps, stuck)
        if loosened is None:
            return None
        current, caps = loosened


def _planned(inst: Instance, routes: Sequence[Sequence[int]], method: str, book: PathBook,
             deadline: Deadline) -> tuple[Solution | None, list[list[int]]]:
    """:func:`planned_solution`'s plan (None under forbid where a collision is left) and the
    paths with the fewest collisions reached."""
    cells = [[inst.tasks[j - 1] for j in r] for r in routes]
    paths = [book.path(r) for r in routes]
    if inst.forbid:
        paths = settle(inst, cells, paths, deadline)
        if total_collisions(inst, paths):
            return None, paths
    elif total_collisions(inst, paths):
        paths = stagger(inst, paths)  # waits at the depot first: free, and cheap to find
    if total_collisions(inst, paths):
        paths = plan_all(inst, cells, paths, deadline=deadline)
    return certify(inst, Solution(inst.name, method, Status.FEASIBLE, [
        Route(tuple(c), tuple(q)) for c, q in zip(cells, paths, strict=True)])), paths
