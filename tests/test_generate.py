"""mrta generate: every instance it returns can be served by its fleet (a plan built from it
passes the validator), the same seed gives the same instance, and scenarios map to the depot
and tasks the docs describe."""

from __future__ import annotations

import pytest
from conftest import shared_map

import mrta
from mrta.cli.main import main
from mrta.paths.routes import PathBook, optimal_split
from mrta.solution import Route, Solution, Status
from mrta.study.generate import MAX_DRAWS, _orders, generate_instance


def a_plan(inst: mrta.Instance) -> Solution:
    """A plan that serves every task within the fleet, along shortest legs (or fail)."""
    for order in _orders(inst):
        routes = optimal_split(inst, order)
        if len(routes) <= inst.robots:
            book = PathBook(inst)
            return Solution(inst.name, "test", Status.FEASIBLE, [
                Route(tuple(inst.tasks[j - 1] for j in r), tuple(book.path(r))) for r in routes])
    pytest.fail(f"{inst.name}: no plan fits {inst.robots} robots")


def test_the_issue_case_is_now_an_instance_its_fleet_can_serve():
    """Issue 10: this seed's first draw needs three robots; the generator redraws."""
    inst = generate_instance(size=(6, 5), blocked_ratio=0.25, tasks=5, robots=2, battery=13,
                             seed=436074)
    report = mrta.validate(inst, a_plan(inst))
    assert report.feasible, [str(v) for v in report.violations]


@pytest.mark.parametrize("seed", range(12))
def test_every_generated_instance_with_a_small_fleet_has_a_valid_plan(seed):
    try:
        inst = generate_instance(size=(6, 5), blocked_ratio=0.2, tasks=6, robots=2, battery=16,
                                 seed=seed)
    except mrta.InstanceError as exc:
        assert "no feasible instance" in str(exc) and "\n" not in str(exc)
        return
    assert mrta.validate(inst, a_plan(inst)).feasible


def test_the_same_seed_gives_the_same_instance():
    kw = dict(size=(6, 5), blocked_ratio=0.25, tasks=5, robots=2, battery=13, seed=436074)
    assert generate_instance(**kw).to_toml() == generate_instance(**kw).to_toml()  # type: ignore[arg-type]


def test_an_impossible_fleet_is_refused_in_one_line_saying_why():
    with pytest.raises(mrta.InstanceError) as info:
        generate_instance(size=(5, 5), tasks=12, robots=1, battery=12, seed=1)
    message = str(info.value)
    assert f"no feasible instance in {MAX_DRAWS} draws from seed 1" in message
    assert "robots" in message and "\n" not in message


@pytest.mark.parametrize("kw,words", [
    (dict(size=(10**9, 10**9)), "more than the limit of 33,554,432"),
    (dict(size=(4, 4), battery=10**30), "--battery: expected an integer 1..2,147,483,647"),
    (dict(size=(4, 4), service_time=2**62), "--service-time: expected an integer"),
    (dict(size=(4, 4), connectivity=6), "--connectivity: expected 4 or 8"),
    (dict(size=(4, 4), blocked_ratio=float("nan")), "--blocked-ratio"),
])
def test_impossible_arguments_are_refused_before_anything_is_built(kw, words):
    args = dict(tasks=2, robots=2, battery=20, seed=1) | kw
    with pytest.raises(mrta.InstanceError, match=words.replace("(", r"\(")):
        generate_instance(**args)  # type: ignore[arg-type]


# -- scenarios ------------------------------------------------------------------------------


def test_the_shared_scenario_gives_its_first_start_and_first_goals():
    """Row 1 of random-32-32-10-random-1.scen: start (x=11, y=6), goal (x=7, y=18)."""
    inst = generate_instance(map_path=shared_map("random-32-32-10.map"),
                             scen_path=shared_map("random-32-32-10-random-1.scen"), tasks=10,
                             robots=3, battery=200, seed=0)
    assert inst.depot == 6 * 32 + 11
    assert inst.tasks[0] == 18 * 32 + 7
    assert inst.n_tasks == 10 and len(set(inst.tasks)) == 10
    assert mrta.validate(inst, a_plan(inst)).feasible


def scenario(tmp_path, rows: list[tuple[int, int, int, int]], size: tuple[int, int] = (4, 3),
             grid: str = "....\n.@..\n....\n"):
    """A 4x3 map (one blocked cell at x=1, y=1) and a scenario of (sx, sy, gx, gy) rows."""
    (tmp_path / "m.map").write_text("type octile\nheight 3\nwidth 4\nmap\n" + grid)
    w, h = size
    lines = [f"0\tm.map\t{w}\t{h}\t{sx}\t{sy}\t{gx}\t{gy}\t1.0" for sx, sy, gx, gy in rows]
    (tmp_path / "m.scen").write_text("version 1\n" + "\n".join(lines) + "\n")
    return dict(map_path=tmp_path / "m.map", scen_path=tmp_path / "m.scen", robots=3,
                battery=30, seed=0)


def test_scenario_goals_skip_the_depot_and_repeats_in_row_order(tmp_path):
    rows = [(0, 0, 3, 0), (2, 2, 0, 0), (1, 0, 3, 0), (3, 2, 0, 2), (0, 1, 2, 0)]
    inst = generate_instance(tasks=3, **scenario(tmp_path, rows))
    assert inst.depot == 0  # the first row's start, (x=0, y=0)
    assert inst.tasks == (3, 8, 2)  # goals (3,0); (0,0) the depot; (3,0) again; (0,2); (2,0)


@pytest.mark.parametrize("rows,size,words", [
    ([(0, 0, 1, 1)], (4, 3), "line 2: the goal (x=1, y=1) is on a blocked cell of m.map"),
    ([(1, 1, 3, 0)], (4, 3), "line 2: the start (the depot) (x=1, y=1) is on a blocked cell"),
    ([(0, 0, 3, 0)], (8, 8), "line 2: says the map is 8x8 but m.map is 4x3"),
    ([(0, 0, 3, 0), (0, 0, 3, 0), (1, 0, 0, 0)], (4, 3), "has only 1 distinct goals"),
    ([(0, 0, 9, 0)], (4, 3), "line 2: the goal (x=9, y=0) is outside the 4x3 map"),
])
def test_a_bad_scenario_is_one_error(tmp_path, rows, size, words):
    with pytest.raises(mrta.InstanceError) as info:
        generate_instance(tasks=2 if "distinct" in words else 1,
                          **scenario(tmp_path, rows, size))
    assert words in str(info.value) and str(info.value).startswith("--scen: ")


def test_a_scenario_whose_goal_is_beyond_the_battery_names_the_line(tmp_path):
    kw = scenario(tmp_path, [(0, 0, 1, 0), (0, 0, 3, 2)]) | dict(battery=5)
    with pytest.raises(mrta.InstanceError, match=r"line 3: the goal \(x=3, y=2\) needs 10 steps"):
        generate_instance(tasks=2, **kw)


def test_a_scenario_needs_its_map(tmp_path):
    kw = scenario(tmp_path, [(0, 0, 3, 0)])
    kw.pop("map_path")
    with pytest.raises(mrta.InstanceError, match="give --map with --scen"):
        generate_instance(tasks=1, size=(4, 3), **kw)


def test_mrta_generate_with_a_scenario_writes_an_instance_that_reads_back(tmp_path, capsys):
    kw = scenario(tmp_path, [(0, 0, 3, 0), (0, 0, 3, 2)])
    out = tmp_path / "s.toml"
    code = main(["generate", "--map", str(kw["map_path"]), "--scen", str(kw["scen_path"]),
                 "--tasks", "2", "--robots", "1", "--battery", "30", "--seed", "0",
                 "--out", str(out)])
    assert code == 0
    inst = mrta.read_instance(out)
    assert (inst.depot, inst.tasks) == (0, (3, 11))
    assert main(["generate", "--map", str(kw["map_path"]), "--scen", str(kw["scen_path"]),
                 "--tasks", "5", "--robots", "1", "--battery", "30", "--seed", "0"]) == 2
    assert "distinct goals" in capsys.readouterr().err
