"""Routes loosened where their paths keep a collision (``collisions.mode = "forbid"``).

A route whose time is at its battery cannot wait: if its shortest path meets another robot
where no detour of equal length exists (most often on the depot's exit, where every robot
leaves through one or two cells), no planner can make it collision-free. The planners that
reach thousands of agents hand such a robot back to the sequencing (LNS-PBS: re-sequence,
then re-plan); here the hand-back is per robot:

1. plan the routes (:func:`mrta.paths.free.settle`, a share of the time left per attempt);
2. of each collision left, the robot with the least slack (battery minus its route's time)
   is *stuck* (the other, if that one has a single task: it cannot give one up); each robot
   has its own battery for the routing (:func:`first_caps`: the battery less
   :data:`FIRST_SLACK` steps, or its route's time where that is more), and a stuck one's
   is lowered to leave it :data:`FIRST_SLACK` steps of slack and twice what it had
   (:func:`tighten`);
3. :func:`turned`: where few robots are stuck (a tenth of them at most), each stuck route
   not yet turned is driven the other way (the same tasks, time and cost; it leaves and
   comes back through other cells of the depot's neighbourhood), and planned again from 1;
   the loosening only where that did not settle them;
4. :func:`loosen`: a stuck route gives up tasks until it is within its battery, each time
   the one whose move costs the fewest moves net; each goes to its cheapest position in a
   route that stays within its own battery, or, where none can take it, to a robot more
   while the fleet has one;
5. again from 1, until the plan is collision-free, no stuck robot can be loosened, the
   loosening would take the fleet past :data:`MAX_GROWTH` more robots than the routing
   had (then the routing needs more departure slack than moving tasks can give), or the
   deadline comes.

Measured (hga, seed 1, 60 s; warehouse-10-20-10-2-1 at 400 tasks): the local search's
routing of 25 robots had one robot stuck; the loosening gave it a robot more (26 or 27
robots; five runs ended at 15008 to 15692); turned, it settled in one run of three (25
robots, 14440). On warehouse-20-40-10-2-2 with 1000 tasks and generate seed 2 (depot in a two-cell
corridor, 120 s), 19 of the pyvrp relaxation's 30 robots were stuck, and the loosening of the
GA's routing went from 37 robots to 51 in 44 s (hga's early plan, 56072), or ran to the limit
with no plan; routed with the staircase W = 1, 3 of 36 robots were left stuck.

Tried and left out: searching the loosened routes again by hga's iterated local search, each
robot within its own battery (LNS-PBS's re-sequencing). The search empties the robots whose
batteries were lowered and packs their tasks into the others up to theirs, so other robots are
stuck next: on mrta-bench's random-32-32-20-400t-wait-forbid (30 s) twelve rounds of it ended
with no plan, where the greedy step 3 alone gives one. The slack that collision-free paths
need belongs to the fleet (how many robots may leave and come back in the same steps through
the depot's few exits), not to one robot.

With waits allowed a robot with slack as long as every other route can wait on the depot until
they are back (the depot never counts), so where the fleet has robots to spare the loop most
often ends with a plan; where it ends without one, nothing is proven. The routes grow dearer
by the moves of the reinsertions and the fixed cost of any robot added: the callers (hga, the
peers) use it as their fallback and keep the cheapest plan they have.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from mrta.collisions import find_conflicts, positions
from mrta.instance import Instance
from mrta.paths.routes import Routes, route_time

FIRST_SLACK = 4  # steps of slack a robot gets when it is first stuck in a collision
MAX_GROWTH = 0.2  # the loosening gives up past this share of robots more than the routing's
TURN_SHARE = 0.1  # routes are turned where at most this share of the robots is stuck


def stuck_robots(inst: Instance, routes: Sequence[Sequence[int]],
                 paths: Sequence[Sequence[int]]) -> list[int]:
    """The robots left in a collision by ``paths``: of each collision, the one whose route
    (task points, in order) has the least slack, the lower index on a tie; but a route of one
    task cannot give one up, so where the other has more, the other (it must make way)."""
    found = find_conflicts(positions(paths, inst.depot), inst.depot, inst.conflicts)
    slack = [inst.battery - route_time(inst, r) for r in routes]
    return sorted({min(c.robots, key=lambda k: (len(routes[k]) < 2, slack[k], k))
                   for c in found})


def turned(routes: Sequence[Sequence[int]], stuck: Sequence[int],
           done: set[tuple[int, ...]]) -> list[int]:
    """The stuck robots whose routes are to be driven the other way (step 3 of the module
    doc): where at most :data:`TURN_SHARE` of the robots (one at least) are stuck, those of
    them with two tasks or more whose route, either way, is not in ``done``; else none."""
    if len(stuck) > max(1, int(TURN_SHARE * len(routes))):
        return []
    return [k for k in stuck if len(routes[k]) > 1 and tuple(routes[k]) not in done
            and tuple(routes[k][::-1]) not in done]


def first_caps(inst: Instance, routes: Sequence[Sequence[int]]) -> list[int]:
    """Each robot's battery for the loosening: the battery less :data:`FIRST_SLACK` (a route
    takes tasks on only while it keeps that much slack), or what its route takes where that
    is more."""
    return [min(inst.battery, max(route_time(inst, r), inst.battery - FIRST_SLACK))
            for r in routes]


def tighten(inst: Instance, routes: Sequence[Sequence[int]], caps: list[int],
            stuck: Sequence[int]) -> None:
    """Step 2 of the module doc: each stuck robot's battery lowered (in place) to leave it
    :data:`FIRST_SLACK` steps of slack and twice what it has."""
    for k in stuck:
        slack = inst.battery - route_time(inst, routes[k])
        caps[k] = min(caps[k], inst.battery - (2 * slack + FIRST_SLACK))


def loosen(inst: Instance, routes: Sequence[Sequence[int]], caps: Sequence[int],
           stuck: Sequence[int]) -> tuple[Routes, list[int]] | None:
    """Step 3 of the module doc: each route of ``stuck`` gives up tasks until its time is
    within its robot's battery in ``caps`` (a route keeps its last task, whatever its time).
    Each time, the task given up is the one whose move costs the fewest moves net (the moves
    it adds where it goes, less those it saves), among those that alone bring the route
    within its battery (else the one that saves the most); it goes where it adds the fewest
    moves within another robot's battery, or to a robot more (a robot's fixed cost counted
    in moves; its battery :func:`first_caps`'s). The routes and their batteries (indices
    kept, a robot added last); None when no task can be taken out, or one fits nowhere
    within the fleet."""
    out = [list(r) for r in routes]
    caps = list(caps)
    skip = set(stuck)
    moved = False
    for k in stuck:
        while len(out[k]) > 1 and route_time(inst, out[k]) > caps[k]:
            move = _best_move(inst, out, caps, k, route_time(inst, out[k]) - caps[k], skip)
            if move is None:
                return None
            i, where = move
            j = out[k].pop(i)
            moved = True
            if where is None:
                out.append([j])  # within the battery alone (the instance is servable)
                caps += first_caps(inst, out[-1:])
            else:
                out[where[0]].insert(where[1], j)
    return (out, caps) if moved else None  # not moved: every stuck route has one task


def _best_move(inst: Instance, routes: Routes, caps: Sequence[int], k: int, need: int,
               skip: set[int]) -> tuple[int, tuple[int, int] | None] | None:
    """(position in route ``k``, where its task goes: (route, position), or None for a robot
    more) for :func:`loosen`; None when no task of route ``k`` can go anywhere."""
    d, s = inst.paths.matrix, inst.service_time
    # every gap between two stops of the routes that may take a task, with its route's room
    a, b, owner = [], [], []
    for r, route in enumerate(routes):
        if r in skip or not route:
            continue
        stops = [0, *route, 0]
        a += stops[:-1]
        b += stops[1:]
        owner += [r] * (len(stops) - 1)
    gaps_a, gaps_b = np.asarray(a, dtype=np.int64), np.asarray(b, dtype=np.int64)
    owners = np.asarray(owner, dtype=np.int64)
    room = np.asarray([caps[r] - route_time(inst, routes[r]) - s for r in range(len(routes))],
                      dtype=np.int64)
    first = np.searchsorted(owners, owners, side="left") if len(owners) else owners
    new_robot = len(routes) < inst.robots
    fixed = inst.fixed_cost / max(inst.distance_cost, 1e-9)  # a robot's fixed cost, in moves
    stops = [0, *routes[k], 0]
    best: tuple[bool, float, int, tuple[int, int] | None] | None = None
    for i in range(1, len(stops) - 1):
        j = stops[i]
        saved = int(d[stops[i - 1], j]) + int(d[j, stops[i + 1]]) - int(d[stops[i - 1],
                                                                            stops[i + 1]])
        where: tuple[int, int] | None = None
        added = np.inf
        if len(owners):
            extra = d[gaps_a, j] + d[j, gaps_b] - d[gaps_a, gaps_b]
            fits = np.flatnonzero(extra <= room[owners])
            if len(fits):
                g = int(fits[np.argmin(extra[fits])])
                added, where = float(extra[g]), (int(owners[g]), int(g - first[g]))
        if where is None and new_robot:
            added = fixed + int(d[0, j]) + int(d[j, 0])
        if not np.isfinite(added):
            continue
        enough = saved + s >= need
        key = (not enough, added - saved if enough else -saved, i, where)
        if best is None or key[:2] < best[:2]:
            best = key
    return None if best is None else (best[2] - 1, best[3])
