"""Exact at full size: a routing master (the routing relaxation) hands partitions of the tasks
to one leaf (collision-aware paths: planner, conflict-based search, restricted MILP), closed by
no-good cuts (see docs/exact.md)."""

from mrta.exact.driver import solve

__all__ = ["solve"]
