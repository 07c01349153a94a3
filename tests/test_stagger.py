"""Staggered departures: waits at the depot remove collisions for nothing, never add any, and
keep every plan valid."""

from __future__ import annotations

import itertools

import pytest
from conftest import SMALL

import mrta
from mrta.paths.planner import total_collisions
from mrta.paths.routes import PathBook
from mrta.paths.stagger import stagger
from mrta.solution import Route, Solution, Status
from mrta.study.generate import generate_instance
from mrta.validate import validate


def legs(inst, routes):
    book = PathBook(inst)
    return [book.path(r) for r in routes]


def test_one_wait_at_the_depot_clears_the_corridor_and_reaches_the_optimum():
    inst = mrta.read_instance(next(p for p in SMALL if p.stem == "corridor-3x3-wait"))
    paths = legs(inst, [[1], [2]])
    assert total_collisions(inst, paths) > 0
    staggered = stagger(inst, paths)
    report = validate(inst, Solution(inst.name, "test", Status.FEASIBLE, [
        Route((inst.tasks[0],), tuple(staggered[0])), Route((inst.tasks[1],),
                                                            tuple(staggered[1]))]))
    assert report.feasible and report.collisions == 0
    assert report.cost == pytest.approx(144.0)  # the exhaustive optimum (instances/optima.csv)


def test_without_waits_the_paths_are_left_as_they_are():
    inst = mrta.read_instance(next(p for p in SMALL if p.stem == "corridor-3x3"))
    paths = legs(inst, [[1], [2]])
    assert stagger(inst, paths) == paths


@pytest.mark.parametrize("seed", range(6))
def test_staggering_never_adds_a_collision_and_keeps_the_plan_valid(seed):
    inst = generate_instance(tasks=12, robots=12, battery=40, seed=seed, size=(8, 8),
                             blocked_ratio=0.15, allow_wait=True,
                             conflicts=("vertex", "swap") if seed % 2 else ("vertex",))
    routes = [[j] for j in range(1, inst.n_tasks + 1)]  # one robot per task: many meet
    paths = legs(inst, routes)
    staggered = stagger(inst, paths)
    sol = Solution(inst.name, "test", Status.FEASIBLE, [
        Route((inst.tasks[j - 1],), tuple(p)) for (j,), p in zip(routes, staggered, strict=True)])
    report = validate(inst, sol)
    assert report.feasible, report.violations
    assert report.collisions <= total_collisions(inst, paths)
    moves = sum(a != b for p in paths for a, b in itertools.pairwise(p))
    assert report.distance == moves  # the same moves: only waits were added
