"""The one clock of every solver: a run's :class:`Budget`, the :class:`Deadline` that each loop
checks, and the one exception, :class:`OutOfTime`, that a search raises when its deadline has
passed.

The habit it serves: every loop that can run long calls ``deadline.check()`` (or tests
``deadline.passed()`` where it has something to hand back), so "does this loop answer to the
clock?" is a search for one name. Time is ``time.perf_counter()`` seconds throughout.

How a run's time is shared between its phases is written here too, once, so that a reader sees
every share side by side (the solvers name them; nothing else splits a budget).
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass

# -- how solvers share their budget (fractions of the time limit, from the run's start) -------

ROUTING_END = 0.75  # hga and the peers: the routing search is done by here; the paths get the rest
PLANNING_END = 0.95  # hga: the collision-aware paths are done by here; the last check the rest
# under collisions.mode = "forbid" the paths must become collision-free, which takes far longer
# than paying for collisions: hga and the peers end their routing search here instead
FORBID_ROUTING_END = 0.5
INCUMBENT_SHARE = 0.15  # exact beyond the subset master: hga's incumbent gets at most this share
# forbid mode: when that share ended without a collision-free plan, hga tries once more with this
# share of the time left (the tree rarely settles a partition at 200+ tasks; the plan is hga's;
# at 0.5 the 5 s runs of benchmarks/limits.py on warehouse-10-20-10-2-1 at 200 and 400 tasks
# still ended without one, where hga alone at 5 s finds one)
FORBID_INCUMBENT_RETRY = 0.9
# exact: one partition's collision search gets at most this share of the time left; one that did
# not settle keeps its floor and is taken up again once the routing master has ended (at 1.0, the
# first integral partition of random-32-32-20 at 100 tasks, 8 robots, took all of 600 s and the
# tree made 2 nodes)
LEAF_SHARE = 0.5


class OutOfTime(Exception):
    """A search passed its deadline before it ended (what it has so far is the caller's)."""


def now() -> float:
    """The clock every solver reads: ``time.perf_counter()`` seconds."""
    return time.perf_counter()


@dataclass(frozen=True, slots=True)
class Deadline:
    """A moment on :func:`now`'s clock, or never (``at = None``)."""

    at: float | None = None

    @classmethod
    def never(cls) -> Deadline:
        return cls(None)

    @classmethod
    def within(cls, seconds: float | None) -> Deadline:
        """``seconds`` from now (None: never)."""
        return cls(None if seconds is None else now() + seconds)

    @classmethod
    def of(cls, at: float | Deadline | None) -> Deadline:
        """A deadline from a moment (a float on :func:`now`'s clock), a deadline, or None."""
        return at if isinstance(at, Deadline) else cls(at)

    def left(self) -> float:
        """Seconds until the deadline (negative once passed; ``inf`` for never)."""
        return math.inf if self.at is None else self.at - now()

    def seconds(self) -> float | None:
        """Seconds left, at least 0, or None for never: what a solver's own time limit takes."""
        return None if self.at is None else max(0.0, self.at - now())

    def passed(self) -> bool:
        return self.at is not None and now() >= self.at

    def check(self) -> None:
        """Raise :class:`OutOfTime` once the deadline has passed."""
        if self.at is not None and now() >= self.at:
            raise OutOfTime("the time limit ran out")

    def part(self, fraction: float) -> Deadline:
        """``fraction`` of the time left, from now (never stays never): a phase's share of
        what the run has left."""
        return self if self.at is None else Deadline.within(fraction * self.left())

    def sooner(self, seconds: float) -> Deadline:
        """This deadline moved ``seconds`` earlier (never stays never): for a solver that
        runs past its own limit by about that much."""
        return self if self.at is None else Deadline(self.at - seconds)


NEVER = Deadline.never()  # the default of every ``deadline`` parameter


@dataclass(frozen=True, slots=True)
class Budget:
    """One run's wall-clock budget: ``limit`` seconds (None: none) from ``start``."""

    start: float
    limit: float | None

    @classmethod
    def starting_now(cls, limit: float | None) -> Budget:
        return cls(now(), limit)

    @property
    def deadline(self) -> Deadline:
        return self.share(1.0)

    def share(self, fraction: float) -> Deadline:
        """The moment ``fraction`` of the limit after the start (never, without a limit)."""
        return Deadline(None if self.limit is None else self.start + fraction * self.limit)

    def elapsed(self) -> float:
        return now() - self.start
