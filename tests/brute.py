"""An exhaustive reference solver for tiny instances, written independently of every solver.

It searches the joint state of all robots time step by time step (dynamic programming over
layers t = 0..battery), so it is exact by construction: every robot's every legal step is tried,
the fixed cost is paid when a robot first leaves the depot, each move costs distance_cost and
collisions are paid as they happen (under ``collisions.mode = "forbid"`` a joint step with a
collision is not taken). Robots are identical, so a joint state is a sorted tuple.
Practical up to about 2-3 robots on a 4x4 grid; tests use it on ``instances/small``.

It reads only the instance's fields (width, height, blocked cells, ...), never the core's
neighbour table or shortest paths, and applies SPEC's rules and their variants itself:
``motion.corner_cutting`` in :func:`legal_moves`, ``tasks.pass_through = false`` in :func:`_steps`
(entering a task cell serves it there and then, and nobody waits in a task cell).
"""

from __future__ import annotations

import itertools
import math

from mrta.instance import Instance

UNUSED, DONE = -1, -2  # robot phases besides "at cell c"


def brute_force_optimum(inst: Instance) -> float:
    """The least cost of any feasible solution (collisions paid), or inf if none exists."""
    return brute_force(inst)[0]


def brute_force(inst: Instance) -> tuple[float, int, int]:
    """(least cost, its moves, its collisions); (inf, -1, -1) if no feasible solution exists."""
    depot = inst.depot
    task_index = {c: i for i, c in enumerate(inst.tasks)}
    full = (1 << inst.n_tasks) - 1
    nbrs = legal_moves(inst)
    # robot state: (cell or UNUSED/DONE, service steps still to stay)
    Value = tuple[float, int, int]  # cost, moves, collisions
    layer: dict[tuple[tuple[tuple[int, int], ...], int], Value] = {
        (tuple((UNUSED, 0) for _ in range(inst.robots)), 0): (0.0, 0, 0)}
    best: Value = (math.inf, -1, -1)
    for t in range(inst.battery):
        nxt: dict[tuple[tuple[tuple[int, int], ...], int], Value] = {}
        for (robots, mask), (cost, moves, hits) in layer.items():
            options = [_steps(r, t, inst, nbrs) for r in robots]
            for combo in itertools.product(*options):
                new_mask, new_cost, new_moves, ok = mask, cost, moves, True
                states = []
                for cell, rest, add, serve, moved in combo:
                    new_cost += add
                    new_moves += moved
                    if serve:
                        bit = 1 << task_index[cell]
                        if new_mask & bit:
                            ok = False
                            break
                        new_mask |= bit
                    states.append((cell, rest))
                if not ok:
                    continue
                c = _collisions(robots, states, depot, inst.conflicts)
                if c and inst.collision_mode == "forbid":
                    continue  # SPEC §2 forbid: a joint step with a collision is no plan's step
                new_cost += inst.penalty * c
                key = (tuple(sorted(states)), new_mask)
                if new_cost < nxt.get(key, (math.inf,))[0]:
                    nxt[key] = (new_cost, new_moves, hits + c)
        layer = nxt
        for (robots, mask), value in layer.items():
            if mask == full and all(c in (UNUSED, DONE) for c, _ in robots):
                best = min(best, value)
    return best


def legal_moves(inst: Instance) -> dict[int, list[int]]:
    """Every free cell's legal next cells, from the instance's fields alone (SPEC §2)."""
    w, h = inst.width, inst.height
    blocked = set(inst.blocked)

    def free(r: int, c: int) -> bool:
        return 0 <= r < h and 0 <= c < w and r * w + c not in blocked

    out: dict[int, list[int]] = {}
    for r, c in itertools.product(range(h), range(w)):
        if not free(r, c):
            continue
        nxt = []
        for dr, dc in itertools.product((-1, 0, 1), repeat=2):
            if (dr, dc) == (0, 0) or not free(r + dr, c + dc):
                continue
            if dr and dc:
                if inst.connectivity == 4:
                    continue
                if not inst.corner_cutting and not (free(r + dr, c) and free(r, c + dc)):
                    continue  # no corner cutting: both cells the diagonal passes are free
            nxt.append((r + dr) * w + (c + dc))
        out[r * w + c] = nxt
    return out


def _steps(robot: tuple[int, int], t: int, inst: Instance,
           nbrs: dict[int, list[int]]) -> list[tuple[int, int, float, bool, int]]:
    """Every next state of one robot: (cell, service left, cost added, serves, moved)."""
    cell, rest = robot
    depot, s = inst.depot, inst.service_time
    if cell == DONE:
        return [(DONE, 0, 0.0, False, 0)]
    if cell == UNUSED:
        out = [(UNUSED, 0, 0.0, False, 0)]
        if t == 0 or inst.allow_wait:  # without waits a used robot leaves at t = 1
            for n in nbrs[depot]:
                out += _enter(n, inst, inst.fixed_cost + inst.distance_cost)
        return out
    if rest > 0:  # serving: stay put
        return [(cell, rest - 1, 0.0, False, 0)]
    out = []
    for n in nbrs[cell]:
        if n == depot:
            out.append((DONE, 0, inst.distance_cost, False, 1))
        else:
            out += _enter(n, inst, inst.distance_cost)
    if inst.allow_wait and (inst.pass_through or cell not in inst.tasks):
        out.append((cell, 0, 0.0, False, 0))
        if cell in inst.tasks and s > 0:  # serving after waiting here = arriving later
            out.append((cell, s - 1, 0.0, True, 0))
    return out


def _enter(cell: int, inst: Instance, cost: float) -> list[tuple[int, int, float, bool, int]]:
    if cell not in inst.tasks:
        return [(cell, 0, cost, False, 1)]
    serve = (cell, inst.service_time, cost, True, 1)
    if not inst.pass_through:  # in a task cell only while serving it: arriving is serving
        return [serve]
    return [(cell, 0, cost, False, 1), serve]


def _collisions(old: tuple[tuple[int, int], ...], new: list[tuple[int, int]], depot: int,
                conflicts: tuple[str, ...]) -> int:
    def real(c: int) -> bool:
        return c >= 0 and c != depot

    before = [depot if c in (UNUSED, DONE) else c for c, _ in old]
    after = [depot if c in (UNUSED, DONE) else c for c, _ in new]
    n = 0
    for i, j in itertools.combinations(range(len(after)), 2):
        if "vertex" in conflicts and real(after[i]) and after[i] == after[j]:
            n += 1
        if ("swap" in conflicts and real(before[i]) and real(after[i]) and before[i] != after[i]
                and before[i] == after[j] and after[i] == before[j]):
            n += 1
    return n
