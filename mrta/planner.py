"""Collision-aware path planning for fixed task orders: a space-time dynamic programme per robot
against a reservation table of the other robots, repeated robot by robot.

For one robot serving tasks j_1..j_m in order, the state at time t is (k, cell): k tasks served.
Each step moves to a neighbour (distance cost), waits (where ``allow_wait``; no distance cost)
or serves the next task (stays ``service_time`` steps); every step pays the penalty for the
collisions it makes with the other robots' reserved cells and edges. The programme is exact for
one robot given the others, so re-planning a robot never raises the total cost.

The rule variants: moves are the grid's (``motion.corner_cutting``); under
``tasks.pass_through = false`` the robot enters no task cell but its next task's, serves a task
the step it arrives, and never waits in a task cell.
"""

from __future__ import annotations

import itertools
import time
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from mrta.collisions import count_collisions, positions
from mrta.instance import Instance
from mrta.routes import PathBook, route_moves
from mrta.solution import Route, Solution, Status
from mrta.stagger import stagger
from mrta.validate import certify

EPS = 1e-7  # per time step: among equal costs, return earlier


@dataclass
class Reservations:
    """Cells and edges the other robots hold: occupancy per (t, cell) and moves per t.

    Occupancy is kept sparse, as the sorted keys ``t * cells + cell`` of every robot off the
    depot (a million-cell map with a horizon of thousands of steps has billions of (t, cell)
    pairs, of which the robots hold a few thousand); :meth:`occupancy` spreads them over a
    search's corridor. The times end two steps after the longest of the other paths (every
    robot is back on the depot then, and the depot never counts), not at the battery.
    ``end`` is the first time from which every other robot is on the depot.
    """

    keys: np.ndarray  # sorted int64 t * cells + cell, one per robot off the depot at t
    cells: int  # the grid's size
    horizon: int  # longest path + 2: no robot is off the depot from here on
    moves: list[list[tuple[int, int]]]  # moves[t]: (a, b) for a robot going a -> b at t
    end: int = 0

    @classmethod
    def of(cls, inst: Instance, paths: Sequence[Sequence[int]]) -> Reservations:
        horizon = max([0, *(len(p) for p in paths)]) + 2
        size = inst.grid.size
        keys: list[np.ndarray] = []
        moves: list[list[tuple[int, int]]] = [[] for _ in range(horizon)]
        for p in paths:
            arr = np.asarray(p, dtype=np.int64)
            keep = arr != inst.depot
            keys.append(np.flatnonzero(keep) * size + arr[keep])
            for t in range(len(p) - 1):
                a, b = p[t], p[t + 1]
                if a != b and a != inst.depot and b != inst.depot:
                    moves[t].append((a, b))
        end = max([0, *(len(p) - 1 for p in paths)])
        return cls(np.sort(np.concatenate([np.zeros(0, dtype=np.int64), *keys])), size,
                   horizon, moves, end)

    def moves_at(self, t: int) -> list[tuple[int, int]]:
        return self.moves[t] if t < len(self.moves) else []

    def occupancy(self, cells: np.ndarray) -> np.ndarray:
        """``(horizon, len(cells))``: robots in each of ``cells`` (sorted) at each time."""
        occ = np.zeros((self.horizon, len(cells)), dtype=np.int32)
        t, cell = np.divmod(self.keys, self.cells)
        at = np.minimum(np.searchsorted(cells, cell), max(len(cells) - 1, 0))
        hit = (cells[at] == cell) if len(cells) else np.zeros(len(cell), dtype=bool)
        np.add.at(occ, (t[hit], at[hit]), 1)
        return occ

    def count(self, times: np.ndarray, cells: np.ndarray) -> int:
        """Robots held at the (time, cell) pairs, summed."""
        keys = times * self.cells + cells
        return int((np.searchsorted(self.keys, keys, side="right")
                    - np.searchsorted(self.keys, keys)).sum())


CORRIDOR = 6  # cells more than this many extra moves off every leg are not searched


class OutOfTime(Exception):
    """A path search passed its deadline before it ended."""


def plan_route(inst: Instance, tasks: Sequence[int], others: Reservations,
               corridor: int | None = CORRIDOR, deadline: float | None = None) -> list[int]:
    """The cheapest path for one robot serving ``tasks`` (cells) in this order, given the others:
    distance cost per move plus penalty per collision with them, within the battery.

    The search is exact over the cells within ``corridor`` extra moves of some leg's shortest
    path (all cells when None). Raises ``ValueError`` when no path fits the battery, and
    :class:`OutOfTime` when ``deadline`` (a ``time.perf_counter`` value) passes first.
    """
    cells = _corridor_cells(inst, tasks, corridor)
    local = np.full(inst.grid.size + 1, -1, dtype=np.int64)  # index -1 maps -1 to -1
    local[cells] = np.arange(len(cells))
    nb = local[inst.grid.neighbors_of(cells)]
    occ = others.occupancy(cells)
    moves = [[(int(local[a]), int(local[b])) for a, b in ms if local[a] >= 0 and local[b] >= 0]
             for ms in others.moves]
    horizon = inst.battery
    if inst.allow_wait:
        # Waiting on the depot until every other robot is back, then driving the shortest legs,
        # makes the fewest moves and no collision: an optimum returns by then, so the search
        # need not run to the battery.
        point = {c: k for k, c in enumerate(inst.tasks, start=1)}
        shortest = route_moves(inst.paths.matrix, [point[c] for c in tasks])
        horizon = min(horizon, others.end + shortest + inst.service_time * len(tasks))
    no_pass = None
    if not inst.pass_through:
        inside = local[np.asarray(inst.tasks, dtype=np.int64)]
        no_pass = inside[inside >= 0]
    path = _plan(inst, [int(local[c]) for c in tasks], int(local[inst.depot]), nb, occ, moves,
                 horizon, no_pass, deadline)
    return [int(cells[c]) for c in path]


def _corridor_cells(inst: Instance, tasks: Sequence[int], corridor: int | None) -> np.ndarray:
    if corridor is None:
        return np.flatnonzero(inst.grid.free)
    point = {c: k for k, c in enumerate(inst.tasks, start=1)}
    stops = [0, *(point[c] for c in tasks), 0]
    return np.union1d(inst.paths.corridor(itertools.pairwise(stops), corridor), [inst.depot])


def _plan(inst: Instance, tasks: list[int], depot: int, nb: np.ndarray, occ: np.ndarray,
          moves_of_others: list[list[tuple[int, int]]], horizon: int,
          no_pass: np.ndarray | None = None, deadline: float | None = None) -> list[int]:
    """The dynamic programme over (time, stage, cell) on a (sub)grid given by ``nb``, for
    routes back on the depot by ``horizon`` (at most the battery). ``occ`` and
    ``moves_of_others`` may end before it: nobody is off the depot after their end.
    ``no_pass``: the task cells (local), under ``tasks.pass_through = false``."""
    s = inst.service_time
    n_cells, n_dirs = nb.shape
    # back-pointer codes beyond the move directions 0..n_dirs-1
    wait_code, serve_code = n_dirs, n_dirs + 1
    depot_wait_code, instant_code = n_dirs + 2, n_dirs + 3
    m = len(tasks)
    dc, pen = inst.distance_cost, inst.penalty
    valid = nb >= 0
    src = np.where(valid, nb, 0)
    zero = np.zeros(n_cells)
    cost = np.full((m + 1, n_cells), np.inf)
    cost[0, depot] = 0.0
    back: list[np.ndarray] = [np.full((m + 1, n_cells), -1, dtype=np.int8)]  # one per step
    pending: dict[int, list[tuple[int, float]]] = {}  # time -> [(stage, cost)]: services ending
    swap_add = np.zeros((n_cells, n_dirs))
    depot_nbrs = nb[depot][nb[depot] >= 0]
    best_end, end_t, end_cell = np.inf, -1, -1

    vertex_pen = pen if inst.vertex_conflicts else 0.0
    closed = arrived = None
    if no_pass is not None:
        # at stage k only task k+1's cell may be entered; a robot there serves at once
        closed = np.zeros((m + 1, n_cells), dtype=bool)
        closed[:, no_pass] = True
        closed[np.arange(m), tasks] = False
        arrived = (np.arange(m), np.asarray(tasks, dtype=np.int64))

    def collide(t: int) -> np.ndarray:
        return pen * occ[t] if inst.vertex_conflicts and t < len(occ) else zero

    for t in range(horizon):
        if deadline is not None and time.perf_counter() > deadline:
            raise OutOfTime
        if m and s > 0:  # a service of task k+1 starting now ends at t + s
            for k, j in enumerate(tasks):
                if np.isfinite(cost[k, j]) and t + s <= horizon:
                    stay = vertex_pen * float(occ[t + 1 : t + s + 1, j].sum()) + EPS * s
                    pending.setdefault(t + s, []).append((k + 1, float(cost[k, j]) + stay))
        # back onto the depot from a neighbour: the route ends (every task served)
        if depot_nbrs.size:
            into = cost[m, depot_nbrs]
            i = int(np.argmin(into))
            if into[i] + dc < best_end:
                best_end, end_t, end_cell = float(into[i] + dc), t + 1, int(depot_nbrs[i])
        # every step costs at least EPS: once nothing left can beat the best return, stop
        floor = min([float(cost.min())] + [c for v in pending.values() for _, c in v])
        if floor + dc >= best_end:
            break
        leaving = cost
        if arrived is not None and m:  # arrived at the next task: no moving on, no waiting
            leaving = cost.copy()
            leaving[arrived] = np.inf
        gathered = leaving[:, src]  # (stages, cells, dirs): the cost where we would come from
        gathered[:, ~valid] = np.inf
        gathered += dc
        if inst.swap_conflicts and t < len(moves_of_others) and moves_of_others[t]:
            touched = []
            for a, b in moves_of_others[t]:  # another robot goes a -> b; our b -> a crosses it
                slot = np.flatnonzero(nb[a] == b)
                if slot.size:
                    swap_add[a, slot[0]] += pen
                    touched.append((a, int(slot[0])))
            gathered += swap_add[None]
            for a, d in touched:
                swap_add[a, d] = 0.0
        step = collide(t + 1) + EPS
        arg = gathered.argmin(axis=2)
        new = np.take_along_axis(gathered, arg[:, :, None], axis=2)[:, :, 0] + step[None, :]
        arg = arg.astype(np.int8)
        if inst.allow_wait:
            wait = leaving + step[None, :]
            if no_pass is not None:
                wait[:, no_pass] = np.inf  # nobody waits in a task cell
            better = wait < new
            new = np.where(better, wait, new)
            arg = np.where(better, np.int8(wait_code), arg)
        if closed is not None:
            new[closed] = np.inf
            arg[closed] = -1
        settle_step(inst, new, arg, cost, depot, pending.pop(t + 1, []), tasks, EPS,
                    depot_wait_code, serve_code, instant_code)
        back.append(arg)
        cost = new
    if end_t < 0:
        raise ValueError("no path serves these tasks within the battery")
    return trace_back(nb, depot, s, back, end_t, end_cell, m, wait_code, serve_code,
                      depot_wait_code, instant_code)


def settle_step(inst: Instance, new: np.ndarray, arg: np.ndarray, cost: np.ndarray, depot: int,
                ending: Sequence[tuple[int, float]], tasks: Sequence[int], depot_wait: float,
                depot_wait_code: int, serve_code: int, instant_code: int) -> None:
    """The end of one step of the space-time search (``new``/``arg`` at stage x cell, from
    ``cost`` one step before), shared with exact's conflict-based search: the depot is never
    entered mid-route but may be waited at first (at ``depot_wait`` a step); the services in
    ``ending`` ((stage, cost) pairs) end now at their task; with no service time, arriving at
    the next task serves it at once."""
    new[:, depot] = np.inf
    arg[:, depot] = -1
    if inst.allow_wait and np.isfinite(cost[0, depot]):
        new[0, depot] = cost[0, depot] + depot_wait
        arg[0, depot] = depot_wait_code
    for k, c in ending:
        j = tasks[k - 1]
        if c < new[k, j]:
            new[k, j] = c
            arg[k, j] = serve_code
    if inst.service_time == 0:
        for k, j in enumerate(tasks):
            if new[k, j] < new[k + 1, j]:
                new[k + 1, j] = new[k, j]
                arg[k + 1, j] = instant_code


def trace_back(nb: np.ndarray, depot: int, s: int, back: list[np.ndarray], end_t: int,
               end_cell: int, m: int, wait_code: int, serve_code: int, depot_wait_code: int,
               instant_code: int) -> list[int]:
    """The path (cells from t = 0) read back from the space-time search's predecessor codes
    (``back[t][stage, cell]``); shared with exact's conflict-based search."""
    rev = [depot]
    t, k, cell = end_t - 1, m, end_cell
    while True:
        rev.append(cell)
        if t == 0:
            break
        code = int(back[t][k, cell])
        if code == instant_code:
            rev.pop()
            k -= 1
        elif code == serve_code:
            rev += [cell] * (s - 1)
            t, k = t - s, k - 1
        elif code in (wait_code, depot_wait_code):
            t -= 1
        elif code >= 0:
            cell = int(nb[cell, code])
            t -= 1
        else:
            raise RuntimeError(f"internal: no predecessor recorded at t={t}, stage {k}")
    if cell != depot:
        raise RuntimeError("internal: a traced path does not start at the depot")
    return rev[::-1]


def plan_all(inst: Instance, routes: Sequence[Sequence[int]],
             paths: Sequence[Sequence[int]] | None = None, rounds: int = 3,
             deadline: float | None = None) -> list[list[int]]:
    """Paths for all routes (task cells in order): start from ``paths`` (or plan robot by robot
    against those already planned), then re-plan each robot against all others, the most
    colliding first, while the total cost (moves and collisions) falls.

    With ``deadline`` (a ``time.perf_counter`` value), a re-planning starts only while the
    previous one's duration still fits before it, and one still under way at the deadline
    is dropped: the paths so far are returned (every path is always complete; collisions
    left are counted by the validator, not hidden).
    """
    current: list[list[int]] = [list(p) for p in paths] if paths is not None else []
    if paths is None:
        for r in routes:
            current.append(plan_route(inst, r, Reservations.of(inst, current)))
    best = joint_cost(inst, current)
    point = {c: k for k, c in enumerate(inst.tasks, start=1)}
    shortest = [route_moves(inst.paths.matrix, [point[c] for c in r]) for r in routes]
    last = 0.0  # seconds the previous re-planning took
    for _ in range(rounds):
        improved = False
        hits = collisions_per_robot(inst, current)
        for k in sorted(range(len(routes)), key=lambda k: -hits[k]):
            moves = int(np.count_nonzero(np.diff(np.asarray(current[k]))))
            if moves == shortest[k] and hits[k] == 0:
                continue  # nothing to gain: shortest moves, nobody hit
            if deadline is not None and time.perf_counter() + last > deadline:
                return current
            started = time.perf_counter()
            rest = current[:k] + current[k + 1 :]
            try:
                trial = plan_route(inst, routes[k], Reservations.of(inst, rest),
                                   deadline=deadline)
            except OutOfTime:
                return current
            candidate = [*current[:k], trial, *current[k + 1:]]
            c = joint_cost(inst, candidate)
            if c < best - 1e-9:
                current, best, improved = candidate, c, True
                hits = collisions_per_robot(inst, current)
            last = time.perf_counter() - started
        if not improved or total_collisions(inst, current) == 0:
            break
    return current


def collisions_per_robot(inst: Instance, paths: Sequence[Sequence[int]]) -> list[int]:
    """Each robot's collisions with all the others (one reservation table for all: a robot's
    own cells count once each against it, its own moves never cross themselves)."""
    everyone = Reservations.of(inst, paths)
    own = (lambda p: sum(c != inst.depot for c in p)) if inst.vertex_conflicts else (
        lambda p: 0)
    return [own_collisions(inst, p, everyone) - own(p) for p in paths]


def own_collisions(inst: Instance, path: Sequence[int], others: Reservations) -> int:
    """Collisions of one path with the reserved cells and edges of the others."""
    arr = np.asarray(path, dtype=np.int64)
    n = 0
    if inst.vertex_conflicts:
        times = np.arange(len(arr))
        keep = arr != inst.depot
        n += others.count(times[keep], arr[keep])
    if inst.swap_conflicts:
        for t in range(len(path) - 1):
            moves = others.moves_at(t)
            if moves and path[t] != path[t + 1]:
                n += moves.count((path[t + 1], path[t]))
    return n


def joint_cost(inst: Instance, paths: Sequence[Sequence[int]]) -> float:
    """Distance cost of all moves plus the penalty of all collisions (fixed cost left out)."""
    moves = sum(int(np.count_nonzero(np.diff(np.asarray(p)))) for p in paths)
    return inst.distance_cost * moves + inst.penalty * total_collisions(inst, paths)


def total_collisions(inst: Instance, paths: Sequence[Sequence[int]]) -> int:
    vertex, swap = count_collisions(positions(paths, inst.depot), inst.depot, inst.conflicts)
    return vertex + swap


def planned_solution(inst: Instance, routes: Sequence[Sequence[int]], method: str,
                     book: PathBook | None = None, deadline: float | None = None) -> Solution:
    """Routes (task points 1..n, in order) along shortest legs, departures staggered where
    waits are allowed (:mod:`mrta.stagger`), re-planned by the space-time planner where they
    still collide (until ``deadline``, a ``time.perf_counter`` value, if
    given); checked by the validator (objective = its cost)."""
    book = book or PathBook(inst)
    cells = [[inst.tasks[j - 1] for j in r] for r in routes]
    paths = [book.path(r) for r in routes]
    if total_collisions(inst, paths):
        paths = stagger(inst, paths)  # waits at the depot first: free, and cheap to find
    if total_collisions(inst, paths):
        paths = plan_all(inst, cells, paths, deadline=deadline)
    return certify(inst, Solution(inst.name, method, Status.FEASIBLE, [
        Route(tuple(c), tuple(q)) for c, q in zip(cells, paths, strict=True)]))
