"""Local search on routes over the shortest-path distances (collisions not seen here): relocate,
swap, 2-opt within a route and 2-opt* between routes, over granular neighbourhoods (each task
against its ``neighbours`` nearest), first improvement, until no move lowers fixed plus
distance cost within the fleet, and within the battery or at a cost per step over it; with a
``reserve``, each step a route takes of the last ``reserve`` steps of the battery costs
``reserve_weight`` (slack kept for the waits that avoid collisions). The loop is compiled
(:mod:`heuristics.granular`).

Measured on the split of the nearest-neighbour tour at 400 tasks (random-32-32-20): the
previous pure-Python search, which scanned every pair of positions per move and restarted
after each, reached 3066 in 0.15 s; the granular kernel reaches 2734 in 0.005 s. In an hga run
of 20 s the kernel is then 4.0 s of 1,080 evaluations (cProfile).

Routes are lists of task points (1..n); 0 is the depot. Distances are symmetric.
"""

from __future__ import annotations

import numpy as np

from heuristics.granular import improve, nearest
from mrta.instance import Instance
from mrta.routes import Routes, route_moves

NEIGHBOURS = 20  # granular neighbourhood size (HGS-CVRP's nbGranular default)
HARD = 1e15  # the weight per step over the battery that keeps a feasible routing feasible


class LocalSearch:
    def excess(self, routes: Routes) -> int:
        """Steps over the battery, summed over the routes."""
        return sum(max(0, route_moves(self.d, r) + self.s * len(r) - self.b) for r in routes)

    def reserve_cost(self, routes: Routes) -> float:
        """The reserve's price: ``reserve_weight`` per step a route takes of the reserve."""
        if not (self.reserve and self.reserve_weight):
            return 0.0  # no reserve (the default): nothing to count per evaluation
        soft = self.b - self.reserve
        return self.reserve_weight * sum(
            max(0, route_moves(self.d, r) + self.s * len(r) - soft) for r in routes)

    def __init__(self, inst: Instance, max_passes: int = 50, neighbours: int = NEIGHBOURS,
                 reserve: int = 0, reserve_weight: float = 0.0):
        self.d = inst.paths.matrix.astype(np.int64)
        self.near = nearest(self.d, neighbours)
        self.s, self.b, self.fleet = inst.service_time, inst.battery, inst.robots
        self.fc, self.dc = inst.fixed_cost, inst.distance_cost
        self.max_passes = max_passes
        self.reserve, self.reserve_weight = reserve, reserve_weight  # steps kept for waits
        self.n = inst.n_tasks

    def __call__(self, routes: Routes, rng: np.random.Generator | None = None,
                 weight: float = HARD) -> Routes:
        """The improved routes; ``rng`` shuffles the order in which tasks are tried, and
        ``weight`` is the cost of a step over the battery (the default: never go over)."""
        routes = [list(r) for r in routes if r]
        slots = max(len(routes), min(self.fleet, self.n))
        table = np.zeros((slots, self.n + 1), dtype=np.int64)
        length = np.zeros(slots, dtype=np.int64)
        for k, r in enumerate(routes):
            table[k, : len(r)] = r
            length[k] = len(r)
        order = np.arange(1, self.n + 1, dtype=np.int64)
        if rng is not None:
            rng.shuffle(order)
        improve(self.d, self.near, order, table, length, self.s, self.b, self.fc, self.dc,
                weight, self.b - self.reserve, self.reserve_weight, self.fleet, self.max_passes)
        return [[int(x) for x in table[k, : length[k]]] for k in range(slots) if length[k]]
