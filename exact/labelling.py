"""Pricing for the route master (:mod:`exact.route_master`): the elementary shortest path with
the battery as resource, relaxed to ng-routes (Baldacci, Mingozzi, Roberti 2011), by labelling.

A route is depot -> tasks -> depot; its time is moves plus service (exactly
:func:`mrta.paths.routes.route_time`), at most the battery. Given the master's duals, an arc i -> j
costs ``distance_cost * d[i, j]`` minus the dual of task j (and of any branching row on the
edge); a route starts at ``fixed_cost`` minus the fleet row's dual. The pricing problem is the
cheapest such route.

- **ng-routes.** Every task j has an ng-set N(j): itself and its nearest tasks. A label carries
  the memory M, a subset of N(current); it may go on to j only if j is not in M, and then
  M' = (M & N(j)) | {j}. Every elementary route is an ng-route, so the cheapest ng-route is a
  lower bound on the cheapest elementary one; ng-routes may visit a task twice (far apart),
  which the master's partitioning rows (a task counted once per visit) then price correctly.
- **Dominance.** At the same task, label A dominates B if A's time, cost and memory are no
  larger (time, cost) and a subset (memory): every extension of B is an extension of A, no
  dearer. The labels at a task are kept in lists by the first 8 bits of their memory, so a
  new label is compared only with those whose memory could be a subset (to be dominated) or
  a superset (to dominate) of its own, and a list whose bounds on time and cost rule every
  label out is not walked (the buckets of Sadykov, Uchoa and Pessoa 2021, keyed by memory
  instead of by resource). On an exact labelling of 105,275 labels at 60 tasks on
  random-32-32-20 (seed 1), the forward search did about 7,700 comparisons and extensions a
  label with one list a task and took 3.15 s; with the lists, about 750 and 1.1 s (the same
  labels, the same routes).
- **Completion bounds.** ``completion[j, r]`` is the cheapest way from j (served) home within r
  steps over q-routes (walks without 2-cycles): a lower bound on every completion, by dynamic
  programming over the remaining battery. A label that cannot reach a negative reduced cost is
  dropped; the same table from the depot bounds the cheapest route at once (``q_route_bound``),
  which is what makes every master iteration give a Lagrangian bound even before the labelling
  has run.

The kernels are compiled by numba (profile, root column generation at 20 tasks on
random-32-32-20: pricing is 0.55 s of 0.57 s; one exact labelling of 16,977 labels takes 0.081 s
compiled and 10.0 s as plain Python, 124x). Without numba they run as plain Python, slowly.
"""

from __future__ import annotations

import heapq
from collections.abc import Collection, Sequence

import numpy as np

from mrta.clock import now
from mrta.compiled import njit

INF = np.inf
MAX_WORK = 1 << 62  # no work limit
COMPLETION_RATE = 3.4e-8  # s a (task, task, step) of completion_table: 20.6 s at 1001^2 x 601
KEY_BITS = 8  # memory bits that key the label lists (2^8 lists a task)
MAX_COMPLETION_STEPS = 20_000  # above this battery, no completion table (memory): no pruning


@njit(cache=True)
def completion_table(tarc: np.ndarray, carc: np.ndarray, allowed: np.ndarray,
                     horizon: int) -> np.ndarray:
    """``comp[j, r]``: the least reduced cost from task j (served) back to the depot within r
    steps, over walks without 2-cycles (q-routes that never go i -> k -> i); inf where the
    depot cannot be reached. Best and second-best successors per state keep the 2-cycles out.
    """
    n1 = tarc.shape[0]
    comp = np.full((n1, horizon + 1), INF)
    second = np.full((n1, horizon + 1), INF)
    succ = np.full((n1, horizon + 1), -1, dtype=np.int64)
    for r in range(horizon + 1):
        for j in range(1, n1):
            best, nxt, runner = INF, -1, INF
            if allowed[j, 0] and tarc[j, 0] <= r:
                best, nxt = carc[j, 0], 0
            for k in range(1, n1):
                if k != j and allowed[j, k]:
                    t = tarc[j, k]
                    if t <= r:
                        rest = comp[k, r - t] if succ[k, r - t] != j else second[k, r - t]
                        v = carc[j, k] + rest
                        if v < best:
                            best, nxt, runner = v, k, best
                        elif v < runner:
                            runner = v
            comp[j, r], succ[j, r], second[j, r] = best, nxt, runner
    return comp


@njit(cache=True)
def q_route_bound(tarc: np.ndarray, carc: np.ndarray, allowed: np.ndarray, comp: np.ndarray,
                  start_cost: float, battery: int) -> float:
    """A lower bound on the reduced cost of every route (walks within the battery)."""
    n1 = tarc.shape[0]
    best = INF
    for j in range(1, n1):
        if allowed[0, j] and tarc[0, j] <= battery:
            v = carc[0, j] + comp[j, battery - tarc[0, j]]
            if v < best:
                best = v
    return start_cost + best


@njit(cache=True)
def arc_bounds(tarc: np.ndarray, carc: np.ndarray, allowed: np.ndarray, comp: np.ndarray,
               start_cost: float, battery: int, prize: np.ndarray, service: int) -> np.ndarray:
    """``lb[i, j]``: a lower bound on the reduced cost of every route that takes the arc
    i -> j (inf where none fits the battery); the arc-elimination test of Irnich, Desaulniers,
    Desrosiers and Hadjar (2010) with the completion table as both halves.

    A way from the depot to task i (served) read backwards is a way from i home: same moves,
    the services of the tasks between, so its time is the forward time less i's service, and
    its cost the forward cost less the start and plus i's dual (entered going out, not coming
    back). So ``start - prize[i] + comp[i, t - service]`` bounds every way to i within t steps,
    and a route through i -> j splits at that arc into such a way and a completion from j.
    """
    n1 = tarc.shape[0]
    lb = np.full((n1, n1), INF)
    for j in range(1, n1):
        if allowed[0, j] and tarc[0, j] <= battery:
            lb[0, j] = start_cost + carc[0, j] + comp[j, battery - tarc[0, j]]
    for i in range(1, n1):
        for j in range(n1):
            if j == i or not allowed[i, j]:
                continue
            room = battery - tarc[i, j]  # steps left for the way to i and j's completion
            best = INF
            for t in range(service, room + 1):
                back = comp[j, room - t] if j > 0 else 0.0
                v = comp[i, t - service] + back
                if v < best:
                    best = v
            if best < INF:
                lb[i, j] = start_cost - prize[i] + carc[i, j] + best
    return lb


@njit(cache=True)
def _grow(a: np.ndarray, size: int) -> np.ndarray:
    b = np.empty(size, dtype=a.dtype)
    b[: a.shape[0]] = a
    return b


@njit(cache=True)
def _penalty(bits: int, cut_pen: np.ndarray) -> float:
    """The summed penalties of the subset-row cuts whose bits are set in ``bits``."""
    total = 0.0
    for q in range(cut_pen.shape[0]):
        if (bits >> q) & 1:
            total += cut_pen[q]
    return total


@njit(cache=True)
def _useless_from(best_rc: float, nroutes: int, max_routes: int, rcost: np.ndarray,
                  worst: int, tol: float) -> float:
    """The reduced cost from which a route is of no use: it neither lowers the least found
    nor is negative and among the ``max_routes`` cheapest kept."""
    limit = -tol if nroutes < max_routes else min(-tol, rcost[worst])
    return max(best_rc, limit)


@njit(cache=True)
def label(tarc: np.ndarray, carc: np.ndarray, allowed: np.ndarray, start_cost: float,
          battery: int, ng: np.ndarray, pos: np.ndarray, comp: np.ndarray, use_comp: bool,
          relaxed: bool, max_labels: int, max_work: int, max_routes: int, tol: float,
          half: int, prize: np.ndarray, service: int, cut_of: np.ndarray, cut_pen: np.ndarray,
          cut_mem: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray, int, float, bool, int]:
    """Labelling over ng-routes. Returns (route costs, route lengths, route tasks flattened,
    labels made, least reduced cost found, complete, work done).

    Bidirectional: labels are extended only up to ``half`` steps (at least half the
    battery); a route is then either one label going home or a label at i (at most ``half``
    steps) joined by the arc i -> j to a label at j read backwards (moves and services are
    symmetric, so a label from the depot to j is also a way from j home). Every elementary
    route splits so at its last task within ``half`` steps; joins need disjoint memories.
    A join is looked for only while it could lower the least reduced cost or enter the
    ``max_routes`` cheapest (labels by cost at each task, so a search stops at the first
    too dear, and a label at i whose cheapest join is too dear ends the search at i).
    ``prize[j]`` is task j's dual (counted in both halves of a join, so given back once).

    Subset-row cuts (Jepsen et al. 2008) on task triplets, with limited memory (Pecin, Pessoa,
    Poggi, Uchoa 2017): ``cut_of[j]`` has bit k set if task j is in cut k, ``cut_mem[j]`` if
    j is in cut k's memory (its tasks and more), ``cut_pen[k] >= 0`` is minus its dual. A
    label keeps the parity of its visits to each cut, forgotten where it enters a task out of
    the cut's memory; every second visit remembered pays the penalty
    (:func:`mrta.exact.route_master.cut_hits` counts the same for a column). Dominance then
    needs the cost plus the penalties the dominating label may still pay where the other
    would not. A join of two halves by the arc i -> j pays where both remember an odd visit
    (a parity at i or j is already forgotten there if it is out of the memory).

    ``work`` counts the steps whose time does not grow with a label's count alone: each
    extension tried, each dominance comparison, each join tried. The search stops where it
    passes ``max_work`` (the caller's deadline, at its measured work rate: the labelling cannot
    look at a clock), and is then not complete.

    ``complete`` is True when the search ran to the end with exact dominance (``relaxed``
    False) and under ``max_labels`` and ``max_work``: then the least reduced cost is exact
    over ng-routes (or no route has one below ``-tol``). ``relaxed`` ignores the memory in
    dominance (a heuristic: fewer labels, some routes missed).
    """
    n1 = tarc.shape[0]
    width = ng.shape[1]
    cap = 1024
    lnode = np.empty(cap, dtype=np.int64)
    ltime = np.empty(cap, dtype=np.int64)
    lcost = np.empty(cap, dtype=np.float64)
    lmask = np.empty(cap, dtype=np.int64)
    lcut = np.zeros(cap, dtype=np.int64)
    lpar = np.empty(cap, dtype=np.int64)
    alive = np.empty(cap, dtype=np.bool_)
    # the labels at task j with memory bits ``low`` (the first KEY_BITS places of ng[j]) form
    # the list head[j * keys + low], linked by lnext: a label can be dominated only by one
    # whose memory is a subset of its own, and dominate only one whose memory is a superset,
    # so a dominance test walks those lists alone (relaxed: one list per task)
    low = (1 << min(width, KEY_BITS)) - 1 if not relaxed else 0
    keys = low + 1
    head = np.full(n1 * keys, -1, dtype=np.int64)
    lnext = np.empty(cap, dtype=np.int64)
    # per list, bounds on its labels' time and cost (kept on insertion, never tightened on
    # removal, so still bounds): a list none of whose labels can pass a test is not walked
    kmin_t = np.zeros(n1 * keys, dtype=np.int64)
    kmax_t = np.zeros(n1 * keys, dtype=np.int64)
    kmin_c = np.zeros(n1 * keys)
    kmax_c = np.zeros(n1 * keys)
    n_cuts = cut_pen.shape[0]
    lnode[0], ltime[0], lcost[0], lmask[0], lpar[0], alive[0] = 0, 0, start_cost, 0, -1, True
    nl = 1
    # buckets by time: labels are processed in order of time (every arc takes >= 1 step)
    heap = [(0, 0)]

    rcost = np.full(max_routes, INF)
    rlab = np.full(max_routes, -1, dtype=np.int64)
    rlab2 = np.full(max_routes, -1, dtype=np.int64)
    nroutes = 0
    worst = 0  # slot of the dearest kept route
    best_rc = INF
    complete = True
    work = 0
    while len(heap) > 0:
        if work > max_work:
            complete = False
            break
        t, li = heapq.heappop(heap)
        if not alive[li]:
            continue
        i = lnode[li]
        c = lcost[li]
        m = lmask[li]
        cb = lcut[li]
        if i != 0 and allowed[i, 0] and t + tarc[i, 0] <= battery:  # home: a route
            rc = c + carc[i, 0]
            if rc < best_rc:
                best_rc = rc
            if rc < -tol:
                if nroutes < max_routes:
                    rcost[nroutes], rlab[nroutes] = rc, li
                    nroutes += 1
                    if nroutes == max_routes:
                        worst = int(np.argmax(rcost))
                elif rc < rcost[worst]:
                    rcost[worst], rlab[worst] = rc, li
                    worst = int(np.argmax(rcost))
        if t > half:
            continue  # beyond half way: a backward half only
        for j in range(1, n1):
            work += 1
            if j == i or not allowed[i, j]:
                continue
            if i != 0:
                p = pos[i, j]
                if p >= 0 and (m >> p) & 1:
                    continue  # j is in the memory: not an ng-route
            nt = t + tarc[i, j]
            if nt > battery:
                continue
            nc = c + carc[i, j]
            nb = cb
            if n_cuts:
                nb = cb & cut_mem[j]  # out of a cut's memory its parity is forgotten
                hit = cut_of[j]
                nc += _penalty(hit & nb, cut_pen)
                nb ^= hit
            if use_comp:
                if nc + comp[j, battery - nt] >= -tol:
                    continue
            elif nt + tarc[j, 0] > battery:
                continue
            nm = np.int64(0)
            for q in range(width):
                node = ng[j, q]
                if node < 0:
                    break
                if node == j:
                    nm |= np.int64(1) << q
                elif i != 0:
                    p = pos[i, node]
                    if p >= 0 and (m >> p) & 1:
                        nm |= np.int64(1) << q
            # dominance: first by a label whose memory is a subset of nm, then of the
            # labels whose memory is a superset
            dominated = False
            s = nm & low
            base = j * keys
            sub = s
            while True:
                work += 1
                key = base + sub
                k = head[key]
                if k >= 0 and (kmin_t[key] > nt or kmin_c[key] > nc + 1e-12):
                    k = -1
                while k >= 0:
                    work += 1
                    if (ltime[k] <= nt and lcost[k] <= nc + 1e-12
                            and (relaxed or (lmask[k] & ~nm) == 0)):
                        extra = _penalty(lcut[k] & ~nb, cut_pen) if n_cuts and not relaxed \
                            else 0.0
                        if lcost[k] + extra <= nc + 1e-12:
                            dominated = True
                            break
                    k = lnext[k]
                if dominated or sub == 0:
                    break
                sub = (sub - 1) & s
            if dominated:
                continue
            sup = s
            while sup <= low:
                work += 1
                prev = -1
                key = base + sup
                k = head[key]
                if k >= 0 and (kmax_t[key] < nt or kmax_c[key] < nc):
                    k = -1
                while k >= 0:
                    work += 1
                    after = lnext[k]
                    if (nt <= ltime[k] and nc <= lcost[k]
                            and (relaxed or (nm & ~lmask[k]) == 0)):
                        extra = _penalty(nb & ~lcut[k], cut_pen) if n_cuts and not relaxed \
                            else 0.0
                        if nc + extra <= lcost[k]:
                            alive[k] = False
                            if prev < 0:
                                head[key] = after
                            else:
                                lnext[prev] = after
                            k = after
                            continue
                    prev = k
                    k = after
                sup = (sup + 1) | s
            if nl >= max_labels:
                complete = False
                continue
            if nl == cap:
                cap *= 2
                lnode = _grow(lnode, cap)
                ltime = _grow(ltime, cap)
                lcost = _grow(lcost, cap)
                lmask = _grow(lmask, cap)
                lcut = _grow(lcut, cap)
                lpar = _grow(lpar, cap)
                alive = _grow(alive, cap)
                lnext = _grow(lnext, cap)
            lnode[nl], ltime[nl], lcost[nl], lmask[nl], lpar[nl], alive[nl] = (
                j, nt, nc, nm, li, True)
            lcut[nl] = nb
            key = base + s
            if head[key] < 0:
                kmin_t[key], kmax_t[key], kmin_c[key], kmax_c[key] = nt, nt, nc, nc
            else:
                kmin_t[key], kmax_t[key] = min(kmin_t[key], nt), max(kmax_t[key], nt)
                kmin_c[key], kmax_c[key] = min(kmin_c[key], nc), max(kmax_c[key], nc)
            lnext[nl] = head[key]
            head[key] = nl
            heapq.heappush(heap, (nt, nl))
            nl += 1
    if half < battery and work <= max_work:
        # the joins: every label within half way, by an arc, to a label read backwards
        # (cheapest first at each task, so a join search stops at the first too dear)
        count = np.zeros(n1 + 1, dtype=np.int64)
        for li in range(1, nl):
            if alive[li]:
                count[lnode[li] + 1] += 1
        start = np.cumsum(count)
        fill = start.copy()
        ids = np.empty(start[n1], dtype=np.int64)
        for li in range(1, nl):
            if alive[li]:
                ids[fill[lnode[li]]] = li
                fill[lnode[li]] += 1
        alive_at = [np.empty(0, dtype=np.int64) for _ in range(n1)]
        cheapest = np.full(n1, INF)  # the least cost of a label at j
        for j in range(1, n1):
            here = ids[start[j]: start[j + 1]]
            alive_at[j] = here[np.argsort(lcost[here])]
            if here.shape[0]:
                cheapest[j] = lcost[alive_at[j][0]]
        # ``dear``: the reduced cost from which a join is of no use
        dear = _useless_from(best_rc, nroutes, max_routes, rcost, worst, tol)
        for i in range(1, n1):
            if work > max_work:
                complete = False
                break
            step_in = INF  # the least cost of an arc from i and a label at its end
            for j in range(1, n1):
                if j != i and allowed[i, j]:
                    step_in = min(step_in, carc[i, j] + prize[j] + cheapest[j])
            for a in alive_at[i]:
                if work > max_work:
                    break  # the loop over i says so
                t1, c1, m1 = ltime[a], lcost[a], lmask[a]
                if c1 - start_cost + step_in >= dear:
                    break  # and so for every dearer label at i
                if t1 > half:
                    continue
                work += n1
                for j in range(1, n1):
                    if j == i or not allowed[i, j]:
                        continue
                    base = c1 - start_cost + carc[i, j] + prize[j]
                    room = battery - t1 - tarc[i, j] + service
                    for b in alive_at[j]:
                        work += 1
                        rc = base + lcost[b]
                        if rc >= dear:
                            break
                        if ltime[b] > room:
                            continue
                        m2 = lmask[b]
                        if n_cuts:
                            both = lcut[a] & lcut[b]
                            if both:
                                rc += _penalty(both, cut_pen)
                                if rc >= dear:
                                    continue
                        clash = False
                        for q in range(width):
                            if (m1 >> q) & 1:
                                node = ng[i, q]
                                p = pos[j, node]
                                if p >= 0 and (m2 >> p) & 1:
                                    clash = True
                                    break
                        if clash:
                            continue
                        if rc < best_rc:
                            best_rc = rc
                        if rc < -tol:
                            if nroutes < max_routes:
                                rcost[nroutes], rlab[nroutes], rlab2[nroutes] = rc, a, b
                                nroutes += 1
                                if nroutes == max_routes:
                                    worst = int(np.argmax(rcost))
                            elif rc < rcost[worst]:
                                rcost[worst], rlab[worst], rlab2[worst] = rc, a, b
                                worst = int(np.argmax(rcost))
                        dear = _useless_from(best_rc, nroutes, max_routes, rcost, worst, tol)
    if relaxed:
        complete = False
    # the routes, in the order of their cost
    order = np.argsort(rcost[:nroutes])
    lengths = np.zeros(nroutes, dtype=np.int64)
    flat = np.empty(0, dtype=np.int64)
    chunks = []
    for r in range(nroutes):
        li = rlab[order[r]]
        seq = []
        while li > 0:
            seq.append(lnode[li])
            li = lpar[li]
        forward = len(seq)
        li = rlab2[order[r]]
        back = []
        while li > 0:
            back.append(lnode[li])
            li = lpar[li]
        lengths[r] = forward + len(back)
        arr = np.empty(forward + len(back), dtype=np.int64)
        for q in range(forward):
            arr[q] = seq[forward - 1 - q]
        for q in range(len(back)):
            arr[forward + q] = back[q]
        chunks.append(arr)
    total = 0
    for r in range(nroutes):
        total += lengths[r]
    flat = np.empty(total, dtype=np.int64)
    o2 = 0
    for r in range(nroutes):
        flat[o2: o2 + lengths[r]] = chunks[r]
        o2 += lengths[r]
    return rcost[order], lengths, flat, nl, best_rc, complete, work


def ng_sets(d: np.ndarray, size: int) -> tuple[np.ndarray, np.ndarray]:
    """(ng, pos): ``ng[j]`` is task j and its ``size - 1`` nearest tasks (row 0, the depot,
    empty); ``pos[i, j]`` is j's place in ``ng[i]`` or -1."""
    n1 = d.shape[0]
    size = max(1, min(size, n1 - 1, 63))
    ng = np.full((n1, size), -1, dtype=np.int64)
    pos = np.full((n1, n1), -1, dtype=np.int64)
    for j in range(1, n1):
        dist = d[j, 1:].astype(np.float64) + d[1:, j].astype(np.float64)
        dist[j - 1] = -1.0  # itself first
        near = np.argsort(dist, kind="stable")[:size] + 1
        ng[j, : len(near)] = near
        pos[j, near] = np.arange(len(near))
    return ng, pos


class Pricer:
    """The pricing problem of one instance: arc times fixed, arc costs from the duals."""

    def __init__(self, d: np.ndarray, service: int, battery: int, distance_cost: float,
                 fixed_cost: float, unreachable: int, ng_size: int = 8):
        n1 = d.shape[0]
        self.n1 = n1
        self.battery = int(battery)
        self.fixed_cost = float(fixed_cost)
        self.distance_cost = float(distance_cost)
        dd = np.asarray(d, dtype=np.int64)
        self.exists = dd < unreachable
        np.fill_diagonal(self.exists, False)
        tarc = dd.copy()
        tarc[:, 1:] += int(service)
        tarc[~self.exists] = self.battery + 1
        self.tarc = np.minimum(tarc, self.battery + 1)
        self.moves = np.where(self.exists, dd, 0).astype(np.float64)
        self.ng, self.pos = ng_sets(np.where(self.exists, dd, 1 << 40), ng_size)
        self.horizon = self.battery if self.battery <= MAX_COMPLETION_STEPS else 0
        self.labels = 0  # made in the last call
        self.work = 0  # done in the last call (see :func:`label`)
        self.completion_rate = COMPLETION_RATE  # seconds per table step, as measured
        self.service = int(service)
        self.prize = np.zeros(n1)
        self.bidirectional = True
        self.cut_of = np.zeros(n1, dtype=np.int64)  # subset-row cuts: see :func:`label`
        self.cut_mem = np.zeros(n1, dtype=np.int64)
        self.cut_pen = np.zeros(0)

    def set_cuts(self, triplets: Sequence[tuple[int, int, int]], duals: np.ndarray,
                 memories: Sequence[Collection[int]] | None = None) -> None:
        """The subset-row cuts' members, memories (None: every task, the cuts of Jepsen et al.)
        and penalties (minus their <= rows' duals)."""
        self.cut_of = np.zeros(self.n1, dtype=np.int64)
        self.cut_mem = np.zeros(self.n1, dtype=np.int64)
        for k, tri in enumerate(triplets):
            bit = np.int64(1) << k
            for j in tri:
                self.cut_of[j] |= bit
            if memories is None:
                self.cut_mem[1:] |= bit
            else:
                for j in {*tri, *memories[k]}:
                    self.cut_mem[j] |= bit
        self.cut_pen = np.maximum(0.0, -np.asarray(duals, dtype=np.float64))

    def arc_costs(self, task_duals: np.ndarray, edge_duals: np.ndarray | None = None
                  ) -> np.ndarray:
        """Reduced arc costs: distance cost per move, minus the dual of the task entered
        (and of the edge's branching row)."""
        carc = self.distance_cost * self.moves
        carc[:, 1:] -= task_duals[None, :]
        self.prize = np.zeros(self.n1)
        self.prize[1:] = task_duals
        if edge_duals is not None:
            carc = carc - edge_duals - edge_duals.T
        return carc

    def completion(self, carc: np.ndarray, allowed: np.ndarray,
                   seconds: float | None = None) -> np.ndarray | None:
        """The completion table, or None: above :data:`MAX_COMPLETION_STEPS`, or where its
        expected time (n^2 x battery steps at the rate measured so far) exceeds half of
        ``seconds``, the time left (it cannot be stopped: at 1000 tasks and battery 600 one
        table takes 20.6 s). Without it the labelling prunes less, and the work budget bounds
        it instead."""
        if not self.horizon:
            return None
        steps = float(self.n1) ** 2 * (self.horizon + 1)
        if seconds is not None and steps * self.completion_rate > 0.5 * seconds:
            return None
        t0 = now()
        comp = completion_table(self.tarc, carc, allowed, self.horizon)
        spent = now() - t0
        if steps > 1e6 and spent > 0.01:  # a measurable call (not a numba compile's first one)
            self.completion_rate = spent / steps
        return comp

    def bound(self, carc: np.ndarray, allowed: np.ndarray, comp: np.ndarray | None,
              start_cost: float) -> float:
        """A lower bound on every route's reduced cost (-inf without a completion table)."""
        if comp is None:
            return -INF
        return float(q_route_bound(self.tarc, carc, allowed, comp, start_cost, self.battery))

    def edge_bounds(self, carc: np.ndarray, allowed: np.ndarray, comp: np.ndarray | None,
                    start_cost: float) -> np.ndarray | None:
        """``lb[a, b]``: a lower bound on the reduced cost of every route that uses the
        undirected edge {a, b} (either way); None without a completion table."""
        if comp is None:
            return None
        lb = arc_bounds(self.tarc, carc, allowed, comp, float(start_cost), self.battery,
                        self.prize, self.service)
        return np.minimum(lb, lb.T)

    def price(self, carc: np.ndarray, allowed: np.ndarray, comp: np.ndarray | None,
              start_cost: float, *, relaxed: bool, max_labels: int = 2_000_000,
              max_work: int = MAX_WORK, max_routes: int = 60, tol: float = 1e-6
              ) -> tuple[list[tuple[int, ...]], list[float], float, bool]:
        """(routes with negative reduced cost, their reduced costs, the least reduced cost
        found, whether that least is exact over ng-routes). ``self.labels`` and
        ``self.work`` say what the call made and did (:func:`label`)."""
        use = comp is not None
        table = comp if comp is not None else np.zeros((1, 1))
        # the heuristic (dominance without memories) runs one way: its joins would need the
        # memories it ignores
        half = (self.battery + 1) // 2 if self.bidirectional and not relaxed else self.battery
        costs, lengths, flat, made, best, complete, work = label(
            self.tarc, carc, allowed, float(start_cost), self.battery, self.ng, self.pos,
            table, use, relaxed, max_labels, max_work, max_routes, tol, half, self.prize,
            self.service, self.cut_of, self.cut_pen, self.cut_mem)
        self.labels = int(made)
        self.work = int(work)
        routes, at = [], 0
        for ln in lengths:
            routes.append(tuple(int(x) for x in flat[at: at + ln]))
            at += int(ln)
        return routes, [float(c) for c in costs], float(best), bool(complete)
