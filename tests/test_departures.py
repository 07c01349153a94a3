"""mrta.departures: the depot's exits bound what a collision-free plan can do, and what
it proves is checked against the exhaustive search of tests/brute.py, written apart from it."""

from __future__ import annotations

import dataclasses

import pytest
from brute import brute_force
from hypothesis import given, reject, settings
from hypothesis import strategies as st

import mrta
from mrta import departures, methods

# A T: the depot (D) at the foot of a one-cell stem, a task (T) at each end of the bar.
#   T.....T
#   ###.###
#   ###.###
#   ###D###
# Each task's round trip is 12 moves, 13 steps with its service; the two in one route take 20.
WIDTH, HEIGHT = 7, 4
BLOCKED = tuple(r * WIDTH + c for r in (1, 2, 3) for c in (0, 1, 2, 4, 5, 6))


def tee(battery: int, *, waits: bool = True, robots: int = 2) -> mrta.Instance:
    return mrta.Instance(name="tee", width=WIDTH, height=HEIGHT, blocked=BLOCKED,
                         depot=3 * WIDTH + 3, tasks=(0, WIDTH - 1), robots=robots,
                         battery=battery, connectivity=4, service_time=1, allow_wait=waits,
                         conflicts=("vertex", "swap"), collision_mode="forbid")


def test_the_tee_has_one_exit_and_two_tasks_that_need_a_robot_each():
    inst = tee(13)
    assert departures.exits(inst) == 1
    assert sorted(inst.incompatible_tasks()) == [1, 2]


def test_two_full_round_trips_through_one_exit_have_no_plan_and_every_method_says_so():
    inst = tee(13)  # each robot's route takes the whole battery: both leave at t = 0
    reason = departures.no_plan(inst)
    assert reason is not None and "1 exit cell" in reason
    assert brute_force(inst)[0] == float("inf")  # the exhaustive search agrees
    for name in ("exact", "hga", "ga"):
        sol = methods.run(name, inst, time_limit=5)
        assert sol.status == mrta.Status.INFEASIBLE and not sol.routes
        assert "no collision-free plan exists" in sol.stats["message"]


def test_a_step_of_slack_each_is_enough_and_the_argument_claims_nothing():
    inst = tee(14)  # one robot leaves a step later and comes back a step earlier
    assert departures.no_plan(inst) is None
    cost = brute_force(inst)[0]
    assert cost < float("inf")
    sol = methods.run("exact", inst, time_limit=30)
    assert sol.status == mrta.Status.OPTIMAL and sol.objective == pytest.approx(cost)


def test_without_waits_the_exits_cap_the_fleet():
    inst = tee(40, waits=False)  # both tasks fit one route now: one robot, through one exit
    assert departures.fleet_cap(inst) == 1 and inst.robots == 2
    assert departures.no_plan(inst) is None
    sol = methods.run("hga", inst, time_limit=5)
    assert sol.status.has_solution and sol.robots_used == 1
    assert sol.stats["fleet_cap"].startswith("1 ")
    narrow = tee(14, waits=False)  # two robots needed, one exit, nobody may wait on the depot
    assert "at most 1 robot" in (departures.no_plan(narrow) or "")
    assert brute_force(narrow)[0] == float("inf")


def test_penalty_mode_and_swap_only_rules_are_left_alone():
    assert departures.no_plan(dataclasses.replace(tee(13), collision_mode="penalty")) is None
    assert departures.no_plan(dataclasses.replace(tee(13), conflicts=("swap",))) is None
    assert departures.fleet_cap(dataclasses.replace(tee(14, waits=False),
                                                    conflicts=("swap",))) == 2


@st.composite
def tiny(draw: st.DrawFn) -> mrta.Instance:
    """A 4 x 3 grid, the depot in a corner (one or two exits), a few blocked cells, two
    robots, two tasks, a battery near their round trips, forbid mode."""
    w, h = 4, 3
    depot = 0
    exits = draw(st.sampled_from([[1], [w], [1, w]]))  # the corner's free neighbours
    shut = [c for c in (1, w) if c not in exits]
    rest = [c for c in range(w * h) if c not in (depot, *exits, *shut)]
    tasks = draw(st.lists(st.sampled_from(rest), min_size=2, max_size=2, unique=True))
    others = [c for c in rest if c not in tasks]
    blocked = shut + draw(st.lists(st.sampled_from(others), max_size=3, unique=True))
    try:
        return mrta.Instance(name="tiny", width=w, height=h, blocked=tuple(sorted(blocked)),
                             depot=depot, tasks=tuple(tasks), robots=2,
                             battery=draw(st.integers(5, 11)),
                             connectivity=draw(st.sampled_from([4, 8])), service_time=1,
                             allow_wait=draw(st.booleans()), conflicts=("vertex", "swap"),
                             collision_mode="forbid")
    except mrta.InstanceError:  # unreachable or unservable task: not an instance
        reject()


@settings(max_examples=60, deadline=None)
@given(tiny())
def test_what_the_exits_prove_the_exhaustive_search_confirms(inst):
    """Soundness: wherever the counting argument says no plan exists, none does; and no plan
    uses more robots than the exits allow without waits."""
    if departures.no_plan(inst) is not None:
        assert brute_force(inst)[0] == float("inf")
    elif not inst.allow_wait:
        capped = dataclasses.replace(inst, robots=departures.fleet_cap(inst))
        assert brute_force(capped)[0] == brute_force(inst)[0]
