"""Exact at full size: the routing relaxation as master, collision-aware paths as sub-problem,
no-good cuts between them (see docs/exact.md)."""

from exact.decomposition import solve

__all__ = ["solve"]
