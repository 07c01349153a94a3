"""The exact MILP: proven optima equal the exhaustive search's; switches never change an optimum;
statuses mean what they say; both HiGHS back ends agree."""

from __future__ import annotations

import csv
import dataclasses
import tomllib

import numpy as np
import pytest
from conftest import INSTANCES

import milp
import mrta
from milp import Options, build
from mrta.instance import instance_from_dict
from mrta.solution import Status


def optima() -> dict[str, float]:
    with open(INSTANCES / "optima.csv") as f:
        return {row["instance"]: float(row["optimum"]) for row in csv.DictReader(f)}


def small_names() -> list[str]:
    return sorted(p.stem for p in (INSTANCES / "small").glob("*.toml"))


@pytest.mark.parametrize("name", small_names())
def test_milp_proves_the_exhaustive_optimum(small, name):
    sol = milp.solve(small[name], time_limit=120)
    assert sol.status == Status.OPTIMAL
    assert sol.objective == pytest.approx(optima()[name])
    assert sol.objective * (1 - 1e-6) - 1e-9 <= sol.bound <= sol.objective  # within the gap
    report = mrta.validate(small[name], sol)
    assert report.feasible and report.cost == pytest.approx(sol.objective)


BARE = Options(prune=False, symmetry=False, robot_lower_bound=False, robot_upper_bound=False,
               cutoff=False, routing_bound=False)
SWITCHES = ["prune", "symmetry", "robot_lower_bound", "robot_upper_bound", "cutoff",
            "routing_bound"]


@pytest.mark.parametrize("name", ["corridor-3x3", "corridor-3x3-wait", "detour-4x4",
                                  "detour-4x4-wait", "swap-4x3", "open-3x3"])
@pytest.mark.parametrize("switch", ["all off", *SWITCHES])
def test_every_switch_leaves_the_optimum_unchanged(small, name, switch):
    """Each strengthening alone on the bare model, and the bare model itself, prove the same
    optimum as the exhaustive search."""
    opts = BARE if switch == "all off" else dataclasses.replace(BARE, **{switch: True})
    sol = milp.solve(small[name], time_limit=120, options=opts)
    assert sol.status == Status.OPTIMAL
    assert sol.objective == pytest.approx(optima()[name])


@pytest.mark.parametrize("name", ["detour-4x4", "mixed-5x5"])
def test_pruning_and_symmetry_shrink_the_model(small, name):
    inst = small[name]
    bare, pruned = build(inst, options=BARE), build(inst, options=Options())
    assert pruned.stats["variables"] < bare.stats["variables"]
    sym = build(inst, options=dataclasses.replace(BARE, symmetry=True))
    fixed = int((sym.upper == 0).sum() + (sym.lower == 1).sum())
    assert fixed > 0  # symmetry fixes some service variables and robots


def test_fewer_robot_copies_from_an_incumbent(paper):
    """244 (two robots) leaves room for at most 2 robots in any better solution."""
    assert milp.robots_upper_bound(paper, 244.0) == 2
    assert milp.robots_upper_bound(paper, 1e9) == paper.robots


def test_both_backends_and_a_warm_start_give_the_same_optimum(small):
    for name in ("corridor-3x3", "detour-4x4", "swap-4x3"):
        inst = small[name]
        a = milp.solve(inst, backend="cvxpy")
        b = milp.solve(inst, backend="highspy")
        c = milp.solve(inst, warm_start=a)
        assert a.status == b.status == c.status == Status.OPTIMAL
        assert a.objective == pytest.approx(b.objective) == pytest.approx(c.objective)
        assert c.stats["backend"] == "highspy"


def test_a_warm_start_that_breaks_a_rule_is_refused(small):
    inst = small["corridor-3x3"]
    bad = milp.solve(inst)
    bad.routes = bad.routes[:1]
    with pytest.raises(mrta.MrtaError, match="warm start is not a feasible solution"):
        milp.solve(inst, warm_start=bad)


def test_time_limit_without_an_incumbent_is_no_solution_not_a_zero_plan(small):
    sol = milp.solve(small["mixed-5x5"], time_limit=0.01, options=BARE)
    assert sol.status == Status.NO_SOLUTION
    assert sol.routes == [] and sol.objective is None


def test_time_limit_with_an_incumbent_is_feasible_with_a_bound(paper):
    """The paper's instance has far too many binaries for a proof in a second."""
    sol = milp.solve(dataclasses.replace(paper, robots=3), time_limit=1.0,
                     options=dataclasses.replace(Options(), routing_bound=False))
    assert sol.status == Status.FEASIBLE
    assert mrta.validate(paper, sol).feasible
    assert sol.bound is None or sol.bound <= sol.objective


def test_proven_infeasible():
    """Three corners fit the battery two at a time but not together, and there is one robot."""
    inst = instance_from_dict(tomllib.loads(
        'name = "tri"\n[grid]\nwidth = 3\nheight = 3\nblocked = []\n[depot]\ncell = 5\n'
        '[tasks]\ncells = [1, 3, 9]\n[robots]\ncount = 1\nbattery = 11\n'))
    assert inst.robots_lower_bound() == 1  # the simple bound cannot see it
    sol = milp.solve(inst, time_limit=60)
    assert sol.status == Status.INFEASIBLE and sol.routes == []


def test_model_objective_matches_the_validator_on_every_column_kind(small):
    """Waits, services, departures and returns all priced as the validator prices them."""
    inst = small["corridor-3x3-wait"]
    sol = milp.solve(inst, options=dataclasses.replace(Options(), cutoff=False,
                                                       routing_bound=False))
    report = mrta.validate(inst, sol)
    assert report.waits >= 1 and report.cost == pytest.approx(sol.objective)


def test_build_is_vectorised_sparse(paper):
    m = build(paper, robots=2)
    assert m.a_eq.format == "csr" and m.a_ub.format == "csr"
    assert m.a_eq.shape[1] == m.a_ub.shape[1] == len(m.c)
    assert np.all(m.integer[: m.n_binary]) and not np.any(m.integer[m.n_binary :])


def test_a_warm_start_with_a_swap_collision_is_accepted(small):
    """The start vector sets the swap variable of the two robots crossing edge 10-11."""
    inst = dataclasses.replace(small["swap-4x3"], battery=20)

    def s(*c: int) -> tuple[int, ...]:
        return tuple(x - 1 for x in c)

    start = mrta.Solution(inst.name, "hand", Status.FEASIBLE, [
        mrta.Route(s(5, 12), s(2, 1, 5, 5, 9, 10, 11, 12, 12, 8, 4, 3, 2)),
        mrta.Route(s(9), s(2, 3, 4, 8, 12, 11, 10, 9, 9, 5, 1, 2))])
    assert mrta.validate(inst, start).swap_collisions == 1
    plain = dataclasses.replace(Options(), routing_bound=False, cutoff=False)
    sol = milp.solve(inst, warm_start=start, options=plain)
    assert sol.status == Status.OPTIMAL
    assert sol.objective == pytest.approx(milp.solve(inst, options=plain).objective)
