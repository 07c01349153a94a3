"""What the peers share: the routing relaxation in integers, the time budget, the paths and
the checks around an external routing solver.

A peer is one function that searches the relaxation (:class:`Relaxation`) until a deadline
and returns its best routing (:class:`Routing`); :func:`solve_relaxation` does the rest, the
same way for every peer:

1. the budget: the routing search may run until ``mrta.clock.ROUTING_END`` of ``time_limit``
   (counted from the call, so building the model counts); the paths get the rest;
2. the routes' cell paths: shortest legs first (checked by the validator: a plan exists from
   here on), then the robots in collision, most collisions first, are re-planned one at a
   time against all the others by the core's :func:`mrta.paths.plans.planned_solution` (which
   first staggers departures where waits are allowed), until none
   collides or the deadline comes (a re-planning is started only when the previous one's
   duration still fits); under ``collisions.mode = "forbid"`` the routes of robots left in a
   collision are loosened (:func:`mrta.paths.plans.loosened_solution`), as hga's are;
3. the validator certifies the final plan (status ``feasible``, never ``optimal``: a peer
   proves nothing).

"""

from __future__ import annotations

import importlib
from collections.abc import Callable
from dataclasses import dataclass, field
from types import ModuleType
from typing import Any

import numpy as np

from mrta.clock import FORBID_ROUTING_END, ROUTING_END, Budget, Deadline, now
from mrta.errors import MrtaError, check_time_limit
from mrta.instance import Instance
from mrta.paths.costs import IntegerCosts, absent_arcs, arc_lengths, integer_costs
from mrta.paths.planner import total_collisions
from mrta.paths.plans import loosened_solution
from mrta.paths.routes import PathBook, routing_cost, staircase
from mrta.progress import OnProgress, Progress
from mrta.solution import Route, Solution, Status
from mrta.validate import certify

DEFAULT_TIME_LIMIT = 10.0  # seconds, when the caller gives none


def require(module: str, method: str) -> ModuleType:
    """Import an optional solver, or raise one line naming the extra that installs it."""
    try:
        return importlib.import_module(module)
    except ImportError:
        raise MrtaError(f"method {method} needs the optional extra 'peers': "
                        "pip install -e '.[peers]'") from None


@dataclass(frozen=True)
class Relaxation:
    """The routing relaxation in integers (nodes: 0 the depot, 1..n the tasks).

    ``lengths[i, j]`` is the moves from node i to node j (``ABSENT_ARC`` where ``absent``);
    a route takes its moves plus ``service`` per task and at most ``battery`` steps
    (:func:`mrta.paths.routes.route_time`); a used route costs ``costs.fixed`` plus
    ``costs.distance`` per move, in units of ``1 / costs.scale``.
    """

    lengths: np.ndarray
    absent: np.ndarray
    service: int
    battery: int
    fleet: int
    costs: IntegerCosts
    stagger: int = 0  # W > 0: vehicle k's battery is battery - ceil(k / W)
    routing_share: float = ROUTING_END  # of the budget, when the routing search must end

    @classmethod
    def of(cls, instance: Instance, stagger: int = 0) -> Relaxation:
        share = FORBID_ROUTING_END if instance.forbid else ROUTING_END
        return cls(arc_lengths(instance), absent_arcs(instance), int(instance.service_time),
                   int(instance.battery), int(instance.robots), integer_costs(instance),
                   stagger, share)

    def caps(self) -> np.ndarray:
        """Each vehicle's battery, most first: all the battery, or with ``stagger`` = W the
        staircase of hga's option of that name (vehicle k ends ceil(k / W) steps before it), so
        that robots can leave the depot one after another; never below 1."""
        return np.maximum(1, staircase(self.battery, self.fleet, self.stagger))

    @property
    def n_tasks(self) -> int:
        return len(self.lengths) - 1

    def durations(self) -> np.ndarray:
        """Steps of arc (i, j) including the service at i: moves plus service, the time a
        route spends from arriving at i to arriving at j (the depot serves nothing)."""
        service = np.full(len(self.lengths), self.service, dtype=np.int64)
        service[0] = 0
        return self.lengths + service[:, None]


@dataclass
class Routing:
    """A peer's answer: its best routes (task nodes, in order; empty routes left out), its
    own objective (scaled integers; None when it found no feasible routing), and how it went."""

    routes: list[list[int]]
    objective: int | None
    first_feasible_s: float | None = None  # seconds from the call to the first feasible one
    stats: dict[str, Any] = field(default_factory=dict)


def routing_end(budget: Budget, relax: Relaxation | None = None) -> Deadline:
    """When a peer's routing search must be done: the paths get the rest of the budget
    (more of it under ``collisions.mode = "forbid"``: ``relax.routing_share``)."""
    return budget.share(ROUTING_END if relax is None else relax.routing_share)


Search = Callable[[Relaxation, Budget, "Reporter", int], Routing]


class Reporter:
    """Tells ``on_progress`` of each better routing a peer finds; its ``plan`` builds the
    checked plan along the shortest legs on demand, so an interrupted run can still write it."""

    def __init__(self, instance: Instance, method: str, seed: int, book: PathBook,
                 on_progress: OnProgress | None):
        self.instance, self.method, self.seed, self.book = instance, method, seed, book
        self.on_progress = on_progress

    @property
    def active(self) -> bool:
        """Whether anyone listens (a peer extracts routes mid-search only then). Under
        ``collisions.mode = "forbid"`` nobody does: routes along shortest legs may collide, so
        they are no plan; the plan is reported once its paths are collision-free."""
        return self.on_progress is not None and not self.instance.forbid

    def __call__(self, step: int, routes: list[list[int]], objective: int,
                 costs: IntegerCosts) -> None:
        if self.on_progress is None or self.instance.forbid:  # not self.active
            return
        frozen = [list(r) for r in routes if r]
        self.on_progress(Progress(step, costs.unscaled(objective), robots=len(frozen),
                                  plan=lambda: self.legs(frozen)))

    def legs(self, routes: list[list[int]]) -> Solution:
        """The routes along their shortest legs, certified."""
        return certify(self.instance, Solution(
            self.instance.name, self.method, Status.FEASIBLE,
            [Route(tuple(self.instance.tasks[j - 1] for j in r), tuple(self.book.path(r)))
             for r in routes], seed=self.seed))


def check_budget(time_limit: float | None) -> float:
    """The peer's budget in seconds: ``time_limit`` checked as the registry checks it (a peer
    may be called directly), or :data:`DEFAULT_TIME_LIMIT` for None. A huge finite limit is
    kept as it is (the clock holds it as a float); each peer bounds what its solver takes."""
    limit = check_time_limit(time_limit)
    return DEFAULT_TIME_LIMIT if limit is None else limit


# Under collisions.mode = "forbid" the routing leaves departure slack as hga's does (its option
# ``stagger``, default 3 there): routes that end on the battery cannot wait for one another.
# Where the paths still cannot be made collision-free, the slack is raised (W = 2, then 1) and
# the routing searched again in the time left; the peers are the yardstick, so they get hga's
# treatment (mrta.heuristics.hga.FORBID_STAGGER, _with_more_slack).
FORBID_SLACK = (3, 2, 1)


def solve_relaxation(instance: Instance, *, method: str, needs: str, seed: int,
                     time_limit: float | None, on_progress: OnProgress | None,
                     search: Search) -> Solution:
    """Route with ``search`` on the relaxation, then plan the paths and certify (module doc);
    under ``collisions.mode = "forbid"`` with more departure slack until the paths are
    collision-free (:data:`FORBID_SLACK`), or ``no_solution``.

    ``needs`` is the solver's module, imported (or refused, naming the extra) inside the budget.
    """
    budget = Budget.starting_now(check_budget(time_limit))
    require(needs, method)
    if not instance.forbid:
        return _route_and_plan(instance, method, seed, budget, on_progress, search, 0)
    tried: list[str] = []
    sol: Solution | None = None
    best: Solution | None = None
    for width in FORBID_SLACK:
        left = budget.deadline.left()
        if left <= 0:
            break
        # each attempt has the time left: routing to ROUTING_END of it, then the paths
        sol = _route_and_plan(instance, method, seed, Budget.starting_now(left), on_progress,
                              search, width)
        tried.append(f"W = {width}")
        if sol.status.has_solution and (best is None or float(sol.objective or 0)
                                        < float(best.objective or 0) - 1e-9):
            best = sol
        if sol.stats.get("routing_cost") is None:
            break  # no routing in the time left
        if sol.status.has_solution and not sol.stats.get("loosened_cost"):
            break  # collision-free as routed: more slack would only cost
        # no plan, or one the loosening made dearer (a robot more, most often): more slack,
        # the cheapest plan kept, as hga does
    sol = best or sol
    if sol is None:
        return Solution(instance.name, method, Status.NO_SOLUTION, seed=seed,
                        runtime_s=budget.elapsed(),
                        stats={"message": "the time limit ran out before any routing"})
    sol.runtime_s = budget.elapsed()
    sol.stats["forbid_slack"] = ", ".join(tried)
    if not sol.status.has_solution and "message" not in sol.stats:
        sol.stats["message"] = ("no collision-free plan found: the paths of the routes kept a "
                                f"collision with departure slack {' and '.join(tried)}")
    return sol


def _route_and_plan(instance: Instance, method: str, seed: int, budget: Budget,
                    on_progress: OnProgress | None, search: Search, stagger: int) -> Solution:
    """One routing search (with departure slack ``stagger``) and its paths."""
    relax = Relaxation.of(instance, stagger)
    book = PathBook(instance)
    report = Reporter(instance, method, seed, book, on_progress)
    routing = search(relax, budget, report, seed)
    routing_s = budget.elapsed()
    stats: dict[str, Any] = {
        "routing_cost": (None if routing.objective is None
                         else relax.costs.unscaled(routing.objective)),
        "routing_s": routing_s, "first_feasible_s": routing.first_feasible_s,
        "cost_scale": relax.costs.scale, "time_limit": budget.limit, **routing.stats}
    if routing.objective is None:
        return Solution(instance.name, method, Status.NO_SOLUTION, seed=seed,
                        runtime_s=budget.elapsed(), stats=stats)
    routes = [list(r) for r in routing.routes if r]
    stats["routing_robots"] = len(routes)
    served = sorted(j for r in routes for j in r)
    if served != list(range(1, instance.n_tasks + 1)) or len(routes) > instance.robots:
        raise RuntimeError(f"internal: {method} returned routes that do not serve every task "
                           f"once with at most {instance.robots} robots: {routes}")
    legs = [book.path(r) for r in routes]
    stats["legs_collisions"] = total_collisions(instance, legs)
    if report.active and on_progress is not None:
        shortest = report.legs(routes)
        on_progress(Progress(int(stats.get("iterations", 0)), shortest.objective,
                             robots=shortest.robots_used, collisions=shortest.collisions,
                             plan=lambda: shortest))
    started = now()
    # forbid: the routes of robots left in a collision are loosened, as hga's are
    got = loosened_solution(instance, routes, method, book, deadline=budget.deadline)
    stats["planning_s"] = now() - started
    if got is None:  # forbid: no collision-free paths for these routes, loosened or not
        return Solution(instance.name, method, Status.NO_SOLUTION, seed=seed,
                        runtime_s=budget.elapsed(), stats=stats)
    sol, kept = got
    if kept != routes:
        # routes changed, and robots added
        stats["loosened"] = (sum(a != b for a, b in zip(kept, routes, strict=False))
                             + len(kept) - len(routes))
        stats["loosened_cost"] = routing_cost(instance, kept) - routing_cost(instance, routes)
        legs = [book.path(r) for r in kept]
    sol.seed = seed
    replanned = sum(list(r.path) != q for r, q in zip(sol.routes, legs, strict=True))
    stats["replanned"] = replanned
    sol.stats = stats
    sol.runtime_s = budget.elapsed()
    if on_progress is not None and (replanned or instance.forbid):
        on_progress(Progress(int(stats.get("iterations", 0)), sol.objective,
                             robots=sol.robots_used, collisions=sol.collisions,
                             plan=lambda: sol))
    return sol
