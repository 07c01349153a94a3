"""Iterated local search on one routing: remove a cluster of tasks, reinsert them, search
locally around what changed, and accept by late acceptance; compiled.

The shape is PyVRP's (0.14, ``pyvrp.IteratedLocalSearch`` with its ``DestroyRepair``
perturbation: a few nearby clients removed and reinserted, then a local search only around
the perturbed routes); the acceptance is late-acceptance hill climbing (Burke and Bykov 2017:
a candidate is taken when it is no dearer than the current routing, or than the entry of a
list of ``HISTORY`` costs that the iteration number points at; an entry falls to the current
cost when that is lower). The code is ours, on the kernel of :mod:`mrta.heuristics.granular`:

- perturbation: a random task and up to ``max_remove - 1`` of its nearest tasks leave their
  routes (or, three times in ten, every task of the shorter of two random routes: the move
  that frees a robot, which the cluster rarely makes); each, in random order, goes back at its
  cheapest place, the battery's penalty included: before or after one of its nearest tasks,
  or alone on an unused robot, or, when all of those are over a battery, anywhere;
- local search: :func:`mrta.heuristics.granular.improve` with the touched routes marked, so the
  pass tries only pairs in them. Measured at 400 tasks (warehouse-10-20-10-2-1, from the
  nearest-neighbour split): 71 us an iteration when one task is removed and the battery is
  hard, 217 us with this module's perturbation, 985 us at a weight of 2 per step over a
  battery (the search then takes many more moves), against about 5 ms for a full search.
  The iterations, not the kernel's overhead, are the cost: giving the search only the tasks
  of the touched routes instead of all of them changed 1053 us to 1025;
- infeasibility penalised, as in HGS and PyVRP: a step over a battery costs a weight that
  the driver adapts between chunks of iterations so that 55-75% of the candidates are within
  the batteries; the best routing kept is always within them.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

from mrta.clock import NEVER, Deadline
from mrta.compiled import njit
from mrta.heuristics.granular import _at, _cost, _insert, _rebuild, _remove, improve
from mrta.heuristics.local_search import HARD, LocalSearch
from mrta.paths.routes import Routes, route_moves

MAX_REMOVE = 12  # tasks a perturbation removes at most, around one task
ROUTE_SHARE = 0.3  # perturbations that remove a whole route instead (to free a robot)


@njit(cache=True)
def _total(route: np.ndarray, length: np.ndarray, moves: np.ndarray,
           price: tuple[int, float, float, float, int, float], cap: np.ndarray) -> float:
    c = 0.0
    for r in range(route.shape[0]):
        c += _cost(moves[r], length[r], price, cap[r])
    return c


@njit(cache=True)
def _insertion(u: int, d: np.ndarray, route: np.ndarray, length: np.ndarray,
               moves: np.ndarray, price: tuple[int, float, float, float, int, float],
               cap: np.ndarray, r: int, at: int) -> tuple[float, bool]:
    """What putting u at position ``at`` of route r adds to the penalised cost, and whether
    the route is then over its battery."""
    x = _at(route, length, r, at - 1)
    y = _at(route, length, r, at)
    m = moves[r] + d[x, u] + d[u, y] - d[x, y]
    added = _cost(m, length[r] + 1, price, cap[r]) - _cost(moves[r], length[r], price, cap[r])
    return added, m + price[0] * (length[r] + 1) > cap[r]


@njit(cache=True)
def _reinsert(u: int, d: np.ndarray, neighbours: np.ndarray, route: np.ndarray,
              length: np.ndarray, pre: np.ndarray, moves: np.ndarray, where: np.ndarray,
              pos: np.ndarray, price: tuple[int, float, float, float, int, float],
              cap: np.ndarray, fleet: int, stamp: np.ndarray) -> None:
    """Put u back at its cheapest place (penalised): next to a near task, alone, or, when
    those are all over a battery, anywhere."""
    n_slots = route.shape[0]
    best, best_r, best_at, over = np.inf, -1, 0, True
    used, free = 0, -1
    for r in range(n_slots):
        if length[r]:
            used += 1
        elif free < 0 or cap[r] > cap[free]:
            free = r
    for v in neighbours[u]:
        r = where[v]
        if r < 0:
            continue  # removed too
        for at in (pos[v], pos[v] + 1):  # before v, after v
            c, too_long = _insertion(u, d, route, length, moves, price, cap, r, at)
            if c < best:
                best, best_r, best_at, over = c, r, at, too_long
    if used < fleet and free >= 0:
        c = _cost(d[0, u] + d[u, 0], 1, price, cap[free])
        if c < best:
            best, best_r, best_at = c, free, 0
            over = d[0, u] + d[u, 0] + price[0] > cap[free]
    if over:  # over a battery: look at every place of every route
        for r in range(n_slots):
            if length[r] == 0:
                continue
            for at in range(length[r] + 1):
                c, _ = _insertion(u, d, route, length, moves, price, cap, r, at)
                if c < best:
                    best, best_r, best_at = c, r, at
    _insert(route, length, best_r, best_at, u)
    _rebuild(route, length, pre, moves, where, pos, d, stamp, 1, best_r)


@njit(cache=True)
def _copy_marked(src_r: np.ndarray, src_l: np.ndarray, dst_r: np.ndarray, dst_l: np.ndarray,
                 stamp: np.ndarray) -> None:
    for r in range(stamp.shape[0]):
        if stamp[r]:
            dst_l[r] = src_l[r]
            dst_r[r, : src_l[r]] = src_r[r, : src_l[r]]


@njit(cache=True)
def ils(d: np.ndarray, neighbours: np.ndarray, cur_r: np.ndarray, cur_l: np.ndarray,
        best_r: np.ndarray, best_l: np.ndarray, history: np.ndarray, start: int,
        iterations: int, seed: int, service: int, cap: np.ndarray, fixed: float, unit: float,
        reserve: int, soft_weight: float, fleet: int, max_remove: int,
        route_share: float, weight: float) -> tuple[float, int, int]:
    """``iterations`` iterations from iteration ``start`` on the current routing (``cur_r``,
    ``cur_l``), the best one within the batteries in ``best_r``/``best_l``, the
    late-acceptance costs in ``history``; all updated in place. Steps over a battery cost
    ``weight`` each in the current routing and the candidates (a history entry keeps the
    weight of the iteration that wrote it; each falls to the current cost within one pass
    of the list). Returns the best
    cost, the iteration it was found in this call (-1: none better) and how many candidates
    were within the batteries."""
    np.random.seed(seed)
    price = (service, fixed, unit, weight, reserve, soft_weight)
    n_slots, n1 = cur_r.shape[0], d.shape[0]
    route, length = cur_r.copy(), cur_l.copy()
    pre = np.zeros(route.shape, dtype=np.int64)
    moves = np.zeros(n_slots, dtype=np.int64)
    where = np.full(n1, -1, dtype=np.int64)
    pos = np.full(n1, -1, dtype=np.int64)
    stamp = np.ones(n_slots, dtype=np.int64)
    for r in range(n_slots):
        _rebuild(route, length, pre, moves, where, pos, d, stamp, 0, r)
    current = _total(route, length, moves, price, cap)
    bm = np.zeros(n_slots, dtype=np.int64)
    for r in range(n_slots):
        m, prev = 0, 0
        for i in range(best_l[r]):
            m += d[prev, best_r[r, i]]
            prev = best_r[r, i]
        bm[r] = m + d[prev, 0] if best_l[r] else 0
    best = _total(best_r, best_l, bm, price, cap)
    found, within = -1, 0
    order = np.arange(1, n1, dtype=np.int64)
    removed = np.zeros(n1, dtype=np.int64)
    size = history.shape[0]
    for it in range(start, start + iterations):
        # -- perturb: a task and its nearest leave, then each goes back at its cheapest place
        k = 0
        if np.random.random() < route_share:  # a whole route, the shorter of two random ones
            ra, rb = np.random.randint(n_slots), np.random.randint(n_slots)
            r = ra if 0 < length[ra] <= length[rb] or length[rb] == 0 else rb
            for i in range(length[r]):
                removed[k] = route[r, i]
                k += 1
        if k == 0:  # a task and its nearest
            q = 1 + np.random.randint(max_remove)
            u = 1 + np.random.randint(n1 - 1)
            removed[k] = u
            k += 1
            for v in neighbours[u]:
                if k >= q:
                    break
                removed[k] = v
                k += 1
        for a in range(k):
            x = removed[a]
            r = where[x]
            _remove(route, length, r, pos[x])
            _rebuild(route, length, pre, moves, where, pos, d, stamp, 1, r)
            where[x] = -1
        np.random.shuffle(removed[:k])
        for a in range(k):
            _reinsert(removed[a], d, neighbours, route, length, pre, moves, where, pos, price,
                      cap, fleet, stamp)
        # -- search around the touched routes, then accept or undo
        np.random.shuffle(order)
        improve(d, neighbours, order, route, length, service, cap, fixed, unit, weight, reserve,
                soft_weight, fleet, 50, stamp)
        for r in range(n_slots):
            if stamp[r]:
                _rebuild(route, length, pre, moves, where, pos, d, stamp, 1, r)
        cost = _total(route, length, moves, price, cap)
        feasible = True
        for r in range(n_slots):
            if length[r] and moves[r] + service * length[r] > cap[r]:
                feasible = False
                break
        within += feasible
        if feasible and cost < best - 1e-9:
            best, found = cost, it
            best_r[:, :] = route
            best_l[:] = length
        slot = it % size
        if cost <= current or cost <= history[slot]:
            _copy_marked(route, length, cur_r, cur_l, stamp)
            current = cost
        else:
            _copy_marked(cur_r, cur_l, route, length, stamp)
            for r in range(n_slots):
                if stamp[r]:
                    _rebuild(route, length, pre, moves, where, pos, d, stamp, 1, r)
        if current < history[slot]:
            history[slot] = current
        stamp[:] = 0
    return best, found, within


HISTORY = 500  # late acceptance: the current costs remembered
CHUNK = 256  # iterations per call of the kernel, between looks at the clock
# The first cost of a step over a battery, in distance costs. At 1 (a step over costs what a
# move does) the first seconds are lost: from the nearest-neighbour routes, none of the first
# chunks' candidates was within the batteries until the weight had risen. Measured at 2 s / 5 s
# from those routes (generate seed 2, 200 tasks, waits): warehouse-20-40-10-2-2 17688 / 12158
# at 1, 12392 / 12126 at 25; warehouse-10-20-10-2-1 5690 / 4220 at 1, 4224 / 4196 at 25; at
# 400 tasks 8768 / 6592 at 1, 6534 / 6250 at 25; random-32-32-20 1744 / 1680 at 1, 1688 / 1688
# at 25 (5 did as well at 200 tasks, worse on the large warehouse; 100 no better).
FIRST_WEIGHT = 25.0
TARGET = (0.55, 0.75)  # the share of candidates within the batteries that the weight aims at


def perturbed(search: LocalSearch, routes: Routes, rng: np.random.Generator,
              deadline: Deadline = NEVER, patience: int | None = None,
              on_better: Callable[[Routes], None] | None = None) -> Routes:
    """The best routing the iterated local search finds from ``routes`` (within the
    battery, as they must be; a start over the staircase of ``stagger`` is searched, and
    comes back unchanged if no routing within the staircase is found), until ``deadline`` or
    ``patience`` iterations without a better one (default
    :func:`default_patience`); ``on_better`` hears of each better routing, at most once per
    chunk of iterations. The cost per step over a battery starts at :data:`FIRST_WEIGHT` x the
    distance cost and is adapted from there."""
    cur_r, cur_l = search.table(routes)
    if search.n < 2 or search.excess(routes, staircase=False):
        return search.routes(cur_r, cur_l)
    best_r, best_l = cur_r.copy(), cur_l.copy()
    caps = search.caps(len(cur_l))
    weight = max(FIRST_WEIGHT * search.dc, 1e-3)  # per step over a battery, adapted as it goes
    history = np.full(HISTORY, routing_cost_of(search, cur_r, cur_l, caps, weight))
    patience = patience or default_patience(search.n)
    it, last = 0, 0
    while it - last < patience and not deadline.passed():
        _, found, within = ils(search.d, search.near, cur_r, cur_l, best_r, best_l, history, it,
                               CHUNK, int(rng.integers(2**31)), search.s, caps, search.fc,
                               search.dc, search.reserve, search.reserve_weight, search.fleet,
                               min(MAX_REMOVE, search.n), ROUTE_SHARE, weight)
        if within < TARGET[0] * CHUNK:
            weight = min(weight * 1.2, HARD)  # never past the hard weight
        elif within > TARGET[1] * CHUNK:
            weight = max(weight * 0.85, 1e-3)
        if found >= 0:
            last = found
            if on_better is not None:
                on_better(search.routes(best_r, best_l))
        it += CHUNK
    return search.routes(best_r, best_l)


def default_patience(n_tasks: int) -> int:
    """Iterations without a better routing that end the search: 500 per task, 5,000 at least."""
    return max(5000, 500 * n_tasks)


def routing_cost_of(search: LocalSearch, route: np.ndarray, length: np.ndarray,
                    caps: np.ndarray, weight: float) -> float:
    """The kernel's cost of a routing: fixed, distance, reserve, and ``weight`` per step over
    a battery."""
    price = (search.s, search.fc, search.dc, weight, search.reserve, search.reserve_weight)
    moves = np.array([route_moves(search.d, route[r, : length[r]].tolist())
                      for r in range(len(length))],
                     dtype=np.int64)
    return float(_total(route, length, moves, price, caps))
