"""The genetic algorithms: determinism, the paper's decoding rule, split, local search,
collision counting against the validator, and quality against proven optima."""

from __future__ import annotations

import csv
import dataclasses
import itertools

import numpy as np
import pytest
from brute import brute_force_optimum
from conftest import INSTANCES
from hypothesis import given, settings
from hypothesis import strategies as st

import mrta
from mrta.collisions import count_collisions, positions
from mrta.heuristics import ga, hga
from mrta.heuristics.ga import PaperEvaluator
from mrta.heuristics.ils import perturbed
from mrta.heuristics.local_search import LocalSearch
from mrta.heuristics.search import GAParams
from mrta.paths.routes import PathBook, greedy_cut, optimal_split, route_time, routing_cost
from mrta.stop import MaxGenerations, MaxRuntime, NoImprovement
from mrta.study.generate import generate_instance

PAPER_EXAMPLE = [245, 196, 235, 267, 157, 18, 223, 135, 30, 112]  # the paper's decoding order


def points(inst: mrta.Instance, serials: list[int]) -> list[int]:
    return [inst.tasks.index(c - 1) + 1 for c in serials]


@pytest.mark.parametrize("module", [ga, hga])
def test_same_seed_same_result_and_history(paper, module):
    params = GAParams(population=12, generations=15, elite=1)
    a = module.solve(paper, seed=5, params=params)
    b = module.solve(paper, seed=5, params=params)
    assert a.history == b.history
    assert [r.path for r in a.routes] == [r.path for r in b.routes]
    assert a.objective == b.objective


def test_different_seeds_differ(paper):
    params = GAParams(population=12, generations=15)
    histories = {tuple(ga.solve(paper, seed=s, params=params).history) for s in range(4)}
    assert len(histories) > 1


def test_greedy_cut_gives_tasks_to_a_robot_until_the_battery_breaks(paper):
    """The paper's rule on its example chromosome. On the open grid (the paper's gray cells are
    unknown) distances are shorter than the paper's, so with battery 35 the first route is the
    paper's R1 (264-245-196-235-267-264) and the later cuts fall where the rule puts them."""
    inst = dataclasses.replace(paper, battery=35)
    perm = points(inst, PAPER_EXAMPLE)
    routes = greedy_cut(inst, perm)
    assert [j for r in routes for j in r] == perm
    assert routes[0] == points(inst, [245, 196, 235, 267])
    for r, nxt in itertools.pairwise(routes):
        assert route_time(inst, r) <= inst.battery
        assert route_time(inst, [*r, nxt[0]]) > inst.battery  # the next task would break it
    r1 = PathBook(inst).path(routes[0])
    assert int(np.count_nonzero(np.diff(r1))) == 15  # the paper's R1 walks 15 moves
    assert len(r1) - 1 == 15 + 4 * inst.service_time


def test_decoded_paths_follow_shortest_legs_and_leave_together(paper):
    ev = PaperEvaluator(paper, greedy_cut)
    routes = greedy_cut(paper, points(paper, PAPER_EXAMPLE))
    for r in routes:
        p = ev.book.path(r)
        moves = int(np.count_nonzero(np.diff(p)))
        assert paper.fixed_cost + paper.distance_cost * moves == routing_cost(paper, [r])
        assert p[0] == paper.depot == p[-1]


@settings(max_examples=60, deadline=None)
@given(seed=st.integers(0, 10_000), battery=st.integers(30, 60))
def test_optimal_split_is_never_worse_than_the_greedy_cut(paper, seed, battery):
    inst = dataclasses.replace(paper, battery=battery)
    perm = list(np.random.default_rng(seed).permutation(np.arange(1, inst.n_tasks + 1)))
    greedy, best = greedy_cut(inst, perm), optimal_split(inst, perm)
    assert [j for r in best for j in r] == perm
    assert all(route_time(inst, r) <= battery for r in best)
    assert routing_cost(inst, best) <= routing_cost(inst, greedy) + 1e-9


@settings(max_examples=40, deadline=None)
@given(seed=st.integers(0, 10_000), battery=st.integers(30, 60))
def test_local_search_keeps_every_task_within_the_battery_and_never_worsens(paper, seed,
                                                                           battery):
    inst = dataclasses.replace(paper, battery=battery)
    perm = list(np.random.default_rng(seed).permutation(np.arange(1, inst.n_tasks + 1)))
    start = optimal_split(inst, perm)
    improved = LocalSearch(inst)(start)
    assert sorted(j for r in improved for j in r) == list(range(1, inst.n_tasks + 1))
    assert all(route_time(inst, r) <= battery for r in improved)
    assert routing_cost(inst, improved) <= routing_cost(inst, start) + 1e-9


@settings(max_examples=40, deadline=None)
@given(seed=st.integers(0, 10_000))
def test_collision_counting_agrees_with_the_validator(paper, seed):
    """CN of the GA's fitness = the validator's count, on random decoded individuals."""
    ev = PaperEvaluator(paper, greedy_cut)
    rng = np.random.default_rng(seed)
    ind = ev(rng.permutation(np.arange(1, paper.n_tasks + 1)))
    routes = [mrta.Route(tuple(paper.tasks[j - 1] for j in r), tuple(ev.book.path(list(r))))
              for r in ind.routes]
    report = mrta.validate(paper, mrta.Solution(paper.name, "ga", mrta.Status.FEASIBLE, routes))
    assert report.feasible
    assert report.collisions == ind.collisions
    assert report.cost == pytest.approx(ind.fitness)


@pytest.mark.parametrize("module", [ga, hga])
def test_every_returned_solution_passes_the_validator(small, module):
    for inst in small.values():
        sol = module.solve(inst, seed=1, params=GAParams(population=10, generations=10))
        report = mrta.validate(inst, sol)
        assert report.feasible, (inst.name, [str(v) for v in report.violations])
        assert sol.objective == pytest.approx(report.cost)


def optima() -> dict[str, float]:
    with open(INSTANCES / "optima.csv") as f:
        return {row["instance"]: float(row["optimum"]) for row in csv.DictReader(f)}


@pytest.mark.parametrize("module", [ga, hga])
def test_heuristics_are_never_below_the_proven_optimum(small, module):
    known = optima()
    for name, inst in small.items():
        sol = module.solve(inst, seed=2, params=GAParams(population=10, generations=10))
        assert sol.objective >= known[name] - 1e-6, name


def test_hybrid_ga_finds_every_small_optimum(small):
    """Waits, detours and forced penalties: the planner finds each proven optimum."""
    known = optima()
    for name, inst in small.items():
        assert hga.solve(inst, seed=1).objective == pytest.approx(known[name]), name


def test_hybrid_ga_finds_the_routing_optimum_of_the_paper_instance(paper):
    for seed in (1, 2, 3):
        sol = hga.solve(paper, seed=seed)
        assert (sol.objective, sol.robots_used, sol.distance, sol.collisions) == (244, 2, 62, 0)


def test_the_optima_table_is_the_exhaustive_searchs(small):
    """Every row of instances/optima.csv and instances/variants/optima.csv (made by
    tests/make_optima.py) is recomputed: the small instances and the rule variants."""
    known = optima()
    assert set(known) == set(small)
    variants = {p.stem: mrta.read_instance(p) for p in (INSTANCES / "variants").glob("*.toml")}
    with open(INSTANCES / "variants" / "optima.csv") as f:
        known |= {row["instance"]: float(row["optimum"]) for row in csv.DictReader(f)}
    assert set(known) == set(small) | set(variants)
    for name, inst in {**small, **variants}.items():
        assert brute_force_optimum(inst) == pytest.approx(known[name]), name


@pytest.mark.parametrize("module", [ga, hga])
def test_no_solution_when_no_decoding_fits_the_fleet(paper, module):
    """One robot cannot serve the paper's ten points within battery 60 (82 steps at least), yet
    the simple lower bound lets the instance through: the GAs say no_solution, never a plan."""
    inst = dataclasses.replace(paper, robots=1)
    sol = module.solve(inst, seed=1, params=GAParams(population=6, generations=3))
    assert sol.status == mrta.Status.NO_SOLUTION and sol.routes == []


def test_fleet_limit_is_respected(paper):
    inst = dataclasses.replace(paper, robots=2)
    for seed in range(3):
        sol = ga.solve(inst, seed=seed, params=GAParams(population=10, generations=10))
        assert sol.status != mrta.Status.FEASIBLE or sol.robots_used <= 2


def test_stopping_criteria_compose():
    stop = MaxGenerations(5) | NoImprovement(2)
    stop.reset()
    assert not stop(0, 10.0) and not stop(1, 9.0) and not stop(2, 9.0)
    assert stop(3, 9.0)  # two generations without improvement
    stop = MaxGenerations(3) | NoImprovement(100) | MaxRuntime(1e9)
    stop.reset()
    assert [stop(g, 1.0) for g in range(4)] == [False, False, False, True]


def test_bad_parameters_are_refused(paper):
    with pytest.raises(mrta.MrtaError, match="crossover"):
        ga.solve(paper, seed=1, params=GAParams(crossover="cx"))
    with pytest.raises(mrta.MrtaError, match="population"):
        ga.solve(paper, seed=1, params=GAParams(population=1))


def test_collisions_of_the_solution_paths_match_count_collisions(paper):
    sol = ga.solve(paper, seed=3, params=GAParams(population=10, generations=5))
    pos = positions([r.path for r in sol.routes], paper.depot)
    assert sum(count_collisions(pos, paper.depot, paper.conflicts)) == sol.collisions


@settings(max_examples=15, deadline=None)
@given(seed=st.integers(0, 10_000), weight=st.sampled_from([0.5, 2.0, 1e15]))
def test_granular_search_keeps_every_task_and_repairs_to_the_battery(seed, weight):
    """The compiled search, at any weight per step over the battery, keeps every task once and
    the fleet; at the hard weight it never ends costlier than a feasible start, nor over the
    battery."""
    inst = generate_instance(tasks=40, robots=8, battery=60, seed=seed % 50,
                             size=(12, 12), blocked_ratio=0.1)
    perm = list(np.random.default_rng(seed).permutation(np.arange(1, inst.n_tasks + 1)))
    start = optimal_split(inst, perm)
    search = LocalSearch(inst)
    out = search(start, np.random.default_rng(seed), weight)
    assert sorted(j for r in out for j in r) == list(range(1, inst.n_tasks + 1))
    assert len(out) <= max(inst.robots, len(start))
    if weight == 1e15 and search.excess(start) == 0:
        assert search.excess(out) == 0
        assert routing_cost(inst, out) <= routing_cost(inst, start) + 1e-9


def staircase_holds(inst: mrta.Instance, routes: list[list[int]], w: int) -> bool:
    """The k-th longest route (from 0) ends k // w steps before the battery."""
    times = sorted((route_time(inst, r) for r in routes if r), reverse=True)
    return all(t <= inst.battery - k // w for k, t in enumerate(times))


@settings(max_examples=15, deadline=None)
@given(seed=st.integers(0, 10_000), w=st.integers(1, 3))
def test_the_staggered_split_and_search_keep_the_batteries_staircase(seed, w):
    """With ``stagger`` = w the split gives route k of the order k // w steps less battery,
    and the hard search keeps a routing within the staircase (sorted, longest first) within
    it, every task once: robots can then leave the depot w at a time."""
    inst = generate_instance(tasks=30, robots=12, battery=60, seed=seed % 50,
                             size=(12, 12), blocked_ratio=0.1)
    perm = list(np.random.default_rng(seed).permutation(np.arange(1, inst.n_tasks + 1)))
    plain, split = optimal_split(inst, perm), optimal_split(inst, perm, stagger=w)
    assert routing_cost(inst, split) >= routing_cost(inst, plain) - 1e-9
    search = LocalSearch(inst, stagger=w)
    if len(split) <= inst.robots and all(route_time(inst, r) <= inst.battery - k // w
                                         for k, r in enumerate(split)):
        assert search.excess(split) == 0  # the sorted matching is never worse
        out = search(split, np.random.default_rng(seed))
        assert sorted(j for r in out for j in r) == list(range(1, inst.n_tasks + 1))
        assert staircase_holds(inst, out, w) and search.excess(out) == 0
    assert search.excess(plain, staircase=False) == LocalSearch(inst).excess(plain)


def test_hga_with_stagger_plans_within_the_staircase():
    """An instance whose plan without the option breaks the staircase (a battery of 36)."""
    inst = generate_instance(tasks=30, robots=12, battery=36, seed=1, size=(12, 12),
                             blocked_ratio=0.1, allow_wait=True)
    point = {c: k for k, c in enumerate(inst.tasks, start=1)}
    holds = []
    for w in (0, 1):
        sol = hga.solve(inst, seed=1, stagger=w, generations=5)
        routes = [[point[c] for c in r.tasks] for r in sol.routes if r.tasks]
        assert sol.status == mrta.Status.FEASIBLE
        holds.append(staircase_holds(inst, routes, 1))
    assert holds == [False, True]


@settings(max_examples=10, deadline=None)
@given(seed=st.integers(0, 10_000), w=st.sampled_from([0, 2]))
def test_iterated_local_search_keeps_every_task_within_the_batteries_and_never_worsens(seed, w):
    """The perturbation and the local search around it: every task once, within the
    batteries (the staircase's with ``stagger``) and the fleet, never dearer than the start,
    and the same routing from the same seed."""
    inst = generate_instance(tasks=40, robots=10, battery=60, seed=seed % 50,
                             size=(12, 12), blocked_ratio=0.1)
    search = LocalSearch(inst, stagger=w)
    perm = list(np.random.default_rng(seed).permutation(np.arange(1, inst.n_tasks + 1)))
    start = search(optimal_split(inst, perm))
    if search.excess(start) or len(start) > inst.robots:
        return
    out = perturbed(search, start, np.random.default_rng(seed), patience=2000)
    assert sorted(j for r in out for j in r) == list(range(1, inst.n_tasks + 1))
    assert len(out) <= inst.robots and search.excess(out) == 0
    assert routing_cost(inst, out) <= routing_cost(inst, start) + 1e-9
    assert perturbed(search, start, np.random.default_rng(seed), patience=2000) == out


def test_iterated_local_search_improves_a_local_optimum():
    """From the local search's optimum of the nearest-neighbour split, 60 tasks: the
    perturbations find a cheaper routing (not a stub that hands the start back)."""
    inst = generate_instance(tasks=60, robots=12, battery=60, seed=3, size=(14, 14),
                             blocked_ratio=0.1)
    search = LocalSearch(inst)
    start = search(optimal_split(inst, hga.nearest_tour(inst)))
    out = perturbed(search, start, np.random.default_rng(1), patience=3000)
    assert routing_cost(inst, out) < routing_cost(inst, start)


def test_hga_history_and_progress_carry_the_local_search_steps():
    """After the GA's generations, each better routing of the iterated local search is one
    step of the progress and one (best, mean) entry of the history, its mean its best."""
    inst = generate_instance(tasks=60, robots=12, battery=60, seed=3, size=(14, 14),
                             blocked_ratio=0.1)
    steps: list[int] = []
    sol = hga.solve(inst, seed=2, generations=3, ils_patience=3000,
                    on_progress=lambda p: steps.append(p.step))
    gens = sol.stats["generations"]
    late = [s for s in steps if s > gens]
    assert late and late == list(range(gens + 1, gens + 1 + len(late)))
    assert len(sol.history) == gens + 1 + len(late)
    assert all(m == b for b, m in sol.history[gens + 1:])


def test_iterated_local_search_brings_a_start_over_the_staircase_within_it():
    """A start within the battery but over the staircase is searched, not handed back: the
    instance of the hga test above, from its plain local optimum (which breaks the staircase)."""
    inst = generate_instance(tasks=30, robots=12, battery=36, seed=1, size=(12, 12),
                             blocked_ratio=0.1, allow_wait=True)
    start = LocalSearch(inst)(optimal_split(inst, hga.nearest_tour(inst)))
    search = LocalSearch(inst, stagger=1)
    assert search.excess(start, staircase=False) == 0 and not staircase_holds(inst, start, 1)
    out = perturbed(search, start, np.random.default_rng(1), patience=3000)
    assert sorted(j for r in out for j in r) == list(range(1, inst.n_tasks + 1))
    assert staircase_holds(inst, out, 1) and len(out) <= inst.robots


def test_reserve_cost_ignores_empty_routes(paper):
    search = LocalSearch(paper, reserve=50, reserve_weight=2.0)
    routes = [[1, 2, 3], [4, 5]]
    assert search.reserve_cost([*routes, []]) == search.reserve_cost(routes) > 0
