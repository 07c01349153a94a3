"""Staggered departures: where waits are allowed, the cheapest repair of a collision.

Prioritised planning with one kind of move only: each robot, in turn, keeps its cells and
moves and leaves the depot ``d`` steps later, for the least ``d`` that its battery allows and
that meets none of the robots already placed (under every collision rule counted). A
wait at the depot costs nothing (time, not distance) and the depot never counts for
collisions, so the plan's cost falls by the penalty of every collision removed and never
rises. Robots no delay can clear keep the delay with the fewest collisions and are left to the
space-time planner (:func:`mrta.paths.planner.plan_all`), which is exact per robot but far slower.

This is the "waits at the start are the cheapest repair" of MAPF practice (STYLE.md; Li et al.,
MAPF-LNS2, AAAI 2022, start their repair from prioritised planning; here the priority order is
the longest route first, since a long route has the fewest delays to choose from).

Conflicts are tested for all delays of one robot at once: the entries each rule keeps of a
robot (:mod:`mrta.collisions`: (t, cell), (t, a, b)) become int64 keys, and the entries it would
meet are looked up in the sorted keys of the robots placed so far.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from mrta.collisions import Rule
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
    """One robot's path with its departure delay, and the entries it holds under each rule
    counted, as int64 event keys."""

    def __init__(self, inst: Instance, path: Sequence[int]):
        self.path = np.asarray(path, dtype=np.int64)
        self.delay = 0
        self.cells = inst.grid.size
        steps = len(self.path) + MAX_DELAYS
        # per rule: (t, the cells it holds, the cells it would meet), for the rules whose keys
        # fit int64 for every delay; past that a rule is left to the planner (the validator
        # counts all)
        self.entries: dict[str, tuple[np.ndarray, np.ndarray, np.ndarray]] = {}
        self.rules = [r for r in inst.collision_rules if r.keys_fit(steps, self.cells)]
        for r in self.rules:
            t, cells = r.entries(self.path, inst.depot)
            self.entries[r.name] = (t, cells, r.clashes(cells))
        self.slack = max(0, min(inst.battery - (len(self.path) - 1), MAX_DELAYS - 1))

    def keys(self, rule: Rule, delays: np.ndarray, met: bool = False) -> np.ndarray:
        """(delays, entries): the keys of what this robot holds under ``rule``, or with
        ``met`` of what it would collide with, leaving ``delays`` steps late."""
        t, held, meets = self.entries[rule.name]
        return rule.key(t[None, :] + delays[:, None], meets if met else held, self.cells)

    def hits(self, others: Sequence[_Robot], delays: np.ndarray) -> np.ndarray:
        """Conflicts with ``others`` (at their delays) for each of ``delays``."""
        hits = np.zeros(len(delays), dtype=np.int64)
        if not others:
            return hits
        for r in self.rules:
            if not len(self.entries[r.name][0]):
                continue
            held = [o.keys(r, np.array([o.delay])).ravel() for o in others if r.name in o.entries]
            taken = np.sort(np.concatenate(held)) if held else np.zeros(0, dtype=np.int64)
            if taken.size:
                hits += _count_in(self.keys(r, delays, met=True), taken)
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
