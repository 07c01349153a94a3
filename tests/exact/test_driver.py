"""The one driver: both routing masters give every proven optimum, and the one leaf goes on to
the restricted MILP where conflict-based search gives up, beyond 16 tasks as below."""

from __future__ import annotations

import csv
import tomllib

import numpy as np
import pytest
from conftest import INSTANCES

import mrta
from mrta.clock import Deadline, OutOfTime
from mrta.exact.driver import STRATEGIES, solve_with
from mrta.instance import instance_from_dict
from mrta.solution import Status


def proven_optima() -> dict[str, float]:
    """instances/optima.csv and the rule variants' instances/variants/optima.csv."""
    found: dict[str, float] = {}
    for table in (INSTANCES / "optima.csv", INSTANCES / "variants" / "optima.csv"):
        with open(table) as f:
            found.update({row["instance"]: float(row["optimum"]) for row in csv.DictReader(f)})
    return found


@pytest.mark.parametrize("name", sorted(proven_optima()))
@pytest.mark.parametrize("strategy", STRATEGIES)
def test_both_routing_masters_prove_every_known_optimum(strategy, name):
    inst = mrta.read_instance(sorted(INSTANCES.glob(f"**/{name}.toml"))[0])
    sol = solve_with(strategy, inst, time_limit=60)
    assert sol.status == Status.OPTIMAL and sol.proof == "decomposition"
    assert sol.objective == pytest.approx(proven_optima()[name])
    assert sol.stats["routing_master"] == strategy
    assert mrta.validate(inst, sol).feasible


# 17 tasks on two rings, each reached from the depot only through one gate cell. The battery
# (16) is exactly one ring's tour, so there are two robots, one a ring (routing value
# 2 x 60 + 2 x 2 x 16 = 184); without waits both are on the gate at t = 1 and again at t = 15:
# two collisions that no plan avoids, 185.2 (conflict-based search proves it too).
TWO_RINGS = """
name = "two-rings-6x7"
[grid]
width = 6
height = 7
connectivity = 4
rows = ["@.....", "@.@@@.", "@.....", "..@@@@", "@.....", "@.@@@.", "@....."]
[depot]
cell = 19
[tasks]
cells = [8, 2, 4, 6, 12, 18, 16, 15, 3, 32, 39, 41, 42, 36, 30, 28, 27]
service_time = 0
[robots]
count = 17
battery = 16
[motion]
allow_wait = false
"""


def test_beyond_16_tasks_a_partition_the_search_gives_up_on_goes_to_the_restricted_milp(
        monkeypatch):
    import mrta.exact.leaf as leaf
    from mrta.exact.cbs import GiveUp

    built: list[int] = []
    real_build = leaf.build

    def spy(inst, **kwargs):
        built.append(sum(len(s) for s in kwargs["assignment"]))
        return real_build(inst, **kwargs)

    def gives_up(*args, **kwargs):
        raise GiveUp("test")

    monkeypatch.setattr(leaf, "settle", gives_up)
    monkeypatch.setattr(leaf, "build", spy)
    inst = instance_from_dict(tomllib.loads(TWO_RINGS))
    assert inst.n_tasks == 17
    sol = solve_with("branch-and-price", inst, time_limit=60)
    assert built == [17] and sol.stats["milp_calls"] == 1 and sol.stats["cbs_gave_up"] >= 1
    assert sol.status == Status.OPTIMAL and sol.objective == pytest.approx(185.2)
    assert (sol.robots_used, sol.collisions) == (2, 2) and mrta.validate(inst, sol).feasible


def test_log_reaches_the_restricted_milp(monkeypatch):
    """``log`` is passed to HiGHS in the leaf's MILP (here on the 4-task instance of
    test_exact where the search is made to give up)."""
    from test_exact import WAIT_AT_DEPOT, from_toml

    import mrta.exact.leaf as leaf
    from mrta.exact.cbs import GiveUp

    logs: list[bool] = []
    real = leaf.solve_model

    def spy(model, **kwargs):
        logs.append(kwargs["log"])
        return real(model, **{**kwargs, "log": False})

    def gives_up(*args, **kwargs):
        raise GiveUp("test")

    monkeypatch.setattr(leaf, "settle", gives_up)
    monkeypatch.setattr(leaf, "solve_model", spy)
    sol = solve_with("subset", from_toml(WAIT_AT_DEPOT), log=True)
    assert logs and all(logs) and sol.status == Status.OPTIMAL


def test_the_order_enumeration_answers_to_the_clock():
    """The enumeration of task orders used to run past the time limit (100 tasks); a passed
    deadline now stops it (Held-Karp's layers) with the clock's OutOfTime."""
    from mrta.exact.cbs import Orders

    rng = np.random.default_rng(0)
    pts = rng.integers(0, 30, size=(11, 2))
    d = np.abs(pts[:, None, :] - pts[None, :, :]).sum(axis=2)
    with pytest.raises(OutOfTime):
        Orders(d, range(1, 11), Deadline(0.0))
    assert Orders(d, range(1, 4), Deadline.never()).within(0).get(0) is not None


@pytest.mark.parametrize("held_karp", [True, False])
@pytest.mark.parametrize("seed", [0, 1, 2])
@pytest.mark.parametrize("slack", [0, 2, 5, 10])
def test_the_order_enumeration_finds_every_order_within_the_slack(seed, slack, held_karp,
                                                                  monkeypatch):
    """Against every permutation of 8 tasks on Manhattan distances (which keep the triangle
    inequality that the depth-first search's bounds use): Held-Karp's best-first stream, and
    the depth-first search it hands over to beyond HELD_KARP_MAX tasks."""
    import itertools

    from mrta.exact import cbs

    if not held_karp:
        monkeypatch.setattr(cbs, "HELD_KARP_MAX", 7)
    rng = np.random.default_rng(seed)
    pts = rng.integers(0, 12, size=(9, 2))
    d = np.abs(pts[:, None, :] - pts[None, :, :]).sum(axis=2)

    def tour(order):
        stops = [0, *order, 0]
        return sum(int(d[a, b]) for a, b in itertools.pairwise(stops))

    every = {o: tour(o) for o in itertools.permutations(range(1, 9))}
    shortest = min(every.values())
    want = {o for o, t in every.items() if t <= shortest + slack}
    assert cbs.Orders(d, range(1, 9)).shortest == shortest
    if not held_karp and len(want) > cbs.MAX_ORDERS:  # enumerated up front: past the limit
        with pytest.raises(cbs.GiveUp):
            cbs.Orders(d, range(1, 9)).within(slack)
        return
    stream = cbs.Orders(d, range(1, 9)).within(slack)
    made = []  # one at a time, cheapest first, each at its tour's length
    while (item := stream.get(len(made))) is not None:
        made.append(item)
    assert {o for _, o in made} == want and len(made) == len(want)
    assert [t for t, _ in made] == sorted(every[o] for o in want)
    assert all(every[o] == t for t, o in made)


@pytest.mark.parametrize("strategy", STRATEGIES)
def test_both_routing_masters_prove_that_no_routing_fits_the_battery_and_fleet(strategy):
    """Three corner tasks, one robot, a battery for two of them at most: infeasible, proven
    (branch-and-price: the root's bound exceeds the dearest routing of one robot)."""
    inst = instance_from_dict(tomllib.loads(
        'name = "tri"\n[grid]\nwidth = 3\nheight = 3\nblocked = []\n[depot]\ncell = 5\n'
        '[tasks]\ncells = [1, 3, 9]\n[robots]\ncount = 1\nbattery = 11\n'))
    sol = solve_with(strategy, inst)
    assert sol.status == Status.INFEASIBLE and sol.routes == [] and sol.bound is None


def _cheapest_path(inst, order, cons):
    """Exhaustive reference for the conflict-based search's low level: the fewest moves of a
    path from the depot serving ``order`` (points) and back within the battery under
    ``cons``, over every (time, cell, stage, service steps left) state, None if there is none.
    A robot may wait (where allowed) except on the depot after leaving it, serves a task by
    staying in its cell for the service time (at once when 0), and ends on entering the
    depot with every task served, after the last pinned step."""
    g, depot, s = inst.grid, inst.depot, inst.service_time
    cells = [inst.tasks[j - 1] for j in order]
    m = len(cells)
    last_pin = max((t for t, _ in cons.pin), default=-1)
    pins = dict(cons.pin)

    def allowed(t, cell):
        return (t, cell) not in cons.forbid and pins.get(t, cell) == cell

    free = np.flatnonzero(g.free)
    nbrs = {int(c): [int(x) for x in row if x >= 0]
            for c, row in zip(free, g.neighbors_of(free), strict=True)}
    states = {(depot, 0, 0): 0}  # (cell, stage, service steps left) -> fewest moves
    best = None
    for t in range(inst.battery):
        nxt: dict[tuple[int, int, int], int] = {}

        def reach(key, moves, nxt=nxt):
            if key not in nxt or moves < nxt[key]:
                nxt[key] = moves

        for (cell, k, left), moves in states.items():
            if left:  # serving: stay
                if allowed(t + 1, cell):
                    reach((cell, k + (left == 1), left - 1), moves)
                continue
            if k < m and cell == cells[k] and s == 0:
                raise AssertionError("instant services are settled on arrival")
            if k < m and cell == cells[k] and allowed(t + 1, cell):  # start a service
                reach((cell, k + (s == 1), s - 1), moves)
            if inst.allow_wait and (cell != depot or k == 0) and allowed(t + 1, cell):
                reach((cell, k, 0), moves)
            for nbr in nbrs[cell]:
                if (t, cell, nbr) in cons.no_move:
                    continue
                if nbr == depot:
                    if k == m and t + 1 > last_pin:
                        best = moves + 1 if best is None else min(best, moves + 1)
                    continue
                if not allowed(t + 1, nbr):
                    continue
                k2 = k
                while s == 0 and k2 < m and nbr == cells[k2]:
                    k2 += 1
                reach((nbr, k2, 0), moves + 1)
        states = nxt
    return best


@pytest.mark.parametrize("seed", range(16))
def test_the_low_level_finds_the_cheapest_constrained_path(seed):
    """LowLevel.best (lazy orders, per-order corridors, the compiled kernel) against the
    exhaustive reference above, under random vertex, pin and move constraints, over every
    order of three tasks on a 4 x 4 grid with a wall, with and without waits and services."""
    import itertools

    from mrta.exact import cbs

    rng = np.random.default_rng(seed)
    wait, service = bool(seed % 2), int(seed // 2 % 4)
    inst = instance_from_dict(tomllib.loads(
        'name = "low"\n[grid]\nwidth = 4\nheight = 4\nrows = ["....", ".@@.", "....", "...."]\n'
        f'[depot]\ncell = 13\n[tasks]\ncells = [1, 4, 8]\nservice_time = {service}\n'
        f'[robots]\ncount = 1\nbattery = {16 + 2 * service}\n'
        f'[motion]\nallow_wait = {str(wait).lower()}\n'))
    free = [int(c) for c in np.flatnonzero(inst.grid.free)]
    orders = cbs.Orders(inst.paths.matrix, (1, 2, 3)).within(inst.battery)
    for _ in range(4):
        cons, path = cbs.Constraints(), None
        for _ in range(5):  # each constraint on the path the last one left, as CBS adds them
            kind = int(rng.integers(3))
            t = int(rng.integers(1, len(path) - 1 if path is not None and len(path) > 2 else 12))
            here = path[t] if path is not None and t < len(path) else free[
                int(rng.integers(len(free)))]
            if kind == 0:
                cons = cbs.Constraints(cons.forbid | {(t, here)}, cons.pin, cons.no_move)
            elif kind == 1 and not any(u == t for u, _ in cons.pin):
                cell = free[int(rng.integers(len(free)))]
                cons = cbs.Constraints(cons.forbid, cons.pin | {(t, cell)}, cons.no_move)
            elif path is not None and t + 1 < len(path) and path[t] != path[t + 1]:
                cons = cbs.Constraints(cons.forbid, cons.pin,
                                       cons.no_move | {(t, path[t], path[t + 1])})
            want = [_cheapest_path(inst, o, cons) for o in itertools.permutations((1, 2, 3))]
            least = min((w for w in want if w is not None), default=None)
            low = cbs.LowLevel(inst, orders, inst.battery, inst.battery)
            cost, path = low.best(cons)
            if least is None:
                assert path is None, cons
                break
            assert cost == pytest.approx(inst.distance_cost * least), cons
            assert path[0] == path[-1] == inst.depot and len(path) - 1 <= inst.battery
            for u, c in cons.pin:
                assert path[u] == c
            for u, c in cons.forbid:
                assert u >= len(path) or path[u] != c
            for u, a, b in cons.no_move:
                assert u + 1 >= len(path) or (path[u], path[u + 1]) != (a, b)


def test_a_partition_gets_a_share_of_the_time_left_and_is_retried_at_the_end(monkeypatch):
    """One partition's collision search gets half the time left, not the whole run (at 100
    tasks one partition took all of 600 s and the tree made 2 nodes); one left unsettled
    keeps its floor as the run's open bound, is not searched again when the master hands it
    over again, and is retried with all the time left once the master has ended."""
    import mrta.exact.driver as driver
    from mrta.clock import Budget
    from mrta.exact.leaf import Settled
    from mrta.exact.partition import Leaf

    inst = mrta.read_instance(INSTANCES / "paper" / "li2017-open.toml")
    calls: list[float] = []

    def settle(inst, routes, value, incumbent, deadline, stats, **kwargs):
        calls.append(deadline.left())
        return Settled(None, len(calls) > 1, value + 2.0 * len(calls))

    monkeypatch.setattr(driver, "settle_partition", settle)
    run = driver._Run(inst, Budget.starting_now(100.0), None, None, False, False)
    run.best_cost = 300.0
    leaf = Leaf([[1, 2], [3]], 200.0)
    assert run.leaf(leaf) == 202.0 and run.open_bound == 202.0
    assert run.leaf(Leaf([[3], [2, 1]], 200.0)) == 202.0 and len(calls) == 1  # the same one
    assert 45.0 < calls[0] <= 50.0
    run.retry()
    assert len(calls) == 2 and calls[1] > 95.0
    assert run.open_bound == float("inf") and run.stats["leaf_retries"] == 1
    assert run.leaf(leaf) == 204.0  # settled at its new value, as the retry found


def test_a_partition_whose_floor_reaches_the_incumbent_is_not_retried(monkeypatch):
    import mrta.exact.driver as driver
    from mrta.clock import Budget
    from mrta.exact.leaf import Settled
    from mrta.exact.partition import Leaf

    inst = mrta.read_instance(INSTANCES / "paper" / "li2017-open.toml")
    monkeypatch.setattr(driver, "settle_partition",
                        lambda *a, **k: Settled(None, False, 300.0))
    run = driver._Run(inst, Budget.starting_now(100.0), None, None, False, False)
    run.best_cost = 300.0
    run.leaf(Leaf([[1, 2], [3]], 200.0))
    run.retry()
    assert "leaf_retries" not in run.stats


@pytest.mark.parametrize("first", [True, False])
def test_the_incumbents_routes_are_first_columns_or_join_after_the_root(first, monkeypatch):
    """Up to FIRST_COLUMNS_TASKS the incumbent's routes are in the root's first LP; above it
    they are held back until the root's column generation has ended, then join; both prove."""
    from mrta.exact import branching, driver
    from mrta.exact.route_master import RouteMaster, canonical

    monkeypatch.setattr(driver, "FIRST_COLUMNS_TASKS", 1000 if first else 0)
    seen: list[tuple[set[tuple[int, ...]], list[tuple[int, ...]]]] = []
    trees: list[branching.RoutingTree] = []
    solve_node = branching.RoutingTree.solve_node

    def spy(self, node, deadline):
        if not seen:
            seen.append((set(self.master.keys), list(self.after_root)))
            trees.append(self)
        return solve_node(self, node, deadline)

    monkeypatch.setattr(branching.RoutingTree, "solve_node", spy)
    added: list[list[tuple[int, ...]]] = []
    add = RouteMaster.add

    def add_spy(self, routes, forbidden=None):
        routes = list(routes)
        added.append([tuple(r) for r in routes])
        return add(self, routes, forbidden)

    monkeypatch.setattr(RouteMaster, "add", add_spy)
    inst = instance_from_dict(tomllib.loads(TWO_RINGS))  # the incumbent: two rings
    sol = solve_with("branch-and-price", inst, time_limit=60)
    assert sol.status == Status.OPTIMAL and sol.objective == pytest.approx(185.2)
    keys, held = seen[0]
    multi = [canonical(r) for r in held if len(r) > 1]
    if first:
        assert not held and any(len(k) > 1 for k in keys)  # in the first LP
    else:
        assert multi and not set(multi) & keys  # routes of several tasks, not yet columns
        assert held in added and not trees[0].after_root  # then joined, once
