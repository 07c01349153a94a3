"""Compiled kernels on plain arrays: breadth-first search over a grid and the descent that reads
a shortest path back from its distances.

They work on the free-cell mask and the grid's shape directly, so a search needs no neighbour
table and no sparse adjacency (a 5000 x 5000 open grid has 200 million moves: as a scipy CSR
matrix 2.4 GB, as an 8-slot table 800 MB). Distances are stored per free cell (``index``, the
cell -> free-cell number map), ``-1`` where a cell is not reached.

Profile that made these compiled: ``mrta info`` on orz900d (96,603 free cells) with 100 tasks
took 5.5 s and 3.3 GB with scipy's search (a dense float64 distance row and an int64
predecessor row per point over all 978,096 cells); compiled, the 101 searches run in under a
second on the free cells, and a path is read back from the distances instead of a predecessor
array. Without numba the kernels run as plain Python, slowly.
"""

from __future__ import annotations

import contextlib
import os
import tempfile
from pathlib import Path
from typing import Any

import numpy as np


def _cache_dir() -> str | None:
    """Where numba keeps the compiled kernels: the user's cache folder, not the package's
    ``__pycache__`` (a folder numba writes into site-packages outlives ``pip uninstall`` and,
    left empty of modules, shadows a later editable install of the same package); the temporary
    folder where that cannot be written; None (numba's own choice) where neither can."""
    bases = [os.environ.get("XDG_CACHE_HOME") or ""]
    with contextlib.suppress(RuntimeError):  # no home directory
        bases.append(str(Path.home() / ".cache"))
    bases.append(tempfile.gettempdir())
    for base in filter(None, bases):
        folder = Path(base) / "mrta" / "numba"
        try:
            folder.mkdir(parents=True, exist_ok=True)
        except OSError:
            continue
        if os.access(folder, os.W_OK):
            return str(folder)
    return None


if "NUMBA_CACHE_DIR" not in os.environ:  # read when numba is first imported
    _folder = _cache_dir()
    if _folder is not None:
        os.environ["NUMBA_CACHE_DIR"] = _folder

try:
    from numba import njit
except ImportError:  # pragma: no cover - numba is a dependency; plain Python still works
    def njit(*args: Any, **kwargs: Any) -> Any:  # type: ignore[no-redef]
        if args and callable(args[0]):
            return args[0]
        return lambda f: f


@njit(cache=True)
def _move_ok(free: np.ndarray, width: int, r: int, c: int, dr: int, dc: int,
             corner_cutting: bool) -> bool:
    """Whether the diagonal step (dr, dc) from (r, c) passes its two orthogonal cells legally
    (an orthogonal step always does; the target's own freedom is checked by the caller)."""
    if dr == 0 or dc == 0 or corner_cutting:
        return True
    return bool(free[r * width + c + dc]) and bool(free[(r + dr) * width + c])


@njit(cache=True)
def bfs(free: np.ndarray, width: int, height: int, steps: np.ndarray, corner_cutting: bool,
        sources: np.ndarray, no_entry: np.ndarray, no_exit: np.ndarray, index: np.ndarray,
        out: np.ndarray) -> None:
    """Moves from each of ``sources`` to every free cell, written into ``out[k]`` (per free
    cell, ``-1`` filled by the caller). Cells in ``no_entry`` are never entered; cells in
    ``no_exit`` may be entered (a path may end there) but are not left, except the source.

    The search runs on a copy of the grid padded with a blocked border, one byte a cell (bit 0
    free, bit 1 may be entered, bit 2 may not be left), so a step is one addition and no bounds
    check; the depth is counted by queue level."""
    pw = width + 2
    code = np.zeros((height + 2) * pw, dtype=np.uint8)
    for r in range(height):
        for c in range(width):
            cell = r * width + c
            if free[cell]:
                code[(r + 1) * pw + c + 1] = (1 | (0 if no_entry[cell] else 2)
                                              | (4 if no_exit[cell] else 0))
    n = steps.shape[0]
    offset = steps[:, 0] * pw + steps[:, 1]
    check = np.zeros(n, dtype=np.bool_)  # diagonals whose two orthogonal cells must be free
    for k in range(n):
        check[k] = steps[k, 0] != 0 and steps[k, 1] != 0 and not corner_cutting
    seen = np.zeros(code.shape[0], dtype=np.uint8)
    queue = np.empty(out.shape[1], dtype=np.int32)
    for s in range(sources.shape[0]):
        src = sources[s]
        start = (src // width + 1) * pw + src % width + 1
        row = out[s]
        seen[:] = 0
        seen[start] = 1
        row[index[src]] = 0
        queue[0] = start
        head, tail, level_end, depth = 0, 1, 1, 0
        while head < tail:
            if head == level_end:
                depth += 1
                level_end = tail
            here = queue[head]
            head += 1
            if code[here] & 4 and here != start:
                continue
            for k in range(n):
                nxt = here + offset[k]
                if seen[nxt] or not code[nxt] & 2:
                    continue
                if check[k] and not (code[here + steps[k, 1]] & 1
                                     and code[here + steps[k, 0] * pw] & 1):
                    continue
                seen[nxt] = 1
                queue[tail] = nxt
                tail += 1
                r = nxt // pw - 1
                row[index[r * width + nxt - (r + 1) * pw - 1]] = depth + 1


@njit(cache=True)
def descend(free: np.ndarray, width: int, height: int, steps: np.ndarray, corner_cutting: bool,
            source: int, target: int, no_exit: np.ndarray, index: np.ndarray,
            dist: np.ndarray) -> np.ndarray:
    """A shortest path from ``source`` to ``target`` (both included) read back from the
    source's distances ``dist`` (:func:`bfs`): from the target, repeatedly the first
    predecessor in ``steps`` order one move nearer the source that the search expanded (so
    not a ``no_exit`` cell, except the source). ``target`` must be reached."""
    n = dist[index[target]]
    path = np.empty(n + 1, dtype=np.int64)
    path[n] = target
    cell = target
    for d in range(n - 1, -1, -1):
        r, c = cell // width, cell % width
        for k in range(steps.shape[0]):
            # a predecessor p with p -> cell one move; moves are symmetric, so cell -> p is one
            pr, pc = r + steps[k, 0], c + steps[k, 1]
            if pr < 0 or pr >= height or pc < 0 or pc >= width:
                continue
            prev = pr * width + pc
            if not free[prev] or dist[index[prev]] != d:
                continue
            if no_exit[prev] and prev != source:
                continue
            if not _move_ok(free, width, r, c, steps[k, 0], steps[k, 1], corner_cutting):
                continue
            cell = prev
            break
        path[d] = cell
    return path


@njit(cache=True)
def space_time_step(leaving: np.ndarray, nb: np.ndarray, move_add: np.ndarray, step: np.ndarray,
                    dc: float, allow_wait: bool, no_wait: np.ndarray, wait_code: int,
                    new: np.ndarray, arg: np.ndarray) -> None:
    """One step of the space-time planner (:func:`mrta.paths.planner._plan`): for each stage k
    and cell c, the cheapest way into c at the next step, from ``leaving[k, nb[c, d]]`` by a move
    (``dc`` plus ``move_add[c, d]``, the penalty of meeting someone on it) or, where
    ``allow_wait`` and not ``no_wait[c]``, by waiting in c; plus ``step[c]`` (the penalty of
    being in c then, and the tie-breaking epsilon). Written into ``new`` and ``arg`` (the move's
    slot d, or ``wait_code``); the first slot wins ties, a wait only when strictly cheaper, as
    numpy's argmin and ``<`` did here before.

    Profile that made it compiled: collision-free planning of 15 routes on
    warehouse-10-20-10-2-1 (200 tasks) spent 8.99 s in the planner's steps, 7.7 s of it in
    numpy's gather, argmin and take_along_axis over (stages, cells, directions)."""
    stages, cells = leaving.shape
    dirs = nb.shape[1]
    for k in range(stages):
        for c in range(cells):
            best = np.inf
            slot = 0
            for d in range(dirs):
                a = nb[c, d]
                if a < 0:
                    continue
                v = leaving[k, a] + dc + move_add[c, d]
                if v < best:
                    best = v
                    slot = d
            value = best + step[c]
            if allow_wait and not no_wait[c]:
                w = leaving[k, c] + step[c]
                if w < value:
                    value = w
                    slot = wait_code
            new[k, c] = value
            arg[k, c] = slot


@njit(cache=True)
def constrained_tour(nb: np.ndarray, depot: int, targets: np.ndarray, s: int, dc: float,
                     allow_wait: bool, horizon: int, live_k: np.ndarray, live_c: np.ndarray,
                     ahead: np.ndarray, forbid_ptr: np.ndarray, forbid_cells: np.ndarray,
                     pin_at: np.ndarray, last_pin: int, move_ptr: np.ndarray,
                     move_cells: np.ndarray, move_slots: np.ndarray, back: np.ndarray
                     ) -> tuple[float, int, int]:
    """The low level of exact's conflict-based search (:class:`mrta.exact.cbs.LowLevel`):
    the cheapest path from the depot through ``targets`` (corridor cells, in order) and back
    onto the depot, under the node's constraints, over (time, stage, cell).

    Only the (stage, cell) pairs ``live_k``, ``live_c`` are searched (those a path within
    the slack can be in); ``ahead[k, c]`` is the least distance cost still to come from
    there, so the search stops once no state can beat the best return. Constraints, per
    step u (arrays of ``horizon + 2``): the cells ``forbid_cells[forbid_ptr[u]:forbid_ptr[u
    + 1]]`` are barred, ``pin_at[u]`` (or -1) is the only cell allowed, and the moves into
    ``move_cells`` by slot ``move_slots`` (from ``move_ptr``) are barred at the move's start
    u. ``back[t, k, c]`` gets each state's predecessor code (the move's slot, then wait,
    serve, depot-wait, instant), read by :func:`mrta.paths.planner.trace_back`. Returns
    (cost, end step, the cell before the depot), end step -1 where no path exists.

    Profile that made it compiled: a 40-task warehouse partition with a 19-task route spent
    58.4 of 60 s in 132 low-level plans in numpy (0.44 s each, 300 steps over 20 stages);
    the compiled step over every (stage, cell) took them to 0.15 s each."""
    m = targets.shape[0]
    stages = m + 1
    n_cells, dirs = nb.shape
    wait_code, serve_code = dirs, dirs + 1
    depot_wait_code, instant_code = dirs + 2, dirs + 3
    cost = np.full((stages, n_cells), np.inf)
    new = np.full((stages, n_cells), np.inf)
    cost[0, depot] = 0.0
    back[0, :, :] = -1
    ring = np.full((s + 1, stages), np.inf)  # services ending at step u: ring[u % (s + 1)]
    barred = np.zeros((n_cells, dirs), dtype=np.bool_)
    best_end, end_t, end_cell = np.inf, -1, -1
    n_live = live_k.shape[0]
    for t in range(horizon):
        if s > 0:  # a service of the stage's task starting now ends at t + s
            for k in range(m):
                j = targets[k]
                c = cost[k, j]
                if c == np.inf or t + s > horizon:
                    continue
                ok = True
                for u in range(t + 1, t + s + 1):
                    if pin_at[u] >= 0 and pin_at[u] != j:
                        ok = False
                    for q in range(forbid_ptr[u], forbid_ptr[u + 1]):
                        if forbid_cells[q] == j:
                            ok = False
                    if not ok:
                        break
                slot = (t + s) % (s + 1)
                if ok and c < ring[slot, k + 1]:
                    ring[slot, k + 1] = c
        for q in range(move_ptr[t], move_ptr[t + 1]):
            barred[move_cells[q], move_slots[q]] = True
        if t + 1 > last_pin:  # back onto the depot from a neighbour: the route ends
            low, at = np.inf, -1
            for q in range(dirs):
                a = nb[depot, q]
                if a >= 0 and not barred[depot, q] and cost[m, a] < low:
                    low, at = cost[m, a], a
            if at >= 0 and low + dc < best_end - 1e-9:
                best_end, end_t, end_cell = low + dc, t + 1, at
        floor = np.inf  # the cheapest any state can still end at
        for i in range(n_live):
            v = cost[live_k[i], live_c[i]] + ahead[live_k[i], live_c[i]]
            if v < floor:
                floor = v
        for slot in range(s + 1):
            for k in range(1, stages):
                v = ring[slot, k] + ahead[k, targets[k - 1]]
                if v < floor:
                    floor = v
        if floor == np.inf or (floor >= best_end - 1e-9 and t + 1 > last_pin):
            break
        arg = back[t + 1]
        new[:, :] = np.inf
        arg[:, :] = -1
        for i in range(n_live):
            k, c = live_k[i], live_c[i]
            best, slot = np.inf, 0
            for d in range(dirs):
                a = nb[c, d]
                if a >= 0 and not barred[c, d]:
                    v = cost[k, a] + dc
                    if v < best:
                        best, slot = v, d
            if allow_wait and cost[k, c] < best:
                best, slot = cost[k, c], wait_code
            new[k, c] = best
            arg[k, c] = slot
        for q in range(move_ptr[t], move_ptr[t + 1]):
            barred[move_cells[q], move_slots[q]] = False
        for k in range(stages):  # the depot is never entered mid-route, but may be waited at
            new[k, depot] = np.inf
            arg[k, depot] = -1
        if allow_wait and cost[0, depot] < np.inf:
            new[0, depot] = cost[0, depot]
            arg[0, depot] = depot_wait_code
        if s > 0:
            slot = (t + 1) % (s + 1)
            for k in range(1, stages):
                j = targets[k - 1]
                if ring[slot, k] < new[k, j]:
                    new[k, j] = ring[slot, k]
                    arg[k, j] = serve_code
                ring[slot, k] = np.inf
        else:  # arriving at the next task serves it at once
            for k in range(m):
                j = targets[k]
                if new[k, j] < new[k + 1, j]:
                    new[k + 1, j] = new[k, j]
                    arg[k + 1, j] = instant_code
        for q in range(forbid_ptr[t + 1], forbid_ptr[t + 2]):
            new[:, forbid_cells[q]] = np.inf
        p = pin_at[t + 1]
        if p >= 0:
            for k in range(stages):
                keep = new[k, p]
                new[k, :] = np.inf
                new[k, p] = keep
        cost, new = new, cost
    return best_end, end_t, end_cell
