"""The routing relaxation: the cheapest set of robot tours that serve every task once within the
battery, along shortest paths, collisions ignored. Every feasible solution costs at least this
(each path is at least as long as the shortest path between its stops, waits cost nothing and
collisions cost at least nothing), so its optimum is a lower bound for every method.

Held-Karp gives each task subset's shortest tour; dynamic programming over subsets chooses the
cheapest partition into at most ``robots`` tours. Exponential in the number of tasks: meant for
up to ``MAX_TASKS`` tasks.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from mrta.instance import Instance

MAX_TASKS = 16


@dataclass(frozen=True)
class RoutingOptimum:
    cost: float  # fixed cost per tour plus distance cost along shortest paths
    routes: list[list[int]]  # task points (1..n) in visiting order, one list per robot
    subsets: tuple[int, ...] = ()  # the same tours as bitmasks (bit j = task point j+1)


def subset_tours(inst: Instance) -> tuple[np.ndarray, np.ndarray]:
    """(moves, table): ``moves[S]`` is the fewest moves of a tour depot -> tasks S -> depot
    (inf where it breaks the battery with service); ``table[S, j]`` is Held-Karp's fewest
    moves from the depot through S ending at task j, to recover the order."""
    n = inst.n_tasks
    d = inst.paths.matrix.astype(np.float64)
    full = 1 << n
    h = np.full((full, n), np.inf)
    for j in range(n):
        h[1 << j, j] = d[0, j + 1]
    masks = np.arange(full)
    popcount = np.zeros(full, dtype=np.int64)
    for j in range(n):
        popcount += (masks >> j) & 1
    dt = d[1:, 1:]
    for size in range(2, n + 1):  # one layer of subsets at a time, all last tasks at once
        layer = masks[popcount == size]
        for j in range(n):
            with_j = layer[(layer >> j) & 1 == 1]
            prev = with_j ^ (1 << j)
            h[with_j, j] = np.min(h[prev] + dt[:, j][None, :], axis=1)
    moves = np.min(h + d[1:, 0][None, :], axis=1)
    moves[0] = 0.0
    moves[popcount * inst.service_time + moves > inst.battery] = np.inf
    return moves, h


def routing_optimum(inst: Instance,
                    tours: tuple[np.ndarray, np.ndarray] | None = None) -> RoutingOptimum:
    """The exact routing relaxation (see the module docstring); ``tours`` reuses the result
    of :func:`subset_tours`."""
    n = inst.n_tasks
    if n > MAX_TASKS:
        raise ValueError(f"the routing relaxation enumerates subsets: {n} tasks is more than "
                         f"{MAX_TASKS}")
    moves, h = tours if tours is not None else subset_tours(inst)
    full = 1 << n
    fleet = min(inst.robots, n)
    cost = inst.fixed_cost + inst.distance_cost * moves  # per feasible subset
    feasible = np.isfinite(moves)
    # best[r, M]: cheapest cover of tasks M by exactly r tours; each step takes the tour that
    # contains the lowest task of M, so every partition is counted once
    best = np.full((fleet + 1, full), np.inf)
    best[0, 0] = 0.0
    choice = np.zeros((fleet + 1, full), dtype=np.int64)
    subsets = np.flatnonzero(feasible)
    masks = np.arange(full)
    lowest = np.full(full, -1)
    for j in reversed(range(n)):
        lowest[(masks >> j) & 1 == 1] = j
    by_low: list[np.ndarray] = [subsets[(subsets >> j) & 1 == 1] for j in range(n)]
    by_low = [s[(s & ((1 << j) - 1)) == 0] for j, s in enumerate(by_low)]
    for mask in range(1, full):
        cands = by_low[lowest[mask]]
        cands = cands[(cands & ~mask) == 0]
        if cands.size == 0:
            continue
        rest = mask ^ cands
        total = best[:-1, rest] + cost[cands][None, :]  # (fleet, candidates)
        arg = np.argmin(total, axis=1)
        val = total[np.arange(fleet), arg]
        better = val < best[1:, mask]
        best[1:, mask] = np.where(better, val, best[1:, mask])
        choice[1:, mask] = np.where(better, cands[arg], choice[1:, mask])
    r = int(np.argmin(best[:, full - 1]))
    if not np.isfinite(best[r, full - 1]):
        raise ValueError("no set of tours within the battery and the fleet serves every task")
    routes, chosen = [], []
    mask = full - 1
    while mask:
        sub = int(choice[r, mask])
        routes.append(tour_order(inst, h, sub))
        chosen.append(sub)
        mask ^= sub
        r -= 1
    return RoutingOptimum(float(best[:, full - 1].min()), routes, tuple(sorted(chosen)))


def tour_order(inst: Instance, h: np.ndarray, subset: int) -> list[int]:
    """The visiting order of a subset's shortest tour, from the Held-Karp table."""
    d = inst.paths.matrix.astype(np.float64)
    n = inst.n_tasks
    bits = [j for j in range(n) if subset >> j & 1]
    j = min(bits, key=lambda j: h[subset, j] + d[j + 1, 0])
    order, mask = [j], subset
    while mask != (1 << j):
        prev = mask ^ (1 << j)
        rest = [i for i in range(n) if prev >> i & 1]
        i = min(rest, key=lambda i: h[prev, i] + d[i + 1, j + 1])
        order.append(i)
        mask, j = prev, i
    return [x + 1 for x in reversed(order)]


def simple_bound(inst: Instance) -> float:
    """A lower bound on every feasible solution's cost, for any number of tasks: at least
    ``robots_lower_bound()`` robots pay the fixed cost; each task is entered along a leg from
    some other point (at least its cheapest way in) and each robot makes a last leg home (at
    least the cheapest one). Weak, but O(n^2) where the relaxation is exponential."""
    d = inst.paths.matrix.astype(np.float64)
    np.fill_diagonal(d, np.inf)
    into = float(d[:, 1:].min(axis=0).sum())
    robots = inst.robots_lower_bound()
    return inst.fixed_cost * robots + inst.distance_cost * (into + robots * float(d[1:, 0].min()))
