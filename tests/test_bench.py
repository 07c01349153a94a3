"""mrta-bench (instances/bench/): the index matches its files, every best known plan in bks.csv
passes the validator at its recorded cost, every bound is at most that cost, and the files
regenerate from the maps as they are."""

from __future__ import annotations

import csv
import functools
import importlib.util
import sys
import tomllib
from pathlib import Path

import pytest
from conftest import INSTANCES, shared_map

import mrta
from mrta.errors import MrtaError
from mrta.solution import read_solution, tol
from mrta.study import bench
from mrta.validate import validate

BENCH = INSTANCES / "bench"
INDEX = bench.read_index(BENCH)
BKS = bench.read_bks(BENCH)


@functools.cache
def instance(file: str) -> mrta.Instance:
    """Each bench file read once for the whole module (a 1000-task one takes 2 s)."""
    return mrta.read_instance(BENCH / file)


def load_make():
    spec = importlib.util.spec_from_file_location("bench_make", BENCH / "make.py")
    assert spec and spec.loader
    module = importlib.util.module_from_spec(spec)
    sys.modules["bench_make"] = module
    spec.loader.exec_module(module)
    return module


@pytest.mark.parametrize("row", INDEX, ids=[r["instance"] for r in INDEX])
def test_the_index_says_what_each_file_holds(row):
    inst = instance(row["file"])
    assert inst.name == row["instance"] == Path(row["file"]).stem
    assert inst.content_hash() == row["instance_hash"]
    assert (inst.n_tasks, inst.robots, inst.battery) == (
        int(row["tasks"]), int(row["robots"]), int(row["battery"]))
    assert str(inst.allow_wait).lower() == row["allow_wait"]
    assert inst.collision_mode == row["collision_mode"]
    wait = "wait" if inst.allow_wait else "nowait"
    assert inst.name.endswith(f"-{inst.n_tasks}t-{wait}-{inst.collision_mode}")


def test_the_set_spans_the_families_sizes_and_modes_it_promises():
    families = {r["family"] for r in INDEX}
    assert {"paper", "random", "room", "maze", "warehouse", "warehouse-large", "city"} <= families
    assert {10, 20, 40, 100, 200, 400, 1000} <= {int(r["tasks"]) for r in INDEX}
    names = {r["instance"] for r in INDEX}
    # each instance has its twin in the other mode, with the same depot and tasks
    for r in INDEX:
        if r["collision_mode"] == "penalty":
            twin = r["instance"].replace("-nowait-penalty", "-wait-forbid").replace(
                "-wait-penalty", "-wait-forbid")
            if r["family"] == "paper":
                twin = r["instance"].replace("-penalty", "-forbid")
            assert twin in names
            a = tomllib.loads((BENCH / r["file"]).read_text(encoding="utf-8"))
            b = tomllib.loads((BENCH / f"{twin}.toml").read_text(encoding="utf-8"))
            assert (a["depot"], a["tasks"], a["grid"]) == (b["depot"], b["tasks"], b["grid"])
    assert 60 <= len(INDEX) <= 100


@pytest.mark.parametrize("name", list(BKS), ids=list(BKS))
def test_every_best_known_plan_checks_at_its_cost_and_every_bound_is_below_it(name):
    e = BKS[name]
    row = next(r for r in INDEX if r["instance"] == name)
    assert e["instance_hash"] == row["instance_hash"]
    assert e["bound"], "every entry carries a proven bound"
    bound = float(e["bound"])
    if not e["best_known"]:  # no method has found a plan yet (README: open entries)
        assert not e["plan"] and e["optimal"] == "false"
        assert e["collision_mode"] == "forbid"  # a penalty instance always has one
        return
    cost = float(e["best_known"])
    report = validate(instance(row["file"]), read_solution(BENCH / e["plan"]))
    assert report.feasible, report.violations[:3]
    assert report.cost == pytest.approx(cost, abs=tol(cost))
    assert bound <= cost + tol(cost)
    assert (e["optimal"] == "true") == (bound >= cost - tol(cost))


def test_every_instance_has_an_entry_and_a_third_up_to_40_tasks_is_proven():
    assert [r["instance"] for r in INDEX] == list(BKS)
    for mode in ("penalty", "forbid"):
        small = [e for e in BKS.values() if int(e["tasks"]) <= 40 and e["collision_mode"] == mode]
        assert sum(e["optimal"] == "true" for e in small) * 3 >= len(small), mode


def test_bks_is_a_reference_table_that_compare_reads():
    from mrta.study.results import read_reference

    ref = read_reference(bench.bks_path(BENCH))
    assert set(ref) == set(BKS)


def test_suites_select_from_the_index():
    small = bench.suite_instances("small", BENCH)
    assert small and all(instance(p.name).n_tasks <= 20 for p in small)
    forbid = bench.suite_instances("forbid", BENCH)
    assert forbid and all(instance(p.name).forbid for p in forbid)
    assert len(bench.suite_instances("all", BENCH)) == len(INDEX)
    with pytest.raises(MrtaError, match="expected one of small, medium"):
        bench.suite_instances("tiny", BENCH)


def test_a_folder_without_an_index_is_refused_by_name(tmp_path):
    with pytest.raises(MrtaError, match=r"no index\.csv there"):
        bench.find_bench(tmp_path)
    assert bench.find_bench(BENCH) == BENCH
    (tmp_path / "index.csv").write_text(",".join(bench.INDEX_COLUMNS) + "\n"
                                        + "x,x.toml" + ",1" * 9 + "\n")
    with pytest.raises(MrtaError, match=r"line 2: 'x\.toml' is absent"):
        bench.read_index(tmp_path)


@pytest.mark.parametrize("name", ["random-32-32-20-20t-nowait-penalty",
                                  "warehouse-10-20-10-2-1-10t-wait-forbid"])
def test_a_file_regenerates_from_its_map_and_seed(name):
    make = load_make()
    row = next(r for r in INDEX if r["instance"] == name)
    fam = next(f for f in make.FAMILIES if f.map == row["map"])
    shared_map(f"{fam.map}.map")
    made, text = make.generated(fam, int(row["tasks"]), row["collision_mode"])
    assert made == {**row, "tasks": int(row["tasks"]), "robots": int(row["robots"]),
                    "battery": int(row["battery"]), "seed": int(row["seed"])}
    assert text == (BENCH / row["file"]).read_text(encoding="utf-8")


def test_the_index_file_is_what_make_writes():
    make = load_make()
    with open(BENCH / "index.csv", newline="", encoding="utf-8") as f:
        rows = list(csv.DictReader(f))
    assert make.index_text(rows) == (BENCH / "index.csv").read_text(encoding="utf-8")


def test_improve_bks_keeps_only_a_cheaper_checked_plan_and_a_higher_bound(tmp_path):
    """benchmarks/improve_bks.py's merge, on a one-instance bench: the paper's GA's plan (141),
    then exact's proof (140) replaces it, and the GA's run merged again changes nothing; a
    bound above a checked plan's cost stops the merge."""
    sys.path.insert(0, str(INSTANCES.parent / "benchmarks"))
    try:
        import improve_bks
    finally:
        sys.path.pop(0)
    from mrta.study import harness

    folder = tmp_path / "bench"
    folder.mkdir()
    inst = mrta.read_instance(INSTANCES / "small" / "detour-4x4.toml")
    (folder / "detour-4x4.toml").write_text(inst.to_toml(), encoding="utf-8")
    row = {"instance": inst.name, "file": "detour-4x4.toml", "family": "small", "map": "-",
           "tasks": inst.n_tasks, "robots": inst.robots, "battery": inst.battery,
           "allow_wait": "false", "collision_mode": "penalty", "seed": "",
           "instance_hash": inst.content_hash()}
    with open(folder / "index.csv", "w", newline="", encoding="utf-8") as f:
        w = csv.DictWriter(f, fieldnames=bench.INDEX_COLUMNS)
        w.writeheader()
        w.writerow(row)
    index = bench.read_index(folder)
    ga, exact = tmp_path / "ga.csv", tmp_path / "exact.csv"
    harness.compare([folder / "detour-4x4.toml"], ["ga"], [1], ga, progress=False)
    harness.compare([folder / "detour-4x4.toml"], ["exact"], [1], exact, progress=False)

    assert improve_bks.merge(folder, index, [ga]) == [
        "detour-4x4: best known None -> 141 (ga, no time limit, seed 1)"]
    e = bench.read_bks(folder)["detour-4x4"]
    assert (e["best_known"], e["bound"], e["optimal"]) == ("141", "", "false")
    changes = improve_bks.merge(folder, index, [exact])
    assert [c.split(":")[1].split("(")[0].strip() for c in changes] == [
        "best known 141.0 -> 140", "bound None -> 140"]
    assert improve_bks.merge(folder, index, [ga]) == []
    e = bench.read_bks(folder)["detour-4x4"]
    assert (e["best_known"], e["best_method"], e["bound"], e["optimal"]) == (
        "140", "exact", "140", "true")
    assert validate(inst, read_solution(folder / e["plan"])).cost == 140

    with open(bench.bks_path(folder), encoding="utf-8") as f:
        text = f.read()
    (bench.bks_path(folder)).write_text(text.replace(",140,", ",139,", 1), encoding="utf-8")
    with pytest.raises(MrtaError, match=r"bound 140\.0 above the checked plan's cost 139"):
        improve_bks.merge(folder, index, [exact])
