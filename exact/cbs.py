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
from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np

from mrta.clock import Deadline
from mrta.collisions import Conflict, Constraint, find_conflicts, positions
from mrta.grid import UNREACHABLE
from mrta.instance import Instance
from mrta.paths.planner import settle_step, trace_back
from mrta.paths.routing_bound import held_karp

INF = math.inf
MAX_ORDERS = 400  # task orders per robot within the slack; beyond, the search gives up


@dataclass(frozen=True)
class Constraints:
    """One robot's constraints: cells it may not be in, cells it must be in, moves it may
    not make (t is the time of the move's start)."""

    forbid: frozenset[tuple[int, int]] = frozenset()  # (t, cell)
    pin: frozenset[tuple[int, int]] = frozenset()  # (t, cell)
    no_move: frozenset[tuple[int, int, int]] = frozenset()  # (t, a, b)

    def add(self, c: Constraint) -> Constraints:
        """These constraints and one branch's of a conflict (mrta.collisions)."""
        return Constraints(self.forbid | set(c.forbid), self.pin | set(c.pin),
                           self.no_move | set(c.no_move))


class GiveUp(Exception):
    """The search cannot settle the partition within its size limits (orders, nodes); the
    time limit is :class:`mrta.clock.OutOfTime`."""


def candidate_orders(d: np.ndarray, tasks: Sequence[int], slack: int,
                     deadline: Deadline | None = None, shortest: int | None = None
                     ) -> list[tuple[int, ...]]:
    """Every order of ``tasks`` (points) whose tour along shortest legs is within ``slack``
    moves of the shortest one, cheapest first; ``shortest``, that tour's length where the
    caller knows it (else Held-Karp's up to :data:`HELD_KARP_MAX` tasks, a greedy tour's
    beyond). Raises :class:`GiveUp` past the order limit, :class:`mrta.clock.OutOfTime`
    past ``deadline``."""
    tasks = list(tasks)
    clock = deadline or Deadline.never()
    found: list[tuple[int, tuple[int, ...]]] = []
    best = [INF]
    calls = [0]
    # every task still to come is entered from another task of the tour (the depot is not
    # passed mid-route): at least its cheapest such arc
    into = {k: min((int(d[i, k]) for i in tasks if i != k), default=0) for k in tasks}

    def dfs(prefix: list[int], length: int, left: set[int], rest: int, limit: float) -> None:
        calls[0] += 1
        if calls[0] % 1024 == 0:  # a call is about a microsecond: the clock every thousand
            clock.check()
        if not left:
            total = length + int(d[prefix[-1], 0])
            found.append((total, tuple(prefix)))
            best[0] = min(best[0], total)
            return
        home = min(int(d[k, 0]) for k in left)  # the last task is one of these
        for j in sorted(left):
            step = int(d[prefix[-1] if prefix else 0, j])
            if step >= UNREACHABLE:
                continue
            # the way on from j: at least d[j, 0] (triangle inequality), and at least the
            # tasks after j, each entered at its cheapest arc, then home from the last
            after = rest - into[j]
            if length + step + max(int(d[j, 0]), after + home) > limit:
                continue
            prefix.append(j)
            left.discard(j)
            dfs(prefix, length + step, left, after, limit)
            left.add(j)
            prefix.pop()
            if len(found) > most:
                raise GiveUp("too many task orders within the slack")

    limit: float = INF  # up to 7 tasks, every order
    exact = False
    if len(tasks) > 7:
        if shortest is None and len(tasks) <= HELD_KARP_MAX:
            length = shortest_tour(d, tasks, clock)
            if not math.isfinite(length):  # no tour along legs that exist
                return []
            shortest = int(length)
        exact = shortest is not None
        limit = (shortest if shortest is not None else _greedy_tour(d, tasks)) + slack
    # from the shortest tour's length every order found is within the slack: past
    # MAX_ORDERS the answer is known (a greedy start finds orders above it too)
    most = MAX_ORDERS if exact else 50 * MAX_ORDERS
    dfs([], 0, set(tasks), sum(into.values()), limit)
    if not found:
        return []
    shortest = min(t for t, _ in found)
    orders = sorted((t, o) for t, o in found if t <= shortest + slack)
    if len(orders) > MAX_ORDERS:
        raise GiveUp(f"{len(orders)} task orders within the slack")
    return [o for _, o in orders]


HELD_KARP_MAX = 16  # tasks (0.1 s of Held-Karp at 16): beyond, a greedy tour starts the
# order search


def shortest_tour(d: np.ndarray, tasks: Sequence[int], deadline: Deadline | None = None
                  ) -> float:
    """The fewest moves of a tour from the depot (row 0) through ``tasks`` and back, along
    shortest legs (:func:`mrta.paths.routing_bound.held_karp` on their rows of ``d``; inf
    if a leg does not exist). Raises :class:`mrta.clock.OutOfTime` past ``deadline``."""
    if not len(tasks):
        return 0.0
    points = [0, *tasks]
    sub = d[np.ix_(points, points)].astype(np.float64)
    sub[sub >= UNREACHABLE] = np.inf
    h, _ = held_karp(sub, deadline)
    return float(np.min(h[-1] + sub[1:, 0]))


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
                 horizon: int, deadline: Deadline | None = None):
        self.inst = inst
        self.orders = orders
        self.deadline = deadline or Deadline.never()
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
                self.deadline.check()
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
    accepted: frozenset[Conflict] = field(compare=False)


def collisions(inst: Instance, paths: Sequence[Sequence[int]]) -> list[Conflict]:
    """Every collision of the rules counted, one per robot pair, earliest first (at one step
    in the rules' registry order, then by robots): :func:`mrta.collisions.find_conflicts`."""
    return find_conflicts(positions(paths, inst.depot), inst.depot, inst.conflicts)


def settle(inst: Instance, subsets: Sequence[Sequence[int]], cutoff: float,
           deadline: Deadline | float | None, max_nodes: int = 20_000
           ) -> tuple[float, list[list[int]] | None, bool]:
    """The cheapest plan for robots serving these task sets (points 1..n), if it costs less
    than ``cutoff``. Returns (its cost or ``cutoff``, its paths or None, proven): proven True
    means the cost is exact (or nothing of this partition costs less than ``cutoff``).
    Raises :class:`GiveUp` when an order list or the node limit is too large, and
    :class:`mrta.clock.OutOfTime` once ``deadline`` has passed."""
    clock = Deadline.of(deadline)
    d = inst.paths.matrix
    dc, pen = inst.distance_cost, inst.penalty
    tours = []
    for sub in subsets:
        if len(sub) <= HELD_KARP_MAX:
            length = shortest_tour(d, sub, clock)
            if not math.isfinite(length):  # a task set no robot can tour
                return cutoff, None, True
            tours.append(int(length))
            continue
        orders = candidate_orders(d, sub, 0, clock)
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
        orders = candidate_orders(d, sub, slack, clock, shortest=tour)
        services = inst.service_time * len(sub)
        horizon = inst.battery if inst.allow_wait else min(inst.battery,
                                                              tour + slack + services)
        lows.append(LowLevel(inst, orders, slack, horizon, clock))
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
        clock.check()
        c = found[0]
        a, b = c.robots
        avoid_a, avoid_b = c.constraints()  # what each robot must not do to avoid it
        take_a, take_b = c.pins()  # what each robot does in it
        a_avoids, a_does = node.cons[a].add(avoid_a), node.cons[a].add(take_a)
        b_avoids, b_does = node.cons[b].add(avoid_b), node.cons[b].add(take_b)
        children = [(a, a_avoids, -1, node.cons[b], False),  # 1. a avoids it
                    (a, a_does, b, b_avoids, False)]  # 2. a does it, b avoids it
        if not inst.forbid:  # forbid: a collision is never accepted (CBS in its first form)
            children.append((a, a_does, b, b_does, True))  # 3. both: accepted and paid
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
