"""A plan as a movie: what every robot does at every time step, the collisions where and when
they happen, and the running cost; drawn one frame per step (``mrta animate``).

:func:`mrta.show.timeline.timeline` reads a checked plan into arrays and events; :func:`frame`
gives what one frame shows (tested on its data, not its pixels); :func:`animate` draws the
frames into a GIF (Pillow), an MP4 (ffmpeg) or one self-contained HTML page with a slider.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from mrta.errors import MrtaError
from mrta.instance import Instance
from mrta.show import draw
from mrta.show.timeline import Collision, Timeline, Visit, timeline
from mrta.solution import Solution

TRAIL = 4  # steps of trail behind each robot in the animation
NUMBERED_CELLS = 100  # the animation writes the serial numbers of grids up to this size
STATUS_LINES = 10  # robots whose activity the animation spells out beside the grid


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
    return (f"cost so far {f.cost:g} = {draw.plural(f.left, 'robot')} out x {inst.fixed_cost:g}"
            f" + {draw.plural(f.moves, 'move')} x {inst.distance_cost:g}"
            f" + {draw.plural(f.collisions, 'collision')} x {inst.penalty:g}")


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
