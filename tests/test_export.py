"""mrta export: the routing relaxation as VRPLIB, read back by vrplib and by PyVRP's reader."""

from __future__ import annotations

import argparse
import sys
from types import SimpleNamespace

import numpy as np
import pytest
from conftest import PAPER

import mrta
from mrta import grid
from mrta.cli.model import add_parsers, cmd_export
from mrta.errors import MrtaError
from mrta.formats.vrplib import ExportError, write_vrplib
from mrta.instance import Instance, replace
from mrta.paths.costs import ABSENT_ARC, absent_arcs

vrplib = pytest.importorskip("vrplib", reason="export needs the optional extra 'peers' (vrplib)")


def split_by_depot() -> Instance:
    """Depot in the middle of a 5 x 1 corridor: left and right tasks meet only through it."""
    return Instance(name="split", width=5, height=1, blocked=(), depot=2, tasks=(0, 1, 3, 4),
                    robots=2, battery=10)


def parse(argv: list[str]) -> argparse.Namespace:
    parser = argparse.ArgumentParser(prog="mrta")
    add_parsers(parser.add_subparsers(dest="command", required=True))
    return parser.parse_args(argv)


def test_vrplib_reads_back_matrix_service_vehicles_duration_and_costs(paper, tmp_path):
    out = tmp_path / "paper.vrp"
    write_vrplib(paper, out)
    data = vrplib.read_instance(out)
    n = paper.n_tasks
    assert data["dimension"] == n + 1 and data["vehicles"] == paper.robots
    assert np.array_equal(data["edge_weight"], paper.paths.matrix)
    assert list(data["service_time"]) == [0] + [paper.service_time] * n
    assert data["vehicles_max_duration"] == paper.battery
    assert (data["vehicles_fixed_cost"], data["vehicles_unit_distance_cost"]) == (60, 2)
    assert list(data["depot"]) == [0]


def test_pyvrps_reader_sees_the_same_relaxation(paper, tmp_path):
    pyvrp = pytest.importorskip("pyvrp", reason="the peers extra (pyvrp) is not installed")
    write_vrplib(paper, tmp_path / "paper.vrp")
    data = pyvrp.read(tmp_path / "paper.vrp")
    assert data.num_depots == 1 and data.num_clients == paper.n_tasks
    assert np.array_equal(data.distance_matrix(0), paper.paths.matrix)
    assert np.array_equal(data.duration_matrix(0), paper.paths.matrix)
    assert {c.service_duration for c in data.clients()} == {paper.service_time}
    (vehicles,) = data.vehicle_types()
    assert vehicles.num_available == paper.robots
    assert vehicles.max_duration == vehicles.shift_duration == paper.battery
    assert (vehicles.fixed_cost, vehicles.unit_distance_cost) == (60, 2)


def test_fractional_costs_are_written_scaled_and_the_comment_says_by_what(paper, tmp_path):
    write_vrplib(replace(paper, distance_cost=0.6), tmp_path / "f.vrp")
    data = vrplib.read_instance(tmp_path / "f.vrp")
    assert (data["vehicles_fixed_cost"], data["vehicles_unit_distance_cost"]) == (300, 3)
    assert "multiplied by 5" in data["comment"]


def test_an_arc_that_exists_only_through_the_depot_is_written_absent(tmp_path):
    inst = split_by_depot()
    write_vrplib(inst, tmp_path / "s.vrp")
    weights = vrplib.read_instance(tmp_path / "s.vrp")["edge_weight"]
    assert weights[1, 3] == weights[4, 2] == ABSENT_ARC  # task 0 <-> task 3, task 4 <-> task 1
    assert weights[1, 2] == 1 and weights[0, 1] == 2
    assert inst.battery < ABSENT_ARC


@pytest.mark.parametrize("sentinel", [-1, 1 << 42])
def test_absent_arcs_are_found_whatever_the_unreachable_sentinel(sentinel, monkeypatch):
    monkeypatch.setattr(grid, "UNREACHABLE", sentinel)
    matrix = np.array([[0, 2, 3], [2, 0, sentinel], [3, sentinel, 0]])
    fake = SimpleNamespace(paths=SimpleNamespace(matrix=matrix))
    assert absent_arcs(fake).tolist() == [[False] * 3, [False, False, True],  # type: ignore[arg-type]
                                          [False, True, False]]


def test_a_name_vrplib_would_stop_at_is_made_one_safe_word(paper, tmp_path):
    write_vrplib(replace(paper, name="my EOF_SECTION: case"), tmp_path / "n.vrp")
    data = vrplib.read_instance(tmp_path / "n.vrp")
    assert data["name"] == "my_eof_section_case" and data["dimension"] == paper.n_tasks + 1


def test_export_command_writes_the_file_and_says_so(tmp_path, capsys):
    out = tmp_path / "paper.vrp"
    assert cmd_export(parse(["export", str(PAPER), "--format", "vrplib", "--out", str(out)])) == 0
    assert f"wrote {out}" in capsys.readouterr().err
    assert vrplib.read_instance(out)["dimension"] == 11


def test_export_command_defaults_to_the_instance_name_in_the_current_folder(tmp_path,
                                                                           monkeypatch):
    monkeypatch.chdir(tmp_path)
    cmd_export(parse(["export", str(PAPER)]))
    assert (tmp_path / "li2017-open.vrp").exists()


def test_export_help_names_the_format_and_the_output(capsys):
    with pytest.raises(SystemExit):
        parse(["export", "--help"])
    text = capsys.readouterr().out
    assert "--format {vrplib}" in text and "--out FILE.vrp" in text


@pytest.mark.parametrize("argv,match", [
    (["export", "missing.toml"], "does not exist"),
    (["export", str(PAPER), "--out", "/nonexistent-folder/x.vrp"], "cannot be written"),
])
def test_bad_input_is_an_mrta_error(argv, match):
    with pytest.raises(MrtaError, match=match):
        cmd_export(parse(argv))


def test_without_vrplib_the_error_names_the_extra(paper, tmp_path, monkeypatch):
    monkeypatch.setitem(sys.modules, "vrplib", None)
    with pytest.raises(ExportError, match=r"extra 'peers'"):
        write_vrplib(paper, tmp_path / "x.vrp")


def test_the_exported_relaxation_is_the_instances(paper, tmp_path):
    """What the file says is what mrta computes: a route's duration is its route_time."""
    pyvrp = pytest.importorskip("pyvrp", reason="the peers extra (pyvrp) is not installed")
    from mrta.paths.routes import route_time

    write_vrplib(paper, tmp_path / "p.vrp")
    data = pyvrp.read(tmp_path / "p.vrp")
    route = pyvrp.Route(data, [0, 4, 7], 0)  # clients 0, 4, 7 are tasks 1, 5, 8
    assert route.duration() == route_time(paper, [1, 5, 8])
    assert mrta.paths.routes.routing_cost(paper, [[1, 5, 8]]) == route.distance_cost() + 60
