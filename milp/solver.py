"""Solve the time-expanded MILP with HiGHS, through cvxpy (the default) or through highspy
directly (the path that takes a MIP start). Both give a solver-neutral ``Solution``.

Status, whatever the modelling layer says: proven optimal -> ``optimal``; a limit with an
incumbent -> ``feasible`` with HiGHS' dual bound; a limit with no incumbent -> ``no_solution``
(cvxpy reports ``user_limit`` and may hand back zeros then); proven infeasible -> ``infeasible``.
"""

from __future__ import annotations

import contextlib
import os
import sys
import time
import warnings
from collections.abc import Iterator
from typing import Any

import numpy as np

from milp.model import DEPART, RETURN, Options, TimeExpandedModel, build, robots_upper_bound
from mrta.collisions import positions
from mrta.errors import MrtaError
from mrta.instance import Instance
from mrta.planner import planned_solution
from mrta.routes import nearest_neighbour_routes
from mrta.routing_bound import MAX_TASKS, routing_optimum
from mrta.solution import Route, Solution, Status
from mrta.validate import certify, validate

DEFAULT_TIME_LIMIT = 60.0


def solve(instance: Instance, *, time_limit: float | None = DEFAULT_TIME_LIMIT,
          mip_rel_gap: float = 1e-6, threads: int | None = None,
          warm_start: Solution | None = None, log: bool = False, seed: int | None = None,
          robots: int | None = None, options: Options | None = None,
          backend: str | None = None) -> Solution:
    """Build and solve the MILP of ``instance``.

    Parameters
    ----------
    time_limit
        seconds for HiGHS (None: no limit); model building and compiling come on top.
    mip_rel_gap
        HiGHS' relative gap at which a solution counts as optimal.
    warm_start
        a feasible solution (e.g. a GA's) given to HiGHS as a MIP start; it also bounds the
        number of robot copies in the model. Uses the highspy back end.
    robots
        robot copies in the model (default: the instance's count, or fewer when a warm start
        proves no optimum uses more).
    backend
        ``"cvxpy"`` (default without a warm start) or ``"highspy"``.
    seed
        ignored: the MILP is deterministic (accepted so every method is called alike).
    """
    del seed
    t0 = time.perf_counter()
    opts = options or Options()
    incumbent, floor = None, None
    if opts.robot_upper_bound or opts.cutoff:
        incumbent = routing_incumbent(instance)
    if opts.routing_bound and instance.n_tasks <= MAX_TASKS:
        try:
            relaxed = routing_optimum(instance)
        except ValueError:  # no tours within battery and fleet: HiGHS will prove infeasibility
            relaxed = None
        if relaxed is not None:
            floor = relaxed.cost  # exact: sums of the integer distance matrix times the costs
            candidate = planned_solution(instance, relaxed.routes, "incumbent")
            if incumbent is None or float(candidate.objective or 0) < float(
                    incumbent.objective or 0):
                incumbent = candidate
    if warm_start is not None:
        report = validate(instance, warm_start)
        if not report.feasible:
            raise MrtaError("the warm start is not a feasible solution of this instance: "
                            + "; ".join(str(v) for v in report.violations[:3]))
        warm_start.objective = report.cost
        if incumbent is None or report.cost < float(incumbent.objective or 0):
            incumbent = warm_start
    cost = None if incumbent is None else float(incumbent.objective or 0)
    if robots is None and incumbent is not None and cost is not None and opts.robot_upper_bound:
        robots = max(robots_upper_bound(instance, cost), incumbent.robots_used or 1)
    backend = backend or ("highspy" if warm_start is not None else "cvxpy")
    if backend not in ("cvxpy", "highspy"):
        raise MrtaError(f"unknown MILP back end {backend!r}: use cvxpy or highspy")
    if backend == "cvxpy" and warm_start is not None:
        raise MrtaError("cvxpy does not pass a MIP start to HiGHS: use backend='highspy'")
    # cvxpy cannot hand HiGHS a MIP start, so there HiGHS is asked for a solution strictly
    # better than the incumbent (by its relative gap): "infeasible" then proves the incumbent
    # optimal. highspy gets the incumbent as its start and a cutoff just above it.
    strict = backend == "cvxpy"
    cutoff = None
    if cost is not None and opts.cutoff:
        cutoff = cost * (1 - mip_rel_gap) if strict else cost + 1e-6 * max(1.0, abs(cost))
    model = build(instance, robots=robots, options=opts, cutoff=cutoff, floor=floor)
    start = None
    if backend == "highspy" and incumbent is not None:
        start = start_vector(model, incumbent)
    raw = solve_model(model, backend=backend, time_limit=time_limit, mip_rel_gap=mip_rel_gap,
                      threads=threads, log=log, start=start)
    stats = {"backend": backend, "build_s": round(model.build_seconds, 4), **model.stats,
             **{k: v for k, v in raw.items() if k not in ("x", "status", "bound")}}
    status, x, bound = raw["status"], raw["x"], raw["bound"]
    stats["incumbent"] = cost
    stats["routing_bound"] = None if floor is None else floor
    common: dict[str, Any] = dict(instance=instance.name, method="milp", seed=None,
                                  runtime_s=time.perf_counter() - t0, stats=stats)
    if status == Status.ERROR or (incumbent is None and not status.has_solution):
        return Solution(status=status, bound=bound, **common)
    if strict and cutoff is not None:
        # nothing costs less than the cutoff outside the model's feasible region
        bound = cutoff if status == Status.INFEASIBLE else min(
            cutoff, bound if bound is not None else -np.inf)
        if not np.isfinite(bound):
            bound = None
    if status.has_solution:
        sol = certify(instance, Solution(status=status, routes=extract(model, x), **common))
        claimed = float(model.c @ x)
        if abs(claimed - float(sol.objective or 0)) > 1e-6 * max(1.0, abs(claimed)):
            raise RuntimeError(f"milp: the model's objective {claimed:g} differs from the "
                               f"validated cost {sol.objective:g}")
    else:  # HiGHS found nothing better in time, or proved nothing better exists
        assert incumbent is not None
        stats["from_incumbent"] = True
        sol = certify(instance, Solution(status=Status.FEASIBLE, routes=list(incumbent.routes),
                                         **common))
    if floor is not None:
        bound = floor if bound is None else max(bound, floor)
    if bound is not None and sol.objective is not None:
        bound = min(bound, sol.objective)
        if sol.objective - bound <= mip_rel_gap * max(1.0, abs(sol.objective)) + 1e-9:
            sol.status = Status.OPTIMAL  # HiGHS' bound (or its proof of no better) meets it
    sol.bound = bound
    return sol


def solve_model(model: TimeExpandedModel, *, backend: str = "cvxpy",
                time_limit: float | None = None, mip_rel_gap: float = 1e-6,
                threads: int | None = None, log: bool = False,
                start: np.ndarray | None = None) -> dict[str, Any]:
    """Solve a built model; returns status, x (or None), HiGHS' bound and timing figures."""
    with quiet(not log):
        if backend == "cvxpy":
            return _solve_cvxpy(model, time_limit, mip_rel_gap, threads, log)
        return _solve_highspy(model, time_limit, mip_rel_gap, threads, log, start)


@contextlib.contextmanager
def quiet(enabled: bool) -> Iterator[None]:
    """Silence file descriptor 1 (HiGHS prints its banner from C++ even with logging off)."""
    if not enabled:
        yield
        return
    sys.stdout.flush()
    saved = os.dup(1)
    try:
        with open(os.devnull, "w") as null:
            os.dup2(null.fileno(), 1)
            yield
    finally:
        sys.stdout.flush()
        os.dup2(saved, 1)
        os.close(saved)


def routing_incumbent(instance: Instance) -> Solution | None:
    """A checked feasible solution from nearest-neighbour orders along shortest legs."""
    routes = nearest_neighbour_routes(instance)
    if len(routes) > instance.robots:
        return None
    return planned_solution(instance, routes, "incumbent")


def _solve_cvxpy(model: TimeExpandedModel, time_limit: float | None, gap: float,
                 threads: int | None, log: bool) -> dict[str, Any]:
    import cvxpy as cp

    t0 = time.perf_counter()
    ib = np.flatnonzero(model.integer)
    ic = np.flatnonzero(~model.integer)
    zb = cp.Variable(len(ib), boolean=True)
    zc = cp.Variable(len(ic))
    a_eq, a_ub = model.a_eq.tocsc(), model.a_ub.tocsc()
    cons = [a_eq[:, ib] @ zb + a_eq[:, ic] @ zc == model.b_eq, zc >= 0, zc <= 1]
    if a_ub.shape[0]:
        cons.append(a_ub[:, ib] @ zb + a_ub[:, ic] @ zc <= model.b_ub)
    fixed0 = np.flatnonzero(model.upper[ib] == 0)
    fixed1 = np.flatnonzero(model.lower[ib] == 1)
    if fixed0.size:
        cons.append(zb[fixed0] == 0)
    if fixed1.size:
        cons.append(zb[fixed1] == 1)
    prob = cp.Problem(cp.Minimize(model.c[ib] @ zb + model.c[ic] @ zc), cons)
    opts: dict[str, Any] = {"mip_rel_gap": gap}
    if time_limit is not None:
        opts["time_limit"] = float(time_limit)
    if threads is not None:
        opts["threads"] = int(threads)
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", UserWarning)  # "may be inaccurate": mapped below
            prob.solve(solver=cp.HIGHS, verbose=log, **opts)
    except cp.error.SolverError as exc:
        return {"status": Status.ERROR, "x": None, "bound": None, "message": str(exc)}
    total = time.perf_counter() - t0
    stats = prob.solver_stats
    info = stats.extra_stats
    solve_s = float(stats.solve_time or 0.0)
    has_primal = info is not None and int(getattr(info, "primal_solution_status", 0)) == 2
    status = _status(prob.status, has_primal, info)
    x = None
    if status.has_solution:
        x = np.zeros(model.n_columns)
        x[ib] = np.asarray(zb.value).ravel()
        x[ic] = np.asarray(zc.value).ravel()
    return {"status": status, "x": x, "bound": _bound(info, status, prob.value),
            "compile_s": round(total - solve_s, 4), "solve_s": round(solve_s, 4),
            "nodes": int(getattr(info, "mip_node_count", 0) or 0),
            "solver_status": str(prob.status)}


def _status(cvx_status: str, has_primal: bool, info: Any) -> Status:
    if cvx_status == "optimal":
        return Status.OPTIMAL
    if cvx_status in ("infeasible", "infeasible_inaccurate"):
        return Status.INFEASIBLE
    if cvx_status in ("user_limit", "optimal_inaccurate") or info is not None:
        # a limit: an incumbent only if HiGHS says it has a feasible primal solution
        return Status.FEASIBLE if has_primal else Status.NO_SOLUTION
    return Status.ERROR


def _bound(info: Any, status: Status, value: float | None) -> float | None:
    if status == Status.OPTIMAL and value is not None:
        dual = getattr(info, "mip_dual_bound", None)
        return float(dual) if dual is not None and np.isfinite(dual) else float(value)
    dual = getattr(info, "mip_dual_bound", None) if info is not None else None
    if dual is None or not np.isfinite(dual):
        return None
    return float(dual)


def _solve_highspy(model: TimeExpandedModel, time_limit: float | None, gap: float,
                   threads: int | None, log: bool, start: np.ndarray | None) -> dict[str, Any]:
    import highspy

    t0 = time.perf_counter()
    h = highspy.Highs()
    h.setOptionValue("output_flag", bool(log))
    h.setOptionValue("mip_rel_gap", gap)
    if time_limit is not None:
        h.setOptionValue("time_limit", float(time_limit))
    if threads is not None:
        h.setOptionValue("threads", int(threads))
    lp = highspy.HighsLp()
    n = model.n_columns
    a = __import__("scipy").sparse.vstack([model.a_eq, model.a_ub]).tocsc()
    lp.num_col_, lp.num_row_ = n, a.shape[0]
    lp.col_cost_ = model.c
    lp.col_lower_, lp.col_upper_ = model.lower, model.upper
    inf = highspy.kHighsInf
    lp.row_lower_ = np.concatenate([model.b_eq, np.full(len(model.b_ub), -inf)])
    lp.row_upper_ = np.concatenate([model.b_eq, model.b_ub])
    lp.a_matrix_.format_ = highspy.MatrixFormat.kColwise
    lp.a_matrix_.start_ = a.indptr
    lp.a_matrix_.index_ = a.indices
    lp.a_matrix_.value_ = a.data
    lp.integrality_ = [highspy.HighsVarType.kInteger if b else highspy.HighsVarType.kContinuous
                       for b in model.integer]
    h.passModel(lp)
    if start is not None:
        sol = highspy.HighsSolution()
        sol.col_value = list(start)
        sol.value_valid = True
        h.setSolution(sol)
    compile_s = time.perf_counter() - t0
    t1 = time.perf_counter()
    h.run()
    solve_s = time.perf_counter() - t1
    ms = h.getModelStatus()
    info = h.getInfo()
    has_primal = int(info.primal_solution_status) == 2
    if ms == highspy.HighsModelStatus.kOptimal:
        status = Status.OPTIMAL
    elif ms == highspy.HighsModelStatus.kInfeasible:
        status = Status.INFEASIBLE
    elif ms in (highspy.HighsModelStatus.kTimeLimit, highspy.HighsModelStatus.kIterationLimit,
                highspy.HighsModelStatus.kSolutionLimit, highspy.HighsModelStatus.kInterrupt):
        status = Status.FEASIBLE if has_primal else Status.NO_SOLUTION
    else:
        status = Status.ERROR
    x = np.asarray(h.getSolution().col_value) if status.has_solution else None
    bound = None
    if status.has_solution or status == Status.NO_SOLUTION:
        dual = float(info.mip_dual_bound)
        bound = dual if np.isfinite(dual) else None
    return {"status": status, "x": x, "bound": bound, "compile_s": round(compile_s, 4),
            "solve_s": round(solve_s, 4), "nodes": int(info.mip_node_count),
            "solver_status": h.modelStatusToString(ms)}


def extract(model: TimeExpandedModel, x: np.ndarray) -> list[Route]:
    """Turn arc and service values into each used robot's task order and path."""
    inst, s = model.instance, model.instance.service_time
    routes = []
    for k in range(model.robots):
        if x[model.used_index(k)] < 0.5:
            continue
        arcs = np.flatnonzero(x[k * model.n_arcs : (k + 1) * model.n_arcs] > 0.5)
        y0 = model.robots * model.n_arcs + k * model.n_y
        ys = np.flatnonzero(x[y0 : y0 + model.n_y] > 0.5)
        leaving = {int(model.arc_time[a]): int(a) for a in arcs}  # one arc a robot a step
        serve = {(int(model.y_time[y]), int(inst.tasks[model.y_task[y]])) for y in ys}
        t = min(int(model.arc_time[a]) for a in arcs if model.arc_kind[a] == DEPART)
        path = [inst.depot] * (t + 1)
        tasks: list[int] = []
        while True:
            cell = path[-1]
            if (t, cell) in serve:  # (7) serve s steps, then leave
                serve.discard((t, cell))
                tasks.append(cell)
                path += [cell] * s
                t += s
                continue
            a = leaving[t]
            path.append(int(model.arc_head[a]))
            t += 1
            if model.arc_kind[a] == RETURN:
                break
        routes.append(Route(tuple(tasks), tuple(path)))
    return routes


def start_vector(model: TimeExpandedModel, sol: Solution, ordered: bool = False) -> np.ndarray:
    """A solution as a column vector of ``model`` (for a MIP start), robots ordered as the
    symmetry breaking wants; ``ordered`` keeps route k as robot k (an assignment model)."""
    inst = model.instance
    index = {c: i for i, c in enumerate(inst.tasks)}
    routes = list(sol.routes) if ordered else sorted(
        sol.routes, key=lambda r: min(index[c] for c in r.tasks) if r.tasks else 1e9)
    if len(routes) > model.robots:
        raise MrtaError(f"the warm start uses {len(routes)} robots; the model has {model.robots}")
    arc_of = {(int(t), int(u), int(v)): int(a) for a, (t, u, v) in
              enumerate(zip(model.arc_time, model.arc_tail, model.arc_head, strict=True))}
    y_of = {(int(model.y_task[y]), int(model.y_time[y])): int(y) for y in range(model.n_y)}
    x = np.zeros(model.n_columns)
    s = inst.service_time
    for k, r in enumerate(routes):
        x[model.used_index(k)] = 1
        path = r.path
        order = [index[c] for c in r.tasks]
        t = 0
        while t < len(path) - 1:
            if order and path[t] == inst.tasks[order[0]] and t + s < len(path) \
                    and all(c == path[t] for c in path[t : t + s + 1]) and (order[0], t) in y_of:
                x[model.y_index(k, y_of[(order.pop(0), t)])] = 1
                t += s
                continue
            a = arc_of.get((t, path[t], path[t + 1]))
            if a is None:
                raise MrtaError(f"the warm start's step {path[t] + 1} -> {path[t + 1] + 1} at "
                                f"t={t} is not in the model")
            x[model.x_index(k, a)] = 1
            t += 1
    # collision variables from the paths
    pos = positions([r.path for r in routes], inst.depot, model.horizon + 1)
    n_bin = model.n_binary
    n_nodes = len(model.node_cell)
    node_of = {(int(t), int(c)): i for i, (t, c) in enumerate(zip(model.node_time,
                                                               model.node_cell, strict=True))}
    edge_of = {(int(a), int(b)): e for e, (a, b) in enumerate(model.swap_arcs)}
    n_c = model.n_pairs_vertex * n_nodes
    pairs = [(ka, kb) for ka in range(model.robots) for kb in range(ka + 1, model.robots)]
    for q, (ka, kb) in enumerate(pairs):
        if kb >= len(routes):
            continue
        if model.n_pairs_vertex:
            same = (pos[ka] == pos[kb]) & (pos[ka] != inst.depot)
            for hit in np.flatnonzero(same).tolist():
                x[n_bin + q * n_nodes + node_of[(hit, int(pos[ka, hit]))]] = 1
        if model.n_pairs_swap:
            for step in range(pos.shape[1] - 1):
                u, v = int(pos[ka, step]), int(pos[ka, step + 1])
                if u != v and (int(pos[kb, step]), int(pos[kb, step + 1])) == (v, u):
                    fwd, rev = arc_of.get((step, u, v)), arc_of.get((step, v, u))
                    e = edge_of.get((fwd, rev), edge_of.get((rev, fwd))) \
                        if fwd is not None and rev is not None else None
                    if e is not None:
                        x[n_bin + n_c + q * len(model.swap_arcs) + e] = 1
    return x
