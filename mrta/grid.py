"""The grid: free cells, legal moves and shortest paths between the points of interest.

Cells are numbered 0-based internally, ``cell = r * width + c``; the paper's serial number
(used in files and output) is ``cell + 1``.

Shortest paths are computed on a directed graph in which the depot has no incoming edges, so
no path passes through it mid-route; a path *to* the depot is the reverse of the path from it
(moves are symmetric). Under ``tasks.pass_through = false`` no path passes through a task cell
either (it may start or end in one).

Two back ends give the same distances (a test checks it): the paper's Floyd-Warshall over
all free cells, and breadth-first search from the points of interest only, which is what large
maps need. ``method="auto"`` picks Floyd on small grids.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from scipy.sparse import csgraph, csr_matrix

# Orthogonal steps first; the diagonal ones follow, each with the two orthogonal cells it passes.
ORTHOGONAL = ((-1, 0), (1, 0), (0, -1), (0, 1))
DIAGONAL = ((-1, -1), (-1, 1), (1, -1), (1, 1))
FLOYD_MAX_CELLS = 400
# "No leg": the distance of a cell or point that cannot be reached (without passing the depot).
# It is a distance larger than any battery (instances cap the battery and the service time at
# 2**31 - 1), so every consumer that adds legs and compares with the battery is right without a
# special case; and small enough that a sum of a million such legs stays inside int64 (2**62).
# Test for it with ``d >= UNREACHABLE``.
UNREACHABLE = 1 << 42


@dataclass(frozen=True, slots=True)
class Grid:
    """Free cells of a ``height x width`` grid and the legal moves between them.

    ``neighbors[cell]`` lists the cells one legal move away (padded with -1): orthogonal
    steps to free cells, and with ``connectivity == 8`` diagonal steps to free cells whose two
    orthogonal neighbours are free too (no corner cutting), or, with ``corner_cutting``,
    whatever those two cells are (the variant ``motion.corner_cutting = true``).
    """

    width: int
    height: int
    free: np.ndarray  # bool, shape (height * width,)
    connectivity: int
    corner_cutting: bool = False
    neighbors: np.ndarray = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        object.__setattr__(self, "neighbors", _neighbor_table(self))

    @property
    def size(self) -> int:
        return self.width * self.height

    def rc(self, cell: int) -> tuple[int, int]:
        return divmod(int(cell), self.width)

    def is_move(self, a: int, b: int) -> bool:
        """Whether one step from free cell ``a`` to cell ``b`` is legal (a != b)."""
        return bool(np.any(self.neighbors[a] == b))

    def adjacency(self, no_entry: int | None = None) -> csr_matrix:
        """Sparse 0/1 matrix of legal moves; moves into ``no_entry`` are left out."""
        src, slot = np.nonzero(self.neighbors >= 0)
        dst = self.neighbors[src, slot]
        if no_entry is not None:
            keep = dst != no_entry
            src, dst = src[keep], dst[keep]
        data = np.ones(len(src), dtype=np.float64)
        return csr_matrix((data, (src, dst)), shape=(self.size, self.size))


def _neighbor_table(grid: Grid) -> np.ndarray:
    h, w = grid.height, grid.width
    free = grid.free.reshape(h, w)
    steps = ORTHOGONAL + (DIAGONAL if grid.connectivity == 8 else ())
    table = np.full((h * w, len(steps)), -1, dtype=np.int64)
    rows, cols = np.mgrid[0:h, 0:w]
    padded = np.zeros((h + 2, w + 2), dtype=bool)
    padded[1:-1, 1:-1] = free

    def free_at(dr: int, dc: int) -> np.ndarray:
        return padded[1 + dr : 1 + dr + h, 1 + dc : 1 + dc + w]

    for slot, (dr, dc) in enumerate(steps):
        ok = free & free_at(dr, dc)
        if dr and dc and not grid.corner_cutting:  # both orthogonal cells passed must be free
            ok &= free_at(dr, 0) & free_at(0, dc)
        target = (rows + dr) * w + (cols + dc)
        table[:, slot] = np.where(ok, target, -1).ravel()
    return table


@dataclass(frozen=True, slots=True)
class ShortestPaths:
    """Shortest distances and paths from each point of interest to every cell.

    ``points[0]`` is the depot, ``points[1:]`` the tasks in instance order.
    ``dist[i, cell]`` is the number of moves from point i to ``cell``, never passing through
    the depot, and :data:`UNREACHABLE` (a distance larger than any battery) where there is no
    such path; ``pred`` holds the predecessors for path recovery. ``matrix`` is the
    (n+1) x (n+1) distance matrix between the points (the paper's d_ij), with
    :data:`UNREACHABLE` where a leg does not exist: two tasks on either side of the depot,
    reachable from each other only through it, are never on one route. Paths made with
    ``no_pass`` (the task cells, under ``tasks.pass_through = false``) pass through none of
    those cells either, so ``dist[i, cell]`` is then the distance avoiding them.
    """

    points: np.ndarray
    dist: np.ndarray
    pred: np.ndarray
    method: str
    matrix: np.ndarray = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        m = self.dist[:, self.points].copy()
        m[:, 0] = m[0, :]  # into the depot: the reverse of the path out of it
        m.flags.writeable = False
        object.__setattr__(self, "matrix", m)

    def has_leg(self, i: int, j: int) -> bool:
        """Whether point j can be reached from point i without passing through the depot."""
        return bool(self.matrix[i, j] < UNREACHABLE)

    def path(self, i: int, j: int) -> list[int]:
        """A shortest cell sequence from point i to point j (both ends included)."""
        if not self.has_leg(i, j):
            raise ValueError(f"point {j} cannot be reached from point {i}")
        if j == 0 and i != 0:
            return self.path(0, i)[::-1]
        target = int(self.points[j])
        cells = [target]
        row = self.pred[i]
        while cells[-1] != self.points[i]:
            cells.append(int(row[cells[-1]]))
        return cells[::-1]


def shortest_paths(grid: Grid, points: np.ndarray, method: str = "auto",
                   no_pass: np.ndarray | None = None) -> ShortestPaths:
    """Distances and routing from each point (``points[0]`` = the depot) to every cell.

    ``method`` is ``"floyd"`` (the paper's Floyd-Warshall over all free cells), ``"bfs"``
    (breadth-first search from the points only) or ``"auto"`` (Floyd up to
    ``FLOYD_MAX_CELLS`` free cells).

    ``no_pass`` lists cells a path may end in but not pass through (the task cells under
    ``tasks.pass_through = false``, the paper's (9)): a path from a point still leaves that
    point, but never enters one of these cells before its end.
    """
    points = np.asarray(points, dtype=np.int64)
    if method == "auto":
        method = "floyd" if int(grid.free.sum()) <= FLOYD_MAX_CELLS else "bfs"
    if method not in ("floyd", "bfs"):
        raise ValueError(f"unknown shortest-path method {method!r}: use auto, floyd or bfs")
    graph = grid.adjacency(no_entry=int(points[0]))
    if no_pass is not None and len(no_pass):
        return _avoiding(grid, graph, points, method, np.asarray(no_pass, dtype=np.int64))
    if method == "floyd":
        free_cells = np.flatnonzero(grid.free)
        sub = graph[free_cells][:, free_cells]
        d, p = csgraph.floyd_warshall(sub, directed=True, unweighted=True,
                                      return_predecessors=True)
        dist = np.full((len(points), grid.size), np.inf)
        pred = np.full((len(points), grid.size), -9999, dtype=np.int64)
        index = np.full(grid.size, -1, dtype=np.int64)
        index[free_cells] = np.arange(len(free_cells))
        rows = index[points]
        dist[:, free_cells] = d[rows]
        pr = p[rows]
        pred[:, free_cells] = np.where(pr >= 0, free_cells[np.maximum(pr, 0)], -9999)
    else:
        # Unit weights: the C implementation's unweighted search is a breadth-first search.
        dist, pred = csgraph.shortest_path(graph, method="D", directed=True, unweighted=True,
                                           indices=points, return_predecessors=True)
        pred = pred.astype(np.int64)
    return _finish(points, dist, pred, method)


def _finish(points: np.ndarray, dist: np.ndarray, pred: np.ndarray,
            method: str) -> ShortestPaths:
    dist_int = np.where(np.isfinite(dist), dist, UNREACHABLE).astype(np.int64)
    dist_int.flags.writeable = False
    pred.flags.writeable = False
    return ShortestPaths(points=points, dist=dist_int, pred=pred, method=method)


def _avoiding(grid: Grid, graph: csr_matrix, points: np.ndarray, method: str,
              no_pass: np.ndarray) -> ShortestPaths:
    """Shortest paths that never pass through a ``no_pass`` cell (they may end in one).

    One graph serves every point: the moves out of ``no_pass`` cells are removed, and each
    point k gets a copy (node ``size + k``) with the point's own moves out, so a path may leave
    its first point even when that point is a ``no_pass`` cell. Searching from the copies gives
    every point's paths at once, with either back end.
    """
    size, n_points = grid.size, len(points)
    stop = np.zeros(size, dtype=bool)
    stop[no_pass] = True
    coo = graph.tocoo()
    keep = ~stop[coo.row]
    rows, cols = [coo.row[keep]], [coo.col[keep]]
    for k, p in enumerate(points.tolist()):
        out = graph.indices[graph.indptr[p] : graph.indptr[p + 1]]
        rows.append(np.full(len(out), size + k))
        cols.append(out)
    r, c = np.concatenate(rows), np.concatenate(cols)
    total = size + n_points
    aug = csr_matrix((np.ones(len(r)), (r, c)), shape=(total, total))
    copies = size + np.arange(n_points)
    if method == "floyd":
        nodes = np.concatenate([np.flatnonzero(grid.free), copies])
        d, p = csgraph.floyd_warshall(aug[nodes][:, nodes], directed=True, unweighted=True,
                                      return_predecessors=True)
        at = len(nodes) - n_points + np.arange(n_points)  # the copies' rows
        dist = np.full((n_points, total), np.inf)
        pred = np.full((n_points, total), -9999, dtype=np.int64)
        dist[:, nodes] = d[at]
        pred[:, nodes] = np.where(p[at] >= 0, nodes[np.maximum(p[at], 0)], -9999)
    else:
        dist, pred = csgraph.shortest_path(aug, method="D", directed=True, unweighted=True,
                                           indices=copies, return_predecessors=True)
        pred = pred.astype(np.int64)
    dist, pred = dist[:, :size].copy(), pred[:, :size].copy()
    pred = np.where(pred >= size, points[np.clip(pred - size, 0, n_points - 1)], pred)
    dist[np.arange(n_points), points] = 0.0
    pred[np.arange(n_points), points] = -9999
    return _finish(points, dist, pred, method)
