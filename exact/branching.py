"""Branch-and-price on the routing relaxation: column generation at every node, a proven bound
at every column-generation iteration (Lagrangian and Farley), best-first search.

Branching: first on the fleet (the number of routes, when the LP's is fractional), then on the
flow of an undirected edge {i, j} (0 the depot): flow <= floor or >= ceil. An edge forbidden
(flow <= 0) leaves the pricing graph; other edge bounds are master rows whose duals enter the
arc costs, so the labelling stays the same.

An integral node is a *leaf*: its routes are handed to ``leaf`` (the collision sub-problem),
which says what the partition really costs. If that is more than the node's routing value, the
rest of the node's region is still open: it is split by a no-good on the leaf's edge multiset
(children k = 1..q: edges e_1..e_{k-1} at their multiplicity, e_k below it), which together
hold every solution of the node except that one partition (docs/exact.md argues why).
"""

from __future__ import annotations

import heapq
import itertools
import math
from dataclasses import dataclass, field, replace
from typing import Any

import numpy as np

from mrta.clock import Deadline, now
from mrta.exact.labelling import MAX_WORK, Pricer
from mrta.exact.partition import Leaf, OnLeaf
from mrta.exact.route_master import Edge, NodeRows, RouteMaster, route_edges
from mrta.solution import TOL, at_most, tol

BIG = 1 << 30  # an edge flow bound that does not bind
HEURISTIC_LABELS = 200_000  # labels of a heuristic pricing at most (the deadline may cut it)
SPARSE = 20  # the heuristic pricing's arcs out of each task: its cheapest at the duals
MAX_LABELS = 3_000_000  # per exact pricing
EXACT_ROUTES = 200  # columns an exact pricing returns at most
LAST_SHARE = 0.85  # of the time left: an exact pricing's next try after its budget cut it
MAX_RETRIES = 3  # such tries per node
WORK_RATE = 20_000_000.0  # labelling work a second before any is measured (see work_budget)
# limited-memory subset-row cuts (route_master.cut_hits): at most 63 alive (a bit each in a
# label), separated at the root in rounds of 8 while the root's last solve took at most
# CUT_TIME_SHARE of the time left; before each round the cuts slack in the root's LP are
# dropped. bound_only on random-32-32-20 with 100 tasks (120 s, robots = tasks) proved 958 /
# 1048 / 1058 on seeds 1 / 2 / 3 against 952 / 1046 / 1056 without cuts (root LP 904.9 -> 917
# on seed 1; with every cut given up at once, one run of seed 1 in 5 proved 952; with half of
# them, 960 and 958); exact proved random 60 tasks (8 robots, seed 1) in 98.8 s (112.9 s
# without) and warehouse 40 tasks seed 3 in 108.8 s (101.7 s). With every task in each cut's
# memory (the cuts of Jepsen et al.) a round's pricing took up to 166 s at 100 tasks.
MAX_CUTS, CUTS_PER_ROUND, CUT_ROUNDS, CUT_DEPTH = 63, 8, 12, 0
# An exact pricing cut short with cuts in its labels gives up the half of them with the
# largest penalties, and no more are separated (see solve_node).
CUT_TIME_SHARE = 0.1  # a node's round of cuts after its first only if its last solve took at
# most this share of the time left (each round's cuts slow the pricing of every node after it)
# triplet enumeration up to this many tasks (1.3 million triplets at 200). bound_only on
# random-32-32-20 with 200 tasks (120 s, robots = tasks): 1552 / 1558 with cuts on seeds
# 1 / 2, against 1550 (three benchmark runs) / 1556 without; at 200 tasks on
# warehouse-10-20-10-2-1 and Berlin_1_256 the root does not converge in 120 s: no cuts there
SEPARATE_MAX_TASKS = 250
STRONG = 8  # edges whose children are looked at before branching, at most
RELIABLE = 2  # probes of an edge after which its pseudo-costs score it
LOOKAHEAD = 4  # probes in a row that find no better edge end the look ahead
# dual smoothing of the heuristic pricing (Neame; Pessoa, Sadykov, Uchoa, Vanderbeck 2018): it
# prices at SMOOTHING x the last separation point + (1 - SMOOTHING) x the LP's duals, keeps the
# routes whose reduced cost at the LP's duals is negative, and prices at the LP's duals when
# none is (a mis-price); 0 turns it off. The exact pricing always prices at the LP's duals. Off:
# bound_only on random-32-32-20 (120 s, robots = tasks) proved 952 / 950 / 954 with 0 / 0.5 /
# 0.8 at 100 tasks (seed 1), 1046 / 1044 with 0 / 0.8 (seed 2), 1550 / 1548 / 1550 at 200 tasks
# and 1542 with each at 400 (its root does not converge: no exact pricing ran in 120 s)
SMOOTHING = 0.0
# column-pool management: past POOL_LIMIT routes in the LP, those out of its support the longest
# go (never a basic one) until POOL_KEEP are left; a pricing may bring one back. bound_only on
# random-32-32-20 with 200 tasks (seed 1, 120 s): 1550 with it (11 nodes, LP 48.5 s), 1546
# without (5 nodes, LP 64.9 s, 24,861 columns)
POOL_LIMIT, POOL_KEEP = 12_000, 6_000


@dataclass
class PseudoCost:
    """One edge's probes (reliability branching): the sums and counts of its children's LP
    rises per unit of fractionality, down (flow <= floor) and up (>= ceil)."""

    down: float = 0.0
    downs: int = 0
    up: float = 0.0
    ups: int = 0

    def record(self, down: float, up: float, f: float) -> None:
        if math.isfinite(down) and f > 1e-9:
            self.down, self.downs = self.down + down / f, self.downs + 1
        if math.isfinite(up) and 1 - f > 1e-9:
            self.up, self.ups = self.up + up / (1 - f), self.ups + 1

    @property
    def probes(self) -> int:
        """Probes counted on both sides."""
        return min(self.downs, self.ups)


@dataclass(order=True)
class Node:
    bound: float
    seq: int
    rows: NodeRows = field(compare=False)
    depth: int = field(default=0, compare=False)


@dataclass
class NodeResult:
    bound: float  # proven for the node's region
    pruned: bool  # bound reaches the incumbent (or the node is infeasible)
    converged: bool  # the LP is proven optimal over every ng-route
    value: float = math.inf  # the LP's value
    x: np.ndarray | None = None
    timed_out: bool = False
    eliminated: frozenset[Edge] = frozenset()  # edges no cheaper solution of the node uses


class RoutingTree:
    """Column generation and branch-and-price for one instance's routing relaxation."""

    name = "branch-and-price"

    def __init__(self, d: np.ndarray, *, n_tasks: int, service: int, battery: int,
                 robots: int, robots_lower: int, fixed_cost: float, distance_cost: float,
                 unreachable: int, incumbent: float, threads: int | None = None,
                 ng_size: int = 8, log: bool = False):
        self.n = n_tasks
        self.fixed, self.dc = float(fixed_cost), float(distance_cost)
        self.pricer = Pricer(d, service, battery, distance_cost, fixed_cost, unreachable,
                             ng_size)
        self.ub = float(incumbent)
        big = 2.0 * (incumbent if math.isfinite(incumbent) else 0.0) + 10.0 * (
            fixed_cost + distance_cost * float(battery)) + 1.0
        self.master = RouteMaster(d, fixed_cost, distance_cost, n_tasks, big, threads, log)
        self.robots = int(min(robots, n_tasks))
        # no routing costs more (each route at most the battery's moves): a region bounded
        # above it holds none
        self.dearest = self.robots * (self.fixed + self.dc * float(battery))
        self.robots_lower = int(max(1, min(robots_lower, self.robots)))
        exists = self.pricer.exists
        out_in = np.where(exists[0, 1:] & exists[1:, 0],
                          self.pricer.moves[0, 1:] + self.pricer.moves[1:, 0], np.inf)
        self.c_min = self.fixed + self.dc * float(out_in.min())
        into = np.where(exists, self.pricer.moves, np.inf)[:, 1:].min(axis=0)
        self.moves_floor = float(into.sum())
        # every routing value is a multiple of the gcd of the fixed and the distance cost
        self.grain = 0.0
        if float(fixed_cost).is_integer() and float(distance_cost).is_integer():
            self.grain = float(math.gcd(int(fixed_cost), int(distance_cost)))
        self.master.add([(j,) for j in range(1, n_tasks + 1)])
        # routes that join the columns once the root's column generation has ended (the
        # driver's: its incumbent's, which as first columns would stall the root's LP)
        self.after_root: list[tuple[int, ...]] = []
        self.separating = True  # cuts are separated (until a pricing is too slow with them)
        self.pseudo: dict[Edge, PseudoCost] = {}  # reliability branching's, per edge probed
        self.stats: dict[str, Any] = {"cg_iterations": 0, "exact_pricings": 0, "nodes": 0,
                                      "labels": 0, "work": 0, "pricing_s": 0.0, "lp_s": 0.0,
                                      "exact_labels": 0, "exact_work": 0, "exact_s": 0.0}

    # -- bounds ---------------------------------------------------------------------------

    def round_up(self, value: Any) -> Any:
        """The least routing value at or above ``value`` (values lie on a lattice; a float
        or an array of them; infinities stay)."""
        if not self.grain:
            return value
        return self.grain * np.ceil(np.asarray(value, dtype=np.float64) / self.grain - 1e-9)

    def closes(self, bound: Any) -> Any:
        """Whether ``bound`` (a float, or elementwise an array), rounded up to the lattice,
        reaches the incumbent: no solution cheaper than the incumbent lies at or above it
        (an infinite bound: no solution at all)."""
        reach = self.ub - tol(self.ub) if math.isfinite(self.ub) else math.inf
        hit = self.round_up(bound) >= reach
        return hit if np.ndim(hit) else bool(hit)

    def fleet_cap(self, rows: NodeRows) -> int:
        """At most this many routes in any solution of the node cheaper than the incumbent."""
        hi = rows.fleet[1]
        if self.fixed > 0 and math.isfinite(self.ub):
            # k routes cost at least k fixed costs plus every task's cheapest way in
            hi = min(hi, math.floor((self.ub - self.dc * self.moves_floor) / self.fixed
                                    + 1e-9))
        return max(hi, 0)

    def dual_bound(self, z: float, least_rc: float, fleet: tuple[int, int], cap: int,
                   mu: float, farley: bool = True) -> float:
        """The best of three bounds from the LP's value z, its fleet row's dual ``mu`` and a
        lower bound rc* on every route's reduced cost (:doc:`docs/exact.md`, the bound at
        every iteration): the Lagrangian z + K min(0, rc*), Farley's z c_min / (c_min - rc*),
        and the least over fleet sizes k of the larger of the Lagrangian with exactly k
        routes and k routes' fixed costs plus every task's cheapest way in. The first and
        the last hold at any duals, with z = b'y (``farley`` False: only they, for duals
        that are not the LP's)."""
        if not math.isfinite(least_rc):
            return -math.inf
        m = min(0.0, least_rc)
        lagrange = z + cap * m
        scaled = (z * self.c_min / (self.c_min - m) if farley and z > 0 and self.c_min > 0
                  else -math.inf)
        best = max(lagrange, scaled)
        lo = fleet[0]
        if lo <= cap:
            # z less the fleet row's share (at the bound the dual says is active); routes
            # cost at least rc* + mu less the task rows' share each
            rest = z - _fleet_share(mu, fleet)
            k = np.arange(max(lo, 0), cap + 1, dtype=np.float64)
            per = np.maximum(rest + k * (least_rc + mu),
                             k * self.fixed + self.dc * self.moves_floor)
            best = max(best, float(per.min()))
        return best

    # -- one node -------------------------------------------------------------------------

    def solve_node(self, node: Node, deadline: Deadline | float | None) -> NodeResult:
        m, pr = self.master, self.pricer
        deadline = Deadline.of(deadline)
        rows = node.rows
        forbidden = set(rows.forbidden())
        m.set_node(rows)
        allowed = pr.exists.copy()
        for a, b in forbidden:
            allowed[a, b] = allowed[b, a] = False
        cap = self.fleet_cap(rows)
        bound = node.bound
        if cap < rows.fleet[0]:
            return NodeResult(math.inf, True, True)
        escalations = retries = 0
        share = 0.5  # of the time left that an exact pricing may take (its budgets)
        center: np.ndarray | None = None  # the last separation point of the smoothing
        while True:  # column generation: one LP and one pricing a turn
            if deadline.passed():
                return NodeResult(bound, False, False, timed_out=True)
            t0 = now()
            if POOL_LIMIT and len(m.routes) > POOL_LIMIT:
                self.stats["columns_deleted"] = (self.stats.get("columns_deleted", 0)
                                                 + m.compact(POOL_KEEP))
            ok = m.solve(deadline.seconds())
            self.stats["lp_s"] += now() - t0
            if not ok:
                if deadline.at is not None and (deadline.left() <= 0.05
                                                or "ime limit" in m.status()):
                    return NodeResult(bound, False, False, timed_out=True)
                # no claim from HiGHS: the node keeps the bound proven so far
                self.stats["lp_failures"] = self.stats.get("lp_failures", 0) + 1
                self.stats["lp_status"] = m.status()
                return NodeResult(bound, False, False)
            self.stats["cg_iterations"] += 1
            z, x, y = m.values()
            m.support(x)
            if node.depth == 0:
                self.stats["root_lp"] = z  # the restricted master's value, last seen
            carc = pr.arc_costs(y[: self.n], m.edge_duals(y) if m.edge_row else None)
            pr.set_cuts(m.cuts, m.cut_duals(y), m.cut_memory)
            start = self.fixed - y[m.fleet_row]
            t0 = now()
            comp = pr.completion(carc, allowed, deadline.seconds())
            bound = max(bound, self.dual_bound(z, pr.bound(carc, allowed, comp, start), rows.fleet,
                                               cap, y[m.fleet_row]))
            if self.closes(bound):
                self.stats["pricing_s"] += now() - t0
                return NodeResult(bound, True, False, z, x)
            new = 0
            if SMOOTHING > 0 and not m.cuts:
                center = y if center is None or center.shape != y.shape else center
                routes, center, lagrange = self.smoothed(y, center, carc, start, rows, allowed,
                                                         cap, deadline)
                bound = max(bound, lagrange)
                new = m.add(routes, forbidden)
                if not new:  # a mis-price: the LP's duals next time, and now
                    self.stats["misprices"] = self.stats.get("misprices", 0) + 1
                    center = y
            if not new:
                new = m.add(self.heuristic(carc, allowed, comp, start, deadline), forbidden)
            if not new:  # the heuristic found nothing new: the exact labelling
                self.stats["exact_pricings"] += 1
                t1 = now()
                routes, _, least, complete = pr.price(
                    carc, allowed, comp, start, relaxed=False,
                    max_labels=self.label_budget(deadline, share, exact=True),
                    max_work=self.work_budget(deadline, share, exact=True), max_routes=EXACT_ROUTES)
                self.stats["labels"] += pr.labels
                self.stats["work"] += pr.work
                self.stats["exact_labels"] += pr.labels
                self.stats["exact_work"] += pr.work
                self.stats["exact_s"] += now() - t1
                new = m.add(routes, forbidden)
                if complete:  # every route's reduced cost is at least ``least``
                    bound = max(bound, self.dual_bound(z, min(least, -TOL), rows.fleet, cap,
                                                       y[m.fleet_row]))
                self.stats["pricing_s"] += now() - t0
                if not new:
                    pruned = self.closes(bound)
                    if not complete and not pruned and m.cuts:
                        # cut short with cuts in the labels: the half with the largest
                        # penalties go, the pricing is faster without them (the LP a weaker
                        # relaxation from here on, every bound so far still holds)
                        dear = np.argsort(-pr.cut_pen)[: (len(m.cuts) + 1) // 2]
                        keep = np.ones(len(m.cuts), dtype=bool)
                        keep[dear] = False
                        self.stats["cuts_given_up"] = (self.stats.get("cuts_given_up", 0)
                                                       + m.drop_cuts(keep.tolist()))
                        self.separating = False  # and no more of them
                        continue
                    if (not complete and not pruned and retries < MAX_RETRIES
                            and deadline.at is not None and deadline.left() > 0.1):
                        # cut short by its budget, which half the time left set: again with
                        # nearly all of what is left (at the exact pricings' own rate, now
                        # measured), rather than end the node on a weaker bound
                        share = LAST_SHARE
                        retries += 1
                        self.stats["pricing_retries"] = self.stats.get("pricing_retries", 0) + 1
                        continue
                    if (complete and not pruned and escalations < 3
                            and m.artificial_sum(x) > 1e-9):
                        m.scale_artificials(10.0)  # the LP leans on them: dearer, again
                        escalations += 1
                        continue
                    gone: frozenset[Edge] = frozenset()
                    if complete and not pruned:
                        gone = self.eliminate(z, carc, allowed, comp, start, least, cap)
                    return NodeResult(bound, pruned, complete, z, x, eliminated=gone)
            else:
                self.stats["pricing_s"] += now() - t0

    def smoothed(self, y: np.ndarray, center: np.ndarray, carc: np.ndarray, start: float,
                 rows: NodeRows, allowed: np.ndarray, cap: int, deadline: Deadline
                 ) -> tuple[list[tuple[int, ...]], np.ndarray, float]:
        """The heuristic pricing at the smoothed duals between ``center`` and the LP's ``y``
        (whose arc costs and start are ``carc``, ``start``): (the routes it found whose
        reduced cost at ``y`` is negative, the separation point, the Lagrangian bound there
        where the node has no edge rows, else -inf)."""
        m, pr = self.master, self.pricer
        sep = SMOOTHING * center + (1.0 - SMOOTHING) * y
        scarc = pr.arc_costs(sep[: self.n], m.edge_duals(sep) if m.edge_row else None)
        sstart = self.fixed - float(sep[m.fleet_row])
        comp = pr.completion(scarc, allowed, deadline.seconds())
        lagrange = -math.inf
        if not rows.edges:  # b'sep: the task rows and the fleet row only
            mu = float(sep[m.fleet_row])
            z = float(sep[: self.n].sum()) + _fleet_share(mu, rows.fleet)
            lagrange = self.dual_bound(z, pr.bound(scarc, allowed, comp, sstart), rows.fleet,
                                       cap, mu, farley=False)
        routes = self.heuristic(scarc, allowed, comp, sstart, deadline)
        pr.arc_costs(y[: self.n], m.edge_duals(y) if m.edge_row else None)  # back at y
        keep = [r for r in routes if _reduced_cost(r, carc, start) < -TOL]
        return keep, sep, lagrange

    def heuristic(self, carc: np.ndarray, allowed: np.ndarray, comp: np.ndarray | None,
                  start: float, deadline: Deadline) -> list[tuple[int, ...]]:
        """The heuristic pricing's routes at the arc costs ``carc`` (over :meth:`sparse`'s
        graph, within its label and work budgets)."""
        pr = self.pricer
        routes, _, _, _ = pr.price(carc, self.sparse(carc, allowed), comp, start, relaxed=True,
                                   max_labels=min(HEURISTIC_LABELS, self.label_budget(deadline)),
                                   max_work=self.work_budget(deadline))
        self.stats["labels"] += pr.labels
        self.stats["work"] += pr.work
        return routes

    def sparse(self, carc: np.ndarray, allowed: np.ndarray) -> np.ndarray:
        """The heuristic pricing's graph: of each task's arcs to other tasks, its SPARSE
        cheapest at the current duals, and every arc to or from the depot."""
        if SPARSE <= 0 or self.n <= SPARSE:
            return allowed
        cost = np.where(allowed, carc, np.inf)
        keep = np.zeros_like(allowed)
        rows = np.arange(1, self.n + 1)
        near = np.argpartition(cost[1:, 1:], SPARSE, axis=1)[:, :SPARSE] + 1
        keep[rows[:, None], near] = True
        keep[:, 0] = True
        keep[0, :] = True
        return keep & allowed

    def eliminate(self, z: float, carc: np.ndarray, allowed: np.ndarray,
                  comp: np.ndarray | None, start: float, least: float, cap: int
                  ) -> frozenset[Edge]:
        """Reduced-cost arc elimination: the edges that no solution of the node cheaper than
        the incumbent can use. A solution of the node with K <= cap routes costs at least z
        plus its routes' reduced costs (LP duality), so one route through the edge (at least
        the edge's bound) and K - 1 others (at least ``least``, the exact pricing's least)."""
        lb = self.pricer.edge_bounds(carc, allowed, comp, start)
        if lb is None or not math.isfinite(self.ub):
            return frozenset()
        # less a margin for the LP's tolerances, as the pruning test has cap * TOL
        value = z + lb + cap * min(least, -TOL)
        # edges that no route within the battery can use (lb inf) are not counted
        a, b = np.nonzero(np.triu(allowed & np.isfinite(lb) & self.closes(value), 1))
        return frozenset(zip(a.tolist(), b.tolist(), strict=True))

    # -- the tree -------------------------------------------------------------------------

    def run(self, leaf: OnLeaf, deadline: Deadline | float | None,
            fleet_only: bool = False) -> tuple[float, bool, str]:
        """Best-first branch-and-price. ``leaf`` gets each integral node's routes and returns
        what that partition costs with collisions (at least its routing value; the incumbent
        is updated through :meth:`improve`). Returns (proven bound, finished, message).

        ``fleet_only`` branches on the fleet only (a bound, no proof search)."""
        deadline = Deadline.of(deadline)
        seq = itertools.count()
        root = Node(-math.inf, next(seq), NodeRows((self.robots_lower, self.robots)))
        heap: list[Node] = [root]
        unresolved = math.inf  # the least bound of regions left without a proof
        cut_rounds: dict[int, int] = {}
        message = ""
        while heap:  # solve_node answers to the deadline first thing
            node = heapq.heappop(heap)
            if self.closes(node.bound):
                heap.clear()
                break
            self.stats["nodes"] += 1
            started = now()
            res = self.solve_node(node, deadline)
            spent = now() - started
            if res.converged and node.depth <= CUT_DEPTH:  # where cuts are separated
                self.stats["cuts_dropped"] = (self.stats.get("cuts_dropped", 0)
                                              + self.master.drop_inactive_cuts())
            if self.after_root:
                self.master.add(self.after_root)
                self.after_root = []
            if res.eliminated:
                node.rows = replace(node.rows, eliminated=node.rows.eliminated | res.eliminated)
                self.stats["eliminated"] = self.stats.get("eliminated", 0) + len(res.eliminated)
            # the dives, once a node (not again after each of its rounds of cuts)
            again = node.seq in cut_rounds
            if not fleet_only and not again and (self.stats["nodes"] in (1, 10)
                                                 or self.stats["nodes"] % 100 == 0):
                self.dive(leaf, deadline)
            if self.stats["nodes"] == 1 and not again and not res.pruned and not res.timed_out:
                self.cg_dive(node.rows, leaf, deadline)
            if res.timed_out:
                heap.append(Node(res.bound, 0, node.rows))
                message = "the time limit ran out in branch-and-price"
                break
            if res.pruned or res.bound > self.dearest + tol(self.dearest):
                continue  # nothing cheaper than the incumbent here, or no routing at all
            if (res.converged and res.x is not None and not fleet_only
                    and self.separating and len(self.master.cuts) < MAX_CUTS
                    and self.n <= SEPARATE_MAX_TASKS and node.depth <= CUT_DEPTH
                    and cut_rounds.get(node.seq, 0) < CUT_ROUNDS
                    and (deadline.at is None or node.seq not in cut_rounds
                         or spent <= CUT_TIME_SHARE * deadline.left())):
                cuts = self.master.separate(res.x, min(CUTS_PER_ROUND,
                                                       MAX_CUTS - len(self.master.cuts)))
                if cuts:  # tighten the node's LP and solve it again
                    for tri, memory in cuts:
                        self.master.add_cut(tri, memory)
                    self.stats["cuts"] = len(self.master.cuts)
                    cut_rounds[node.seq] = cut_rounds.get(node.seq, 0) + 1
                    heapq.heappush(heap, Node(res.bound, node.seq, node.rows, node.depth))
                    self.stats["nodes"] -= 1
                    continue
            child_bound = res.bound
            if not res.converged:  # the labelling's cap: this region keeps its bound
                unresolved = min(unresolved, res.bound)
                message = ("a node's column generation stopped short (label limit or LP status): "
                           "its bound is kept")
                continue
            assert res.x is not None
            x = self.master.route_x(res.x)
            artificial = self.master.artificial_sum(res.x)
            fleet = float(x.sum())
            lo, hi = node.rows.fleet
            if abs(fleet - round(fleet)) > 1e-6 and artificial <= 1e-9:
                f = math.floor(fleet)
                for fl in ((lo, min(hi, f)), (max(lo, f + 1), hi)):
                    if fl[0] <= fl[1]:
                        heapq.heappush(heap, Node(child_bound, next(seq),
                                                  replace(node.rows, fleet=fl),
                                                  node.depth + 1))
                continue
            if fleet_only:
                unresolved = min(unresolved, child_bound)
                continue
            flows = self.master.flows(res.x)
            frac = {e: v for e, v in flows.items() if abs(v - round(v)) > 1e-6}
            if frac:
                e = self.choose_edge(node.rows, frac, res.value, deadline)
                v = frac[e]
                for lo_e, hi_e in ((-math.inf, math.floor(v)), (math.ceil(v), math.inf)):
                    child = _with_edge(node.rows, e, lo_e, hi_e)
                    if child is not None:
                        heapq.heappush(heap, Node(child_bound, next(seq), child,
                                                  node.depth + 1))
                continue
            routes = _routes_from(self.master, x, flows)
            if routes is not None and any(self.route_time(r) > self.pricer.battery
                                          for r in routes):
                routes = None
            if artificial > 1e-9:  # converged on the artificials: no routes, a (large) bound
                unresolved = min(unresolved, child_bound)
                continue
            if routes is None:
                unresolved = min(unresolved, child_bound)
                message = "an integral node could not be read as routes: its bound is kept"
                continue
            value = float(sum(self.master.route_cost(r) for r in routes))
            cost = leaf(Leaf([list(r) for r in routes], value))
            if at_most(cost, value):
                continue  # the partition's best is its routing value: the node is settled
            # the rest of the region: every solution of the node but this partition
            edges: dict[Edge, int] = {}
            for r in routes:
                for e, k in route_edges(r).items():
                    edges[e] = edges.get(e, 0) + k
            fixed = dict(node.rows.edges)
            for e, k in sorted(edges.items()):
                below = _with_edge(replace(node.rows, edges=fixed), e, -math.inf, k - 1)
                if below is not None:
                    heapq.heappush(heap, Node(value, next(seq), below, node.depth + 1))
                at = _with_edge(replace(node.rows, edges=fixed), e, k, math.inf)
                if at is None:
                    break
                fixed = at.edges
        left = min([unresolved, *(nd.bound for nd in heap)])
        self.stats["open_nodes"] = len(heap)
        self.stats["columns"] = len(self.master.routes)
        finished = not heap and self.closes(unresolved)
        # routing values lie on the lattice; the incumbent (with penalties) need not
        return min(float(self.round_up(left)), self.ub), finished, message

    def choose_edge(self, rows: NodeRows, frac: dict[Edge, float], value: float,
                    deadline: Deadline) -> Edge:
        """The edge to branch on, by reliability branching (Achterberg, Koch and Martin
        2005): each edge's two children are scored by the product of their LP rises
        (each at most to the incumbent); an edge probed RELIABLE times is scored by its
        pseudo-costs (its mean rise per unit of fractionality, down and up, from its probes),
        the others by probing their children's LPs over the present columns, best estimate
        first, at most STRONG probes and LOOKAHEAD in a row that find nothing better. The
        most fractional without time."""
        ranked = sorted(frac, key=lambda k: (-min(frac[k] % 1, 1 - frac[k] % 1), k))
        left = deadline.left()
        if STRONG <= 1 or len(ranked) == 1 or left < 1.0:
            return ranked[0]
        t0 = now()
        known = [pc for pc in self.pseudo.values() if pc.probes]
        mean_down = sum(pc.down / pc.downs for pc in known) / len(known) if known else 1.0
        mean_up = sum(pc.up / pc.ups for pc in known) / len(known) if known else 1.0

        def estimate(e: Edge) -> float:
            f = frac[e] % 1
            pc = self.pseudo.get(e)
            down = pc.down / pc.downs if pc and pc.downs else mean_down
            up = pc.up / pc.ups if pc and pc.ups else mean_up
            return max(down * f, 1e-6) * max(up * (1 - f), 1e-6)

        order = sorted(ranked, key=lambda k: -estimate(k))  # stable: ties most fractional
        best, best_score = order[0], -math.inf
        probes = since = 0
        for e in order:
            pc = self.pseudo.get(e)
            if (pc is not None and pc.probes >= RELIABLE) or probes >= STRONG \
                    or since >= LOOKAHEAD or deadline.passed():
                score = estimate(e)
            else:
                v = frac[e]
                kids = [_with_edge(rows, e, -math.inf, math.floor(v)),
                        _with_edge(rows, e, math.ceil(v), math.inf)]
                zs = self.master.probe(rows, kids, min(1.0, 0.02 * left))
                probes += 1
                rise = [max(min(z, self.ub) - value, 1e-6) for z in zs]
                score = rise[0] * rise[1]
                self.pseudo.setdefault(e, PseudoCost()).record(rise[0], rise[1], v % 1)
            if score > best_score:
                best, best_score, since = e, score, 0
            else:
                since += 1
        self.stats["strong_s"] = self.stats.get("strong_s", 0.0) + now() - t0
        self.stats["probes"] = self.stats.get("probes", 0) + probes
        return best

    def cg_dive(self, rows: NodeRows, leaf: OnLeaf, deadline: Deadline) -> None:
        """A primal heuristic: fix the column with the largest fractional value to 1, price
        again (heuristic labelling only), repeat until the LP is integral; its routes go to
        ``leaf``. The node's bounds are restored afterwards by the next ``set_node``."""
        m, pr = self.master, self.pricer
        end = Deadline.never() if deadline.at is None else Deadline.within(
            0.15 * deadline.left())
        m.set_node(rows)
        forbidden = set(rows.forbidden())
        allowed = pr.exists.copy()
        for a, b in forbidden:
            allowed[a, b] = allowed[b, a] = False
        t0 = now()
        try:
            for _ in range(self.n):
                for _ in range(50):
                    if end.passed():
                        return
                    if not m.solve(end.seconds()):
                        return
                    z, x, y = m.values()
                    carc = pr.arc_costs(y[: self.n], m.edge_duals(y) if m.edge_row else None)
                    pr.set_cuts(m.cuts, m.cut_duals(y), m.cut_memory)
                    comp = pr.completion(carc, allowed, end.seconds())
                    routes, _, _, _ = pr.price(carc, allowed, comp,
                                               self.fixed - y[m.fleet_row], relaxed=True,
                                               max_labels=200_000,
                                               max_work=self.work_budget(end))
                    if not m.add(routes, forbidden):
                        break
                if m.artificial_sum(x) > 1e-6 or z >= self.ub:
                    return
                xr = m.route_x(x)
                frac = np.flatnonzero((xr > 1e-6) & (xr < 1 - 1e-6))
                if not len(frac):
                    chosen = [m.routes[k] for k in np.flatnonzero(xr > 0.5)]
                    value = float(sum(m.route_cost(r) for r in chosen))
                    if not at_most(self.ub, value):  # cheaper than the incumbent
                        leaf(Leaf([list(r) for r in chosen], value))
                    return
                k = int(frac[np.argmax(xr[frac])])
                m.h.changeColBounds(m.route_cols[k], 1.0, m.inf)
        finally:
            self.stats["dive_s"] = self.stats.get("dive_s", 0.0) + now() - t0

    def dive(self, leaf: OnLeaf, deadline: Deadline) -> None:
        """An incumbent from the columns so far: the restricted master as a MIP."""
        share, cap = (0.15, 15.0) if self.stats["nodes"] <= 1 else (0.05, 5.0)
        left = cap if deadline.at is None else share * deadline.left()
        if left < 0.05:
            return
        t0 = now()
        routes = self.master.best_partition(self.robots, min(left, cap), self.ub)
        self.stats["mip_s"] = self.stats.get("mip_s", 0.0) + now() - t0
        if routes is None:
            return
        value = float(sum(self.master.route_cost(r) for r in routes))
        if not at_most(self.ub, value):  # cheaper than the incumbent
            leaf(Leaf([list(r) for r in routes], value))

    def label_budget(self, deadline: Deadline, share: float = 0.5, exact: bool = False) -> int:
        """Labels a pricing may make: the labelling (compiled, uninterruptible) must end by
        the deadline, at the label rate measured so far (issue 22: the heuristic pricing's
        fixed 200,000 labels took 25.9 s of a 20 s limit at 300 tasks on Berlin_1_256).
        The rate is over every pricing so far (the heuristic's labels are made the same way);
        dominance makes a label dearer as the lists grow, hence ``share``, a margin. An
        ``exact`` pricing's budget is at the exact pricings' own rate once 0.05 s of them is
        measured: their rate is not the heuristic's."""
        return self._budget("labels", 20_000.0, 1_000, MAX_LABELS, deadline, share, exact)

    def work_budget(self, deadline: Deadline, share: float = 0.5, exact: bool = False) -> int:
        """The labelling's work (extensions tried, dominance comparisons, joins tried:
        :func:`~mrta.exact.labelling.label`) a pricing may do by the deadline, at the work
        rate measured so far. Labels alone do not bound the time: a label's dominance scan
        grows with the labels at its task, and the joins with the product of two lists (a
        100-task instance of Berlin_1_256, battery 600, spent minutes in one exact pricing
        of fewer labels than ``label_budget`` allowed, at a 30 s limit)."""
        return self._budget("work", WORK_RATE, 100_000, MAX_WORK, deadline, share, exact)

    def _budget(self, counted: str, default_rate: float, floor: int, cap: int,
                deadline: Deadline, share: float, exact: bool = False) -> int:
        """``share`` of what the time left allows of ``stats[counted]`` at its rate per second
        of pricing so far (``default_rate`` before 0.05 s of it; with ``exact``, of the exact
        pricings where 0.05 s of them is measured), within [floor, cap]; the cap without a
        deadline."""
        if deadline.at is None:
            return cap
        done, spent = self.stats[counted], self.stats["pricing_s"]
        if exact and self.stats["exact_s"] > 0.05:
            done, spent = self.stats[f"exact_{counted}"], self.stats["exact_s"]
        rate = done / spent if spent > 0.05 else default_rate
        return int(min(cap, max(floor, share * rate * deadline.left())))

    def route_time(self, route: tuple[int, ...]) -> int:
        stops = [0, *route, 0]
        return int(sum(self.pricer.tarc[a, b] for a, b in itertools.pairwise(stops)))

    def improve(self, cost: float) -> None:
        self.ub = min(self.ub, cost)


def _with_edge(rows: NodeRows, e: Edge, lo: float, hi: float) -> NodeRows | None:
    """The node's rows with the edge's flow also in [lo, hi]; None if that is empty."""
    old_lo, old_hi = rows.edges.get(e, (-math.inf, math.inf))
    new_lo, new_hi = max(old_lo, lo), min(old_hi, hi)
    if new_lo > new_hi or new_hi < 0:
        return None
    edges = dict(rows.edges)
    edges[e] = (int(new_lo) if math.isfinite(new_lo) else -BIG,
                int(new_hi) if math.isfinite(new_hi) else BIG)
    return replace(rows, edges=edges)


def _routes_from(master: RouteMaster, x: np.ndarray,
                 flows: dict[Edge, float]) -> list[tuple[int, ...]] | None:
    """The routes of an integral node: its columns at 1, else (a route and its reverse
    sharing the flow) the paths its integral edge flows form."""
    if np.all((x < 1e-6) | (x > 1 - 1e-6)):
        return [master.routes[k] for k in np.flatnonzero(x > 0.5)]
    adj: dict[int, list[int]] = {}
    for (a, b), v in flows.items():
        for _ in range(round(v)):
            adj.setdefault(a, []).append(b)
            adj.setdefault(b, []).append(a)
    routes = []
    while adj.get(0):
        prev, cur, route = 0, adj[0].pop(), []
        adj[cur].remove(0)
        while cur != 0:
            route.append(cur)
            if not adj.get(cur):
                return None
            nxt = adj[cur].pop()
            adj[nxt].remove(cur)
            prev, cur = cur, nxt
        del prev
        routes.append(tuple(route))
    return routes


def _reduced_cost(route: tuple[int, ...], carc: np.ndarray, start: float) -> float:
    """A route's reduced cost at the duals of the arc costs ``carc`` (no cuts)."""
    stops = np.array([0, *route, 0], dtype=np.int64)
    return start + float(carc[stops[:-1], stops[1:]].sum())


def _fleet_share(mu: float, fleet: tuple[int, int]) -> float:
    """The fleet row's part of b'y: its dual times the bound the dual's sign says is active
    (the low bound for mu > 0, the high one for mu < 0)."""
    lo, hi = fleet
    return mu * (lo if mu > 0 else hi if mu < 0 else 0)
