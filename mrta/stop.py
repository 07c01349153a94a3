"""Stopping criteria: small callables, composable with ``|`` (stop when any says stop).

Each is called once per generation with the generation just finished and the best cost so
far, and answers whether to stop.
"""

from __future__ import annotations

from dataclasses import dataclass, field

from mrta.clock import now


class Stop:
    """Base class: ``stop(generation, best)`` is True when the search should end."""

    def reset(self) -> None:
        """Start the clock or counters of a new run."""

    def __call__(self, generation: int, best: float) -> bool:
        raise NotImplementedError

    def __or__(self, other: Stop) -> Stop:
        return AnyOf((self, other))


@dataclass
class AnyOf(Stop):
    parts: tuple[Stop, ...]

    def reset(self) -> None:
        for p in self.parts:
            p.reset()

    def __call__(self, generation: int, best: float) -> bool:
        # Every part sees every call, so counters stay right whichever one fires.
        return any([p(generation, best) for p in self.parts])

    def __or__(self, other: Stop) -> Stop:
        return AnyOf((*self.parts, other))


@dataclass
class MaxGenerations(Stop):
    generations: int

    def __call__(self, generation: int, best: float) -> bool:
        return generation >= self.generations


@dataclass
class MaxRuntime(Stop):
    seconds: float
    _start: float = field(default=0.0, repr=False)

    def reset(self) -> None:
        self._start = now()

    def __call__(self, generation: int, best: float) -> bool:
        return now() - self._start >= self.seconds

    def remaining(self) -> float:
        return self.seconds - (now() - self._start)


@dataclass
class NoImprovement(Stop):
    generations: int
    _best: float = field(default=float("inf"), repr=False)
    _since: int = field(default=0, repr=False)

    def reset(self) -> None:
        self._best, self._since = float("inf"), 0

    def __call__(self, generation: int, best: float) -> bool:
        if best < self._best - 1e-9:
            self._best, self._since = best, 0
        else:
            self._since += 1
        return self._since >= self.generations
