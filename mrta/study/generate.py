"""Random feasible instances, and instances from MovingAI scenarios.

"Feasible" means what the reader checks (every task reachable, servable and returnable within
the battery; enough robots for :meth:`Instance.robots_lower_bound`) *and* a plan that serves
every task with the fleet: one robot per task when there are enough robots, else an optimal
split (Prins 2004) of a few task orders into at most ``robots`` routes within the battery.
A random draw that fails is redrawn from the same generator, up to ``MAX_DRAWS`` times, so
the same arguments and seed give the same instance; after that the error says why.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

from mrta.collisions import PAPER_CONFLICTS
from mrta.errors import MAX_STEPS, InstanceError
from mrta.grid import UNREACHABLE, Grid, shortest_paths
from mrta.instance import Instance
from mrta.movingai import check_size, read_map, read_scen

MAX_DRAWS = 50


def generate_instance(*, tasks: int, robots: int, battery: int, seed: int,
                      map_path: str | Path | None = None, scen_path: str | Path | None = None,
                      size: tuple[int, int] | None = None,
                      blocked_ratio: float = 0.0, service_time: int = 2, connectivity: int = 8,
                      allow_wait: bool = False, conflicts: Sequence[str] = PAPER_CONFLICTS,
                      fixed_cost: float = 60.0, distance_cost: float = 2.0,
                      penalty: float = 0.6, collision_mode: str = "penalty",
                      corner_cutting: bool = False, pass_through: bool = True,
                      name: str | None = None) -> Instance:
    """A random instance on a MovingAI map or on a ``size = (width, height)`` random grid, or
    the instance of a MovingAI scenario on its map.

    On a random grid, ``round(blocked_ratio * width * height)`` cells are blocked. The depot is
    a random cell of the largest connected region; the tasks are drawn from the cells of that
    region whose out-and-back trip with service fits the battery.

    With ``scen_path`` (and ``map_path``), nothing is random: the depot is the start of the
    scenario's first row, the tasks are the goals of its rows in order, starting with the
    first row, skipping the depot and repeats, until ``tasks`` of them.

    Raises
    ------
    InstanceError
        naming the option (``--map``, ``--scen``, ``--tasks``, ...) and the rule.
    """
    if (map_path is None) == (size is None):
        raise InstanceError("give exactly one of a map file or a grid size", field="generate")
    if scen_path is not None and map_path is None:
        raise InstanceError("a scenario needs its map: give --map with --scen", field="--scen")
    for fld, value, low in (("--tasks", tasks, 1), ("--robots", robots, 1),
                            ("--battery", battery, 1), ("--service-time", service_time, 0)):
        if not (isinstance(value, int | np.integer) and low <= value <= MAX_STEPS):
            raise InstanceError(f"expected an integer {low}..{MAX_STEPS:,}, got {value!r}",
                                field=fld)
    if connectivity not in (4, 8):
        raise InstanceError(f"expected 4 or 8, got {connectivity}", field="--connectivity")
    common: dict[str, Any] = dict(robots=robots, battery=battery, connectivity=connectivity,
                                  service_time=service_time, fixed_cost=float(fixed_cost),
                                  distance_cost=float(distance_cost), allow_wait=allow_wait,
                                  conflicts=tuple(conflicts), penalty=float(penalty),
                                  collision_mode=collision_mode, corner_cutting=corner_cutting,
                                  pass_through=pass_through)
    if scen_path is not None:
        assert map_path is not None
        return _from_scenario(Path(map_path), Path(scen_path), tasks, name, common)
    rng = np.random.default_rng(seed)
    if map_path is not None:
        map_free = read_map(map_path, field="--map")
        h, w = map_free.shape
    else:
        assert size is not None
        w, h = size
        if w <= 0 or h <= 0:
            raise InstanceError(f"expected a positive size, got {w}x{h}", field="--size")
        check_size(w, h, "--size")
        if not 0.0 <= blocked_ratio < 1.0:
            raise InstanceError(f"expected 0 <= R < 1, got {blocked_ratio}",
                                field="--blocked-ratio")
    if tasks > w * h - 1:
        raise InstanceError(f"a {w}x{h} grid has only {w * h - 1} cells besides the depot; "
                            f"{tasks} tasks asked", field="--tasks")
    reason, field = "", "generate"
    for _ in range(MAX_DRAWS):
        if map_path is not None:
            free2d, source = map_free, f"map {Path(map_path).name}"
        else:
            n_blocked = round(blocked_ratio * w * h)
            free = np.ones(w * h, dtype=bool)
            free[rng.choice(w * h, size=n_blocked, replace=False)] = False
            free2d = free.reshape(h, w)
            source = f"{w}x{h} grid, {n_blocked} random blocked cells"
        try:
            inst = _draw(rng, free2d, tasks, battery, service_time, connectivity,
                         map_path is not None, common,
                         name=name or f"gen-{w}x{h}-t{tasks}-r{robots}-b{battery}-s{seed}",
                         description=f"generated by mrta generate (seed {seed}) on a {source}")
        except InstanceError as exc:
            reason, field = exc.reason, _flag(exc.field)
            continue
        reason, field = _fleet_cannot_serve(inst), "--robots"
        if not reason:
            return inst
    raise InstanceError(f"no feasible instance in {MAX_DRAWS} draws from seed {seed}; the last: "
                        f"{reason}", field=field)


def _flag(field: str | None) -> str:
    """The option of ``mrta generate`` behind an instance field of an error."""
    if field is None:
        return "generate"
    if field.startswith("tasks.cells"):
        return "--tasks"
    return {"robots.count": "--robots", "robots.battery": "--battery",
            "tasks.service_time": "--service-time"}.get(field, field)


def _draw(rng: np.random.Generator, free2d: np.ndarray, tasks: int, battery: int,
          service_time: int, connectivity: int, on_map: bool, common: dict[str, Any],
          name: str, description: str) -> Instance:
    """One random depot and task set on a grid (the instance's own checks apply)."""
    h, w = free2d.shape
    grid = Grid(w, h, free2d.ravel(), connectivity)
    free_cells = grid.free_cells
    if len(free_cells) == 0:
        raise InstanceError("the grid has no free cell", field="--map" if on_map else "--size")
    # the regions: 4-connected components (a legal diagonal passes two free orthogonal cells);
    # scipy.ndimage is imported here, not with the module: it is 0.13 s of every command's start
    from scipy import ndimage

    labels, _ = ndimage.label(free2d)
    labels = labels.ravel()
    region_sizes = np.bincount(labels[free_cells])
    region_sizes[0] = 0
    region = free_cells[labels[free_cells] == np.argmax(region_sizes)]
    depot = int(rng.choice(region))
    dist = shortest_paths(grid, np.array([depot]), "bfs").dist[0].astype(np.int64)
    ok = (dist >= 0) & (2 * dist + service_time <= battery)
    ok[grid.index[depot]] = False
    candidates = free_cells[ok]
    if len(candidates) < tasks:
        raise InstanceError(f"only {len(candidates)} cells can be served within battery "
                            f"{battery} from the depot; {tasks} tasks asked", field="--tasks")
    chosen = tuple(int(c) for c in rng.choice(candidates, size=tasks, replace=False))
    blocked = tuple(int(c) for c in np.flatnonzero(~grid.free))
    return Instance(name=name, description=description, width=w, height=h, blocked=blocked,
                    depot=depot, tasks=chosen, **common)


def _fleet_cannot_serve(inst: Instance) -> str:
    """Why no plan found cheaply serves every task with the fleet ('' when one does)."""
    if inst.robots >= inst.n_tasks:
        return ""  # one robot per task: each task alone fits the battery (the reader checks)
    from mrta.paths.routes import optimal_split

    for order in _orders(inst):
        if len(optimal_split(inst, order)) <= inst.robots:
            return ""
    return (f"{inst.n_tasks} tasks need more than {inst.robots} robots within battery "
            f"{inst.battery} (no split of a nearest-neighbour, sweep or given order fits; "
            f"the lower bound is {inst.robots_lower_bound()}): raise --robots or --battery")


def _orders(inst: Instance) -> list[list[int]]:
    """A few task orders (points 1..n) worth splitting: nearest neighbour from the depot,
    by angle round the depot, and the instance's own order."""
    d = inst.paths.matrix
    n = inst.n_tasks
    left, order, here = set(range(1, n + 1)), [], 0
    while left:
        here = min(left, key=lambda j: (int(d[here, j]), j))
        order.append(here)
        left.discard(here)
    dr, dc = divmod(inst.depot, inst.width)
    angle = [math.atan2(t // inst.width - dr, t % inst.width - dc) for t in inst.tasks]
    sweep = sorted(range(1, n + 1), key=lambda j: (angle[j - 1], j))
    return [order, sweep, list(range(1, n + 1))]


def _from_scenario(map_path: Path, scen_path: Path, tasks: int, name: str | None,
                   common: dict[str, Any]) -> Instance:
    """The depot and tasks of a MovingAI scenario (columns: SPEC's maps README)."""
    free2d = read_map(map_path, field="--map")
    h, w = free2d.shape
    rows = read_scen(scen_path)
    where = f"scenario file {str(scen_path)!r}"
    for row in rows:
        if (row.width, row.height) != (w, h):
            raise InstanceError(f"{where}, line {row.line}: says the map is {row.width}x"
                                f"{row.height} but {map_path.name} is {w}x{h}", field="--scen")
    free = free2d.ravel()

    def cell(x: int, y: int, what: str, line: int) -> int:
        if not (x < w and y < h):
            raise InstanceError(f"{where}, line {line}: {what} (x={x}, y={y}) is outside the "
                                f"{w}x{h} map", field="--scen")
        c = y * w + x  # x is the column, y the row
        if not free[c]:
            raise InstanceError(f"{where}, line {line}: {what} (x={x}, y={y}) is on a blocked "
                                f"cell of {map_path.name}", field="--scen")
        return c

    depot = cell(rows[0].start_x, rows[0].start_y, "the start (the depot)", rows[0].line)
    chosen: list[int] = []
    lines: list[int] = []
    seen = {depot}
    for row in rows:
        if len(chosen) == tasks:
            break
        c = row.goal_y * w + row.goal_x
        if row.goal_x < w and row.goal_y < h and c in seen:
            continue
        chosen.append(cell(row.goal_x, row.goal_y, "the goal", row.line))
        lines.append(row.line)
        seen.add(c)
    if len(chosen) < tasks:
        raise InstanceError(f"{where} has only {len(chosen)} distinct goals other than the depot; "
                            f"{tasks} tasks asked", field="--scen")
    grid = Grid(w, h, free, int(common["connectivity"]))
    dist = shortest_paths(grid, np.array([depot]), "bfs").row(0)
    battery, s = int(common["battery"]), int(common["service_time"])
    for c, line in zip(chosen, lines, strict=True):
        x, y = c % w, c // w
        if dist[c] >= UNREACHABLE:
            raise InstanceError(f"{where}, line {line}: the goal (x={x}, y={y}) cannot be "
                                "reached from the depot", field="--scen")
        if 2 * int(dist[c]) + s > battery:
            raise InstanceError(f"{where}, line {line}: the goal (x={x}, y={y}) needs "
                                f"{2 * int(dist[c]) + s} steps out, served and back; --battery "
                                f"is {battery}", field="--scen")
    stem = (scen_path.stem if scen_path.stem.startswith(map_path.stem)
            else f"{map_path.stem}-{scen_path.stem}")
    try:
        inst = Instance(
            name=name or f"{stem}-t{tasks}-r{common['robots']}-b{battery}",
            description=f"MovingAI scenario {scen_path.name} on {map_path.name}: the depot is the "
                        f"start of its first row, the tasks its first {tasks} distinct goals",
            width=w, height=h, blocked=tuple(int(c) for c in np.flatnonzero(~free)),
            depot=depot, tasks=tuple(chosen), **common)
    except InstanceError as exc:
        raise InstanceError(f"{where}: {exc.reason}", field="--scen") from None
    reason = _fleet_cannot_serve(inst)
    if reason:
        raise InstanceError(f"{where}: {reason}", field="--scen")
    return inst
