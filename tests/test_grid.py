"""The grid: legal moves, corner cutting, the depot not passable, and Floyd = BFS."""

from __future__ import annotations

import itertools

import numpy as np
import pytest
from conftest import shared_map

import mrta
from mrta.grid import UNREACHABLE, Grid, shortest_paths
from mrta.movingai import read_map
from mrta.study.generate import generate_instance


def grid_from(rows: list[str], connectivity: int) -> Grid:
    free = np.array([[c == "." for c in r] for r in rows], dtype=bool).ravel()
    return Grid(len(rows[0]), len(rows), free, connectivity)


def neighbours(g: Grid, cell: int) -> set[int]:
    return {int(x) for x in g.neighbors[cell] if x >= 0}


def test_four_and_eight_neighbourhoods_of_a_centre_cell():
    g4, g8 = grid_from(["...", "...", "..."], 4), grid_from(["...", "...", "..."], 8)
    assert neighbours(g4, 4) == {1, 3, 5, 7}
    assert neighbours(g8, 4) == {0, 1, 2, 3, 5, 6, 7, 8}
    assert neighbours(g8, 0) == {1, 3, 4}


def test_no_corner_cutting_past_a_blocked_cell():
    """A diagonal step needs both orthogonal cells it passes free."""
    g = grid_from([".@.", "...", "..."], 8)
    assert 1 not in neighbours(g, 0)
    assert 4 not in neighbours(g, 0) and 4 not in neighbours(g, 2)  # both pass cell 1
    assert 6 in neighbours(g, 4) and 0 in neighbours(g, 3)


def test_blocked_cells_have_no_moves_and_cannot_be_entered():
    g = grid_from(["...", ".@.", "..."], 8)
    assert neighbours(g, 4) == set()
    assert all(4 not in neighbours(g, c) for c in range(9))


def test_grid_edges_do_not_wrap():
    g = grid_from(["....", "...."], 8)
    assert neighbours(g, 3) == {2, 6, 7}
    assert neighbours(g, 4) == {0, 1, 5}


def test_no_shortest_path_passes_through_the_depot(small):
    """open-3x3: the depot is the centre, so corner to corner takes 3 moves, not 2."""
    inst = small["open-3x3"]
    assert inst.paths.matrix[1, 2] == 3
    path = inst.paths.path(1, 2)
    assert inst.depot not in path and len(path) == 4


@pytest.mark.parametrize("connectivity", [4, 8])
@pytest.mark.parametrize("seed", range(6))
def test_floyd_and_bfs_give_the_same_distances(seed, connectivity):
    inst = generate_instance(tasks=8, robots=8, battery=200, seed=seed, size=(13, 11),
                             blocked_ratio=0.25, connectivity=connectivity)
    a = shortest_paths(inst.grid, inst.points, "floyd")
    b = shortest_paths(inst.grid, inst.points, "bfs")
    assert np.array_equal(a.dist, b.dist)
    assert np.array_equal(a.matrix, b.matrix)


@pytest.mark.parametrize("name", ["maze-32-32-2.map", "room-32-32-4.map"])
def test_floyd_and_bfs_agree_on_benchmark_maps(name):
    inst = generate_instance(tasks=10, robots=10, battery=500, seed=3, map_path=shared_map(name))
    a = shortest_paths(inst.grid, inst.points, "floyd")
    b = shortest_paths(inst.grid, inst.points, "bfs")
    assert np.array_equal(a.matrix, b.matrix)


@pytest.mark.parametrize("method", ["floyd", "bfs"])
def test_recovered_paths_are_legal_and_as_long_as_the_distance(method):
    inst = generate_instance(tasks=6, robots=6, battery=200, seed=11, size=(12, 12),
                             blocked_ratio=0.2, connectivity=8)
    sp = shortest_paths(inst.grid, inst.points, method)
    for i in range(len(inst.points)):
        for j in range(len(inst.points)):
            path = sp.path(i, j)
            assert path[0] == inst.points[i] and path[-1] == inst.points[j]
            assert len(path) - 1 == sp.matrix[i, j]
            assert all(inst.grid.is_move(a, b) for a, b in itertools.pairwise(path))
            assert inst.depot not in path[1:-1]


def test_auto_picks_bfs_on_a_large_map():
    path = shared_map("warehouse-10-20-10-2-1.map")
    free = read_map(path)
    assert int(free.sum()) == 5699
    inst = generate_instance(tasks=5, robots=5, battery=1000, seed=1, map_path=path)
    assert inst.paths.method == "bfs"


def test_unknown_method_is_refused(paper):
    with pytest.raises(ValueError, match="unknown shortest-path method"):
        shortest_paths(paper.grid, paper.points, "dijkstra-ish")


def test_paper_distances_match_the_papers_route(paper: mrta.Instance):
    """The paper's R1 (264-245-196-235-267-264) walks 15 moves; so do our shortest legs."""
    d = paper.paths.matrix
    order = [paper.tasks.index(c - 1) + 1 for c in (245, 196, 235, 267)]
    legs = [0, *order, 0]
    assert sum(int(d[a, b]) for a, b in itertools.pairwise(legs)) == 15


@pytest.mark.parametrize("method", ["floyd", "bfs"])
def test_no_path_is_the_unreachable_sentinel_in_distances_and_matrix(method):
    """Blocked cells, and tasks reachable from each other only through the depot, are at
    distance UNREACHABLE (more than any battery), the same for both back ends."""
    rows = ["..@..", ".....", "..@.."]  # the depot at the centre is the only way across
    free = np.array([[c == "." for c in r] for r in rows], dtype=bool).ravel()
    g = Grid(5, 3, free, 8)
    sp = shortest_paths(g, np.array([7, 0, 4]), method)
    assert sp.row(0)[2] == UNREACHABLE  # a blocked cell
    assert sp.row(1)[4] == UNREACHABLE  # across the depot
    assert sp.matrix[1, 2] == sp.matrix[2, 1] == UNREACHABLE
    assert sp.matrix[0, 1] == sp.matrix[1, 0] == 2 and not sp.has_leg(1, 2)
