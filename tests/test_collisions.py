"""The collision-rule module: each rule's events and counts equal a brute-force count over all
robot pairs and steps; its reservation test, its corridor view (the planner's) and its keys
(stagger's) count the same collisions; its conflicts are what conflict-based search branches
on, in the order it takes them; an unknown rule name is one clear error."""

from __future__ import annotations

import itertools
from collections import Counter

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

import mrta
from mrta import collisions
from mrta.collisions import (
    CONFLICT_KINDS,
    MODES,
    RULES,
    SWAP,
    VERTEX,
    CellTable,
    EdgeTable,
    UnknownRule,
    count_by_rule,
    count_paths_by_rule,
    find_conflicts,
    rule,
    rules_of,
)

SETTINGS = settings(max_examples=100, deadline=None,
                    suppress_health_check=[HealthCheck.too_slow])
CELLS = 5  # few cells, so that robots meet often


@st.composite
def grids(draw: st.DrawFn, start_at_depot: bool = False) -> tuple[np.ndarray, int]:
    """(positions, depot): up to 6 robots over up to 9 steps on cells 0..4."""
    k, h = draw(st.integers(0, 6)), draw(st.integers(1, 9))
    depot = draw(st.integers(0, CELLS - 1))
    cells = draw(st.lists(st.integers(0, CELLS - 1), min_size=k * h, max_size=k * h))
    pos = np.array(cells, dtype=np.int64).reshape(k, h)
    if start_at_depot:
        pos[:, 0] = depot
    return pos, depot


def brute(pos: np.ndarray, depot: int) -> list[tuple[str, int, tuple[int, int], tuple[int, ...]]]:
    """Every colliding pair by the rules' words (SPEC §2), in the order conflict-based search
    used to enumerate them: step by step, vertex before swap, pairs in order."""
    out: list[tuple[str, int, tuple[int, int], tuple[int, ...]]] = []
    k, h = pos.shape
    for t in range(h):
        for a, b in itertools.combinations(range(k), 2):
            if pos[a, t] == pos[b, t] != depot:
                out.append(("vertex", t, (a, b), (int(pos[a, t]),)))
        for a, b in itertools.combinations(range(k), 2):
            if t + 1 < h:
                u, v = int(pos[a, t]), int(pos[a, t + 1])
                if u != v and depot not in (u, v) and (pos[b, t], pos[b, t + 1]) == (v, u):
                    out.append(("swap", t, (a, b), (u, v)))
    return out


def event_key(name: str, t: int, cells: tuple[int, ...]) -> tuple[int, tuple[int, ...]]:
    return t, (cells if name == "vertex" else (min(cells), max(cells)))


@SETTINGS
@given(grids())
def test_events_and_counts_equal_the_brute_force_count_over_pairs_and_steps(grid):
    """Per rule: the events (step, cells, pairs) group exactly the colliding pairs, vertex
    n(n-1)/2 per cell and step, swap one per pair, the depot never; the dense count, the
    count from paths of unequal length and the per-rule dictionaries agree."""
    pos, depot = grid
    pairs = brute(pos, depot)
    paths = [list(row[: len(row) - i % 3]) for i, row in enumerate(pos)]  # depot-padded ends
    for name, r in RULES.items():
        mine = [p for p in pairs if p[0] == name]
        expect = Counter(event_key(name, t, cells) for _, t, _, cells in mine)
        events = r.events(pos, depot)
        assert {(t, cells): n for t, cells, n in events} == dict(expect)
        assert events.count == r.count(pos, depot) == len(mine)
        if all(len(p) for p in paths):
            trimmed = collisions.positions(paths, depot, pos.shape[1])
            assert r.count_paths([np.array(p) for p in paths], depot) == r.count(trimmed, depot)
        for t, cells, _ in events:
            robots = {x for _, tt, ab, cc in mine if event_key(name, tt, cc) == (t, cells)
                      for x in ab}
            assert set(r.robots(pos, t, cells)) == robots
        assert not any(depot in cells for _, cells, _ in events)
    both = count_by_rule(pos, depot, CONFLICT_KINDS)
    assert both == {name: sum(p[0] == name for p in pairs) for name in RULES}
    assert count_by_rule(pos, depot, ("swap",)) == {"vertex": 0, "swap": both["swap"]}
    assert count_paths_by_rule([list(row) for row in pos], depot, CONFLICT_KINDS) == both
    assert collisions.total(pos, depot, CONFLICT_KINDS) == len(pairs)
    assert collisions.count_collisions(pos, depot, CONFLICT_KINDS) == (both["vertex"],
                                                                        both["swap"])


@SETTINGS
@given(grids())
def test_conflicts_are_the_colliding_pairs_in_the_order_cbs_enumerated_them(grid):
    """find_conflicts lists every pair of robots in a collision once, earliest first, vertex
    before swap at one step, then by robots (exact/cbs.py branches on the first); a swap's
    cells are the first robot's move."""
    pos, depot = grid
    pairs = brute(pos, depot)
    found = find_conflicts(pos, depot, CONFLICT_KINDS)
    assert [(c.rule, c.t, c.robots, c.cells) for c in found] == pairs
    only_swap = find_conflicts(pos, depot, ["swap"])
    assert [(c.rule, c.t, c.robots, c.cells) for c in only_swap] == [
        p for p in pairs if p[0] == "swap"]
    assert len(set(found)) == len(found)  # hashable and distinct: CBS keeps accepted ones


@SETTINGS
@given(grids())
def test_a_conflicts_constraints_forbid_what_each_robot_does_and_its_pins_hold(grid):
    """Each robot's "avoid" constraint forbids exactly what its path does in the conflict (a
    vertex: being in the cell at t; a swap: its move from t to t+1), and each "take" pins hold
    on its path: the two branches of CBS split the robot's paths in two."""
    pos, depot = grid
    for c in find_conflicts(pos, depot, CONFLICT_KINDS):
        for side, (avoid, take) in enumerate(zip(c.constraints(), c.pins(), strict=True)):
            k = c.robots[side]
            assert avoid.robot == take.robot == k
            path = pos[k]
            broken = [(t, cell) for t, cell in avoid.forbid if path[t] == cell] + [
                (t, a, b) for t, a, b in avoid.no_move if (path[t], path[t + 1]) == (a, b)]
            assert len(broken) == 1 and len(avoid.forbid) + len(avoid.no_move) == 1
            assert take.pin and all(path[t] == cell for t, cell in take.pin)
            assert not take.forbid and not take.no_move and not avoid.pin


def test_the_two_rules_constraints_are_cbss():
    """Vertex: not in / in cell c at t; swap: a not moving u -> v, b not v -> u; pinned at both
    ends of the move."""
    v = collisions.Conflict("vertex", 3, (0, 2), (7,))
    assert v.constraints() == (collisions.Constraint(0, forbid=((3, 7),)),
                               collisions.Constraint(2, forbid=((3, 7),)))
    assert v.pins() == (collisions.Constraint(0, pin=((3, 7),)),
                        collisions.Constraint(2, pin=((3, 7),)))
    s = collisions.Conflict("swap", 4, (1, 3), (5, 6))
    assert s.constraints() == (collisions.Constraint(1, no_move=((4, 5, 6),)),
                               collisions.Constraint(3, no_move=((4, 6, 5),)))
    assert s.pins() == (collisions.Constraint(1, pin=((4, 5), (5, 6))),
                        collisions.Constraint(3, pin=((4, 6), (5, 5))))


@SETTINGS
@given(grids(start_at_depot=True))
def test_the_reservation_test_counts_the_brute_force_collisions_with_the_others(grid):
    """A path that starts on the depot meets, step by step (Rule.meets) and as a whole
    (Rule.path_hits), exactly the collisions the brute force finds between it and the others,
    against a table of the others' paths."""
    pos, depot = grid
    if len(pos) < 1:
        return
    others = [list(row) for row in pos[1:]]
    mine = pos[0]
    pairs = brute(pos, depot)
    for name, r in RULES.items():
        table = r.table(others, depot, CELLS, pos.shape[1] + 2)
        expect = sum(1 for p in pairs if p[0] == name and p[2][0] == 0)
        steps = sum(r.meets(table, t, int(mine[t]), int(mine[t + 1]), depot)
                    for t in range(len(mine) - 1))
        assert steps == r.path_hits(table, mine, depot) == expect
        everyone = r.table([list(row) for row in pos], depot, CELLS, pos.shape[1] + 2)
        assert r.path_hits(everyone, mine, depot) - r.self_hits(mine, depot) == expect


@SETTINGS
@given(grids())
def test_the_corridor_view_counts_what_the_reservation_test_counts(grid):
    """The planner's vectorised view (Rule.corridor) of every move and wait, between every two
    cells at every step, equals Rule.meets; a service's stay sums the steps it spans."""
    pos, depot = grid
    cells = np.arange(CELLS)
    local = np.append(cells, -1)
    nb = np.array([[x for x in range(CELLS) if x != c] for c in range(CELLS)])
    horizon = pos.shape[1] + 2
    for r in RULES.values():
        table = r.table([list(row) for row in pos], depot, CELLS, horizon)
        view = r.corridor(table, cells, local, nb, horizon)
        for t in range(pos.shape[1]):
            at = view.at(t + 1)
            arriving = Counter(view.moves(t))
            for c in range(CELLS):
                here = 0 if at is None else int(at[c])
                assert here == r.meets(table, t, c, c, depot)  # a wait
                for d, a in enumerate(nb[c]):
                    assert here + arriving[(c, d)] == r.meets(table, t, int(a), c, depot)
            for c in range(CELLS):
                per_step = [0 if (x := view.at(u)) is None else int(x[c])
                            for u in range(t, t + 3)]
                assert view.stay(t, t + 3, c) == sum(per_step)


@SETTINGS
@given(grids())
def test_keys_of_held_and_met_entries_count_the_collisions(grid):
    """Stagger's keys: robot 0's met entries (Rule.clashes) found among the others' held
    entries, with multiplicity, are its collisions with them; keys fit int64 here."""
    pos, depot = grid
    if len(pos) < 1:
        return
    pairs = brute(pos, depot)
    for name, r in RULES.items():
        assert r.keys_fit(pos.shape[1], CELLS)
        held = [r.key(*r.entries(row, depot), CELLS) for row in pos[1:]]
        taken = np.sort(np.concatenate([np.zeros(0, dtype=np.int64), *held]))
        t, cells = r.entries(pos[0], depot)
        met = r.key(t, r.clashes(cells), CELLS)
        found = np.searchsorted(taken, met, side="right") - np.searchsorted(taken, met)
        assert int(found.sum()) == sum(1 for p in pairs if p[0] == name and p[2][0] == 0)


def test_an_unknown_rule_name_is_one_clear_error_naming_the_known_rules():
    with pytest.raises(UnknownRule, match=r"unknown collision rule 'edge': expected one of "
                                          r"vertex, swap$"):
        rule("edge")
    with pytest.raises(UnknownRule, match="'edge'"):
        rules_of(["vertex", "edge"])
    assert issubclass(UnknownRule, mrta.MrtaError) and issubclass(UnknownRule, ValueError)
    with pytest.raises(mrta.InstanceError, match="unknown conflict kind 'edge': expected a list "
                                                 r"drawn from \['vertex', 'swap'\]"):
        mrta.Instance("x", 3, 1, (), 0, (2,), 1, 9, conflicts=("edge",))


def test_the_registry_names_each_rule_once_and_everything_derives_from_it():
    """RULES is the one list: CONFLICT_KINDS, the CLI's choices and the instance's check come
    from it; rules_of keeps the registry's order whatever the listed order; mode is named,
    not yet a field."""
    from mrta.cli.args import conflicts as cli_conflicts
    from mrta.instance import CONFLICT_KINDS as INSTANCE_KINDS

    assert CONFLICT_KINDS == INSTANCE_KINDS == tuple(RULES) == ("vertex", "swap")
    assert all(rule(name) is r and r.name == name for name, r in RULES.items())
    assert (VERTEX.holds, SWAP.holds) == ("cells", "edges")
    assert all(r.description and "\n" not in r.description for r in RULES.values())
    assert rules_of(["swap", "vertex"]) == (VERTEX, SWAP) and rules_of([]) == ()
    assert cli_conflicts("swap, vertex") == ("swap", "vertex")
    assert MODES == ("penalty", "forbid")
    assert "mode" not in {f.name for f in __import__("dataclasses").fields(mrta.Instance)}


def test_tables_hold_only_robots_off_the_depot():
    paths = [[0, 1, 2, 0], [0, 2, 1, 1, 0], [0]]
    cells = CellTable.of(paths, 0, 3)
    assert cells.count(np.array([1, 2, 3]), np.array([1, 1, 1])) == 3  # one robot each
    assert cells.count(np.array([0, 3, 4]), np.array([0, 0, 0])) == 0
    edges = EdgeTable.of(paths, 0, 7)
    assert edges.at(1) == [(1, 2), (2, 1)] and edges.at(0) == [] and edges.at(99) == []
