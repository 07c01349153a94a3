"""The exact MILP: proven optima equal the exhaustive search's; switches never change an optimum;
statuses mean what they say; both HiGHS back ends agree."""

from __future__ import annotations

import csv
import dataclasses
import tomllib

import numpy as np
import pytest
from conftest import DATA, INSTANCES

import mrta
from mrta import milp
from mrta.instance import instance_from_dict
from mrta.milp import Options, build
from mrta.solution import Status
from mrta.study.generate import generate_instance


def optima() -> dict[str, float]:
    with open(INSTANCES / "optima.csv") as f:
        return {row["instance"]: float(row["optimum"]) for row in csv.DictReader(f)}


def small_names() -> list[str]:
    return sorted(p.stem for p in (INSTANCES / "small").glob("*.toml"))


@pytest.mark.parametrize("name", small_names())
def test_milp_proves_the_exhaustive_optimum(small, name):
    sol = milp.solve(small[name], time_limit=120)
    assert sol.status == Status.OPTIMAL
    assert sol.objective == pytest.approx(optima()[name])
    assert sol.objective * (1 - 1e-6) - 1e-9 <= sol.bound <= sol.objective  # within the gap
    report = mrta.validate(small[name], sol)
    assert report.feasible and report.cost == pytest.approx(sol.objective)


BARE = Options(prune=False, symmetry=False, robot_lower_bound=False, robot_upper_bound=False,
               cutoff=False, routing_bound=False)
SWITCHES = ["prune", "symmetry", "robot_lower_bound", "robot_upper_bound", "cutoff",
            "routing_bound"]


@pytest.mark.parametrize("name", ["corridor-3x3", "corridor-3x3-wait", "detour-4x4",
                                  "detour-4x4-wait", "swap-4x3", "open-3x3"])
@pytest.mark.parametrize("switch", ["all off", *SWITCHES])
def test_every_switch_leaves_the_optimum_unchanged(small, name, switch):
    """Each strengthening alone on the bare model, and the bare model itself (every switch a
    keyword of milp.solve, as the method's options are), prove the exhaustive optimum."""
    switches = {s: s == switch for s in SWITCHES}
    sol = milp.solve(small[name], time_limit=120, **switches)
    assert sol.status == Status.OPTIMAL and sol.proof in ("solver", "routing bound")
    assert sol.objective == pytest.approx(optima()[name])


# (equality rows, inequality rows, columns, nonzeros) and optimum of the built model, measured
# before the collision rows moved into the rule module (mrta.collisions, issue "One house" 5):
# the rules' rows must leave every one of them as it was.
COLLISION_ROWS = [
    ("corridor-3x3", None, "default", (66, 31, 150, 402), 146.4),
    ("corridor-3x3", ("swap",), "default", (66, 35, 137, 360), 144.0),
    ("corridor-3x3-swap", None, "default", (66, 65, 167, 504), 146.4),
    ("corridor-3x3-swap", None, "bare", (86, 94, 231, 736), 146.4),
    ("swap-4x3", None, "default", (87, 77, 210, 590), 148.0),
    ("swap-4x3", ("swap",), "bare", (151, 112, 360, 986), 148.0),
]


@pytest.mark.parametrize("name,conflicts,options,size,optimum", COLLISION_ROWS)
def test_the_rules_collision_rows_leave_the_model_and_its_optimum_unchanged(
        small, name, conflicts, options, size, optimum):
    """Rows, columns and nonzeros as before, the estimate equal to the build, each counted
    rule's indicators in one block per robot pair after the binaries (registry order), and the
    same proven optimum."""
    from mrta.collisions import RULES

    inst = small[name] if conflicts is None else dataclasses.replace(small[name],
                                                                      conflicts=conflicts)
    opts = BARE if options == "bare" else Options()
    model = build(inst, options=opts)
    assert (model.a_eq.shape[0], model.a_ub.shape[0], model.n_columns, model.nonzeros) == size
    est = milp.estimate(inst, options=opts)
    assert (est.rows, est.columns, est.nonzeros) == (sum(size[:2]), size[2], size[3])
    col, pairs = model.n_binary, model.robots * (model.robots - 1) // 2
    for rule in (r for r in RULES.values() if r.name in model.collision_columns):
        assert model.collision_columns[rule.name] == (col, len(model.collision_variables[
            rule.name]))
        col += pairs * model.collision_columns[rule.name][1]
    assert col == model.n_columns
    assert list(model.collision_columns) == [r.name for r in inst.collision_rules]
    sol = milp.solve(inst, time_limit=120, **{s: options != "bare" for s in SWITCHES})
    assert sol.status == Status.OPTIMAL and sol.objective == pytest.approx(optimum)


def test_switch_keywords_override_options_and_gap_is_the_keyword(small, monkeypatch):
    seen = []
    real = milp.solver.build

    def spy(*args, **kwargs):
        seen.append(kwargs["options"])
        return real(*args, **kwargs)

    monkeypatch.setattr(milp.solver, "build", spy)
    inst = small["corridor-3x3"]
    milp.solve(inst, options=BARE, prune=True, gap=1e-4)
    assert seen[-1] == dataclasses.replace(BARE, prune=True)
    milp.solve(inst, symmetry=False, routing_bound=False)
    assert seen[-1] == dataclasses.replace(Options(), symmetry=False, routing_bound=False)
    with pytest.raises(TypeError):
        milp.solve(inst, mip_rel_gap=1e-4)  # renamed: gap


@pytest.mark.parametrize("name", ["detour-4x4", "mixed-5x5"])
def test_pruning_and_symmetry_shrink_the_model(small, name):
    inst = small[name]
    bare, pruned = build(inst, options=BARE), build(inst, options=Options())
    assert pruned.stats["variables"] < bare.stats["variables"]
    sym = build(inst, options=dataclasses.replace(BARE, symmetry=True))
    fixed = int((sym.upper == 0).sum() + (sym.lower == 1).sum())
    assert fixed > 0  # symmetry fixes some service variables and robots


def test_fewer_robot_copies_from_an_incumbent(paper):
    """244 (two robots) leaves room for at most 2 robots in any better solution."""
    assert milp.robots_upper_bound(paper, 244.0) == 2
    assert milp.robots_upper_bound(paper, 1e9) == paper.robots


def test_both_backends_and_a_warm_start_give_the_same_optimum(small):
    for name in ("corridor-3x3", "detour-4x4", "swap-4x3"):
        inst = small[name]
        a = milp.solve(inst, backend="cvxpy")
        b = milp.solve(inst, backend="highspy")
        c = milp.solve(inst, warm_start=a)
        assert a.status == b.status == c.status == Status.OPTIMAL
        assert a.objective == pytest.approx(b.objective) == pytest.approx(c.objective)
        assert c.stats["backend"] == "highspy"


def test_a_warm_start_that_breaks_a_rule_is_refused(small):
    inst = small["corridor-3x3"]
    bad = milp.solve(inst)
    bad.routes = bad.routes[:1]
    with pytest.raises(mrta.MrtaError, match="warm start is not a feasible solution"):
        milp.solve(inst, warm_start=bad)


def test_time_limit_without_an_incumbent_is_no_solution_not_a_zero_plan(small):
    sol = milp.solve(small["mixed-5x5"], time_limit=0.01, options=BARE)
    assert sol.status == Status.NO_SOLUTION
    assert sol.routes == [] and sol.objective is None


def test_time_limit_with_an_incumbent_is_feasible_with_a_bound(paper):
    """The paper's instance has far too many binaries for a proof in a second."""
    sol = milp.solve(dataclasses.replace(paper, robots=3), time_limit=1.0,
                     options=dataclasses.replace(Options(), routing_bound=False))
    assert sol.status == Status.FEASIBLE
    assert mrta.validate(paper, sol).feasible
    assert sol.bound is None or sol.bound <= sol.objective


def test_proven_infeasible():
    """Three corners fit the battery two at a time but not together, and there is one robot."""
    inst = instance_from_dict(tomllib.loads(
        'name = "tri"\n[grid]\nwidth = 3\nheight = 3\nblocked = []\n[depot]\ncell = 5\n'
        '[tasks]\ncells = [1, 3, 9]\n[robots]\ncount = 1\nbattery = 11\n'))
    assert inst.robots_lower_bound() == 1  # the simple bound cannot see it
    sol = milp.solve(inst, time_limit=60)
    assert sol.status == Status.INFEASIBLE and sol.routes == []


def test_model_objective_matches_the_validator_on_every_column_kind(small):
    """Waits, services, departures and returns all priced as the validator prices them."""
    inst = small["corridor-3x3-wait"]
    sol = milp.solve(inst, options=dataclasses.replace(Options(), cutoff=False,
                                                       routing_bound=False))
    report = mrta.validate(inst, sol)
    assert report.waits >= 1 and report.cost == pytest.approx(sol.objective)


def test_build_is_vectorised_sparse(paper):
    m = build(paper, robots=2)
    assert m.a_eq.format == "csr" and m.a_ub.format == "csr"
    assert m.a_eq.shape[1] == m.a_ub.shape[1] == len(m.c)
    assert np.all(m.integer[: m.n_binary]) and not np.any(m.integer[m.n_binary :])


def test_a_warm_start_with_a_swap_collision_is_accepted(small):
    """The start vector sets the swap variable of the two robots crossing edge 10-11."""
    inst = dataclasses.replace(small["swap-4x3"], battery=20)

    def s(*c: int) -> tuple[int, ...]:
        return tuple(x - 1 for x in c)

    start = mrta.Solution(inst.name, "hand", Status.FEASIBLE, [
        mrta.Route(s(5, 12), s(2, 1, 5, 5, 9, 10, 11, 12, 12, 8, 4, 3, 2)),
        mrta.Route(s(9), s(2, 3, 4, 8, 12, 11, 10, 9, 9, 5, 1, 2))])
    assert mrta.validate(inst, start).swap_collisions == 1
    plain = dataclasses.replace(Options(), routing_bound=False, cutoff=False)
    sol = milp.solve(inst, warm_start=start, options=plain)
    assert sol.status == Status.OPTIMAL
    assert sol.objective == pytest.approx(milp.solve(inst, options=plain).objective)


GATE = (DATA / "depot-gate.toml").read_text()  # the depot is the only way between halves


@pytest.mark.parametrize("switches", ["all on", "all off"])
def test_a_task_reached_only_through_the_depot_gets_a_route_of_its_own(switches):
    """The right-hand task's legs to the left-hand ones do not exist (the depot is not
    passable mid-route): 2 robots, 6 + 4 moves, 140 (tests/test_routes.py has the hand count)."""
    inst = instance_from_dict(tomllib.loads(GATE))
    kwargs = {} if switches == "all on" else {s: False for s in SWITCHES}
    sol = milp.solve(inst, **kwargs)
    assert sol.status == Status.OPTIMAL and sol.objective == pytest.approx(140)
    assert mrta.validate(inst, sol).feasible


def assert_in_model(model: milp.TimeExpandedModel, x: np.ndarray, cost: float) -> None:
    assert np.allclose(model.a_eq @ x, model.b_eq)
    assert np.all(model.a_ub @ x <= model.b_ub + 1e-9)
    assert np.all((model.lower <= x) & (x <= model.upper))
    assert float(model.c @ x) == pytest.approx(cost)


def test_a_plan_that_waits_on_the_depot_before_leaving_is_a_warm_start(small):
    """detour-4x4-wait's optimum waits a step on the depot; a plan that waits two and lists an
    unused robot ([depot]) passes the validator, so the model holds it too."""
    inst = small["detour-4x4-wait"]
    best = milp.solve(inst)
    assert any(r.path[1] == inst.depot for r in best.routes)
    sol = milp.solve(inst, warm_start=best, routing_bound=False)
    assert sol.status == Status.OPTIMAL and sol.objective == pytest.approx(optima()[inst.name])
    d = inst.depot
    routes = [mrta.Route(r.tasks, (d, *r.path) if r.path[1] == d else r.path)
              for r in best.routes]
    waits_two = mrta.Solution(inst.name, "hand", Status.FEASIBLE,
                              [*routes, mrta.Route((), (d,))])
    report = mrta.validate(inst, waits_two)
    assert report.feasible, [str(v) for v in report.violations]
    model = build(inst, options=BARE)
    assert_in_model(model, milp.start_vector(model, waits_two), report.cost)
    assert milp.solve(inst, warm_start=waits_two).status == Status.OPTIMAL


def with_waits(inst: mrta.Instance, plan: mrta.Solution) -> mrta.Solution:
    """The plan with robot k waiting k + 1 steps on the depot first and one step mid-route."""
    routes = []
    for k, r in enumerate(plan.routes):
        path = [inst.depot] * (k + 1) + list(r.path)
        mid = len(path) // 2
        if path[mid] not in (inst.depot, *r.tasks):
            path.insert(mid, path[mid])
        routes.append(mrta.Route(r.tasks, tuple(path)))
    return mrta.Solution(inst.name, "hand", Status.FEASIBLE, routes)


@pytest.mark.parametrize("seed", [1, 2, 3])
def test_every_plan_the_validator_accepts_is_a_vector_of_the_model(seed):
    """Plans of the hybrid GA, then the same with waits on the depot and mid-route (and so
    other collisions), on generated instances with waits and swaps: each is a feasible point
    of the model (bare and strengthened) that costs what the validator says."""
    from mrta.heuristics import hga

    inst = generate_instance(size=(5, 5), blocked_ratio=0.2, tasks=4, robots=3, battery=22,
                             seed=seed, allow_wait=True, conflicts=("vertex", "swap"))
    inst = dataclasses.replace(inst, penalty=1.5)
    plan = hga.solve(inst, seed=seed)
    for candidate in (plan, with_waits(inst, plan)):
        report = mrta.validate(inst, candidate)
        assert report.feasible, [str(v) for v in report.violations]
        for opts in (BARE, Options()):
            model = build(inst, options=opts)
            assert_in_model(model, milp.start_vector(model, candidate), report.cost)
    waited = with_waits(inst, plan)
    assert any(r.path[1] == inst.depot for r in waited.routes)
    assert mrta.validate(inst, waited).waits > mrta.validate(inst, plan).waits
