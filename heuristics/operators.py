"""Genetic operators for permutations, each small, with one job, chosen by name.

Selections pick parent indices from fitness (lower is better); crossovers make one child from
two parents; mutations change a permutation in place. All take the run's one generator.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

Selection = Callable[[np.ndarray, int, np.random.Generator], np.ndarray]
Crossover = Callable[[np.ndarray, np.ndarray, np.random.Generator], np.ndarray]
Mutation = Callable[[np.ndarray, np.random.Generator], None]


def tournament(fitness: np.ndarray, count: int, rng: np.random.Generator,
               size: int = 2) -> np.ndarray:
    """Binary tournament: of ``size`` random individuals, the fitter wins; ``count`` times."""
    entrants = rng.integers(0, len(fitness), size=(count, size))
    return entrants[np.arange(count), np.argmin(fitness[entrants], axis=1)]


def roulette(fitness: np.ndarray, count: int, rng: np.random.Generator) -> np.ndarray:
    """Fitness-proportionate selection on ``max - f`` (a minimisation roulette wheel)."""
    weight = fitness.max() - fitness + 1e-9
    return rng.choice(len(fitness), size=count, p=weight / weight.sum())


def order_crossover(a: np.ndarray, b: np.ndarray, rng: np.random.Generator) -> np.ndarray:
    """OX (Davis 1985): keep a slice of ``a``, fill the rest in ``b``'s order."""
    n = len(a)
    i, j = sorted(rng.choice(n + 1, size=2, replace=False))
    al, bl = a.tolist(), b.tolist()
    kept = set(al[i:j])
    rest = [x for x in bl[j:] + bl[:j] if x not in kept]
    return np.array(rest[n - j :] + al[i:j] + rest[: n - j], dtype=a.dtype)


def pmx(a: np.ndarray, b: np.ndarray, rng: np.random.Generator) -> np.ndarray:
    """Partially mapped crossover (Goldberg and Lingle 1985)."""
    n = len(a)
    i, j = sorted(rng.choice(n + 1, size=2, replace=False))
    child = b.copy()
    child[i:j] = a[i:j]
    mapping = {int(x): int(y) for x, y in zip(a[i:j], b[i:j], strict=True)}
    for k in list(range(i)) + list(range(j, n)):
        x = int(child[k])
        while x in mapping:
            x = mapping[x]
        child[k] = x
    return child


def swap_mutation(p: np.ndarray, rng: np.random.Generator) -> None:
    """Exchange two random positions."""
    i, j = rng.choice(len(p), size=2, replace=False)
    p[i], p[j] = p[j], p[i]


def inversion_mutation(p: np.ndarray, rng: np.random.Generator) -> None:
    """Reverse a random slice."""
    i, j = sorted(rng.choice(len(p) + 1, size=2, replace=False))
    p[i:j] = p[i:j][::-1].copy()


def insertion_mutation(p: np.ndarray, rng: np.random.Generator) -> None:
    """Move one random task to a random other position."""
    i, j = rng.choice(len(p), size=2, replace=False)
    x = p[i]
    rest = np.delete(p, i)
    p[:] = np.insert(rest, j, x)


SELECTIONS: dict[str, Selection] = {"tournament": tournament, "roulette": roulette}
CROSSOVERS: dict[str, Crossover] = {"ox": order_crossover, "pmx": pmx}
MUTATIONS: dict[str, Mutation] = {"swap": swap_mutation, "inversion": inversion_mutation,
                                  "insertion": insertion_mutation}


def pick(table: dict[str, Callable[..., object]], name: str, what: str) -> Callable[..., object]:
    if name not in table:
        from mrta.errors import MrtaError

        raise MrtaError(f"unknown {what} {name!r}: choose one of {', '.join(sorted(table))}")
    return table[name]
