"""Collision counting on a time grid of robot positions (SPEC §2, the paper's (16)-(17)).

``positions[k, t]`` is robot k's cell at time t; a robot that has returned (or never left)
is at the depot, which never counts. Everything is vectorised over robots and time.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np


def positions(paths: Sequence[Sequence[int]], depot: int, horizon: int | None = None) -> np.ndarray:
    """Stack paths into a (robots, horizon) array, each padded with the depot after its end."""
    length = max((len(p) for p in paths), default=1)
    horizon = max(length, horizon or 0)
    out = np.full((len(paths), horizon), depot, dtype=np.int64)
    for k, p in enumerate(paths):
        out[k, : len(p)] = p
    return out


def vertex_events(pos: np.ndarray, depot: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(times, cells, pairs): non-depot cell and time held by n >= 2 robots: n(n-1)/2 pairs."""
    k, horizon = pos.shape
    if k < 2:
        empty = np.zeros(0, dtype=np.int64)
        return empty, empty, empty
    size = int(pos.max()) + 1
    t = np.broadcast_to(np.arange(horizon), pos.shape)
    mask = pos != depot
    keys = t[mask] * size + pos[mask]
    uniq, counts = np.unique(keys, return_counts=True)
    hit = counts >= 2
    c = counts[hit]
    return uniq[hit] // size, uniq[hit] % size, c * (c - 1) // 2


def swap_events(
    pos: np.ndarray, depot: int
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """(times, a, b, pairs): robots crossing edge a-b in opposite directions between t and t+1.

    Each unordered crossing is reported once (a < b), with the number of robot pairs.
    """
    empty = np.zeros(0, dtype=np.int64)
    if pos.shape[0] < 2 or pos.shape[1] < 2:
        return empty, empty, empty, empty
    a, b = pos[:, :-1], pos[:, 1:]
    t = np.broadcast_to(np.arange(pos.shape[1] - 1), a.shape)
    moving = (a != b) & (a != depot) & (b != depot)
    if not moving.any():
        return empty, empty, empty, empty
    size = int(pos.max()) + 1
    ta, aa, bb = t[moving], a[moving], b[moving]
    fwd = (ta * size + aa) * size + bb
    uniq, counts = np.unique(fwd, return_counts=True)
    ut, rest = np.divmod(uniq, size * size)
    ua, ub = np.divmod(rest, size)
    rev = (ut * size + ub) * size + ua
    idx = np.minimum(np.searchsorted(uniq, rev), len(uniq) - 1)
    match = (uniq[idx] == rev) & (ua < ub)
    return ut[match], ua[match], ub[match], counts[match] * counts[idx[match]]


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
