"""Local search on routes over the shortest-path distances (collisions not seen here):
relocate, swap, 2-opt within a route and 2-opt* between routes, first improvement, until no
move lowers fixed plus distance cost within the battery and the fleet.

Routes are lists of task points (1..n); 0 is the depot. Distances are symmetric.
"""

from __future__ import annotations

import numpy as np

from mrta.instance import Instance
from mrta.routes import Routes, route_moves

TOL = 1e-9


class LocalSearch:
    def __init__(self, inst: Instance, max_passes: int = 50):
        self.d = inst.paths.matrix.astype(np.int64)
        self.s, self.b, self.fleet = inst.service_time, inst.battery, inst.robots
        self.fc, self.dc = inst.fixed_cost, inst.distance_cost
        self.max_passes = max_passes

    def __call__(self, routes: Routes) -> Routes:
        routes = [list(r) for r in routes if r]
        moves = [route_moves(self.d, r) for r in routes]
        for _ in range(self.max_passes):
            if not (self._relocate(routes, moves) or self._swap(routes, moves)
                    or self._two_opt(routes, moves) or self._two_opt_star(routes, moves)):
                break
            keep = [k for k, r in enumerate(routes) if r]
            routes, moves = [routes[k] for k in keep], [moves[k] for k in keep]
        return routes

    def _fits(self, moves: int, tasks: int) -> bool:
        return moves + self.s * tasks <= self.b

    def _relocate(self, routes: Routes, moves: list[int]) -> bool:
        """Move one task to its best position in another route (or within its own)."""
        d = self.d
        # every insertion slot of every route: between prev p and next q
        slot_route, slot_pos, slot_p, slot_q = [], [], [], []
        for b, rb in enumerate(routes):
            ext = [0, *rb, 0]
            for j in range(len(rb) + 1):
                slot_route.append(b)
                slot_pos.append(j)
                slot_p.append(ext[j])
                slot_q.append(ext[j + 1])
        sr, sp, sq = np.array(slot_route), np.array(slot_p), np.array(slot_q)
        spos = np.array(slot_pos)
        room = np.array([self.b - self.s * (len(r) + 1) - m for r, m in zip(routes, moves,
                                                                             strict=True)])
        base = d[sp, sq]
        for a, ra in enumerate(routes):
            for i, x in enumerate(ra):
                pa = ra[i - 1] if i else 0
                na = ra[i + 1] if i + 1 < len(ra) else 0
                removal = int(d[pa, na] - d[pa, x] - d[x, na])
                emptied = len(ra) == 1
                add = d[sp, x] + d[x, sq] - base
                ok = (sr != a) & (add <= room[sr])
                gain = np.where(ok, (self.fc if emptied else 0.0) - self.dc * (removal + add),
                                -np.inf)
                k = int(np.argmax(gain))
                if gain[k] > TOL:
                    b, j = int(sr[k]), int(spos[k])
                    routes[b].insert(j, x)
                    del ra[i]
                    moves[a] = 0 if emptied else moves[a] + removal
                    moves[b] += int(add[k])
                    return True
                # within the route: move x to another position
                rest = ra[:i] + ra[i + 1 :]
                left = moves[a] + removal
                for j in range(len(rest) + 1):
                    if j == i:
                        continue
                    p = rest[j - 1] if j else 0
                    q = rest[j] if j < len(rest) else 0
                    extra = int(d[p, x] + d[x, q] - d[p, q])
                    if left + extra < moves[a]:
                        rest.insert(j, x)
                        ra[:] = rest
                        moves[a] = left + extra
                        return True
        return False

    def _swap(self, routes: Routes, moves: list[int]) -> bool:
        d = self.d
        for a, ra in enumerate(routes):
            for b in range(a + 1, len(routes)):
                rb = routes[b]
                for i, x in enumerate(ra):
                    pa = ra[i - 1] if i else 0
                    na = ra[i + 1] if i + 1 < len(ra) else 0
                    for j, y in enumerate(rb):
                        pb = rb[j - 1] if j else 0
                        nb = rb[j + 1] if j + 1 < len(rb) else 0
                        da = int(d[pa, y] + d[y, na] - d[pa, x] - d[x, na])
                        db = int(d[pb, x] + d[x, nb] - d[pb, y] - d[y, nb])
                        if da + db < 0 and self._fits(moves[a] + da, len(ra)) \
                                and self._fits(moves[b] + db, len(rb)):
                            ra[i], rb[j] = y, x
                            moves[a] += da
                            moves[b] += db
                            return True
        return False

    def _two_opt(self, routes: Routes, moves: list[int]) -> bool:
        d = self.d
        for a, ra in enumerate(routes):
            ext = [0, *ra, 0]
            n = len(ra)
            for i in range(1, n):
                for j in range(i + 1, n + 1):
                    delta = int(d[ext[i - 1], ext[j]] + d[ext[i], ext[j + 1]]
                                - d[ext[i - 1], ext[i]] - d[ext[j], ext[j + 1]])
                    if delta < 0:
                        ra[i - 1 : j] = ra[i - 1 : j][::-1]
                        moves[a] += delta
                        return True
        return False

    def _two_opt_star(self, routes: Routes, moves: list[int]) -> bool:
        for a, ra in enumerate(routes):
            for b in range(a + 1, len(routes)):
                rb = routes[b]
                for i in range(len(ra) + 1):
                    for j in range(len(rb) + 1):
                        if (i, j) in ((0, 0), (len(ra), len(rb))):
                            continue
                        na, nb = ra[:i] + rb[j:], rb[:j] + ra[i:]
                        ma, mb = route_moves(self.d, na), route_moves(self.d, nb)
                        fixed = self.fc * ((not na) + (not nb))
                        gain = self.dc * (moves[a] + moves[b] - ma - mb) + fixed
                        if gain > TOL and self._fits(ma, len(na)) and self._fits(mb, len(nb)):
                            routes[a], routes[b] = na, nb
                            moves[a], moves[b] = ma, mb
                            return True
        return False
