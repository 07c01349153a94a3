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

Memory is in proportion to the free cells: distances are kept per free cell as int32 (a
point's row on orz900d, 96,603 free of 978,096 cells, is 0.4 MB), paths are read back from
them on demand (no predecessor arrays), and the breadth-first search runs on the free mask
itself (:mod:`mrta.compiled`), so no neighbour table or sparse adjacency is built for it.
"""

from __future__ import annotations

from collections.abc import Iterable
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from scipy.sparse import csgraph, csr_matrix

from mrta import compiled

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

    ``neighbors_of(cells)`` lists the cells one legal move away (padded with -1): orthogonal
    steps to free cells, and with ``connectivity == 8`` diagonal steps to free cells whose two
    orthogonal neighbours are free too (no corner cutting), or, with ``corner_cutting``,
    whatever those two cells are (the variant ``motion.corner_cutting = true``).
    ``neighbors`` is that table for every cell, built on first use (small grids: the MILP).
    """

    width: int
    height: int
    free: np.ndarray  # bool, shape (height * width,)
    connectivity: int
    corner_cutting: bool = False
    _cache: dict[str, Any] = field(default_factory=dict, init=False, repr=False, compare=False)

    @property
    def size(self) -> int:
        return self.width * self.height

    def rc(self, cell: int) -> tuple[int, int]:
        return divmod(int(cell), self.width)

    @property
    def steps(self) -> np.ndarray:
        """The moves as (row, column) offsets, in neighbour-slot order."""
        return np.array(ORTHOGONAL + (DIAGONAL if self.connectivity == 8 else ()),
                        dtype=np.int64)

    @property
    def free_cells(self) -> np.ndarray:
        """The free cells in increasing order (int32: cells are capped at 2**25)."""
        if "free_cells" not in self._cache:
            cells = np.flatnonzero(self.free).astype(np.int32)
            cells.flags.writeable = False
            self._cache["free_cells"] = cells
        out: np.ndarray = self._cache["free_cells"]
        return out

    @property
    def index(self) -> np.ndarray:
        """Each cell's position in :attr:`free_cells` (-1 for a blocked cell)."""
        if "index" not in self._cache:
            index = np.full(self.size, -1, dtype=np.int32)
            index[self.free_cells] = np.arange(len(self.free_cells), dtype=np.int32)
            index.flags.writeable = False
            self._cache["index"] = index
        out: np.ndarray = self._cache["index"]
        return out

    def neighbors_of(self, cells: np.ndarray) -> np.ndarray:
        """``(len(cells), slots)``: the cells one legal move from each of ``cells``, -1 padded
        (a blocked cell has none)."""
        cells = np.asarray(cells, dtype=np.int64)
        w, h, free = self.width, self.height, self.free
        r, c = np.divmod(cells, w)
        origin = free[cells]
        steps = self.steps
        out = np.full((len(cells), len(steps)), -1, dtype=np.int64)

        def free_at(rr: np.ndarray, cc: np.ndarray, ok: np.ndarray) -> np.ndarray:
            return free[np.where(ok, rr * w + cc, 0)] & ok

        for slot, (dr, dc) in enumerate(steps.tolist()):
            nr, nc = r + dr, c + dc
            ok = origin & (nr >= 0) & (nr < h) & (nc >= 0) & (nc < w)
            ok = free_at(nr, nc, ok)
            if dr and dc and not self.corner_cutting:  # both orthogonal cells passed free
                ok = free_at(r, nc, ok) & free_at(nr, c, ok)
            out[:, slot] = np.where(ok, nr * w + nc, -1)
        return out

    @property
    def neighbors(self) -> np.ndarray:
        """:meth:`neighbors_of` every cell, computed once (``size x slots`` int32)."""
        if "neighbors" not in self._cache:
            table = self.neighbors_of(np.arange(self.size)).astype(np.int32)
            table.flags.writeable = False
            self._cache["neighbors"] = table
        out: np.ndarray = self._cache["neighbors"]
        return out

    def is_move(self, a: int, b: int) -> bool:
        """Whether one step from free cell ``a`` to cell ``b`` is legal (a != b)."""
        return bool(self.legal_moves(np.array([a]), np.array([b]))[0])

    def legal_moves(self, a: np.ndarray, b: np.ndarray) -> np.ndarray:
        """Elementwise :meth:`is_move` for cells ``a`` and ``b`` (a move, so a != b)."""
        w, free = self.width, self.free
        (ra, ca), (rb, cb) = np.divmod(a, w), np.divmod(b, w)
        dr, dc = rb - ra, cb - ca
        ok = (np.abs(dr) <= 1) & (np.abs(dc) <= 1) & ((dr != 0) | (dc != 0))
        ok &= free[a] & free[b]
        diagonal = (dr != 0) & (dc != 0)
        if self.connectivity == 4:
            return ok & ~diagonal
        if not self.corner_cutting:  # both orthogonal cells passed must be free
            ok &= ~diagonal | (free[ra * w + cb] & free[rb * w + ca])
        return ok

    def adjacency(self, no_entry: int | None = None) -> csr_matrix:
        """Sparse 0/1 matrix of legal moves; moves into ``no_entry`` are left out."""
        src, slot = np.nonzero(self.neighbors >= 0)
        dst = self.neighbors[src, slot]
        if no_entry is not None:
            keep = dst != no_entry
            src, dst = src[keep], dst[keep]
        data = np.ones(len(src), dtype=np.float64)
        return csr_matrix((data, (src, dst)), shape=(self.size, self.size))


@dataclass(frozen=True, slots=True)
class ShortestPaths:
    """Shortest distances and paths from each point of interest to every cell.

    ``points[0]`` is the depot, ``points[1:]`` the tasks in instance order.
    ``dist[i, k]`` is the number of moves from point i to the free cell ``grid.free_cells[k]``,
    never passing through the depot, and -1 where there is no such path (int32, one row per
    point over the free cells only); :meth:`row` gives it over all cells with
    :data:`UNREACHABLE` (a distance larger than any battery) instead. ``matrix`` is the
    (n+1) x (n+1) distance matrix between the points (the paper's d_ij), with
    :data:`UNREACHABLE` where a leg does not exist: two tasks on either side of the depot,
    reachable from each other only through it, are never on one route. Paths made with
    ``no_pass`` (the task cells, under ``tasks.pass_through = false``) pass through none of
    those cells either (``no_exit``), so the distances then avoid them.
    """

    points: np.ndarray
    dist: np.ndarray
    grid: Grid
    no_exit: np.ndarray  # uint8 per cell: a path may end in such a cell but not pass it
    method: str
    matrix: np.ndarray = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        m = self.dist[:, self.grid.index[self.points]].astype(np.int64)
        m[m < 0] = UNREACHABLE
        m[:, 0] = m[0, :]  # into the depot: the reverse of the path out of it
        m.flags.writeable = False
        object.__setattr__(self, "matrix", m)

    def has_leg(self, i: int, j: int) -> bool:
        """Whether point j can be reached from point i without passing through the depot."""
        return bool(self.matrix[i, j] < UNREACHABLE)

    def row(self, i: int) -> np.ndarray:
        """Moves from point i to every cell (int64, :data:`UNREACHABLE` where none)."""
        out = np.full(self.grid.size, UNREACHABLE, dtype=np.int64)
        d = self.dist[i].astype(np.int64)
        out[self.grid.free_cells] = np.where(d >= 0, d, UNREACHABLE)
        return out

    def corridor(self, legs: Iterable[tuple[int, int]], slack: int) -> np.ndarray:
        """The free cells (sorted) within ``slack`` extra moves of a shortest path of some
        leg (i, j): moves from i plus moves from j at most ``matrix[i, j] + slack``."""
        keep = np.zeros(self.dist.shape[1], dtype=bool)
        for a, b in legs:
            da, db = self.dist[a], self.dist[b]
            keep |= (da >= 0) & (db >= 0) & (
                da.astype(np.int64) + db <= int(self.matrix[a, b]) + slack)
        return self.grid.free_cells[keep].astype(np.int64)

    def path(self, i: int, j: int) -> list[int]:
        """A shortest cell sequence from point i to point j (both ends included)."""
        if not self.has_leg(i, j):
            raise ValueError(f"point {j} cannot be reached from point {i}")
        if j == 0 and i != 0:
            return self.path(0, i)[::-1]
        g = self.grid
        cells = compiled.descend(g.free, g.width, g.height, g.steps, g.corner_cutting,
                                 int(self.points[i]), int(self.points[j]), self.no_exit,
                                 g.index, self.dist[i])
        return [int(c) for c in cells]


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
    no_exit = np.zeros(grid.size, dtype=np.uint8)
    if no_pass is not None:
        no_exit[np.asarray(no_pass, dtype=np.int64)] = 1
    no_exit.flags.writeable = False
    dist = (_floyd if method == "floyd" else _bfs)(grid, points, no_exit)
    dist.flags.writeable = False
    return ShortestPaths(points=points, dist=dist, grid=grid, no_exit=no_exit, method=method)


def _bfs(grid: Grid, points: np.ndarray, no_exit: np.ndarray) -> np.ndarray:
    no_entry = np.zeros(grid.size, dtype=np.uint8)
    no_entry[points[0]] = 1  # the depot: never entered mid-route
    dist = np.full((len(points), len(grid.free_cells)), -1, dtype=np.int32)
    compiled.bfs(grid.free, grid.width, grid.height, grid.steps, grid.corner_cutting, points,
                 no_entry, no_exit, grid.index, dist)
    return dist


def _floyd(grid: Grid, points: np.ndarray, no_exit: np.ndarray) -> np.ndarray:
    """Floyd-Warshall over the free cells. The moves out of ``no_exit`` cells are removed, and
    each point k gets a copy (node ``n_free + k``) with the point's own moves out, so a path
    may leave its first point even when that point is a ``no_exit`` cell; the copies' rows are
    the points' distances."""
    free_cells = grid.free_cells.astype(np.int64)
    n_free, n_points = len(free_cells), len(points)
    sub = grid.adjacency(no_entry=int(points[0]))[free_cells][:, free_cells].tocsr()
    coo = sub.tocoo()
    keep = no_exit[free_cells][coo.row] == 0
    rows, cols = [coo.row[keep]], [coo.col[keep]]
    for k, at in enumerate(grid.index[points].tolist()):
        out = sub.indices[sub.indptr[at] : sub.indptr[at + 1]]
        rows.append(np.full(len(out), n_free + k))
        cols.append(out)
    r, c = np.concatenate(rows), np.concatenate(cols)
    total = n_free + n_points
    aug = csr_matrix((np.ones(len(r)), (r, c)), shape=(total, total))
    d = csgraph.floyd_warshall(aug, directed=True, unweighted=True)[n_free:, :n_free]
    d[np.arange(n_points), grid.index[points]] = 0.0
    return np.where(np.isfinite(d), d, -1).astype(np.int32)
