"""Solvers by name. The core never imports a solver at import time: each is loaded when first
asked for, so ``mrta`` and the GAs run without cvxpy loaded, and a new method joins by adding a
line here (or calling :func:`register`).

Every method is called as ``solve(instance, *, seed, time_limit, **options) -> Solution``.
"""

from __future__ import annotations

import importlib
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

from mrta.errors import MrtaError
from mrta.instance import Instance
from mrta.solution import Solution

SolveFn = Callable[..., Solution]


@dataclass(frozen=True)
class Method:
    name: str
    target: str  # "module:function"
    deterministic: bool  # the same answer whatever the seed: run once per instance
    summary: str

    def load(self) -> SolveFn:
        module, func = self.target.split(":")
        fn: SolveFn = getattr(importlib.import_module(module), func)
        return fn


METHODS: dict[str, Method] = {}


def register(name: str, target: str, *, deterministic: bool, summary: str) -> None:
    METHODS[name] = Method(name, target, deterministic, summary)


register("hga", "heuristics.hga:solve", deterministic=False,
         summary="hybrid GA: optimal split, local search, collision-aware paths (default)")
register("ga", "heuristics.ga:solve", deterministic=False,
         summary="the paper's GA with collision detection (greedy cut, shortest legs)")
register("milp", "milp:solve", deterministic=True,
         summary="the paper's integer programme, time-expanded, solved by HiGHS (proves optima "
                 "on small instances)")

register("exact", "exact:solve", deterministic=True,
         summary="decomposition: routing relaxation (master) + collision-aware paths and a "
                 "restricted MILP (sub-problem), no-good cuts; proves optima up to 16 tasks")

DEFAULT_METHOD = "hga"


def get(name: str) -> Method:
    if name not in METHODS:
        raise MrtaError(f"unknown method {name!r}: choose one of {', '.join(sorted(METHODS))}")
    return METHODS[name]


def run(name: str, instance: Instance, *, seed: int, time_limit: float | None = None,
        **options: Any) -> Solution:
    """Solve ``instance`` with the named method."""
    return get(name).load()(instance, seed=seed, time_limit=time_limit, **options)
