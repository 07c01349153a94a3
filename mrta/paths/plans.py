"""From routes to a checked plan, in either collision mode: :func:`planned_solution`, which
every method that routes first (hga, the peers, exact's leaf, milp's incumbents) calls."""

from __future__ import annotations

from collections.abc import Sequence

from mrta.clock import NEVER, Deadline, now
from mrta.instance import Instance
from mrta.paths.free import settle
from mrta.paths.loosen import MAX_GROWTH, first_caps, loosen, stuck_robots, tighten, turned
from mrta.paths.planner import plan_all, total_collisions
from mrta.paths.routes import PathBook, Routes
from mrta.paths.stagger import stagger
from mrta.solution import Route, Solution, Status
from mrta.validate import certify

ATTEMPT_SHARE = 0.25  # loosened_solution: share of the time left one planning attempt may take
FIRST_SHARE = 0.5  # ... or this share of what the first attempt took, where that is more


def planned_solution(inst: Instance, routes: Sequence[Sequence[int]], method: str,
                     book: PathBook | None = None, deadline: Deadline = NEVER
                     ) -> Solution | None:
    """Routes (task points 1..n, in order) along shortest legs, departures staggered where
    waits are allowed (:mod:`mrta.paths.stagger`), re-planned by the space-time planner where they
    still collide (until ``deadline``); checked by the validator (objective = its cost).

    Under ``collisions.mode = "forbid"`` the paths are made collision-free
    (:func:`mrta.paths.free.settle`), and None says that they could not be by
    ``deadline``; in penalty mode there is always a plan."""
    return _planned(inst, routes, method, book or PathBook(inst), deadline)[0]


def loosened_solution(inst: Instance, routes: Sequence[Sequence[int]], method: str,
                      book: PathBook | None = None, deadline: Deadline = NEVER,
                      last: list[Routes] | None = None) -> tuple[Solution, Routes] | None:
    """:func:`planned_solution`, and under ``collisions.mode = "forbid"``, where the paths
    keep a collision, the routes of the robots left in it loosened and planned again
    (:mod:`mrta.paths.loosen`) until they are collision-free: the plan and
    the routes it serves (other than ``routes`` where they were loosened), or None when no
    stuck route can be loosened within the fleet or ``deadline`` comes first. Each attempt
    has :data:`ATTEMPT_SHARE` of the time left, so that a hard repair leaves time to loosen,
    or :data:`FIRST_SHARE` of what the first took, where that is more; it starts from the
    previous attempt's paths of the routes that loosening left as they were (a re-planning,
    not a new one). ``last``, if given, ends holding the routes of the last attempt, for a
    caller that goes on loosening them later. Where few robots are stuck, their routes are
    first driven the other way (:func:`mrta.paths.loosen.turned`); where the loosening would
    add more than :data:`mrta.paths.loosen.MAX_GROWTH` of the robots, it gives up (None), so
    that the caller can route again with more departure slack.

    Measured on mrta-bench's random-32-32-20-400t-wait-forbid (hga, 30 s, seed 1): planning
    every attempt afresh, each in a quarter of the time left, the attempts fell to 0.1 s, too
    short for the repair, and robots with 12-37 steps of slack were loosened until the fleet
    of 40 was used up, with no plan (1 run of 3). From the last attempt's paths: plans in 2 of
    2 runs (5094 and 5386); with the floor at half the first attempt 5032 and 5036; at the
    whole of it, attempts of 3 s, and no plan by the limit."""
    book = book or PathBook(inst)
    current = [list(r) for r in routes]
    caps = first_caps(inst, current)
    kept: dict[tuple[int, ...], list[int]] = {}  # a route's paths from the last attempt
    first = 0.0  # seconds the first attempt took
    driven: set[tuple[int, ...]] = set()  # routes already driven the other way
    most = int(len(current) * (1 + MAX_GROWTH)) + 1  # robots the loosening may come to
    while True:
        started = now()
        # in penalty mode there is one attempt, and it has the whole deadline
        attempt = deadline if deadline.at is None or not inst.forbid else Deadline.within(
            min(deadline.left(), max(ATTEMPT_SHARE * deadline.left(), FIRST_SHARE * first)))
        sol, paths = _planned(inst, current, method, book, attempt, kept)
        if last is not None:
            last[:] = [current]
        if sol is not None:
            return sol, current
        if not inst.forbid or deadline.passed():
            return None
        first = first or now() - started
        kept = {tuple(r): p for r, p in zip(current, paths, strict=True)}
        stuck = stuck_robots(inst, current, paths)
        turn = turned(current, stuck, driven)
        if turn:  # few stuck: their routes driven the other way first, at no cost
            for k in turn:
                current[k] = current[k][::-1]
                driven.add(tuple(current[k]))
            continue
        tighten(inst, current, caps, stuck)
        loosened = loosen(inst, current, caps, stuck)
        if loosened is None or len(loosened[0]) > most:
            if last is not None:
                last[:] = []  # given up, not out of time: nothing to go on with
            return None  # no route can be loosened, or the routing needs more slack
        current, caps = loosened


def _planned(inst: Instance, routes: Sequence[Sequence[int]], method: str, book: PathBook,
             deadline: Deadline, start: dict[tuple[int, ...], list[int]] | None = None
             ) -> tuple[Solution | None, list[list[int]]]:
    """:func:`planned_solution`'s plan (None under forbid where a collision is left) and the
    paths with the fewest collisions reached; a route in ``start`` starts from its paths
    there, the others from their shortest legs."""
    cells = [[inst.tasks[j - 1] for j in r] for r in routes]
    start = start or {}
    paths = [list(start.get(tuple(r)) or book.path(r)) for r in routes]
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
