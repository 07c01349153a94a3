"""The local search's compiled kernel: granular neighbourhoods with O(1) move evaluation.

The ideas are those of hybrid genetic search (Vidal 2012; Vidal 2022, "Hybrid genetic search
for the CVRP: open-source implementation and SWAP* neighborhood", whose move set and granular
loop this follows; the code is ours): every task u is tried only against its ``k`` nearest
tasks v, and every move on (u, v) is priced in O(1) from per-route prefix data (moves from the
depot to each position), so a pass costs O(n k), not O(n^2) with a route rebuild per trial.

Moves, first improvement, in this order for each (u, v):
relocate u after v; relocate u before v; swap u and v; 2-opt within a route (reverse the
stretch between them); 2-opt* between routes in both orientations (exchange the tails, or join
head to head and tail to tail); and, per u, relocate u into an unused robot when the fleet has
one. A move is taken when it lowers the penalised cost: fixed plus distance, plus a weight per
step a route runs over its robot's battery (moves plus service; each slot of ``route`` has its
own, ``cap[r]``, for the staggered departures of :mod:`mrta.heuristics.local_search`). As in HGS,
the weight lets the search cross infeasible routings; the caller adapts it and repairs with a
larger one.

Routes live in one array ``route[r, i]`` (task points 1..n, ``length[r]`` of them), with
``pre[r, i]`` the moves from the depot to position i, ``moves[r]`` the route's moves, and each
task's route and position; a taken move rebuilds the one or two routes it touched.
"""

from __future__ import annotations

import numpy as np

from mrta.compiled import njit


@njit(cache=True)
def _rebuild(route: np.ndarray, length: np.ndarray, pre: np.ndarray, moves: np.ndarray,
             where: np.ndarray, pos: np.ndarray, d: np.ndarray, stamp: np.ndarray, clock: int,
             r: int) -> None:
    """Route r's prefix moves, total and task positions, after a change at ``clock``."""
    stamp[r] = clock
    m, prev = 0, 0
    for i in range(length[r]):
        u = route[r, i]
        m += d[prev, u]
        pre[r, i] = m
        where[u], pos[u] = r, i
        prev = u
    moves[r] = m + d[prev, 0] if length[r] else 0


@njit(cache=True)
def _at(route: np.ndarray, length: np.ndarray, r: int, i: int) -> int:
    """The task at position i of route r, the depot (0) before the first and after the last."""
    return route[r, i] if 0 <= i < length[r] else 0


@njit(cache=True)
def _tail(pre: np.ndarray, moves: np.ndarray, length: np.ndarray, r: int, i: int) -> int:
    """Moves from position i of route r back to the depot (0 past the end)."""
    return moves[r] - pre[r, i] if i < length[r] else 0


@njit(cache=True)
def _insert(route: np.ndarray, length: np.ndarray, r: int, i: int, u: int) -> None:
    for k in range(length[r], i, -1):
        route[r, k] = route[r, k - 1]
    route[r, i] = u
    length[r] += 1


@njit(cache=True)
def _remove(route: np.ndarray, length: np.ndarray, r: int, i: int) -> None:
    for k in range(i, length[r] - 1):
        route[r, k] = route[r, k + 1]
    length[r] -= 1


@njit(cache=True)
def _exchange(route: np.ndarray, length: np.ndarray, buf_a: np.ndarray, buf_b: np.ndarray,
              ru: int, rv: int, i: int, j: int, head_to_head: bool) -> None:
    """2-opt* between routes ru and rv after positions i and j: the tails exchanged
    (ru[..i] + rv[j+1..], rv[..j] + ru[i+1..]) or, ``head_to_head``, the heads joined
    (ru[..i] + reversed(rv[..j]), reversed(ru[i+1..]) + rv[j+1..])."""
    lu, lv = length[ru], length[rv]
    na = nb = 0
    for q in range(i + 1):
        buf_a[na] = route[ru, q]
        na += 1
    for q in (range(j, -1, -1) if head_to_head else range(j + 1, lv)):
        buf_a[na] = route[rv, q]
        na += 1
    for q in (range(lu - 1, i, -1) if head_to_head else range(j + 1)):
        buf_b[nb] = route[ru if head_to_head else rv, q]
        nb += 1
    for q in (range(j + 1, lv) if head_to_head else range(i + 1, lu)):
        buf_b[nb] = route[rv if head_to_head else ru, q]
        nb += 1
    route[ru, :na] = buf_a[:na]
    route[rv, :nb] = buf_b[:nb]
    length[ru], length[rv] = na, nb


@njit(cache=True)
def _cost(m: int, n: int, price: tuple[int, float, float, float, int, float], cap: int) -> float:
    """A route's penalised cost, ``price`` = (service, fixed, unit, weight, reserve,
    soft_weight), on a robot whose battery is ``cap``: fixed + distance, plus ``weight`` per
    step over ``cap`` and ``soft_weight`` per step into the last ``reserve`` steps of it (an
    empty route costs nothing)."""
    service, fixed, unit, weight, reserve, soft_weight = price
    if n == 0:
        return 0.0
    t = m + service * n
    return (fixed + unit * m + weight * max(0, t - cap)
            + soft_weight * max(0, t - (cap - reserve)))


@njit(cache=True)
def improve(d: np.ndarray, neighbours: np.ndarray, order: np.ndarray, route: np.ndarray,
            length: np.ndarray, service: int, cap: np.ndarray, fixed: float, unit: float,
            weight: float, reserve: int, soft_weight: float, fleet: int, max_passes: int,
            stamp: np.ndarray) -> int:
    """Improve the routing in ``route``/``length`` in place, by the penalised cost (steps
    over route r's battery ``cap[r]`` cost ``weight`` each: a huge weight keeps a feasible
    routing feasible; steps into its last ``reserve`` cost ``soft_weight`` each: the reserve
    kept for waits); returns the moves taken."""
    n_slots, n1 = route.shape[0], d.shape[0]
    pre: np.ndarray = np.zeros(route.shape, dtype=np.int64)
    moves: np.ndarray = np.zeros(n_slots, dtype=np.int64)
    where: np.ndarray = np.full(n1, -1, dtype=np.int64)
    pos: np.ndarray = np.full(n1, -1, dtype=np.int64)
    seen: np.ndarray = np.zeros(n1, dtype=np.int64)  # when each task's neighbourhood was last tried
    for r in range(n_slots):
        _rebuild(route, length, pre, moves, where, pos, d, stamp, stamp[r], r)
    vacated = 0  # when a route last became empty (a new unused robot)
    used = 0
    for r in range(n_slots):
        used += length[r] > 0
    tol = 1e-9
    taken = 0
    buf_a = np.zeros(route.shape[1], dtype=np.int64)
    buf_b = np.zeros(route.shape[1], dtype=np.int64)
    price = (service, fixed, unit, weight, reserve, soft_weight)
    for _ in range(max_passes):
        improved = False
        for u in order:
            last, seen[u] = seen[u], taken
            for v in neighbours[u]:
                if v == u:
                    continue
                ru, rv, i, j = where[u], where[v], pos[u], pos[v]
                if stamp[ru] <= last and stamp[rv] <= last:
                    continue  # tried since either route last changed: nothing new to gain
                pu, nu = _at(route, length, ru, i - 1), _at(route, length, ru, i + 1)
                pv, nv = _at(route, length, rv, j - 1), _at(route, length, rv, j + 1)
                lu, lv = length[ru], length[rv]
                cu = _cost(moves[ru], lu, price, cap[ru])
                cv = _cost(moves[rv], lv, price, cap[rv])
                remove = d[pu, nu] - d[pu, u] - d[u, nu]  # taking u out of its route
                # -- relocate u after v, then before v
                moved = False
                for before in (False, True):
                    if ru == rv and ((not before and pu == v) or (before and nu == v)):
                        continue  # already there
                    x, y = (pv, v) if before else (v, nv)
                    add = d[x, u] + d[u, y] - d[x, y]
                    if ru == rv:
                        gain = cu - _cost(moves[ru] + remove + add, lu, price, cap[ru])
                    else:
                        gain = (cu + cv - _cost(moves[ru] + remove, lu - 1, price, cap[ru])
                                - _cost(moves[rv] + add, lv + 1, price, cap[rv]))
                    if gain > tol:
                        _remove(route, length, ru, i)
                        at = pos[v] if before else pos[v] + 1
                        if ru == rv and i < pos[v]:
                            at -= 1
                        _insert(route, length, rv, at, u)
                        _rebuild(route, length, pre, moves, where, pos, d, stamp, taken + 1, ru)
                        if rv != ru:
                            _rebuild(route, length, pre, moves, where, pos, d, stamp, taken + 1, rv)
                        if length[ru] == 0:
                            used -= 1
                            vacated = taken + 1
                        taken += 1
                        improved = moved = True
                        break
                if moved:
                    continue  # go on with u's next neighbour, from the new routing
                # -- swap u and v (not next to each other)
                if not (ru == rv and (nu == v or nv == u)):
                    du = d[pu, v] + d[v, nu] - d[pu, u] - d[u, nu]
                    dv = d[pv, u] + d[u, nv] - d[pv, v] - d[v, nv]
                    if ru == rv:
                        gain = cu - _cost(moves[ru] + du + dv, lu, price, cap[ru])
                    else:
                        gain = (cu + cv - _cost(moves[ru] + du, lu, price, cap[ru])
                                - _cost(moves[rv] + dv, lv, price, cap[rv]))
                    if gain > tol:
                        route[ru, i], route[rv, j] = v, u
                        _rebuild(route, length, pre, moves, where, pos, d, stamp, taken + 1, ru)
                        if rv != ru:
                            _rebuild(route, length, pre, moves, where, pos, d, stamp, taken + 1, rv)
                        taken += 1
                        improved = True
                        continue
                if ru == rv:
                    # -- 2-opt: reverse the stretch after the earlier of u, v up to the later
                    x, y = (u, v) if i < j else (v, u)
                    ia, ib = min(i, j), max(i, j)
                    if ib > ia + 1:
                        p, q = route[ru, ia + 1], _at(route, length, ru, ib + 1)
                        delta = d[x, y] + d[p, q] - d[x, p] - d[y, q]
                        if cu - _cost(moves[ru] + delta, lu, price, cap[ru]) > tol:
                            lo, hi = ia + 1, ib
                            while lo < hi:
                                route[ru, lo], route[ru, hi] = route[ru, hi], route[ru, lo]
                                lo += 1
                                hi -= 1
                            _rebuild(route, length, pre, moves, where, pos, d, stamp, taken + 1, ru)
                            taken += 1
                            improved = True
                    continue
                # -- 2-opt*, the tails exchanged (ru[..i] + rv[j+1..], rv[..j] + ru[i+1..]),
                #    then head to head (ru[..i] + reversed(rv[..j]),
                #    reversed(ru[i+1..]) + rv[j+1..])
                for head in (False, True):
                    if head:
                        ma = pre[ru, i] + d[u, v] + pre[rv, j]
                        mb = (_tail(pre, moves, length, ru, i + 1) + d[nu, nv]
                              + _tail(pre, moves, length, rv, j + 1))
                        na, nb = i + 1 + j + 1, lu - i - 1 + lv - j - 1
                    else:
                        ma = pre[ru, i] + d[u, nv] + _tail(pre, moves, length, rv, j + 1)
                        mb = pre[rv, j] + d[v, nu] + _tail(pre, moves, length, ru, i + 1)
                        na, nb = i + 1 + lv - j - 1, j + 1 + lu - i - 1  # both keep a task
                    if (cu + cv - _cost(ma, na, price, cap[ru])
                            - _cost(mb, nb, price, cap[rv]) > tol):
                        _exchange(route, length, buf_a, buf_b, ru, rv, i, j, head)
                        _rebuild(route, length, pre, moves, where, pos, d, stamp, taken + 1, ru)
                        _rebuild(route, length, pre, moves, where, pos, d, stamp, taken + 1, rv)
                        if nb == 0:
                            used -= 1
                            vacated = taken + 1
                        taken += 1
                        improved = True
                        break
            # -- u alone on an unused robot
            ru, i = where[u], pos[u]
            lu = length[ru]
            if lu > 1 and used < fleet and (stamp[ru] > last or vacated > last):
                free = -1  # the unused robot with the most battery
                for r in range(n_slots):
                    if length[r] == 0 and (free < 0 or cap[r] > cap[free]):
                        free = r
                pu, nu = _at(route, length, ru, i - 1), _at(route, length, ru, i + 1)
                remove = d[pu, nu] - d[pu, u] - d[u, nu]
                gain = (_cost(moves[ru], lu, price, cap[ru])
                        - _cost(moves[ru] + remove, lu - 1, price, cap[ru])
                        - _cost(d[0, u] + d[u, 0], 1, price, cap[free]))
                if free >= 0 and gain > tol:
                    _remove(route, length, ru, i)
                    _insert(route, length, free, 0, u)
                    _rebuild(route, length, pre, moves, where, pos, d, stamp, taken + 1, ru)
                    _rebuild(route, length, pre, moves, where, pos, d, stamp, taken + 1, free)
                    used += 1
                    taken += 1
                    improved = True
        if not improved:
            break
    return taken


def nearest(d: np.ndarray, k: int) -> np.ndarray:
    """``(n + 1, k)``: each task's k nearest other tasks (row 0, the depot's, unused)."""
    n = d.shape[0] - 1
    k = max(1, min(k, n - 1))
    if n < 2:
        return np.zeros((n + 1, 0), dtype=np.int64)
    tasks = d[1:, 1:].astype(np.float64)
    np.fill_diagonal(tasks, np.inf)  # never oneself
    near = np.argsort(tasks, axis=1, kind="stable")[:, :k] + 1
    return np.vstack([np.zeros((1, k), dtype=np.int64), near.astype(np.int64)])
