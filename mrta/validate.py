"""The validator: recomputes a solution's figures from its paths alone and lists every
broken rule of SPEC §2. Tests, the CLI and the harness all judge solutions with it."""

from __future__ import annotations

from collections import Counter
from dataclasses import dataclass, field

import numpy as np

from mrta.collisions import count_paths_by_rule, find_conflicts, positions
from mrta.errors import show
from mrta.instance import Instance
from mrta.solution import Route, Solution, tol


@dataclass(frozen=True, slots=True)
class Violation:
    """One broken rule: its kind, the route (index) and time step where known, and why."""

    kind: str
    message: str
    route: int | None = None
    t: int | None = None

    def __str__(self) -> str:
        where = "" if self.route is None else f"route {self.route}" + (
            "" if self.t is None else f", t={self.t}")
        return f"[{self.kind}] {where + ': ' if where else ''}{self.message}"


@dataclass(frozen=True, slots=True)
class Report:
    """What the validator recomputed, and every violation it found.

    ``by_rule`` holds the collisions of each rule of :data:`mrta.collisions.RULES` (0 for a
    rule the instance does not count), in the registry's order.
    """

    robots_used: int
    distance: int
    waits: int
    by_rule: dict[str, int] = field(hash=False)
    cost: float
    return_times: tuple[int, ...]
    violations: tuple[Violation, ...] = field(default=())

    @property
    def feasible(self) -> bool:
        return not self.violations

    @property
    def collisions(self) -> int:
        return sum(self.by_rule.values())

    @property
    def vertex_collisions(self) -> int:
        return self.by_rule.get("vertex", 0)

    @property
    def swap_collisions(self) -> int:
        return self.by_rule.get("swap", 0)

    @property
    def collision_free(self) -> bool:
        return self.collisions == 0

    def kinds(self) -> set[str]:
        return {v.kind for v in self.violations}


def validate(instance: Instance, solution: Solution) -> Report:
    """Check ``solution`` against every rule of ``instance`` and recompute its cost.

    A route whose path is only ``[depot]`` and that serves nothing is an unused robot
    (SPEC §2): no fixed cost, no violation. ``robots_used`` counts the routes that leave the
    depot, and only those count against the fleet. A path with a cell outside the grid is an
    ``outside`` violation, and that route takes no further part (no collisions are counted
    for it). The rule variants: moves are the grid's (``motion.corner_cutting``), and under
    ``tasks.pass_through = false`` every stay in a task cell must be exactly that task's
    service by this route, in its listed order (kind ``pass_through``)."""
    violations: list[Violation] = []
    served: Counter[int] = Counter()
    distance = waits = used = 0
    returns = []
    on_grid: list[tuple[int, ...]] = []  # the paths whose cells all exist, for collisions
    route_of: list[int] = []  # the route index of each of them
    for k, route in enumerate(solution.routes):
        checked = _check_route(instance, route, k, violations)
        returns.append(len(route.path) - 1)
        leaves = any(c != instance.depot for c in route.path)
        used += leaves
        if checked is None:
            continue
        moves, route_waits, route_served = checked
        distance += moves
        waits += route_waits
        served.update(route_served)
        if leaves:  # a robot that never leaves the depot collides with no one
            on_grid.append(route.path)
            route_of.append(k)
    if used > instance.robots:  # unused robots listed beyond the fleet break no rule
        violations.append(Violation("too_many_routes", f"{used} routes leave the depot but "
                                    f"only {instance.robots} robots are available"))
    for cell in instance.tasks:
        if served[cell] == 0:
            violations.append(Violation("missing_task", f"task {cell + 1} is never served"))
        elif served[cell] > 1:
            violations.append(Violation("duplicate_task",
                                        f"task {cell + 1} is served {served[cell]} times"))
    by_rule = count_paths_by_rule(on_grid, instance.depot, instance.conflicts)
    collisions = sum(by_rule.values())
    if instance.forbid and collisions:
        violations += _collision_violations(instance, on_grid, route_of, collisions)
    # forbid mode: the penalty is not used (a feasible plan has no collision to pay for)
    penalty = 0.0 if instance.forbid else instance.penalty
    cost = (instance.fixed_cost * used + instance.distance_cost * distance
            + penalty * collisions)
    _check_claims(solution, used, distance, collisions, cost, violations)
    return Report(robots_used=used, distance=distance, waits=waits, by_rule=by_rule, cost=cost,
                  return_times=tuple(returns), violations=tuple(violations))


MAX_LISTED_STEPS = 50_000_000  # robots x steps: past it the collisions are counted, not listed


def _collision_violations(inst: Instance, paths: list[tuple[int, ...]], route_of: list[int],
                          collisions: int) -> list[Violation]:
    """``collisions.mode = "forbid"``: one ``collision`` violation per collision, with its
    step, cell(s) and robots (route indices), earliest first."""
    horizon = max(len(p) for p in paths)
    if len(paths) * horizon > MAX_LISTED_STEPS:  # a hostile plan: no dense array for it
        return [Violation("collision", f"{collisions} collisions (collisions.mode = 'forbid'; "
                          f"{len(paths)} routes over {horizon} steps are too many to list "
                          "each)")]
    out = []
    for c in find_conflicts(positions(paths, inst.depot), inst.depot, inst.conflicts):
        a, b = (route_of[r] for r in c.robots)
        out.append(Violation("collision", f"routes {a} and {b} {c.where()} ({c.rule} "
                             "collision; collisions.mode = 'forbid')", a, c.t))
    return out


def _check_route(inst: Instance, route: Route, k: int,
                 out: list[Violation]) -> tuple[int, int, list[int]] | None:
    """Check one route; returns its moves, waits and the tasks it really serves, or None when
    a cell of its path is not a cell of the grid."""
    path, depot, grid = route.path, inst.depot, inst.grid
    size = grid.size
    # Cells first, before any of them indexes an array or enters int64 arithmetic.
    for t, c in enumerate(path):
        is_int = isinstance(c, int | np.integer) and not isinstance(c, bool)
        if not (is_int and 0 <= c < size):
            label = f"cell {int(c) + 1}" if is_int else f"{show(c)}, not a cell,"
            out.append(Violation("outside", f"{label} is outside the {inst.width}x"
                                 f"{inst.height} grid (serials 1..{size})", k, t))
            return None
    if not path:
        out.append(Violation("empty", "a route must leave the depot and return to it", k))
        return 0, 0, []
    if len(path) == 1 and path[0] == depot:
        if route.tasks:  # tasks listed, but the robot never leaves the depot
            out.append(Violation("empty", "a route that serves tasks must leave the depot and "
                                 "return to it", k))
        return 0, 0, []  # else an unused robot (SPEC §2): no cost, no violation
    if path[0] != depot:
        out.append(Violation("start", f"starts at {path[0] + 1}, not at the depot "
                             f"{depot + 1}", k, 0))
    if path[-1] != depot:
        out.append(Violation("end", f"ends at {path[-1] + 1}, not at the depot {depot + 1}",
                             k, len(path) - 1))
    if len(path) - 1 > inst.battery:
        out.append(Violation("battery", f"returns at t={len(path) - 1}, later than the battery "
                             f"{inst.battery}", k))
    for t, c in enumerate(path):
        if not grid.free[c]:
            out.append(Violation("blocked", f"cell {c + 1} is blocked", k, t))
    arr = np.asarray(path, dtype=np.int64)
    moves = int(np.count_nonzero(arr[1:] != arr[:-1]))
    rule = "" if grid.connectivity == 4 else (
        ", corner cutting allowed" if grid.corner_cutting else ", no corner cutting")
    bad = (arr[1:] != arr[:-1]) & ~grid.legal_moves(arr[:-1], arr[1:])
    for t in np.flatnonzero(bad).tolist():
        a, b = path[t], path[t + 1]
        out.append(Violation("illegal_move", f"{a + 1} -> {b + 1} is not a legal move "
                             f"({grid.connectivity}-connected{rule})", k, t))
    # Runs of equal cells: the first is the depot (waiting there before leaving is a wait),
    # every later depot run before the last cell passes through the depot mid-route.
    runs: list[tuple[int, int, int]] = []  # (cell, start, length)
    for t, c in enumerate(path):
        if runs and runs[-1][0] == c:
            runs[-1] = (c, runs[-1][1], runs[-1][2] + 1)
        else:
            runs.append((c, t, 1))
    tasks = set(inst.tasks)
    for cell in route.tasks:
        if cell not in tasks:
            out.append(Violation("not_a_task", f"cell {cell + 1} is listed as served but is not "
                                 "a task", k))
    order = [c for c in route.tasks if c in tasks]
    served: list[int] = []
    waits = 0
    s = inst.service_time
    for i, (cell, start, length) in enumerate(runs):
        stays = length - 1
        last = i == len(runs) - 1
        if cell == depot and i > 0:
            if not last:
                out.append(Violation("depot_midroute", "passes through the depot mid-route",
                                     k, start))
            elif stays:
                out.append(Violation("end", "stays on the depot after returning; the route ends "
                                     "when it steps back onto the depot", k, start))
            continue
        serves = len(served) < len(order) and cell == order[len(served)] and stays >= s
        if serves:
            served.append(cell)
            stays -= s
        if not inst.pass_through and cell in tasks:
            # the paper's (9) with (6): a robot is in a task cell only while it serves it
            if not serves:
                out.append(Violation("pass_through", f"is in task cell {cell + 1} without "
                                     "serving it there (tasks.pass_through = false: a robot is "
                                     "in a task cell only while it serves that task)", k, start))
            elif stays:
                out.append(Violation("pass_through", f"stays in task cell {cell + 1} {stays} "
                                     "step(s) beyond its service (tasks.pass_through = false)",
                                     k, start))
        if stays and not inst.allow_wait:
            out.append(Violation("wait", f"waits {stays} step(s) at {cell + 1}; waiting is not "
                                 "allowed (motion.allow_wait = false)", k, start))
        waits += stays
    for cell in order[len(served):]:
        out.append(Violation("service", f"task {cell + 1} is listed but the path never stays "
                             f"{s} step(s) there in the listed order", k))
    if len(set(order)) != len(order):
        out.append(Violation("duplicate_task", "a task is listed twice in one route", k))
    return moves, waits, served


def _check_claims(sol: Solution, used: int, distance: int, collisions: int, cost: float,
                  out: list[Violation]) -> None:
    if sol.objective is not None and abs(sol.objective - cost) > tol(cost):
        out.append(Violation("objective", f"claims objective {sol.objective:g} but the paths "
                             f"cost {cost:g}"))
    for kind, claimed, actual in (("robots_used", sol.robots_used, used),
                                  ("distance", sol.distance, distance),
                                  ("collisions", sol.collisions, collisions)):
        if claimed is not None and claimed != actual:
            out.append(Violation(kind, f"claims {kind} {claimed} but the paths give {actual}"))


def certify(instance: Instance, solution: Solution) -> Solution:
    """Fill a solver's solution's figures from the validator; raise if it breaks a rule.

    Solvers call this before returning, so no unchecked solution leaves mrta.
    """
    report = validate(instance, solution)
    if not report.feasible:
        lines = "\n  ".join(str(v) for v in report.violations)
        raise RuntimeError(f"{solution.method} produced an invalid solution:\n  {lines}")
    solution.objective = report.cost
    solution.robots_used = report.robots_used
    solution.distance = report.distance
    solution.collisions = report.collisions
    return solution
