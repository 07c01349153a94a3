"""Column generation, branch-and-price and conflict-based search: each proven bound is never
above a feasible cost, the labelling is exact where it claims to be, and branch-and-price
reproduces the proven optima (routing and full)."""

from __future__ import annotations

import csv
import itertools
import math
import time
from typing import Any

import numpy as np
import pytest
from conftest import INSTANCES

import mrta
from mrta.exact.branching import Node, RoutingTree
from mrta.exact.cbs import settle
from mrta.exact.driver import solve_with
from mrta.exact.partition import Leaf
from mrta.exact.route_master import Edge, NodeRows, cut_hits, cut_memory, route_edges
from mrta.grid import UNREACHABLE
from mrta.paths.routing_bound import routing_optimum
from mrta.solution import Status
from mrta.study.generate import generate_instance


def tree_of(inst: mrta.Instance, incumbent: float = math.inf, ng: int = 8) -> RoutingTree:
    return RoutingTree(inst.paths.matrix, n_tasks=inst.n_tasks, service=inst.service_time,
                       battery=inst.battery, robots=inst.robots,
                       robots_lower=inst.robots_lower_bound(), fixed_cost=inst.fixed_cost,
                       distance_cost=inst.distance_cost, unreachable=UNREACHABLE,
                       incumbent=incumbent, ng_size=ng)


def run_routing(tree: RoutingTree) -> tuple[float, bool, list[float]]:
    """The tree run to its end with every leaf at its routing value (no collisions):
    (bound, finished, the leaves' values)."""
    values: list[float] = []

    def leaf(lf: Leaf) -> float:
        values.append(lf.value)
        tree.improve(lf.value)
        return lf.value

    bound, finished, _ = tree.run(leaf, None)
    return bound, finished, values


def optima() -> dict[str, float]:
    with open(INSTANCES / "optima.csv") as f:
        return {row["instance"]: float(row["optimum"]) for row in csv.DictReader(f)}


def instance_named(name: str) -> mrta.Instance:
    return mrta.read_instance(sorted(INSTANCES.glob(f"**/{name}.toml"))[0])


def test_labelling_with_full_ng_sets_finds_the_cheapest_elementary_route():
    """Against enumeration of every elementary route, with random duals: the least reduced
    cost is exact (full ng-sets) and a lower bound with small ng-sets."""
    inst = generate_instance(size=(8, 8), tasks=7, robots=7, battery=30, seed=3)
    rng = np.random.default_rng(0)
    for ng in (7, 2):
        tree = tree_of(inst, ng=ng)
        pr = tree.pricer
        for _ in range(3):
            duals = rng.uniform(0, 30, inst.n_tasks)
            carc = pr.arc_costs(duals)
            allowed = pr.exists.copy()
            comp = pr.completion(carc, allowed)
            _, _, least, complete = pr.price(carc, allowed, comp, inst.fixed_cost,
                                             relaxed=False, tol=-1e9)
            assert complete
            brute = math.inf
            for k in range(1, inst.n_tasks + 1):
                for route in itertools.permutations(range(1, inst.n_tasks + 1), k):
                    stops = [0, *route, 0]
                    if sum(int(pr.tarc[a, b]) for a, b in itertools.pairwise(stops)) > \
                            inst.battery:
                        continue
                    brute = min(brute, inst.fixed_cost + sum(
                        carc[a, b] for a, b in itertools.pairwise(stops)))
            q = pr.bound(carc, allowed, comp, inst.fixed_cost)
            assert q <= least + 1e-9
            if ng == 7:
                assert least == pytest.approx(brute)
            else:
                assert least <= brute + 1e-9


def cheapest_elementary_route(pr, carc: np.ndarray, start: float, battery: int,
                               cuts: list[tuple[int, int, int]], pen: np.ndarray) -> float:
    """The least reduced cost of an elementary route within the battery, by dynamic
    programming over (tasks visited, last task, time), a subset-row cut paying its penalty
    once per two visits to its tasks."""
    n = carc.shape[0] - 1
    reach = np.full((1 << n, n + 1, battery + 1), math.inf)  # cost to be at `last` at t
    reach[0, 0, 0] = start
    best = math.inf
    for seen in range(1 << n):
        for last in range(n + 1):
            row = reach[seen, last]
            if not np.isfinite(row).any():
                continue
            if seen:
                home = int(pr.tarc[last, 0])
                paid = sum(p * (sum(seen >> (t - 1) & 1 for t in cut) // 2)
                           for cut, p in zip(cuts, pen, strict=True))
                if pr.exists[last, 0] and home <= battery:
                    best = min(best, row[: battery + 1 - home].min() + carc[last, 0] + paid)
            for j in range(1, n + 1):
                step = int(pr.tarc[last, j])
                if seen >> (j - 1) & 1 or not pr.exists[last, j] or step > battery:
                    continue
                into = reach[seen | 1 << (j - 1), j]
                np.minimum(into[step:], row[: battery + 1 - step] + carc[last, j],
                           out=into[step:])
    return best


def cheapest_ng_route(pr, carc: np.ndarray, start: float, battery: int,
                      cuts: list[tuple[int, int, int]], pen: np.ndarray,
                      memories: list[set[int]] | None = None) -> float:
    """The least reduced cost of an ng-route within the battery by dynamic programming over
    every state a label can be in (task, memory, parity of the visits to each cut, time) with
    no dominance at all: the reference for the labelling's dominance rules. A cut's parity is
    forgotten on a task out of its memory (``memories``; None: every task)."""
    kept = memories or [set(range(carc.shape[0]))] * len(cuts)
    ng = [set(int(x) for x in row if x >= 0) for row in pr.ng]
    at: dict[tuple[int, frozenset[int], tuple[int, ...]], dict[int, float]] = {
        (0, frozenset(), (0,) * len(cuts)): {0: start}}
    best = math.inf
    for t in range(battery + 1):  # every arc takes a step or more: states in order of time
        for (i, memory, parity), costs in list(at.items()):
            if t not in costs:
                continue
            cost = costs[t]
            if i and pr.exists[i, 0] and t + int(pr.tarc[i, 0]) <= battery:
                best = min(best, cost + carc[i, 0])
            for j in range(1, carc.shape[0]):
                step = int(pr.tarc[i, j])
                if j in memory or not pr.exists[i, j] or t + step > battery:
                    continue
                visits = [(cut, p, odd and (j in cut or j in mem))
                          for cut, p, odd, mem in zip(cuts, pen, parity, kept, strict=True)]
                paid = cost + carc[i, j] + sum(p for cut, p, odd in visits if j in cut and odd)
                flip = tuple(odd ^ (j in cut) for cut, _, odd in visits)
                key = (j, frozenset((memory & ng[j]) | {j}), flip)
                slot = at.setdefault(key, {})
                slot[t + step] = min(slot.get(t + step, math.inf), paid)
    return best


def priced(pr, rng: np.random.Generator, n_cuts: int, most: float,
           memories: list[set[int]] | None = None
           ) -> tuple[np.ndarray, list[tuple[int, int, int]], np.ndarray, float]:
    """One exact labelling at random duals with ``n_cuts`` random subset-row cuts of
    penalties up to ``most`` (and ``memories``, None: every task): (arc costs, cuts,
    penalties, least reduced cost)."""
    n = pr.n1 - 1
    carc = pr.arc_costs(rng.uniform(0, 30, n))
    cuts = [tuple(int(x) for x in rng.choice(np.arange(1, n + 1), 3, replace=False))
            for _ in range(n_cuts)]
    pen = rng.uniform(0, most, n_cuts)
    pr.set_cuts(cuts, -pen, memories)
    allowed = pr.exists.copy()
    comp = pr.completion(carc, allowed)
    _, _, least, complete = pr.price(carc, allowed, comp, pr.fixed_cost, relaxed=False,
                                     tol=-1e9)
    assert complete
    return carc, cuts, pen, least


def test_labelling_with_memories_wider_than_its_list_keys_is_exact():
    """Eleven tasks with ng-sets of all eleven (memories wider than the 8 bits that key the
    label lists), with and without subset-row cuts: the least reduced cost is that of
    enumeration over elementary routes."""
    inst = generate_instance(size=(8, 8), tasks=11, robots=11, battery=36, seed=3)
    rng = np.random.default_rng(1)
    for trial in range(6):
        pr = tree_of(inst, ng=11).pricer
        carc, cuts, pen, least = priced(pr, rng, 6 if trial % 2 else 0, 20.0)
        assert least == pytest.approx(
            cheapest_elementary_route(pr, carc, inst.fixed_cost, inst.battery, cuts, pen))


def test_the_labelling_s_dominance_keeps_the_cheapest_ng_route_with_cuts():
    """Small ng-sets and subset-row cuts: the least reduced cost is that of a search over
    every state with no dominance at all (so each dominance rule, memory and cut parity
    both ways, is tested where it bites)."""
    inst = generate_instance(size=(8, 8), tasks=8, robots=8, battery=30, seed=5)
    rng = np.random.default_rng(1)
    for _ in range(30):
        pr = tree_of(inst, ng=3).pricer
        carc, cuts, pen, least = priced(pr, rng, 5, 40.0)
        assert least == pytest.approx(
            cheapest_ng_route(pr, carc, inst.fixed_cost, inst.battery, cuts, pen))


def test_the_labelling_prices_limited_memory_cuts_as_the_columns_count_them():
    """Limited-memory cuts (random memories of a few tasks): the least reduced cost is that
    of the search over every state with no dominance, and each route the labelling returns
    costs, with its coefficients by the master's rule (cut_hits), what the labelling says."""
    inst = generate_instance(size=(8, 8), tasks=8, robots=8, battery=30, seed=5)
    rng = np.random.default_rng(2)
    forgot = 0
    for _ in range(30):
        pr = tree_of(inst, ng=3).pricer
        memories = [set(int(x) for x in rng.choice(np.arange(1, 9), 2, replace=False))
                    for _ in range(5)]
        carc, cuts, pen, least = priced(pr, rng, 5, 40.0, memories)
        assert least == pytest.approx(
            cheapest_ng_route(pr, carc, inst.fixed_cost, inst.battery, cuts, pen, memories))
        routes, costs, _, _ = pr.price(carc, pr.exists.copy(), pr.completion(carc, pr.exists),
                                       inst.fixed_cost, relaxed=False, tol=-1e9,
                                       max_routes=20)
        for route, rc in zip(routes, costs, strict=True):
            stops = [0, *route, 0]
            hits = [cut_hits(route, tri, {*tri, *mem}) for tri, mem in zip(cuts, memories,
                                                                           strict=True)]
            forgot += sum(h < sum(route.count(j) for j in tri) // 2
                          for h, tri in zip(hits, cuts, strict=True))
            assert rc == pytest.approx(inst.fixed_cost + sum(
                carc[a, b] for a, b in itertools.pairwise(stops)) + float(np.dot(hits, pen)))
    assert forgot  # some route's count was cut short by a memory: the rule was exercised


def test_a_cut_s_coefficient_forgets_out_of_its_memory():
    """cut_hits: every second visit to the triplet, counted afresh after a task out of the
    memory; the least memory (cut_memory) keeps each given route's full coefficient."""
    tri = (1, 2, 3)
    assert cut_hits((1, 4, 2, 5, 3, 1), tri, set(range(1, 6))) == 2  # floor(4 / 2)
    assert cut_hits((1, 4, 2), tri, {1, 2, 3}) == 0  # 4 is forgotten between the visits
    assert cut_hits((1, 4, 2), tri, {1, 2, 3, 4}) == 1
    assert cut_hits((1, 2, 6, 3), tri, {1, 2, 3}) == 1  # the third visit is alone
    routes = [(1, 4, 2, 7, 3), (5, 3, 6, 8, 1)]
    memory = cut_memory(routes, tri)
    assert memory == {1, 2, 3, 4, 6, 8}
    assert [cut_hits(r, tri, memory) for r in routes] == [1, 1]


def test_dropping_slack_cuts_keeps_the_lp_s_value():
    """The cuts slack in the LP (basic, zero dual) go; the LP's value is the same after, and
    the rows left keep their cuts' coefficients (re-solved from scratch: the same value)."""
    inst = generate_instance(size=(10, 10), blocked_ratio=0.1, tasks=12, robots=12,
                             battery=40, seed=1)
    tree = tree_of(inst)
    m = tree.master
    res = tree.solve_node(Node(-math.inf, 0, NodeRows((1, 12))), None)
    assert res.converged and res.x is not None
    every = set(range(1, 13))
    for tri in itertools.islice(itertools.combinations(range(1, 13), 3), 0, 220, 11):
        m.add_cut(tri, every)
    assert m.solve(None)
    z, x, _ = m.values()
    xr = m.route_x(x)

    def activity(tri: tuple[int, int, int]) -> float:
        return sum(cut_hits(r, tri, every) * v for r, v in zip(m.routes, xr, strict=True))

    # a row below its bound has its slack basic (a nonbasic slack is at the bound)
    slack = {tri for tri in m.cuts if activity(tri) < 1 - 1e-7}
    assert slack
    m.drop_inactive_cuts()
    assert not slack & set(m.cuts)
    assert m.solve(None) and m.values()[0] == pytest.approx(z)
    m.h.clearSolver()
    assert m.solve(None) and m.values()[0] == pytest.approx(z)
    assert m.h.getNumRow() == m.n_rows
    xr = m.route_x(m.values()[1])
    rows = np.asarray(m.h.getSolution().row_value)
    for tri, row in zip(m.cuts, m.cut_rows, strict=True):  # each row still its cut's
        assert rows[row] == pytest.approx(activity(tri))


def test_a_labelling_past_its_work_budget_stops_and_says_it_is_not_complete():
    """The work budget (extensions, dominance comparisons, joins) is what keeps an exact
    pricing within a deadline: cut short, it claims no exact least reduced cost."""
    inst = generate_instance(size=(8, 8), tasks=7, robots=7, battery=30, seed=3)
    pr = tree_of(inst, ng=7).pricer
    carc = pr.arc_costs(np.full(inst.n_tasks, 25.0))
    allowed = pr.exists.copy()
    comp = pr.completion(carc, allowed)
    _, _, least, complete = pr.price(carc, allowed, comp, inst.fixed_cost, relaxed=False,
                                     tol=-1e9)
    full = pr.work
    assert complete and full > 100
    _, _, cut_least, cut_complete = pr.price(carc, allowed, comp, inst.fixed_cost,
                                             relaxed=False, tol=-1e9, max_work=full // 10)
    assert not cut_complete
    assert full // 10 < pr.work < full
    assert cut_least >= least - 1e-9  # it saw fewer routes: its least is no lower


def test_edge_bounds_are_below_every_route_through_the_edge():
    """Arc elimination's bound on a route through an edge, against every elementary route
    with random task and edge duals: never above the route's reduced cost."""
    inst = generate_instance(size=(8, 8), tasks=6, robots=6, battery=26, seed=5)
    tree = tree_of(inst, ng=6)
    pr = tree.pricer
    rng = np.random.default_rng(1)
    n1 = inst.n_tasks + 1
    tight = 0
    for _ in range(4):
        edge_duals = np.triu(rng.uniform(-6, 6, (n1, n1)), 1)
        carc = pr.arc_costs(rng.uniform(0, 30, inst.n_tasks), edge_duals)
        allowed = pr.exists.copy()
        start = inst.fixed_cost - rng.uniform(0, 20)
        lb = pr.edge_bounds(carc, allowed, pr.completion(carc, allowed), start)
        assert lb is not None
        least = {}
        for k in range(1, inst.n_tasks + 1):
            for route in itertools.permutations(range(1, n1), k):
                stops = [0, *route, 0]
                if sum(int(pr.tarc[a, b]) for a, b in itertools.pairwise(stops)) > \
                        inst.battery:
                    continue
                rc = start + sum(carc[a, b] for a, b in itertools.pairwise(stops))
                for e in route_edges(route):
                    assert lb[e] <= rc + 1e-9
                    least[e] = min(least.get(e, math.inf), rc)
        tight += sum(lb[e] == pytest.approx(v) for e, v in least.items())
    assert tight  # the bound is not vacuous: some edges' bounds are their cheapest route


def test_arc_elimination_keeps_the_optimum_and_removes_edges(monkeypatch):
    """With an incumbent just above the routing optimum, the nodes remove edges from the
    pricing graph, and the tree still finds and proves the optimum (without cuts, which
    close this instance at the root before any edge goes)."""
    import mrta.exact.branching as br

    monkeypatch.setattr(br, "MAX_CUTS", 0)
    inst = generate_instance(size=(10, 10), blocked_ratio=0.1, tasks=10, robots=10,
                             battery=36, seed=2)
    optimum = routing_optimum(inst).cost
    tree = tree_of(inst, incumbent=optimum + 0.5)
    bound, finished, values = run_routing(tree)
    assert tree.stats.get("eliminated", 0) > 0
    assert finished and min(values) == pytest.approx(optimum)
    assert bound == pytest.approx(optimum)


def fractional_root() -> tuple[RoutingTree, NodeRows, Any, dict[Edge, float]]:
    """A small instance's root node solved, with fractional edge flows: (tree, its rows, the
    node's result, every edge's flow)."""
    inst = generate_instance(size=(10, 10), blocked_ratio=0.1, tasks=11, robots=11,
                             battery=40, seed=1)
    tree = tree_of(inst)
    rows = NodeRows((tree.robots_lower, tree.robots))
    res = tree.solve_node(Node(-math.inf, 0, rows), None)
    assert res.converged and res.x is not None
    return tree, rows, res, tree.master.flows(res.x)


def test_strong_branching_probes_leave_the_master_as_they_found_it():
    """The look-ahead's child values are at or above the children's LP values after
    pricing, and the parent's LP is the same after the probes."""
    tree, rows, res, flows = fractional_root()
    frac = [e for e, v in flows.items() if abs(v - round(v)) > 1e-6]
    assert frac
    e = frac[0]
    kids = [NodeRows(rows.fleet, {e: (-(1 << 30), math.floor(flows[e]))}),
            NodeRows(rows.fleet, {e: (math.ceil(flows[e]), 1 << 30)})]
    probed = tree.master.probe(rows, kids, 10.0)
    assert tree.master.solve(None)
    assert tree.master.values()[0] == pytest.approx(res.value)
    for kid, value in zip(kids, probed, strict=True):
        priced = tree.solve_node(Node(-math.inf, 0, kid), None)
        assert priced.converged and priced.value <= value + 1e-6


def test_reliability_branching_probes_an_edge_until_its_pseudo_costs_are_reliable():
    """Each probe records the children's LP rises per unit of fractionality; an edge probed
    RELIABLE times is then scored by them without a probe, and every pick is one of the
    fractional edges."""
    from mrta.clock import Deadline
    from mrta.exact import branching

    tree, rows, res, flows = fractional_root()
    frac = {e: v for e, v in flows.items() if abs(v - round(v)) > 1e-6}
    assert len(frac) > 1
    picks = []
    for _ in range(branching.RELIABLE + 2):
        picks.append(tree.choose_edge(rows, frac, res.value, Deadline.within(60.0)))
    assert set(picks) <= set(frac)
    counts = [pc.probes for pc in tree.pseudo.values()]
    assert counts and max(counts) == branching.RELIABLE  # probed until reliable, not after
    assert tree.stats["probes"] < (branching.RELIABLE + 2) * min(branching.STRONG, len(frac))


@pytest.mark.parametrize("seed", [1, 2, 3])
def test_every_column_generation_bound_is_below_the_routing_optimum(seed, monkeypatch):
    """Each iteration's Lagrangian/Farley bound, and the converged LP, never exceed the
    routing relaxation's optimum (Held-Karp)."""
    inst = generate_instance(size=(10, 10), blocked_ratio=0.1, tasks=11, robots=11,
                             battery=40, seed=seed)
    optimum = routing_optimum(inst).cost
    tree = tree_of(inst)
    seen = []
    real = tree.dual_bound

    def spy(*args):
        b = real(*args)
        seen.append(b)
        return b

    monkeypatch.setattr(tree, "dual_bound", spy)
    res = tree.solve_node(Node(-math.inf, 0, NodeRows((tree.robots_lower, tree.robots))), None)
    assert res.converged and seen
    assert max(seen) <= optimum + 1e-6 and res.bound <= optimum + 1e-6


@pytest.mark.parametrize("seed", [1, 2, 3, 4])
def test_branch_and_price_finds_the_routing_optimum(seed):
    inst = generate_instance(size=(10, 10), blocked_ratio=0.1, tasks=10, robots=10,
                             battery=36, seed=seed)
    bound, finished, values = run_routing(tree_of(inst))
    optimum = routing_optimum(inst).cost
    assert finished and min(values) == pytest.approx(optimum) and bound == pytest.approx(optimum)


@pytest.mark.parametrize("name", sorted(optima()))
def test_branch_and_price_reproduces_every_small_optimum(name):
    """The path used beyond 16 tasks, run on the small instances: collisions, detours,
    waits, swaps and the rule variants; the bound-only bound is never above the optimum."""
    inst = instance_named(name)
    sol = solve_with("branch-and-price", inst, time_limit=30.0)
    assert mrta.validate(inst, sol).feasible
    assert sol.bound <= optima()[name] + 1e-6 <= sol.objective + 2e-6
    if getattr(inst, "pass_through", True):  # the CBS low level models pass-through only
        assert sol.status == Status.OPTIMAL and sol.objective == pytest.approx(optima()[name])
    only = solve_with("branch-and-price", inst, time_limit=30.0, bound_only=True)
    assert only.bound <= optima()[name] + 1e-6 and only.proof is None


@pytest.mark.parametrize("seed", [1, 2])
def test_the_bound_is_never_above_a_plan_or_the_milp(seed):
    """Bound-only bounds against hga's and PyVRP's plans and the MILP's proven optimum, on
    instances the MILP solves."""
    from mrta import milp
    from mrta.heuristics import hga

    inst = generate_instance(size=(5, 5), tasks=4, robots=2, battery=16, seed=seed)
    only = solve_with("branch-and-price", inst, time_limit=20.0, bound_only=True)
    for s in range(1, 4):
        assert only.bound <= float(hga.solve(inst, seed=s).objective) + 1e-6
    try:
        from mrta.peers import pyvrp_peer
    except ImportError:
        pyvrp_peer = None
    if pyvrp_peer is not None:
        plan = pyvrp_peer.solve(inst, seed=1, time_limit=1.0)
        assert mrta.validate(inst, plan).feasible
        assert only.bound <= float(plan.objective) + 1e-6
    exact_milp = milp.solve(inst, time_limit=30)
    if exact_milp.status == Status.OPTIMAL:
        assert only.bound <= float(exact_milp.objective) + 1e-6


def test_conflict_based_search_prices_an_unavoidable_collision(small):
    """corridor-3x3: the robots must meet in the corridor; the search accepts and pays it."""
    inst = small["corridor-3x3"]
    first = routing_optimum(inst)
    cost, paths, proven = settle(inst, first.routes, math.inf, None)
    assert proven and paths is not None and cost == pytest.approx(146.4)


def test_a_time_limit_in_branch_and_price_keeps_a_proven_bound():
    """60 tasks, 4 s: the time limit holds loosely (the benchmark measures it), the result is
    feasible with a proven bound below the plan, and the message says what was proven."""
    from conftest import shared_map

    from mrta import exact

    inst = generate_instance(map_path=shared_map("random-32-32-20.map"), tasks=60, robots=60,
                             battery=120, seed=1)
    t0 = time.perf_counter()
    sol = exact.solve(inst, time_limit=4.0)
    assert time.perf_counter() - t0 < 4.0 * 1.1 + 4
    assert sol.status == Status.FEASIBLE and sol.proof is None
    assert sol.bound is not None and 0 < sol.bound <= sol.objective
    assert "not proven" in sol.stats["message"] and "bound" in sol.stats["message"]
    assert mrta.validate(inst, sol).feasible


@pytest.mark.parametrize("seed", [1, 2])
def test_subset_row_cuts_keep_the_routing_optimum(seed, monkeypatch):
    """The cuts (off by default) are valid: with them on, branch-and-price still finds the
    routing optimum, and the labelling prices their penalties."""
    import mrta.exact.branching as br

    monkeypatch.setattr(br, "MAX_CUTS", 20)
    monkeypatch.setattr(br, "CUT_DEPTH", 3)
    inst = generate_instance(size=(10, 10), blocked_ratio=0.1, tasks=12, robots=12,
                             battery=40, seed=seed)
    tree = tree_of(inst)

    def leaf(lf: Leaf) -> float:
        tree.improve(lf.value)
        return lf.value

    bound, finished, _ = tree.run(leaf, None)
    assert finished and bound == pytest.approx(routing_optimum(inst).cost)


def test_an_exact_pricing_cut_short_with_cuts_gives_them_up(monkeypatch):
    """Where an exact pricing with cuts in its labels stops short (here: always, as if its
    budget ran out), half the cuts go each time, the dearest first, and no more are
    separated; the tree still proves the routing optimum without them."""
    import mrta.exact.branching as br

    monkeypatch.setattr(br, "MAX_CUTS", 20)
    inst = generate_instance(size=(10, 10), blocked_ratio=0.1, tasks=12, robots=12,
                             battery=40, seed=1)
    tree = tree_of(inst)
    price = tree.pricer.price

    def short(*args: Any, **kw: Any) -> Any:
        if tree.pricer.cut_pen.size and not kw["relaxed"]:
            return [], [], -math.inf, False
        return price(*args, **kw)

    monkeypatch.setattr(tree.pricer, "price", short)
    bound, finished, _ = run_routing(tree)
    assert tree.stats["cuts_given_up"] > 0 and not tree.master.cuts and not tree.separating
    assert finished and bound == pytest.approx(routing_optimum(inst).cost)


@pytest.mark.parametrize(("seed", "robots", "least"), [(1, 30, 0), (2, 30, 0), (1, 6, 4),
                                                      (2, 6, 4)])
def test_smoothed_pricing_converges_to_the_same_root_lp(monkeypatch, seed, robots, least):
    """Dual smoothing changes where the heuristic pricing looks, not what column generation
    converges to: the root's LP value and bound are those without it, and the Lagrangian
    bounds at the separation points never pass them (also where the node's fleet is at
    least ``least`` routes, more than the LP would use: the fleet row's dual is positive)."""
    import mrta.exact.branching as branching

    inst = generate_instance(size=(12, 12), blocked_ratio=0.1, tasks=30, robots=robots,
                             battery=50, seed=seed)
    got = {}
    for alpha in (0.0, 0.5, 0.9):
        monkeypatch.setattr(branching, "SMOOTHING", alpha)
        tree = tree_of(inst)
        rows = NodeRows((max(least, tree.robots_lower), tree.robots))
        res = tree.solve_node(Node(-math.inf, 0, rows), None)
        assert res.converged and (not least or tree.master.values()[2][tree.master.fleet_row] > 0)
        got[alpha] = (res.value, res.bound, tree.stats.get("misprices", 0))
    (v0, b0, m0), (v5, b5, m5), (v9, b9, m9) = got[0.0], got[0.5], got[0.9]
    assert v5 == pytest.approx(v0, abs=1e-6) and v9 == pytest.approx(v0, abs=1e-6)
    assert b0 == pytest.approx(v0, abs=1e-4)
    assert b5 <= v0 + 1e-4 and b9 <= v0 + 1e-4
    assert m0 == 0 and m5 + m9 > 0  # smoothing ran, and mis-priced at least once


def test_a_compacted_pool_keeps_the_lp_and_every_route_in_its_column():
    """Deleting routes out of the support leaves the LP's optimum and basis (the next solve
    takes no simplex iteration), and every route left is still its own HiGHS column: its
    cost, its task rows and its fleet row."""
    tree, _, res, _ = fractional_root()
    m = tree.master
    before = len(m.routes)
    gone = m.compact(before // 3)
    assert gone > 0 and len(m.routes) == before - gone
    assert m.solve(None) and m.values()[0] == pytest.approx(res.value)
    assert m.h.getInfo().simplex_iteration_count == 0
    lp = m.h.getLp()
    starts, index = np.asarray(lp.a_matrix_.start_), np.asarray(lp.a_matrix_.index_)
    values = np.asarray(lp.a_matrix_.value_)
    for route, col, cost in zip(m.routes, m.route_cols, m.cost, strict=True):
        assert lp.col_cost_[col] == pytest.approx(cost) == m.route_cost(route)
        rows = dict(zip(index[starts[col]: starts[col + 1]].tolist(),
                        values[starts[col]: starts[col + 1]].tolist(), strict=True))
        want = {j - 1: float(route.count(j)) for j in set(route)} | {m.fleet_row: 1.0}
        assert rows == want
    assert all(lp.col_cost_[c] == m.big for c in m.art_cols)
    assert m.add([m.routes[0]]) == 0  # a route left is known; a deleted one may come back


@pytest.mark.parametrize("seed", [1, 2])
def test_branch_and_price_with_a_tiny_pool_still_proves_the_routing_optimum(monkeypatch, seed):
    import mrta.exact.branching as branching

    monkeypatch.setattr(branching, "POOL_LIMIT", 30)
    monkeypatch.setattr(branching, "POOL_KEEP", 15)
    inst = generate_instance(size=(10, 10), blocked_ratio=0.1, tasks=10, robots=10,
                             battery=36, seed=seed)
    tree = tree_of(inst)
    bound, finished, values = run_routing(tree)
    optimum = routing_optimum(inst).cost
    assert tree.stats["columns_deleted"] > 0
    assert finished and min(values) == pytest.approx(optimum) and bound == pytest.approx(optimum)
