"""The validator: a known-good solution passes with the right figures; each broken rule is named."""

from __future__ import annotations

import dataclasses
import tomllib

import pytest

import mrta
from mrta.instance import instance_from_dict
from mrta.solution import Route, Solution, Status


def serials(*cells: int) -> tuple[int, ...]:
    return tuple(c - 1 for c in cells)


def corridor_solution(**claims: object) -> Solution:
    """The corridor-3x3 optimum by hand: two robots, 12 moves, 4 vertex collisions."""
    routes = [Route(serials(1), serials(8, 5, 2, 1, 1, 1, 2, 5, 8)),
              Route(serials(3), serials(8, 5, 2, 3, 3, 3, 2, 5, 8))]
    return Solution("corridor-3x3", "hand", Status.FEASIBLE, routes, **claims)  # type: ignore[arg-type]


def test_known_good_solution_passes_with_recomputed_figures(small):
    report = mrta.validate(small["corridor-3x3"], corridor_solution(objective=146.4))
    assert report.feasible, report.violations
    assert (report.robots_used, report.distance, report.waits) == (2, 12, 0)
    assert (report.vertex_collisions, report.swap_collisions) == (4, 0)
    assert report.cost == pytest.approx(146.4)
    assert report.return_times == (8, 8)


def test_waiting_at_the_depot_first_removes_the_collisions_where_waits_are_allowed(small):
    inst = small["corridor-3x3-wait"]
    sol = corridor_solution()
    sol.routes[1] = Route(serials(3), serials(8, 8, 5, 2, 3, 3, 3, 2, 5, 8))
    report = mrta.validate(inst, sol)
    assert report.feasible and report.collision_free and report.waits == 1
    assert report.cost == 144
    assert "wait" in mrta.validate(small["corridor-3x3"], sol).kinds()


def mutate(small, route: int, path: tuple[int, ...] | None = None,
           tasks: tuple[int, ...] | None = None, name: str = "corridor-3x3", **claims: object):
    sol = corridor_solution(**claims)
    old = sol.routes[route]
    sol.routes[route] = Route(serials(*tasks) if tasks is not None else old.tasks,
                              serials(*path) if path is not None else old.path)
    return mrta.validate(small[name], sol)


BROKEN = {
    # kind: (route, new path in serials, new tasks in serials)
    "start": (0, (5, 2, 1, 1, 1, 2, 5, 8), None),
    "end": (0, (8, 5, 2, 1, 1, 1, 2, 5), None),
    "illegal_move": (0, (8, 5, 1, 1, 1, 2, 5, 8), None),  # 5 -> 1 is diagonal, 4-connected
    "blocked": (0, (8, 7, 4, 1, 1, 1, 2, 5, 8), None),
    "outside": (0, (8, 5, 2, 1, 1, 1, 2, 5, 99), None),
    "depot_midroute": (0, (8, 5, 8, 5, 2, 1, 1, 1, 2, 5, 8), None),
    "wait": (0, (8, 5, 5, 2, 1, 1, 1, 2, 5, 8), None),
    "service": (0, (8, 5, 2, 1, 1, 2, 5, 8), None),
    "battery": (0, (8, 5, 2, 1, 1, 1, 2, 1, 2, 5, 8, 5, 8), None),
    "missing_task": (1, (8, 5, 2, 1, 2, 5, 8), ()),
    "duplicate_task": (1, (8, 5, 2, 1, 1, 1, 2, 5, 8), (1,)),
    "not_a_task": (1, None, (3, 2)),
    "empty": (1, (8,), (3,)),  # lists a task but never leaves the depot
}


@pytest.mark.parametrize("kind", sorted(BROKEN))
def test_each_broken_rule_is_reported_by_kind(small, kind):
    route, path, tasks = BROKEN[kind]
    report = mutate(small, route, path, tasks)
    assert not report.feasible
    assert kind in report.kinds(), [str(v) for v in report.violations]


def test_staying_on_the_depot_after_returning_is_reported(small):
    report = mutate(small, 0, (8, 5, 2, 1, 1, 1, 2, 5, 8, 8), name="corridor-3x3-wait")
    assert "end" in report.kinds()


def test_corner_cutting_is_an_illegal_move():
    inst = instance_from_dict(tomllib.loads(
        'name = "c"\n[grid]\nwidth = 3\nheight = 3\nconnectivity = 8\nrows = ["...", ".@.", "..."]'
        '\n[depot]\ncell = 1\n[tasks]\ncells = [6]\nservice_time = 0\n[robots]\ncount = 1\n'
        'battery = 10\n'))
    ok = Solution("c", "hand", Status.FEASIBLE, [Route(serials(6), serials(1, 2, 3, 6, 3, 2, 1))])
    assert mrta.validate(inst, ok).feasible
    cut = Solution("c", "hand", Status.FEASIBLE, [Route(serials(6), serials(1, 2, 6, 3, 2, 1))])
    assert "illegal_move" in mrta.validate(inst, cut).kinds()  # 2 -> 6 passes blocked 5


def test_more_routes_than_robots(small):
    inst = dataclasses.replace(small["open-3x3"], robots=1)
    sol = Solution("open-3x3", "hand", Status.FEASIBLE, [
        Route(serials(1), serials(5, 1, 1, 1, 5)), Route(serials(9), serials(5, 9, 9, 9, 5))])
    assert "too_many_routes" in mrta.validate(inst, sol).kinds()


@pytest.mark.parametrize("claim,value", [("objective", 150.0), ("robots_used", 3),
                                         ("distance", 11), ("collisions", 0)])
def test_a_wrong_claim_is_reported(small, claim, value):
    report = mrta.validate(small["corridor-3x3"], corridor_solution(**{claim: value}))
    assert report.kinds() == {claim}


def test_swap_collisions_count_once_per_pair_and_only_when_enabled(small):
    """Two robots crossing one edge in opposite directions in the same step."""
    # 4x3 loop round blocked 6 and 7, depot 2; the robots go round in opposite directions and
    # cross the edge 10-11 between t = 5 and t = 6.
    inst = dataclasses.replace(small["swap-4x3"], battery=20)
    a = Route(serials(5, 12), serials(2, 1, 5, 5, 9, 10, 11, 12, 12, 8, 4, 3, 2))
    b = Route(serials(9), serials(2, 3, 4, 8, 12, 11, 10, 9, 9, 5, 1, 2))
    sol = Solution(inst.name, "hand", Status.FEASIBLE, [a, b])
    report = mrta.validate(inst, sol)
    assert report.feasible, report.violations
    assert (report.vertex_collisions, report.swap_collisions) == (0, 1)
    assert report.by_rule == {"vertex": 0, "swap": 1} and report.collisions == 1
    vertex_only = dataclasses.replace(inst, conflicts=("vertex",))
    assert mrta.validate(vertex_only, sol).swap_collisions == 0
    assert mrta.validate(vertex_only, sol).by_rule == {"vertex": 0, "swap": 0}


def test_three_robots_in_one_cell_are_three_collisions():
    inst = instance_from_dict(tomllib.loads(
        'name = "t"\n[grid]\nwidth = 3\nheight = 3\nconnectivity = 4\nblocked = []\n[depot]\n'
        'cell = 2\n[tasks]\ncells = [4, 6, 8]\nservice_time = 0\n[robots]\ncount = 3\n'
        'battery = 10\n'))
    sol = Solution("t", "hand", Status.FEASIBLE, [
        Route(serials(4), serials(2, 5, 4, 5, 2)), Route(serials(6), serials(2, 5, 6, 5, 2)),
        Route(serials(8), serials(2, 5, 8, 5, 2))])
    report = mrta.validate(inst, sol)
    assert report.vertex_collisions == 3 + 3  # all three at 5 at t = 1 and again at t = 3


# -- unused robots and hostile cells (issue 10) ---------------------------------------------


def test_a_depot_only_route_is_an_unused_robot_with_no_cost(small):
    """SPEC §2: a route with no tasks and the path [depot] is an unused robot: no cost, no
    violation, even beyond the fleet (corridor-3x3 has two robots, both used)."""
    sol = corridor_solution(objective=146.4, robots_used=2)
    sol.routes.append(Route((), serials(8)))
    report = mrta.validate(small["corridor-3x3"], sol)
    assert report.feasible, [str(v) for v in report.violations]
    assert report.robots_used == 2
    assert report.cost == pytest.approx(146.4)


def test_a_route_that_never_leaves_the_depot_is_not_used(small):
    """Waiting at the depot and never leaving costs no robot (and is a wait where waits are
    not allowed)."""
    sol = corridor_solution()
    sol.routes.append(Route((), serials(8, 8)))
    inst = dataclasses.replace(small["corridor-3x3-wait"], robots=3)
    report = mrta.validate(inst, sol)
    assert report.feasible and report.robots_used == 2
    assert "wait" in mrta.validate(dataclasses.replace(small["corridor-3x3"], robots=3),
                                   sol).kinds()


@pytest.mark.parametrize("cell", [10**20, 2**40, -(10**6), 2**63, -1, 1.5, True])
def test_a_cell_outside_the_grid_is_a_named_violation_not_a_crash(small, cell):
    """Solutions built in code may hold any cell: the validator names it before any array is
    built (no OverflowError in the collision count, no ValueError in a histogram)."""
    inst = dataclasses.replace(small["corridor-3x3-swap"], robots=3)
    sol = corridor_solution()
    sol.routes.append(Route((), (7, cell, 7)))  # type: ignore[arg-type]
    report = mrta.validate(inst, sol)
    assert "outside" in report.kinds()
    assert report.robots_used == 3  # it leaves the depot, to nowhere
    assert (report.vertex_collisions, report.distance) == (4, 12)  # the two good routes


@pytest.mark.parametrize("cell", ["1e20", "100000000000000000000", str(2**40), "-1000000", "0",
                                  "1.0", "true", '"5"', "null"])
def test_a_hostile_cell_in_a_solution_file_is_one_error(tmp_path, cell):
    f = tmp_path / "s.json"
    f.write_text('{"status": "feasible", "routes": [{"tasks": [], "path": [8, ' + cell
                 + ', 8]}]}')
    with pytest.raises(mrta.SolutionError) as info:
        mrta.read_solution(f)
    message = str(info.value)
    assert "routes[0].path[1]: expected a serial number" in message and "\n" not in message


@pytest.mark.parametrize("text,words", [
    ("[" * 100_000 + "]" * 100_000, "nested too deeply"),
    ('{"status": "feasible", "routes": [], "seed": 1' + "0" * 5000 + "}", "not valid JSON"),
    ('{"status": [], "routes": []}', "status: expected one of"),
    ('{"status": "feasible", "routes": [], "instance": 5}', "instance: expected str"),
    ('{"status": "feasible", "routes": [], "objective": NaN}', "finite"),
])
def test_a_hostile_solution_file_is_one_error(tmp_path, text, words):
    f = tmp_path / "s.json"
    f.write_text(text)
    with pytest.raises(mrta.SolutionError, match=words):
        mrta.read_solution(f)


def test_a_device_is_not_read_as_a_solution():
    with pytest.raises(mrta.SolutionError, match="not a regular file"):
        mrta.read_solution("/dev/zero")


def test_collisions_are_counted_from_the_paths_without_a_dense_time_grid():
    """One long route among many short ones: counts match the dense count, and huge cell
    numbers (which overflow a combined int64 key) fall back to sorting by columns."""
    from mrta.collisions import count_collisions, count_path_collisions, positions

    paths = [[0, 1, 2, 1, 0], [0, 2, 1, 2, 0], [0, 1, 1, 1, 0], [0] + [3] * 50 + [0], [0]]
    for conflicts in [("vertex",), ("vertex", "swap")]:
        dense = count_collisions(positions(paths, 0), 0, conflicts)
        assert count_path_collisions(paths, 0, conflicts) == dense
    big = [[0, 2**40, 2**40 + 1, 0], [0, 2**40 + 1, 2**40, 0], [0, 2**40, 0]]
    assert count_path_collisions(big, 0, ("vertex", "swap")) == (1, 1)
    assert count_collisions(positions(big, 0), 0, ("vertex", "swap")) == (1, 1)
