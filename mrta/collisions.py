"""Collision counting on a time grid of robot positions (SPEC §2, the paper's (16)-(17)).

``positions[k, t]`` is robot k's cell at time t; a robot that has returned (or never left)
is at the depot, which never counts. Everything is vectorised over robots and time.

The counts work on *events*: (t, cell) for each robot off the depot, and (t, a, b) for each
move between two non-depot cells. :func:`count_path_collisions` builds them straight from the
paths, in memory proportional to the paths' total length, so a hostile solution (one long
route among many short ones) never makes a dense robots x horizon array. Cells must be
non-negative; keys that would overflow int64 fall back to a sort over the columns.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

_INT64_SAFE = 1 << 62


def positions(paths: Sequence[Sequence[int]], depot: int, horizon: int | None = None) -> np.ndarray:
    """Stack paths into a (robots, horizon) array, each padded with the depot after its end."""
    length = max((len(p) for p in paths), default=1)
    horizon = max(length, horizon or 0)
    out = np.full((len(paths), horizon), depot, dtype=np.int64)
    for k, p in enumerate(paths):
        out[k, : len(p)] = p
    return out


def _groups(*columns: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(index of each distinct row's first occurrence in sorted order, its count) for rows of
    equal-length int64 columns, without combining them into one (overflowing) key."""
    order = np.lexsort(columns[::-1])  # the first column is the primary key
    cols = [c[order] for c in columns]
    change = np.zeros(len(order), dtype=bool)
    if len(order):
        change[0] = True
        for c in cols:
            change[1:] |= c[1:] != c[:-1]
    starts = np.flatnonzero(change)
    counts = np.diff(np.append(starts, len(order)))
    return order[starts], counts


def _vertex_from_events(t: np.ndarray, cell: np.ndarray
                        ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    if len(t) < 2:
        empty = np.zeros(0, dtype=np.int64)
        return empty, empty, empty
    size = int(cell.max()) + 1
    if (int(t.max()) + 1) * size < _INT64_SAFE:
        uniq, counts = np.unique(t * size + cell, return_counts=True)
        hit = counts >= 2
        c = counts[hit]
        return uniq[hit] // size, uniq[hit] % size, c * (c - 1) // 2
    first, counts = _groups(t, cell)
    hit = counts >= 2
    c = counts[hit]
    return t[first[hit]], cell[first[hit]], c * (c - 1) // 2


def _swap_from_events(t: np.ndarray, a: np.ndarray, b: np.ndarray
                      ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    empty = np.zeros(0, dtype=np.int64)
    if len(t) < 2:
        return empty, empty, empty, empty
    # A crossing of edge {lo, hi} at t is one move lo -> hi and one hi -> lo: group the moves
    # by (t, lo, hi) and count each direction.
    lo, hi = np.minimum(a, b), np.maximum(a, b)
    up = (a < b).astype(np.int64)
    size = int(hi.max()) + 1
    if (int(t.max()) + 1) * size * size < _INT64_SAFE:
        keys = (t * size + lo) * size + hi
        uniq, inverse = np.unique(keys, return_inverse=True)
        n_up = np.bincount(inverse, weights=up, minlength=len(uniq)).astype(np.int64)
        n_all = np.bincount(inverse, minlength=len(uniq))
        pairs = n_up * (n_all - n_up)
        hit = pairs > 0
        ut, rest = np.divmod(uniq[hit], size * size)
        ua, ub = np.divmod(rest, size)
        return ut, ua, ub, pairs[hit]
    order = np.lexsort((hi, lo, t))
    ts, los, his, ups = t[order], lo[order], hi[order], up[order]
    change = np.ones(len(order), dtype=bool)
    change[1:] = (ts[1:] != ts[:-1]) | (los[1:] != los[:-1]) | (his[1:] != his[:-1])
    starts = np.flatnonzero(change)
    n_all = np.diff(np.append(starts, len(order)))
    n_up = np.add.reduceat(ups, starts)
    pairs = n_up * (n_all - n_up)
    hit = pairs > 0
    s = starts[hit]
    return ts[s], los[s], his[s], pairs[hit]


def _dense_vertex_events(pos: np.ndarray, depot: int) -> tuple[np.ndarray, np.ndarray]:
    mask = pos != depot
    _, t = np.nonzero(mask)
    return t.astype(np.int64), pos[mask]


def _dense_swap_events(pos: np.ndarray, depot: int
                       ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    a, b = pos[:, :-1], pos[:, 1:]
    moving = (a != b) & (a != depot) & (b != depot)
    _, t = np.nonzero(moving)
    return t.astype(np.int64), a[moving], b[moving]


def vertex_events(pos: np.ndarray, depot: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(times, cells, pairs): non-depot cell and time held by n >= 2 robots: n(n-1)/2 pairs."""
    if pos.shape[0] < 2:
        empty = np.zeros(0, dtype=np.int64)
        return empty, empty, empty
    return _vertex_from_events(*_dense_vertex_events(pos, depot))


def swap_events(
    pos: np.ndarray, depot: int
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """(times, a, b, pairs): robots crossing edge a-b in opposite directions between t and t+1.

    Each unordered crossing is reported once (a < b), with the number of robot pairs.
    """
    if pos.shape[0] < 2 or pos.shape[1] < 2:
        empty = np.zeros(0, dtype=np.int64)
        return empty, empty, empty, empty
    return _swap_from_events(*_dense_swap_events(pos, depot))


def count_vertex(pos: np.ndarray, depot: int) -> int:
    """The number of vertex collisions: sum over non-depot cells and times of n(n-1)/2."""
    if pos.shape[0] < 2:
        return 0
    size = int(pos.max()) + 1
    if size * pos.shape[1] > 1 << 20:  # a large grid: counting by sorting beats a huge histogram
        return int(vertex_events(pos, depot)[2].sum())
    keys = (pos + np.arange(pos.shape[1]) * size)[pos != depot]
    counts = np.bincount(keys)
    return int((counts * (counts - 1)).sum() // 2)


def count_collisions(pos: np.ndarray, depot: int, conflicts: Sequence[str]) -> tuple[int, int]:
    """(vertex, swap) collision counts; a kind not in ``conflicts`` counts 0."""
    vertex = count_vertex(pos, depot) if "vertex" in conflicts else 0
    swap = int(swap_events(pos, depot)[3].sum()) if "swap" in conflicts else 0
    return vertex, swap


def count_path_collisions(paths: Sequence[Sequence[int]], depot: int,
                          conflicts: Sequence[str]) -> tuple[int, int]:
    """(vertex, swap) counts of ``paths`` (cells >= 0), as :func:`count_collisions` of their
    :func:`positions`, in memory linear in the paths' total length."""
    arrays = [np.asarray(p, dtype=np.int64) for p in paths if len(p)]
    if len(arrays) < 2:
        return 0, 0
    vertex = swap = 0
    if "vertex" in conflicts:
        ts, cells = [], []
        for p in arrays:
            off = np.flatnonzero(p != depot)
            ts.append(off)
            cells.append(p[off])
        vertex = int(_vertex_from_events(np.concatenate(ts), np.concatenate(cells))[2].sum())
    if "swap" in conflicts:
        ts, heads, tails = [], [], []
        for p in arrays:
            a, b = p[:-1], p[1:]
            t = np.flatnonzero((a != b) & (a != depot) & (b != depot))
            ts.append(t)
            heads.append(a[t])
            tails.append(b[t])
        swap = int(_swap_from_events(np.concatenate(ts), np.concatenate(heads),
                                     np.concatenate(tails))[3].sum())
    return vertex, swap
