"""The exact time-expanded model of Li & Li (2017): build it (numpy/scipy), solve it (HiGHS)."""

from milp.model import Options, TimeExpandedModel, build, robots_upper_bound
from milp.solver import extract, solve, solve_model, start_vector

__all__ = ["Options", "TimeExpandedModel", "build", "extract", "robots_upper_bound", "solve",
           "solve_model", "start_vector"]
