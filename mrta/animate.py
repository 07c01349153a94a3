"""A plan as a movie: what every robot does at every time step, the collisions where and when
they happen, and the running cost; drawn one frame per step (``mrta animate``) or written as a
per-step table (``mrta steps``).

:func:`timeline` reads a checked plan into arrays and events; :func:`frame` gives what one
frame shows (tested on its data, not its pixels); :func:`animate` draws the frames into a GIF
(Pillow), an MP4 (ffmpeg) or one self-contained HTML page with a slider.
"""

from __future__ import annotations

import csv
import sys
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from mrta.collisions import positions, swap_events, vertex_events
from mrta.errors import MrtaError
from mrta.instance import Instance
from mrta.solution import Solution
from mrta.validate import validate

EVENTS = ("start", "move", "wait", "serve", "return")
STEP_COLUMNS = ["robot", "t", "cell", "row", "column", "event", "task"]
TRAIL = 4  # steps of trail behind each robot in the animation
NUMBERED_CELLS = 100  # the animation writes the serial numbers of grids up to this size
STATUS_LINES = 10  # robots whose activity the animation spells out beside the grid
MAX_GRID_STEPS = 50_000_000  # robots x time steps held as one array; a plan beyond is refused


@dataclass(frozen=True, slots=True)
class Visit:
    """A task served: by which robot (0-based route index), in which place of its order
    (1, 2, ...), arriving at ``arrive`` and done at ``done = arrive + service_time``."""

    task: int
    robot: int
    order: int
    arrive: int
    done: int


@dataclass(frozen=True, slots=True)
class Collision:
    """A collision as seen at time step ``step``: a vertex collision at ``step``, or a swap
    between ``step - 1`` and ``step``; ``cells`` is (cell,) or (a, b); ``pairs`` robot pairs."""

    step: int
    kind: str
    cells: tuple[int, ...]
    robots: tuple[int, ...]
    pairs: int


@dataclass(frozen=True)
class Timeline:
    """Everything a picture of the plan needs, per robot and time step.

    ``pos[k, t]`` is route k's cell at time t (the depot after it returns); ``events[k][t]`` is
    one of :data:`EVENTS` for t < len(path k); ``moves``, ``left`` and ``collisions`` are
    cumulative per time step, and ``cost[t]`` is the running cost at t: fixed cost per robot
    that has left, distance cost per move so far, penalty per collision so far.
    """

    instance: Instance
    solution: Solution
    pos: np.ndarray
    events: list[list[str]]
    serving: list[list[int]]  # the task served (or being arrived at) at each step, else -1
    visits: list[Visit]
    collision_list: list[Collision]
    used: list[bool]
    moves: np.ndarray
    left: np.ndarray
    collisions: np.ndarray
    cost: np.ndarray

    @property
    def horizon(self) -> int:
        """Time steps in the plan: its last step + 1 (one frame each)."""
        return int(self.pos.shape[1])

    def served_by(self, t: int) -> dict[int, Visit]:
        """Tasks whose service is complete at time ``t``."""
        return {v.task: v for v in self.visits if v.done <= t}


def check_plan(instance: Instance, solution: Solution, what: str) -> None:
    """Refuse (one line) a solution the validator rejects: only a feasible plan is drawn."""
    report = validate(instance, solution)
    if not report.feasible:
        n = len(report.violations)
        raise MrtaError(f"{what} is not a feasible plan of {instance.name} ({n} violation"
                        f"{'' if n == 1 else 's'}; the first: {report.violations[0]}); "
                        "'mrta check INSTANCE SOLUTION' lists them all")


def timeline(instance: Instance, solution: Solution) -> Timeline:
    """The plan's per-step data (the solution should be feasible: see :func:`check_plan`)."""
    paths = [r.path for r in solution.routes]
    depot = instance.depot
    horizon = max((len(p) for p in paths), default=1)
    if len(paths) * horizon > MAX_GRID_STEPS:
        raise MrtaError(f"the plan has {len(paths)} routes over {horizon} time steps: too many "
                        f"to draw (at most {MAX_GRID_STEPS:,} robot-steps)")
    pos = positions(paths, depot, horizon) if paths else np.full((0, 1), depot, dtype=np.int64)
    events, serving, visits = [], [], []
    for k, route in enumerate(solution.routes):
        ev, srv, vis = _route_events(route.path, route.tasks, depot, instance.service_time, k)
        events.append(ev)
        serving.append(srv)
        visits += vis
    used = [any(c != depot for c in p) for p in paths]
    found = _collisions(instance, pos)
    steps = np.arange(horizon)
    per_step = np.zeros(horizon, dtype=np.int64)
    for c in found:
        per_step[c.step] += c.pairs
    collisions = np.cumsum(per_step)
    if len(paths):
        moved = np.zeros_like(pos, dtype=np.int64)
        moved[:, 1:] = pos[:, 1:] != pos[:, :-1]
        moves = moved.sum(axis=0).cumsum()
        away = pos != depot
        first = np.where(away.any(axis=1), away.argmax(axis=1), horizon)
        left = (first[:, None] <= steps[None, :]).sum(axis=0)
    else:
        moves = np.zeros(horizon, dtype=np.int64)
        left = np.zeros(horizon, dtype=np.int64)
    cost = (instance.fixed_cost * left + instance.distance_cost * moves
            + instance.penalty * collisions)
    return Timeline(instance, solution, pos, events, serving, visits, found, used, moves, left,
                    collisions, cost)


def _route_events(path: tuple[int, ...], tasks: tuple[int, ...], depot: int, s: int, k: int
                  ) -> tuple[list[str], list[int], list[Visit]]:
    """Events of one route, reading a service as the validator does: the first stay of at
    least ``s`` steps in a task's cell, in the order the route lists its tasks."""
    events = ["start"] + [""] * (len(path) - 1)
    serving = [-1] * len(path)
    visits: list[Visit] = []
    order = list(tasks)
    t = 0
    while t < len(path):
        cell, start = path[t], t
        while t + 1 < len(path) and path[t + 1] == cell:
            t += 1
        stays = t - start
        if start > 0:
            events[start] = "return" if cell == depot else "move"
        first_wait = start + 1
        if len(visits) < len(order) and cell == order[len(visits)] and stays >= s:
            visits.append(Visit(cell, k, len(visits) + 1, start, start + s))
            for u in range(start, start + s + 1):
                serving[u] = cell
            for u in range(start + 1, start + s + 1):
                events[u] = "serve"
            first_wait = start + s + 1
        for u in range(first_wait, t + 1):
            events[u] = "wait"
        t += 1
    return events, serving, visits


def _collisions(instance: Instance, pos: np.ndarray) -> list[Collision]:
    """The collisions the instance counts (SPEC §2), each at the step it is seen."""
    depot = instance.depot
    out: list[Collision] = []
    if instance.vertex_conflicts:
        times, cells, pairs = vertex_events(pos, depot)
        for t, c, n in zip(times, cells, pairs, strict=True):
            robots = tuple(int(k) for k in np.flatnonzero(pos[:, t] == c))
            out.append(Collision(int(t), "vertex", (int(c),), robots, int(n)))
    if instance.swap_conflicts:
        times, a, b, pairs = swap_events(pos, depot)
        for t, x, y, n in zip(times, a, b, pairs, strict=True):
            here, there = pos[:, t], pos[:, t + 1]
            crossing = np.flatnonzero(((here == x) & (there == y)) | ((here == y) & (there == x)))
            out.append(Collision(int(t) + 1, "swap", (int(x), int(y)),
                                 tuple(int(k) for k in crossing), int(n)))
    out.sort(key=lambda c: (c.step, c.kind, c.cells))
    return out


# -- the per-step table -----------------------------------------------------------------


def step_rows(tl: Timeline) -> list[dict[str, Any]]:
    """One row per used robot and time step up to its return (robots numbered from 1 in the
    solution's route order; cells as serial numbers, rows and columns 0-based)."""
    w = tl.instance.width
    rows = []
    for k, route in enumerate(tl.solution.routes):
        if not tl.used[k]:
            continue
        for t, cell in enumerate(route.path):
            r, c = divmod(cell, w)
            task = tl.serving[k][t]
            rows.append({"robot": k + 1, "t": t, "cell": cell + 1, "row": r, "column": c,
                         "event": tl.events[k][t], "task": "" if task < 0 else task + 1})
    return rows


def write_steps(tl: Timeline, out: str | Path | None) -> None:
    """Write :func:`step_rows` as CSV to ``out`` (stdout when None)."""
    rows = step_rows(tl)
    if out is None:
        writer = csv.DictWriter(sys.stdout, STEP_COLUMNS, lineterminator="\n")
        writer.writeheader()
        writer.writerows(rows)
        return
    with open(out, "w", newline="", encoding="utf-8") as f:
        writer = csv.DictWriter(f, STEP_COLUMNS, lineterminator="\n")
        writer.writeheader()
        writer.writerows(rows)


# -- frames -------------------------------------------------------------------------------


@dataclass(frozen=True)
class Frame:
    """What the frame of time step ``t`` shows. ``new_collisions`` happened since the
    previous frame (``since`` < step <= t), ``old_collisions`` before it."""

    t: int
    cells: tuple[int, ...]  # each used robot's cell (route order), the depot once back
    trails: tuple[tuple[int, ...], ...]  # each used robot's last few cells, oldest first
    robots: tuple[int, ...]  # the route index of each used robot
    served: dict[int, Visit]
    new_collisions: tuple[Collision, ...]
    old_collisions: tuple[Collision, ...]
    doing: tuple[str, ...]  # each used robot's activity in words
    left: int
    moves: int
    collisions: int
    cost: float


def frame_steps(horizon: int, max_frames: int) -> list[int]:
    """The time steps drawn: every step, or ``max_frames`` of them evenly spaced (the first
    and the last always among them)."""
    if horizon <= max_frames:
        return list(range(horizon))
    if max_frames < 2:
        return [horizon - 1]
    return sorted({int(x) for x in np.rint(np.linspace(0, horizon - 1, max_frames))})


def frame(tl: Timeline, t: int, since: int = -1) -> Frame:
    """The data of the frame at time step ``t``; ``since`` is the step of the previous frame."""
    robots = tuple(k for k, u in enumerate(tl.used) if u)
    cells = tuple(int(tl.pos[k, t]) for k in robots)
    lo = max(0, t - TRAIL)
    trails = tuple(tuple(int(c) for c in tl.pos[k, lo:t + 1]) for k in robots)
    new = tuple(c for c in tl.collision_list if since < c.step <= t)
    old = tuple(c for c in tl.collision_list if c.step <= since)
    doing = tuple(activity(tl, k, t) for k in robots)
    return Frame(t, cells, trails, robots, tl.served_by(t), new, old, doing, int(tl.left[t]),
                 int(tl.moves[t]), int(tl.collisions[t]), float(tl.cost[t]))


def activity(tl: Timeline, k: int, t: int) -> str:
    """What route k does at time t, in words."""
    path = tl.solution.routes[k].path
    if t >= len(path):
        return f"back at the depot since t={len(path) - 1}"
    event, task = tl.events[k][t], tl.serving[k][t]
    if event == "serve" or (event == "move" and task >= 0):
        visit = next(v for v in tl.visits if v.robot == k and v.task == task)
        if event == "move":
            return f"arrives at task {task + 1}"
        return f"serves task {task + 1} ({t - visit.arrive} of {visit.done - visit.arrive})"
    return {"start": "at the depot", "move": f"moves to cell {path[t] + 1}",
            "wait": f"waits at cell {path[t] + 1}", "return": "returns to the depot"}[event]


def cost_text(tl: Timeline, f: Frame) -> str:
    """The running cost of a frame, its terms spelled out."""
    inst = tl.instance
    from mrta.draw import plural

    return (f"cost so far {f.cost:g} = {plural(f.left, 'robot')} out x {inst.fixed_cost:g}"
            f" + {plural(f.moves, 'move')} x {inst.distance_cost:g}"
            f" + {plural(f.collisions, 'collision')} x {inst.penalty:g}")


def collision_text(f: Frame, width: int) -> str:
    """The frame's new collisions in words ('' when none)."""
    parts = []
    for c in f.new_collisions:
        who = " and ".join(str(k + 1) for k in c.robots)
        where = "cell " + " - ".join(str(x + 1) for x in c.cells)
        parts.append(f"{c.kind} collision at t={c.step}, {where}, robots {who}")
    if len(parts) > 2:
        parts = [*parts[:2], f"{len(parts) - 2} more"]
    return "; ".join(parts)


# -- the movie ----------------------------------------------------------------------------

FORMATS = (".gif", ".mp4", ".html")


def check_writer(out: str | Path) -> str:
    """The output's format, checked before any drawing: MP4 needs ffmpeg."""
    suffix = Path(out).suffix.lower()
    if suffix not in FORMATS:
        raise MrtaError(f"--out {out}: expected a file ending in {', '.join(FORMATS)}")
    if suffix == ".mp4":
        from matplotlib import animation

        if not animation.writers.is_available("ffmpeg"):
            raise MrtaError(f"--out {out}: MP4 needs ffmpeg, which is not installed here (not "
                            "on PATH); write plan.gif or plan.html instead, or install ffmpeg")
    return suffix


def animate(instance: Instance, solution: Solution, out: str | Path, *, fps: int = 4,
            max_frames: int = 500, dpi: float = 80.0) -> list[int]:
    """Draw the plan one frame per time step (at most ``max_frames``, evenly subsampled) into
    ``out`` (.gif, .mp4 or .html); returns the time steps drawn."""
    suffix = check_writer(out)
    tl = timeline(instance, solution)
    steps = frame_steps(tl.horizon, max_frames)
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib import animation

    from mrta import draw

    fig, ax, legend_ax = draw.plan_figure(
        instance, numbers=instance.width * instance.height <= NUMBERED_CELLS, extra_height=0.6)
    background = draw.grid_image(instance)
    image = ax.images[0]
    w = instance.width
    robots = [k for k, u in enumerate(tl.used) if u]
    colours = [draw.robot_style(k) for k in robots]
    for k, (c, ls) in zip(robots, colours, strict=True):
        rc = np.array([divmod(x, w) for x in solution.routes[k].path], dtype=float)
        ax.plot(rc[:, 1], rc[:, 0], color=c, ls=ls, lw=1.0, alpha=0.3, zorder=3)
    trails = [ax.plot([], [], color=c, lw=4, alpha=0.45, solid_capstyle="round",
                      ls=ls, zorder=4)[0] for c, ls in colours]
    dots = ax.scatter(np.zeros(len(robots)), np.zeros(len(robots)), s=draw.marker_area(instance),
                      c=[c for c, _ in colours], edgecolors="white", linewidths=1.2, zorder=6)
    label_size = max(5.0, min(10.0, 0.5 * float(np.sqrt(draw.marker_area(instance)))))
    labels = [ax.text(0, 0, str(k + 1), ha="center", va="center", color="white",
                      fontsize=label_size,
                      fontweight="bold", zorder=7) for k in robots]
    checks = {}
    for task in instance.tasks:
        tr, tc = divmod(task, w)
        checks[task] = ax.text(tc + 0.28, tr - 0.28, "", ha="center", va="center", fontsize=7,
                               color="white", fontweight="bold", zorder=3, visible=False,
                               bbox={"boxstyle": "circle,pad=0.18", "ec": "white", "lw": 0.6})
    old_marks = ax.plot([], [], "x", color="0.35", ms=7, mew=1.5, zorder=5)[0]
    new_marks = ax.plot([], [], "X", color="black", mec="white", ms=16, mew=1.5, zorder=8)[0]
    fw, fh = fig.get_size_inches()
    clock = fig.text(0.6 / fw, 0.3 / fh, "", ha="left", va="bottom", fontsize=8.5)
    alarm = fig.text(0.6 / fw, 0.06 / fh, "", ha="left", va="bottom", fontsize=8.5,
                     fontweight="bold")
    k_all = len(robots)
    offsets = [(i - (k_all - 1) / 2) * min(0.12, 0.5 / max(1, k_all)) for i in range(k_all)]
    depot_offsets = [(i - (k_all - 1) / 2) * min(0.45, 0.7 / max(1, k_all - 1))
                     for i in range(k_all)]
    draw.plan_legend(legend_ax, instance, robots, tl, animated=True)
    shown = robots[:STATUS_LINES]
    status = [legend_ax.text(0.0, 0.02 + 0.05 * (len(shown) - 1 - i), "", fontsize=8,
                             color=colours[i][0], transform=legend_ax.transAxes, ha="left",
                             va="bottom", fontweight="bold") for i in range(len(shown))]
    sol_cost = "?" if solution.objective is None else f"{solution.objective:g}"
    ax.set_title(f"{instance.name}: {solution.method} plan, cost {sol_cost}, "
                 f"{draw.plural(sum(tl.used), 'robot')}", fontsize=11)
    previous = {"t": -1}

    def update(t: int) -> list[Any]:
        f = frame(tl, t, previous["t"])
        previous["t"] = t
        img = background.copy()
        for task, v in f.served.items():
            img[divmod(task, w)] = draw.SERVED_TASK
            checks[task].set_text(str(v.order))
            checks[task].get_bbox_patch().set_facecolor(draw.robot_style(v.robot)[0])
        for task, label in checks.items():
            label.set_visible(task in f.served)
        image.set_data(img)
        xy = []
        for i, (cell, trail) in enumerate(zip(f.cells, f.trails, strict=True)):
            r, c = divmod(cell, w)
            if cell == instance.depot:  # side by side in the depot, where any number wait
                xy.append((c + depot_offsets[i], r + 0.15 * (i % 2) - 0.075))
            else:
                xy.append((c + offsets[i], r + offsets[i]))
            rc = np.array([divmod(x, w) for x in trail], dtype=float)
            trails[i].set_data(rc[:, 1] + offsets[i], rc[:, 0] + offsets[i])
            labels[i].set_position(xy[-1])
        dots.set_offsets(np.array(xy) if xy else np.zeros((0, 2)))
        old = [draw.collision_xy(c, w) for c in f.old_collisions]
        old_marks.set_data([p[1] for p in old], [p[0] for p in old])
        new = [draw.collision_xy(c, w) for c in f.new_collisions]
        new_marks.set_data([p[1] for p in new], [p[0] for p in new])
        for i, text in enumerate(status):
            text.set_text(f"robot {robots[i] + 1}: {f.doing[i]}")
        alarm.set_text(collision_text(f, w))
        clock.set_text(f"t = {t} of {tl.horizon - 1}    " + cost_text(tl, f))
        return [image, dots, old_marks, new_marks, clock, alarm, *status, *trails, *labels,
                *checks.values()]

    try:
        if suffix == ".html":
            import tempfile

            with tempfile.TemporaryDirectory() as tmp:
                page = Path(tmp) / "frames.html"
                _record(fig, update, steps, animation.HTMLWriter(
                    fps=fps, embed_frames=True, default_mode="once", embed_limit=2048.0), page, dpi)
                html = _offline(page.read_text(encoding="utf-8"))
            Path(out).write_text("<!DOCTYPE html>\n<html><head><meta charset=\"utf-8\"><title>"
                                 f"{_escape(instance.name)} plan</title></head><body>\n{html}\n"
                                 "</body></html>\n", encoding="utf-8")
        else:
            writer = (animation.PillowWriter(fps=fps) if suffix == ".gif"
                      else animation.FFMpegWriter(fps=fps))
            _record(fig, update, steps, writer, Path(out), dpi)
    finally:
        plt.close(fig)
    return steps


def _record(fig: Any, update: Any, steps: list[int], writer: Any, path: Path,
            dpi: float) -> None:
    """Draw each step once and hand it to the writer (what ``Animation.save`` and
    ``to_jshtml`` do, without drawing every frame twice)."""
    with writer.saving(fig, str(path), dpi):
        for t in steps:
            update(t)
            writer.grab_frame()


# matplotlib's player draws its buttons with Font Awesome from a CDN; plain symbols keep the
# page whole offline (each button keeps its title).
_ICONS = {"fa fa-play fa-flip-horizontal": "&#9664;", "fa fa-fast-backward": "|&#9664;&#9664;",
          "fa fa-step-backward": "|&#9664;", "fa fa-fast-forward": "&#9654;&#9654;|",
          "fa fa-step-forward": "&#9654;|", "fa fa-pause": "&#10074;&#10074;",
          "fa fa-play": "&#9654;", "fa fa-minus": "&minus;", "fa fa-plus": "+"}


def _offline(html: str) -> str:
    """The player's page without its one external resource (the icon font's style sheet)."""
    import re

    html = re.sub(r"<link[^>]*font-awesome[^>]*>", "", html)
    return re.sub(r'<i class="(fa [^"]*)"></i>',
                  lambda m: _ICONS.get(m.group(1), m.group(1).split("-")[-1]), html)


def _escape(text: str) -> str:
    return text.replace("&", "&amp;").replace("<", "&lt;").replace(">", "&gt;")
