"""The exact decomposition: proofs on the paper's instance and agreement with every proven
small optimum, including those where the no-good loop must run."""

from __future__ import annotations

import csv
import dataclasses

import pytest
from conftest import DATA, INSTANCES

import mrta
from mrta import exact
from mrta.clock import Deadline
from mrta.exact.subset_master import Master
from mrta.paths.routing_bound import routing_optimum
from mrta.solution import Status
from mrta.study.generate import generate_instance


def optima() -> dict[str, float]:
    with open(INSTANCES / "optima.csv") as f:
        return {row["instance"]: float(row["optimum"]) for row in csv.DictReader(f)}


def test_paper_instance_is_proven_optimal_at_244(paper):
    sol = exact.solve(paper, time_limit=60)
    assert sol.status == Status.OPTIMAL
    assert (sol.objective, sol.bound, sol.robots_used, sol.distance) == (244, 244, 2, 62)
    assert mrta.validate(paper, sol).feasible


def instance_named(name: str) -> mrta.Instance:
    """An instance of optima.csv, wherever under instances/ its file lives."""
    paths = sorted(INSTANCES.glob(f"**/{name}.toml"))
    assert paths, f"{name}.toml is not under instances/"
    return mrta.read_instance(paths[0])


@pytest.mark.parametrize("name", sorted(optima()))
def test_agrees_with_every_proven_small_optimum(name):
    inst = instance_named(name)
    sol = exact.solve(inst, time_limit=60)
    assert sol.status == Status.OPTIMAL
    assert sol.objective == pytest.approx(optima()[name])
    assert mrta.validate(inst, sol).feasible


@pytest.mark.parametrize("name", ["corridor-3x3", "detour-4x4"])
def test_the_no_good_loop_runs_where_collisions_force_a_penalty_or_a_detour(small, name):
    """The routing value is not reachable: conflict-based search settles the partition and
    the loop goes on to the next one (here: none left)."""
    sol = exact.solve(small[name], time_limit=60)
    assert sol.stats["cbs_calls"] >= 1 and sol.stats["iterations"] >= 2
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


def test_beyond_the_enumeration_branch_and_price_proves_the_optimum():
    """18 tasks: no subset enumeration; branch-and-price proves it and says so."""
    inst = generate_instance(size=(12, 12), tasks=18, robots=18, battery=60, seed=4)
    sol = exact.solve(inst, time_limit=30)
    assert sol.status == Status.OPTIMAL and sol.proof == "decomposition"
    assert sol.bound == pytest.approx(sol.objective)
    assert "branch-and-price" in sol.stats["message"] and "fallback" not in sol.stats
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


def from_toml(text: str) -> mrta.Instance:
    import tomllib

    from mrta.instance import instance_from_dict

    return instance_from_dict(tomllib.loads(text))


GATE = (DATA / "depot-gate.toml").read_text()  # the depot is the only way between halves

# Four tasks on a 3x3 grid around one free column: the planner's tours wait on the depot before
# leaving, and the restricted MILP gets them as its start. 209.8 by tests/brute.py.
WAIT_AT_DEPOT = """
name = "wait-at-depot-3x3"
[grid]
width = 3
height = 3
connectivity = 4
rows = ["..@", "@..", "@.@"]
[depot]
cell = 8
[tasks]
cells = [5, 6, 1, 2]
service_time = 2
[robots]
count = 4
battery = 8
[motion]
allow_wait = true
"""


def test_a_task_reached_only_through_the_depot_gets_a_route_of_its_own():
    inst = from_toml(GATE)
    sol = exact.solve(inst)
    assert sol.status == Status.OPTIMAL and sol.objective == 140
    assert sol.proof == "decomposition" and sol.stats["meets_routing_bound"]
    assert mrta.validate(inst, sol).feasible


def test_a_subproblem_start_that_waits_on_the_depot_is_taken(monkeypatch):
    """Where conflict-based search gives up, the restricted MILP settles the partition; the
    planner's plan waits on the depot and the MILP must hold it as its start (it used to exit:
    "the warm start's step 8 -> 8 at t=0 is not in the model")."""
    import mrta.exact.leaf as leaf
    from mrta.exact.cbs import GiveUp

    starts = []
    real = leaf.start_vector

    def spy(model, sol, ordered=False):
        starts.append(sol)
        return real(model, sol, ordered)

    def gives_up(*args, **kwargs):
        raise GiveUp("test")

    monkeypatch.setattr(leaf, "start_vector", spy)
    monkeypatch.setattr(leaf, "settle", gives_up)
    inst = from_toml(WAIT_AT_DEPOT)
    sol = exact.solve(inst)
    assert any(r.path[1] == inst.depot for s in starts for r in s.routes)
    assert sol.status == Status.OPTIMAL and sol.proof == "decomposition"
    assert sol.objective == pytest.approx(209.8)  # tests/brute.py: 209.8 (4 s, not rerun)


def test_conflict_based_search_settles_the_wait_at_depot_instance():
    sol = exact.solve(from_toml(WAIT_AT_DEPOT))
    assert sol.status == Status.OPTIMAL and sol.stats.get("cbs_calls", 0) >= 1
    assert sol.objective == pytest.approx(209.8)


class StatusProxy:
    """A Highs object whose model status is replaced (as if HiGHS hit its memory limit)."""

    def __init__(self, h, status):
        self.h, self.status = h, status

    def getModelStatus(self):
        return self.status

    def __getattr__(self, name):
        return getattr(self.h, name)


def test_only_proven_infeasibility_ends_the_enumeration(paper):
    import highspy

    master = Master(dataclasses.replace(paper, battery=40))
    real = master.h
    master.h = StatusProxy(real, highspy.HighsModelStatus.kMemoryLimit)
    assert master.next() is None
    assert master.failed is not None and "emory" in master.failed
    assert not master.exhausted and not master.timed_out
    master.h = real
    tiny = Master(from_toml(GATE))
    while (p := tiny.next()) is not None:
        tiny.exclude(p)
    assert tiny.exhausted and tiny.failed is None


def test_a_master_that_fails_gives_feasible_with_the_bound_so_far(small, monkeypatch):
    """corridor-3x3 needs the master after its first partition; if HiGHS then fails, the
    result is no proof: feasible, the bound proven by the partitions tried, a message."""

    def failing(self, time_limit=None):
        self.failed, self.exhausted, self.timed_out = "Memory limit reached", False, False
        return None

    monkeypatch.setattr(Master, "next", failing)
    inst = small["corridor-3x3"]
    sol = exact.solve(inst)
    assert sol.status == Status.FEASIBLE and sol.proof is None
    assert "Memory limit reached" in sol.stats["message"]
    assert routing_optimum(inst).cost <= sol.bound < sol.objective


def test_the_proof_is_recorded(paper, small):
    on_paper = exact.solve(paper)  # the planner meets the routing relaxation at once
    assert on_paper.proof == "decomposition" and on_paper.stats["meets_routing_bound"]
    sol = exact.solve(small["corridor-3x3"])
    assert sol.status == Status.OPTIMAL and sol.proof == "decomposition"
    assert not sol.stats["meets_routing_bound"]


def test_bound_only_gives_the_bound_and_a_plan_without_a_proof(paper):
    sol = exact.solve(paper, bound_only=True)
    assert sol.status == Status.FEASIBLE and sol.proof is None
    assert sol.bound == pytest.approx(244) and "bound only" in sol.stats["message"]
    assert mrta.validate(paper, sol).feasible
    inst = generate_instance(size=(12, 12), tasks=18, robots=18, battery=60, seed=4)
    big = exact.solve(inst, bound_only=True, time_limit=20)
    assert big.status == Status.FEASIBLE and big.proof is None
    assert big.bound <= big.objective and "bound only" in big.stats["message"]


def test_on_progress_hears_every_new_best_validated_plan(small):
    from mrta.progress import Progress

    inst = small["corridor-3x3"]
    events: list[Progress] = []
    sol = exact.solve(inst, on_progress=events.append)
    bests = [e.best for e in events]
    assert bests and bests == sorted(bests, reverse=True)
    assert bests[-1] == pytest.approx(sol.objective)
    assert all(mrta.validate(inst, e.plan()).feasible for e in events)


def test_the_time_limit_holds_with_restricted_milps_in_the_loop():
    """A loose check (benchmarks/exact_decomposition.py measures it): 14 tasks on a 32x32
    map, 2 s."""
    import time

    from conftest import shared_map

    inst = generate_instance(map_path=shared_map("random-32-32-20.map"), tasks=14, robots=14,
                             battery=150, seed=1)
    t0 = time.perf_counter()
    sol = exact.solve(inst, time_limit=2.0)
    assert time.perf_counter() - t0 < 2.0 * 1.1 + 4
    assert sol.status in (Status.OPTIMAL, Status.FEASIBLE)
    assert sol.bound is not None and sol.bound <= sol.objective


def test_a_time_limit_inside_the_routing_relaxation_still_gives_a_plan(paper, monkeypatch):
    import mrta.exact.subset_master as subset_master
    from mrta.clock import OutOfTime

    def late(*args, **kwargs):
        raise OutOfTime("the routing relaxation ran out of time")

    monkeypatch.setattr(subset_master, "routing_optimum", late)
    sol = exact.solve(paper, time_limit=1.0)
    assert sol.status == Status.FEASIBLE and mrta.validate(paper, sol).feasible
    assert "routing relaxation" in sol.stats["message"] and sol.bound <= sol.objective


def test_a_partition_whose_search_gives_up_keeps_what_its_rounds_proved(monkeypatch):
    """Conflict-based search proves a floor round by round; where it then gives up (and the
    restricted MILP is too large to try), the partition's bound is that floor, not its
    routing value."""
    from mrta.exact import leaf
    from mrta.exact.cbs import GiveUp

    inst = generate_instance(size=(8, 8), tasks=4, robots=2, battery=60, seed=1)

    def rounds(inst, routes, cutoff, deadline, proven):
        proven(105.0)
        proven(110.0)
        raise GiveUp("too many task orders within the slack")

    monkeypatch.setattr(leaf, "planned_solution", lambda *a, **k: None)
    monkeypatch.setattr(leaf, "settle", rounds)
    monkeypatch.setattr(leaf, "MAX_SUBPROBLEM_COLUMNS", 0)
    stats: dict = {}
    got = leaf.settle_partition(inst, [[1, 2], [3, 4]], 100.0, 200.0, Deadline.within(30.0),
                                stats)
    assert not got.exact and got.lower == 110.0
    assert stats["cbs_gave_up"] == 1 and stats["milp_skipped"] == 1
