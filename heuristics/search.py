"""The genetic search loop shared by the paper's GA and the hybrid GA.

A chromosome is a permutation of the task points 1..n (the paper's natural-number encoding).
What a chromosome means (its decoding and fitness) is the ``Evaluator``'s job; the loop only
selects, recombines, mutates and keeps the elite.
"""

from __future__ import annotations

import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field

import numpy as np

from mrta.clock import NEVER, Deadline
from mrta.errors import MrtaError
from mrta.heuristics.operators import CROSSOVERS, MUTATIONS, SELECTIONS, pick
from mrta.stop import Stop

INFEASIBLE = 1e9  # added per robot beyond the fleet: such an individual is never returned


@dataclass(frozen=True)
class Individual:
    perm: tuple[int, ...]
    routes: tuple[tuple[int, ...], ...]
    fitness: float  # cost with the penalty lambda * CN (equations (18)-(19))
    collisions: int
    feasible: bool


@dataclass
class GAParams:
    """Every choice the paper leaves open, with its default.

    population, generations: the paper's 50 and 100. selection: "tournament" (binary) or
    "roulette". crossover: "ox" (order) or "pmx". mutation: "swap", "inversion" or "insertion".
    crossover_rate 0.9 and mutation_rate 0.2: per child. elite: the best individuals copied
    unchanged into the next generation (the paper's elitist retention).
    """

    population: int = 50
    generations: int = 100
    selection: str = "tournament"
    crossover: str = "ox"
    mutation: str = "swap"
    crossover_rate: float = 0.9
    mutation_rate: float = 0.2
    elite: int = 1

    def check(self) -> None:
        for name, table in (("selection", SELECTIONS), ("crossover", CROSSOVERS),
                            ("mutation", MUTATIONS)):
            pick(table, getattr(self, name), name)  # type: ignore[arg-type]
        if self.population < 2:
            raise MrtaError(f"population must be at least 2, got {self.population}")
        if self.generations < 1:
            raise MrtaError(f"generations must be at least 1, got {self.generations}")
        if not (0 <= self.crossover_rate <= 1 and 0 <= self.mutation_rate <= 1):
            raise MrtaError("crossover_rate and mutation_rate must lie in [0, 1]")
        if not 0 <= self.elite < self.population:
            raise MrtaError(f"elite must lie in [0, population), got {self.elite}")


Evaluate = Callable[[np.ndarray], Individual]


@dataclass
class SearchResult:
    best: Individual
    history: list[tuple[float, float]]  # (best, mean) fitness per generation
    generations: int
    best_generation: int
    seconds: float
    evaluations: int
    population: list[Individual] = field(default_factory=list)


class GeneticSearch:
    """Generational GA with elitism over task permutations."""

    def __init__(self, n_tasks: int, params: GAParams, evaluate: Evaluate,
                 rng: np.random.Generator, distinct: bool = False):
        params.check()
        self.n, self.params, self.evaluate, self.rng = n_tasks, params, evaluate, rng
        self.distinct = distinct  # replace duplicate routings by fresh random individuals
        self.select = SELECTIONS[params.selection]
        self.cross = CROSSOVERS[params.crossover]
        self.mutate = MUTATIONS[params.mutation]
        self.evaluations = 0

    def _eval(self, perm: np.ndarray) -> Individual:
        self.evaluations += 1
        return self.evaluate(perm)

    def _random(self) -> Individual:
        return self._eval(self.rng.permutation(np.arange(1, self.n + 1)))

    def run(self, stop: Stop, on_generation: Callable[[int, Individual], None] | None = None,
            deadline: Deadline = NEVER, starts: Sequence[Sequence[int]] = ()
            ) -> SearchResult:
        """Evolve until ``stop`` says so; past ``deadline`` the generation under way is cut
        short and the search ends. ``on_generation`` sees the best individual after every
        generation, and the first individual at once (a plan early). ``starts`` are
        permutations put into the first population before the random ones (a constructive
        start)."""
        t0 = time.perf_counter()
        stop.reset()
        p = self.params
        pop = [self._eval(np.asarray(perm)) for perm in list(starts)[: p.population]] \
            or [self._random()]
        if on_generation:
            on_generation(0, min(pop, key=_rank))
        while len(pop) < p.population and not deadline.passed():
            pop.append(self._random())
        if len(pop) < p.population:  # out of time: the first generation is what there is
            pop += [pop[k % len(pop)] for k in range(p.population - len(pop))]
        history: list[tuple[float, float]] = []
        best = min(pop, key=_rank)
        best_gen = 0
        gen = 0
        while True:
            fit = np.array([x.fitness for x in pop])
            history.append((best.fitness, float(fit[fit < INFEASIBLE].mean())
                            if (fit < INFEASIBLE).any() else float(fit.mean())))
            if on_generation:
                on_generation(gen, best)
            if stop(gen, best.fitness) or self.n < 2 or deadline.passed():
                break
            gen += 1
            order = np.argsort(fit, kind="stable")
            nxt = [pop[i] for i in order[: p.elite]]
            parents = self.select(fit, 2 * (p.population - p.elite), self.rng)
            late = False
            for k in range(p.population - p.elite):
                if deadline.passed():
                    late = True  # fill the generation with the best of the last one
                    nxt += [pop[i] for i in order[: p.population - len(nxt)]]
                    break
                a = np.array(pop[parents[2 * k]].perm)
                b = np.array(pop[parents[2 * k + 1]].perm)
                child = self.cross(a, b, self.rng) if self.rng.random() < p.crossover_rate \
                    else a.copy()
                if self.rng.random() < p.mutation_rate:
                    self.mutate(child, self.rng)
                nxt.append(self._eval(child))
            if self.distinct:
                nxt = self._diversify(nxt)
            pop = nxt
            cand = min(pop, key=_rank)
            if (cand.feasible and not best.feasible) or (
                    cand.feasible == best.feasible and cand.fitness < best.fitness - 1e-9):
                best, best_gen = cand, gen
            if late:
                fit = np.array([x.fitness for x in pop])
                history.append((best.fitness, float(fit[fit < INFEASIBLE].mean())
                                if (fit < INFEASIBLE).any() else float(fit.mean())))
                break
        return SearchResult(best=best, history=history, generations=gen, best_generation=best_gen,
                            seconds=time.perf_counter() - t0, evaluations=self.evaluations,
                            population=pop)

    def _diversify(self, pop: list[Individual]) -> list[Individual]:
        seen: set[tuple[tuple[int, ...], ...]] = set()
        out = []
        for x in sorted(pop, key=lambda x: x.fitness):
            key = tuple(sorted(x.routes))
            if key in seen:
                x = self._random()
            seen.add(tuple(sorted(x.routes)))
            out.append(x)
        return out


def _rank(x: Individual) -> tuple[bool, float]:
    """The best individual is the fittest feasible one (an infeasible one only when none is)."""
    return not x.feasible, x.fitness


