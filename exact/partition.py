"""What passes between a routing master and the leaf: an integral partition of the tasks into
robot routes with its routing value, and the shape of a routing master as the driver runs it
(:mod:`exact.driver`; the masters are :class:`exact.branching.RoutingTree` and
:class:`exact.subset_master.SubsetSearch`)."""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import Any, Protocol

from mrta.clock import Deadline


@dataclass
class Leaf:
    """A partition of the tasks into routes, as a routing master hands it to the leaf."""

    routes: list[list[int]]  # task points (1..n) in visiting order, one list per robot
    value: float  # its routing value: fixed cost per route + distance cost along shortest legs


# The leaf: what the partition costs with collisions (at least its routing value; at it, the
# partition is settled); the master hears of better plans through ``improve``.
OnLeaf = Callable[[Leaf], float]


class RoutingSearch(Protocol):
    """A routing master: it hands integral partitions to ``leaf`` and proves the routing
    bound of every partition it has not handed over."""

    name: str  # what the result's message calls it
    stats: dict[str, Any]

    def improve(self, cost: float) -> None:
        """A plan costing ``cost`` is at hand: no region bounded at or above it is searched."""

    def run(self, leaf: OnLeaf, deadline: Deadline) -> tuple[float, bool, str]:
        """(proven bound, finished, message): every solution costs at least the bound or
        at least what ``leaf`` returned for its partition; finished: no region is left open
        below the plan at hand."""
        ...
