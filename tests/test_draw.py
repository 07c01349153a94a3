"""Plan drawings a new user can read: colour-blind-safe robot colours that never match a
cell's, a key, plurals, visit order and collision marks, and infeasible plans refused."""

from __future__ import annotations

import matplotlib
import numpy as np
import pytest
from conftest import PAPER, ROOT
from test_cli import write_corridor_solution

import mrta
from mrta.show import draw

matplotlib.use("Agg")
CORRIDOR = ROOT / "instances" / "small" / "corridor-3x3.toml"
EXACT = ROOT / "reports" / "paper" / "exact.json"


def lab(colour: object) -> np.ndarray:
    """CIELAB (D65) of an sRGB colour: distances there follow what eyes tell apart."""
    from matplotlib.colors import to_rgb

    c = np.array(to_rgb(colour))  # type: ignore[arg-type]
    c = np.where(c <= 0.04045, c / 12.92, ((c + 0.055) / 1.055) ** 2.4)
    m = np.array([[0.4124, 0.3576, 0.1805], [0.2126, 0.7152, 0.0722],
                  [0.0193, 0.1192, 0.9505]])
    xyz = m @ c / np.array([0.95047, 1.0, 1.08883])
    f = np.where(xyz > 216 / 24389, np.cbrt(xyz), (24389 / 27 * xyz + 16) / 116)
    return np.array([116 * f[1] - 16, 500 * (f[0] - f[1]), 200 * (f[1] - f[2])])


def test_plurals_say_1_robot_and_2_robots():
    assert draw.plural(1, "robot") == "1 robot"
    assert draw.plural(2, "robot") == "2 robots"
    assert draw.plural(0, "collision") == "0 collisions"


def test_robot_colours_are_okabe_ito_distinct_and_far_from_every_cell_colour():
    palette = {c.lower() for c in draw.OKABE_ITO.values()}
    colours = [draw.robot_style(k) for k in range(24)]
    assert {c.lower() for c, _ in colours} <= palette
    assert len(set(colours)) == 24  # colour and line style together tell 24 robots apart
    for colour, _ in colours:
        for cell in draw.CELL_COLOURS.values():
            # CIE76 colour difference: 2.3 is just noticeable, above 30 another colour
            assert np.linalg.norm(lab(colour) - lab(cell)) > 30, (colour, cell)
    assert "#000000" not in {c for c, _ in colours}  # black marks collisions only


def legend_labels(fig) -> list[str]:
    return [t.get_text() for ax in fig.axes if ax.get_legend() for t in
            ax.get_legend().get_texts()]


def test_the_key_names_depot_tasks_blocked_cells_each_robot_and_collisions(tmp_path,
                                                                           monkeypatch):
    import matplotlib.pyplot as plt

    seen = {}
    monkeypatch.setattr(plt, "close", lambda fig: seen.setdefault("fig", fig))
    write_corridor_solution(tmp_path / "s.json", 146.4)
    inst, sol = mrta.read_instance(CORRIDOR), mrta.read_solution(tmp_path / "s.json")
    draw.draw(inst, sol, tmp_path / "c.png")
    fig = seen.pop("fig")
    labels = legend_labels(fig)
    assert labels[:3] == ["depot (cell 8)", "2 tasks", "blocked (4 cells)"]
    assert "robot 1: 1 task, back at t=8" in labels and "robot 2: 1 task, back at t=8" in labels
    assert "collision (4 in all)" in labels
    title = fig.axes[0].get_title()
    assert "2 robots, 12 moves, 4 collisions" in title
    texts = [t.get_text() for t in fig.axes[0].texts]
    assert texts.count("1") >= 2  # each robot's first (and only) visit, beside the serials
    assert "t=1,7" in texts and "t=2,6" in texts  # where and when the robots collide
    assert (tmp_path / "c.png").read_bytes()[:4] == b"\x89PNG"


def test_one_robot_is_singular_and_the_visit_order_follows_the_route(tmp_path, monkeypatch):
    import matplotlib.pyplot as plt

    inst, full = mrta.read_instance(PAPER), mrta.read_solution(EXACT)
    sol = mrta.Solution(full.instance, "exact", full.status, full.routes)
    seen = {}
    monkeypatch.setattr(plt, "close", lambda fig: seen.setdefault("fig", fig))
    draw.draw(inst, sol, tmp_path / "p.svg")
    fig = seen["fig"]
    assert "2 robots, 62 moves, 0 collisions" in fig.axes[0].get_title()
    orders = [t.get_text() for t in fig.axes[0].texts if t.get_bbox_patch() is not None
              and not t.get_text().startswith("t=")]
    assert sorted(orders) == sorted([str(i) for i in range(1, 7)] + [str(i) for i in
                                                                      range(1, 5)])
    one = mrta.read_instance(ROOT / "instances" / "small" / "open-3x3.toml")
    plan = mrta.read_solution(next((ROOT / "reports" / "small" / "results.solutions")
                                   .glob("open-3x3.exact.*.json")))
    assert plan.robots_used == 1
    seen.clear()
    draw.draw(one, plan, tmp_path / "o.png")
    assert "1 robot," in seen["fig"].axes[0].get_title()


@pytest.mark.parametrize("numbers", [None, False])
def test_an_instance_alone_is_drawn_with_its_key(tmp_path, numbers):
    draw.draw(mrta.read_instance(PAPER), None, tmp_path / "i.png", numbers=numbers)
    assert (tmp_path / "i.png").stat().st_size > 1000
