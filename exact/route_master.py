"""The route master of branch-and-price: the routing relaxation as a linear programme over
routes, kept alive in HiGHS (highspy) while columns are added and branching rows are switched on
and off.

    min  sum_r c_r x_r
    s.t. sum_r a_jr x_r = 1           every task j once (a_jr: visits of j by route r)
         lo <= sum_r x_r <= hi        the fleet (branching narrows it)
         lo_e <= sum_r b_er x_r <= hi_e   branching on edge e = {i, j} (b_er: traversals)
         x >= 0

Route r costs ``fixed_cost + distance_cost * moves`` along shortest legs (exactly
:func:`mrta.paths.routes.route_time`'s legs). One artificial column per task, at a cost above any
incumbent, keeps every node's LP feasible; a node whose bound reaches the incumbent is pruned
whether or not it uses them.
"""

from __future__ import annotations

import itertools
from collections.abc import Collection, Iterable, Sequence
from dataclasses import dataclass, field

import numpy as np

from mrta.clock import Deadline

Edge = tuple[int, int]


def canonical(route: Sequence[int]) -> tuple[int, ...]:
    """A route and its reverse cost the same and use the same edges: one of them is kept."""
    r = tuple(int(x) for x in route)
    return min(r, r[::-1])


def route_edges(route: Sequence[int]) -> dict[Edge, int]:
    """Undirected edges (i < j, 0 the depot) and how often the route traverses each."""
    out: dict[Edge, int] = {}
    stops = [0, *route, 0]
    for a, b in itertools.pairwise(stops):
        e = (a, b) if a < b else (b, a)
        out[e] = out.get(e, 0) + 1
    return out


def renumbered(idx: Iterable[int], gone: np.ndarray) -> list[int]:
    """Row or column numbers ``idx`` after HiGHS deleted the sorted numbers ``gone`` (it
    numbers those left in order)."""
    a = np.asarray(list(idx), dtype=np.int64)
    return (a - np.searchsorted(gone, a)).tolist()


def cut_hits(route: Sequence[int], tri: Collection[int], memory: Collection[int]) -> int:
    """A route's coefficient in the limited-memory subset-row cut on the task triplet ``tri``
    with ``memory`` (Pecin, Pessoa, Poggi and Uchoa 2017): along the route, each second visit to
    the triplet counts, the count of visits forgotten at every task out of the memory (the
    triplet's tasks are always in it). With every task in the memory: floor(visits / 2), the
    cut of Jepsen et al. (2008). The labelling counts the same
    (:func:`mrta.exact.labelling.label`)."""
    odd = False
    hits = 0
    for j in route:
        if j in tri:
            hits += odd
            odd = not odd
        elif j not in memory:
            odd = False
    return hits


def cut_memory(routes: Iterable[Sequence[int]], tri: Collection[int]) -> frozenset[int]:
    """The least memory with which every route of ``routes`` keeps its full coefficient in the
    cut on ``tri``: the tasks between each first and second, third and fourth (and so on)
    visit of a route to the triplet, and the triplet's own."""
    memory = set(tri)
    for r in routes:
        at = [k for k, j in enumerate(r) if j in tri]
        for a, b in zip(at[::2], at[1::2], strict=False):
            memory.update(r[a + 1: b])
    return frozenset(memory)


@dataclass
class NodeRows:
    """What a branch-and-price node adds to the master: fleet and edge-flow bounds."""

    fleet: tuple[int, int]
    edges: dict[Edge, tuple[int, int]] = field(default_factory=dict)
    # edges no solution of the node cheaper than the incumbent uses (reduced-cost arc
    # elimination): out of the pricing graph and their columns at zero, without a row
    eliminated: frozenset[Edge] = frozenset()

    def forbidden(self) -> list[Edge]:
        return sorted({e for e, (_, hi) in self.edges.items() if hi <= 0} | self.eliminated)


class RouteMaster:
    def __init__(self, d: np.ndarray, fixed_cost: float, distance_cost: float, n_tasks: int,
                 big: float, threads: int | None = None, log: bool = False):
        import highspy

        from mrta.milp.solver import quiet

        self.log = log
        self.d = d
        self.fixed_cost, self.distance_cost = float(fixed_cost), float(distance_cost)
        self.n = n_tasks
        with quiet(not log):  # HiGHS prints a banner from C++ when it starts
            h = highspy.Highs()
        h.setOptionValue("output_flag", log)
        # re-solved from the last basis after every change: presolve would throw it away
        h.setOptionValue("presolve", "off")
        h.setOptionValue("solver", "simplex")
        # primal simplex: new columns leave the last basis primal feasible (200 tasks, 60 s of
        # root column generation: bound 713 with dual simplex, 743 with primal)
        h.setOptionValue("simplex_strategy", 4)
        if threads:
            h.setOptionValue("threads", threads)
        self.inf = highspy.kHighsInf
        self.h = h
        n = n_tasks
        for _ in range(n):
            h.addRow(1.0, 1.0, 0, np.zeros(0, dtype=np.int32), np.zeros(0))
        h.addRow(0.0, self.inf, 0, np.zeros(0, dtype=np.int32), np.zeros(0))  # the fleet
        self.fleet_row = n
        self.big = float(big)
        self.n_cols = 0
        self.art_cols: list[int] = []
        for j in range(n):  # artificials: for every task row, the fleet row
            self._artificial(j)
        self._artificial(self.fleet_row)
        self.route_cols: list[int] = []
        self.routes: list[tuple[int, ...]] = []
        self.cost: list[float] = []
        self.edges_of: list[dict[Edge, int]] = []
        self.keys: dict[tuple[int, ...], int] = {}
        self.used = np.zeros(0, dtype=np.int64)  # the last turn each route was in the support
        self.turn = 0  # support() calls so far
        self.with_edge: dict[Edge, list[tuple[int, int]]] = {}
        self.edge_row: dict[Edge, int] = {}
        self.n_rows = n + 1
        self.cuts: list[tuple[int, int, int]] = []  # subset-row cuts on task triplets
        self.cut_memory: list[frozenset[int]] = []  # and their memories (see cut_hits)
        self.cut_rows: list[int] = []
        self.switched = False  # a node's bounds were set: the next solve is dual simplex

    def _artificial(self, row: int) -> None:
        self.h.addCol(self.big, 0.0, self.inf, 1, np.array([row], dtype=np.int32), np.ones(1))
        self.art_cols.append(self.n_cols)
        self.n_cols += 1

    def _full(self, x: np.ndarray) -> np.ndarray:
        """Primal values padded with zeros for the columns added since they were read."""
        return x if len(x) >= self.n_cols else np.concatenate([x, np.zeros(self.n_cols - len(x))])

    def route_x(self, x: np.ndarray) -> np.ndarray:
        return self._full(x)[np.array(self.route_cols, dtype=np.int64)]

    def artificial_sum(self, x: np.ndarray) -> float:
        return float(x[np.array(self.art_cols, dtype=np.int64)].sum())

    def route_cost(self, route: Sequence[int]) -> float:
        stops = [0, *route, 0]
        moves = sum(int(self.d[a, b]) for a, b in itertools.pairwise(stops))
        return self.fixed_cost + self.distance_cost * moves

    def add(self, routes: Iterable[Sequence[int]], forbidden: set[Edge] | None = None) -> int:
        """Add the routes not there yet; returns how many were new."""
        new = 0
        for r in routes:
            key = canonical(r)
            if not key or key in self.keys:
                continue
            col = self.n_cols
            self.n_cols += 1
            self.route_cols.append(col)
            edges = route_edges(key)
            idx = [j - 1 for j in key]
            rows: dict[int, float] = {}
            for j in idx:
                rows[j] = rows.get(j, 0.0) + 1.0
            rows[self.fleet_row] = 1.0
            for e, k in edges.items():
                if e in self.edge_row:
                    rows[self.edge_row[e]] = float(k)
            for tri, mem, row in zip(self.cuts, self.cut_memory, self.cut_rows, strict=True):
                hits = cut_hits(key, tri, mem)
                if hits:
                    rows[row] = float(hits)
            ub = 0.0 if forbidden and any(e in forbidden for e in edges) else self.inf
            ri = np.array(list(rows), dtype=np.int32)
            cost = self.route_cost(key)
            self.h.addCol(cost, 0.0, ub, len(ri), ri, np.array(list(rows.values())))
            self.keys[key] = col
            self.routes.append(key)
            self.cost.append(cost)
            self.edges_of.append(edges)
            self._index_edges(col, edges)
            new += 1
        if new:
            self.used = np.concatenate([self.used, np.full(new, self.turn, dtype=np.int64)])
        return new

    def _index_edges(self, col: int, edges: dict[Edge, int]) -> None:
        """Record that column ``col`` traverses each edge of ``edges`` that many times."""
        for e, k in edges.items():
            self.with_edge.setdefault(e, []).append((col, k))

    def support(self, x: np.ndarray) -> None:
        """Stamp the routes that the LP's solution ``x`` uses with this turn."""
        self.turn += 1
        self.used[self.route_x(x) > 1e-9] = self.turn

    def compact(self, keep: int) -> int:
        """Delete routes from the LP, those out of the support the longest first, never a
        basic one (the basis stays valid) nor one the LP has not seen yet, until ``keep`` are
        left (or none of those is left); returns how many went.
        A deleted route may come back from a pricing; the bounds never depend on the pool."""
        import highspy

        m = len(self.routes)
        if m <= keep:
            return 0
        status = self.h.getBasis().col_status
        basic = highspy.HighsBasisStatus.kBasic
        # neither basic, nor in the last LP's support, nor added since (unseen by the LP)
        free = np.array([k for k in range(m) if status[self.route_cols[k]] != basic
                         and self.used[k] < self.turn], dtype=np.int64)
        gone = free[np.argsort(self.used[free], kind="stable")[: m - keep]]
        if not len(gone):
            return 0
        cols = np.sort(np.array([self.route_cols[k] for k in gone], dtype=np.int32))
        self.h.deleteCols(len(cols), cols)
        stay = np.setdiff1d(np.arange(m), gone)
        self.routes = [self.routes[k] for k in stay]
        self.cost = [self.cost[k] for k in stay]
        self.edges_of = [self.edges_of[k] for k in stay]
        self.route_cols = renumbered([self.route_cols[k] for k in stay], cols)
        self.used = self.used[stay]
        self.art_cols = renumbered(self.art_cols, cols)
        self.keys = dict(zip(self.routes, self.route_cols, strict=True))
        self.with_edge = {}
        for col, edges in zip(self.route_cols, self.edges_of, strict=True):
            self._index_edges(col, edges)
        self.n_cols -= len(cols)
        return len(cols)

    def add_cut(self, tri: tuple[int, int, int], memory: Collection[int] | None = None
                ) -> None:
        """The limited-memory subset-row cut on a task triplet: sum_r cut_hits(r) x_r <= 1
        (every integer solution visits the triplet once, so no route twice); ``memory`` None:
        every task (floor(visits of tri by r / 2))."""
        mem = frozenset(range(1, self.n + 1)) if memory is None else frozenset(memory)
        cols, vals = [], []
        for col, key in zip(self.route_cols, self.routes, strict=True):
            hits = cut_hits(key, tri, mem)
            if hits:
                cols.append(col)
                vals.append(float(hits))
        self.h.addRow(-self.inf, 1.0, len(cols), np.array(cols, dtype=np.int32),
                      np.array(vals))
        self.cuts.append(tri)
        self.cut_memory.append(mem)
        self.cut_rows.append(self.n_rows)
        self.n_rows += 1

    def drop_inactive_cuts(self) -> int:
        """Delete the cuts whose rows are slack in the last LP (basic slack, zero dual): the
        LP's optimum and basis stay, and the pricing carries fewer cuts. Returns how many."""
        import highspy

        if not self.cuts:
            return 0
        status = self.h.getBasis().row_status
        duals = np.asarray(self.h.getSolution().row_dual)
        basic = highspy.HighsBasisStatus.kBasic
        return self.drop_cuts([not (status[row] == basic and abs(duals[row]) < 1e-9)
                               for row in self.cut_rows])

    def drop_cuts(self, keep: Sequence[bool]) -> int:
        """Delete the cuts not in ``keep`` (a flag per cut). The LP stays a relaxation: its
        value can only fall. Returns how many went."""
        rows = np.array(sorted(r for r, k in zip(self.cut_rows, keep, strict=True) if not k),
                        dtype=np.int32)
        if not len(rows):
            return 0
        self.h.deleteRows(len(rows), rows)
        self.cuts = [c for c, k in zip(self.cuts, keep, strict=True) if k]
        self.cut_memory = [c for c, k in zip(self.cut_memory, keep, strict=True) if k]
        self.cut_rows = renumbered((r for r, k in zip(self.cut_rows, keep, strict=True) if k),
                                   rows)
        self.edge_row = dict(zip(self.edge_row, renumbered(self.edge_row.values(), rows),
                                 strict=True))
        self.n_rows -= len(rows)
        return len(rows)

    def separate(self, x: np.ndarray, most: int, threshold: float = 0.05
                 ) -> list[tuple[tuple[int, int, int], frozenset[int]]]:
        """The most violated subset-row cuts on triplets of tasks, by enumeration over the
        fractional columns' counts, each with the least memory that keeps its violation
        (:func:`cut_memory` of the columns in the LP's support)."""
        xr = self.route_x(x)
        support = np.flatnonzero(xr > 1e-6)
        if not len(support) or np.all(xr[support] > 1 - 1e-6):
            return []
        counts = np.zeros((self.n + 1, len(support)), dtype=np.int16)
        for k, r in enumerate(support):
            for j in self.routes[r]:
                counts[j, k] += 1
        w = xr[support]
        tasks = np.flatnonzero(counts[1:].sum(axis=1)) + 1
        have = set(self.cuts)
        found: list[tuple[float, tuple[int, int, int]]] = []
        triplets = np.array(list(itertools.combinations(tasks.tolist(), 3)), dtype=np.int64)
        for first in range(0, len(triplets), 20_000):
            tri = triplets[first: first + 20_000]
            lhs = ((counts[tri[:, 0]] + counts[tri[:, 1]] + counts[tri[:, 2]]) // 2) @ w
            for hit in np.flatnonzero(lhs > 1 + threshold):
                t3 = (int(tri[hit, 0]), int(tri[hit, 1]), int(tri[hit, 2]))
                if t3 not in have:
                    found.append((float(lhs[hit]), t3))
        found.sort(reverse=True)
        used = [self.routes[r] for r in support]
        return [(t, cut_memory(used, t)) for _, t in found[:most]]

    def cut_duals(self, duals: np.ndarray) -> np.ndarray:
        return duals[np.array(self.cut_rows, dtype=np.int64)] if self.cut_rows else np.zeros(0)

    def scale_artificials(self, factor: float) -> None:
        self.big *= factor
        idx = np.array(self.art_cols, dtype=np.int32)
        self.h.changeColsCost(len(idx), idx, np.full(len(idx), self.big))

    def _row_for(self, e: Edge) -> int:
        if e not in self.edge_row:
            cols = self.with_edge.get(e, [])
            idx = np.array([c for c, _ in cols], dtype=np.int32)
            val = np.array([float(k) for _, k in cols])
            self.h.addRow(-self.inf, self.inf, len(idx), idx, val)
            self.edge_row[e] = self.n_rows
            self.n_rows += 1
            self._artificial(self.edge_row[e])
        return self.edge_row[e]

    def set_node(self, node: NodeRows) -> None:
        """Switch the master to a node: its fleet and edge bounds, and columns that use a
        forbidden edge fixed to zero."""
        lo, hi = node.fleet
        self.h.changeRowBounds(self.fleet_row, float(lo), float(hi))
        for e in node.edges:
            self._row_for(e)
        for e, row in self.edge_row.items():
            lo_e, hi_e = node.edges.get(e, (-self.inf, self.inf))
            self.h.changeRowBounds(row, float(lo_e), float(hi_e))
        m = len(self.routes)
        if m:
            ub = np.full(self.n_cols, self.inf)
            for e in node.forbidden():
                for c, _ in self.with_edge.get(e, []):
                    ub[c] = 0.0
            idx = np.array(self.route_cols, dtype=np.int32)
            ub = ub[idx]
            self.h.changeColsBounds(m, idx, np.zeros(m), ub)
        self.switched = True

    def probe(self, parent: NodeRows, children: Sequence[NodeRows | None],
              time_limit: float) -> list[float]:
        """Strong branching's look ahead: the value of the LP over the columns present (no
        pricing: an estimate at or above each child's LP value, inf if infeasible or not
        solved in time) for each child of ``parent``; the parent's bounds and basis are
        restored afterwards."""
        for child in children:
            for e in () if child is None else child.edges:
                self._row_for(e)
        basis = self.h.getBasis()
        values = []
        end = Deadline.within(time_limit)
        for child in children:
            if child is None or end.passed():
                values.append(self.inf)
                continue
            self.set_node(child)
            self.h.setBasis(basis)  # each child from the parent's basis
            ok = self.solve(end.left())
            values.append(float(self.h.getInfo().objective_function_value) if ok else self.inf)
        self.set_node(parent)
        self.h.setBasis(basis)
        return values

    def solve(self, time_limit: float | None) -> bool:
        """Solve the LP; True if HiGHS says optimal."""
        import highspy

        # HiGHS compares its limit with the run time summed over every run of this object
        self.h.setOptionValue("time_limit", float("inf") if time_limit is None
                              else self.h.getRunTime() + max(time_limit, 0.01))
        self.h.setOptionValue("simplex_strategy", 1 if self.switched else 4)
        self.switched = False
        self.h.run()
        return bool(self.h.getModelStatus() == highspy.HighsModelStatus.kOptimal)

    def status(self) -> str:
        return str(self.h.modelStatusToString(self.h.getModelStatus()))

    def values(self) -> tuple[float, np.ndarray, np.ndarray]:
        """(objective, primal values of the columns, row duals)."""
        sol = self.h.getSolution()
        return (float(self.h.getInfo().objective_function_value),
                np.asarray(sol.col_value), np.asarray(sol.row_dual))

    def edge_duals(self, duals: np.ndarray) -> np.ndarray:
        """The duals of the edge rows as an (n+1) x (n+1) upper-triangular matrix."""
        e = np.zeros((self.n + 1, self.n + 1))
        for (a, b), row in self.edge_row.items():
            e[a, b] = duals[row]
        return e

    def best_partition(self, fleet: int, time_limit: float,
                       cutoff: float) -> list[tuple[int, ...]] | None:
        """The cheapest partition of the tasks by the columns generated so far (a MIP over the
        pool, a heuristic for an incumbent), or None."""
        import highspy

        from mrta.milp.solver import quiet

        m = len(self.routes)
        with quiet(not self.log):
            h = highspy.Highs()
        h.setOptionValue("output_flag", self.log)
        h.setOptionValue("time_limit", max(0.05, time_limit))
        h.setOptionValue("objective_bound", float(cutoff))
        h.addVars(m, np.zeros(m), np.ones(m))
        idx = np.arange(m, dtype=np.int32)
        h.changeColsCost(m, idx, np.array(self.cost))
        h.changeColsIntegrality(m, idx, np.array([highspy.HighsVarType.kInteger] * m))
        members: list[list[int]] = [[] for _ in range(self.n)]
        for k, r in enumerate(self.routes):
            if len(set(r)) == len(r):
                for j in r:
                    members[j - 1].append(k)
            else:
                h.changeColBounds(k, 0.0, 0.0)
        for j in range(self.n):
            h.addRow(1.0, 1.0, len(members[j]), np.array(members[j], dtype=np.int32),
                     np.ones(len(members[j])))
        h.addRow(0.0, float(fleet), m, idx, np.ones(m))
        h.run()
        if h.getInfo().primal_solution_status != 2:  # no feasible point
            return None
        x = np.asarray(h.getSolution().col_value)
        return [self.routes[k] for k in np.flatnonzero(x > 0.5)]

    def flows(self, x: np.ndarray) -> dict[Edge, float]:
        out: dict[Edge, float] = {}
        x = self._full(x)
        for k, edges in enumerate(self.edges_of):
            v = float(x[self.route_cols[k]])
            if v > 1e-9:
                for e, c in edges.items():
                    out[e] = out.get(e, 0.0) + v * c
        return out
