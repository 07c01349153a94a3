"""What a method tells its caller while it runs: one small event per step.

A method whose declaration says ``progress=True`` accepts ``on_progress``, a callable taking a
:class:`Progress`. ``plan``, where given, builds the best validated plan so far on demand, so an
interrupted run (Ctrl-C) can still write it.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

from mrta.solution import Solution


@dataclass(frozen=True, slots=True)
class Progress:
    step: int  # generations, iterations: whatever the method counts
    best: float | None = None  # the best cost so far
    robots: int | None = None
    collisions: int | None = None
    plan: Callable[[], Solution] | None = None


OnProgress = Callable[[Progress], None]
