"""mrta: multi-robot task allocation and path planning on warehouse grids (Li & Li 2017).

The model sits in this package's own modules (instances, the grid and its shortest paths,
solutions, collision rules, the validator, the method registry, the clock); above it come
``mrta.paths`` (routes, the routing bound, the space-time planner), the solvers ``mrta.milp``,
``mrta.heuristics``, ``mrta.exact`` and ``mrta.peers`` (looked up by name in
:mod:`mrta.methods` and loaded only when first used), then ``mrta.study`` (sweeps, tables,
statistics, plots) and ``mrta.show`` (timelines, drawings, animations), and the command line
``mrta.cli`` on top. This module is the one-call API: :func:`solve`, :func:`compare`,
:func:`read_instance`, :func:`validate`.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

from mrta.errors import InstanceError, MrtaError, SolutionError
from mrta.instance import Instance, read_instance
from mrta.progress import Progress
from mrta.solution import Route, Solution, Status, read_solution
from mrta.validate import Report, Violation, validate

__version__ = "0.3.0"


def solve(instance: Instance | str | Path, method: str | None = None, *, seed: int = 1,
          time_limit: float | None = None, **options: Any) -> Solution:
    """Solve an instance (or an instance file) with one method (default: the registry's
    default, hga); returns a checked Solution.

    ``time_limit`` None means the method's default budget (``mrta methods`` lists them);
    ``options`` are the method's options (``generations=200``, ``gap=0.01``, ``prune=False``),
    checked against its declaration. ``on_progress=callable`` hears of each step of methods
    that report progress.
    """
    from mrta import methods

    inst = instance if isinstance(instance, Instance) else read_instance(instance)
    return methods.run(method or methods.DEFAULT_METHOD, inst, seed=seed, time_limit=time_limit,
                       **options)


def compare(instances: list[str | Path], methods: list[str], seeds: list[int], out: str | Path,
            **kwargs: Any) -> Path:
    """Run a sweep into the CSV ``out`` (see :func:`mrta.study.harness.compare`); returns the
    path of the summary CSV."""
    from mrta.study import harness

    return harness.compare(instances, methods, seeds, out, **kwargs)


__all__ = [
    "Instance",
    "InstanceError",
    "MrtaError",
    "Progress",
    "Report",
    "Route",
    "Solution",
    "SolutionError",
    "Status",
    "Violation",
    "__version__",
    "compare",
    "read_instance",
    "read_solution",
    "solve",
    "validate",
]
