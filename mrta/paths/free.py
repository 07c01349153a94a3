"""Collision-free paths for fixed routes: the planning of ``collisions.mode = "forbid"`` (SPEC §2).

Every route keeps its tasks and their order; only the paths change (detours, and waits where
allowed). Three stages, each cheaper than the next and each run only where the last left
collisions, as MAPF practice builds it:

1. the shortest legs, departures staggered (:mod:`mrta.paths.stagger`): a wait at the depot
   costs nothing and clears most conflicts of a warehouse;
2. prioritised planning by the space-time planner (:func:`mrta.paths.planner.plan_all`) with a
   collision priced above every detour (:func:`hard_penalty`): each robot, the most colliding
   first, takes the cheapest path that meets none of the others where one exists within its
   battery. With waits allowed one always exists while the battery lasts: wait on the depot
   until every other robot is back (the depot never counts), then drive;
3. large-neighbourhood repair (MAPF-LNS2, Li, Chen, Harabor, Stuckey and Koenig, AAAI 2022):
   the robots of one conflict, robots near it in space and time and the robots they meet are
   taken out and re-planned one by one, the least slack first, against all the rest, the
   corridor widening when repairs stall; a repair is kept when it leaves no more collisions
   than before.

What is left colliding at the end is no plan: the caller hands the routes back to its routing
(:mod:`mrta.paths.loosen`, a battery reserve, other routes) or reports ``no_solution``.
Nothing here claims that no collision-free paths exist; proofs are exact's
(:mod:`mrta.exact.cbs`) and milp's.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from mrta.clock import NEVER, Deadline, OutOfTime, now
from mrta.collisions import find_conflicts, positions
from mrta.instance import Instance
from mrta.paths.planner import (
    CORRIDOR,
    Reservations,
    joint_cost,
    plan_all,
    plan_route,
    total_collisions,
)
from mrta.paths.stagger import stagger

NEIGHBOURHOOD = 8  # robots re-planned together by one repair, at most (MAPF-LNS2 uses 4-8)
NEAR = 2  # rows, columns and steps around a conflict whose robots join its repair
STALLS = 8  # repairs in a row without fewer collisions end the search
MAX_PRICE = 1e12  # the price of a collision stays where floats still tell moves apart


def hard_penalty(inst: Instance) -> float:
    """A collision's price above the cost of every detour of every robot together
    (distance cost x battery x fleet), so the planners trade any number of moves for one
    collision fewer: minimising moves + price x collisions finds collision-free paths first."""
    return min(MAX_PRICE, max(inst.distance_cost, 1e-3) * (inst.battery + 1) * inst.robots + 1)


def settle(inst: Instance, routes: Sequence[Sequence[int]], paths: Sequence[Sequence[int]],
           deadline: Deadline = NEVER, seed: int = 0) -> list[list[int]]:
    """Paths for ``routes`` (task cells in order) by the stages above, starting from
    ``paths`` (one per route): the paths with the fewest collisions reached, under every rule
    the instance counts, when ``deadline`` comes or after :data:`STALLS` repairs in a row
    that remove none; collision-free where they could be made so. A caller tells which
    robots are left in a collision from them (:mod:`mrta.paths.loosen`)."""
    current = [list(p) for p in paths]
    if not total_collisions(inst, current):
        return current
    current = stagger(inst, current)
    if not total_collisions(inst, current):
        return current
    hard = inst.priced(hard_penalty(inst))
    current = plan_all(hard, routes, current, rounds=len(routes), deadline=deadline,
                       colliding_only=True)
    if not total_collisions(inst, current):
        return current
    return _repair(hard, routes, current, deadline, np.random.default_rng(seed))


def _repair(hard: Instance, routes: Sequence[Sequence[int]], current: list[list[int]],
            deadline: Deadline, rng: np.random.Generator) -> list[list[int]]:
    """Large-neighbourhood repair of the robots in conflict (stage 3 above): the paths with
    the fewest collisions it reached (none where it succeeded)."""
    left = total_collisions(hard, current)
    cost = joint_cost(hard, current)
    stalls = 0
    last = 0.0  # seconds the previous repair took
    while left:
        if stalls >= STALLS or deadline.passed() or deadline.left() < last:
            return current
        started = now()
        group = _neighbourhood(hard, current, rng)
        # the corridor widens as repairs stall: 6 extra moves, 12 (after 3), the whole grid (6)
        corridor = None if stalls >= 6 else (2 * CORRIDOR if stalls >= 3 else CORRIDOR)
        trial = list(current)
        out = set(group)
        try:
            # the least slack first (the fewest ways to wait or detour), ties at random
            slack = {k: hard.battery - len(current[k]) + 1 + rng.random() for k in group}
            for k in sorted(group, key=slack.__getitem__):
                out.discard(int(k))
                held = [p for j, p in enumerate(trial) if j not in out and j != k]
                trial[k] = plan_route(hard, routes[k], Reservations.of(hard, held),
                                      corridor=corridor, deadline=deadline)
        except OutOfTime:
            return current
        except ValueError:  # no path within the battery in this corridor
            stalls += 1
            continue
        got, c = total_collisions(hard, trial), joint_cost(hard, trial)
        if got < left or (got == left and c < cost - 1e-9):
            stalls = 0 if got < left else stalls + 1
            current, left, cost = trial, got, c
        else:
            stalls += 1
        last = now() - started
    return current


def _neighbourhood(inst: Instance, paths: Sequence[Sequence[int]],
                   rng: np.random.Generator) -> list[int]:
    """The robots of a random conflict, then robots near it in space and time (within
    :data:`NEAR` rows and columns of its cell, :data:`NEAR` steps of its time), then the robots
    those meet, up to :data:`NEIGHBOURHOOD`: MAPF-LNS2's collision-based neighbourhood with
    the space-time one of MAPF-LNS (Li et al., IJCAI 2021), since a conflict at the depot's
    door is one of many robots squeezing past it, not of two."""
    pos = positions(paths, inst.depot)
    found = find_conflicts(pos, inst.depot, inst.conflicts)
    meets: dict[int, set[int]] = {}
    for c in found:
        a, b = c.robots
        meets.setdefault(a, set()).add(b)
        meets.setdefault(b, set()).add(a)
    first = found[int(rng.integers(len(found)))]
    r0, c0 = divmod(first.cells[0], inst.width)
    window = pos[:, max(0, first.t - NEAR): first.t + NEAR + 1]  # (robots, steps)
    rows, cols = np.divmod(window, inst.width)
    close = ((np.abs(rows - r0) <= NEAR) & (np.abs(cols - c0) <= NEAR)
             & (window != inst.depot)).any(axis=1)
    near = [int(k) for k in rng.permutation(np.flatnonzero(close)) if k not in first.robots]
    group: list[int] = []
    queue = [*first.robots, *near[: NEIGHBOURHOOD // 2]]
    while queue and len(group) < NEIGHBOURHOOD:
        k = queue.pop(0)
        if k in group:
            continue
        group.append(k)
        queue += [j for j in rng.permutation(sorted(meets.get(k, ()))) if j not in group]
    return [int(k) for k in group]
