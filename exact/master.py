"""The master problem: choose a partition of the tasks into robot tours (set partitioning over
every task subset whose shortest tour fits the battery), cheapest first, never the same twice.

Columns come from Held-Karp (:func:`mrta.routing_bound.subset_tours`). The set-partitioning
MILP is solved by HiGHS through highspy, kept alive between iterations so that each no-good cut
is one added row (cvxpy would rebuild and recompile the model at every iteration).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from mrta.instance import Instance
from mrta.routing_bound import MAX_TASKS, subset_tours, tour_order


@dataclass(frozen=True)
class Partition:
    value: float  # fixed cost per tour + distance cost of each shortest tour
    subsets: tuple[int, ...]  # bitmasks over tasks (bit j = task point j+1)


class Master:
    def __init__(self, inst: Instance, threads: int | None = None,
                 tours: tuple[np.ndarray, np.ndarray] | None = None):
        import highspy

        from milp.solver import quiet

        if inst.n_tasks > MAX_TASKS:
            raise ValueError(f"{inst.n_tasks} tasks: the master enumerates task subsets and "
                             f"stops at {MAX_TASKS}")
        self.inst = inst
        moves, self.table = tours if tours is not None else subset_tours(inst)
        self.columns = np.flatnonzero(np.isfinite(moves))
        self.columns = self.columns[self.columns > 0]
        self.cost = inst.fixed_cost + inst.distance_cost * moves[self.columns]
        n, m = inst.n_tasks, len(self.columns)
        with quiet(True):  # HiGHS prints a banner from C++ when it starts
            h = highspy.Highs()
        h.setOptionValue("output_flag", False)
        h.setOptionValue("mip_rel_gap", 0.0)
        if threads:
            h.setOptionValue("threads", threads)
        inf = highspy.kHighsInf
        h.addVars(m, np.zeros(m), np.ones(m))
        h.changeColsCost(m, np.arange(m, dtype=np.int32), self.cost)
        h.changeColsIntegrality(m, np.arange(m, dtype=np.int32),
                                np.array([highspy.HighsVarType.kInteger] * m))
        for j in range(n):  # every task in exactly one tour
            idx = np.flatnonzero((self.columns >> j) & 1).astype(np.int32)
            h.addRow(1.0, 1.0, len(idx), idx, np.ones(len(idx)))
        fleet = np.arange(m, dtype=np.int32)  # at most the fleet's robots
        h.addRow(-inf, float(inst.robots), m, fleet, np.ones(m))
        self.h, self.inf = h, inf
        self.iterations = 0
        self.exhausted = False
        self.timed_out = False
        self.failed: str | None = None
        self.last_bound = -inf

    def next(self, time_limit: float | None = None) -> Partition | None:
        """The cheapest partition not cut off yet, or None, and then one of three says why:
        ``exhausted`` (HiGHS proved that no partition is left), ``timed_out`` (the time ran out
        first; ``last_bound`` bounds every partition left) or ``failed`` (any other HiGHS
        status, e.g. a memory limit or an error, named there: no claim either way)."""
        import highspy

        # HiGHS compares its limit with the run time summed over every run of this object
        self.h.setOptionValue("time_limit", float("inf") if time_limit is None
                              else self.h.getRunTime() + time_limit)
        self.h.run()
        self.iterations += 1
        status = self.h.getModelStatus()
        self.exhausted = status == highspy.HighsModelStatus.kInfeasible
        self.timed_out = status == highspy.HighsModelStatus.kTimeLimit
        self.failed = None
        if status == highspy.HighsModelStatus.kOptimal:
            x = np.asarray(self.h.getSolution().col_value)
            chosen = np.flatnonzero(x > 0.5)
            return Partition(float(self.cost[chosen].sum()),
                             tuple(int(s) for s in self.columns[chosen]))
        if self.timed_out:
            dual = float(self.h.getInfo().mip_dual_bound)
            self.last_bound = dual if np.isfinite(dual) else -self.inf
        elif not self.exhausted:
            self.failed = self.h.modelStatusToString(status)
        return None

    def exclude(self, p: Partition) -> None:
        """The no-good cut: never this set of tours again."""
        idx = np.searchsorted(self.columns, np.array(p.subsets)).astype(np.int32)
        self.h.addRow(-self.inf, len(idx) - 1.0, len(idx), idx, np.ones(len(idx)))

    def order(self, subset: int) -> list[int]:
        """The visiting order (task points 1..n) of a subset's shortest tour."""
        return tour_order(self.inst, self.table, subset)
