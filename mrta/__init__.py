"""mrta: multi-robot task allocation and path planning on warehouse grids (Li & Li 2017).

The core: instances, the grid and its shortest paths, solutions, the validator. Solvers live
in the ``milp`` and ``heuristics`` packages and are looked up by name (:mod:`mrta.methods`).
"""

from mrta.errors import InstanceError, MrtaError, SolutionError
from mrta.instance import Instance, read_instance
from mrta.solution import Route, Solution, Status, read_solution
from mrta.validate import Report, Violation, validate

__all__ = [
    "Instance",
    "InstanceError",
    "MrtaError",
    "Report",
    "Route",
    "Solution",
    "SolutionError",
    "Status",
    "Violation",
    "read_instance",
    "read_solution",
    "validate",
]
__version__ = "0.1.0"
