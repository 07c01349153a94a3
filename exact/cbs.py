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
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field

import numpy as np

from mrta.clock import Deadline
from mrta.collisions import Conflict, Constraint, find_conflicts, positions
from mrta.compiled import constrained_tour
from mrta.grid import UNREACHABLE
from mrta.instance import Instance
from mrta.paths.planner import trace_back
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


HELD_KARP_MAX = 19  # tasks (1.2 s and 40 MB of Held-Karp at 19, 0.1 s at 16): beyond, a
# depth-first search enumerates the orders (:func:`_depth_first`)


class Orders:
    """One robot's task orders (points of ``d``), cheapest tour along shortest legs first.

    Up to :data:`HELD_KARP_MAX` tasks, Held-Karp's table (the fewest moves from the depot
    through every subset, ending at each of its tasks) is the exact cost of every unfinished
    order, so a best-first search built backwards from the depot (the last task first) pops
    the orders one at a time, each after at most one pop per task: an order costs what it
    takes to make, and only the orders asked for are made (the conflict-based search stops
    asking once an order's tour alone costs more than the path it has). Beyond, every order
    within the slack is enumerated up front (:func:`_depth_first`). ``shortest`` is the
    shortest tour's moves (None where no tour along existing legs exists); :meth:`within`
    sets the slack before the first :meth:`get`.
    """

    def __init__(self, d: np.ndarray, tasks: Sequence[int], deadline: Deadline | None = None):
        self.d = d
        self.tasks = list(tasks)
        self.clock = deadline or Deadline.never()
        self.made: list[tuple[int, tuple[int, ...]]] = []  # (moves, order), cheapest first
        self.heap: list[tuple[float, int, int, int, tuple[int, ...], float]] | None = None
        self.table: np.ndarray | None = None
        self.limit = INF
        self.pops = 0
        n = len(self.tasks)
        if n == 0:
            self.shortest: int | None = 0
            self.made = [(0, ())]
            return
        if n > HELD_KARP_MAX:
            first = _depth_first(d, self.tasks, 0, self.clock, None)
            self.shortest = first[0][0] if first else None
            return
        points = [0, *self.tasks]
        sub = d[np.ix_(points, points)].astype(np.float64)
        sub[sub >= UNREACHABLE] = np.inf
        h, _ = held_karp(sub, self.clock)
        best = float(np.min(h[-1] + sub[1:, 0]))
        self.shortest = int(best) if math.isfinite(best) else None
        self.table, self.sub = h.astype(np.float32), sub  # moves are integers: exact

    def within(self, slack: int) -> Orders:
        """Make only orders within ``slack`` moves of the shortest tour (from now on)."""
        if self.shortest is None:
            return self
        self.limit = self.shortest + slack
        if not self.tasks:
            return self
        self.made = []
        if self.table is None:
            if len(self.tasks) > HELD_KARP_MAX:
                self.made = _depth_first(self.d, self.tasks, slack, self.clock, self.shortest)
            return self
        n = len(self.tasks)
        full = (1 << n) - 1
        self.heap = []
        for j in range(n):
            back = float(self.sub[j + 1, 0])
            f = float(self.table[full, j]) + back
            if f <= self.limit:
                self.heap.append((f, j, full, j, (), back))
        heapq.heapify(self.heap)
        return self

    def get(self, i: int) -> tuple[int, tuple[int, ...]] | None:
        """The i-th cheapest order within the slack as (moves, order), None past the last."""
        while len(self.made) <= i and self.heap:
            self._pop()
        return self.made[i] if i < len(self.made) else None

    def _pop(self) -> None:
        assert self.heap is not None and self.table is not None
        self.pops += 1
        if self.pops % 1024 == 0:
            self.clock.check()
        f, _, s, j, after, g = heapq.heappop(self.heap)
        rest = s ^ (1 << j)
        if not rest:  # j is the first task: f is the whole tour
            self.made.append((int(f), tuple(self.tasks[k] for k in (j, *after))))
            return
        order = (j, *after)
        table, sub = self.table, self.sub
        for i in range(len(self.tasks)):
            if rest >> i & 1:
                gi = g + float(sub[i + 1, j + 1])
                fi = float(table[rest, i]) + gi
                if fi <= self.limit:
                    heapq.heappush(self.heap, (fi, self.pops * 64 + i, rest, i, order, gi))


def _depth_first(d: np.ndarray, tasks: Sequence[int], slack: int, clock: Deadline,
                 shortest: int | None) -> list[tuple[int, tuple[int, ...]]]:
    """(moves, order) of every order within ``slack`` of the shortest tour, cheapest first,
    by a depth-first search that prunes on the cheapest way into every task still to come.
    Its limit is ``shortest + slack``; without ``shortest`` (slack 0 only), a greedy tour's,
    lowered to each shorter tour found (branch and bound). Raises :class:`GiveUp` past
    :data:`MAX_ORDERS` orders within the slack."""
    if shortest is None and slack:
        raise ValueError("the shortest tour is needed for a slack")
    found: list[tuple[int, tuple[int, ...]]] = []
    calls = [0]
    limit = [(shortest if shortest is not None else _greedy_tour(d, tasks)) + slack]
    # every task still to come is entered from another task of the tour (the depot is not
    # passed mid-route): at least its cheapest such arc
    into = {k: min((int(d[i, k]) for i in tasks if i != k), default=0) for k in tasks}

    def dfs(prefix: list[int], length: int, left: set[int], rest: int) -> None:
        calls[0] += 1
        if calls[0] % 1024 == 0:  # a call is about a microsecond: the clock every thousand
            clock.check()
        if not left:
            total = length + int(d[prefix[-1], 0])
            if shortest is None and total < limit[0]:  # a shorter tour: the new limit
                limit[0] = total
                found.clear()
            found.append((total, tuple(prefix)))
            if len(found) > MAX_ORDERS:
                raise GiveUp("too many task orders within the slack")
            return
        home = min(int(d[k, 0]) for k in left)  # the last task is one of these
        for j in sorted(left):
            step = int(d[prefix[-1] if prefix else 0, j])
            if step >= UNREACHABLE:
                continue
            # the way on from j: at least d[j, 0] (triangle inequality), and at least the
            # tasks after j, each entered at its cheapest arc, then home from the last
            after = rest - into[j]
            if length + step + max(int(d[j, 0]), after + home) > limit[0]:
                continue
            prefix.append(j)
            left.discard(j)
            dfs(prefix, length + step, left, after)
            left.add(j)
            prefix.pop()

    dfs([], 0, set(tasks), sum(into.values()))
    return sorted(found)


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


@dataclass(frozen=True)
class _Frame:
    """One order's corridor: its cells (sorted), their neighbours as corridor indices (-1
    none) and the depot's index."""

    cells: np.ndarray
    nb: np.ndarray
    depot: int
    ahead: np.ndarray  # [stage k, cell]: the fewest moves left (to the order's task k, on)
    moves: int  # the order's tour along shortest legs
    extra: int  # moves a path along the order may make beyond its tour
    live_k: np.ndarray  # the (stage, cell) pairs a path within the slack can be in
    live_c: np.ndarray

    def at(self, cell: int) -> int:
        """The corridor index of a grid cell, -1 outside."""
        k = int(np.searchsorted(self.cells, cell))
        return k if k < len(self.cells) and int(self.cells[k]) == cell else -1


class LowLevel:
    """The space-time programme of one robot, over each task order's corridor, for the
    orders of an :class:`Orders` stream (within ``slack`` moves of the shortest tour)."""

    def __init__(self, inst: Instance, orders: Orders, slack: int, horizon: int,
                 deadline: Deadline | None = None):
        self.inst = inst
        self.orders = orders
        self.slack = slack
        self.deadline = deadline or Deadline.never()
        self.horizon = horizon
        self.frames: dict[tuple[int, ...], _Frame] = {}
        self.cache: dict[Constraints, tuple[float, list[int] | None]] = {}

    def best(self, cons: Constraints) -> tuple[float, list[int] | None]:
        """(distance cost, path) of the cheapest path over every order, under ``cons``.

        Orders come cheapest tour first, and a path along an order makes at least its tour's
        moves, so the search stops at the first order whose tour alone costs as much as the
        best path found. Raises :class:`GiveUp` past :data:`MAX_ORDERS` orders planned."""
        if cons not in self.cache:
            dc = self.inst.distance_cost
            best: tuple[float, list[int] | None] = (INF, None)
            i = 0
            while (item := self.orders.get(i)) is not None:
                moves, order = item
                if dc > 0 and dc * moves >= best[0] - 1e-9:
                    break
                if i == MAX_ORDERS:
                    raise GiveUp("too many task orders to plan within the slack")
                self.deadline.check()
                c, p = self.plan(order, cons, self._frame(order, moves))
                if c < best[0] - 1e-9:
                    best = (c, p)
                i += 1
            self.cache[cons] = best
        return self.cache[cons]

    def _frame(self, order: tuple[int, ...], moves: int) -> _Frame:
        """The order's corridor: a path along it within the slack makes at most ``slack -
        (moves - shortest)`` extra moves, so no cell further off its legs is reached."""
        if order not in self.frames:
            inst = self.inst
            extra = self.slack - (moves - (self.orders.shortest or 0))
            cells = np.union1d(inst.paths.corridor(itertools.pairwise([0, *order, 0]), extra),
                               [inst.depot]).astype(np.int64)
            nbrs = inst.grid.neighbors_of(cells)
            k = np.minimum(np.searchsorted(cells, nbrs), len(cells) - 1)
            nb = np.where((nbrs >= 0) & (cells[k] == nbrs), k, -1)
            # stage k (k tasks served): the moves made are at least the legs to the point
            # served last (the depot at k = 0) plus its moves to the cell; those left, the
            # moves from the cell to the next stop plus the legs after it
            points = [0, *order]
            legs = [int(inst.paths.matrix[a, b]) for a, b in itertools.pairwise([*points, 0])]
            rows = inst.paths.dist[np.asarray(points)][:, inst.grid.index[cells]].astype(np.float64)
            rows[rows < 0] = INF
            depot = int(np.searchsorted(cells, inst.depot))
            rows[1:, depot] = inst.paths.matrix[0, order]  # rows of d leave the depot
            rows[0, depot] = 0.0
            before = np.concatenate(([0], np.cumsum(legs)))  # [k]: the legs to point k
            after = before[-1] - before  # [k]: the legs from point k home
            ahead = rows[np.roll(np.arange(len(points)), -1)] + after[1:, None]
            done = rows + before[:-1, None]
            done[1:, depot] = INF  # the depot is not passed mid-route
            live_k, live_c = np.nonzero(done + ahead <= moves + extra)
            self.frames[order] = _Frame(cells, nb, depot, ahead, moves, extra,
                                        live_k.astype(np.int64), live_c.astype(np.int64))
        return self.frames[order]

    def plan(self, order: tuple[int, ...], cons: Constraints, frame: _Frame
             ) -> tuple[float, list[int] | None]:
        inst = self.inst
        s, dc = inst.service_time, inst.distance_cost
        nb, depot = frame.nb, frame.depot
        n_cells, n_dirs = nb.shape
        targets = [frame.at(inst.tasks[j - 1]) for j in order]
        if min(targets) < 0:
            return INF, None
        m = len(targets)
        horizon = self.horizon
        if inst.allow_wait:
            # after the last constrained step nothing stops the robot: the cheapest way on
            # from any state there drives without waiting, at most its tour's moves plus the
            # slack's plus the services, so an optimum ends by then
            last = max([t for t, _ in cons.forbid] + [t for t, _ in cons.pin]
                       + [t + 1 for t, _, _ in cons.no_move], default=0)
            horizon = min(horizon, last + 1 + frame.moves + frame.extra + s * m)
        pin_at = np.full(horizon + 2, -1, dtype=np.int64)
        for t, c in cons.pin:
            lc = frame.at(c)
            if lc < 0 or t >= horizon or pin_at[t] not in (-1, lc):
                return INF, None  # a pin outside the corridor, past the horizon, or two
            pin_at[t] = lc
        last_pin = max((t for t, _ in cons.pin), default=-1)
        barred = sorted((t, lc) for t, c in cons.forbid
                        if t <= horizon + 1 and (lc := frame.at(c)) >= 0)
        moves = []
        for t, a, b in cons.no_move:  # a -> b at t: b's slot pointing back to a
            la, lb = frame.at(a), frame.at(b)
            if la >= 0 and lb >= 0 and t <= horizon:
                slot = np.flatnonzero(nb[lb] == la)
                if slot.size:
                    moves.append((t, lb, int(slot[0])))
        moves.sort()

        def by_step(times: list[int]) -> np.ndarray:
            return np.searchsorted(np.asarray(times, dtype=np.int64),
                                   np.arange(horizon + 2), side="left").astype(np.int64)

        back = np.empty((horizon + 1, m + 1, n_cells), dtype=np.int8)
        best_end, end_t, end_cell = constrained_tour(
            nb, depot, np.asarray(targets, dtype=np.int64), s, dc, inst.allow_wait, horizon,
            frame.live_k, frame.live_c, dc * frame.ahead,
            by_step([t for t, _ in barred]), np.asarray([c for _, c in barred], dtype=np.int64),
            pin_at, last_pin, by_step([t for t, _, _ in moves]),
            np.asarray([b for _, b, _ in moves], dtype=np.int64),
            np.asarray([k for _, _, k in moves], dtype=np.int64), back)
        wait_code, serve_code, depot_wait_code, instant_code = (
            n_dirs, n_dirs + 1, n_dirs + 2, n_dirs + 3)
        if end_t < 0:
            return INF, None
        path = trace_back(nb, depot, s, list(back[:end_t + 1]), end_t, end_cell, m,
                          wait_code, serve_code, depot_wait_code, instant_code)
        return best_end, [int(frame.cells[c]) for c in path]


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


FIRST_SLACK = 4  # moves of the first round's slack; each round after has four times more


def settle(inst: Instance, subsets: Sequence[Sequence[int]], cutoff: float,
           deadline: Deadline | float | None, max_nodes: int = 20_000,
           proven: Callable[[float], None] | None = None
           ) -> tuple[float, list[list[int]] | None, bool]:
    """The cheapest plan for robots serving these task sets (points 1..n), if it costs less
    than ``cutoff``. Returns (its cost or ``cutoff``, its paths or None, proven): proven True
    means the cost is exact (or nothing of this partition costs less than ``cutoff``).

    The search runs in rounds of growing slack (iterative deepening on the cutoff): a round
    with cutoff c searches only the orders and cells that a plan cheaper than c can use, so
    an optimum close to the partition's routing value is found in small corridors; a round
    that finds nothing below c proves that much, and ``proven(c)`` hears of it. Raises
    :class:`GiveUp` when an order list or the node limit is too large, and
    :class:`mrta.clock.OutOfTime` once ``deadline`` has passed."""
    clock = Deadline.of(deadline)
    d = inst.paths.matrix
    dc = inst.distance_cost
    streams = [Orders(d, sub, clock) for sub in subsets]
    if any(o.shortest is None for o in streams):  # a task set no robot can tour
        return cutoff, None, True
    tours = [o.shortest or 0 for o in streams]
    value = inst.fixed_cost * len(subsets) + dc * sum(tours)
    if value >= cutoff - 1e-9:
        return cutoff, None, True
    extra = FIRST_SLACK
    while True:
        # no robot makes more moves than the battery; below the cutoff, no more than its slack
        slack = inst.battery
        if dc > 0 and math.isfinite(cutoff):
            slack = min(slack, math.floor((cutoff - value) / dc - 1e-9))
        last = dc <= 0 or extra >= slack
        bar = cutoff if last else value + dc * (extra + 0.5)
        slack = slack if last else extra
        lows = []
        for sub, tour, orders in zip(subsets, tours, streams, strict=True):
            services = inst.service_time * len(sub)
            horizon = inst.battery if inst.allow_wait else min(inst.battery,
                                                                  tour + slack + services)
            lows.append(LowLevel(inst, orders.within(slack), slack, horizon, clock))
        cost, paths = _search(inst, lows, bar, clock, max_nodes)
        if paths is not None or last:
            return cost, paths, True
        if proven is not None:
            proven(bar)
        extra *= 4


def _search(inst: Instance, lows: Sequence[LowLevel], cutoff: float, clock: Deadline,
            max_nodes: int) -> tuple[float, list[list[int]] | None]:
    """Best-first conflict-based search over the robots' low levels: the cheapest plan below
    ``cutoff`` as (cost, paths), else (cutoff, None)."""
    pen = inst.penalty
    seq = itertools.count()
    cons0 = tuple(Constraints() for _ in lows)
    first = [lo.best(c) for lo, c in zip(lows, cons0, strict=True)]
    if any(p is None for _, p in first):
        return cutoff, None
    fixed = inst.fixed_cost * len(lows)
    root_paths = tuple(tuple(p) for _, p in first if p is not None)
    root = _Node(fixed + sum(c for c, _ in first), 0, next(seq), cons0, root_paths,
                 tuple(c for c, _ in first), frozenset())
    heap = [root]
    nodes = 0
    while heap:
        node = heapq.heappop(heap)
        if node.bound >= cutoff - 1e-9:
            return cutoff, None
        found = [c for c in collisions(inst, node.paths) if c not in node.accepted]
        if not found:
            return node.bound, [list(p) for p in node.paths]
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
    return cutoff, None
