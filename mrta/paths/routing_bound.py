"""The routing relaxation: the cheapest set of robot tours that serve every task once within the
battery, along shortest paths, collisions ignored. Every feasible solution costs at least this
(each path is at least as long as the shortest path between its stops, waits cost nothing and
collisions cost at least nothing), so its optimum is a lower bound for every method.

Held-Karp gives each task subset's shortest tour; dynamic programming over subsets chooses the
cheapest partition into at most ``robots`` tours. Exponential in the number of tasks: meant for
up to ``MAX_TASKS`` tasks.
"""

from __future__ import annotations

import itertools
from dataclasses import dataclass

import numpy as np

from mrta.clock import Deadline
from mrta.instance import Instance

MAX_TASKS = 16


@dataclass(frozen=True)
class RoutingOptimum:
    cost: float  # fixed cost per tour plus distance cost along shortest paths
    routes: list[list[int]]  # task points (1..n) in visiting order, one list per robot
    subsets: tuple[int, ...] = ()  # the same tours as bitmasks (bit j = task point j+1)


def held_karp(d: np.ndarray, deadline: Deadline | None = None
              ) -> tuple[np.ndarray, np.ndarray]:
    """(table, popcount) over the points 1..n of the distance matrix ``d`` (0 the depot):
    ``table[S, j]`` is the fewest moves from the depot through the set S ending at j, one
    layer of subsets at a time (all last points at once); ``popcount[S]`` is |S|. Raises
    :class:`mrta.clock.OutOfTime` past ``deadline`` (checked a layer at a time)."""
    n = d.shape[0] - 1
    full = 1 << n
    h = np.full((full, n), np.inf)
    for j in range(n):
        h[1 << j, j] = d[0, j + 1]
    masks = np.arange(full)
    popcount = np.zeros(full, dtype=np.int64)
    for j in range(n):
        popcount += (masks >> j) & 1
    dt = d[1:, 1:]
    for size in range(2, n + 1):
        if deadline is not None:
            deadline.check()
        layer = masks[popcount == size]
        for j in range(n):
            with_j = layer[(layer >> j) & 1 == 1]
            prev = with_j ^ (1 << j)
            h[with_j, j] = np.min(h[prev] + dt[:, j][None, :], axis=1)
    return h, popcount


def subset_tours(inst: Instance) -> tuple[np.ndarray, np.ndarray]:
    """(moves, table): ``moves[S]`` is the fewest moves of a tour depot -> tasks S -> depot
    (inf where it breaks the battery with service); ``table[S, j]`` is Held-Karp's fewest
    moves from the depot through S ending at task j, to recover the order."""
    d = inst.paths.matrix.astype(np.float64)
    h, popcount = held_karp(d)
    moves = np.min(h + d[1:, 0][None, :], axis=1)
    moves[0] = 0.0
    moves[popcount * inst.service_time + moves > inst.battery] = np.inf
    return moves, h


def routing_optimum(inst: Instance, tours: tuple[np.ndarray, np.ndarray] | None = None,
                    deadline: Deadline | float | None = None) -> RoutingOptimum:
    """The exact routing relaxation (see the module docstring); ``tours`` reuses the result
    of :func:`subset_tours`. Past ``deadline`` it stops with
    :class:`mrta.clock.OutOfTime`.

    Dynamic programming over task subsets, one layer of subsets of equal size at a time, each
    subset split into the tour holding its lowest task and the rest (so every partition is
    counted once). Without the fleet first; only if that optimum needs more tours than there
    are robots, again with the number of tours as a dimension.
    """
    n = inst.n_tasks
    clock = Deadline.of(deadline)
    if n > MAX_TASKS:
        raise ValueError(f"the routing relaxation enumerates subsets: {n} tasks is more than "
                         f"{MAX_TASKS}")
    moves, h = tours if tours is not None else subset_tours(inst)
    full = 1 << n
    feasible = np.isfinite(moves)
    # per feasible subset, inf if not: only finite moves are priced, since with
    # distance_cost = 0 the product 0 * inf would be nan (and numpy's RuntimeWarning)
    cost = np.full(full, np.inf)
    cost[feasible] = inst.fixed_cost + inst.distance_cost * moves[feasible]
    feasible[0] = False
    best = np.full(full, np.inf)
    best[0] = 0.0
    choice = np.zeros(full, dtype=np.int64)
    for k in range(1, n + 1):  # a layer needs only the smaller ones: made one at a time
        masks, subs, starts = _layer(n, k, feasible, clock)
        _relax(best, best, choice, masks, subs, starts, cost)
    fleet = min(inst.robots, n)
    if np.isfinite(best[full - 1]) and _count(choice, full - 1) <= fleet:
        return _recover(inst, h, float(best[full - 1]), [choice], [full - 1])
    # best_r[r, M]: cheapest cover of tasks M by exactly r tours
    best_r = np.full((fleet + 1, full), np.inf)
    best_r[0, 0] = 0.0
    choice_r = np.zeros((fleet + 1, full), dtype=np.int64)
    for k in range(1, n + 1):
        masks, subs, starts = _layer(n, k, feasible, clock)
        for r in range(1, fleet + 1):
            _relax(best_r[r - 1], best_r[r], choice_r[r], masks, subs, starts, cost)
    r = int(np.argmin(best_r[:, full - 1]))
    if not np.isfinite(best_r[r, full - 1]):
        raise ValueError("no set of tours within the battery and the fleet serves every task")
    return _recover(inst, h, float(best_r[r, full - 1]), [choice_r[q] for q in range(r, 0, -1)],
                    [full - 1])


def _layer(n: int, k: int, feasible: np.ndarray,
           deadline: Deadline) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Every subset M of k tasks with each feasible tour T in M holding M's lowest task:
    (M per pair, T per pair, where each M's pairs start); pairs grouped by M."""
    deadline.check()
    combos = np.array(list(itertools.combinations(range(n), k)), dtype=np.int64)  # ascending
    masks = (np.int64(1) << combos).sum(axis=1)
    low = np.int64(1) << combos[:, 0]
    others = np.int64(1) << combos[:, 1:]  # (masks, k - 1)
    pattern = (np.arange(1 << (k - 1))[:, None] >> np.arange(k - 1)) & 1  # (2^(k-1), k - 1)
    # tour = the lowest task plus any of the others (float matmul: exact below 2**53, and fast)
    subs = (low[:, None] + (others.astype(np.float64) @ pattern.T.astype(np.float64))
            .astype(np.int64)).ravel()
    owner = np.repeat(np.arange(len(masks)), 1 << (k - 1))
    keep = feasible[subs]
    subs, owner = subs[keep], owner[keep]
    starts = np.searchsorted(owner, np.arange(len(masks)))
    return masks, subs, np.append(starts, len(subs))


def _relax(src: np.ndarray, dst: np.ndarray, choice: np.ndarray, masks: np.ndarray,
           subs: np.ndarray, starts: np.ndarray, cost: np.ndarray) -> None:
    """dst[M] = min over the pairs (M, T) of src[M - T] + cost[T], its T in choice[M]."""
    counts = np.diff(starts)
    has = counts > 0
    if not has.any():
        return
    owners = np.repeat(np.arange(len(masks)), counts)
    total = src[masks[owners] ^ subs] + cost[subs]
    low = np.minimum.reduceat(total, starts[:-1][has])  # pairs are grouped by mask
    at_min = np.flatnonzero(total == np.repeat(low, counts[has]))
    _, first = np.unique(owners[at_min], return_index=True)  # the first cheapest per mask
    pick = at_min[first]
    m = masks[owners[pick]]
    better = total[pick] < dst[m]
    dst[m[better]] = total[pick][better]
    choice[m[better]] = subs[pick][better]


def _count(choice: np.ndarray, mask: int) -> int:
    tours = 0
    while mask:
        mask ^= int(choice[mask])
        tours += 1
    return tours


def _recover(inst: Instance, h: np.ndarray, value: float, choices: list[np.ndarray],
             start: list[int]) -> RoutingOptimum:
    """The tours of the optimum: one choice table for every tour (the fleet DP), or one for
    all of them."""
    routes, chosen = [], []
    mask, q = start[0], 0
    while mask:
        sub = int(choices[min(q, len(choices) - 1)][mask])
        routes.append(tour_order(inst, h, sub))
        chosen.append(sub)
        mask ^= sub
        q += 1
    return RoutingOptimum(value, routes, tuple(sorted(chosen)))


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
