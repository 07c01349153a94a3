"""A hybrid genetic algorithm: the paper's encoding, with the ideas of the best vehicle-routing
heuristics (giant tour, optimal split, local search, population management) and
collision-aware path planning.

- decoding: the optimal split of the permutation into routes under the battery, the fleet and
  the fixed cost (Prins 2004), instead of the greedy cut;
- local search on the decoded routes (relocate, swap, 2-opt, 2-opt* over each task's 20
  nearest, priced in O(1), compiled: :mod:`mrta.heuristics.granular`), written back into the
  chromosome (Lamarckian); it may cross routings over the battery at an adaptive cost per step
  over it, and repairs them (HGS's penalised infeasibility);
- anytime: the split of the nearest-neighbour tour is the first individual, reported at once;
  with a time limit (60 s by the registry's default) the budget is the stop, or the patience;
- population management: duplicate routings are replaced by fresh random individuals;
- intensification: the GA has the first tenth of the search time (``GA_SHARE``), or less
  when its patience ends it; the GA's best routing then goes to the iterated local search of
  :mod:`mrta.heuristics.ils` (remove a cluster of tasks or a route, reinsert, search around,
  late acceptance) for the rest of it, or until its patience. Measured at 30 s on
  warehouse-10-20-10-2-1 with 400 tasks (seed 1): the GA alone ended at a routing cost of
  14138, the iterated local search alone, from the nearest-neighbour split, at 13342-13462
  (two seeds). On random-32-32-20 with 200 tasks (30 s, two instances), a quarter of the time
  for the GA left its 9-robot routings (1674, 1666) to the local search; a tenth, 8 robots
  (1596, 1594; PyVRP at 60 s: 1668, 1664, with 9);
- paths: the most promising routings (the local search's first) get collision-aware paths
  from the space-time planner (equal-length alternatives, waits where allowed, detours where
  they pay); the penalty is paid only for the collisions that remain, and the cheapest plan
  by the full objective is returned.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np

from mrta.clock import FORBID_ROUTING_END, PLANNING_END, ROUTING_END, Budget, Deadline, now
from mrta.heuristics.ga import PaperEvaluator, progress_reporter, to_solution, with_overrides
from mrta.heuristics.ils import perturbed
from mrta.heuristics.local_search import LocalSearch
from mrta.heuristics.search import GAParams, GeneticSearch, Individual
from mrta.instance import Instance
from mrta.paths.plans import loosened_solution, planned_solution
from mrta.paths.routes import PathBook, Routes, optimal_split, route_time, routing_cost
from mrta.progress import OnProgress, Progress
from mrta.solution import Solution
from mrta.stop import MaxGenerations, NoImprovement, Stop

# The budget's shares, ROUTING_END (the routing search is done) and PLANNING_END (the
# collision-aware paths are done), are mrta.clock's, with every other solver's.
GA_SHARE = 0.1  # share of the search time for the GA; the iterated local search has the rest
# The option ``reserve``: the routing keeps that share of each robot's battery free where it
# can, at RESERVE_WEIGHT x the distance cost per step taken of it, for the staggered departures
# and the planner's waits. Off by default, since the objective prices a collision at the
# penalty only: on warehouse-10-20-10-2-1 with 400 tasks (60 s) reserve=0.1 left 13 collisions
# where 95 remained, for 5% more routing cost (14950 against 14224) and a dearer plan.
RESERVE_WEIGHT = 2.0
# The option ``stagger`` = W: the robots' batteries form a staircase (the k-th longest route
# ends ceil(k / W) steps before the battery, in the split and the local searches), so that robots
# can leave the depot one after another. Off by default for the same reason: measured on the
# same instance (40 s, seed 1, 25 robots used without it; the GA alone, before mrta.heuristics.ils),
# W = 8 left 11 collisions of 65 for 3.8% more cost (14771 against 14235), W = 2 one for 12%
# more, W = 1 none for 33% more (34 robots). Under the paper's prices a collision (0.6) costs
# less than one move (2), so neither a detour nor a shorter route pays for itself; the plan
# with collisions is the cheaper one.


# Under collisions.mode = "forbid" the routing leaves departure slack by default (the option
# ``stagger`` = 3), since a route that ends on the battery cannot wait for another robot.
# Measured on warehouse-10-20-10-2-1 with 200 tasks (seed 1, 20 s): without it the routes of 13
# of 14 robots ended within 10 steps of the battery and their paths could not be made
# collision-free; with W = 2 (routing 4% dearer) they were, in 7 s. W = 3 leaves less (its
# depot, on an 8-connected grid, has three cells towards the shelves), and where its routing
# cannot be made collision-free without a robot more, the routing gets more slack (below).
# Measured with the retry (seed 1, 60 s, tuned there): at 200 tasks 8450-8472 in four runs
# (W = 2: 8612-8702 in seven), with 15 robots against 14 in the relaxation; at 400 tasks the
# local routing had 25 robots (14406-14564) against 26 at W = 2, and ended at 14440-15048 in
# runs with the turning of mrta.paths.loosen, against 14916-15032 at W = 2; at W = 4 and W = 8
# the routings (25 and 24 robots, 14414 and 13934) were loosened into 29 and 28 robots.
FORBID_STAGGER = 3
# ... but the GA, whose best routing is made collision-free at once as the first plan, keeps
# W = 2: at W = 3 that plan needed loosening at 1000 tasks (warehouse-20-40-10-2-2, seed 1),
# 21 s of the local search's 54 (python benchmarks/forbid.py at ed35172: hga 26652, its first
# plan at 7.0 s), where at W = 2 it most often came in 1 s as routed.
FORBID_EARLY_STAGGER = 2
# Where the local search's routing gives no plan, or only a loosened one (a robot more, most
# often), it is searched again with more slack, W = 3, 2, 1, each for this share of the time
# left: at 0.25, 5 s at 400 tasks, too short to come back within the new staircase.
RESLACK_SHARE = 0.5
# a planned routing: (cost, routes, paths, the routing it was made from before any loosening)
Planned = tuple[float, Routes, list[list[int]], Routes]


def hga_params() -> GAParams:
    """The hybrid GA's defaults: a smaller population, since each individual is locally optimal."""
    return GAParams(population=20, generations=60, mutation="inversion", mutation_rate=0.3,
                    elite=2)


@dataclass
class HybridEvaluator:
    """Split, local search, score: the local search may cross routings over the battery at a
    cost per step over it (HGS's penalised infeasibility, Vidal 2012), the weight adapted so
    that about a quarter of the searches end feasible; a search that ends over the battery is
    repaired by one more at ten times the weight, and when that fails too, the split is
    searched again within the battery throughout. Only a split over the battery (more tasks
    than the fleet can take in that order) leaves an individual infeasible: never returned,
    its fitness the penalised cost."""

    inst: Instance
    rng: np.random.Generator | None = None  # shuffles the local search's task order
    reserve: float = 0.0  # share of the battery kept free for waits, where it can be
    stagger: int = 0  # robots per step of the batteries' staircase (0: none)

    def __post_init__(self) -> None:
        # under forbid the routing is scored as under the penalty: its collisions along
        # shortest legs guide it, and the planner (not the fitness) makes the paths free
        priced = self.inst.priced(self.inst.penalty) if self.inst.forbid else self.inst
        self.paper = PaperEvaluator(priced, optimal_split)
        self.improve = LocalSearch(self.inst, reserve=int(self.reserve * self.inst.battery),
                                   reserve_weight=RESERVE_WEIGHT * self.inst.distance_cost,
                                   stagger=self.stagger)
        self._cache: dict[tuple[int, ...], Individual] = {}
        self.weight = max(self.inst.distance_cost, 1e-3)  # per step over the battery
        self._feasible: list[bool] = []

    def __call__(self, perm: np.ndarray) -> Individual:
        key = tuple(int(x) for x in perm)
        hit = self._cache.get(key)
        if hit is None:
            split = optimal_split(self.inst, key, self.stagger)
            routes = self.improve(split, self.rng, self.weight)
            over = self.improve.excess(routes)
            self._adapt(over == 0)
            if over:
                routes = self.improve(routes, self.rng, 10 * self.weight)
                over = self.improve.excess(routes)
            if over and not self.improve.excess(split):
                routes, over = self.improve(split, self.rng), 0  # within the battery throughout
            elif over and self.stagger and not self.improve.excess(split, staircase=False):
                # a split within the battery but over the staircase (round trips close to the
                # battery outnumber its top steps): searched again, the staircase a cost
                routes = self.improve(split, self.rng)
                over = self.improve.excess(routes)
            hit = self.individual(routes, over)
            self._cache[key] = hit
        return hit

    def individual(self, routes: Routes, over: int | None = None) -> Individual:
        """Routes scored: routing cost, the penalty of their collisions along shortest legs,
        the reserve's price and ``over`` steps over the staircase at the current weight."""
        over = self.improve.excess(routes) if over is None else over
        fitness, cn = self.paper.score(routes)
        giant = tuple(j for r in routes for j in r)
        fitness += self.weight * over + self.improve.reserve_cost(routes)
        within = over == 0 or not self.improve.excess(routes, staircase=False)
        return Individual(giant, tuple(tuple(r) for r in routes), fitness, cn,
                          feasible=len(routes) <= self.inst.robots and within)

    def _adapt(self, feasible: bool) -> None:
        """Every 50 searches: raise the weight by 20% when under 15% of them ended within the
        battery, lower it by 15% when over 35% did (HGS-CVRP's rule, its target 0.2-0.3)."""
        self._feasible.append(feasible)
        if len(self._feasible) == 50:
            share = sum(self._feasible) / 50
            if share < 0.15:
                self.weight *= 1.2
            elif share > 0.35:
                self.weight = max(self.weight * 0.85, 1e-3)
            self._feasible.clear()


def default_patience(n_tasks: int) -> int:
    """Generations without improvement that end a run with a time limit."""
    return max(25, n_tasks)


def nearest_tour(inst: Instance) -> list[int]:
    """A giant tour by nearest neighbour from the depot: a constructive first individual whose
    split is usually fleet-feasible where random permutations are not (hundreds of tasks)."""
    d = inst.paths.matrix
    left = np.ones(inst.n_tasks + 1, dtype=bool)
    left[0] = False
    order, here = [], 0
    for _ in range(inst.n_tasks):
        row = np.where(left, d[here], np.iinfo(np.int64).max)
        here = int(np.argmin(row))
        order.append(here)
        left[here] = False
    return order


def solve(instance: Instance, *, seed: int, time_limit: float | None = None,
          params: GAParams | None = None, stop: Stop | None = None, candidates: int = 5,
          patience: int | None = None, reserve: float = 0.0, stagger: int | None = None,
          ils_patience: int | None = None, on_progress: OnProgress | None = None,
          **overrides: Any) -> Solution:
    """Run the hybrid GA once; ``candidates`` routings get collision-aware paths at the end.

    The default stop without a time limit: ``params.generations`` generations or 25 without
    improvement. With ``time_limit`` (the registry's default is 60 s) the GA has a tenth of
    the search time (three quarters of the limit; the paths have the rest), or stops sooner
    when ``patience`` generations bring no improvement (default :func:`default_patience`: 25,
    or the number of tasks when larger); a generation cap only applies when the caller set
    one (``params`` or a ``generations`` override). The iterated local search then runs on
    the GA's best routing until the search time ends, or ``ils_patience`` iterations without
    a better routing (default :func:`mrta.heuristics.ils.default_patience`). ``overrides`` change
    fields of the :class:`GAParams` (the method's options); ``on_progress`` hears of every
    generation, then of the local search's better routings (one step each), and the
    solution's ``history`` has a (best, mean) entry for each of them alike. Its
    ``stats["routing_cost"]`` and ``stats["routing_robots"]`` are the routing the plan was made
    from (fixed + distance along shortest legs), before the loosening that forbid mode may do
    (:mod:`mrta.paths.loosen`).
    """
    budget = Budget.starting_now(time_limit)
    if stagger is None:
        stagger = FORBID_STAGGER if instance.forbid else 0
        early_stagger = FORBID_EARLY_STAGGER if instance.forbid else 0
    else:
        early_stagger = stagger  # the caller's, for the GA and the local search alike
    capped = params is not None or "generations" in overrides
    params = with_overrides(params or hga_params(), overrides)
    rng = np.random.default_rng(seed)
    evaluate = HybridEvaluator(instance, rng, reserve, early_stagger)
    # the local search's own staircase, where it differs from the GA's (forbid's default)
    polish = (evaluate if stagger == early_stagger
              else HybridEvaluator(instance, rng, reserve, stagger))
    if stop is None and time_limit is None:
        stop = MaxGenerations(params.generations) | NoImprovement(25)
    elif stop is None:
        stop = NoImprovement(patience or default_patience(instance.n_tasks))
        if capped:
            stop = stop | MaxGenerations(params.generations)
    routing_end = FORBID_ROUTING_END if instance.forbid else ROUTING_END
    deadline = budget.share(routing_end)  # the rest of the budget is the path planning's
    ga_deadline = budget.share(GA_SHARE * routing_end)
    search = GeneticSearch(instance.n_tasks, params, evaluate, rng, distinct=True)
    report = progress_reporter(instance, "hga", seed, evaluate.paper.book, on_progress)
    result = search.run(stop, report, deadline=ga_deadline, starts=[nearest_tour(instance)])
    found = [result.best, *result.population]
    book = evaluate.paper.book
    early: Planned | None = None
    unsettled: list[Routes] = []  # the early plan's loosened routes, where it ran out of time
    if instance.forbid and result.best.feasible:
        # the GA's best made collision-free at once: the first plan comes early (and stays the
        # plan if no later routing's paths can be made collision-free)
        got = loosened_solution(instance, [list(r) for r in result.best.routes], "hga", book,
                                deadline=deadline, last=unsettled)
        if got is not None:
            sol = got[0]
            early = _planned(sol, got[1], result.best.routes)
            if on_progress is not None:
                on_progress(Progress(result.generations, early[0], robots=sol.robots_used,
                                     collisions=0, plan=_plan_of(sol)))
    local = None
    if result.best.feasible:  # the rest of the search time: iterated local search on the best
        step = [result.generations]

        def better(routes: Routes) -> None:  # a step of the history and of the progress
            step[0] += 1
            x = polish.individual(routes)
            result.history.append((x.fitness, x.fitness))  # one routing: its mean is itself
            if report is not None:
                report(step[0], x)

        routes = perturbed(polish.improve, [list(r) for r in result.best.routes], rng,
                           deadline, ils_patience, better)
        local = polish.individual(routes)
    # the candidates by fitness, the local search's routing first: its collisions along the
    # shortest legs, all robots leaving at once, say little of those left after the planner
    pool = sorted({x.routes: x for x in found if x.feasible}.values(),
                  key=lambda x: x.fitness)
    if local is not None and local.feasible:
        pool = [local, *(x for x in pool if x.routes != local.routes)]
    pool = pool[:candidates]
    loosened = pool[:1]  # the candidates loosened where their paths keep a collision
    if early is None and unsettled:
        # the early plan's loosening ran out of time: it goes on first, from where it was
        pool.insert(0, evaluate.individual(unsettled[-1]))
        loosened = pool[:2]
    best = early
    last = 0.0  # seconds the previous candidate's planning took
    planned = 0
    retry: Individual | None = None  # the local search's, where it gave no plan or a loosened one
    # the paths must end in time too: the planner stops re-planning at this deadline, leaving
    # a little of the budget for checking the plan
    end = budget.share(PLANNING_END)
    for cand in pool:
        if best is not None and end.left() < last:
            break
        started = now()
        routes = [list(r) for r in cand.routes]
        if instance.forbid and any(cand is x for x in loosened):
            # the cheapest routing is loosened where its paths keep a collision
            got = loosened_solution(instance, routes, "hga", book, deadline=end)
            plan, routes = (None, routes) if got is None else got
        else:
            plan = planned_solution(instance, routes, "hga", book, deadline=end)
        planned += cand.collisions > 0  # the planner runs where the shortest legs collide
        last = now() - started
        if plan is not None and (best is None or float(plan.objective or 0) < best[0] - 1e-9):
            best = _planned(plan, routes, cand.routes)
            if instance.forbid and on_progress is not None:
                # the first plan of this mode: its paths, not its legs, are collision-free
                on_progress(Progress(result.generations, best[0], robots=plan.robots_used,
                                     collisions=0, plan=_plan_of(plan)))
        if instance.forbid and cand is local and (
                plan is None or routing_cost(instance, routes)
                > routing_cost(instance, [list(r) for r in cand.routes]) + 1e-9):
            # the local search's routing gave no plan, or only a loosened one (tasks moved,
            # most often to a robot more): it gets more slack at once, the cheapest plan kept
            # (the other candidates are the GA's routings, dearer, and rarely collision-free
            # where it is not)
            retry = cand
            break
    if instance.forbid and pool and (best is None or retry is not None):
        # no plan at all, or the local search's routing gave none or only a loosened one: that
        # routing (else the best candidate) again with more slack, the cheapest plan kept
        start = retry if retry is not None else pool[0]
        more = _with_more_slack(instance, [list(r) for r in start.routes], stagger, rng, book,
                                end)
        if more is not None and (best is None or more[0] < best[0] - 1e-9):
            best = more
    if best is None:
        sol = to_solution(instance, "hga", seed, [], [], result, budget.elapsed(),
                          feasible=False)
        if instance.forbid and pool:
            sol.stats["message"] = ("no collision-free plan found: the paths of every routing "
                                    "tried kept a collision within the batteries")
        return sol
    _, routes, paths, source = best
    return to_solution(instance, "hga", seed, routes, paths, result, budget.elapsed(),
                       True, candidates=len(pool), planned=planned,
                       routing_cost=routing_cost(instance, source),
                       routing_robots=sum(1 for r in source if r))


def _with_more_slack(inst: Instance, routes: Routes, stagger: int, rng: np.random.Generator,
                     book: PathBook, end: Deadline) -> Planned | None:
    """Forbid mode, when no candidate's paths could be made collision-free, or the local
    search's routing gave no plan or only a loosened one: the routing searched again with
    more departure slack (the staircase's W halved each time, rounded up, down to one robot a
    step: 3, 2, 1), from its cut by the split within the new staircase where one exists, then
    planned and loosened (:func:`mrta.paths.plans.loosened_solution`), until a plan comes or
    ``end`` does. This is the loop of LNS-PBS-style planners that hands what could not be
    settled back to the sequencing: here all robots get the slack, since the local search has
    one staircase. The plan and the routing it was made from; the caller keeps the cheapest."""
    width = stagger if stagger > 0 else 2 * FORBID_STAGGER
    while width > 1 and not end.passed():
        width = (width + 1) // 2  # 3, 2, 1
        search = LocalSearch(inst, stagger=width)
        until = end.part(RESLACK_SHARE)
        # the search starts within the new staircase: the routes cut again by the split, the
        # longest first (from routes over it, the search can take longer than it has to find
        # a routing within)
        tour = [j for r in sorted(routes, key=lambda r: route_time(inst, r), reverse=True)
                for j in r]
        cut = optimal_split(inst, tour, width)
        start = cut if not search.excess(cut) else routes
        routes = perturbed(search, [list(r) for r in start], rng, until)
        got = loosened_solution(inst, [list(r) for r in routes], "hga", book, deadline=end)
        if got is not None:
            return _planned(got[0], got[1], routes)
    return None


def _plan_of(sol: Solution) -> Callable[[], Solution]:
    return lambda: sol


def _planned(sol: Solution, routes: Routes | tuple[tuple[int, ...], ...],
             source: Routes | tuple[tuple[int, ...], ...] | None = None) -> Planned:
    """(cost, routes, paths, source) of a planned routing: ``source`` the routing it was made
    from before any loosening (``routes`` where none)."""
    made_from = routes if source is None else source
    return (float(sol.objective or 0), [list(r) for r in routes],
            [list(r.path) for r in sol.routes], [list(r) for r in made_from])
