"""Loosening routes whose paths keep a collision (collisions.mode = "forbid"): a stuck route
gives up tasks until it has its slack, the others keep theirs, every task is served once, and
the plan that comes out is collision-free and valid."""

from __future__ import annotations

import dataclasses

import pytest

import mrta
from mrta.instance import instance_from_dict
from mrta.paths.loosen import (
    FIRST_SLACK,
    TURN_SHARE,
    first_caps,
    loosen,
    stuck_robots,
    tighten,
    turned,
)
from mrta.paths.plans import loosened_solution, planned_solution
from mrta.paths.routes import PathBook, nearest_neighbour_routes, route_time, routing_cost
from mrta.study.generate import generate_instance


def seven_wide(name: str, rows: list[str], depot: list[int], tasks: list[list[int]],
               robots: int, battery: int, wait: bool, conflicts: list[str]) -> mrta.Instance:
    """A forbid-mode instance on a grid seven cells wide, service 1, fixed cost 10, a move 1."""
    return instance_from_dict({
        "name": name,
        "grid": {"width": 7, "height": len(rows), "connectivity": 4, "rows": rows},
        "depot": {"cell": depot},
        "tasks": {"cells": tasks, "service_time": 1},
        "robots": {"count": robots, "battery": battery, "fixed_cost": 10, "distance_cost": 1},
        "motion": {"allow_wait": wait},
        "collisions": {"conflicts": conflicts, "mode": "forbid"},
    })


def dead_end(battery: int | None = None, robots: int = 3) -> mrta.Instance:
    """A depot with one way out, (1, 1), which the routes [[1, 2], [3]] both take at step 1
    and again on their way back, one step apart; the battery (by default) exactly the time of
    the first, so it cannot wait, and the second's one step of slack does not clear both."""
    inst = seven_wide("dead-end", ["@......", ".......", "@......"], [1, 0],
                      [[1, 2], [0, 6], [2, 6]], robots, battery or 100, wait=True,
                      conflicts=["vertex"])
    if battery is None:
        inst = dataclasses.replace(inst, battery=route_time(inst, [1, 2]))
    return inst


def settled_with_robot_0_stuck(inst: mrta.Instance, routes: list[list[int]]) -> tuple:
    """``routes`` keep a collision as planned, robot 0 is the stuck one, and
    loosened_solution settles them: (plan, the routes it serves, the validator's report)."""
    assert planned_solution(inst, routes, "test") is None
    book = PathBook(inst)
    assert stuck_robots(inst, routes, [book.path(r) for r in routes]) == [0]
    got = loosened_solution(inst, routes, "test", book)
    assert got is not None
    sol, served = got
    report = mrta.validate(inst, sol)
    assert report.feasible and report.collisions == 0, report.violations
    return sol, served, report


def test_two_routes_without_slack_through_one_exit_are_stuck_and_loosening_settles_them():
    inst = dead_end()
    routes = [[1, 2], [3]]
    assert route_time(inst, [1, 2]) == inst.battery == route_time(inst, [3]) + 1
    _, served, _ = settled_with_robot_0_stuck(inst, routes)
    assert sorted(j for r in served for j in r) == [1, 2, 3] and len(served) == 3
    assert served[1] == [3]  # the route that was not stuck is kept as it was


def test_with_no_robot_to_spare_loosening_gives_up_and_says_so():
    inst = dead_end(robots=2)
    assert loosened_solution(inst, [[1, 2], [3]], "test") is None


@pytest.mark.parametrize("seed", range(4))
def test_a_loosened_route_meets_its_battery_and_the_others_stay_within_theirs(seed):
    inst = generate_instance(tasks=14, robots=8, battery=60, seed=seed, size=(8, 8),
                             blocked_ratio=0.15, allow_wait=True)
    routes = nearest_neighbour_routes(inst)
    k = max(range(len(routes)), key=lambda i: route_time(inst, routes[i]))
    caps = first_caps(inst, routes)
    assert all(min(inst.battery, max(route_time(inst, r), inst.battery - FIRST_SLACK)) == c
               for r, c in zip(routes, caps, strict=True))
    tighten(inst, routes, caps, [k])
    slack = inst.battery - route_time(inst, routes[k])
    assert caps[k] == inst.battery - 2 * slack - FIRST_SLACK
    got = loosen(inst, routes, caps, [k])
    if got is None:  # nowhere to put its tasks within the fleet
        assert len(routes[k]) == 1 or len(routes) == inst.robots
        return
    out, after = got
    assert sorted(j for r in out for j in r) == list(range(1, inst.n_tasks + 1))
    assert len(out) == len(after) <= inst.robots and all(out)
    assert route_time(inst, out[k]) <= caps[k] or len(out[k]) == 1
    for i, r in enumerate(out):
        assert route_time(inst, r) <= inst.battery
        if i != k and (i >= len(routes) or r != routes[i]):  # it took a task: within its own
            assert route_time(inst, r) <= after[i] or len(r) == 1


def test_in_penalty_mode_the_one_attempt_has_the_whole_deadline(monkeypatch):
    """The peers call loosened_solution in both modes: under the penalty its planning keeps
    the whole time left, as planned_solution's does (a quarter of it cut its re-planning)."""
    import mrta.paths.plans as plans
    from mrta.clock import Deadline

    inst = dataclasses.replace(dead_end(), collision_mode="penalty")
    seen = []
    planned = plans._planned

    def spy(inst, routes, method, book, deadline, start=None):
        seen.append(deadline)
        return planned(inst, routes, method, book, deadline, start)

    monkeypatch.setattr(plans, "_planned", spy)
    deadline = Deadline.within(30.0)
    got = loosened_solution(inst, [[1, 2], [3]], "test", deadline=deadline)
    assert got is not None and got[0].collisions > 0  # paid for, not forbidden
    assert seen == [deadline]


def ring() -> mrta.Instance:
    """A ring one cell wide with the depot on it and no waits (a route does not pass through
    the depot, so from one side of it to the other a robot goes round): route [1, 2] has no
    slack and leaves to the left at step 1, onto the cell where route [3] serves; either way
    round, [3] meets it head on. Driven the other way, [1, 2] is on the right until [3] is
    back."""
    inst = seven_wide("ring", [".......", ".@@@@@.", "......."], [0, 3],
                      [[0, 1], [0, 5], [0, 2]], 2, 100, wait=False,
                      conflicts=["vertex", "swap"])
    return dataclasses.replace(inst, battery=route_time(inst, [1, 2]))


def test_a_stuck_route_driven_the_other_way_settles_at_the_routing_cost():
    inst = ring()
    routes = [[1, 2], [3]]
    sol, served, report = settled_with_robot_0_stuck(inst, routes)
    # turned before anything is loosened (that would move task 1 to [3]): same cost, no
    # task moved
    assert served == [[2, 1], [3]]
    assert sol.objective == pytest.approx(report.cost) == routing_cost(inst, routes)


def test_routes_are_turned_only_where_few_robots_are_stuck_and_once():
    routes = [[1, 2], [3, 4], [5], *([6 + k] for k in range(17))]  # 20 robots
    few = max(1, int(TURN_SHARE * len(routes)))
    assert turned(routes, [0, 2], set()) == [0]  # a route of one task is not turned
    assert turned(routes, [0, 1], {(2, 1)}) == [1]  # [1, 2] was turned before
    assert turned(routes, list(range(few + 1)), set()) == []  # too many stuck: loosen them


def test_the_loosening_gives_up_where_it_would_add_too_many_robots(monkeypatch):
    """Past MAX_GROWTH more robots than the routing had, the routing needs more slack than
    moving tasks can give: None, for the caller to route again."""
    import mrta.paths.plans as plans

    inst = dead_end(robots=3)
    monkeypatch.setattr(plans, "MAX_GROWTH", -0.5)  # no robot more allowed for two routes
    last: list[list[list[int]]] = []
    assert plans.loosened_solution(inst, [[1, 2], [3]], "test", last=last) is None
    assert last == []  # given up, not out of time: nothing for the caller to go on with
