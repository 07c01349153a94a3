"""The subset master, up to 16 tasks: choose a partition of the tasks into robot tours (set
partitioning over every task subset whose shortest tour fits the battery), cheapest first, never
the same twice.

Columns come from Held-Karp (:func:`mrta.paths.routing_bound.subset_tours`). The set-partitioning
MILP is solved by HiGHS through highspy, kept alive between iterations so that each no-good cut
is one added row (cvxpy would rebuild and recompile the model at every iteration).
:class:`SubsetSearch` is the routing master of that enumeration, as the driver runs it.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from mrta.clock import Deadline, OutOfTime
from mrta.exact.partition import Leaf, OnLeaf
from mrta.instance import Instance
from mrta.paths.routing_bound import MAX_TASKS, routing_optimum, subset_tours, tour_order
from mrta.solution import at_most


@dataclass(frozen=True)
class Partition:
    value: float  # fixed cost per tour + distance cost of each shortest tour
    subsets: tuple[int, ...]  # bitmasks over tasks (bit j = task point j+1)


class Master:
    def __init__(self, inst: Instance, threads: int | None = None,
                 tours: tuple[np.ndarray, np.ndarray] | None = None, log: bool = False):
        import highspy

        from mrta.milp.solver import quiet

        if inst.n_tasks > MAX_TASKS:
            raise ValueError(f"{inst.n_tasks} tasks: the master enumerates task subsets and "
                             f"stops at {MAX_TASKS}")
        self.inst = inst
        moves, self.table = tours if tours is not None else subset_tours(inst)
        self.columns = np.flatnonzero(np.isfinite(moves))
        self.columns = self.columns[self.columns > 0]
        self.cost = inst.fixed_cost + inst.distance_cost * moves[self.columns]
        n, m = inst.n_tasks, len(self.columns)
        with quiet(not log):  # HiGHS prints a banner from C++ when it starts
            h = highspy.Highs()
        h.setOptionValue("output_flag", log)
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


class SubsetSearch:
    """Partitions cheapest first (see the module docstring): the first by dynamic programming
    over subsets (:func:`mrta.paths.routing_bound.routing_optimum`), the set-partitioning MILP
    built only if the enumeration has to go on past it."""

    name = "the subset enumeration"

    def __init__(self, inst: Instance, incumbent: float = math.inf,
                 threads: int | None = None, log: bool = False):
        self.inst = inst
        self.ub = float(incumbent)
        self.threads, self.log = threads, log
        self.floor = -math.inf  # the routing relaxation's optimum, once known
        self.stats: dict[str, Any] = {"iterations": 0, "master_columns": None}

    def improve(self, cost: float) -> None:
        self.ub = min(self.ub, cost)

    def run(self, leaf: OnLeaf, deadline: Deadline) -> tuple[float, bool, str]:
        """Hand partitions to ``leaf`` cheapest first until the next one's value reaches the
        plan at hand (then every solution not yet accounted for costs at least that much)."""
        inst = self.inst
        tours = subset_tours(inst)
        try:
            first = routing_optimum(inst, tours, deadline=deadline)
        except ValueError:  # no partition at all
            return math.inf, True, "no set of tours within the battery and the fleet"
        except OutOfTime:
            return -math.inf, False, "the time limit ran out in the routing relaxation"
        self.floor = floor = first.cost  # the cheapest partition: a bound on every solution
        pending: Partition | None = Partition(first.cost, first.subsets)
        master: Master | None = None
        tried: list[Partition] = []
        last_value = -math.inf  # the last partition's value: every untried one costs more
        try:
            while True:
                if at_most(self.ub, floor):  # the plan meets the routing relaxation itself
                    return floor, True, ""
                if pending is not None:
                    p, pending = pending, None
                else:
                    if master is None:
                        master = Master(inst, threads=self.threads, tours=tours, log=self.log)
                        for done in tried:
                            master.exclude(done)
                    nxt = master.next(time_limit=deadline.seconds())
                    if nxt is None and master.timed_out:
                        bound = max(master.last_bound, last_value, floor)
                        return (min(bound, self.ub), False,
                                "the time limit ran out in the subset master")
                    if nxt is None and master.failed is not None:
                        # no claim from HiGHS: what the partitions returned so far prove
                        return (min(max(last_value, floor), self.ub), False,
                                f"the master MILP stopped with HiGHS status {master.failed!r}; "
                                "the bound is what the partitions tried so far prove")
                    if nxt is None:  # proven by the master: every partition tried
                        self.stats["iterations"] += 1
                        return self.ub, True, ""
                    p = nxt
                self.stats["iterations"] += 1
                last_value = max(last_value, p.value)
                if at_most(self.ub, p.value):
                    return min(p.value, self.ub), True, ""
                if deadline.passed() and math.isfinite(self.ub):
                    # (without a plan yet, the leaf's planner still runs: quick, and a plan)
                    return p.value, False, "the time limit ran out in the subset enumeration"
                leaf(Leaf([tour_order(inst, tours[1], s) for s in p.subsets], p.value))
                tried.append(p)
                if master is not None:
                    master.exclude(p)
        finally:
            self.stats["master_columns"] = None if master is None else len(master.columns)
