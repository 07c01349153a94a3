"""Property tests: random valid instances round-trip; the validator catches every perturbation
of a valid solution that breaks a rule, and accepts those that break none."""

from __future__ import annotations

import dataclasses
import tomllib

from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

import mrta
from mrta.instance import instance_from_dict
from mrta.solution import Route, Solution, Status
from mrta.study.generate import generate_instance

SETTINGS = settings(max_examples=40, deadline=None,
                    suppress_health_check=[HealthCheck.too_slow])


@st.composite
def instances(draw: st.DrawFn) -> mrta.Instance:
    w, h = draw(st.integers(3, 9)), draw(st.integers(3, 9))
    tasks = draw(st.integers(1, 4))
    while True:
        seed = draw(st.integers(0, 10_000))
        try:
            return generate_instance(
                tasks=tasks, robots=tasks, battery=draw(st.integers(2 * (w + h), 4 * (w + h))),
                seed=seed, size=(w, h), blocked_ratio=draw(st.sampled_from([0.0, 0.1, 0.2])),
                service_time=draw(st.integers(0, 3)), connectivity=draw(st.sampled_from([4, 8])),
                allow_wait=draw(st.booleans()),
                conflicts=draw(st.sampled_from([(), ("vertex",), ("vertex", "swap")])),
                fixed_cost=draw(st.sampled_from([0.0, 1.0, 60.0])),
                penalty=draw(st.sampled_from([0.0, 0.6, 5.0])))
        except mrta.InstanceError:
            continue  # too few cells within the battery for this seed: draw another


def one_robot_per_task(inst: mrta.Instance) -> Solution:
    """A valid solution by construction: each task out and back along shortest paths."""
    routes = []
    for k, task in enumerate(inst.tasks, start=1):
        out = inst.paths.path(0, k)
        back = inst.paths.path(k, 0)
        routes.append(Route((task,), tuple(out + [task] * inst.service_time + back[1:])))
    return Solution(inst.name, "test", Status.FEASIBLE, routes)


@SETTINGS
@given(instances())
def test_random_valid_instances_round_trip(inst):
    assert instance_from_dict(tomllib.loads(inst.to_toml())) == inst


@SETTINGS
@given(instances())
def test_a_solution_built_by_the_rules_is_feasible(inst):
    report = mrta.validate(inst, one_robot_per_task(inst))
    assert report.feasible, [str(v) for v in report.violations]
    moves = sum(int(inst.paths.matrix[0, k]) * 2 for k in range(1, inst.n_tasks + 1))
    assert report.distance == moves
    expected = (inst.fixed_cost * inst.n_tasks + inst.distance_cost * moves
                + inst.penalty * report.collisions)
    assert abs(report.cost - expected) < 1e-9


@SETTINGS
@given(instances(), st.data())
def test_perturbations_that_keep_the_rules_are_accepted(inst, data):
    sol = one_robot_per_task(inst)
    perm = data.draw(st.permutations(range(len(sol.routes))))
    sol.routes = [sol.routes[i] for i in perm]
    if inst.allow_wait:
        k = data.draw(st.integers(0, len(sol.routes) - 1))
        path = list(sol.routes[k].path)
        if len(path) <= inst.battery:  # one more step still fits the battery
            t = data.draw(st.integers(1, len(path) - 2))
            path.insert(t, path[t])
            sol.routes[k] = Route(sol.routes[k].tasks, tuple(path))
    report = mrta.validate(inst, sol)
    assert report.feasible, [str(v) for v in report.violations]
    sol.objective = report.cost
    assert mrta.validate(inst, sol).feasible


BREAKS = ["drop_service_step", "teleport", "cut_return", "drop_route", "overrun_battery",
          "claim_cheaper", "serve_twice"]


@SETTINGS
@given(instances(), st.sampled_from(BREAKS), st.data())
def test_perturbations_that_break_a_rule_are_caught(inst, how, data):
    sol = one_robot_per_task(inst)
    k = data.draw(st.integers(0, len(sol.routes) - 1))
    path, tasks = list(sol.routes[k].path), sol.routes[k].tasks
    task = tasks[0]
    expect: set[str]
    if how == "drop_service_step":
        if inst.service_time == 0:
            return
        path.remove(task)
        expect = {"service"}
    elif how == "teleport":
        far = max(range(inst.grid.size), key=lambda c: abs(c % inst.width - path[1] % inst.width)
                  + abs(c // inst.width - path[1] // inst.width))
        path[1] = far
        expect = {"illegal_move", "blocked", "service", "missing_task", "wait"}
    elif how == "cut_return":
        path = path[:-1]
        expect = {"end"}
    elif how == "drop_route":
        del sol.routes[k]
        expect = {"missing_task"}
    elif how == "overrun_battery":
        path = path[:-1] + path[-2::-1][1:] + path[1:]  # walk the route back and out again
        expect = {"battery", "depot_midroute", "duplicate_task", "wait"}
        if len(path) - 1 <= inst.battery:
            expect = {"depot_midroute", "duplicate_task", "wait", "service", "end"}
    elif how == "claim_cheaper":
        sol.objective = mrta.validate(inst, sol).cost - 1.0
        expect = {"objective"}
    else:  # serve_twice: another route claims this route's task too
        if len(sol.routes) < 2:
            return
        other = (k + 1) % len(sol.routes)
        sol.routes[other] = Route((*sol.routes[other].tasks, task), sol.routes[other].path)
        expect = {"service", "duplicate_task"}
    if how not in ("drop_route", "claim_cheaper", "serve_twice"):
        sol.routes[k] = Route(tasks, tuple(path))
    report = mrta.validate(inst, sol)
    assert not report.feasible
    assert report.kinds() & expect, (how, [str(v) for v in report.violations])


@SETTINGS
@given(instances())
def test_replace_gives_an_equal_instance_when_nothing_changes(inst):
    assert dataclasses.replace(inst) == inst


@SETTINGS
@given(instances(), st.integers(1, 3))
def test_depot_only_routes_are_unused_robots(inst, extra):
    """Listing unused robots ([depot], no tasks) changes neither robots_used nor the cost."""
    inst = dataclasses.replace(inst, robots=inst.robots + extra)
    sol = one_robot_per_task(inst)
    before = mrta.validate(inst, sol)
    sol.routes += [Route((), (inst.depot,))] * extra
    after = mrta.validate(inst, sol)
    assert after.feasible, [str(v) for v in after.violations]
    assert (after.robots_used, after.cost) == (before.robots_used, before.cost)


@SETTINGS
@given(st.lists(st.lists(st.integers(0, 6), min_size=1, max_size=9), max_size=5),
       st.sampled_from([(), ("vertex",), ("swap",), ("vertex", "swap")]))
def test_collisions_from_paths_equal_collisions_on_the_time_grid(paths, conflicts):
    """The validator's linear-memory count equals the dense (robots x horizon) count."""
    from mrta.collisions import count_collisions, count_path_collisions, positions

    assert count_path_collisions(paths, 0, conflicts) == count_collisions(
        positions(paths, 0), 0, conflicts)


@SETTINGS
@given(st.integers(3, 7), st.integers(3, 7), st.integers(2, 6), st.integers(1, 3),
       st.integers(0, 10_000))
def test_generated_instances_with_fewer_robots_than_tasks_have_a_valid_plan(w, h, tasks, robots,
                                                                             seed):
    """generate returns only instances its fleet can serve (issue 10), or says why not."""
    from mrta.paths.routes import PathBook, optimal_split
    from mrta.study.generate import _orders

    try:
        inst = generate_instance(tasks=tasks, robots=robots, battery=w + h + 4, seed=seed,
                                 size=(w, h), blocked_ratio=0.2)
    except mrta.InstanceError as exc:
        assert "\n" not in str(exc)
        return
    book = PathBook(inst)
    for order in _orders(inst):
        routes = optimal_split(inst, order)
        if len(routes) <= inst.robots:
            sol = Solution(inst.name, "test", Status.FEASIBLE, [
                Route(tuple(inst.tasks[j - 1] for j in r), tuple(book.path(r))) for r in routes])
            report = mrta.validate(inst, sol)
            assert report.feasible, [str(v) for v in report.violations]
            return
    raise AssertionError(f"{inst.name}: generated, but no plan fits {inst.robots} robots")
