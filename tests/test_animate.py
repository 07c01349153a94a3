"""The plan as a movie: one frame per time step (or as capped), collisions marked at the step
they happen, the running cost ending at the validator's cost, the per-step table, and the
animate/steps commands as a user runs them."""

from __future__ import annotations

import csv
import io
import subprocess
import sys
from pathlib import Path

import pytest
from conftest import PAPER, ROOT
from test_cli import write_corridor_solution

import mrta
from mrta.errors import MrtaError
from mrta.show import animate, timeline

CORRIDOR = ROOT / "instances" / "small" / "corridor-3x3.toml"
EXACT = ROOT / "reports" / "paper" / "exact.json"

# A row of four cells, depot at the left end; robot 2 waits at the depot, then meets robot 1
# head-on: they swap cells 2 and 3 between t = 4 and t = 5.
LINE = """
name = "line-4"
[grid]
width = 4
height = 1
connectivity = 4
blocked = []
[depot]
cell = 1
[tasks]
cells = [4, 3]
service_time = 0
[robots]
count = 2
battery = 10
[motion]
allow_wait = true
[collisions]
conflicts = ["vertex", "swap"]
penalty = 5.0
"""
LINE_ROUTES = [((3,), (0, 1, 2, 3, 2, 1, 0)), ((2,), (0, 0, 0, 0, 1, 2, 1, 0))]


@pytest.fixture(scope="module")
def corridor(tmp_path_factory: pytest.TempPathFactory) -> tuple[mrta.Instance, mrta.Solution]:
    path = tmp_path_factory.mktemp("plan") / "corridor.json"
    write_corridor_solution(path, 146.4)
    return mrta.read_instance(CORRIDOR), mrta.read_solution(path)


@pytest.fixture(scope="module")
def line(tmp_path_factory: pytest.TempPathFactory) -> tuple[mrta.Instance, mrta.Solution]:
    folder = tmp_path_factory.mktemp("line")
    (folder / "line.toml").write_text(LINE)
    inst = mrta.read_instance(folder / "line.toml")
    sol = mrta.Solution("line-4", "hand", mrta.Status.FEASIBLE,
                        [mrta.Route(t, p) for t, p in LINE_ROUTES])
    return inst, sol


def test_the_paper_plan_has_one_frame_per_time_step_or_as_capped():
    inst, sol = mrta.read_instance(PAPER), mrta.read_solution(EXACT)
    tl = timeline.timeline(inst, sol)
    last = max(len(r.path) for r in sol.routes) - 1
    assert tl.horizon == last + 1 == 60
    assert animate.frame_steps(tl.horizon, 500) == list(range(60))
    capped = animate.frame_steps(tl.horizon, 10)
    assert len(capped) == 10 and capped[0] == 0 and capped[-1] == last
    assert capped == sorted(set(capped))


def test_the_paper_plan_serves_every_task_once_in_each_routes_order():
    inst, sol = mrta.read_instance(PAPER), mrta.read_solution(EXACT)
    tl = timeline.timeline(inst, sol)
    assert sorted(v.task for v in tl.visits) == sorted(inst.tasks)
    for k, route in enumerate(sol.routes):
        mine = [v for v in tl.visits if v.robot == k]
        assert [v.task for v in mine] == list(route.tasks)
        assert [v.order for v in mine] == list(range(1, len(route.tasks) + 1))
        assert all(v.done - v.arrive == inst.service_time for v in mine)
    assert tl.collision_list == [] and tl.cost[-1] == mrta.validate(inst, sol).cost == 244


def test_a_collision_in_a_crafted_corridor_plan_is_marked_at_its_step(corridor):
    """Both robots walk the one-cell corridor together: vertex collisions at cells 5 and 2
    going out (t = 1, 2) and coming back (t = 6, 7), each in the frame of its step only."""
    inst, sol = corridor
    tl = timeline.timeline(inst, sol)
    marked = {}
    for t in animate.frame_steps(tl.horizon, 500):
        f = animate.frame(tl, t, t - 1)
        marked[t] = [(c.kind, c.cells[0] + 1, c.robots) for c in f.new_collisions]
        assert len(f.old_collisions) == sum(1 for c in tl.collision_list if c.step < t)
    assert marked == {0: [], 1: [("vertex", 5, (0, 1))], 2: [("vertex", 2, (0, 1))], 3: [],
                      4: [], 5: [], 6: [("vertex", 2, (0, 1))], 7: [("vertex", 5, (0, 1))],
                      8: []}
    assert "vertex collision at t=6, cell 2, robots 1 and 2" in animate.collision_text(
        animate.frame(tl, 6, 5), inst.width)


def test_the_running_cost_counts_robots_out_moves_and_collisions_so_far(corridor):
    inst, sol = corridor
    tl = timeline.timeline(inst, sol)
    assert list(tl.left) == [0] + [2] * 8
    assert list(tl.moves) == [0, 2, 4, 6, 6, 6, 8, 10, 12]
    assert list(tl.collisions) == [0, 1, 2, 2, 2, 2, 3, 4, 4]
    assert tl.cost[1] == pytest.approx(2 * 60 + 2 * 2 + 0.6)
    assert tl.cost[-1] == pytest.approx(mrta.validate(inst, sol).cost) == pytest.approx(146.4)
    f = animate.frame(tl, 4)
    assert f.doing == ("serves task 1 (1 of 2)", "serves task 3 (1 of 2)")
    assert set(f.served) == set() and set(animate.frame(tl, 5).served) == {0, 2}
    assert "2 robots out x 60 + 6 moves x 2 + 2 collisions x 0.6" in animate.cost_text(tl, f)


def test_a_swap_is_marked_at_the_step_it_completes_and_in_the_next_drawn_frame(line):
    inst, sol = line
    assert mrta.validate(inst, sol).feasible
    tl = timeline.timeline(inst, sol)
    assert [(c.step, c.kind, c.cells, c.robots) for c in tl.collision_list] == [
        (5, "swap", (1, 2), (0, 1))]
    assert tl.cost[-1] == pytest.approx(mrta.validate(inst, sol).cost) == 2 * 60 + 10 * 2 + 5
    # subsampled to frames 0, 4, 7: the swap (step 5) shows in the frame of step 7
    assert animate.frame_steps(tl.horizon, 3) == [0, 4, 7]
    assert [c.step for c in animate.frame(tl, 7, since=4).new_collisions] == [5]
    assert animate.frame(tl, 4, since=0).new_collisions == ()
    assert [r["event"] for r in timeline.step_rows(tl) if r["robot"] == 2] == [
        "start", "wait", "wait", "wait", "move", "move", "move", "return"]


def test_the_step_table_has_one_row_per_robot_and_step_with_its_event(corridor):
    inst, sol = corridor
    rows = timeline.step_rows(timeline.timeline(inst, sol))
    assert list(rows[0]) == timeline.STEP_COLUMNS
    assert len(rows) == sum(len(r.path) for r in sol.routes)
    first = [(r["t"], r["cell"], r["row"], r["column"], r["event"], r["task"])
             for r in rows if r["robot"] == 1]
    assert first == [(0, 8, 2, 1, "start", ""), (1, 5, 1, 1, "move", ""),
                     (2, 2, 0, 1, "move", ""), (3, 1, 0, 0, "move", 1),
                     (4, 1, 0, 0, "serve", 1), (5, 1, 0, 0, "serve", 1),
                     (6, 2, 0, 1, "move", ""), (7, 5, 1, 1, "move", ""),
                     (8, 8, 2, 1, "return", "")]


def test_an_infeasible_plan_is_refused_with_its_first_violation(corridor, tmp_path):
    inst, sol = corridor
    bad = mrta.Solution(sol.instance, sol.method, sol.status, sol.routes, objective=100.0)
    with pytest.raises(MrtaError, match=r"not a feasible plan.*\[objective\]"):
        timeline.check_plan(inst, bad, "s.json")


def test_a_gif_has_one_frame_per_step_and_html_is_one_offline_page(corridor, tmp_path):
    from PIL import Image

    inst, sol = corridor
    assert animate.animate(inst, sol, tmp_path / "p.gif", dpi=40) == list(range(9))
    with Image.open(tmp_path / "p.gif") as im:
        assert im.n_frames == 9
    assert len(animate.animate(inst, sol, tmp_path / "p.html", max_frames=4, dpi=30)) == 4
    page = (tmp_path / "p.html").read_text()
    assert page.startswith("<!DOCTYPE html>") and 'type="range"' in page
    assert page.count("data:image/png;base64") == 4 and "http" not in page


def test_mp4_without_ffmpeg_is_one_clear_error(monkeypatch, tmp_path):
    from matplotlib import animation

    monkeypatch.setattr(animation.writers, "is_available", lambda name: False)
    with pytest.raises(MrtaError, match="MP4 needs ffmpeg"):
        animate.check_writer(tmp_path / "p.mp4")


def mrta_cli(*args: str | Path) -> subprocess.CompletedProcess[str]:
    return subprocess.run([sys.executable, "-m", "mrta", *map(str, args)], capture_output=True,
                          text=True, timeout=300)


def test_animate_and_steps_commands_write_their_files_and_refuse_bad_input(tmp_path):
    write_corridor_solution(tmp_path / "s.json", 146.4)
    out = mrta_cli("animate", CORRIDOR, tmp_path / "s.json", "--out", tmp_path / "a.gif",
                   "--max-frames", "5", "--dpi", "30")
    assert out.returncode == 0, out.stderr
    assert "more than --max-frames 5" in out.stderr and "5 frames, t = 0..8" in out.stderr
    assert (tmp_path / "a.gif").read_bytes()[:6] == b"GIF89a"
    steps = mrta_cli("steps", CORRIDOR, tmp_path / "s.json")
    assert steps.returncode == 0, steps.stderr
    table = list(csv.DictReader(io.StringIO(steps.stdout)))
    assert len(table) == 18 and table[3]["event"] == "move" and table[3]["task"] == "1"
    write_corridor_solution(tmp_path / "bad.json", 100.0)
    for command in ("animate", "steps", "draw"):
        extra = ["--out", tmp_path / ("x.gif" if command == "animate" else "x.png")] \
            if command != "steps" else []
        bad = mrta_cli(command, CORRIDOR, tmp_path / "bad.json", *extra)
        assert bad.returncode == 2 and "not a feasible plan" in bad.stderr
        assert len(bad.stderr.strip().splitlines()) == 1 and "Traceback" not in bad.stderr
