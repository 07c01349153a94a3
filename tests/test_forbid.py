"""SPEC §2's ``collisions.mode = "forbid"``: read, checked and written with the instance; a plan
with a collision of a listed rule is infeasible, one ``collision`` violation per collision;
the penalty is not used; a method that does not plan collision-free refuses such an instance
with one line instead of returning a plan that breaks the rule."""

from __future__ import annotations

import copy
import dataclasses

import pytest
from conftest import ROOT
from test_cli import mrta as run_cli

import mrta
from mrta import departures, methods
from mrta.errors import MrtaError

CORRIDOR = ROOT / "instances" / "small" / "corridor-3x3.toml"
# exact's optimum of the corridor: two robots, four vertex collisions paid for
PAID = ROOT / "reports" / "small" / "results.solutions" / "corridor-3x3.exact.99fb229e.json"


@pytest.fixture
def corridor() -> mrta.Instance:
    return mrta.read_instance(CORRIDOR)


def forbidding(inst: mrta.Instance) -> mrta.Instance:
    return dataclasses.replace(inst, collision_mode="forbid")


def test_the_mode_is_read_written_and_left_out_of_files_that_keep_the_default(corridor,
                                                                              tmp_path):
    assert corridor.collision_mode == "penalty" and not corridor.forbid
    assert "mode" not in corridor.to_toml()  # existing files and content hashes stay the same
    strict = forbidding(corridor)
    assert 'mode = "forbid"' in strict.to_toml()
    strict.write(tmp_path / "f.toml")
    back = mrta.read_instance(tmp_path / "f.toml")
    assert back.forbid and back.to_toml() == strict.to_toml()
    assert back.content_hash() != corridor.content_hash()


def test_an_unknown_mode_is_one_error_naming_the_field(corridor):
    with pytest.raises(mrta.InstanceError, match=r"collisions\.mode.*'penalty', 'forbid'"):
        dataclasses.replace(corridor, collision_mode="sometimes")


def test_a_plan_with_collisions_is_infeasible_under_forbid_one_violation_each(corridor):
    plan = mrta.read_solution(PAID)
    paid = mrta.validate(corridor, plan)
    assert paid.feasible and paid.collisions == 4
    strict = forbidding(corridor)
    report = mrta.validate(strict, dataclasses.replace(plan, objective=None))
    assert not report.feasible
    found = [v for v in report.violations if v.kind == "collision"]
    assert len(found) == paid.collisions == report.collisions
    assert report.kinds() == {"collision"}
    first = found[0]
    assert first.route == 0 and first.t is not None
    assert "routes 0 and 1 both in cell" in first.message and f"t={first.t}" in first.message
    # the penalty is not used: the cost is the fixed and distance cost alone
    assert report.cost == pytest.approx(paid.cost - corridor.penalty * paid.collisions)


def test_a_swap_under_forbid_names_both_cells_and_both_steps():
    """A 5 x 1 corridor out of the depot (cell 0): A serves cell 4 and comes back, B waits at
    the depot and serves cell 3; between t=6 and t=7 A moves 3 -> 2 while B moves 2 -> 3."""
    inst = mrta.Instance(name="crossing", width=5, height=1, blocked=(), depot=0, tasks=(4, 3),
                         robots=2, battery=20, connectivity=4, service_time=1, allow_wait=True,
                         conflicts=("vertex", "swap"), collision_mode="forbid")
    a = (0, 1, 2, 3, 4, 4, 3, 2, 1, 0)
    b = (0, 0, 0, 0, 0, 1, 2, 3, 3, 2, 1, 0)
    report = mrta.validate(inst, mrta.Solution("crossing", "hand", mrta.Status.FEASIBLE,
                                               [mrta.Route((4,), a), mrta.Route((3,), b)]))
    assert report.by_rule == {"vertex": 0, "swap": 1}
    assert [str(v) for v in report.violations] == [
        "[collision] route 0, t=6: routes 0 and 1 swap cells 4 and 3 between t=6 and t=7 "
        "(swap collision; collisions.mode = 'forbid')"]


def test_a_collision_free_plan_stays_feasible_under_forbid(paper):
    sol = mrta.solve(paper, "hga", seed=1, generations=5)
    assert sol.collisions == 0
    report = mrta.validate(forbidding(paper), sol)
    assert report.feasible and report.cost == sol.objective


def test_a_method_that_does_not_plan_collision_free_refuses_forbid_with_one_line(corridor):
    """Every registered method plans under forbid; one that did not (a method added later)
    would be refused by the registry before it ran."""
    assert all(m.forbid for m in methods.METHODS.values())
    naive = copy.copy(methods.get("hga"))
    object.__setattr__(naive, "forbid", False)
    with pytest.raises(MrtaError, match=r"method hga does not plan under collisions\.mode"):
        naive.run(forbidding(corridor), seed=1, time_limit=1)


def test_the_command_line_shows_the_mode_and_check_lists_each_collision(corridor, tmp_path):
    forbidding(corridor).write(tmp_path / "f.toml")
    info = run_cli("info", tmp_path / "f.toml")
    assert info.returncode == 0 and "forbidden (collisions.mode = 'forbid'" in info.stdout
    check = run_cli("check", tmp_path / "f.toml", PAID)
    assert check.returncode == 1
    assert check.stdout.count("[collision]") == 4
    solve = run_cli("solve", tmp_path / "f.toml", "--method", "exact", "--out",
                    tmp_path / "s.json")
    assert solve.returncode == 0, solve.stderr
    plan = mrta.read_solution(tmp_path / "s.json")
    assert plan.status == mrta.Status.INFEASIBLE and not plan.routes  # every plan collides


def test_generate_writes_the_mode_and_the_rule_variants(tmp_path):
    out = tmp_path / "g.toml"
    ran = run_cli("generate", "--size", "6x6", "--tasks", "3", "--robots", "2", "--battery",
                  "30", "--seed", "1", "--collisions", "forbid", "--corner-cutting",
                  "--no-pass-through", "--out", out)
    assert ran.returncode == 0, ran.stderr
    inst = mrta.read_instance(out)
    assert inst.forbid and inst.corner_cutting and not inst.pass_through
    plain = run_cli("generate", "--size", "6x6", "--tasks", "3", "--robots", "2", "--battery",
                    "30", "--seed", "1")
    assert "mode" not in plain.stdout and "corner_cutting" not in plain.stdout


SMALL_NAMES = sorted(p.stem for p in (ROOT / "instances" / "small").glob("*.toml"))


@pytest.fixture(scope="module")
def exhaustive() -> dict[str, tuple[mrta.Instance, float]]:
    """Each small instance under forbid with its exhaustive collision-free optimum (inf: no
    collision-free plan exists), by tests/brute.py."""
    from brute import brute_force

    out = {}
    for name in SMALL_NAMES:
        inst = forbidding(mrta.read_instance(ROOT / "instances" / "small" / f"{name}.toml"))
        if inst.n_tasks <= 4 and inst.robots <= 3:
            best, _, hits = brute_force(inst)
            assert hits == 0 or best == float("inf")
            out[name] = (inst, best)
    return out


@pytest.mark.parametrize("method", ["milp", "exact"])
@pytest.mark.parametrize("name", SMALL_NAMES)
def test_the_exact_methods_under_forbid_agree_with_the_exhaustive_search(name, method,
                                                                        exhaustive):
    """milp (every collision indicator fixed at 0) and exact (conflict-based search that
    branches on every collision, never pays for one) prove the exhaustive search's
    collision-free optimum, or prove there is none (infeasible) where every plan collides."""
    if name not in exhaustive:
        pytest.skip("too large for the exhaustive search")
    inst, best = exhaustive[name]
    sol = mrta.solve(inst, method)
    if best == float("inf"):
        assert sol.status == mrta.Status.INFEASIBLE
    else:
        assert sol.status == mrta.Status.OPTIMAL
        assert sol.objective == pytest.approx(best) and sol.collisions == 0
        assert mrta.validate(inst, sol).feasible


def test_milp_under_forbid_refuses_a_warm_start_that_collides(corridor, tmp_path):
    # with waits: without them the depot's one exit proves at once that no plan exists
    # (mrta.departures), before any method looks at its options
    waiting = dataclasses.replace(forbidding(corridor), allow_wait=True)
    with pytest.raises(MrtaError, match="the warm start is not a feasible solution"):
        mrta.solve(waiting, "milp", warm_start=str(PAID))


@pytest.mark.parametrize("method", ["hga", "ga", "pyvrp", "ortools"])
@pytest.mark.parametrize("name", SMALL_NAMES)
def test_the_heuristics_under_forbid_return_a_collision_free_plan_or_none(name, method,
                                                                         exhaustive):
    """Never a plan with a collision: a validated collision-free plan, no cheaper than the
    exhaustive optimum (hga finds it), ``infeasible`` where the depot's exits prove there is
    none, or ``no_solution`` with its reason."""
    if name not in exhaustive:
        pytest.skip("too large for the exhaustive search")
    if method in ("pyvrp", "ortools"):
        pytest.importorskip(method)
    inst, best = exhaustive[name]
    sol = mrta.solve(inst, method, seed=1, time_limit=1 if method != "ga" else None)
    if sol.status.has_solution:
        assert sol.collisions == 0 and mrta.validate(inst, sol).feasible
        assert sol.objective >= best - 1e-6
        if method == "hga":
            assert sol.objective == pytest.approx(best)
    elif sol.status == mrta.Status.INFEASIBLE:  # proven, by the depot's exits alone
        assert best == float("inf") and not sol.routes
        assert departures.no_plan(inst) is not None
        assert "no collision-free plan exists" in sol.stats["message"]
    else:
        assert sol.status == mrta.Status.NO_SOLUTION and not sol.routes
        assert "collision" in sol.stats.get("message", "")
        if method == "hga":
            assert best == float("inf")


def more_slack_calls(hga, monkeypatch) -> list[list[list[int]]]:
    """The routings hga's _with_more_slack is called with, recorded as it runs."""
    real_more = hga._with_more_slack
    calls: list[list[list[int]]] = []

    def more_slack(inst_, routes, *args):
        calls.append([list(r) for r in routes])
        return real_more(inst_, routes, *args)

    monkeypatch.setattr(hga, "_with_more_slack", more_slack)
    return calls


def test_hga_gives_its_local_search_routing_more_slack_when_it_cannot_be_loosened(
        paper, monkeypatch):
    """Under forbid, hga's early plan (the GA's best made collision-free at once) is not the
    end when the local search's routing cannot be loosened into a plan: that routing is
    searched again with more departure slack, and the cheaper plan is kept (a full run at 200
    and 1000 tasks once ended on the early plan, reports/forbid/README.md)."""
    from mrta.heuristics import hga

    inst = forbidding(paper)
    real_loosen = hga.loosened_solution
    loosened: list[list[list[int]]] = []
    slack = more_slack_calls(hga, monkeypatch)

    def loosen_once(inst_, routes, *args, **kwargs):  # the early plan only; then no plan
        loosened.append([list(r) for r in routes])
        return real_loosen(inst_, routes, *args, **kwargs) if len(loosened) == 1 else None

    monkeypatch.setattr(hga, "loosened_solution", loosen_once)
    sol = hga.solve(inst, seed=1, generations=5)
    assert len(loosened) >= 2  # the early plan, then the local search's routing
    assert slack == [loosened[1]]  # that routing, given more slack
    report = mrta.validate(inst, sol)
    assert sol.status == mrta.Status.FEASIBLE and report.feasible and report.collisions == 0
    assert sol.objective == pytest.approx(report.cost)
    # never dearer than the early plan it started from
    early = real_loosen(inst, loosened[0], "hga")
    assert early is not None and sol.objective <= early[0].objective + 1e-9


def test_hga_gives_its_local_search_routing_more_slack_when_it_was_loosened(paper, monkeypatch):
    """Under forbid, where the loosening made the local search's routing dearer (tasks moved,
    most often to a robot more), that routing is also searched again with more departure
    slack, and the cheapest plan of the three (early, loosened, more slack) is kept. The
    loosening is stood in for by the real plan, whose routes are priced as if loosened; the
    early plan is made to look dearer, so that only the loosening can send the routing back."""
    from mrta.heuristics import hga

    inst = forbidding(paper)
    real_loosen, real_cost = hga.loosened_solution, hga.routing_cost
    loosened: list[list[list[int]]] = []
    slack = more_slack_calls(hga, monkeypatch)
    plans: list[float] = []
    dearer: list[object] = []  # the stand-in's routes, priced 1000 more

    def stand_in(inst_, routes, *args, **kwargs):
        loosened.append([list(r) for r in routes])
        got = real_loosen(inst_, routes, *args, **kwargs)
        if got is not None and len(loosened) == 1:
            got[0].objective = float(got[0].objective) + 1000.0  # the early plan: dearer
        if got is not None and len(loosened) == 2:
            plans.append(float(got[0].objective))
            dearer.append(got[1])
        return got

    def priced(inst_, routes):
        return real_cost(inst_, routes) + (1000.0 if any(routes is x for x in dearer) else 0.0)

    monkeypatch.setattr(hga, "loosened_solution", stand_in)
    monkeypatch.setattr(hga, "routing_cost", priced)
    sol = hga.solve(inst, seed=1, generations=5)
    assert len(loosened) >= 2 and plans  # the early plan, then the local search's, "loosened"
    assert slack == [loosened[1]]
    report = mrta.validate(inst, sol)
    assert sol.status == mrta.Status.FEASIBLE and report.feasible and report.collisions == 0
    assert sol.objective == pytest.approx(report.cost) and sol.objective <= plans[0] + 1e-9
