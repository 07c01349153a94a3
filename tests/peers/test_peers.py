"""The peers (PyVRP, OR-Tools on the routing relaxation): validated plans, PyVRP's own cost,
exact integer costs, the battery counted as mrta counts it, absent legs, the missing extra."""

from __future__ import annotations

import sys
import time

import pytest
from conftest import shared_map

import mrta
from mrta.errors import MrtaError
from mrta.formats.vrplib import write_vrplib
from mrta.instance import Instance, replace
from mrta.paths.costs import ABSENT_ARC, ScalingError, integer_costs
from mrta.paths.routes import routing_cost
from mrta.solution import Status

pytest.importorskip("pyvrp", reason="the peers need the optional extra 'peers' (pyvrp)")
pytest.importorskip("ortools", reason="the peers need the optional extra 'peers' (ortools)")

from mrta.peers import ortools_peer, pyvrp_peer
from mrta.peers.relaxation import Relaxation

PEERS = {"pyvrp": pyvrp_peer.solve, "ortools": ortools_peer.solve}


def line(battery: int, **changes: object) -> Instance:
    """A 1 x 5 corridor: depot at the left end, tasks at cells 2 and 4 (no obstacles)."""
    values: dict[str, object] = dict(name="line", width=5, height=1, blocked=(), depot=0,
                                     tasks=(2, 4), robots=2, battery=battery)
    values.update(changes)
    return Instance(**values)  # type: ignore[arg-type]


def split_by_depot() -> Instance:
    """A 5 x 1 corridor with the depot in the middle: a task on the left and one on the right
    reach each other only through the depot, so no leg joins the two sides."""
    return Instance(name="split", width=5, height=1, blocked=(), depot=2, tasks=(0, 1, 3, 4),
                    robots=2, battery=10)


@pytest.fixture(scope="module")
def random40() -> Instance:
    from mrta.study.generate import generate_instance

    return generate_instance(tasks=40, robots=5, battery=120, seed=1, connectivity=8,
                             map_path=shared_map("random-32-32-20.map"))


def test_both_peers_come_within_half_a_percent_of_pyvrps_own_ten_second_routing(random40,
                                                                                 tmp_path):
    """PyVRP itself, 10 s on the relaxation read back from the VRPLIB export, is the yardstick;
    each peer with a 10 s budget returns a validated plan costing at most 0.5% more, on time."""
    import pyvrp
    from pyvrp.stop import MaxRuntime

    write_vrplib(random40, tmp_path / "r40.vrp")
    reference = pyvrp.solve(pyvrp.read(tmp_path / "r40.vrp"), MaxRuntime(10), seed=1)
    assert reference.is_feasible()
    for name, solve in PEERS.items():
        started = time.perf_counter()
        sol = solve(random40, seed=1, time_limit=10)
        wall = time.perf_counter() - started
        report = mrta.validate(random40, sol)
        assert report.feasible, report.violations
        assert sol.status is Status.FEASIBLE and sol.method == name
        assert sol.objective == pytest.approx(report.cost)
        assert sol.objective <= 1.005 * reference.cost(), (name, sol.objective,
                                                            reference.cost())
        assert wall <= 1.1 * 10 + 1
        for key in ("routing_cost", "routing_s", "first_feasible_s", "planning_s",
                    "legs_collisions", "replanned", "cost_scale"):
            assert key in sol.stats, (name, key)
        assert sol.stats["first_feasible_s"] <= sol.stats["routing_s"]


@pytest.mark.parametrize("name", PEERS)
def test_a_route_may_take_exactly_the_battery_and_not_one_step_more(name):
    """Depot, task 2, task 4, depot: 8 moves + 2 x 2 service = 12 steps. With battery 12 one
    robot serves both (60 + 16 = 76); with 11 it takes two (routing 120 + 2 x 12 = 144; the
    two robots share the corridor, so their plan pays collisions too)."""
    one = PEERS[name](line(12), seed=1, time_limit=0.5)
    two = PEERS[name](line(11), seed=1, time_limit=0.5)
    assert (one.robots_used, one.stats["routing_cost"], one.objective) == (1, 76.0, 76.0)
    assert (two.robots_used, two.stats["routing_cost"]) == (2, 144.0)
    assert mrta.validate(line(11), two).feasible


@pytest.mark.parametrize("name", PEERS)
def test_no_route_takes_a_leg_that_exists_only_through_the_depot(name):
    inst = split_by_depot()
    assert Relaxation.of(inst).absent.sum() == 8  # {0,1} x {3,4}, both directions
    sol = PEERS[name](inst, seed=1, time_limit=0.5)
    assert mrta.validate(inst, sol).feasible
    sides = sorted(sorted(r.tasks) for r in sol.routes)
    assert sides == [[0, 1], [3, 4]] and sol.objective == 2 * 60 + 2 * 8


def test_a_fractional_cost_is_scaled_to_integers_exactly():
    inst = line(12, fixed_cost=60.0, distance_cost=0.6)
    costs = integer_costs(inst)
    assert (costs.fixed, costs.distance, costs.scale) == (300, 3, 5)
    assert costs.unscaled(300 + 3 * 8) == 60 + 0.6 * 8
    assert integer_costs(replace(inst, fixed_cost=0.125, distance_cost=2.5)).scale == 8


@pytest.mark.parametrize("name", PEERS)
def test_the_solvers_own_cost_unscaled_is_mrtas_routing_cost(name):
    inst = line(12, fixed_cost=1.5, distance_cost=0.6)
    sol = PEERS[name](inst, seed=1, time_limit=0.5)
    routes = [[inst.tasks.index(c) + 1 for c in r.tasks] for r in sol.routes]
    assert sol.stats["cost_scale"] == 10
    assert sol.stats["routing_cost"] == routing_cost(inst, routes) == 1.5 + 0.6 * 8
    assert sol.objective == pytest.approx(mrta.validate(inst, sol).cost)


def test_costs_without_an_exact_integer_scaling_are_one_clear_error():
    inst = line(12, distance_cost=1e-30)
    with pytest.raises(ScalingError, match="no exact integer scaling") as err:
        integer_costs(inst)
    assert "\n" not in str(err.value)
    with pytest.raises(MrtaError, match="no exact integer scaling"):
        pyvrp_peer.solve(inst, seed=1, time_limit=0.5)


@pytest.mark.parametrize("name,module", [("pyvrp", "pyvrp"), ("ortools", "ortools")])
def test_without_the_extra_a_peer_names_it(name, module, monkeypatch):
    monkeypatch.setitem(sys.modules, module, None)  # makes "import module" fail
    with pytest.raises(MrtaError) as err:
        PEERS[name](line(12), seed=1, time_limit=0.5)
    assert str(err.value) == (f"method {name} needs the optional extra 'peers': "
                              "pip install -e '.[peers]'")


@pytest.mark.parametrize("name", PEERS)
def test_progress_hands_over_a_checked_plan(name):
    events: list[mrta.progress.Progress] = []
    sol = PEERS[name](line(12), seed=1, time_limit=0.5, on_progress=events.append)
    plans = [e.plan() for e in events if e.plan is not None]
    assert plans and all(mrta.validate(line(12), p).feasible for p in plans)
    assert min(e.best for e in events if e.best is not None) == sol.objective


@pytest.mark.parametrize("name", PEERS)
def test_a_time_limit_must_be_a_positive_number_of_seconds(name):
    with pytest.raises(MrtaError, match="time_limit"):
        PEERS[name](line(12), seed=1, time_limit=0)


def test_absent_arcs_reach_pyvrp_as_absent_arc_lengths():
    data = pyvrp_peer.problem_data(Relaxation.of(split_by_depot()))
    assert data.distance_matrix(0)[1, 3] == ABSENT_ARC == data.duration_matrix(0)[3, 1]
