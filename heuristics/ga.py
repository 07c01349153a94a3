"""The paper's genetic algorithm with collision detection (Li & Li 2017, section 3), faithfully:

natural-number encoding (a permutation of the tasks); decoding with the battery as the
restriction (the greedy cut); every leg along the shortest path of the routing matrix; all
robots leave together and move in step; CN counted per SPEC (equation (17)); fitness
cost + lambda * CN (equations (18)-(19)); selection, crossover, mutation; elitist retention.
"""

from __future__ import annotations

import time
from collections.abc import Callable, Sequence

import numpy as np

from heuristics.search import INFEASIBLE, GAParams, GeneticSearch, Individual, SearchResult
from mrta.collisions import count_collisions, positions
from mrta.instance import Instance
from mrta.routes import PathBook, Routes, greedy_cut, routing_cost
from mrta.solution import Route, Solution, Status
from mrta.stop import MaxGenerations, Stop
from mrta.validate import certify


class PaperEvaluator:
    """Decode a permutation with a cut rule and score it: routing cost plus lambda * CN."""

    def __init__(self, inst: Instance, cut: Callable[[Instance, Sequence[int]], Routes]):
        self.inst, self.cut, self.book = inst, cut, PathBook(inst)
        self._cache: dict[tuple[tuple[int, ...], ...], tuple[float, int]] = {}

    def score(self, routes: Routes) -> tuple[float, int]:
        """(fitness, collisions) of routes driven along the routing matrix's paths."""
        key = tuple(tuple(r) for r in routes)
        hit = self._cache.get(key)
        if hit is None:
            inst = self.inst
            pos = positions([self.book.path(r) for r in routes], inst.depot)
            vertex, swap = count_collisions(pos, inst.depot, inst.conflicts)
            cn = vertex + swap
            fitness = routing_cost(inst, routes) + inst.penalty * cn
            excess = len(routes) - inst.robots
            if excess > 0:
                fitness += INFEASIBLE * excess
            hit = self._cache[key] = (fitness, cn)
        return hit

    def __call__(self, perm: np.ndarray) -> Individual:
        p = tuple(int(x) for x in perm)
        routes = self.cut(self.inst, p)
        fitness, cn = self.score(routes)
        return Individual(p, tuple(tuple(r) for r in routes), fitness, cn,
                          feasible=len(routes) <= self.inst.robots)


def default_stop(params: GAParams) -> Stop:
    return MaxGenerations(params.generations)


def to_solution(inst: Instance, method: str, seed: int, routes: Sequence[Sequence[int]],
                paths: Sequence[Sequence[int]], result: SearchResult, seconds: float,
                feasible: bool, **stats: object) -> Solution:
    """A checked solution (or ``no_solution`` when the best individual breaks the fleet)."""
    common = dict(instance=inst.name, method=method, seed=seed, runtime_s=seconds,
                  history=result.history,
                  stats={"generations": result.generations,
                         "best_generation": result.best_generation,
                         "evaluations": result.evaluations, **stats})
    if not feasible:
        return Solution(status=Status.NO_SOLUTION, **common)  # type: ignore[arg-type]
    sol = Solution(status=Status.FEASIBLE, routes=[
        Route(tuple(inst.tasks[j - 1] for j in r), tuple(p)) for r, p in zip(routes, paths,
                                                                              strict=True)],
        **common)  # type: ignore[arg-type]
    return certify(inst, sol)


def solve(instance: Instance, *, seed: int, params: GAParams | None = None,
          stop: Stop | None = None, time_limit: float | None = None,
          on_generation: Callable[[int, float], None] | None = None) -> Solution:
    """Run the paper's GA once.

    Parameters
    ----------
    seed
        seeds the run's one ``numpy.random.Generator``: same seed, same result and history.
    params
        population, generations and operators (:class:`GAParams`; defaults are the paper's).
    stop
        a stopping criterion; default ``params.generations`` generations.
    time_limit
        seconds: the search ends then, whatever ``stop`` says (checked between evaluations).
    """
    t0 = time.perf_counter()
    params = params or GAParams()
    rng = np.random.default_rng(seed)
    evaluate = PaperEvaluator(instance, greedy_cut)
    search = GeneticSearch(instance.n_tasks, params, evaluate, rng)
    deadline = None if time_limit is None else t0 + time_limit
    result = search.run(stop or default_stop(params), on_generation, deadline=deadline)
    best = result.best
    routes = [list(r) for r in best.routes]
    paths = [evaluate.book.path(r) for r in routes]
    return to_solution(instance, "ga", seed, routes, paths, result, time.perf_counter() - t0,
                       best.feasible)
