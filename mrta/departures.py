"""What the depot's exits allow under ``collisions.mode = "forbid"``: a counting argument.

Every used robot leaves the depot by one move onto an *exit*, a free cell one legal move from
the depot (SPEC §1: eight directions, no corner cutting unless the motion rule allows it), and
comes back by one move from an exit. The depot never counts for collisions; its exits do. So
under the vertex rule, at one step an exit holds one robot, and:

- at most ``e`` robots leave the depot at each step, and at most ``e`` step back onto it at
  each step (``e``: the exits' count);
- without waits a robot cannot stay on the depot, so every used robot is on an exit at t = 1:
  **a plan uses at most e robots**;
- with waits, robot k's route takes ``T_k`` steps (moves and service, no waits), it leaves at
  ``d_k >= 0`` and is back at ``a_k <= battery`` with ``a_k - d_k >= T_k``. Its *slack*
  ``battery - T_k`` is at least ``d_k + (battery - a_k)``. Of any m robots, the j-th to leave
  (j = 0, 1, ...) leaves at step ``floor(j / e)`` or later, and the j-th from the end comes
  back ``floor(j / e)`` steps before the battery or earlier, so **the m robots' slacks sum to at
  least 2 * sum_{j < m} floor(j / e)**.

The last one proves more than it seems where tasks are far. Tasks that cannot share a route
(:meth:`mrta.instance.Instance.incompatible_tasks`: each pair's shortest joint route exceeds
the battery) are served by distinct robots, and the one serving task i has at most ``battery -
(its round trip + service)`` of slack. If those bounds, smallest first, break the sum above for
some m, no collision-free plan exists. (The pairs' own collisions prove more, by search:
benchmarks/full_round_trips.py.)

Every method is asked through :func:`no_plan` before it searches (:mod:`mrta.methods`): an
instance it proves without a plan gets ``infeasible`` with the argument as its message, at
once, from any method. :func:`fleet_cap` gives the solvers the fleet that the second point
leaves (a plan of the smaller fleet is one of the instance).
"""

from __future__ import annotations

import numpy as np

from mrta.instance import Instance


def exits(inst: Instance) -> int:
    """The depot's exits: the free cells one legal move from it."""
    return int((inst.grid.neighbors_of(np.array([inst.depot]))[0] >= 0).sum())


def _counts(inst: Instance) -> bool:
    """Whether the argument holds: forbid mode under the vertex rule."""
    return inst.forbid and "vertex" in inst.conflicts


def fleet_cap(inst: Instance) -> int:
    """The most robots a collision-free plan can use: the fleet, or without waits under
    forbid mode and the vertex rule, at most the depot's exits."""
    if _counts(inst) and not inst.allow_wait:
        return min(inst.robots, exits(inst))
    return inst.robots


def no_plan(inst: Instance) -> str | None:
    """Why no collision-free plan exists, proven by the module's counting argument, or None
    (nothing proven: a plan may or may not exist)."""
    if not _counts(inst):
        return None
    e = exits(inst)
    if e == 0:
        return "the depot has no exit: no robot can leave it"
    if not inst.allow_wait:
        need = inst.robots_lower_bound()
        if need > e:
            return (f"without waits every robot leaves the depot at the first step, onto one of "
                    f"its {e} exit cell(s), which hold one robot each, so a collision-free plan "
                    f"uses at most {e} robot(s); serving every task within the battery takes at "
                    f"least {need}")
        return None
    # the round trips from open_paths: never longer than any route's way there and back
    d, s, b = inst.open_paths.matrix, inst.service_time, inst.battery
    slack = sorted(b - (int(d[0, i]) + int(d[i, 0]) + s) for i in inst.incompatible_tasks())
    have = need = 0
    for j, room in enumerate(slack):
        have += room
        need += 2 * (j // e)
        if have < need:
            return (f"{j + 1} tasks, no two of which fit one route within the battery, need "
                    f"{j + 1} robots whose slacks (the battery less the task's round trip and "
                    f"service) sum to at most {have} steps; but the depot's {e} exit cell(s) let "
                    f"at most {e} robot(s) leave, and {e} come back, at each step, which takes "
                    f"at least {need} steps of slack from {j + 1} robots")
    return None
