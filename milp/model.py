"""The paper's integer programme (1)-(15) over a time-expanded grid, built with index arithmetic
into ``scipy.sparse`` (no solver, no cvxpy here). See docs/model.md for the map from each
paper equation to the constraint family below, and where the code departs from the text.

Variables, in this order in the column vector:

- ``x[k, a]``: robot k uses arc a of the time-expanded grid (binary). An arc goes from cell u at
  time t to cell v at time t+1: a *move* (v a neighbour of u), a *wait* (v = u, where waits are
  allowed), a *departure* from the depot (platform 0) or a *return* onto it (platform n+1).
  The arcs are the same for every robot.
- ``y[k, j, t]``: robot k starts serving task j at time t and stays until t+s (binary).
- ``used[k]``: robot k leaves the depot (binary).
- the collision indicators of each rule the instance counts, in the order of
  :data:`mrta.collisions.RULES`, one block per rule and robot pair (continuous in [0, 1]); the
  rule builds its rows (:meth:`mrta.collisions.Rule.milp_rows`):
  ``C[k, p, v, t]`` (vertex): robots k < p are both in cell v at time t;
  ``S[k, p, e, t]`` (swap): robots k < p cross edge e in opposite directions between t and t+1.

The rule variants: the moves are the grid's (``motion.corner_cutting``); under
``tasks.pass_through = false`` (the paper's (9) with (6)) every arrival at a task cell is that
task's service (an equality row per service start), no arc enters a task cell too late to
serve there, and no robot waits in one.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np
from scipy import sparse

from mrta.clock import NEVER, Deadline, OutOfTime, now
from mrta.collisions import MilpRows, MilpSpace, Rule
from mrta.grid import UNREACHABLE
from mrta.instance import Instance

MOVE, WAIT, DEPART, RETURN = 0, 1, 2, 3


@dataclass(frozen=True)
class Options:
    """Switches that make the model smaller or tighter without losing an optimum.

    prune: a cell-time exists only if it can be reached from the depot by t and the depot
    reached again by the battery; a task's service window is limited the same way.
    symmetry: robot k is used only if robot k-1 is, and task i (0-based) is served by a robot
    numbered at most i (relabel the robots by the first task they serve).
    robot_lower_bound: at least ``Instance.robots_lower_bound()`` robots are used.
    robot_upper_bound: (in ``mrta.milp.solve``) no more robot copies than an incumbent's cost allows
    (:func:`robots_upper_bound`).
    cutoff: (in ``mrta.milp.solve``) the objective is at most an incumbent's cost.
    routing_bound: (in ``mrta.milp.solve``) the objective is at least the routing relaxation's
    optimum (:mod:`mrta.paths.routing_bound`; up to its task limit), whose tours also give an
    incumbent.
    """

    prune: bool = True
    symmetry: bool = True
    robot_lower_bound: bool = True
    robot_upper_bound: bool = True
    cutoff: bool = True
    routing_bound: bool = True


@dataclass
class TimeExpandedModel:
    """min c @ z  s.t.  A_eq z = b_eq,  A_ub z <= b_ub,  0 <= z <= 1,  z[integer] integral."""

    instance: Instance
    robots: int
    horizon: int
    options: Options
    # the time-expanded structure shared by every robot
    node_cell: np.ndarray  # node -> cell
    node_time: np.ndarray  # node -> t
    arc_tail: np.ndarray  # arc -> tail cell
    arc_head: np.ndarray  # arc -> head cell
    arc_time: np.ndarray  # arc -> t (the arc goes from t to t+1)
    arc_kind: np.ndarray
    y_task: np.ndarray  # service variable -> task index (0-based into instance.tasks)
    y_time: np.ndarray
    c: np.ndarray
    a_eq: sparse.csr_matrix
    b_eq: np.ndarray
    a_ub: sparse.csr_matrix
    b_ub: np.ndarray
    upper: np.ndarray  # 0 where a variable is fixed to 0 by symmetry, else 1
    lower: np.ndarray  # 1 where fixed to 1, else 0
    integer: np.ndarray  # bool per column
    n_pairs_vertex: int
    n_pairs_swap: int
    swap_arcs: np.ndarray  # (edges, 2): the two opposite move arcs of each swap variable
    # each counted rule's indicators: (first column, indicators per robot pair), pairs (k, p)
    # k < p in lexicographic order; and what each indicator of a pair stands for
    collision_columns: dict[str, tuple[int, int]] = field(default_factory=dict)
    collision_variables: dict[str, np.ndarray] = field(default_factory=dict)
    build_seconds: float = 0.0
    stats: dict[str, int] = field(default_factory=dict)

    # column offsets
    @property
    def n_arcs(self) -> int:
        return len(self.arc_tail)

    @property
    def n_y(self) -> int:
        return len(self.y_task)

    def x_index(self, k: int, a: np.ndarray | int) -> np.ndarray | int:
        return k * self.n_arcs + a

    def y_index(self, k: int, y: np.ndarray | int) -> np.ndarray | int:
        return self.robots * self.n_arcs + k * self.n_y + y

    def used_index(self, k: int) -> int:
        return self.robots * (self.n_arcs + self.n_y) + k

    @property
    def n_binary(self) -> int:
        return self.robots * (self.n_arcs + self.n_y + 1)

    @property
    def n_columns(self) -> int:
        return len(self.c)

    @property
    def nonzeros(self) -> int:
        return int(self.a_eq.nnz + self.a_ub.nnz)


@dataclass(frozen=True)
class ModelSize:
    """What :func:`build` would make, counted without building it (:func:`estimate`)."""

    robots: int
    horizon: int
    nodes_per_robot: int
    arcs_per_robot: int
    services_per_robot: int
    columns: int
    binaries: int
    rows: int
    nonzeros: int
    dense_cells: int  # (horizon + 1) x cells: the build's per-time tables

    def memory_bytes(self, backend: str) -> float:
        """Peak bytes of building the model, passing it to HiGHS through ``backend`` and
        HiGHS' presolve (measured: ``benchmarks/milp_scaling.py --memory``)."""
        return MEMORY_PER_NONZERO[backend] * self.nonzeros \
            + MEMORY_PER_COLUMN[backend] * (self.columns + self.rows) + 9.0 * self.dense_cells

    def prepare_seconds(self, backend: str) -> float:
        """Seconds to build the model and pass it to HiGHS (cvxpy's compile, highspy's copy)."""
        return (SECONDS_PER_NONZERO["build"] + SECONDS_PER_NONZERO[backend]) * self.nonzeros

    def overrun_seconds(self, backend: str) -> float:
        """Seconds HiGHS runs past its time limit on this model, growing with its size: its
        presolve does not watch the clock everywhere, and cvxpy sets HiGHS up after handing
        it the limit. (Its root cut rounds add up to ~2 s more, whatever the size.)"""
        return SECONDS_PER_NONZERO["overrun " + backend] * self.nonzeros

    def describe(self, backend: str) -> str:
        gib = self.memory_bytes(backend) / 2**30
        copies = "copy" if self.robots == 1 else "copies"
        return (f"{self.columns:,} columns, {self.nonzeros:,} nonzeros ({self.robots} robot "
                f"{copies} over {self.horizon} steps), about {gib:.1f} GB to build and pass to "
                f"HiGHS through {backend}")


# Measured on this project's models (benchmarks/milp_scaling.py --memory, 0.5 to 19 million
# nonzeros, 2 shared cores), rounded up: peak resident bytes above the interpreter's per
# nonzero and per column or row, and seconds per nonzero.
MEMORY_PER_NONZERO = {"cvxpy": 340.0, "highspy": 200.0}
MEMORY_PER_COLUMN = {"cvxpy": 120.0, "highspy": 80.0}
SECONDS_PER_NONZERO = {"build": 1.0e-7, "cvxpy": 1.0e-6, "highspy": 3.0e-7,
                       "overrun cvxpy": 8.0e-7, "overrun highspy": 4.0e-7}


def _windows(inst: Instance, horizon: int, prune: bool) -> tuple[np.ndarray, np.ndarray]:
    """(first, last): cell v has a node (v, t) for t = first[v]..last[v] (none where
    first > last). Nodes exist for t = 1..horizon-1 at free cells other than the depot; with
    ``prune``, only where the depot is d(v) <= t moves away and t + d(v) <= horizon."""
    grid, depot = inst.grid, inst.depot
    first = np.ones(grid.size, dtype=np.int64)
    last = np.full(grid.size, horizon - 1, dtype=np.int64)
    ok = grid.free.copy()
    if prune:
        # moves from the depot, never through it; task cells passable even under
        # pass_through = false, where a robot may reach a cell past a task after serving it
        d0 = inst.open_paths.row(0)
        ok &= d0 < UNREACHABLE
        first = np.maximum(first, d0)
        last = np.minimum(last, horizon - d0)
    ok[depot] = False
    first[~ok], last[~ok] = 1, 0
    return first, last


def _overlap(a0: np.ndarray, a1: np.ndarray, b0: np.ndarray, b1: np.ndarray) -> np.ndarray:
    return np.maximum(0, np.minimum(a1, b1) - np.maximum(a0, b0) + 1)


def _entry_windows(inst: Instance, last: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(enter_last, no_wait): an arc may enter node (v, t) only for t <= enter_last[v], and
    no robot waits in a cell where no_wait[v]. Under ``pass_through = false`` an arrival at a
    task cell is its service, so it must come at least s steps before the cell's last node,
    and a task cell is never waited in; otherwise nothing is restricted."""
    enter_last = last.copy()
    no_wait = np.zeros(len(last), dtype=bool)
    if not inst.pass_through:
        tasks = np.asarray(inst.tasks, dtype=np.int64)
        enter_last[tasks] -= inst.service_time
        no_wait[tasks] = True
    return enter_last, no_wait


def _effective(inst: Instance, robots: int | None, horizon: int | None, options: Options | None,
               assignment: list[frozenset[int]] | None) -> tuple[int, int, Options]:
    opts = options or Options()
    k_count = inst.robots if robots is None else robots
    if assignment is not None:
        k_count = len(assignment)
        opts = Options(prune=opts.prune, symmetry=False, robot_lower_bound=False,
                       robot_upper_bound=False, cutoff=False, routing_bound=False)
    horizon = inst.battery if horizon is None else min(horizon, inst.battery)
    if k_count < 1:
        raise ValueError("the model needs at least one robot")
    return k_count, horizon, opts


ESTIMATE_CHUNK = 1 << 20  # cells per block of the arc count in estimate()


def estimate(instance: Instance, robots: int | None = None, horizon: int | None = None,
             options: Options | None = None, cutoff: bool = False, floor: bool = False,
             assignment: list[frozenset[int]] | None = None) -> ModelSize:
    """The size of ``build(instance, ...)`` (same arguments; ``cutoff`` and ``floor`` say
    whether those rows are added), counted from each cell's time window in O(cells): no
    array as long as the horizon is made, so a battery of 10**9 is measured, not built."""
    inst = instance
    K, H, opts = _effective(inst, robots, horizon, options, assignment)
    s, depot, grid = inst.service_time, inst.depot, inst.grid
    first, last = _windows(inst, H, opts.prune)
    enter_last, no_wait = _entry_windows(inst, last)
    n_t = np.maximum(0, last - first + 1)
    n_in = np.maximum(0, enter_last - first + 1)  # nodes an arc may enter
    nodes = int(n_t.sum())
    wait = inst.allow_wait
    dn = grid.neighbors_of(np.array([depot]))[0]
    dn = dn[dn >= 0]
    # departures at every step with waits (waiting on the depot first), else at t = 0 only
    depart = int(n_in[dn].sum()) if wait else int(((first[dn] <= 1)
                                                    & (enter_last[dn] >= 1)).sum())
    # the arcs, counted over the cells in chunks: one (cells x slots) block at a time, so the
    # count of a 25-million-cell grid needs no array of its 200 million moves
    rules = _priced_rules(inst)
    count_edges = any(r.holds == "edges" for r in rules)
    ret = moves = n_edges = 0
    for lo in range(0, grid.size, ESTIMATE_CHUNK):
        cells = np.arange(lo, min(grid.size, lo + ESTIMATE_CHUNK))
        nbc = grid.neighbors_of(cells)
        u = np.repeat(cells, nbc.shape[1])
        v = nbc.ravel()
        live = (v >= 0) & (n_t[u] > 0)
        u, v = u[live], v[live]
        into = v == depot
        ret += int(n_t[u[into]].sum())
        u, v = u[~into], v[~into]
        moves += int(_overlap(first[u], last[u], first[v] - 1, enter_last[v] - 1).sum())
        if count_edges:  # (edge, step) pairs that moves can cross both ways
            a, b = u[u < v], v[u < v]
            n_edges += int(np.maximum(0, np.minimum(enter_last[a], enter_last[b])
                                      - np.maximum(first[a], first[b])).sum())
    waits = int(np.maximum(0, n_t - 1)[~no_wait].sum()) if wait else 0
    arcs = depart + ret + moves + waits
    tasks = np.asarray(inst.tasks, dtype=np.int64)
    n_y = int(np.maximum(0, last[tasks] - s - first[tasks] + 1).sum())
    heads, tails = depart + moves + waits, moves + waits + ret
    flow_nz = heads + tails + (2 * n_y if s > 0 else 0)
    rows = K * nodes + 2 * K + inst.n_tasks
    nnz = K * flow_nz + K * (depart + 1) + K * (ret + 1) + K * n_y
    if s == 0 or not inst.pass_through:  # (9): each service against the arrivals at its node
        indeg = 0
        for j in tasks.tolist():
            lo, hi = int(first[j]), int(last[j]) - s
            if hi < lo:
                continue
            row = grid.neighbors_of(np.array([j]))[0]
            nbr = row[row >= 0]
            nbr = nbr[nbr != depot]
            indeg += int(_overlap(np.full(len(nbr), lo), np.full(len(nbr), hi), first[nbr] + 1,
                                  last[nbr] + 1).sum())
            if wait and inst.pass_through:
                indeg += hi - lo
            if depot in row:
                indeg += (hi - lo + 1) if wait else int(lo <= 1 <= hi)
        rows += K * n_y
        nnz += K * (indeg + n_y)
    pairs = K * (K - 1) // 2
    n_collide = 0  # collision indicators of every rule counted
    for r in rules:  # one robot's occupancy: the arcs into a node, and the service stays
        indicators, rule_rows, rule_nnz = r.milp_size(nodes, heads + s * n_y, n_edges)
        n_collide += pairs * indicators
        rows += pairs * rule_rows
        nnz += pairs * rule_nnz
    if opts.symmetry and K > 1:
        rows += K - 1
        nnz += 2 * (K - 1)
    if opts.robot_lower_bound and not opts.symmetry:
        rows += 1
        nnz += K
    priced = (K * (arcs - waits) if inst.distance_cost > 0 else 0) \
        + (K if inst.fixed_cost > 0 else 0) + n_collide
    for present in (cutoff, floor):
        if present:
            rows += 1
            nnz += priced
    n_bin = K * (arcs + n_y + 1)
    return ModelSize(robots=K, horizon=H, nodes_per_robot=nodes, arcs_per_robot=arcs,
                     services_per_robot=n_y, columns=n_bin + n_collide, binaries=n_bin,
                     rows=rows, nonzeros=nnz, dense_cells=(H + 1) * inst.grid.size)


def build(instance: Instance, robots: int | None = None, horizon: int | None = None,
          options: Options | None = None, cutoff: float | None = None,
          floor: float | None = None, assignment: list[frozenset[int]] | None = None,
          deadline: Deadline = NEVER,
          progress: Callable[[float], None] | None = None) -> TimeExpandedModel:
    """Build the time-expanded MILP of ``instance``.

    Parameters
    ----------
    robots
        the number of robot copies in the model (default: the instance's count). A smaller
        number is valid when an incumbent shows no optimum uses more (see ``robots_upper_bound``).
    horizon
        the last time step (default and maximum: the battery).
    cutoff
        if given, the row ``c @ z <= cutoff`` (an incumbent's cost) is added.
    floor
        if given, the row ``c @ z >= floor`` (a proven lower bound) is added.
    assignment
        if given, robot k serves exactly the tasks (0-based indices) of ``assignment[k]`` and
        every robot is used: the sub-problem of a fixed task allocation (paths, orders and
        collisions still free). Symmetry breaking is then off.
    deadline
        past it the build stops with :class:`OutOfTime`.
    progress
        called with the share of the matrix built so far (0..1), for a progress bar.

    :func:`estimate` gives the size of the result without building it; check it first.
    """
    t0 = now()
    inst = instance
    K, horizon, opts = _effective(inst, robots, horizon, options, assignment)
    size = estimate(inst, robots=K, horizon=horizon, options=opts,
                    cutoff=cutoff is not None, floor=floor is not None)
    done = [0]

    def tick(nonzeros: int) -> None:
        """Count built nonzeros; stop at the deadline."""
        done[0] += nonzeros
        if progress is not None:
            progress(min(1.0, done[0] / max(1, size.nonzeros)))
        if deadline.passed():
            raise OutOfTime

    grid, depot, s = inst.grid, inst.depot, inst.service_time
    n_cells = grid.size
    first, last = _windows(inst, horizon, opts.prune)
    enter_last, no_wait = _entry_windows(inst, last)

    # nodes: (cell, t) for t = 1..horizon-1, non-depot cells, within each cell's window
    times = np.arange(horizon + 1)[:, None]
    exists = (times >= first[None, :]) & (times <= last[None, :])
    del times
    node_of = np.full((horizon + 1, n_cells), -1, dtype=np.int64)
    node_t, node_c = np.nonzero(exists)
    node_of[node_t, node_c] = np.arange(len(node_t))
    tick(0)

    # arcs, built time step by time step
    tails, heads, ats, kinds = [], [], [], []
    nb = grid.neighbors
    depot_nbrs = nb[depot][nb[depot] >= 0]
    for t in range(horizon):
        if t % 64 == 0:
            tick(0)
        if t == 0 or inst.allow_wait:  # (2) departure from platform 0; later ones wait there
            ok = depot_nbrs[exists[t + 1, depot_nbrs] & (t + 1 <= enter_last[depot_nbrs])] \
                if t + 1 < horizon else depot_nbrs[:0]
            tails.append(np.full(len(ok), depot))
            heads.append(ok)
            ats.append(np.full(len(ok), t))
            kinds.append(np.full(len(ok), DEPART))
        cells = np.flatnonzero(exists[t])
        if cells.size == 0:
            continue
        # (12) moves only to adjacent free cells
        u = np.repeat(cells, nb.shape[1])
        v = nb[cells].ravel()
        ok = v >= 0
        u, v = u[ok], v[ok]
        into = v == depot
        ret_u = u[into]  # (3) return onto platform n+1
        keep = ~into
        u, v = u[keep], v[keep]
        if t + 1 < horizon:
            ok = exists[t + 1, v] & (t + 1 <= enter_last[v])
            u, v = u[ok], v[ok]
        else:
            u, v = u[:0], v[:0]
        tails += [u, ret_u]
        heads += [v, np.full(len(ret_u), depot)]
        ats += [np.full(len(u), t), np.full(len(ret_u), t)]
        kinds += [np.full(len(u), MOVE), np.full(len(ret_u), RETURN)]
        if inst.allow_wait and t + 1 < horizon:
            w = cells[exists[t + 1, cells] & ~no_wait[cells]]
            tails.append(w)
            heads.append(w)
            ats.append(np.full(len(w), t))
            kinds.append(np.full(len(w), WAIT))
    arc_tail = np.concatenate(tails).astype(np.int64)
    arc_head = np.concatenate(heads).astype(np.int64)
    arc_time = np.concatenate(ats).astype(np.int64)
    arc_kind = np.concatenate(kinds).astype(np.int64)
    del tails, heads, ats, kinds
    n_arcs = len(arc_tail)

    # service variables: task j served from t to t+s; (7) the robot then leaves at t+s+1
    y_task_l, y_time_l = [], []
    for i, j in enumerate(inst.tasks):
        ts = np.arange(int(first[j]), int(last[j]) - s + 1)
        y_task_l.append(np.full(len(ts), i))
        y_time_l.append(ts)
    y_task = np.concatenate(y_task_l).astype(np.int64)
    y_time = np.concatenate(y_time_l).astype(np.int64)
    n_y = len(y_task)
    y_cell = np.asarray(inst.tasks, dtype=np.int64)[y_task]

    n_nodes = len(node_t)
    head_node = np.where(arc_kind == RETURN, -1, node_of[arc_time + 1, arc_head])
    tail_node = np.where(arc_kind == DEPART, -1, node_of[arc_time, arc_tail])
    y_start = node_of[y_time, y_cell]
    y_end = node_of[y_time + s, y_cell]
    del exists

    # one robot's conservation matrix (7)-(8): rows = nodes, columns = [arcs, y]
    has_head, has_tail = head_node >= 0, tail_node >= 0
    rows = np.concatenate([head_node[has_head], tail_node[has_tail], y_end, y_start])
    cols = np.concatenate([np.flatnonzero(has_head), np.flatnonzero(has_tail),
                           n_arcs + np.arange(n_y), n_arcs + np.arange(n_y)])
    vals = np.concatenate([np.ones(has_head.sum()), -np.ones(has_tail.sum()), np.ones(n_y),
                           -np.ones(n_y)])
    if s == 0:  # in and out of the service cancel: keep them apart
        keep = np.ones(len(rows), dtype=bool)
        keep[-2 * n_y :] = False
        rows, cols, vals = rows[keep], cols[keep], vals[keep]
    flow = sparse.coo_matrix((vals, (rows, cols)), shape=(n_nodes, n_arcs + n_y))

    # one robot's occupancy (the paper's y_jkt in (10)-(11) means "is at j at t"):
    # arriving by an arc, or staying in a service begun 1..s steps before
    occ_rows = [head_node[has_head]]
    occ_cols = [np.flatnonzero(has_head)]
    for q in range(1, s + 1):
        occ_rows.append(node_of[y_time + q, y_cell])
        occ_cols.append(n_arcs + np.arange(n_y))
    occ_r = np.concatenate(occ_rows)
    occ_c = np.concatenate(occ_cols)
    del occ_rows, occ_cols, node_of
    tick(0)

    pairs = [(k, p) for k in range(K) for p in range(k + 1, K)]
    n_bin = K * (n_arcs + n_y + 1)
    per_robot = n_arcs + n_y
    used_col = K * per_robot + np.arange(K)

    def column(k: int, local: np.ndarray) -> np.ndarray:
        """Robot k's column of one robot's [arcs, y] column ``local``."""
        return np.where(local < n_arcs, k * n_arcs + local, K * n_arcs + k * n_y + (local - n_arcs))

    # the collision rows: each counted rule's (mrta.collisions; (10)-(11) for vertex) over one
    # robot's occupancy (arriving by an arc, or staying in a service begun 1..s steps before)
    # and its moves, the same for every pair; a rule with no indicator adds nothing
    space = MilpSpace(n_cells, n_nodes, occ_r, occ_c, arc_tail, arc_head, arc_time,
                      np.flatnonzero(arc_kind == MOVE))
    collide: list[tuple[Rule, MilpRows, int]] = []  # (rule, its rows, its first column)
    first_col = n_bin
    for r in _priced_rules(inst) if pairs else ():
        made = r.milp_rows(space)
        if made.per_pair:
            collide.append((r, made, first_col))
            first_col += len(pairs) * made.per_pair
    n_cols = first_col
    columns = {r.name: (col0, made.per_pair) for r, made, col0 in collide}
    variables = {r.name: made.variables for r, made, _ in collide}

    class Rows:
        """A family of constraint rows, gathered block by block as CSR (small index types),
        stacked once."""

        def __init__(self) -> None:
            self.blocks: list[sparse.csr_matrix] = []
            self.rhs: list[np.ndarray] = []

        def add(self, r: np.ndarray, c: np.ndarray, v: np.ndarray, rhs: np.ndarray) -> None:
            self.blocks.append(sparse.csr_matrix((v, (r, c)), shape=(len(rhs), n_cols)))
            self.rhs.append(np.asarray(rhs, dtype=np.float64))
            tick(len(v))

        def matrix(self) -> tuple[sparse.csr_matrix, np.ndarray]:
            if not self.rhs:
                return sparse.csr_matrix((0, n_cols)), np.zeros(0)
            m = sparse.vstack(self.blocks, format="csr")
            self.blocks = []
            return m, np.concatenate(self.rhs)

    eq, ub = Rows(), Rows()
    for k in range(K):  # (7)-(8)
        eq.add(flow.row, column(k, flow.col), flow.data, np.zeros(n_nodes))
    # (2) a used robot leaves once; (3) and returns once; (4)-(5) hold by construction:
    # no arc enters platform 0 or leaves platform n+1
    depart = np.flatnonzero(arc_kind == DEPART)
    ret = np.flatnonzero(arc_kind == RETURN)
    for k in range(K):
        eq.add(np.repeat([0, 1], [len(depart) + 1, len(ret) + 1]),
               np.concatenate([k * n_arcs + depart, [used_col[k]], k * n_arcs + ret,
                               [used_col[k]]]),
               np.concatenate([np.ones(len(depart)), [-1.0], np.ones(len(ret)), [-1.0]]),
               np.zeros(2))
    # (6) every task served exactly once
    eq.add(np.tile(y_task, K), np.concatenate([K * n_arcs + k * n_y + np.arange(n_y)
                                               for k in range(K)]),
           np.ones(K * n_y), np.ones(inst.n_tasks))
    if s == 0 or not inst.pass_through:
        # (9) a service needs the robot there: y <= arrivals at (j, t); under pass_through =
        # false every arrival at a task is its service (with (6): the cell's only visit),
        # y = arrivals, and (7)-(8) then let it leave only when the service ends
        arrive = sparse.csr_matrix((np.ones(has_head.sum()), (head_node[has_head],
                                    np.flatnonzero(has_head))), shape=(n_nodes, n_arcs))
        pick = sparse.csr_matrix((np.ones(n_y), (np.arange(n_y), y_start)), shape=(n_y, n_nodes))
        link = (pick @ arrive).tocoo()
        linked = ub if inst.pass_through else eq
        for k in range(K):
            linked.add(np.concatenate([link.row, np.arange(n_y)]),
                       np.concatenate([k * n_arcs + link.col,
                                       K * n_arcs + k * n_y + np.arange(n_y)]),
                       np.concatenate([-link.data, np.ones(n_y)]), np.zeros(n_y))

    for _, made, col0 in collide:  # x_k + x_p - z <= 1: z is 1 where both robots are there
        for q, (k, p) in enumerate(pairs):
            z0 = col0 + q * made.per_pair
            for b in made.blocks:
                ub.add(np.concatenate([b.rows_k, b.rows_p, b.rows_z]),
                       np.concatenate([column(k, b.cols_k), column(p, b.cols_p), z0 + b.z]),
                       np.concatenate([np.ones(len(b.rows_k)), np.ones(len(b.rows_p)),
                                       -np.ones(len(b.rows_z))]), np.ones(b.n_rows))

    lower = np.zeros(n_cols)
    upper = np.ones(n_cols)
    if inst.forbid:  # SPEC §2 forbid: every collision indicator is 0, so no collision is feasible
        upper[n_bin:] = 0.0
    if opts.symmetry and K > 1:
        # robot k+1 used only if robot k is
        ub.add(np.tile(np.arange(K - 1), 2), np.concatenate([used_col[1:], used_col[:-1]]),
               np.concatenate([np.ones(K - 1), -np.ones(K - 1)]), np.zeros(K - 1))
        # task i is served by a robot numbered at most i
        for k in range(1, K):
            late = np.flatnonzero(y_task < k)
            upper[K * n_arcs + k * n_y + late] = 0.0
    if assignment is not None:
        for k, tasks in enumerate(assignment):
            other = np.flatnonzero(~np.isin(y_task, sorted(tasks)))
            upper[K * n_arcs + k * n_y + other] = 0.0
        lower[used_col] = 1.0
    if opts.robot_lower_bound:
        lb = min(inst.robots_lower_bound(), K)
        if opts.symmetry:
            lower[used_col[:lb]] = 1.0
        else:
            ub.add(np.zeros(K), used_col, -np.ones(K), np.array([-float(lb)]))

    # (1) fixed cost per robot used, distance cost per move, penalty (18) per collision
    c = np.zeros(n_cols)
    moving = np.where(arc_kind == WAIT, 0.0, inst.distance_cost)
    for k in range(K):
        c[k * n_arcs : (k + 1) * n_arcs] = moving
    c[used_col] = inst.fixed_cost
    c[n_bin:] = 0.0 if inst.forbid else inst.penalty  # forbid: no penalty, no collision
    nz = np.flatnonzero(c)
    for sign, rhs in ((1.0, cutoff), (-1.0, floor)):
        if rhs is not None:
            ub.add(np.zeros(len(nz)), nz, sign * c[nz], np.array([sign * rhs]))

    a_eq, b_eq = eq.matrix()
    tick(0)
    a_ub, b_ub = ub.matrix()
    integer = np.zeros(n_cols, dtype=bool)
    integer[:n_bin] = True
    model = TimeExpandedModel(
        instance=inst, robots=K, horizon=horizon, options=opts, node_cell=node_c,
        node_time=node_t, arc_tail=arc_tail, arc_head=arc_head, arc_time=arc_time,
        arc_kind=arc_kind, y_task=y_task, y_time=y_time, c=c, a_eq=a_eq, b_eq=b_eq, a_ub=a_ub,
        b_ub=b_ub, upper=upper, lower=lower, integer=integer,
        # the two rules' blocks by name, for milp/solver.py's start vector
        n_pairs_vertex=len(pairs) if "vertex" in columns else 0,
        n_pairs_swap=len(pairs) if "swap" in columns else 0,
        swap_arcs=variables.get("swap", np.zeros((0, 2), dtype=np.int64)).reshape(-1, 2),
        collision_columns=columns, collision_variables=variables)
    model.build_seconds = now() - t0
    model.stats = {"variables": n_cols, "binaries": n_bin,
                   "constraints": a_eq.shape[0] + a_ub.shape[0], "nonzeros": model.nonzeros,
                   "nodes_per_robot": n_nodes, "arcs_per_robot": n_arcs, "robots": K}
    return model


def _priced_rules(inst: Instance) -> tuple[Rule, ...]:
    """The collision rules that get indicators and rows: those counted, if they cost
    anything (with no penalty a collision changes nothing, so the model leaves them out), and
    every one counted under ``collisions.mode = "forbid"``, where the indicators are fixed at 0
    and the rows ``x_k + x_p - z <= 1`` forbid the collision outright."""
    return inst.collision_rules if inst.penalty > 0 or inst.forbid else ()


def robots_upper_bound(instance: Instance, incumbent_cost: float) -> int:
    """The most robots an optimum can use, given a solution of cost ``incumbent_cost``.

    A solution with r robots pays r * fixed_cost and, since every task is entered by a move
    from another point and every robot makes a last move onto the depot, at least
    sum_j min_i d(i, j) + r * min_j d(j, 0) moves.
    """
    inst = instance
    d = inst.paths.matrix.astype(float)
    n = inst.n_tasks
    into = [min(d[i, j] for i in range(n + 1) if i != j) for j in range(1, n + 1)]
    per_robot = inst.fixed_cost + inst.distance_cost * float(min(d[1:, 0]))
    base = inst.distance_cost * sum(into)
    if per_robot <= 0:
        return inst.robots
    return max(1, min(inst.robots, math.floor((incumbent_cost - base) / per_robot + 1e-9)))
