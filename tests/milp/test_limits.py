"""The MILP within its limits: the size is known before the build (and a model too large for
memory is refused before it is built), the time limit covers building, compiling and HiGHS, and
whatever HiGHS stops with, the answer is the best validated plan with a proven bound."""

from __future__ import annotations

import itertools
import time

import numpy as np
import pytest

import mrta
from mrta import milp
from mrta.clock import Deadline
from mrta.milp import Options, build
from mrta.milp.model import OutOfTime, estimate
from mrta.progress import Progress
from mrta.solution import Status
from mrta.study.generate import generate_instance

SWITCHES = ["prune", "symmetry", "robot_lower_bound", "robot_upper_bound", "cutoff",
            "routing_bound"]
HELPERS_OFF = {"robot_upper_bound": False, "cutoff": False, "routing_bound": False}


def generated() -> list[mrta.Instance]:
    out = []
    for seed, wait, conflicts, s in itertools.product(
            [1, 2], [False, True], [("vertex",), ("vertex", "swap")], [0, 2]):
        out.append(generate_instance(size=(6, 6), blocked_ratio=0.15, tasks=4, robots=3,
                                     battery=18, seed=seed, allow_wait=wait,
                                     conflicts=conflicts, service_time=s))
    return out


def test_the_estimate_counts_exactly_what_build_makes(small):
    """Columns, rows, nonzeros, nodes and arcs, for every kind of instance and switch."""
    for inst in [*small.values(), *generated()]:
        for prune, symmetry, lower in itertools.product([True, False], repeat=3):
            opts = Options(prune=prune, symmetry=symmetry, robot_lower_bound=lower)
            for k, (cut, floor) in itertools.product([1, 3], [(None, None), (500.0, 10.0)]):
                m = build(inst, robots=k, options=opts, cutoff=cut, floor=floor)
                e = estimate(inst, robots=k, options=opts, cutoff=cut is not None,
                             floor=floor is not None)
                assert (e.columns, e.rows, e.nonzeros, e.nodes_per_robot, e.arcs_per_robot) \
                    == (m.n_columns, m.a_eq.shape[0] + m.a_ub.shape[0], m.nonzeros,
                        len(m.node_cell), m.n_arcs), (inst.name, opts, k)


def test_the_estimate_of_an_assignment_model_counts_it_too(small):
    inst = small["mixed-5x5"]
    tasks = [frozenset({0, 1}), frozenset(range(2, inst.n_tasks))]
    m = build(inst, assignment=tasks, cutoff=300.0, floor=100.0)
    e = estimate(inst, assignment=tasks, cutoff=True, floor=True)
    assert (e.columns, e.nonzeros) == (m.n_columns, m.nonzeros)


def no_build(*args, **kwargs):
    raise AssertionError("the model must not be built")


def test_a_model_over_max_memory_is_refused_before_it_is_built(monkeypatch):
    inst = generate_instance(size=(32, 32), blocked_ratio=0.2, tasks=40, robots=10,
                             battery=150, seed=1)
    monkeypatch.setattr(milp.solver, "build", no_build)
    with pytest.raises(mrta.MrtaError) as err:
        milp.solve(inst, time_limit=10, max_memory=2.0)
    text = str(err.value)
    assert "columns" in text and "nonzeros" in text and "GB" in text
    assert "max_memory = 2.0 GB" in text and "--method exact" in text


def test_a_battery_of_a_billion_is_refused_by_the_estimate_alone(monkeypatch):
    inst = generate_instance(size=(8, 8), tasks=5, robots=3, battery=10**9, seed=1)
    monkeypatch.setattr(milp.solver, "build", no_build)
    monkeypatch.setattr(milp.solver, "routing_incumbent", no_build)
    size = estimate(inst, robots=1)
    assert size.columns > 10**11  # counted in O(cells), nothing horizon-long made
    with pytest.raises(mrta.MrtaError, match="too large"):
        milp.solve(inst, time_limit=10)


def test_a_model_that_cannot_be_built_in_the_time_left_gives_the_incumbent_and_a_bound(
        monkeypatch):
    inst = generate_instance(size=(32, 32), blocked_ratio=0.2, tasks=40, robots=10,
                             battery=150, seed=1)
    monkeypatch.setattr(milp.solver, "build", no_build)
    sol = milp.solve(inst, time_limit=3, max_memory=1000)
    assert sol.status == Status.FEASIBLE and mrta.validate(inst, sol).feasible
    assert sol.bound is not None and 0 < sol.bound <= sol.objective
    assert "HiGHS was not run" in sol.stats["message"] and "--method exact" in sol.stats["message"]
    assert sol.stats["estimate"]["nonzeros"] > 10**6


def test_the_build_stops_at_its_deadline(small):
    with pytest.raises(OutOfTime):
        build(small["mixed-5x5"], deadline=Deadline.within(-1))


def test_the_time_limit_covers_build_compile_and_highs():
    """A model HiGHS cannot close in 2 s: the whole call ends near the limit (a loose check;
    benchmarks/milp_scaling.py measures it)."""
    inst = generate_instance(size=(12, 12), blocked_ratio=0.1, tasks=7, robots=4, battery=40,
                             seed=1)
    t0 = time.perf_counter()
    sol = milp.solve(inst, time_limit=2.0, **HELPERS_OFF)
    assert time.perf_counter() - t0 < 2.0 * 1.1 + 4  # noisy shared machines: generous slack
    assert sol.status in (Status.FEASIBLE, Status.NO_SOLUTION)


def fake_highs(x_of, status=Status.FEASIBLE, bound=None):
    """A solve_model that returns x_of(model) instead of running HiGHS."""

    def run(model, **kwargs):
        return {"status": status, "x": None if x_of is None else x_of(model), "bound": bound,
                "solver_status": "faked", "compile_s": 0.0, "solve_s": 0.0, "nodes": 0}

    return run


def plan_vector(inst, extra_collision: bool):
    """The optimum as a vector, with a collision indicator set that no collision needs, or
    with every collision indicator cleared (the model then claims less than the paths)."""
    best = milp.solve(inst)

    def x_of(model):
        x = milp.start_vector(model, best)
        c = np.arange(model.n_binary, model.n_columns)
        if extra_collision:
            x[c[x[c] < 0.5][0]] = 1.0
        else:
            x[c] = 0.0
        return x

    return best, x_of


def test_the_model_claiming_more_than_the_validator_is_reported_not_refused(small,
                                                                              monkeypatch):
    """Collision indicators left at 1 that no collision needs (a time-limited HiGHS incumbent)
    make the model's cost exceed the paths': the plan is returned at its validated cost with
    HiGHS' bound, not refused."""
    inst = small["corridor-3x3"]
    best, x_of = plan_vector(inst, extra_collision=True)
    monkeypatch.setattr(milp.solver, "solve_model", fake_highs(x_of, bound=100.0))
    sol = milp.solve(inst, **HELPERS_OFF)
    assert sol.objective == pytest.approx(best.objective)
    assert sol.stats["model_objective"] == pytest.approx(best.objective + inst.penalty)
    assert 100.0 <= sol.bound < sol.objective and sol.status == Status.FEASIBLE


def test_the_model_claiming_less_than_the_validator_is_an_error(small, monkeypatch):
    inst = small["corridor-3x3"]  # its optimum pays 4 collisions
    _, x_of = plan_vector(inst, extra_collision=False)
    monkeypatch.setattr(milp.solver, "solve_model", fake_highs(x_of))
    with pytest.raises(RuntimeError, match="below the validated cost"):
        milp.solve(inst, **HELPERS_OFF)


def test_a_highs_error_keeps_the_incumbent_and_says_so(small, monkeypatch):
    inst = small["corridor-3x3"]
    monkeypatch.setattr(milp.solver, "solve_model", fake_highs(None, status=Status.ERROR))
    sol = milp.solve(inst, routing_bound=False)
    assert sol.status == Status.FEASIBLE and mrta.validate(inst, sol).feasible
    assert "HiGHS stopped with an error" in sol.stats["message"]
    bare = milp.solve(inst, **HELPERS_OFF)
    assert bare.status == Status.ERROR and bare.routes == []


def test_the_routing_floor_meeting_the_incumbent_ends_before_highs(paper, monkeypatch):
    """li2017-open: the routing relaxation's tours, planned, cost its optimum 244."""
    monkeypatch.setattr(milp.solver, "build", no_build)
    sol = milp.solve(paper, time_limit=60)
    assert sol.status == Status.OPTIMAL and sol.proof == "routing bound"
    assert (sol.objective, sol.bound) == (244, 244)
    assert "before HiGHS" in sol.stats["message"]


def test_a_proof_by_highs_says_solver(small):
    """corridor-3x3: the routing floor (144) is below the optimum (146.4); HiGHS proves it."""
    sol = milp.solve(small["corridor-3x3"])
    assert sol.status == Status.OPTIMAL and sol.proof == "solver"
    assert sol.objective == pytest.approx(146.4)
    assert milp.solve(small["corridor-3x3"], time_limit=0.0).proof is None


def test_on_progress_hears_every_new_best_validated_plan(small):
    inst = small["corridor-3x3"]
    events: list[Progress] = []
    sol = milp.solve(inst, on_progress=events.append, routing_bound=False)
    assert events and [e.step for e in events] == list(range(1, len(events) + 1))
    bests = [e.best for e in events]
    assert bests == sorted(bests, reverse=True) and bests[-1] == pytest.approx(sol.objective)
    for e in events:
        plan = e.plan()
        assert mrta.validate(inst, plan).feasible and plan.objective == pytest.approx(e.best)


def test_bad_values_are_one_clear_error(small):
    inst = small["corridor-3x3"]
    for kwargs, words in [({"gap": 1.5}, "gap"), ({"max_memory": 0}, "max_memory"),
                          ({"backend": "gurobi"}, "back end"),
                          ({"time_limit": -1.0}, "time limit")]:
        with pytest.raises(mrta.MrtaError, match=words):
            milp.solve(inst, **kwargs)


def test_the_default_memory_limit_is_a_share_of_the_machine():
    gb = milp.solver.default_max_memory()
    assert 0 < gb < 1 << 20


@pytest.mark.parametrize("backend", ["cvxpy", "highspy"])
def test_fewer_robot_copies_than_a_better_plan_may_need_prove_nothing(small, backend):
    """corridor-3x3 needs 2 robots; a model of 1 copy is infeasible, which proves nothing
    about plans with 2: the incumbent, feasible, with the routing bound."""
    inst = small["corridor-3x3"]
    sol = milp.solve(inst, robots=1, backend=backend)
    assert sol.status == Status.FEASIBLE and sol.proof is None
    assert sol.bound < sol.objective and "robot copies" in sol.stats["message"]
    assert milp.solve(inst, robots=2, backend=backend).status == Status.OPTIMAL
