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
- ``C[k, p, v, t]``: robots k < p are both in cell v at time t (continuous in [0, 1]).
- ``S[k, p, e, t]``: robots k < p cross edge e in opposite directions between t and t+1.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field

import numpy as np
from scipy import sparse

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
    robot_upper_bound: (in ``milp.solve``) no more robot copies than an incumbent's cost allows
    (:func:`robots_upper_bound`).
    cutoff: (in ``milp.solve``) the objective is at most an incumbent's cost.
    routing_bound: (in ``milp.solve``) the objective is at least the routing relaxation's
    optimum (:mod:`mrta.routing_bound`; up to its task limit), whose tours also give an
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


def build(instance: Instance, robots: int | None = None, horizon: int | None = None,
          options: Options | None = None, cutoff: float | None = None,
          floor: float | None = None,
          assignment: list[frozenset[int]] | None = None) -> TimeExpandedModel:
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
    """
    t0 = time.perf_counter()
    inst = instance
    opts = options or Options()
    k_count = inst.robots if robots is None else robots
    if assignment is not None:
        k_count = len(assignment)
        opts = Options(prune=opts.prune, symmetry=False, robot_lower_bound=False,
                       robot_upper_bound=False, cutoff=False, routing_bound=False)
    horizon = inst.battery if horizon is None else min(horizon, inst.battery)
    if k_count < 1:
        raise ValueError("the model needs at least one robot")
    grid, depot, s = inst.grid, inst.depot, inst.service_time
    n_cells = grid.size
    d0 = inst.paths.dist[0].astype(np.int64)  # moves from the depot, never through it
    reach = d0 >= 0
    reach[depot] = False

    # nodes: (cell, t) for t = 1..horizon-1, non-depot cells
    times = np.arange(horizon + 1)
    exists = np.zeros((horizon + 1, n_cells), dtype=bool)
    for t in range(1, horizon):
        if opts.prune:
            exists[t] = reach & (d0 <= t) & (t + d0 <= horizon)
        else:
            exists[t] = grid.free & (np.arange(n_cells) != depot)
    node_of = np.full((horizon + 1, n_cells), -1, dtype=np.int64)
    node_t, node_c = np.nonzero(exists)
    node_of[node_t, node_c] = np.arange(len(node_t))
    del times

    # arcs, built time step by time step
    tails, heads, ats, kinds = [], [], [], []
    nb = grid.neighbors
    depot_nbrs = nb[depot][nb[depot] >= 0]
    for t in range(horizon):
        if t == 0 or inst.allow_wait:  # (2) departure from platform 0; later ones wait there
            ok = depot_nbrs[exists[t + 1, depot_nbrs]] if t + 1 < horizon else depot_nbrs[:0]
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
            ok = exists[t + 1, v]
            u, v = u[ok], v[ok]
        else:
            u, v = u[:0], v[:0]
        tails += [u, ret_u]
        heads += [v, np.full(len(ret_u), depot)]
        ats += [np.full(len(u), t), np.full(len(ret_u), t)]
        kinds += [np.full(len(u), MOVE), np.full(len(ret_u), RETURN)]
        if inst.allow_wait and t + 1 < horizon:
            w = cells[exists[t + 1, cells]]
            tails.append(w)
            heads.append(w)
            ats.append(np.full(len(w), t))
            kinds.append(np.full(len(w), WAIT))
    arc_tail = np.concatenate(tails).astype(np.int64)
    arc_head = np.concatenate(heads).astype(np.int64)
    arc_time = np.concatenate(ats).astype(np.int64)
    arc_kind = np.concatenate(kinds).astype(np.int64)
    n_arcs = len(arc_tail)

    # service variables: task j served from t to t+s; (7) the robot then leaves at t+s+1
    y_task_l, y_time_l = [], []
    for i, j in enumerate(inst.tasks):
        ts = np.arange(1, horizon)
        ok = exists[ts, j] & (ts + s <= horizon - 1)
        ok &= exists[np.minimum(ts + s, horizon), j]
        y_task_l.append(np.full(int(ok.sum()), i))
        y_time_l.append(ts[ok])
    y_task = np.concatenate(y_task_l).astype(np.int64)
    y_time = np.concatenate(y_time_l).astype(np.int64)
    n_y = len(y_task)
    y_cell = np.asarray(inst.tasks, dtype=np.int64)[y_task]

    n_nodes = len(node_t)
    head_node = np.where(arc_kind == RETURN, -1, node_of[arc_time + 1, arc_head])
    tail_node = np.where(arc_kind == DEPART, -1, node_of[arc_time, arc_tail])
    y_start = node_of[y_time, y_cell]
    y_end = node_of[y_time + s, y_cell]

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
    flow = sparse.csr_matrix((vals, (rows, cols)), shape=(n_nodes, n_arcs + n_y))

    # one robot's occupancy (the paper's y_jkt in (10)-(11) means "is at j at t"):
    # arriving by an arc, or staying in a service begun 1..s steps before
    occ_rows = [head_node[has_head]]
    occ_cols = [np.flatnonzero(has_head)]
    for q in range(1, s + 1):
        occ_rows.append(node_of[y_time + q, y_cell])
        occ_cols.append(n_arcs + np.arange(n_y))
    occ_r = np.concatenate(occ_rows)
    occ = sparse.csr_matrix((np.ones(len(occ_r)), (occ_r, np.concatenate(occ_cols))),
                            shape=(n_nodes, n_arcs + n_y))

    K = k_count
    pairs = [(k, p) for k in range(K) for p in range(k + 1, K)]
    n_bin = K * (n_arcs + n_y + 1)
    per_robot = n_arcs + n_y

    def robot_block(mat: sparse.csr_matrix, k: int) -> sparse.coo_matrix:
        """``mat`` (over one robot's [arcs, y]) placed at robot k's columns."""
        m = mat.tocoo()
        cols = np.where(m.col < n_arcs, k * n_arcs + m.col, K * n_arcs + k * n_y + (m.col - n_arcs))
        return sparse.coo_matrix((m.data, (m.row, cols)), shape=(m.shape[0], n_bin))

    eq_blocks: list[sparse.spmatrix] = []
    eq_rhs: list[np.ndarray] = []
    ub_blocks: list[sparse.spmatrix] = []
    ub_rhs: list[np.ndarray] = []
    used_col = K * per_robot + np.arange(K)

    for k in range(K):
        eq_blocks.append(robot_block(flow, k))  # (7)-(8)
        eq_rhs.append(np.zeros(n_nodes))
    # (2) a used robot leaves once; (3) and returns once; (4)-(5) hold by construction:
    # no arc enters platform 0 or leaves platform n+1
    depart = np.flatnonzero(arc_kind == DEPART)
    ret = np.flatnonzero(arc_kind == RETURN)
    rows_l, cols_l, vals_l = [], [], []
    for k in range(K):
        for r, arcs in ((2 * k, depart), (2 * k + 1, ret)):
            rows_l += [np.full(len(arcs) + 1, r)]
            cols_l += [np.append(k * n_arcs + arcs, used_col[k])]
            vals_l += [np.append(np.ones(len(arcs)), -1.0)]
    eq_blocks.append(sparse.coo_matrix((np.concatenate(vals_l), (np.concatenate(rows_l),
                                        np.concatenate(cols_l))), shape=(2 * K, n_bin)))
    eq_rhs.append(np.zeros(2 * K))
    # (6) every task served exactly once
    cols = np.concatenate([K * n_arcs + k * n_y + np.arange(n_y) for k in range(K)])
    rows = np.tile(y_task, K)
    eq_blocks.append(sparse.coo_matrix((np.ones(len(cols)), (rows, cols)),
                                       shape=(inst.n_tasks, n_bin)))
    eq_rhs.append(np.ones(inst.n_tasks))
    if s == 0:  # (9) a service needs the robot there: y <= arrivals at (j, t)
        arrive = sparse.csr_matrix((np.ones(has_head.sum()), (head_node[has_head],
                                    np.flatnonzero(has_head))), shape=(n_nodes, n_arcs + n_y))
        pick = sparse.csr_matrix((np.ones(n_y), (np.arange(n_y), y_start)), shape=(n_y, n_nodes))
        ylink = sparse.hstack([-(pick @ arrive)[:, :n_arcs], sparse.eye(n_y)]).tocsr()
        for k in range(K):
            ub_blocks.append(robot_block(ylink, k))
            ub_rhs.append(np.zeros(n_y))

    # (10)-(11) vertex collisions on occupancy: C >= occ_k + occ_p - 1
    n_c = len(pairs) * n_nodes if inst.vertex_conflicts and inst.penalty > 0 else 0
    n_pairs_vertex = len(pairs) if n_c else 0
    # swap collisions: S >= x_k(u->v) + x_p(v->u) - 1 for opposite moves at the same t
    move = np.flatnonzero(arc_kind == MOVE)
    key = {(int(arc_time[a]), int(arc_tail[a]), int(arc_head[a])): int(a) for a in move}
    opposite = [(a, key[(t, v, u)]) for (t, u, v), a in key.items()
                if u < v and (t, v, u) in key] if inst.swap_conflicts and inst.penalty > 0 else []
    n_edges = len(opposite)
    n_s = len(pairs) * n_edges
    n_pairs_swap = len(pairs) if n_s else 0
    n_cols = n_bin + n_c + n_s

    def pad(m: sparse.spmatrix) -> sparse.csr_matrix:
        m = m.tocoo()
        return sparse.csr_matrix((m.data, (m.row, m.col)), shape=(m.shape[0], n_cols))

    eq = sparse.vstack([pad(b) for b in eq_blocks]).tocsr()
    b_eq = np.concatenate(eq_rhs)

    if n_c:
        occ_coo = occ.tocoo()
        blocks = []
        for q, (k, p) in enumerate(pairs):
            for r in (k, p):
                cols = np.where(occ_coo.col < n_arcs, r * n_arcs + occ_coo.col,
                                K * n_arcs + r * n_y + (occ_coo.col - n_arcs))
                blocks.append(sparse.coo_matrix((occ_coo.data, (q * n_nodes + occ_coo.row, cols)),
                                                shape=(n_c, n_cols)))
            blocks.append(sparse.coo_matrix(
                (-np.ones(n_nodes), (q * n_nodes + np.arange(n_nodes),
                                     n_bin + q * n_nodes + np.arange(n_nodes))),
                shape=(n_c, n_cols)))
        ub_blocks.append(sum(blocks[1:], blocks[0]))
        ub_rhs.append(np.ones(n_c))
    if n_s:
        fa = np.array([a for a, _ in opposite])
        ba = np.array([b for _, b in opposite])
        e = np.arange(n_edges)
        r_l, c_l, v_l = [], [], []
        for q, (k, p) in enumerate(pairs):
            scol = n_bin + n_c + q * n_edges + e
            for half, (x1, x2) in enumerate(((fa, ba), (ba, fa))):
                row = (2 * q + half) * n_edges + e
                r_l += [row, row, row]
                c_l += [k * n_arcs + x1, p * n_arcs + x2, scol]
                v_l += [np.ones(n_edges), np.ones(n_edges), -np.ones(n_edges)]
        ub_blocks.append(sparse.coo_matrix((np.concatenate(v_l), (np.concatenate(r_l),
                                            np.concatenate(c_l))), shape=(2 * len(pairs) * n_edges,
                                                                           n_cols)))
        ub_rhs.append(np.ones(2 * len(pairs) * n_edges))

    lower = np.zeros(n_cols)
    upper = np.ones(n_cols)
    if opts.symmetry and K > 1:
        # robot k+1 used only if robot k is
        ub_blocks.append(sparse.coo_matrix(
            (np.concatenate([np.ones(K - 1), -np.ones(K - 1)]),
             (np.tile(np.arange(K - 1), 2), np.concatenate([used_col[1:], used_col[:-1]]))),
            shape=(K - 1, n_cols)))
        ub_rhs.append(np.zeros(K - 1))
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
            ub_blocks.append(sparse.coo_matrix((-np.ones(K), (np.zeros(K, dtype=np.int64),
                                                              used_col)), shape=(1, n_cols)))
            ub_rhs.append(np.array([-float(lb)]))

    # (1) fixed cost per robot used, distance cost per move, penalty (18) per collision
    c = np.zeros(n_cols)
    moving = np.where(arc_kind == WAIT, 0.0, inst.distance_cost)
    for k in range(K):
        c[k * n_arcs : (k + 1) * n_arcs] = moving
    c[used_col] = inst.fixed_cost
    c[n_bin:] = inst.penalty
    nz = np.flatnonzero(c)
    for sign, rhs in ((1.0, cutoff), (-1.0, floor)):
        if rhs is not None:
            ub_blocks.append(sparse.coo_matrix(
                (sign * c[nz], (np.zeros(len(nz), dtype=np.int64), nz)), shape=(1, n_cols)))
            ub_rhs.append(np.array([sign * rhs]))

    ub = (sparse.vstack([pad(b) for b in ub_blocks]).tocsr() if ub_blocks
          else sparse.csr_matrix((0, n_cols)))
    b_ub = np.concatenate(ub_rhs) if ub_rhs else np.zeros(0)
    integer = np.zeros(n_cols, dtype=bool)
    integer[:n_bin] = True
    model = TimeExpandedModel(
        instance=inst, robots=K, horizon=horizon, options=opts, node_cell=node_c,
        node_time=node_t, arc_tail=arc_tail, arc_head=arc_head, arc_time=arc_time,
        arc_kind=arc_kind, y_task=y_task, y_time=y_time, c=c, a_eq=eq, b_eq=b_eq, a_ub=ub,
        b_ub=b_ub, upper=upper, lower=lower, integer=integer, n_pairs_vertex=n_pairs_vertex,
        n_pairs_swap=n_pairs_swap,
        swap_arcs=np.array(opposite, dtype=np.int64).reshape(-1, 2))
    model.build_seconds = time.perf_counter() - t0
    model.stats = {"variables": n_cols, "binaries": n_bin, "constraints": eq.shape[0] + ub.shape[0],
                   "nonzeros": model.nonzeros, "nodes_per_robot": n_nodes,
                   "arcs_per_robot": n_arcs, "robots": K}
    return model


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
