"""The instance: a frozen, validated description of one warehouse problem (SPEC §2-3).

Files are read in stages: parse the TOML, check every field and fill the defaults (the
defaults live in one place, the field defaults of :class:`Instance`), then build the
``Instance``, whose constructor checks the rules that need the grid (free, reachable and
servable cells). Every failure is an :class:`~mrta.errors.InstanceError` naming the file,
the field and the rule.
"""

from __future__ import annotations

import dataclasses
import hashlib
import json
import math
import tomllib
import unicodedata
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from mrta.collisions import CONFLICT_KINDS, MODES, PAPER_CONFLICTS, Rule, rules_of
from mrta.errors import MAX_COST, MAX_STEPS, InstanceError, read_input, show
from mrta.grid import UNREACHABLE, Grid, ShortestPaths, shortest_paths
from mrta.movingai import check_size, free_mask, read_map

# the fields that Instance.variant may change: none of them shapes the grid or the shortest paths
VARIANT_FIELDS = frozenset({"battery", "robots", "fixed_cost", "distance_cost", "penalty",
                            "collision_mode"})


@dataclass(frozen=True, slots=True)
class Instance:
    """One problem: grid, depot, tasks, robots, motion and collision rules.

    Cells are 0-based (``r * width + c``); files use serial numbers (``cell + 1``).
    The field defaults are the paper's case study and the only defaults in mrta.
    """

    name: str
    width: int
    height: int
    blocked: tuple[int, ...]
    depot: int
    tasks: tuple[int, ...]
    robots: int
    battery: int
    description: str = ""
    connectivity: int = 8
    service_time: int = 2
    fixed_cost: float = 60.0
    distance_cost: float = 2.0
    allow_wait: bool = False
    conflicts: tuple[str, ...] = PAPER_CONFLICTS  # names of mrta.collisions.RULES
    penalty: float = 0.6
    collision_mode: str = "penalty"  # SPEC §2 collisions.mode: "penalty" or "forbid"
    # the rule variants (SPEC §2): SPEC's rules by default; the paper's are (true, false)
    corner_cutting: bool = False  # a diagonal needs only its target cell free
    pass_through: bool = True  # false: a robot is in a task cell only while serving it
    _cache: dict[str, Any] = field(init=False, repr=False, compare=False, hash=False)

    def __post_init__(self) -> None:
        object.__setattr__(self, "_cache", {})
        _check_values(self)
        _check_cells(self)
        _check_servable(self)

    # -- derived data, computed once per instance --------------------------------------

    @property
    def n_tasks(self) -> int:
        return len(self.tasks)

    @property
    def points(self) -> np.ndarray:
        """The depot followed by the tasks: the paper's points 0, 1..n."""
        return np.array((self.depot, *self.tasks), dtype=np.int64)

    @property
    def grid(self) -> Grid:
        if "grid" not in self._cache:
            free = np.ones(self.width * self.height, dtype=bool)
            free[list(self.blocked)] = False
            free.flags.writeable = False
            self._cache["grid"] = Grid(self.width, self.height, free, self.connectivity,
                                       corner_cutting=self.corner_cutting)
        grid: Grid = self._cache["grid"]
        return grid

    @property
    def paths(self) -> ShortestPaths:
        """Shortest distances and paths from the depot and each task (depot not passable;
        under ``pass_through = false`` no task cell passable either, except as a leg's end)."""
        if "paths" not in self._cache:
            no_pass = None if self.pass_through else np.array(self.tasks, dtype=np.int64)
            self._cache["paths"] = shortest_paths(self.grid, self.points, no_pass=no_pass)
        sp: ShortestPaths = self._cache["paths"]
        return sp

    @property
    def open_paths(self) -> ShortestPaths:
        """Shortest paths with every task cell passable (the depot still not): ``paths``
        itself under ``pass_through = true``. Under ``false`` they are a relaxation: a route
        may reach a cell past a task cell after serving it, so lower bounds on times and
        moves (the MILP's pruning, the robot lower bound) are read from these."""
        if self.pass_through:
            return self.paths
        if "open_paths" not in self._cache:
            self._cache["open_paths"] = shortest_paths(self.grid, self.points)
        sp: ShortestPaths = self._cache["open_paths"]
        return sp

    @property
    def collision_rules(self) -> tuple[Rule, ...]:
        """The collision rules counted (:mod:`mrta.collisions`), in the registry's order."""
        return rules_of(self.conflicts)

    @property
    def forbid(self) -> bool:
        """``collisions.mode = "forbid"``: a plan with a collision of a listed rule is
        infeasible and the penalty is not used (SPEC §2)."""
        return self.collision_mode == "forbid"

    def priced(self, penalty: float) -> Instance:
        """The same problem with collisions allowed at ``penalty`` each (mode "penalty"): the
        planners' view, where a collision priced above every detour is avoided wherever it
        can be (:mod:`mrta.paths.free`)."""
        return self.variant(collision_mode="penalty", penalty=penalty)

    def variant(self, **changes: Any) -> Instance:
        """The same instance with ``changes`` to fields the derived data (grid, shortest paths)
        do not depend on (:data:`VARIANT_FIELDS`: the battery, the fleet, the costs, the
        collision mode), sharing those data instead of computing them again. The values are
        checked as a file's are; the cells need no check again."""
        wrong = sorted(set(changes) - VARIANT_FIELDS)
        if wrong:
            raise ValueError(f"internal: a variant changes only {sorted(VARIANT_FIELDS)}, "
                             f"not {wrong}")
        twin = object.__new__(Instance)  # not through __init__: its cell checks hold for self
        for f in dataclasses.fields(self):
            object.__setattr__(twin, f.name, changes.get(f.name, getattr(self, f.name)))
        _check_values(twin)
        if "battery" in changes:
            _check_servable(twin)
        return twin

    def serial(self, cell: int) -> int:
        """The paper's serial number of a 0-based cell."""
        return int(cell) + 1

    def robots_lower_bound(self) -> int:
        """A simple lower bound on the robots any feasible solution uses.

        A robot serving m tasks enters each task cell by a move and stays s steps there, and
        makes one more move back onto the depot: its route takes at least m(s+1)+1 steps.
        Tasks that cannot share a route (depot-i-j-depot or depot-j-i-depot, with service,
        exceeds the battery) need a robot each, so a set of pairwise incompatible tasks found
        greedily bounds the count too. The pair times are read from ``open_paths``: under
        ``pass_through = false`` a route through i, k, j may be shorter than one through i, j.
        """
        n, s, b = self.n_tasks, self.service_time, self.battery
        by_time = -(-n * (s + 1) // max(b - 1, 1))  # exact ceil: no float on large counts
        return max(1, by_time, len(self.incompatible_tasks()))

    def incompatible_tasks(self) -> list[int]:
        """Task points (1..n) no two of which fit one route within the battery (each pair's
        time, depot-i-j-depot or depot-j-i-depot with service, exceeds it), found greedily
        from the farthest round trip in: each needs a robot of its own."""
        n, s, b = self.n_tasks, self.service_time, self.battery
        d = self.open_paths.matrix
        clique: list[int] = []
        order = sorted(range(1, n + 1), key=lambda i: -(d[0, i] + d[i, 0]))
        for i in order:
            if all(_pair_time(d, i, j, s) > b for j in clique):
                clique.append(i)
        return clique

    def content_hash(self) -> str:
        """A hash of everything that defines the problem (not of the file's layout)."""
        return hashlib.sha256(self.to_toml().encode()).hexdigest()[:16]

    # -- writing -----------------------------------------------------------------------

    def to_toml(self) -> str:
        """The instance as TOML; ``read_instance`` of it gives an equal instance."""

        def s(text: str) -> str:
            # JSON's escapes are TOML's, but JSON leaves DEL (and C1 controls) raw, which a
            # TOML basic string may not hold.
            return "".join(ch if unicodedata.category(ch) != "Cc" else f"\\u{ord(ch):04x}"
                           for ch in json.dumps(text, ensure_ascii=False))

        def num(x: float) -> str:
            return repr(float(x))

        def flag(x: bool) -> str:
            return "true" if x else "false"

        lines = [f"name = {s(self.name)}", f"description = {s(self.description)}", "",
                 "[grid]", f"width = {self.width}", f"height = {self.height}",
                 f"connectivity = {self.connectivity}"]
        if self.blocked:
            free = self.grid.free.reshape(self.height, self.width)
            lines.append("rows = [")
            lines += [f'  "{"".join("." if f else "@" for f in row)}",' for row in free]
            lines.append("]")
        else:
            lines.append("blocked = []")
        serials = ", ".join(str(self.serial(t)) for t in self.tasks)
        conflicts = ", ".join(s(c) for c in self.conflicts)
        # The rule variants are written only where they differ from SPEC's default, so an
        # instance without them keeps the text (and content_hash) it had before they existed.
        lines += [
            "", "[depot]", f"cell = {self.serial(self.depot)}",
            "", "[tasks]", f"cells = [{serials}]", f"service_time = {self.service_time}",
            *([] if self.pass_through else ["pass_through = false"]),
            "", "[robots]", f"count = {self.robots}", f"battery = {self.battery}",
            f"fixed_cost = {num(self.fixed_cost)}", f"distance_cost = {num(self.distance_cost)}",
            "", "[motion]", f"allow_wait = {flag(self.allow_wait)}",
            *(["corner_cutting = true"] if self.corner_cutting else []),
            "", "[collisions]", f"conflicts = [{conflicts}]", f"penalty = {num(self.penalty)}",
            *([f"mode = {s(self.collision_mode)}"] if self.forbid else []),
        ]
        return "\n".join(lines) + "\n"

    def write(self, path: str | Path) -> None:
        Path(path).write_text(self.to_toml(), encoding="utf-8")


def _pair_time(d: np.ndarray, i: int, j: int, s: int) -> int:
    """Shortest time of a route serving exactly tasks i and j (points), in the better order."""
    # Python ints: numpy int64 arithmetic with a large service time would overflow.
    one = int(d[0, i]) + int(d[i, j]) + int(d[j, 0])
    other = int(d[0, j]) + int(d[j, i]) + int(d[i, 0])
    return min(one, other) + 2 * int(s)


# -- checks shared by files and code that builds instances directly --------------------


def _is_int(x: object) -> bool:
    return isinstance(x, int | np.integer) and not isinstance(x, bool)


def _is_number(x: object) -> bool:
    return (_is_int(x) or isinstance(x, float | np.floating)) and not isinstance(x, bool)


def _check_values(inst: Instance) -> None:
    def need(ok: bool, fld: str, rule: str) -> None:
        if not ok:
            raise InstanceError(rule, field=fld)

    need(isinstance(inst.name, str) and inst.name != "", "name", "expected a non-empty string")
    control = next((ch for ch in inst.name if unicodedata.category(ch) == "Cc"), None)
    need(control is None, "name", f"expected no control characters, got {control!r} in "
         f"{show(inst.name)}")
    need(isinstance(inst.description, str), "description", "expected a string")
    for fld, value in (("grid.width", inst.width), ("grid.height", inst.height)):
        need(_is_int(value) and value > 0, fld, f"expected a positive integer, got {show(value)}")
    check_size(int(inst.width), int(inst.height), "grid")
    for fld, value in (("robots.count", inst.robots), ("robots.battery", inst.battery)):
        need(_is_int(value) and value > 0, fld, f"expected a positive integer, got {show(value)}")
        need(value <= MAX_STEPS, fld, f"{show(value)} is more than the limit of {MAX_STEPS:,}")
    need(inst.connectivity in (4, 8) and _is_int(inst.connectivity), "grid.connectivity",
         f"expected 4 or 8, got {show(inst.connectivity)}")
    need(_is_int(inst.service_time) and inst.service_time >= 0, "tasks.service_time",
         f"expected a non-negative integer, got {show(inst.service_time)}")
    need(inst.service_time <= MAX_STEPS, "tasks.service_time",
         f"{show(inst.service_time)} is more than the limit of {MAX_STEPS:,}")
    for fld, number in (("robots.fixed_cost", inst.fixed_cost),
                        ("robots.distance_cost", inst.distance_cost),
                        ("collisions.penalty", inst.penalty)):
        need(_is_number(number) and math.isfinite(number) and number >= 0, fld,
             f"expected a finite non-negative number, got {show(number)}")
        need(number <= MAX_COST, fld, f"{number:g} is more than the limit of {MAX_COST:g} "
             "(so that every plan's total cost is finite)")
    for fld, flag in (("motion.allow_wait", inst.allow_wait),
                      ("motion.corner_cutting", inst.corner_cutting),
                      ("tasks.pass_through", inst.pass_through)):
        need(isinstance(flag, bool), fld, f"expected true or false, got {show(flag)}")
    for c in inst.conflicts:
        need(c in CONFLICT_KINDS, "collisions.conflicts",
             f"unknown conflict kind {show(c)}: expected a list drawn from "
             f"{list(CONFLICT_KINDS)}")
    need(len(set(inst.conflicts)) == len(inst.conflicts), "collisions.conflicts",
         "a conflict kind is listed twice")
    need(inst.collision_mode in MODES, "collisions.mode",
         f"expected one of {', '.join(repr(m) for m in MODES)}, got {show(inst.collision_mode)}")
    need(len(inst.tasks) > 0, "tasks.cells", "expected at least one task")


def _check_cells(inst: Instance) -> None:
    size = inst.width * inst.height
    for k, cell in enumerate(inst.blocked):
        if not (_is_int(cell) and 0 <= cell < size):
            raise InstanceError(f"cell {show(cell)} is outside the {inst.width}x{inst.height} "
                                "grid", field=f"grid.blocked[{k}]")
    blocked = set(inst.blocked)

    def check(cell: int, fld: str) -> None:
        if not (_is_int(cell) and 0 <= cell < size):
            raise InstanceError(f"cell {show(cell)} is outside the {inst.width}x{inst.height} "
                                "grid", field=fld)
        if cell in blocked:
            raise InstanceError(f"cell {cell + 1} (serial) is blocked; it must be free",
                                field=fld)

    check(inst.depot, "depot.cell")
    seen: dict[int, int] = {}
    for k, cell in enumerate(inst.tasks):
        check(cell, f"tasks.cells[{k}]")
        if cell == inst.depot:
            raise InstanceError(f"cell {cell + 1} is the depot; a task must be another cell",
                                field=f"tasks.cells[{k}]")
        if cell in seen:
            raise InstanceError(f"cell {cell + 1} is listed twice (also at index {seen[cell]})",
                                field=f"tasks.cells[{k}]")
        seen[cell] = k


def _check_servable(inst: Instance) -> None:
    d = inst.paths.matrix
    for k, cell in enumerate(inst.tasks, start=1):
        if d[0, k] == UNREACHABLE:
            avoiding = "" if inst.pass_through else (
                " without passing through another task cell (tasks.pass_through = false)")
            raise InstanceError(f"task cell {cell + 1} cannot be reached from the depot "
                                f"{inst.depot + 1}{avoiding}", field=f"tasks.cells[{k - 1}]")
        need = int(d[0, k]) + int(inst.service_time) + int(d[k, 0])
        if need > inst.battery:
            raise InstanceError(
                f"task cell {cell + 1} cannot be served and returned within the battery: "
                f"it needs {need} steps (out {d[0, k]}, service {inst.service_time}, back "
                f"{d[k, 0]}) but robots.battery is {inst.battery}", field=f"tasks.cells[{k - 1}]")
    lb = inst.robots_lower_bound()
    if lb > inst.robots:
        raise InstanceError(f"at least {lb} robots are needed to serve every task within the "
                            f"battery, but only {inst.robots} are available", field="robots.count")


# -- reading ---------------------------------------------------------------------------

_SECTIONS: dict[str, dict[str, str]] = {
    # section -> {key: Instance field}; "" is the top level
    "": {"name": "name", "description": "description"},
    "grid": {"width": "width", "height": "height", "connectivity": "connectivity",
             "blocked": "", "rows": "", "map": ""},
    "depot": {"cell": "depot"},
    "tasks": {"cells": "tasks", "service_time": "service_time", "pass_through": "pass_through"},
    "robots": {"count": "robots", "battery": "battery", "fixed_cost": "fixed_cost",
               "distance_cost": "distance_cost"},
    "motion": {"allow_wait": "allow_wait", "corner_cutting": "corner_cutting"},
    "collisions": {"conflicts": "conflicts", "penalty": "penalty", "mode": "collision_mode"},
}
_REQUIRED_SECTIONS = ("grid", "depot", "tasks", "robots")
_REQUIRED_KEYS = {"depot": ("cell",), "tasks": ("cells",), "robots": ("count", "battery")}
_TYPES: dict[str, tuple[str, Any]] = {
    "name": ("a string", str), "description": ("a string", str),
    "width": ("an integer", int), "height": ("an integer", int),
    "connectivity": ("an integer", int), "service_time": ("an integer", int),
    "robots": ("an integer", int), "battery": ("an integer", int),
    "fixed_cost": ("a number", (int, float)), "distance_cost": ("a number", (int, float)),
    "penalty": ("a number", (int, float)), "allow_wait": ("true or false", bool),
    "corner_cutting": ("true or false", bool), "pass_through": ("true or false", bool),
    "collision_mode": ("a string", str),
}


def read_instance(path: str | Path) -> Instance:
    """Read and validate an instance file (SPEC §3).

    Raises
    ------
    InstanceError
        naming the file, the field and the rule broken; or, when ``path`` is no path at all
        (None, a number), what was expected.
    """
    try:
        path = Path(path)  # a str or an os.PathLike of str: Path() refuses the rest
    except TypeError:
        raise InstanceError(f"expected a path to an instance file, got {show(path)}") from None
    raw = read_input(path, lambda reason: InstanceError(reason, file=str(path)))
    try:
        data = tomllib.loads(raw.decode("utf-8"))
    except UnicodeDecodeError:
        raise InstanceError("not a UTF-8 text file", file=str(path)) from None
    except tomllib.TOMLDecodeError as exc:
        raise InstanceError(f"not valid TOML: {exc}", file=str(path)) from None
    except RecursionError:  # tomllib recurses once per level of nested arrays or tables
        raise InstanceError("arrays or tables nested too deeply to read (an instance needs "
                            "at most two levels)", file=str(path)) from None
    except ValueError as exc:  # e.g. an integer of more than 4300 digits
        raise InstanceError(f"not valid TOML: {exc}", file=str(path)) from None
    try:
        return instance_from_dict(data, base_dir=path.parent, default_name=path.stem)
    except InstanceError as exc:
        raise exc.in_file(str(path)) from None


def instance_from_dict(data: dict[str, Any], *, base_dir: Path | None = None,
                       default_name: str = "instance") -> Instance:
    """Build an ``Instance`` from parsed TOML (the stages of ``read_instance`` after parsing)."""
    values: dict[str, Any] = {}
    for key in data:
        if key not in _SECTIONS[""] and key not in _SECTIONS:
            raise InstanceError(f"unknown field; expected one of "
                                f"{sorted(set(_SECTIONS) - {''} | set(_SECTIONS['']))}", field=key)
    for section in _REQUIRED_SECTIONS:
        if section not in data:
            raise InstanceError("missing section", field=f"[{section}]")
    for section, keys in _SECTIONS.items():
        table = data if section == "" else data.get(section, {})
        if section and not isinstance(table, dict):
            raise InstanceError("expected a table", field=section)
        for key, value in table.items():
            if section == "" and key in _SECTIONS:
                continue
            fld = f"{section}.{key}" if section else key
            if key not in keys:
                raise InstanceError(f"unknown field; expected one of {sorted(keys)}", field=fld)
            target = keys[key]
            if target in _TYPES:
                what, typ = _TYPES[target]
                if not isinstance(value, typ) or (typ is not bool and isinstance(value, bool)):
                    raise InstanceError(f"expected {what}, got {show(value)}", field=fld)
                values[target] = _float(value, fld) if what == "a number" else value
        for key in _REQUIRED_KEYS.get(section, ()):
            if key not in table:
                raise InstanceError("missing field", field=f"{section}.{key}")
    grid = data["grid"]
    width, height, blocked = _read_obstacles(grid, values, base_dir or Path("."))
    values["width"], values["height"], values["blocked"] = width, height, blocked
    values["depot"] = _read_cell(data["depot"]["cell"], width, height, "depot.cell")
    cells = data["tasks"]["cells"]
    if not isinstance(cells, list):
        raise InstanceError(f"expected a list of cells, got {show(cells)}", field="tasks.cells")
    values["tasks"] = tuple(_read_cell(c, width, height, f"tasks.cells[{k}]")
                            for k, c in enumerate(cells))
    if "collisions" in data and "conflicts" in data["collisions"]:
        conflicts = data["collisions"]["conflicts"]
        if not (isinstance(conflicts, list) and all(isinstance(c, str) for c in conflicts)):
            raise InstanceError(f"expected a list of strings, got {show(conflicts)}",
                                field="collisions.conflicts")
        values["conflicts"] = tuple(conflicts)
    values.setdefault("name", default_name)
    return Instance(**values)


def _read_obstacles(grid: dict[str, Any], values: dict[str, Any],
                    base_dir: Path) -> tuple[int, int, tuple[int, ...]]:
    forms = [k for k in ("blocked", "rows", "map") if k in grid]
    if len(forms) != 1:
        raise InstanceError(f"exactly one of blocked, rows, map must give the obstacles; "
                            f"found {forms or 'none'}", field="grid")
    form = forms[0]
    if form == "blocked":
        for key in ("width", "height"):
            if key not in values:
                raise InstanceError("missing field (required with grid.blocked)",
                                    field=f"grid.{key}")
        w, h = values["width"], values["height"]
        if not (w > 0 and h > 0):
            raise InstanceError(f"expected a positive grid size, got {show(w)} x {show(h)}",
                                field="grid.width" if w <= 0 else "grid.height")
        check_size(w, h, "grid")
        items = grid["blocked"]
        if not isinstance(items, list):
            raise InstanceError(f"expected a list of cells, got {show(items)}",
                                field="grid.blocked")
        blocked = {_read_cell(c, w, h, f"grid.blocked[{k}]") for k, c in enumerate(items)}
        return w, h, tuple(sorted(blocked))
    if form == "rows":
        rows = grid["rows"]
        if not (isinstance(rows, list) and rows and all(isinstance(r, str) for r in rows)):
            raise InstanceError("expected a non-empty list of strings", field="grid.rows")
        lengths = {len(r) for r in rows}
        if len(lengths) != 1:
            k = next(k for k, r in enumerate(rows) if len(r) != len(rows[0]))
            raise InstanceError(f"rows must have equal length: row 0 has {len(rows[0])} "
                                f"characters, row {k} has {len(rows[k])}", field="grid.rows")
        check_size(len(rows[0]), len(rows), "grid.rows")
        for k, r in enumerate(rows):
            bad = set(r) - {".", "@"}
            if bad:
                raise InstanceError(f"row {k} has {show(sorted(bad))}; use '.' (free) and '@' "
                                    "(blocked)", field="grid.rows")
        free = free_mask(rows, frozenset("."))
    else:
        ref = grid["map"]
        if not isinstance(ref, str):
            raise InstanceError(f"expected a path string, got {show(ref)}", field="grid.map")
        free = read_map(base_dir / ref)
    h, w = free.shape
    for key, size in (("width", w), ("height", h)):
        if key in values and values[key] != size:
            verb = "gives" if form == "map" else "give"  # the map; the rows
            raise InstanceError(f"says {show(values[key])} but the {form} {verb} {size}",
                                field=f"grid.{key}")
    return w, h, tuple(int(c) for c in np.flatnonzero(~free.ravel()))


def _read_cell(value: Any, width: int, height: int, fld: str) -> int:
    """A cell given as a serial number (1-based) or an ``[r, c]`` pair, as a 0-based cell."""
    if isinstance(value, int) and not isinstance(value, bool):
        if not 1 <= value <= width * height:
            raise InstanceError(f"serial number {show(value)} is outside the {width}x{height} grid "
                                f"(expected 1..{width * height})", field=fld)
        return value - 1
    if (isinstance(value, list) and len(value) == 2
            and all(isinstance(v, int) and not isinstance(v, bool) for v in value)):
        r, c = value
        if not (0 <= r < height and 0 <= c < width):
            raise InstanceError(f"[r, c] = {show(value)} is outside the {width}x{height} grid "
                                f"(rows 0..{height - 1}, columns 0..{width - 1})", field=fld)
        return int(r * width + c)
    raise InstanceError(f"expected a serial number or an [r, c] pair, got {show(value)}",
                        field=fld)


def _float(value: int | float, fld: str) -> float:
    try:
        return float(value)
    except OverflowError:  # a TOML integer beyond the float range
        raise InstanceError(f"{show(value)} is more than the limit of {MAX_COST:g}",
                            field=fld) from None


def replace(instance: Instance, **changes: Any) -> Instance:
    """A validated variant of an instance (``dataclasses.replace``, re-checked)."""
    return dataclasses.replace(instance, **changes)
