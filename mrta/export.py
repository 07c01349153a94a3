"""The routing relaxation as integer data, and its export to VRPLIB (``mrta export``).

The routing relaxation of an instance drops the collisions: nodes are the depot (0) and the
tasks (1..n), an arc's length is the number of moves of the shortest path between them (the
depot not passable mid-route, :attr:`mrta.grid.ShortestPaths.matrix`), each task takes
``service_time`` steps, a route may take at most ``battery`` steps (moves plus service, as
:func:`mrta.routes.route_time` counts them), at most ``robots`` routes, and a route costs
``fixed_cost`` plus ``distance_cost`` per move.

Routing solvers and the VRPLIB format take integers, so the costs are scaled to integers
exactly (:func:`integer_costs`), and an arc that does not exist (two tasks reachable from each
other only through the depot) gets the length :data:`ABSENT_ARC`. The peers (``peers/``) give
the same data to PyVRP and OR-Tools; docs/peers.md describes both.

The file is written with the ``vrplib`` package (``vrplib.write_instance``) in the fields that
PyVRP's reader understands (pyvrp.org, "The VRPLIB format"; ``pyvrp/read.py`` of PyVRP 0.14:
``VEHICLES_MAX_DURATION`` is read as the shift duration, ``VEHICLES_FIXED_COST`` and
``VEHICLES_UNIT_DISTANCE_COST`` per vehicle, durations equal to the edge weights).
"""

from __future__ import annotations

import argparse
import re
import sys
from dataclasses import dataclass
from fractions import Fraction
from math import lcm
from pathlib import Path
from typing import Any

import numpy as np

from mrta import grid
from mrta.errors import MrtaError
from mrta.instance import Instance, read_instance

# The length written for an arc that does not exist: more than any battery (instances cap it
# at 2**31 - 1), so a route over it breaks the maximum duration in every reader, and below
# PyVRP's MAX_VALUE (2**44, what PyVRP itself uses for a missing edge), so it warns of nothing.
ABSENT_ARC = 1 << 42
INT64_MAX = (1 << 63) - 1
FORMATS = ("vrplib",)


class ScalingError(MrtaError):
    """The costs have no exact integer scaling that keeps every total inside int64."""


class ExportError(MrtaError):
    """The export cannot be written (its extra is missing, or the file cannot be created)."""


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


# -- VRPLIB ----------------------------------------------------------------------------------


def _vrplib_name(name: str) -> str:
    """The name as one VRPLIB word: vrplib's reader splits at spaces and stops at a line that
    holds "EOF" or "_SECTION", so other characters become '_' and such a name is lowercased."""
    word = re.sub(r"[^A-Za-z0-9._-]+", "_", name) or "instance"
    return word.lower() if "EOF" in word or "_SECTION" in word else word


def vrplib_data(instance: Instance) -> dict[str, Any]:
    """The keys and sections :func:`write_vrplib` writes, in order."""
    costs = integer_costs(instance)
    n = instance.n_tasks
    scaled = "" if costs.scale == 1 else (
        f"; costs are multiplied by {costs.scale} to be integers (the objective is "
        f"{costs.scale} times mrta's routing cost)")
    absent = int(absent_arcs(instance).sum())
    missing = "" if not absent else (
        f"; {absent} arcs do not exist (tasks joined only through the depot) and have weight "
        f"{ABSENT_ARC}")
    service = np.full(n + 1, instance.service_time, dtype=np.int64)
    service[0] = 0
    return {
        "NAME": _vrplib_name(instance.name),
        "COMMENT": "mrta routing relaxation: shortest-path moves between depot and tasks, "
                   "service steps, battery as maximum duration" + scaled + missing,
        "TYPE": "VRP",
        "DIMENSION": n + 1,
        "VEHICLES": instance.robots,
        "VEHICLES_MAX_DURATION": instance.battery,
        "VEHICLES_FIXED_COST": costs.fixed,
        "VEHICLES_UNIT_DISTANCE_COST": costs.distance,
        "EDGE_WEIGHT_TYPE": "EXPLICIT",
        "EDGE_WEIGHT_FORMAT": "FULL_MATRIX",
        "EDGE_WEIGHT_SECTION": arc_lengths(instance),
        "SERVICE_TIME_SECTION": service,
        "DEPOT_SECTION": [1, -1],
    }


def write_vrplib(instance: Instance, path: str | Path) -> None:
    """Write the routing relaxation as an EXPLICIT FULL_MATRIX VRPLIB instance.

    Node 1 is the depot, nodes 2..n+1 the tasks in instance order. ``vrplib.read_instance``
    and ``pyvrp.read`` read it back.

    Raises
    ------
    ExportError
        when the ``vrplib`` package is not installed or the file cannot be written.
    ScalingError
        when the costs cannot be scaled to integers exactly (:func:`integer_costs`).
    """
    try:
        import vrplib
    except ImportError:
        raise ExportError("export --format vrplib needs the optional extra 'peers' (the vrplib "
                          "package): pip install -e '.[peers]'") from None
    data = vrplib_data(instance)
    try:
        vrplib.write_instance(path, data)
    except OSError as exc:
        raise ExportError(f"{path}: cannot be written: {exc.strerror or exc}") from None


# -- the command line ------------------------------------------------------------------------


def cmd_export(args: argparse.Namespace) -> int:
    """``mrta export``: read the instance, write the relaxation, say where."""
    if args.format not in FORMATS:
        raise ExportError(f"--format {args.format}: expected one of {', '.join(FORMATS)}")
    instance = read_instance(args.instance)
    out = args.out if args.out is not None else f"{Path(args.instance).stem}.vrp"
    write_vrplib(instance, out)
    print(f"wrote {out}", file=sys.stderr)
    return 0


HELP = "write an instance's routing relaxation for other solvers (VRPLIB)"
DESCRIPTION = (
    "Write the routing relaxation of an instance (no collisions): the depot and the tasks as "
    "nodes, shortest-path moves as an explicit full matrix, service steps, the battery as the "
    "vehicles' maximum duration, the robots as vehicles with their fixed and per-move costs. "
    "Costs are scaled to integers exactly (the COMMENT line says by how much); arcs that do "
    f"not exist get the weight {ABSENT_ARC}, more than any battery. vrplib.read_instance and "
    "pyvrp.read read the file. Needs the extra 'peers'.")


def add_parser(sub: argparse._SubParsersAction) -> None:
    """Add ``mrta export`` to the command line's sub-commands."""
    p = sub.add_parser("export", help=HELP, description=DESCRIPTION)
    p.add_argument("instance", help="instance file (TOML, see docs/instance-format.md)")
    p.add_argument("--format", choices=FORMATS, default="vrplib",
                   help="output format (default vrplib; the only one so far)")
    p.add_argument("--out", metavar="FILE.vrp",
                   help="write here (default: the instance's file name with .vrp, in the "
                        "current folder)")
    p.set_defaults(func=cmd_export)
