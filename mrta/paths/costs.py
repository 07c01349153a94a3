"""The routing relaxation as integer data: what routing solvers (the peers, VRPLIB) take.

The routing relaxation of an instance drops the collisions: nodes are the depot (0) and the
tasks (1..n), an arc's length is the number of moves of the shortest path between them (the
depot not passable mid-route, :attr:`mrta.grid.ShortestPaths.matrix`), each task takes
``service_time`` steps, a route may take at most ``battery`` steps (moves plus service, as
:func:`mrta.paths.routes.route_time` counts them), at most ``robots`` routes, and a route costs
``fixed_cost`` plus ``distance_cost`` per move.

Routing solvers take integers, so the costs are scaled to integers exactly
(:func:`integer_costs`), and an arc that does not exist (two tasks reachable from each other
only through the depot) gets the length :data:`ABSENT_ARC`. The peers (``mrta.peers``) give
the same data to PyVRP and OR-Tools, :mod:`mrta.formats.vrplib` writes it to a file;
docs/peers.md describes both.
"""

from __future__ import annotations

from dataclasses import dataclass
from fractions import Fraction
from math import lcm

import numpy as np

from mrta import grid
from mrta.errors import MrtaError
from mrta.instance import Instance

# The length written for an arc that does not exist: more than any battery (instances cap it
# at 2**31 - 1), so a route over it breaks the maximum duration in every reader, and below
# PyVRP's MAX_VALUE (2**44, what PyVRP itself uses for a missing edge), so it warns of nothing.
ABSENT_ARC = 1 << 42
INT64_MAX = (1 << 63) - 1



class ScalingError(MrtaError):
    """The costs have no exact integer scaling that keeps every total inside int64."""


@dataclass(frozen=True, slots=True)
class IntegerCosts:
    """The costs times ``scale``, as integers: a routing that costs ``c`` in these units costs
    ``c / scale`` in the instance's."""

    fixed: int
    distance: int
    scale: int

    def unscaled(self, cost: int) -> float:
        """A cost in these units, in the instance's (exact up to the final float)."""
        return float(Fraction(int(cost), self.scale))


def _decimal(x: float) -> Fraction:
    """The shortest decimal that reads back as ``x`` (Python's repr): the number a user wrote
    in the instance file, 0.6 and not the binary 0.59999999999999997779..."""
    return Fraction(repr(float(x)))


def integer_costs(instance: Instance) -> IntegerCosts:
    """The fixed and distance costs scaled by the least common denominator of their decimals.

    Raises
    ------
    ScalingError
        when a scaled cost, or the cost of the dearest routing a solver could build (every
        robot used, every route a battery long, and an absent arc on each leg where arcs are
        absent), would not fit in a signed 64-bit integer.
    """
    fixed, distance = _decimal(instance.fixed_cost), _decimal(instance.distance_cost)
    scale = lcm(fixed.denominator, distance.denominator)
    fc, dc = int(fixed * scale), int(distance * scale)
    longest = instance.robots * instance.battery
    if absent_arcs(instance).any():
        longest = max(longest, (instance.n_tasks + 1) * ABSENT_ARC)
    worst = instance.robots * fc + dc * longest
    if worst > INT64_MAX:
        raise ScalingError(
            f"robots.fixed_cost {instance.fixed_cost!r} and robots.distance_cost "
            f"{instance.distance_cost!r} have no exact integer scaling for a routing solver: "
            f"scaled by {scale} to be integers, a routing could cost {worst:.3g}, more than "
            "int64 holds (use costs with fewer decimals)")
    return IntegerCosts(fc, dc, scale)


def absent_arcs(instance: Instance) -> np.ndarray:
    """``(n+1) x (n+1)`` booleans: True where no leg exists (whatever sentinel the shortest
    paths use for "unreachable": -1 or a large positive :data:`mrta.grid.UNREACHABLE`)."""
    d = instance.paths.matrix
    absent = d < 0
    if grid.UNREACHABLE > 0:
        absent |= d >= grid.UNREACHABLE
    return absent


def arc_lengths(instance: Instance) -> np.ndarray:
    """The relaxation's arc lengths (moves), :data:`ABSENT_ARC` where no leg exists."""
    lengths = np.where(absent_arcs(instance), ABSENT_ARC, instance.paths.matrix)
    return lengths.astype(np.int64)
