"""The collision sub-problem of one partition, settled exactly: conflict-based search over the
partition's robots with collisions as cost (the shape of CBS-TA / MG-TAPF; docs/exact.md).

Robot k serves task set S_k, in any order, along any path within the battery. The search tree's
nodes hold constraints per robot; a node's bound is the sum of each robot's cheapest path under
its constraints plus the penalty of the collisions the node has *accepted*. At the earliest
collision (robots a, b, cell v, time t) that the node has not accepted, three children split
the node's solutions exactly:

1. a is not in v at t;
2. a is in v at t, b is not;
3. both are in v at t: the collision is accepted (its penalty is paid in the bound).

(Swap collisions the same way, with "a moves u -> v at t" for "a is in v at t".) A node whose
paths collide only where it accepted is a solution at its bound; best-first, the first one is
the optimum. The low level is a space-time dynamic programme per robot and task order
(:func:`plan`), exact over the corridor of cells that a path cheaper than the cutoff can reach:
with v(P) the partition's routing value, every robot's moves exceed its shortest tour by at most
Delta = (cutoff - v(P)) / distance_cost, so every order it may take has a tour within Delta of
the shortest, and every cell it visits lies within Delta extra moves of the leg it is on.
"""

from __future__ import annotations

import heapq
import itertools
import math
import time
from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np

from mrta.grid import UNREACHABLE
from mrta.instance import Instance
from mrta.planner import settle_step, trace_back

INF = math.inf
MAX_ORDERS = 400  # task orders per robot within the slack; beyond, the search gives up


@dataclass(frozen=True)
class Constraints:
    """One robot's constraints: cells it may not be in, cells it must be in, moves it may
    not make (t is the time of the move's start)."""

    forbid: frozenset[tuple[int, int]] = frozenset()  # (t, cell)
    pin: frozenset[tuple[int, int]] = frozenset()  # (t, cell)
    no_move: frozenset[tuple[int, int, int]] = frozenset()  # (t, a, b)

    def add(self, forbid: tuple[int, int] | None = None, pin: tuple[int, int] | None = None,
            no_move: tuple[int, int, int] | None = None) -> Constraints:
        return Constraints(self.forbid | ({forbid} if forbid else set()),
                           self.pin | ({pin} if pin else set()),
                           self.no_move | ({no_move} if no_move else set()))


class GiveUp(Exception):
    """The search cannot settle the partition within its limits (orders, time)."""


def candidate_orders(d: np.ndarray, tasks: Sequence[int], slack: int) -> list[tuple[int, ...]]:
    """Every order of ``tasks`` (points) whose tour along shortest legs is within ``slack``
    moves of the shortest one, cheapest first."""
    tasks = list(tasks)
    found: list[tuple[int, tuple[int, ...]]] = []
    best = [INF]

    def dfs(prefix: list[int], length: int, left: set[int], limit: float) -> None:
        if not left:
            total = length + int(d[prefix[-1], 0])
            found.append((total, tuple(prefix)))
            best[0] = min(best[0], total)
            return
        for j in sorted(left):
            step = int(d[prefix[-1] if prefix else 0, j])
            if step >= UNREACHABLE:
                continue
            # the way home from j is at least d[j, 0] (triangle inequality)
            if length + step + int(d[j, 0]) > limit:
                continue
            prefix.append(j)
            left.discard(j)
            dfs(prefix, length + step, left, limit)
            left.add(j)
            prefix.pop()
            if len(found) > 50 * MAX_ORDERS:
                raise GiveUp("too many task orders within the slack")

    dfs([], 0, set(tasks), INF if len(tasks) <= 7 else _greedy_tour(d, tasks) + slack)
    if not found:
        return []
    shortest = min(t for t, _ in found)
    orders = sorted((t, o) for t, o in found if t <= shortest + slack)
    if len(orders) > MAX_ORDERS:
        raise GiveUp(f"{len(orders)} task orders within the slack")
    return [o for _, o in orders]


def _greedy_tour(d: np.ndarray, tasks: Sequence[int]) -> float:
    """A tour length to start the order search from (the best of nearest-neighbour tours)."""
    best = INF
    for first in tasks:
        order, left = [first], set(tasks) - {first}
        while left:
            nxt = min(left, key=lambda j: int(d[order[-1], j]))
            order.append(nxt)
            left.discard(nxt)
        stops = [0, *order, 0]
        best = min(best, sum(int(d[a, b]) for a, b in itertools.pairwise(stops)))
    return best


class LowLevel:
    """The space-time programme of one robot over a corridor, for fixed task orders."""

    def __init__(self, inst: Instance, orders: list[tuple[int, ...]], slack: int,
                 horizon: int):
        self.inst = inst
        self.orders = orders
        legs = {leg for order in orders for leg in itertools.pairwise([0, *order, 0])}
        self.cells = np.union1d(inst.paths.corridor(legs, slack), [inst.depot])
        local = np.full(inst.grid.size + 1, -1, dtype=np.int64)
        local[self.cells] = np.arange(len(self.cells))
        self.local = local
        self.nb = local[inst.grid.neighbors_of(self.cells)]
        self.depot = int(local[inst.depot])
        self.horizon = horizon
        self.cache: dict[Constraints, tuple[float, list[int] | None]] = {}

    def best(self, cons: Constraints) -> tuple[float, list[int] | None]:
        """(distance cost, path) of the cheapest path over every order, under ``cons``."""
        if cons not in self.cache:
            best: tuple[float, list[int] | None] = (INF, None)
            for order in self.orders:
                c, p = self.plan(order, cons)
                if c < best[0] - 1e-9:
                    best = (c, p)
            self.cache[cons] = best
        return self.cache[cons]

    def plan(self, order: tuple[int, ...], cons: Constraints) -> tuple[float, list[int] | None]:
        inst = self.inst
        s, dc = inst.service_time, inst.distance_cost
        nb, depot = self.nb, self.depot
        n_cells, n_dirs = nb.shape
        targets = [int(self.local[inst.tasks[j - 1]]) for j in order]
        if min(targets) < 0:
            return INF, None
        m = len(targets)
        forbid: dict[int, list[int]] = {}
        for t, c in cons.forbid:
            if self.local[c] >= 0:
                forbid.setdefault(t, []).append(int(self.local[c]))
        pin: dict[int, int] = {}
        for t, c in cons.pin:
            lc = int(self.local[c])
            if lc < 0 or pin.get(t, lc) != lc:
                return INF, None
            pin[t] = lc
        no_move: dict[int, list[tuple[int, int]]] = {}
        for t, a, b in cons.no_move:
            la, lb = int(self.local[a]), int(self.local[b])
            if la >= 0 and lb >= 0:
                no_move.setdefault(t, []).append((la, lb))
        last_pin = max(pin, default=-1)
        wait_code, serve_code, depot_wait_code, instant_code = (
            n_dirs, n_dirs + 1, n_dirs + 2, n_dirs + 3)
        valid = nb >= 0
        src = np.where(valid, nb, 0)
        cost = np.full((m + 1, n_cells), INF)
        cost[0, depot] = 0.0
        back = [np.full((m + 1, n_cells), -1, dtype=np.int8)]
        pending: dict[int, list[tuple[int, float]]] = {}
        best_end, end_t, end_cell = INF, -1, -1

        def allowed_stay(j: int, t0: int, t1: int) -> bool:
            for t in range(t0, t1 + 1):
                if t in pin and pin[t] != j:
                    return False
                if j in forbid.get(t, ()):
                    return False
            return True

        depot_nbrs = nb[depot][nb[depot] >= 0]
        for t in range(self.horizon):
            if s > 0:
                for k, j in enumerate(targets):
                    if np.isfinite(cost[k, j]) and t + s <= self.horizon and allowed_stay(
                            j, t + 1, t + s):
                        pending.setdefault(t + s, []).append((k + 1, float(cost[k, j])))
            if depot_nbrs.size and t + 1 > last_pin:
                into = cost[m, depot_nbrs]
                i = int(np.argmin(into))
                if into[i] + dc < best_end - 1e-9:
                    best_end, end_t, end_cell = float(into[i] + dc), t + 1, int(depot_nbrs[i])
            floor = min([float(cost.min())] + [c for v in pending.values() for _, c in v])
            if floor + dc >= best_end - 1e-9 and t + 1 > last_pin:
                break
            if not np.isfinite(floor):
                break
            gathered = cost[:, src]
            gathered[:, ~valid] = INF
            gathered += dc
            for a, b in no_move.get(t, ()):  # a -> b at t: b's slot pointing back to a
                slot = np.flatnonzero(nb[b] == a)
                if slot.size:
                    gathered[:, b, slot[0]] = INF
            arg = gathered.argmin(axis=2)
            new = np.take_along_axis(gathered, arg[:, :, None], axis=2)[:, :, 0]
            arg = arg.astype(np.int8)
            if inst.allow_wait:
                better = cost < new
                new = np.where(better, cost, new)
                arg = np.where(better, np.int8(wait_code), arg)
            settle_step(inst, new, arg, cost, depot, pending.pop(t + 1, []), targets, 0.0,
                        depot_wait_code, serve_code, instant_code)
            for f in forbid.get(t + 1, ()):
                new[:, f] = INF
            if t + 1 in pin:
                keep = new[:, pin[t + 1]].copy()
                new[:] = INF
                new[:, pin[t + 1]] = keep
            back.append(arg)
            cost = new
        if end_t < 0:
            return INF, None
        path = trace_back(nb, depot, s, back, end_t, end_cell, m, wait_code, serve_code,
                          depot_wait_code, instant_code)
        return best_end, [int(self.cells[c]) for c in path]


@dataclass(order=True)
class _Node:
    bound: float
    conflicts: int
    seq: int
    cons: tuple[Constraints, ...] = field(compare=False)
    paths: tuple[tuple[int, ...], ...] = field(compare=False)
    costs: tuple[float, ...] = field(compare=False)
    accepted: frozenset[tuple[object, ...]] = field(compare=False)


def collisions(inst: Instance, paths: Sequence[Sequence[int]]) -> list[tuple[object, ...]]:
    """Every collision as a key: ("v", a, b, t, cell) or ("s", a, b, t, u, v), earliest first."""
    out: list[tuple[object, ...]] = []
    depot = inst.depot
    horizon = max(len(p) for p in paths)
    pos = np.full((len(paths), horizon + 1), depot, dtype=np.int64)
    for k, p in enumerate(paths):
        pos[k, : len(p)] = p
    for t in range(horizon):
        if inst.vertex_conflicts:
            for a, b in itertools.combinations(range(len(paths)), 2):
                if pos[a, t] == pos[b, t] and pos[a, t] != depot:
                    out.append(("v", a, b, t, int(pos[a, t])))
        if inst.swap_conflicts:
            for a, b in itertools.combinations(range(len(paths)), 2):
                u, v = int(pos[a, t]), int(pos[a, t + 1])
                if (u != v and u != depot and v != depot and pos[b, t] == v
                        and pos[b, t + 1] == u):
                    out.append(("s", a, b, t, u, v))
    return out


def settle(inst: Instance, subsets: Sequence[Sequence[int]], cutoff: float,
           deadline: float | None, max_nodes: int = 20_000
           ) -> tuple[float, list[list[int]] | None, bool]:
    """The cheapest plan for robots serving these task sets (points 1..n), if it costs less
    than ``cutoff``. Returns (its cost or ``cutoff``, its paths or None, proven): proven True
    means the cost is exact (or nothing of this partition costs less than ``cutoff``).
    Raises :class:`GiveUp` when an order list or the node limit is too large."""
    d = inst.paths.matrix
    dc, pen = inst.distance_cost, inst.penalty
    tours = []
    for sub in subsets:
        orders = candidate_orders(d, sub, 0)
        stops = [0, *orders[0], 0]
        tours.append(sum(int(d[a, b]) for a, b in itertools.pairwise(stops)))
    value = inst.fixed_cost * len(subsets) + dc * sum(tours)
    if value >= cutoff - 1e-9:
        return cutoff, None, True
    slack = inst.battery  # no robot makes more moves than the battery
    if dc > 0 and math.isfinite(cutoff):
        slack = min(slack, math.floor((cutoff - value) / dc - 1e-9))
    lows = []
    for sub, tour in zip(subsets, tours, strict=True):
        orders = candidate_orders(d, sub, slack)
        services = inst.service_time * len(sub)
        horizon = inst.battery if inst.allow_wait else min(inst.battery,
                                                              tour + slack + services)
        lows.append(LowLevel(inst, orders, slack, horizon))
    seq = itertools.count()
    cons0 = tuple(Constraints() for _ in subsets)
    first = [lo.best(c) for lo, c in zip(lows, cons0, strict=True)]
    if any(p is None for _, p in first):
        return cutoff, None, True
    fixed = inst.fixed_cost * len(subsets)
    root_paths = tuple(tuple(p) for _, p in first if p is not None)
    root = _Node(fixed + sum(c for c, _ in first), 0, next(seq), cons0, root_paths,
                 tuple(c for c, _ in first), frozenset())
    heap = [root]
    nodes = 0
    while heap:
        node = heapq.heappop(heap)
        if node.bound >= cutoff - 1e-9:
            return cutoff, None, True
        found = [c for c in collisions(inst, node.paths) if c not in node.accepted]
        if not found:
            return node.bound, [list(p) for p in node.paths], True
        nodes += 1
        if nodes > max_nodes:
            raise GiveUp(f"more than {max_nodes} search nodes")
        if deadline is not None and time.perf_counter() > deadline:
            raise GiveUp("the time limit")
        c = found[0]
        a, b, t = int(c[1]), int(c[2]), int(c[3])  # type: ignore[call-overload]
        if c[0] == "v":
            cell = int(c[4])  # type: ignore[call-overload]
            a_avoids = node.cons[a].add(forbid=(t, cell))
            a_does = node.cons[a].add(pin=(t, cell))
            b_avoids = node.cons[b].add(forbid=(t, cell))
            b_does = node.cons[b].add(pin=(t, cell))
        else:  # a moves u -> v while b moves v -> u
            u, v = int(c[4]), int(c[5])  # type: ignore[call-overload]
            a_avoids = node.cons[a].add(no_move=(t, u, v))
            a_does = node.cons[a].add(pin=(t, u)).add(pin=(t + 1, v))
            b_avoids = node.cons[b].add(no_move=(t, v, u))
            b_does = node.cons[b].add(pin=(t, v)).add(pin=(t + 1, u))
        children = [(a, a_avoids, -1, node.cons[b], False),  # 1. a avoids it
                    (a, a_does, b, b_avoids, False),  # 2. a does it, b avoids it
                    (a, a_does, b, b_does, True)]  # 3. both: accepted and paid
        for ra, consa, rb, consb, accept in children:
            cons = list(node.cons)
            paths = list(node.paths)
            costs = list(node.costs)
            ok = True
            for r, cr in ((ra, consa), (rb, consb)):
                if r < 0:
                    continue
                cons[r] = cr
                cost_r, path_r = lows[r].best(cr)
                if path_r is None:
                    ok = False
                    break
                paths[r], costs[r] = tuple(path_r), cost_r
            if not ok:
                continue
            accepted = node.accepted | {c} if accept else node.accepted
            bound = fixed + sum(costs) + pen * len(accepted)
            if bound >= cutoff - 1e-9:
                continue
            left = sum(1 for x in collisions(inst, paths) if x not in accepted)
            heapq.heappush(heap, _Node(bound, left, next(seq), tuple(cons), tuple(paths),
                                       tuple(costs), frozenset(accepted)))
    return cutoff, None, True
