"""The exact time-expanded model of Li & Li (2017): build it (numpy/scipy), solve it (HiGHS)."""

from mrta.milp.model import (
                        ModelSize,
                        Options,
                        OutOfTime,
                        TimeExpandedModel,
                        build,
                        estimate,
                        robots_upper_bound,
)
from mrta.milp.solver import default_max_memory, extract, solve, solve_model, start_vector

__all__ = ["ModelSize", "Options", "OutOfTime", "TimeExpandedModel", "build",
           "default_max_memory", "estimate", "extract", "robots_upper_bound", "solve",
           "solve_model", "start_vector"]
