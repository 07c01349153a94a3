"""How much does the paper's case depend on its lost gray cells? (issue 14)

    python reports/sensitivity.py reports/paper [--layouts 24] [--ga-layouts 2] [--runs 30]
                                                [--jobs 2] [--exact-limit 10]

The paper's Figure 1 lost its gray (blocked) cells. This script draws the family of layouts
the paper's text allows and solves each one:

- **The family.** The paper's 17 x 17 grid, depot 264, ten monitoring points and every figure of
  its case (10 robots, battery 60, service 2, fixed cost 60, distance cost 2, lambda 0.6,
  8-connected, no waits, vertex collisions). Never gray: the depot, the ten points, the 16 cells
  of the paper's printed R1 path and the side cells of R1's seven diagonal steps (so R1 is a
  legal path under every rule) -- 33 cells. Layout L at density p (5, 10, ..., 30 % of the 289
  cells) blocks the first round(p * 289) cells of one random order of the other 256 cells
  (``numpy.random.default_rng([14, L])``): a layout's gray cells at 10 % include its 5 % ones.
- **The rules.** Each layout under the four rule pairs (``motion.corner_cutting``,
  ``tasks.pass_through``): SPEC's (no, yes), cutting (yes, yes), serve-only (no, no) and the
  paper's (yes, no). A layout that cuts a task off under a rule is counted, not redrawn.
- **Per layout and rule**: ``exact``'s optimum (status, robots, moves, collisions, cost,
  bound), whether the paper's greedy decoding of its example chromosome gives its three routes,
  and whether mrta's Floyd legs of R1 are the printed path. For the first ``--ga-layouts``
  layouts of each density and rule, the paper's GA 30 times (seeds 1-30): mean, min, max and
  standard deviation of the cost, as the paper reports them.
- **Targeted searches** (simulated annealing over the gray cells outside R1, seeded, under each
  rule, toggling one cell a step): a layout whose greedy decoding of the example chromosome is
  the paper's 264-245-196-235-267-264 264-157-18-223-264 264-135-30-112-264, thinned to the
  gray cells it needs and then, where it can be, with cells beside R1 added until mrta's Floyd
  R1 is the printed path; and, starting from it, a layout whose routing optimum is 3 robots at
  cost 340 (no split of the tasks into two tours fits the battery). The best layout of each
  search, found or not, is solved by ``exact`` and the GA (30 runs) and written as TOML.

Writes, into the folder given: ``sensitivity.csv`` (one row per layout and rule),
``sensitivity-searches.csv``, ``sensitivity.md`` (the answer), ``sensitivity.png`` (the optimum
against density with the paper's 340 and 357.62) and ``sensitivity-<search>-<rule>.toml``.
Everything is seeded: the same arguments give the same files up to run times.
"""

from __future__ import annotations

import argparse
import concurrent.futures
import dataclasses
import itertools
import math
import statistics
import sys
import time
from pathlib import Path
from typing import Any

import numpy as np

import mrta
from mrta.grid import UNREACHABLE, Grid, shortest_paths
from mrta.paths.routes import PathBook, greedy_cut
from mrta.paths.routing_bound import routing_optimum, subset_tours

ROOT = Path(__file__).resolve().parent.parent
PAPER = ROOT / "instances" / "paper" / "li2017-open.toml"
SEED = 14  # the number: every random draw here starts from it
W = 17
DENSITIES = (0.05, 0.10, 0.15, 0.20, 0.25, 0.30)
RULES = {"spec": (False, True), "cutting": (True, True), "serve-only": (False, False),
         "paper": (True, False)}  # name -> (corner_cutting, pass_through)
R1 = (264, 246, 245, 229, 213, 196, 197, 215, 233, 234, 235, 251, 267, 266, 265, 264)
CHROMOSOME = (245, 196, 235, 267, 157, 18, 223, 135, 30, 112)
DECODING = ((245, 196, 235, 267), (157, 18, 223), (135, 30, 112))
PAPER_BEST, PAPER_MEAN, PAPER_MAX = 340.0, 357.62, 364.0


def protected(corner_cutting: bool, base: mrta.Instance) -> set[int]:
    """Cells never gray (0-based): depot, tasks, R1, and R1's diagonal side cells unless
    corner cutting makes them unnecessary (the random family keeps them under every rule)."""
    cells = {c - 1 for c in R1} | {base.depot} | set(base.tasks)
    if not corner_cutting:
        for a, b in itertools.pairwise(R1):
            (r1, c1), (r2, c2) = divmod(a - 1, W), divmod(b - 1, W)
            if r1 != r2 and c1 != c2:
                cells |= {r1 * W + c2, r2 * W + c1}
    return cells


def family_layout(base: mrta.Instance, layout: int, density: float) -> tuple[int, ...]:
    eligible = np.array(sorted(set(range(W * W)) - protected(False, base)))
    order = np.random.default_rng([SEED, layout]).permutation(eligible)
    return tuple(sorted(int(c) for c in order[: round(density * W * W)]))


def points_of(inst: mrta.Instance, serials: tuple[int, ...]) -> list[int]:
    return [inst.tasks.index(c - 1) + 1 for c in serials]


def decodes_as_paper(inst: mrta.Instance) -> bool:
    routes = greedy_cut(inst, points_of(inst, CHROMOSOME))
    return [tuple(inst.tasks[j - 1] + 1 for j in r) for r in routes] == list(DECODING)


def r1_mismatch(inst: mrta.Instance) -> int:
    """Cells where mrta's Floyd path of R1's route differs from the printed R1 path."""
    path = PathBook(inst).path(points_of(inst, DECODING[0]))
    cells = [path[0] + 1] + [b + 1 for a, b in itertools.pairwise(path) if a != b]
    if len(cells) != len(R1):
        return len(R1)
    return sum(a != b for a, b in zip(cells, R1, strict=True))


# -- one layout under one rule ---------------------------------------------------------------


def solve_one(task: tuple[Any, ...]) -> dict[str, Any]:
    """exact (and the GA's runs, if asked) on one layout under one rule."""
    density, layout, rule, blocked, runs, exact_limit = task
    cc, pt = RULES[rule]
    row: dict[str, Any] = {"density": density, "layout": layout, "rule": rule,
                           "corner_cutting": cc, "pass_through": pt, "blocked": len(blocked)}
    base = mrta.read_instance(PAPER)
    try:
        inst = dataclasses.replace(base, name=f"li2017-d{round(100 * density)}-l{layout}-{rule}",
                                   blocked=blocked, corner_cutting=cc, pass_through=pt)
    except mrta.InstanceError as exc:
        return {**row, "status": "invalid layout", "note": str(exc)}
    return {**row, **evaluate(inst, runs, exact_limit)}


def evaluate(inst: mrta.Instance, runs: int, exact_limit: float) -> dict[str, Any]:
    t0 = time.perf_counter()
    sol = mrta.solve(inst, "exact", time_limit=exact_limit)
    report = mrta.validate(inst, sol) if sol.status.has_solution else None
    if report is not None and not report.feasible:
        raise RuntimeError(f"{inst.name}: exact returned an infeasible plan")
    out: dict[str, Any] = {
        "status": sol.status.value, "proof": sol.proof or "",
        "robots": sol.robots_used, "moves": sol.distance, "collisions": sol.collisions,
        "cost": sol.objective, "bound": sol.bound, "exact_s": round(time.perf_counter() - t0, 2),
        "routing_optimum": routing_optimum(inst).cost,
        "decodes_as_paper": decodes_as_paper(inst), "r1_mismatch": r1_mismatch(inst)}
    if runs:
        t1 = time.perf_counter()
        costs, robots, moves, hits = [], [], [], []
        for seed in range(1, runs + 1):
            g = mrta.solve(inst, "ga", seed=seed)
            if not mrta.validate(inst, g).feasible:
                raise RuntimeError(f"{inst.name}: ga seed {seed} returned an infeasible plan")
            costs.append(float(g.objective or 0))
            robots.append(int(g.robots_used or 0))
            moves.append(int(g.distance or 0))
            hits.append(int(g.collisions or 0))
        out.update(ga_runs=runs, ga_mean=round(statistics.fmean(costs), 2), ga_min=min(costs),
                   ga_max=max(costs), ga_std=round(statistics.stdev(costs), 2),
                   ga_distance_mean=round(statistics.fmean(moves), 2),
                   ga_collisions_mean=round(statistics.fmean(hits), 2),
                   ga_robots=" ".join(f"{k}:{robots.count(k)}" for k in sorted(set(robots))),
                   ga_at_optimum=sum(c <= (sol.objective or math.inf) + 1e-6 for c in costs),
                   ga_s=round(time.perf_counter() - t1, 1))
        if sol.status.value == "optimal" and min(costs) < float(sol.objective or 0) - 1e-6:
            raise RuntimeError(f"{inst.name}: the GA beat exact's proven optimum")
    return out


# -- targeted searches -----------------------------------------------------------------------


class Layouts:
    """Fast distances on a layout for the searches: breadth-first search on the grid."""

    def __init__(self, base: mrta.Instance, rule: str):
        self.base, self.rule = base, rule
        self.cc, self.pt = RULES[rule]
        self.fixed = protected(self.cc, base)
        self.mutable = np.array(sorted(set(range(W * W)) - self.fixed))
        s = base.service_time
        self.s, self.b = s, base.battery

    def matrix(self, blocked: np.ndarray) -> np.ndarray | None:
        free = np.ones(W * W, dtype=bool)
        free[blocked] = False
        grid = Grid(W, W, free, 8, corner_cutting=self.cc)
        no_pass = None if self.pt else np.array(self.base.tasks, dtype=np.int64)
        d = shortest_paths(grid, self.base.points, "bfs", no_pass=no_pass).matrix
        alone = d[0, 1:] + self.s + d[1:, 0]  # each task served alone, out and back
        if (d[0, 1:] >= UNREACHABLE).any() or (alone > self.b).any():
            return None  # an invalid instance: a task cut off or out of the battery's reach
        return d

    def instance(self, blocked: np.ndarray, name: str) -> mrta.Instance | None:
        try:
            return dataclasses.replace(self.base, name=name, blocked=tuple(sorted(
                int(c) for c in blocked)), corner_cutting=self.cc, pass_through=self.pt)
        except mrta.InstanceError:
            return None


def route_steps(d: np.ndarray, s: int, route: list[int]) -> int:
    stops = [0, *route, 0]
    return sum(int(d[a, b]) for a, b in itertools.pairwise(stops)) + s * len(route)


def decoding_penalty(lay: Layouts, d: np.ndarray) -> float:
    """How far the greedy cut of the example chromosome is from the paper's three routes:
    each of the five battery tests (three routes fit, two extensions do not) by its margin."""
    idx = {c + 1: k for k, c in enumerate(lay.base.tasks, start=1)}
    r = [[idx[c] for c in route] for route in DECODING]
    b = lay.b
    fits = [route_steps(d, lay.s, x) for x in r]
    breaks = [route_steps(d, lay.s, r[0] + [r[1][0]]), route_steps(d, lay.s, r[1] + [r[2][0]])]
    return float(sum(max(0, f - b) for f in fits) + sum(max(0, b + 1 - x) for x in breaks))


def anneal(lay: Layouts, score: Any, seed: int, steps: int, start_density: float,
           start: tuple[int, ...] | None = None) -> tuple[np.ndarray, float, int]:
    """Simulated annealing over the gray cells outside the protected ones: toggle one cell a
    step; ``score(blocked) -> float or None`` (None: a task cut off). Stops at score 0.
    Starts from ``start`` (gray cells) or from random ones at ``start_density``."""
    rng = np.random.default_rng([SEED, seed])
    blocked_mask = np.zeros(W * W, dtype=bool)
    if start is not None:
        blocked_mask[list(start)] = True
    else:
        blocked_mask[rng.choice(lay.mutable, round(start_density * W * W), replace=False)] = True
    current = score(np.flatnonzero(blocked_mask))
    while current is None:
        blocked_mask[rng.choice(np.flatnonzero(blocked_mask))] = False
        current = score(np.flatnonzero(blocked_mask))
    best_mask, best = blocked_mask.copy(), current
    temperature = 3.0
    for step in range(steps):
        if best == 0:
            return np.flatnonzero(best_mask), best, step
        cell = int(rng.choice(lay.mutable))
        blocked_mask[cell] = ~blocked_mask[cell]
        trial = score(np.flatnonzero(blocked_mask))
        if trial is not None and (trial <= current
                                  or rng.random() < math.exp((current - trial) / temperature)):
            current = trial
            if trial < best:
                best_mask, best = blocked_mask.copy(), trial
        else:
            blocked_mask[cell] = ~blocked_mask[cell]
        temperature = max(0.05, temperature * 0.999)
    return np.flatnonzero(best_mask), best, steps


def routing_score(base: mrta.Instance, d: np.ndarray) -> float:
    """0 when the routing optimum (shortest legs, collisions left out) on legs ``d`` is 3
    robots at cost 340, else how far it is from that, in three terms: no split of the tasks
    into two tours may fit the battery (else 2 robots suffice), by a margin of 1 step at
    least; the cost is 340; the robots are 3. Read from ``d`` directly (Held-Karp and the
    partition DP of :mod:`mrta.paths.routing_bound`), without building an instance.
    """
    legs = _Legs(base, d)
    moves, h = subset_tours(legs)  # type: ignore[arg-type]
    tour = np.min(h + d[1:, 0][None, :].astype(np.float64), axis=1)  # not cut at the battery
    n = base.n_tasks
    size = np.array([bin(m).count("1") for m in range(1 << n)])
    steps = tour + base.service_time * size
    full = (1 << n) - 1
    split = np.arange(1, full)
    margin = float(np.min(np.maximum(steps[split], steps[full ^ split]))) - base.battery
    if margin < 1:  # 2 robots suffice: worse than any layout that needs 3
        return 50.0 + (1.0 - margin)
    opt = routing_optimum(legs, (moves, h))  # type: ignore[arg-type]
    return abs(opt.cost - PAPER_BEST) / 2 + 10.0 * (len(opt.routes) != 3)


class _Legs:
    """What :func:`mrta.paths.routing_bound.subset_tours` and ``routing_optimum`` read of an
    instance, with the legs of a layout under search."""

    def __init__(self, base: mrta.Instance, d: np.ndarray):
        self.paths = type("P", (), {"matrix": d})()
        self.n_tasks, self.service_time, self.battery = base.n_tasks, base.service_time, \
            base.battery
        self.fixed_cost, self.distance_cost, self.robots = base.fixed_cost, \
            base.distance_cost, base.robots


def search(base: mrta.Instance, rule: str, kind: str, steps: int,
           start: tuple[int, ...] | None = None) -> dict[str, Any]:
    """One targeted search (``kind`` "decoding" or "340"); returns its row, with the
    layout found (gray cells, 0-based) as ``_blocked``. A found layout is then thinned: gray
    cells it does not need are freed again, one at a time in a seeded order."""
    lay = Layouts(base, rule)

    def score(blocked: np.ndarray) -> float | None:
        d = lay.matrix(blocked)
        if d is None:
            return None
        return decoding_penalty(lay, d) if kind == "decoding" else routing_score(base, d)

    t0 = time.perf_counter()
    seed = 100 * ("decoding", "340").index(kind) + list(RULES).index(rule)
    blocked, best, used = anneal(lay, score, seed=seed, steps=steps, start_density=0.15,
                                 start=start)
    found = best == 0
    raw = tuple(sorted(int(c) for c in blocked))
    if found:
        blocked = thin(lay, blocked, lambda b: score(b) == 0, seed)
        if kind == "decoding":
            blocked = polish_r1(lay, blocked, seed)
    row: dict[str, Any] = {"search": kind, "rule": rule, "found": found, "score": best,
                           "steps": used, "search_s": round(time.perf_counter() - t0, 1),
                           "blocked": len(blocked),
                           "cells": " ".join(str(c + 1) for c in sorted(blocked))}
    row["_blocked"] = tuple(sorted(int(c) for c in blocked))
    row["_raw"] = raw  # before thinning: a start for the next search
    return row


def thin(lay: Layouts, blocked: np.ndarray, keeps: Any, seed: int) -> np.ndarray:
    """Free each gray cell whose removal keeps ``keeps(blocked)`` true (one seeded pass)."""
    rng = np.random.default_rng([SEED, seed, 1])
    cells = list(rng.permutation(np.sort(blocked)))
    for c in list(cells):
        trial = np.array([x for x in cells if x != c], dtype=np.int64)
        if keeps(trial):
            cells = list(trial)
    return np.array(sorted(cells), dtype=np.int64)


def polish_r1(lay: Layouts, blocked: np.ndarray, seed: int) -> np.ndarray:
    """Gray cells beside R1, added one at a time while the decoding still holds and mrta's
    Floyd R1 gets closer to the printed path (unique shortest legs leave Floyd no other
    choice); then thinned again without losing either."""
    inst = lay.instance(blocked, "polish")
    if inst is None:
        return blocked
    best = r1_mismatch(inst)
    near = sorted({c for r in R1 for c in neighbours(r - 1)} - lay.fixed)
    improved = True
    while best and improved:
        improved = False
        for c in near:
            if c in set(blocked.tolist()):
                continue
            trial = np.append(blocked, c)
            t_inst = lay.instance(trial, "polish")
            if t_inst is None or not decodes_as_paper(t_inst):
                continue
            m = r1_mismatch(t_inst)
            if m < best:
                blocked, best, improved = trial, m, True

    def keeps(b: np.ndarray) -> bool:
        i = lay.instance(b, "polish")
        return i is not None and decodes_as_paper(i) and r1_mismatch(i) <= best

    return thin(lay, blocked, keeps, seed + 7)


def neighbours(cell: int) -> list[int]:
    r, c = divmod(cell, W)
    return [(r + dr) * W + c + dc for dr, dc in itertools.product((-1, 0, 1), repeat=2)
            if (dr or dc) and 0 <= r + dr < W and 0 <= c + dc < W]


# -- writing -----------------------------------------------------------------------------


def write_csv(rows: list[dict[str, Any]], path: Path) -> None:
    import pandas as pd

    pd.DataFrame([{k: v for k, v in r.items() if not k.startswith("_")} for r in rows]
                 ).to_csv(path, index=False)


def figure(rows: list[dict[str, Any]], out: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    colours = {"spec": "#0072B2", "cutting": "#E69F00", "serve-only": "#009E73",
               "paper": "#D55E00"}
    offset = {"spec": -1.2, "cutting": -0.4, "serve-only": 0.4, "paper": 1.2}
    fig, ax = plt.subplots(figsize=(8.5, 5.0))
    rng = np.random.default_rng(SEED)
    for rule in RULES:
        mine = [r for r in rows if r["rule"] == rule and r.get("cost") is not None]
        for optimal, robots in itertools.product((True, False), (2, 3, 4)):
            pts = [r for r in mine if (r["status"] == "optimal") == optimal
                   and int(r["robots"]) == robots]
            if not pts:
                continue
            x = [100 * r["density"] + offset[rule] + rng.uniform(-0.3, 0.3) for r in pts]
            what = "exact optimum" if optimal else "exact, not proven"
            ax.scatter(x, [r["cost"] for r in pts], s=18, alpha=0.75,
                       marker={2: "o", 3: "^", 4: "s"}[robots],
                       facecolors=colours[rule] if optimal else "none",
                       edgecolors=colours[rule], label=f"{rule}: {what}, {robots} robots")
        ga = [r for r in mine if r.get("ga_mean") is not None and not pd_isna(r["ga_mean"])]
        if ga:
            ax.scatter([100 * r["density"] + offset[rule] for r in ga], [r["ga_mean"] for r in ga],
                       marker="_", s=120, color=colours[rule], lw=2,
                       label=f"{rule}: paper's GA, mean of 30 runs")
    ax.axhline(PAPER_BEST, color="black", ls="--", lw=1.2, label="paper: best cost 340")
    ax.axhline(PAPER_MEAN, color="black", ls=":", lw=1.2, label="paper: mean cost 357.62")
    ax.set_xticks([100 * d for d in DENSITIES])
    ax.set_xlabel("gray (blocked) cells, % of the 289 (R1 and the ten points kept free)")
    ax.set_ylabel("cost (fixed + distance + collision penalty)")
    ax.set_title("li2017 layouts: exact's optimum against gray density, four rule pairs")
    ax.legend(fontsize=7, loc="upper left", bbox_to_anchor=(1.01, 1.0))
    fig.savefig(out, dpi=150, bbox_inches="tight")
    plt.close(fig)


def pd_isna(x: Any) -> bool:
    return x is None or (isinstance(x, float) and math.isnan(x))


def summary(rows: list[dict[str, Any]], searches: list[dict[str, Any]], args: Any,
            seconds: float) -> str:
    lines = ["# Sensitivity of the paper's case to its lost gray cells", "",
             "Made by `python reports/sensitivity.py reports/paper "
             f"--layouts {args.layouts} --ga-layouts {args.ga_layouts} --runs {args.runs} "
             f"--exact-limit {args.exact_limit:g}` ({seconds:.0f} s with {args.jobs} "
             "processes); the family, the rules and the searches are described in the "
             "script's docstring and in docs/paper.md.", ""]
    solved = [r for r in rows if r["status"] in ("optimal", "feasible")]
    optimal = [r for r in solved if r["status"] == "optimal"]
    invalid = [r for r in rows if r["status"] == "invalid layout"]
    three = [r for r in solved if r["robots"] == 3]
    at_340 = [r for r in optimal if abs(r["cost"] - PAPER_BEST) < 1e-6]
    lines += [f"{len(rows)} (layout, rule) pairs: {len(optimal)} proven optimal, "
              f"{len(solved) - len(optimal)} not proven within {args.exact_limit:g} s, "
              f"{len(invalid)} invalid (a task cut off or out of the battery's reach).", ""]
    lines += ["## Exact's optimum per density and rule", "",
              "| density | rule | layouts solved | optimum min / median / max | robots | "
              "decodes as the paper | Floyd R1 = printed |",
              "| --- | --- | --- | --- | --- | --- | --- |"]
    for density, rule in itertools.product(DENSITIES, RULES):
        cell = [r for r in solved if r["density"] == density and r["rule"] == rule]
        bad = sum(1 for r in invalid if r["density"] == density and r["rule"] == rule)
        if not cell:
            lines.append(f"| {100 * density:.0f} % | {rule} | 0 ({bad} invalid) | - | - | - | - |")
            continue
        costs = sorted(float(r["cost"]) for r in cell)
        robots = sorted({int(r["robots"]) for r in cell})
        lines.append(
            f"| {100 * density:.0f} % | {rule} | {len(cell)}"
            + (f" ({bad} invalid)" if bad else "")
            + f" | {costs[0]:g} / {statistics.median(costs):g} / {costs[-1]:g} | "
            + ", ".join(map(str, robots))
            + f" | {sum(bool(r['decodes_as_paper']) for r in cell)} | "
            f"{sum(r['r1_mismatch'] == 0 for r in cell)} |")
    lines += ["", "## The paper's GA, 30 runs (seeds 1-30) per layout", "",
              "| density | rule | layout | optimum | GA mean | GA min | GA max | GA std | "
              "robots (runs) | runs at the optimum |",
              "| --- | --- | --- | --- | --- | --- | --- | --- | --- | --- |"]
    for r in solved:
        if r.get("ga_runs"):
            lines.append(f"| {100 * r['density']:.0f} % | {r['rule']} | {r['layout']} | "
                         f"{r['cost']:g} | {r['ga_mean']:.2f} | {r['ga_min']:g} | "
                         f"{r['ga_max']:g} | {r['ga_std']:.2f} | {r['ga_robots']} | "
                         f"{r['ga_at_optimum']} |")
    lines += ["", "Paper: 3 robots, mean 357.62, min 340, max 364, std 5.51.", ""]
    closest = sorted(solved, key=lambda r: (abs(float(r["cost"]) - PAPER_BEST),
                                            -int(r["robots"] == 3)))[:5]
    lines += ["## Is 3 robots / 340 reachable?", "",
              f"In the random family: {len(three)} of {len(solved)} solved pairs need 3 robots; "
              f"{len(at_340)} have the optimum 340. The closest to 340:", ""]
    def item(r: dict[str, Any]) -> str:
        return (f"- {100 * r['density']:.0f} %, layout {r['layout']}, rule {r['rule']}: "
                f"{r['status']} {r['cost']:g} ({r['robots']} robots, {r['moves']} moves, "
                f"{r['collisions']} collisions)")

    lines += [item(r) for r in closest]
    if three:
        lines += ["", "The layouts that need 3 robots, cheapest first:", ""]
        lines += [item(r) for r in sorted(three, key=lambda r: float(r["cost"]))[:6]]
    lines += ["", "## Targeted searches", "",
              "Each row's layout is `sensitivity-<search>-<rule>.toml` beside this file.", "",
              "| search | rule | found | steps | gray cells | exact | robots, moves, collisions | "
              "decodes as the paper | Floyd R1 = printed | GA mean / min / max |",
              "| --- | --- | --- | --- | --- | --- | --- | --- | --- | --- |"]
    for s in searches:
        found = "yes" if s["found"] else f"no (best score {s['score']:g})"
        r1 = "yes" if s["r1_mismatch"] == 0 else f"{s['r1_mismatch']} cells differ"
        lines.append(
            f"| {s['search']} | {s['rule']} | {found} | {s['steps']} | {s['blocked']} | "
            f"{s['status']} {s['cost']:g} | {s['robots']}, {s['moves']}, {s['collisions']} | "
            f"{'yes' if s['decodes_as_paper'] else 'no'} | {r1} | "
            f"{s['ga_mean']:.2f} / {s['ga_min']:g} / {s['ga_max']:g} |")
    return "\n".join(lines) + "\n"


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("out", type=Path, help="folder for the results (e.g. reports/paper)")
    ap.add_argument("--layouts", type=int, default=24, help="layouts per density (default 24)")
    ap.add_argument("--ga-layouts", type=int, default=2,
                    help="of them, how many get the GA's runs, per density and rule (default 2)")
    ap.add_argument("--runs", type=int, default=30, help="GA runs per layout (default 30)")
    ap.add_argument("--jobs", type=int, default=2, help="processes (default 2)")
    ap.add_argument("--exact-limit", type=float, default=10.0,
                    help="exact's time limit per layout, seconds (default 10)")
    ap.add_argument("--search-steps", type=int, default=3000,
                    help="annealing steps per targeted search (default 3000)")
    args = ap.parse_args()
    t0 = time.perf_counter()
    base = mrta.read_instance(PAPER)
    tasks = []
    for density, layout, rule in itertools.product(DENSITIES, range(1, args.layouts + 1), RULES):
        runs = args.runs if layout <= args.ga_layouts else 0
        tasks.append((density, layout, rule, family_layout(base, layout, density), runs,
                      args.exact_limit))
    tasks.sort(key=lambda t: -t[4])  # the long (GA) ones first, for an even spread
    with concurrent.futures.ProcessPoolExecutor(args.jobs) as pool:
        # the searches first (the longest), the family behind them in the same queue
        chains = [pool.submit(search_and_solve, (rule, args.search_steps, args.runs,
                                                 args.exact_limit)) for rule in RULES]
        family = [pool.submit(solve_one, t) for t in tasks]
        searches = [row for chain in chains for row in chain.result()]
        rows = [f.result() for f in family]
    rows.sort(key=lambda r: (r["density"], r["layout"], list(RULES).index(r["rule"])))
    print(f"family: {time.perf_counter() - t0:.0f} s", file=sys.stderr)
    out = args.out
    out.mkdir(parents=True, exist_ok=True)
    write_csv(rows, out / "sensitivity.csv")
    write_csv(searches, out / "sensitivity-searches.csv")
    for s in searches:
        cc, pt = RULES[s["rule"]]
        what = "found for it" if s["found"] else "the closest the search found"
        inst = dataclasses.replace(
            base, name=f"li2017-{s['search']}-{s['rule']}", blocked=s["_blocked"],
            corner_cutting=cc, pass_through=pt,
            description=f"reports/sensitivity.py, targeted search '{s['search']}' under rule "
                        f"'{s['rule']}': the paper's case on a layout {what}")
        inst.write(out / f"sensitivity-{s['search']}-{s['rule']}.toml")
    figure(rows, out / "sensitivity.png")
    seconds = time.perf_counter() - t0
    (out / "sensitivity.md").write_text(summary(rows, searches, args, seconds))
    print(f"wrote {out}/sensitivity.* in {seconds:.0f} s", file=sys.stderr)


def search_and_solve(task: tuple[Any, ...]) -> list[dict[str, Any]]:
    """Under one rule: the decoding search, then the 340 search from the layout it found
    (before thinning: it needs 3 robots there); the best layout of each, found or not, solved
    by exact and the GA."""
    rule, steps, runs, exact_limit = task
    base = mrta.read_instance(PAPER)
    cc, pt = RULES[rule]
    rows = []
    decoding = search(base, rule, "decoding", steps)
    start = decoding["_raw"] if decoding["found"] else None
    for row in (decoding, search(base, rule, "340", steps, start)):
        inst = dataclasses.replace(base, name=f"li2017-{row['search']}-{rule}",
                                   blocked=row["_blocked"], corner_cutting=cc, pass_through=pt)
        row.update(evaluate(inst, runs, exact_limit))
        rows.append(row)
    return rows


if __name__ == "__main__":
    main()
