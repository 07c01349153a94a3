"""The exact decomposition: proofs on the paper's instance and agreement with every proven
small optimum, including those where the no-good loop must run."""

from __future__ import annotations

import csv
import dataclasses

import pytest
from conftest import INSTANCES

import exact
import mrta
from exact.master import Master
from mrta.generate import generate_instance
from mrta.routing_bound import routing_optimum
from mrta.solution import Status


def optima() -> dict[str, float]:
    with open(INSTANCES / "optima.csv") as f:
        return {row["instance"]: float(row["optimum"]) for row in csv.DictReader(f)}


def test_paper_instance_is_proven_optimal_at_244(paper):
    sol = exact.solve(paper, time_limit=60)
    assert sol.status == Status.OPTIMAL
    assert (sol.objective, sol.bound, sol.robots_used, sol.distance) == (244, 244, 2, 62)
    assert mrta.validate(paper, sol).feasible


@pytest.mark.parametrize("name", sorted(optima()))
def test_agrees_with_every_proven_small_optimum(small, name):
    sol = exact.solve(small[name], time_limit=60)
    assert sol.status == Status.OPTIMAL
    assert sol.objective == pytest.approx(optima()[name])
    assert mrta.validate(small[name], sol).feasible


@pytest.mark.parametrize("name", ["corridor-3x3", "detour-4x4"])
def test_the_no_good_loop_runs_where_collisions_force_a_penalty_or_a_detour(small, name):
    """The routing value is not reachable: the restricted MILP settles the partition and the
    loop goes on to the next one (here: none left)."""
    sol = exact.solve(small[name], time_limit=60)
    assert sol.stats["milp_calls"] >= 1 and sol.stats["iterations"] >= 2
    assert sol.objective > routing_optimum(small[name]).cost


def test_master_gives_partitions_cheapest_first_and_never_twice(paper):
    master = Master(dataclasses.replace(paper, battery=40))
    seen, values = set(), []
    for _ in range(6):
        p = master.next()
        assert p is not None and p.subsets not in seen
        seen.add(p.subsets)
        values.append(p.value)
        master.exclude(p)
        covered = 0
        for s in p.subsets:
            assert covered & s == 0
            covered |= s
        assert covered == (1 << paper.n_tasks) - 1
    assert values == sorted(values)


def test_a_time_limit_gives_feasible_with_a_bound_never_a_false_proof(paper):
    sol = exact.solve(dataclasses.replace(paper, battery=30), time_limit=0.0)
    assert sol.status in (Status.FEASIBLE, Status.NO_SOLUTION)
    if sol.status == Status.FEASIBLE:
        assert sol.bound is not None and sol.bound <= sol.objective


def test_beyond_the_enumeration_it_says_so_and_claims_no_proof():
    inst = generate_instance(size=(12, 12), tasks=18, robots=18, battery=60, seed=4)
    sol = exact.solve(inst, time_limit=3)
    assert sol.status == Status.FEASIBLE
    assert "more than the 16" in sol.stats["fallback"]
    assert sol.bound is not None and sol.bound < sol.objective
    assert mrta.validate(inst, sol).feasible


def test_no_partition_within_battery_and_fleet_is_proven_infeasible():
    import tomllib

    from mrta.instance import instance_from_dict

    inst = instance_from_dict(tomllib.loads(
        'name = "tri"\n[grid]\nwidth = 3\nheight = 3\nblocked = []\n[depot]\ncell = 5\n'
        '[tasks]\ncells = [1, 3, 9]\n[robots]\ncount = 1\nbattery = 11\n'))
    sol = exact.solve(inst)
    assert sol.status == Status.INFEASIBLE and sol.routes == []


def test_the_first_partition_comes_from_the_subset_dp_without_building_the_master(paper):
    sol = exact.solve(paper)
    assert sol.stats["master_columns"] is None and sol.stats["iterations"] == 1
