"""Staggered departures: where waits are allowed, the cheapest repair of a collision.

Prioritised planning with one kind of move only: each robot, in turn, keeps its cells and
moves and leaves the depot ``d`` steps later, for the least ``d`` that its battery allows and
that meets none of the robots already placed (vertex and, where counted, swap conflicts). A
wait at the depot costs nothing (time, not distance) and the depot never counts for
collisions, so the plan's cost falls by the penalty of every collision removed and never
rises. Robots no delay can clear keep the delay with the fewest collisions and are left to the
space-time planner (:func:`mrta.planner.plan_all`), which is exact per robot but far slower.

This is the "waits at the start are the cheapest repair" of MAPF practice (STYLE.md; Li et al.,
MAPF-LNS2, AAAI 2022, start their repair from prioritised planning; here the priority order is
the longest route first, since a long route has the fewest delays to choose from).

Conflicts are tested for all delays of one robot at once: each robot's (t, cell) and
(t, a, b) events become int64 keys, looked up in the sorted keys of the robots placed so far.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from mrta.instance import Instance

MAX_DELAYS = 512  # delays tried per robot at most (a battery of 10**9 must not mean 10**9)


def stagger(inst: Instance, paths: Sequence[Sequence[int]], passes: int = 3
            ) -> list[list[int]]:
    """The same paths, each robot leaving the depot as late as needed (and allowed) to meet
    no other robot: placed in turn against those placed before it, then, for ``passes``
    rounds, each robot still in a conflict is placed again against all the others. Unchanged
    where waits are not allowed."""
    if not inst.allow_wait or len(paths) < 2:
        return [list(p) for p in paths]
    robots = [_Robot(inst, p) for p in paths]
    order = sorted(range(len(robots)), key=lambda k: -len(robots[k].path))
    placed: list[int] = []
    for k in order:
        robots[k].place(inst, [robots[j] for j in placed])
        placed.append(k)
    for _ in range(passes):
        moved = False
        for k in order:
            others = [robots[j] for j in order if j != k]
            before = robots[k].delay
            if robots[k].conflicts(others) and robots[k].place(inst, others) != before:
                moved = True
        if not moved:
            break
    return [[inst.depot] * r.delay + list(r.path) for r in robots]


class _Robot:
    """One robot's path with its departure delay, as int64 event keys."""

    def __init__(self, inst: Instance, path: Sequence[int]):
        self.path = np.asarray(path, dtype=np.int64)
        self.delay = 0
        self.cells, depot = inst.grid.size, inst.depot
        self.t = np.arange(len(self.path), dtype=np.int64)
        self.off = self.path != depot
        a, b = self.path[:-1], self.path[1:]
        self.moving = (a != b) & (a != depot) & (b != depot)
        self.vertex = inst.vertex_conflicts
        self.swap = inst.swap_conflicts and _swap_keys_fit(inst, len(self.path))
        self.slack = max(0, min(inst.battery - (len(self.path) - 1), MAX_DELAYS - 1))

    def vertex_keys(self, delays: np.ndarray) -> np.ndarray:
        """(delays, cells off the depot): t * cells + cell."""
        return (self.t[self.off][None, :] + delays[:, None]) * self.cells \
            + self.path[self.off][None, :]

    def move_keys(self, delays: np.ndarray, reverse: bool = False) -> np.ndarray:
        """(delays, moves): (t * cells + a) * cells + b, or b before a with ``reverse``."""
        a, b = self.path[:-1][self.moving], self.path[1:][self.moving]
        if reverse:
            a, b = b, a
        return ((self.t[:-1][self.moving][None, :] + delays[:, None]) * self.cells
                + a[None, :]) * self.cells + b[None, :]

    def hits(self, others: Sequence[_Robot], delays: np.ndarray) -> np.ndarray:
        """Conflicts with ``others`` (at their delays) for each of ``delays``."""
        hits = np.zeros(len(delays), dtype=np.int64)
        if not others:
            return hits
        if self.vertex:
            taken = np.sort(np.concatenate([o.vertex_keys(np.array([o.delay])).ravel()
                                            for o in others]))
            if taken.size:
                hits += _count_in(self.vertex_keys(delays), taken)
        if self.swap and self.moving.any():
            taken = np.sort(np.concatenate([o.move_keys(np.array([o.delay])).ravel()
                                            for o in others if o.swap]))
            if taken.size:  # a swap: another robot moved b -> a over the same step
                hits += _count_in(self.move_keys(delays, reverse=True), taken)
        return hits

    def conflicts(self, others: Sequence[_Robot]) -> int:
        return int(self.hits(others, np.array([self.delay]))[0])

    def place(self, inst: Instance, others: Sequence[_Robot]) -> int:
        """Take the first delay with the fewest conflicts with ``others``; returns it."""
        delays = np.arange(self.slack + 1, dtype=np.int64)
        self.delay = int(delays[int(np.argmin(self.hits(others, delays)))])
        return self.delay


def _count_in(keys: np.ndarray, taken: np.ndarray) -> np.ndarray:
    """Per row of ``keys``, how many of its keys are in the sorted array ``taken``."""
    at = np.searchsorted(taken, keys)
    found = taken[np.minimum(at, len(taken) - 1)] == keys
    counts: np.ndarray = found.sum(axis=1)
    return counts


def _swap_keys_fit(inst: Instance, length: int) -> bool:
    """Whether (t * cells + a) * cells + b fits int64 for every step of a path this long plus
    the delays; past that the swap test is left to the planner (the validator counts all)."""
    return (length + MAX_DELAYS) * inst.grid.size * inst.grid.size < (1 << 62)
