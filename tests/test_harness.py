"""The comparison harness: no lost or duplicated rows after a kill, failures recorded, reruns
skip finished runs, gaps against the best bound, and a Dask cluster gives the local rows."""

from __future__ import annotations

import csv
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest
from conftest import PAPER, SMALL

from mrta import methods
from mrta.errors import MrtaError
from mrta.solution import Solution, Status
from mrta.study import harness, results

CORRIDOR = next(p for p in SMALL if p.stem == "corridor-3x3")
DETOUR = next(p for p in SMALL if p.stem == "detour-4x4")
VOLATILE = set(harness.RUNTIME_COLUMNS)


def read(path: Path) -> dict[str, dict[str, str]]:
    with open(path, newline="") as f:
        rows = list(csv.DictReader(f))
    keys = [r["key"] for r in rows]
    assert len(keys) == len(set(keys)), "a run appears twice"
    return {r["key"]: {k: v for k, v in r.items() if k not in VOLATILE} for r in rows}


def boom(instance, *, seed, time_limit=None, **_):
    raise RuntimeError(f"deliberate failure on seed {seed}")


def out_of_time(instance, *, seed, time_limit=None, **_):
    return Solution(instance.name, "slow", Status.NO_SOLUTION, runtime_s=time_limit)


@pytest.fixture
def failing_methods():
    methods.register(methods.Method("boom", f"{__name__}:boom", "fails", deterministic=False))
    methods.register(methods.Method("slow", f"{__name__}:out_of_time", "limit",
                                    deterministic=False))
    yield
    methods.unregister("boom")
    methods.unregister("slow")


def test_a_failing_or_limited_method_is_recorded_and_the_sweep_completes(tmp_path,
                                                                         failing_methods):
    out = tmp_path / "r.csv"
    harness.compare([CORRIDOR], ["boom", "slow", "hga"], [1, 2], out, time_limit=5,
                    progress=False)
    rows = list(read(out).values())
    assert len(rows) == 6
    by = {(r["method"], r["seed"]): r for r in rows}
    assert by[("boom", "1")]["status"] == "error"
    assert "deliberate failure on seed 1" in by[("boom", "1")]["message"]
    assert by[("slow", "2")]["status"] == "no_solution"
    assert by[("hga", "2")]["status"] == "feasible"


def test_rerunning_runs_only_what_is_missing(tmp_path):
    out = tmp_path / "r.csv"
    seen = []
    harness.compare([CORRIDOR], ["hga"], [1, 2], out, progress=False, on_row=seen.append)
    harness.compare([CORRIDOR], ["hga"], [1, 2, 3], out, progress=False, on_row=seen.append)
    assert [r["seed"] for r in seen] == [1, 2, 3]
    assert len(read(out)) == 3


def test_deterministic_methods_run_once_per_instance_and_gaps_use_the_best_bound(tmp_path):
    out = tmp_path / "r.csv"
    summary = harness.compare([DETOUR], ["exact", "ga"], [1, 2, 3], out, progress=False)
    rows = list(read(out).values())
    assert sum(r["method"] == "exact" for r in rows) == 1
    exact_row = next(r for r in rows if r["method"] == "exact")
    assert exact_row["status"] == "optimal" and exact_row["seed"] == ""
    bound = float(exact_row["objective"])
    for r in rows:
        obj = float(r["objective"])
        assert float(r["gap"]) == pytest.approx((obj - bound) / obj, abs=1e-6)
        assert (out.parent / r["solution_file"]).exists()
    with open(summary) as f:
        s = {r["method"]: r for r in csv.DictReader(f)}
    assert float(s["exact"]["optimal_hit_rate"]) == 1.0
    assert int(s["ga"]["runs"]) == 3


def test_a_torn_last_line_is_dropped_not_read(tmp_path):
    out = tmp_path / "r.csv"
    harness.compare([CORRIDOR], ["hga"], [1], out, progress=False)
    with open(out, "a") as f:
        f.write("corridor-3x3,hga,2,feas")  # a crash in the middle of a row
    harness.compare([CORRIDOR], ["hga"], [1, 2], out, progress=False)
    rows = read(out)
    assert len(rows) == 2 and all(r["status"] == "feasible" for r in rows.values())


def test_bad_seeds_and_unknown_methods_are_refused(tmp_path):
    with pytest.raises(MrtaError, match="--seeds"):
        harness.parse_seeds("1-x")
    with pytest.raises(MrtaError, match="unknown method"):
        harness.compare([CORRIDOR], ["tabu"], [1], tmp_path / "r.csv", progress=False)
    assert harness.parse_seeds("1-3,7") == [1, 2, 3, 7]


def sweep(out: Path) -> subprocess.Popen[bytes]:
    return subprocess.Popen([sys.executable, "-m", "mrta", "compare", str(PAPER), str(CORRIDOR),
                             "--methods", "ga,hga", "--seeds", "1-4", "--out", str(out),
                             "--quiet"], stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)


def data_rows(path: Path) -> int:
    return max(0, len(path.read_bytes().splitlines()) - 1) if path.exists() else 0


def test_a_sweep_killed_with_sigkill_and_rerun_gives_exactly_the_uninterrupted_rows(tmp_path):
    (tmp_path / "a").mkdir()
    (tmp_path / "b").mkdir()
    killed, whole = tmp_path / "a" / "r.csv", tmp_path / "b" / "r.csv"
    proc = sweep(killed)
    deadline = time.time() + 120
    while data_rows(killed) < 3 and proc.poll() is None and time.time() < deadline:
        time.sleep(0.05)
    assert proc.poll() is None, "the sweep ended before it could be killed"
    os.kill(proc.pid, signal.SIGKILL)
    proc.wait()
    partial = data_rows(killed)
    assert 3 <= partial < 16
    assert sweep(killed).wait() == 0
    assert sweep(whole).wait() == 0
    a, b = read(killed), read(whole)
    assert set(a) == set(b) and len(a) == 16
    assert a == b  # every column but the run times


def test_a_local_dask_cluster_gives_the_rows_of_a_local_run(tmp_path):
    pytest.importorskip("dask.distributed", reason="the dist extra (dask[distributed])")
    from dask.distributed import LocalCluster

    (tmp_path / "a").mkdir()
    (tmp_path / "b").mkdir()
    args = ([CORRIDOR, DETOUR], ["milp", "ga", "hga"], [1, 2])
    harness.compare(*args, tmp_path / "a" / "r.csv", progress=False)
    with LocalCluster(n_workers=2, threads_per_worker=1, processes=True,
                      dashboard_address=None) as cluster:
        harness.compare(*args, tmp_path / "b" / "r.csv", scheduler=cluster.scheduler_address,
                        progress=False)
    assert read(tmp_path / "a" / "r.csv") == read(tmp_path / "b" / "r.csv")


def test_an_unreachable_scheduler_is_one_clear_error(tmp_path, monkeypatch):
    pytest.importorskip("dask.distributed", reason="the dist extra (dask[distributed])")
    monkeypatch.setattr(harness, "SCHEDULER_TIMEOUT_S", 1)
    with pytest.raises(MrtaError, match="cannot reach the Dask scheduler"):
        harness.compare([CORRIDOR], ["hga"], [1], tmp_path / "r.csv",
                        scheduler="tcp://127.0.0.1:9", progress=False)


# -- reference bounds and method pairs ------------------------------------------------------

OPTIMA = Path(__file__).resolve().parent.parent / "instances" / "optima.csv"


def test_instances_optima_csv_reads_as_a_reference_and_bad_ones_are_one_error(tmp_path):
    ref = results.read_reference(OPTIMA)
    assert ref["detour-4x4"] == 140.0 and ref["corridor-3x3"] == 146.4 and len(ref) == 8
    (tmp_path / "b.csv").write_text("instance,bound,optimum\na,10,\na,12,11\nb,,\n")
    assert results.read_reference(tmp_path / "b.csv") == {"a": 12.0}
    (tmp_path / "x.csv").write_text("name,optimum\na,1\n")
    with pytest.raises(MrtaError, match="columns 'instance' and 'optimum' or 'bound'"):
        results.read_reference(tmp_path / "x.csv")
    (tmp_path / "y.csv").write_text("instance,optimum\na,many\n")
    with pytest.raises(MrtaError, match="line 2"):
        results.read_reference(tmp_path / "y.csv")
    with pytest.raises(MrtaError, match="does not exist"):
        results.read_reference(tmp_path / "none.csv")


def test_without_milp_or_exact_the_reference_gives_the_gaps(tmp_path):
    out = tmp_path / "r.csv"
    summary = harness.compare([DETOUR], ["ga"], [1, 2], out, progress=False, reference=OPTIMA)
    rows = list(read(out).values())
    assert [float(r["gap"]) for r in rows] == pytest.approx([1 / 141, 1 / 141], abs=1e-6)
    with open(summary) as f:
        s = next(csv.DictReader(f))
    assert float(s["best_bound"]) == 140.0 and float(s["optimal_hit_rate"]) == 0.0
    assert float(s["mean_gap"]) == pytest.approx(1 / 141, abs=1e-6)  # a fraction, not percent
    harness.compare([DETOUR], ["ga"], [1, 2], out, progress=False)  # no reference: no bound
    assert all(r["gap"] == "" for r in read(out).values())


def test_a_reference_for_another_instance_of_the_same_name_is_refused(tmp_path):
    (tmp_path / "ref.csv").write_text("instance,optimum\ndetour-4x4,150\n")
    with pytest.raises(MrtaError, match="above the cost 141"):
        harness.compare([DETOUR], ["ga"], [1], tmp_path / "r.csv", progress=False,
                        reference=tmp_path / "ref.csv")


def test_method_pairs_pair_a_deterministic_run_once_per_instance_and_explain_no_p_value(
        tmp_path):
    """exact (deterministic) against ga (3 seeds) on 2 instances: 2 pairs, not 6; its run is
    set against ga's median over seeds on each instance."""
    out = tmp_path / "r.csv"
    harness.compare([DETOUR, CORRIDOR], ["exact", "ga", "hga"], [1, 2, 3], out, progress=False)
    with open(results.pairs_path(out)) as f:
        pairs = {(r["method_a"], r["method_b"]): r for r in csv.DictReader(f)}
    assert set(pairs) == {("exact", "ga"), ("exact", "hga"), ("ga", "hga")}
    eg = pairs[("exact", "ga")]
    assert (eg["instances"], eg["pairs"]) == ("2", "2")  # exact's one run per instance, once
    assert (eg["a_lower"], eg["ties"], eg["b_lower"]) == ("1", "1", "0")  # ga misses detour
    assert eg["p_value"] == eg["p_holm"] == "" and "only 1 of 2 pairs differ" in eg["note"]
    assert float(eg["effect"]) == pytest.approx(-0.5 / 140)  # median of (140 - 141) / 140, 0
    eh = pairs[("exact", "hga")]
    assert eh["p_value"] == "" and eh["note"] == "all 2 pairs tie: no difference to test"
    assert (eh["effect"], eh["effect_low"], eh["effect_high"]) == ("0.0", "0.0", "0.0")
    gh = pairs[("ga", "hga")]
    assert gh["pairs"] == "6"  # two seeded methods: on (instance, seed)


def test_the_wilcoxon_test_runs_on_enough_differing_pairs():
    from mrta.study import stats

    a = {"i": {s: 100.0 for s in range(1, 11)}}
    b = {"i": {s: 100.0 + s for s in range(1, 11)}}
    row = stats.compare_pair("a", "b", a, b)
    assert (row["pairs"], row["a_lower"], row["ties"], row["b_lower"]) == (10, 10, 0, 0)
    assert row["p_value"] == pytest.approx(2 / 2**10) and row["lower_cost"] == "a"
    assert row["median_diff"] == -5.5
    b["i"][3] = None  # b found no plan on seed 3
    row = stats.compare_pair("a", "b", a, b)
    assert row["a_only_solved"] == 1 and row["pairs"] == 9
    assert stats.compare_pair("a", "b", a, {"j": {1: 1.0}})["note"] == "no instance run by both"


def test_compare_prints_gaps_in_percent_and_the_method_pairs(tmp_path):
    out = subprocess.run([sys.executable, "-m", "mrta", "compare", str(DETOUR), "--methods",
                          "ga,hga", "--seeds", "1-6", "--quiet", "--reference", str(OPTIMA),
                          "--out", str(tmp_path / "r.csv")], capture_output=True, text=True,
                         timeout=300)
    assert out.returncode == 0, out.stderr
    header, ga_row = out.stdout.splitlines()[:2]
    assert "mean gap %" in header and "optimal %" in header
    assert "0.7092" in ga_row  # (141 - 140) / 141 = 0.709 %
    assert "ga vs hga: 6 pairs on 1 instance; lower cost: ga 0, tie 0, hga 6" in out.stdout
    assert "Wilcoxon p = 0.031, Holm-adjusted 0.031 (hga lower at the 5 % level)" in out.stdout
    assert "effect +0.714 % (95 % CI +0.714 to +0.714 %)" in out.stdout  # (141 - 140) / 140
    assert "bks gap %" in header and "primal int s" in header
    assert (tmp_path / "r.pairs.csv").exists()


def test_rows_and_summaries_show_the_collision_mode_and_an_older_table_is_upgraded(tmp_path):
    """SPEC §2's mode is a column of every row and of the summary; a table written before the
    column existed gets it ("penalty", the only mode then) when a sweep appends to it."""
    import mrta

    strict = tmp_path / "strict.toml"
    text = mrta.read_instance(CORRIDOR).variant(collision_mode="forbid").to_toml()
    strict.write_text(text.replace('name = "corridor-3x3"', 'name = "corridor-3x3-forbid"'))
    out = tmp_path / "r.csv"
    harness.compare([CORRIDOR], ["hga"], [1], out, progress=False)
    with open(out, newline="") as f:
        old = [{k: v for k, v in r.items() if k != "collision_mode"} for r in csv.DictReader(f)]
    with open(out, "w", newline="") as f:  # the table as an older mrta wrote it
        w = csv.DictWriter(f, fieldnames=list(old[0]))
        w.writeheader()
        w.writerows(old)
    harness.compare([CORRIDOR, strict], ["hga"], [1], out, progress=False)
    modes = {r["instance"]: r["collision_mode"] for r in read(out).values()}
    assert modes == {"corridor-3x3": "penalty", "corridor-3x3-forbid": "forbid"}
    with open(results.summary_path(out), newline="") as f:
        summary = {r["instance"]: r["collision_mode"] for r in csv.DictReader(f)}
    assert summary == modes


# -- progress, the best known cost and the primal integral (Berthold 2013) -----------------


def table_rows(path: Path) -> list[dict[str, str]]:
    with open(path, newline="") as f:
        return list(csv.DictReader(f))


class Clock:
    """A stand-in for the time module in the harness: perf_counter is what the test says."""

    now = 100.0

    @classmethod
    def perf_counter(cls) -> float:
        return cls.now


def stepper(instance, *, seed, time_limit=None, on_progress=None, **_):
    """corridor-3x3's optimum (exact's plan), announced in steps half a second apart: a first
    plan at 1e9, then 156.4, then a penalised 141.4 below the checked cost, twice; it claims
    to have run 2 s."""
    from mrta.progress import Progress

    sol = methods.run("exact", instance)
    for step, best in enumerate([1e9, 156.4, 141.4, 141.4, None], start=1):
        Clock.now += 0.5
        on_progress(Progress(step, best))
    sol.runtime_s = 2.0
    return sol


def quiet_optimum(instance, *, seed, time_limit=None, **_):
    """exact's plan, without its proof or bound, from a method that reports no progress,
    claiming 1.5 s."""
    sol = methods.run("exact", instance)
    sol.status, sol.bound, sol.proof, sol.runtime_s = Status.FEASIBLE, None, None, 1.5
    return sol


@pytest.fixture
def toy_methods():
    methods.register(methods.Method("stepper", f"{__name__}:stepper", "steps", progress=True,
                                    deterministic=False))
    methods.register(methods.Method("quiet", f"{__name__}:quiet_optimum", "no progress",
                                    deterministic=True))
    methods.register(methods.Method("slow", f"{__name__}:out_of_time", "limit",
                                    deterministic=False))
    yield
    for name in ("stepper", "quiet", "slow"):
        methods.unregister(name)


def test_progress_keeps_each_improvement_and_ends_at_the_checked_plan(tmp_path, toy_methods,
                                                                      monkeypatch):
    """The events' times are seconds from the run's start; a best below the checked cost
    counts as it; the last point is (runtime_s, objective); a method without progress gets
    its final point only, a run without a plan none; the primal integral is Berthold's over
    the time limit (4 s) against the best known cost, 146.4."""
    monkeypatch.setattr(harness, "time", Clock)
    out = tmp_path / "r.csv"
    harness.compare([CORRIDOR], ["stepper", "quiet", "slow"], [1], out, time_limit=4,
                    progress=False)
    rows = {r["method"]: r for r in table_rows(out)}
    assert rows["stepper"]["progress"] == "0.5:1000000000;1:156.4;1.5:146.4;2:146.4"
    assert results.read_progress(rows["stepper"]["progress"])[-1] == (2.0, 146.4)
    p_first = (1e9 - 146.4) / 1e9
    expect = 0.5 * 1 + 0.5 * p_first + 0.5 * (10 / 156.4)  # then at 146.4: gap 0
    assert float(rows["stepper"]["primal_integral"]) == pytest.approx(expect, rel=1e-5)
    assert rows["quiet"]["progress"] == "1.5:146.4"
    assert float(rows["quiet"]["primal_integral"]) == 1.5  # no plan for 1.5 s, then optimal
    assert rows["slow"]["progress"] == "" and rows["slow"]["bks_gap"] == ""
    assert float(rows["slow"]["primal_integral"]) == 4.0  # the whole time limit
    assert rows["stepper"]["bks_gap"] == rows["quiet"]["bks_gap"] == "0"
    with open(results.summary_path(out), newline="") as f:
        s = {r["method"]: r for r in csv.DictReader(f)}
    assert float(s["quiet"]["mean_primal_integral"]) == 1.5
    assert float(s["quiet"]["mean_bks_gap"]) == 0.0 and s["slow"]["mean_bks_gap"] == ""


def test_bks_gap_and_primal_integral_use_the_references_best_known_cost_where_lower(tmp_path,
                                                                                    toy_methods):
    """With a best known cost of 140 for corridor-3x3 (below every plan in a table with no
    bound), bks_gap is (146.4 - 140) / 140 and the primal integral counts that gap to the end;
    a best known cost below a proven bound of the table is refused."""
    ref = tmp_path / "ref.csv"
    ref.write_text("instance,best_known\ncorridor-3x3,140\n")
    out = tmp_path / "r.csv"
    harness.compare([CORRIDOR], ["quiet"], [1], out, time_limit=4, progress=False,
                    reference=ref)
    (row,) = table_rows(out)
    assert float(row["bks_gap"]) == pytest.approx(6.4 / 140, rel=1e-5)
    assert row["gap"] == ""  # a best known cost is not a bound
    p = 6.4 / 146.4
    assert float(row["primal_integral"]) == pytest.approx(1.5 + 2.5 * p, rel=1e-5)
    with pytest.raises(MrtaError, match=r"best known cost 140 is below its proven bound 146\.4"):
        harness.compare([CORRIDOR], ["exact"], [1], tmp_path / "e.csv", progress=False,
                        reference=ref)


def test_a_progress_cell_stays_bounded_and_keeps_its_first_and_last_points():
    points = [(0.01 * k, 1000.0 - k) for k in range(1000)]
    kept = results.thin_progress(points)
    assert len(kept) == results.MAX_PROGRESS_POINTS and kept[0] == points[0]
    assert kept[-1] == points[-1]
    text = results.progress_text(points)
    assert text.count(";") == results.MAX_PROGRESS_POINTS - 1
    assert results.read_progress(text)[-1] == (9.99, 1.0)
    assert results.progress_text([(0.41, 1234.5), (2.3, 1200.0)]) == "0.41:1234.5;2.3:1200"


@pytest.mark.parametrize(("cell", "why"), [("1:2;x", "point 2 is not TIME:COST"),
                                           ("-1:5", "point 1 is not a time >= 0"),
                                           ("1:inf", "a finite cost"), ("1,5", "TIME:COST")])
def test_a_malformed_progress_cell_is_a_row_problem(cell, why):
    row = {"key": "k", "instance": "i", "method": "m", "status": "feasible", "objective": "5"}
    assert results.row_problem({**row, "progress": "0.5:7;1:5"}) is None
    problem = results.row_problem({**row, "progress": cell})
    assert problem is not None and problem.startswith("progress") and why in problem


def test_primal_integral_and_gap_follow_berthold():
    """p = 0 at the best known cost (and at 0 = 0), 1 without an incumbent or across signs,
    else |best - inc| / max(|best|, |inc|); the integral is in seconds over the span."""
    assert results.primal_gap(None, 10.0) == 1.0
    assert results.primal_gap(0.0, 0.0) == 0.0
    assert results.primal_gap(-1.0, 1.0) == 1.0
    assert results.primal_gap(12.0, 10.0) == pytest.approx(2 / 12)
    assert results.primal_integral([], 10.0, 30.0) == 30.0
    assert results.primal_integral([(0.0, 10.0)], 10.0, 30.0) == 0.0
    assert results.primal_integral([(2.0, 20.0), (5.0, 10.0)], 10.0, 30.0) == \
        pytest.approx(2 + 3 * 0.5)
    row = {"status": "feasible", "objective": "7", "runtime_s": "3", "time_limit": ""}
    assert results.horizon(row) == 3.0 and results.run_progress(row) == [(3.0, 7.0)]
    assert results.horizon({**row, "time_limit": "10"}) == 10.0
    assert results.horizon({**row, "time_limit": "2"}) == 3.0  # ran past its limit


def test_a_table_from_before_progress_is_upgraded_with_empty_cells_then_filled(tmp_path):
    """A table written with the columns of the previous mrta (no bks_gap, primal_integral,
    progress) is rewritten with today's when a sweep appends to it: its rows keep their
    values, their progress stays empty, and bks_gap and primal_integral are filled (from the
    final plan: no plan until runtime_s)."""
    out = tmp_path / "r.csv"
    harness.compare([CORRIDOR], ["hga"], [1], out, time_limit=5, progress=False)
    new = {"bks_gap", "primal_integral", "progress"}
    with open(out, newline="") as f:
        old = [{k: v for k, v in r.items() if k not in new} for r in csv.DictReader(f)]
    with open(out, "w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=[c for c in results.COLUMNS if c not in new])
        w.writeheader()
        w.writerows(old)
    assert harness.ResultLog(out).rows()[0]["status"] == "feasible"  # reads as it is
    harness.compare([CORRIDOR], ["hga"], [1, 2], out, time_limit=5, progress=False)
    with open(out, newline="") as f:
        reader = csv.DictReader(f)
        rows = {r["seed"]: r for r in reader}
        assert reader.fieldnames == results.COLUMNS
    assert rows["1"]["progress"] == "" and rows["2"]["progress"].endswith(":146.4")
    assert rows["1"]["objective"] == old[0]["objective"]
    assert float(rows["1"]["primal_integral"]) == pytest.approx(float(rows["1"]["runtime_s"]),
                                                                rel=1e-5)
    assert rows["1"]["bks_gap"] == rows["2"]["bks_gap"] == "0"


def test_read_references_gives_bounds_and_best_known_costs_apart(tmp_path):
    ref = tmp_path / "bks.csv"
    ref.write_text("instance,best_known,bound,optimal\na,12,10,no\nb,7,7,yes\nc,,3,\n"
                   "a,11,,no\n")
    assert results.read_reference(ref) == {"a": 10.0, "b": 7.0, "c": 3.0}
    assert results.read_best_known(ref) == {"a": 11.0, "b": 7.0}
    assert results.read_references(ref) == ({"a": 10.0, "b": 7.0, "c": 3.0},
                                            {"a": 11.0, "b": 7.0})
    assert results.read_best_known(OPTIMA)["detour-4x4"] == 140.0  # an optimum is known
    (tmp_path / "k.csv").write_text("instance,best_known\na,5\n")
    assert results.read_references(tmp_path / "k.csv") == ({}, {"a": 5.0})
    (tmp_path / "n.csv").write_text("instance,cost\na,5\n")
    with pytest.raises(MrtaError, match="'optimum', 'bound' or 'best_known'"):
        results.read_references(tmp_path / "n.csv")
    with pytest.raises(MrtaError, match="'best_known' or 'optimum'"):
        results.read_best_known(tmp_path / "n.csv")
    assert results.read_best_known(tmp_path / "n.csv", required=False) == {}


# -- compare --suite -----------------------------------------------------------------------


@pytest.fixture
def tiny_bench(tmp_path):
    """A bench folder of two instances (corridor-3x3 in the 'small' suite, detour-4x4 listed
    with 50 tasks, so in none of small's) and a bks.csv."""
    from mrta.study import bench

    folder = tmp_path / "bench"
    (folder / "inst").mkdir(parents=True)
    rows = []
    for src, tasks in ((CORRIDOR, 2), (DETOUR, 50)):
        (folder / "inst" / src.name).write_text(src.read_text())
        rows.append({"instance": src.stem, "file": f"inst/{src.name}", "tasks": tasks,
                     "collision_mode": "penalty"})
    with open(folder / "index.csv", "w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=bench.INDEX_COLUMNS, restval="1")
        w.writeheader()
        w.writerows(rows)
    (folder / "bks.csv").write_text("instance,best_known,bound,optimal\n"
                                    "corridor-3x3,140,,\n")
    return folder


def run_cli(*args: object) -> tuple[int, str, str]:
    """mrta's main in this process: (exit status, stdout, stderr)."""
    import contextlib
    import io

    from mrta.cli.main import main

    out, err = io.StringIO(), io.StringIO()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        try:
            code = main([str(a) for a in args])
        except SystemExit as exc:  # argparse: --help, or a usage error
            code = int(exc.code or 0)
    return code, out.getvalue(), err.getvalue()


def test_compare_suite_runs_its_instances_with_its_seeds_time_limit_and_bks(tmp_path,
                                                                            tiny_bench):
    from mrta.study import bench

    out = tmp_path / "r.csv"
    code, _, err = run_cli("compare", "--suite", "small", "--bench", tiny_bench,
                           "--methods", "hga", "--out", out, "--quiet")
    assert code == 0, err
    rows = table_rows(out)
    suite = bench.SUITES["small"]
    assert {r["instance"] for r in rows} == {"corridor-3x3"}
    # in any order: a suite runs on every core
    assert sorted(int(r["seed"]) for r in rows) == harness.parse_seeds(suite.seeds)
    assert {float(r["time_limit"]) for r in rows} == {suite.time_limit}
    assert [float(r["bks_gap"]) for r in rows] == pytest.approx([6.4 / 140] * 3, rel=1e-5)
    out2 = tmp_path / "r2.csv"
    code, _, err = run_cli("compare", "--suite", "small", "--bench", tiny_bench, "--methods",
                           "hga", "--seeds", "7", "--time-limit", "2", "--out", out2,
                           "--quiet", "--reference", OPTIMA)
    assert code == 0, err
    rows = table_rows(out2)
    assert [(r["seed"], r["time_limit"], r["bks_gap"]) for r in rows] == [("7", "2.0", "0")]


@pytest.mark.parametrize(("args", "message"), [
    (["--suite", "small", str(CORRIDOR)], "give one or the other"),
    ([], "give instance files (TOML) or --suite NAME"),
    (["--suite", "tiny"], "--suite 'tiny': expected one of small"),
    ([str(CORRIDOR), "--bench", "x"], "--bench DIR: give it with --suite NAME"),
], ids=["both", "neither", "unknown", "bench-alone"])
def test_compare_takes_instance_files_or_a_suite_and_says_so_in_one_line(tmp_path, tiny_bench,
                                                                         args, message):
    code, _, err = run_cli("compare", *args, *(["--bench", tiny_bench] if "--suite" in args
                                               else []),
                           "--methods", "hga", "--out", tmp_path / "r.csv", "--quiet")
    assert code == 2 and len(err.strip().splitlines()) == 1 and message in err, err
    assert not (tmp_path / "r.csv").exists()


def test_compare_help_lists_the_suites():
    from mrta.study import bench

    code, stdout, _ = run_cli("compare", "--help")
    flat = " ".join(stdout.split())
    assert code == 0
    for s in bench.SUITES.values():
        assert f"{s.name}: {' '.join(s.description.split())}" in flat
