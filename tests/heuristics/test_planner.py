"""The space-time planner: exact for one robot against reservations; waits and detours."""

from __future__ import annotations

import dataclasses

import pytest
from brute import brute_force

import mrta
from mrta.paths.planner import Reservations, joint_cost, plan_all, plan_route
from mrta.solution import Route, Solution, Status


def solve_paths(inst: mrta.Instance, routes: list[list[int]]) -> mrta.Report:
    paths = plan_all(inst, routes)
    sol = Solution(inst.name, "plan", Status.FEASIBLE,
                   [Route(tuple(r), tuple(p)) for r, p in zip(routes, paths, strict=True)])
    return mrta.validate(inst, sol)


@pytest.mark.parametrize("name,expect_moves,expect_collisions", [
    ("corridor-3x3", 12, 4),  # no waits: the corridor forces the collisions
    ("corridor-3x3-wait", 12, 0),  # one robot waits at the depot
    ("detour-4x4", 10, 0),  # penalty 5 > two extra moves: the detour
    ("detour-4x4-wait", 8, 0),  # the wait beats the detour
])
def test_planner_reaches_the_exhaustive_optimum_on_the_small_instances(small, name, expect_moves,
                                                                       expect_collisions):
    inst = small[name]
    report = solve_paths(inst, [[inst.tasks[0]], [inst.tasks[1]]])
    assert report.feasible, [str(v) for v in report.violations]
    assert (report.distance, report.collisions) == (expect_moves, expect_collisions)
    assert report.cost == pytest.approx(brute_force(inst)[0])


def test_one_robot_alone_takes_a_shortest_route(paper):
    path = plan_route(paper, list(paper.tasks[:3]), Reservations.of(paper, []))
    report = mrta.validate(dataclasses.replace(paper), Solution(
        paper.name, "plan", Status.FEASIBLE, [Route(tuple(paper.tasks[:3]), tuple(path))]))
    assert not {"service", "illegal_move", "wait"} & report.kinds()
    d = paper.paths.matrix
    assert report.distance == d[0, 1] + d[1, 2] + d[2, 3] + d[3, 0]


def test_replanning_never_raises_the_joint_cost(paper):
    from mrta.paths.routes import PathBook, greedy_cut

    cut = greedy_cut(paper, list(range(1, paper.n_tasks + 1)))
    routes = [[paper.tasks[j - 1] for j in r] for r in cut]
    start = [PathBook(paper).path(r) for r in cut]
    planned = plan_all(paper, routes, start)
    assert joint_cost(paper, planned) <= joint_cost(paper, start) + 1e-9


@pytest.mark.parametrize("conflicts", [(), ("vertex",), ("swap",), ("vertex", "swap")])
def test_reservations_ask_every_counted_rule(small, conflicts):
    """A path's hits against the others' reservations, as a whole and step by step, are its
    collisions with them as the validator counts them (the two robots cross edge 10-11 and
    share no cell: one swap)."""
    from mrta.paths.planner import collisions_per_robot, own_collisions

    inst = dataclasses.replace(small["swap-4x3"], battery=20, conflicts=conflicts)
    a = [c - 1 for c in (2, 1, 5, 5, 9, 10, 11, 12, 12, 8, 4, 3, 2)]
    b = [c - 1 for c in (2, 3, 4, 8, 12, 11, 10, 9, 9, 5, 1, 2)]
    others = Reservations.of(inst, [b])
    assert [r.name for r in others.rules] == [r.name for r in inst.collision_rules]
    steps = sum(others.meets(t, a[t], a[t + 1]) for t in range(len(a) - 1))
    expect = int("swap" in conflicts)
    assert own_collisions(inst, a, others) == steps == expect
    assert collisions_per_robot(inst, [a, b]) == [expect, expect]
    c = [c - 1 for c in (2, 1, 5, 5, 9, 10, 11, 11, 10, 9, 5, 1, 2)]  # with a for t = 1..6
    assert own_collisions(inst, c, Reservations.of(inst, [a])) == 6 * ("vertex" in conflicts)


def test_no_path_within_the_battery_raises(small):
    inst = small["open-3x3"]
    fits = dataclasses.replace(inst, battery=9)  # both corners: 5 moves + 4 service = 9
    assert len(plan_route(fits, list(fits.tasks), Reservations.of(fits, []))) == 10
    tight = dataclasses.replace(inst, battery=8)  # each corner alone still fits
    with pytest.raises(ValueError, match="within the battery"):
        plan_route(tight, list(tight.tasks), Reservations.of(tight, []))


@pytest.mark.parametrize("name", ["corridor-3x3-wait", "corridor-3x3", "detour-4x4-wait"])
def test_a_battery_of_a_billion_plans_the_same_paths_without_battery_sized_arrays(small, name):
    """Reservations end with the other paths, and with waits the search ends once waiting
    for every other robot to be back and driving the shortest legs would do: the plan is the
    one the small battery gives."""
    inst = small[name]
    huge = dataclasses.replace(inst, battery=10**9)
    routes = [[inst.tasks[0]], [inst.tasks[1]]]
    assert Reservations.of(huge, [[inst.depot, 4, inst.depot]]).horizon == 5
    assert joint_cost(huge, plan_all(huge, routes)) == pytest.approx(
        joint_cost(inst, plan_all(inst, routes)))


def test_a_path_search_past_its_deadline_stops_and_the_paths_so_far_stand(paper, monkeypatch):
    """plan_route raises OutOfTime once its deadline has passed; plan_all, whose re-planning
    of a robot runs out of time, returns the paths it had, every one complete."""
    from mrta.clock import Deadline, OutOfTime
    from mrta.paths import planner
    from mrta.paths.routes import PathBook, greedy_cut

    with pytest.raises(OutOfTime):
        plan_route(paper, list(paper.tasks[:3]), Reservations.of(paper, []),
                   deadline=Deadline.within(-1))
    cut = greedy_cut(paper, list(range(1, paper.n_tasks + 1)))
    routes = [[paper.tasks[j - 1] for j in r] for r in cut]
    start = [PathBook(paper).path(r) for r in cut]
    seen: list[Deadline] = []

    def late(*args: object, deadline: Deadline, **kwargs: object) -> list[int]:
        seen.append(deadline)
        raise OutOfTime

    monkeypatch.setattr(planner, "plan_route", late)
    assert planner.plan_all(paper, routes, start, deadline=Deadline.within(60)) == start
    assert len(seen) == 1 and seen[0].at is not None
