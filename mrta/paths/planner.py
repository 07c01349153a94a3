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
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from mrta.clock import NEVER, Deadline, OutOfTime, now
from mrta.collisions import Corridor, Rule, Table, positions, total
from mrta.compiled import space_time_step
from mrta.instance import Instance
from mrta.paths.routes import route_moves

EPS = 1e-7  # per time step: among equal costs, return earlier


@dataclass
class Reservations:
    """What the other robots hold, for each collision rule the instance counts: the table that
    rule asks for (:mod:`mrta.collisions`: cells at steps, directed edges at steps), one per
    kind, and the rule's own test of whether a step meets them.

    The times end two steps after the longest of the other paths (every robot is back on the
    depot then, and the depot never counts), not at the battery. ``end`` is the first time
    from which every other robot is on the depot.
    """

    rules: tuple[Rule, ...]
    tables: dict[str, Table]  # by what the rules hold: "cells", "edges"
    cells: int  # the grid's size
    horizon: int  # longest path + 2: no robot is off the depot from here on
    depot: int
    end: int = 0

    @classmethod
    def of(cls, inst: Instance, paths: Sequence[Sequence[int]]) -> Reservations:
        horizon = max([0, *(len(p) for p in paths)]) + 2
        size = inst.grid.size
        rules = inst.collision_rules
        tables: dict[str, Table] = {}
        for r in rules:
            if r.holds not in tables:
                tables[r.holds] = r.table(paths, inst.depot, size, horizon)
        end = max([0, *(len(p) - 1 for p in paths)])
        return cls(rules, tables, size, horizon, inst.depot, end)

    def meets(self, t: int, a: int, b: int) -> int:
        """Collisions, under every rule counted, of one robot going from a (at t) to b (at
        t + 1; a == b waits) with the robots held here."""
        return sum(r.meets(self.tables[r.holds], t, a, b, self.depot) for r in self.rules)

    def hits(self, path: Sequence[int]) -> int:
        """Collisions, under every rule counted, of a whole path with the robots held here."""
        arr = np.asarray(path, dtype=np.int64)
        return sum(r.path_hits(self.tables[r.holds], arr, self.depot) for r in self.rules)

    def corridor(self, cells: np.ndarray, local: np.ndarray, nb: np.ndarray) -> list[Corridor]:
        """Each counted rule's reservations over a search's corridor (``cells`` sorted,
        ``local`` grid -> corridor cell, ``nb`` corridor neighbours)."""
        return [r.corridor(self.tables[r.holds], cells, local, nb, self.horizon)
                for r in self.rules]


CORRIDOR = 6  # cells more than this many extra moves off every leg are not searched


def plan_route(inst: Instance, tasks: Sequence[int], others: Reservations,
               corridor: int | None = CORRIDOR, deadline: Deadline = NEVER) -> list[int]:
    """The cheapest path for one robot serving ``tasks`` (cells) in this order, given the others:
    distance cost per move plus penalty per collision with them, within the battery.

    The search is exact over the cells within ``corridor`` extra moves of some leg's shortest
    path (all cells when None). Raises ``ValueError`` when no path fits the battery, and
    :class:`OutOfTime` when ``deadline`` passes first.
    """
    cells = _corridor_cells(inst, tasks, corridor)
    local = np.full(inst.grid.size + 1, -1, dtype=np.int64)  # index -1 maps -1 to -1
    local[cells] = np.arange(len(cells))
    nb = local[inst.grid.neighbors_of(cells)]
    hits = others.corridor(cells, local, nb)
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
    path = _plan(inst, [int(local[c]) for c in tasks], int(local[inst.depot]), nb, hits,
                 horizon, no_pass, deadline)
    return [int(cells[c]) for c in path]


def _corridor_cells(inst: Instance, tasks: Sequence[int], corridor: int | None) -> np.ndarray:
    if corridor is None:
        return np.flatnonzero(inst.grid.free)
    point = {c: k for k, c in enumerate(inst.tasks, start=1)}
    stops = [0, *(point[c] for c in tasks), 0]
    return np.union1d(inst.paths.corridor(itertools.pairwise(stops), corridor), [inst.depot])


def _plan(inst: Instance, tasks: list[int], depot: int, nb: np.ndarray, hits: list[Corridor],
          horizon: int,
          no_pass: np.ndarray | None = None, deadline: Deadline = NEVER) -> list[int]:
    """The dynamic programme over (time, stage, cell) on a (sub)grid given by ``nb``, for
    routes back on the depot by ``horizon`` (at most the battery). ``hits`` are the counted
    rules' reservations over the corridor (:meth:`Reservations.corridor`); they may end before
    the horizon: nobody is off the depot after their end.
    ``no_pass``: the task cells (local), under ``tasks.pass_through = false``."""
    s = inst.service_time
    n_cells, n_dirs = nb.shape
    # back-pointer codes beyond the move directions 0..n_dirs-1
    wait_code, serve_code = n_dirs, n_dirs + 1
    depot_wait_code, instant_code = n_dirs + 2, n_dirs + 3
    m = len(tasks)
    dc, pen = inst.distance_cost, inst.penalty
    zero = np.zeros(n_cells)
    cost = np.full((m + 1, n_cells), np.inf)
    cost[0, depot] = 0.0
    back: list[np.ndarray] = [np.full((m + 1, n_cells), -1, dtype=np.int8)]  # one per step
    pending: dict[int, list[tuple[int, float]]] = {}  # time -> [(stage, cost)]: services ending
    move_add = np.zeros((n_cells, n_dirs))  # the penalty of arriving by each move, this step
    depot_nbrs = nb[depot][nb[depot] >= 0]
    best_end, end_t, end_cell = np.inf, -1, -1

    no_wait = np.zeros(n_cells, dtype=np.bool_)  # nobody waits in a task cell (no_pass)
    if no_pass is not None:
        no_wait[no_pass] = True
    closed = arrived = None
    if no_pass is not None:
        # at stage k only task k+1's cell may be entered; a robot there serves at once
        closed = np.zeros((m + 1, n_cells), dtype=bool)
        closed[:, no_pass] = True
        closed[np.arange(m), tasks] = False
        arrived = (np.arange(m), np.asarray(tasks, dtype=np.int64))

    def collide(t: int) -> np.ndarray:
        """The penalty of being in each cell at step t, however the robot got there."""
        met = [a for a in (h.at(t) for h in hits) if a is not None]
        if not met:
            return zero
        return pen * (met[0] if len(met) == 1 else np.sum(met, axis=0))

    for t in range(horizon):
        deadline.check()
        if m and s > 0:  # a service of task k+1 starting now ends at t + s
            for k, j in enumerate(tasks):
                if np.isfinite(cost[k, j]) and t + s <= horizon:
                    met = sum(h.stay(t + 1, t + s + 1, j) for h in hits)
                    stay = pen * float(met) + EPS * s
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
        touched = [slot for h in hits for slot in h.moves(t)]
        for a, d in touched:  # the moves that meet another robot's (a swap crosses its edge)
            move_add[a, d] += pen
        step = collide(t + 1) + EPS
        new = np.empty_like(cost)
        arg = np.empty(cost.shape, dtype=np.int8)
        space_time_step(leaving, nb, move_add, step, dc, inst.allow_wait, no_wait, wait_code,
                        new, arg)
        for a, d in touched:
            move_add[a, d] = 0.0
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
    ``cost`` one step before; :func:`mrta.compiled.constrained_tour`, exact's conflict-based
    search, ends its steps the same way in compiled form): the depot is never entered
    mid-route but may be waited at first (at ``depot_wait`` a step); the services in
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
             deadline: Deadline = NEVER, colliding_only: bool = False) -> list[list[int]]:
    """Paths for all routes (task cells in order): start from ``paths`` (or plan robot by robot
    against those already planned), then re-plan each robot against all others, the most
    colliding first, while the total cost (moves and collisions) falls.

    ``colliding_only``: only robots in a collision are re-planned (the collision-free planning
    of :mod:`mrta.paths.free`, where moves matter only once no robot collides).

    With ``deadline``, a re-planning starts only while the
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
            if hits[k] == 0 and (colliding_only or moves == shortest[k]):
                continue  # nothing to gain: shortest moves (or only moves to gain), nobody hit
            if deadline.left() < last:
                return current
            started = now()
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
            last = now() - started
        if not improved or total_collisions(inst, current) == 0:
            break
    return current


def collisions_per_robot(inst: Instance, paths: Sequence[Sequence[int]]) -> list[int]:
    """Each robot's collisions with all the others (one reservation table for all: a robot's
    own cells count once each against it, its own moves never cross themselves)."""
    everyone = Reservations.of(inst, paths)
    depot = inst.depot

    def own(p: Sequence[int]) -> int:
        arr = np.asarray(p, dtype=np.int64)
        return sum(r.self_hits(arr, depot) for r in everyone.rules)

    return [own_collisions(inst, p, everyone) - own(p) for p in paths]


def own_collisions(inst: Instance, path: Sequence[int], others: Reservations) -> int:
    """Collisions of one path with what the others hold, under every rule counted."""
    return others.hits(path)


def joint_cost(inst: Instance, paths: Sequence[Sequence[int]]) -> float:
    """Distance cost of all moves plus the penalty of all collisions (fixed cost left out)."""
    moves = sum(int(np.count_nonzero(np.diff(np.asarray(p)))) for p in paths)
    return inst.distance_cost * moves + inst.penalty * total_collisions(inst, paths)


def total_collisions(inst: Instance, paths: Sequence[Sequence[int]]) -> int:
    return total(positions(paths, inst.depot), inst.depot, inst.conflicts)
