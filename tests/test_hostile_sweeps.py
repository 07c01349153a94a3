"""Sweeps given hostile input end in one clear line (exit 2) or in the right result: instance
names unsafe for a file, --out tables that are not mrta's (a byte-order mark, binary bytes,
garbage rows), two instances of one name, repeated or negative seeds, bad --scheduler and
--reference values, and --jobs far beyond the runs to do; then a fuzz of the resume path and
of the --seeds and --jobs texts."""

from __future__ import annotations

import csv
import io
import json
import math
import shutil
from pathlib import Path
from typing import Any, ClassVar

import pandas as pd
import pytest
from conftest import SMALL
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from test_cli import mrta

import mrta as api
from mrta.errors import MrtaError
from mrta.solution import SOLVED
from mrta.study import harness, results

CORRIDOR = next(p for p in SMALL if p.stem == "corridor-3x3")
WAIT = next(p for p in SMALL if p.stem == "corridor-3x3-wait")
BOM = b"\xef\xbb\xbf"
SWEEP: dict[str, Any] = {"method_names": ["exact", "hga"], "seeds": [1, 2], "time_limit": 1.0}


def named(tmp_path: Path, source: Path, name: str) -> Path:
    """A copy of ``source`` whose instance is called ``name``."""
    text = source.read_text(encoding="utf-8")
    old = f"name = {json.dumps(api.read_instance(source).name)}"
    assert old in text
    path = tmp_path / f"{len(list(tmp_path.glob('*.toml')))}.toml"
    path.write_text(text.replace(old, f"name = {json.dumps(name)}", 1), encoding="utf-8")
    assert api.read_instance(path).name == name
    return path


def one_error_line(out: Any) -> str:
    """The one line of an input error (exit 2, no traceback)."""
    lines = out.stderr.strip().splitlines()
    assert out.returncode == 2 and len(lines) == 1, out.stderr
    return lines[0]


def table_rows(path: Path) -> list[dict[str, str]]:
    with open(path, newline="", encoding="utf-8-sig") as f:
        return list(csv.DictReader(f))


@pytest.fixture(scope="module")
def base(tmp_path_factory: pytest.TempPathFactory) -> tuple[bytes, dict[str, dict[str, Any]]]:
    """A results table of exact and hga on corridor-3x3 (seeds 1, 2), and its rows by key, to
    stand in for the solvers when a sweep is resumed."""
    out = tmp_path_factory.mktemp("base") / "r.csv"
    seen: list[dict[str, Any]] = []
    harness.compare([CORRIDOR], out=out, progress=False, on_row=seen.append, **SWEEP)
    return out.read_bytes(), {r["key"]: dict(r) for r in seen}


@pytest.fixture
def instant(base, monkeypatch):
    """Runs answered from the base table's rows, not by solving again."""
    rows = base[1]

    def execute(spec: harness.RunSpec) -> dict[str, Any]:
        return dict(rows[spec.key])

    monkeypatch.setattr(harness, "execute", execute)


# -- 1. names unsafe for a file ------------------------------------------------------------


def test_unsafe_names_get_safe_distinct_solution_files_and_stay_as_they_are_in_the_tables(
        tmp_path):
    """'a/b', 'a_b' and a spreadsheet formula run to the end: each solution file lies in
    OUT.solutions/ itself under its own name, and the CSVs hold the names unchanged (data, not
    escaped), as mrta compare prints them."""
    names = ["a/b", "a_b", '=HYPERLINK("http://x","y")', "NA"]
    paths = [named(tmp_path, CORRIDOR, n) for n in names]
    out = tmp_path / "r.csv"
    run = mrta("compare", *paths, "--methods", "exact", "--out", out, "--quiet")
    assert run.returncode == 0, run.stderr
    rows = table_rows(out)
    assert [r["instance"] for r in rows] == names
    files = [out.parent / r["solution_file"] for r in rows]
    assert all(f.is_file() and f.parent == out.parent / "r.solutions" for f in files)
    assert len(set(files)) == len(names)
    summary = table_rows(results.summary_path(out))
    assert [r["instance"] for r in summary] == names
    assert all(r["min_cost"] == "146.4" for r in summary)
    printed = [line.split()[0] for line in run.stdout.splitlines()[1:5]]
    assert printed == ["a/b", "a_b", '=HYPERLINK("http://x","y")', "NA"]  # 'NA': not missing


def test_a_solution_name_is_safe_and_keeps_distinct_instances_and_options_apart():
    row = {"instance": "a/b", "method": "hga", "seed": 3, "instance_hash": "0123456789abcdef",
           "params": "{}"}
    a = harness.solution_name(row)
    assert "/" not in a and a.startswith("a_b.hga.s3.01234567.") and a.endswith(".json")
    assert harness.solution_name({**row, "instance": "a_b"}) == "a_b.hga.s3.01234567.json"
    assert harness.solution_name({**row, "params": '{"generations": 5}'}) != a
    assert harness.solution_name({**row, "instance": "..", "seed": None}).startswith("instance.")


# -- 2. an --out that is not a table of mrta's -----------------------------------------------


def test_a_table_with_a_byte_order_mark_is_read_and_resumed(tmp_path, base, instant):
    """A BOM-only file is an empty table; a table of mrta's behind a BOM is resumed as it is
    (no run again, its instance names intact)."""
    bom_only = tmp_path / "empty.csv"
    bom_only.write_bytes(BOM)
    harness.compare([CORRIDOR], out=bom_only, progress=False, **SWEEP)
    assert len(table_rows(bom_only)) == 3
    out = tmp_path / "r.csv"
    out.write_bytes(BOM + base[0])
    again: list[dict[str, Any]] = []
    harness.compare([CORRIDOR], out=out, progress=False, on_row=again.append, **SWEEP)
    assert again == []
    assert {r["instance"] for r in table_rows(out)} == {"corridor-3x3"}
    assert table_rows(results.summary_path(out))[0]["instance"] == "corridor-3x3"


@pytest.mark.parametrize("data", [
    bytes(range(256)) * 2,  # binary, with newlines
    b"\x89PNG\r\n\x1a\n\x00\x00\x00\rIHDR",
    b"abc\xff\xfe\n1,2\n",  # not UTF-8
    b"hello",  # one line, no newline, not the start of mrta's header
    b"name,score\nx,1\n",  # a CSV of something else
    BOM + b"a,b\x00,c\n",
], ids=["binary", "png", "latin", "word", "other-csv", "bom-nul"])
def test_an_out_that_is_not_a_results_table_is_one_line_and_left_unchanged(tmp_path, data):
    out = tmp_path / "r.csv"
    out.write_bytes(data)
    run = mrta("compare", CORRIDOR, "--methods", "exact", "--out", out, "--quiet")
    line = one_error_line(run)
    assert f"{out}: not a results table of mrta compare: " in line
    assert out.read_bytes() == data


# -- 3. --scheduler --------------------------------------------------------------------------


@pytest.mark.parametrize("address", ["notaurl", "tcp://host:notaport", "foo://bar:1", ""])
def test_a_scheduler_address_dask_cannot_parse_is_one_line(tmp_path, address):
    pytest.importorskip("dask.distributed", reason="the dist extra (dask[distributed])")
    run = mrta("compare", CORRIDOR, "--methods", "exact", "--scheduler", address, "--out",
               tmp_path / "r.csv", "--quiet")
    assert one_error_line(run) == (
        "mrta compare: error: --scheduler: expected a dask scheduler address such as "
        f"tcp://host:8786, got {address!r}")
    assert not (tmp_path / "r.csv").exists()


# -- 4. rows mrta did not write --------------------------------------------------------------


def edit(data: bytes, line: int, change: dict[str, str] | None = None,
         raw: str | None = None) -> bytes:
    """The table with its data row ``line`` (2 = the first) changed, or ``raw`` put before it."""
    text = data.decode()
    rows = list(csv.reader(io.StringIO(text)))
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    for i, cells in enumerate(rows, start=1):
        if i == line and raw is not None:
            buf.write(raw)
        if i == line and change:
            cells = [change.get(c, v) for c, v in zip(rows[0], cells, strict=True)]
        w.writerow(cells)
    return buf.getvalue().encode()


@pytest.mark.parametrize(("line", "change", "raw", "message"), [
    (3, {"objective": "notanumber"}, None, "line 3: objective 'notanumber' is not a number"),
    (4, {"status": "solved"}, None, "line 4: status 'solved' is not one of optimal, feasible"),
    (3, {"objective": ""}, None, "line 3: status 'feasible' says a plan was found, but "
                                 "objective '' is not a finite number"),
    (2, {"objective": "inf"}, None, "objective 'inf' is not a finite number"),
    (3, {"seed": "-1"}, None, "line 3: seed '-1' is not an integer >= 0"),
    (3, {"runtime_s": "1_0"}, None, "line 3: runtime_s '1_0' is not a number"),
    (2, {"key": ""}, None, "line 2: key is empty"),
    (4, None, "garbage here\n", f"line 4: 1 field where the header has {len(results.COLUMNS)}"),
    (3, None, "x," * 40 + "\n", f"line 3: 41 fields where the header has {len(results.COLUMNS)}"),
], ids=["objective", "status", "no-cost", "inf-cost", "seed", "underscore", "key", "garbage",
        "fields"])
def test_a_resumed_table_with_a_row_mrta_did_not_write_is_refused_naming_its_line(
        tmp_path, base, line, change, raw, message):
    out = tmp_path / "r.csv"
    out.write_bytes(edit(base[0], line, change, raw))
    before = out.read_bytes()
    with pytest.raises(MrtaError) as err:
        harness.compare([CORRIDOR], out=out, progress=False, **SWEEP)
    assert str(err.value).startswith(f"{out} line ") and message in str(err.value)
    assert "\n" not in str(err.value) and out.read_bytes() == before


def test_a_run_twice_in_a_table_is_refused_and_an_instance_given_twice_runs_once(
        tmp_path, base, instant):
    lines = base[0].decode().splitlines(keepends=True)
    out = tmp_path / "r.csv"
    out.write_text("".join([*lines, lines[2]]))
    with pytest.raises(MrtaError, match=r"line 5: the same run as line 3 \(corridor-3x3, hga, "
                                        r"seed 1\); delete one of them"):
        harness.compare([CORRIDOR], out=out, progress=False, **SWEEP)
    fresh = tmp_path / "f.csv"
    harness.compare([CORRIDOR, CORRIDOR], out=fresh, progress=False, **SWEEP)
    assert len(table_rows(fresh)) == 3
    run = mrta("compare", CORRIDOR, "--methods", "exact", "--out", fresh, "--quiet")
    assert run.returncode == 0, run.stderr


# -- 5. one name, two contents ----------------------------------------------------------------


def test_two_instances_of_one_name_are_summed_up_apart(tmp_path):
    """corridor-3x3 and the waiting variant under the same name: each summary line has its own
    bound and costs, labelled with its hash; the pairs count two instances."""
    twin = named(tmp_path, WAIT, "corridor-3x3")
    out = tmp_path / "r.csv"
    summary = harness.compare([CORRIDOR, twin], ["exact"], [1], out, progress=False)
    rows = table_rows(out)
    hashes = [r["instance_hash"] for r in rows]
    s = {r["instance"]: r for r in table_rows(summary)}
    assert set(s) == {f"corridor-3x3 [{h[:8]}]" for h in hashes}
    for r in rows:
        line = s[f"corridor-3x3 [{r['instance_hash'][:8]}]"]
        assert line["best_bound"] == line["min_cost"] == r["objective"]
    assert sorted(float(r["objective"]) for r in rows) == [144.0, 146.4]
    one = pd.DataFrame([{"instance": "x", "instance_hash": "h1"}, {"instance": "y"},
                        {"instance": "x", "instance_hash": "h1"}])
    assert results.instance_labels(one) == ["x", "y", "x"]


# -- 6. seeds ----------------------------------------------------------------------------------


def test_seeds_are_kept_once_in_order_and_negative_ones_are_refused(tmp_path):
    assert harness.parse_seeds("1-3,2") == [1, 2, 3]
    assert harness.parse_seeds("5,1-3,5,0") == [5, 1, 2, 3, 0]
    for text in ("-3", "2--1", "1-4294967296"):
        with pytest.raises(MrtaError, match=r"^--seeds: expected integers >= 0"):
            harness.parse_seeds(text)
    with pytest.raises(MrtaError, match="more than 100,000 seeds"):
        harness.parse_seeds("0-1000000")
    run = mrta("compare", CORRIDOR, "--methods", "hga", "--seeds=-3", "--out",
               tmp_path / "r.csv", "--quiet")
    assert one_error_line(run).startswith("mrta compare: error: --seeds: expected integers >= 0")
    assert not (tmp_path / "r.csv").exists()


# -- 7. --reference ----------------------------------------------------------------------------


def test_a_reference_with_a_byte_order_mark_reads(tmp_path):
    ref = tmp_path / "ref.csv"
    ref.write_bytes(BOM + b"instance,optimum\ncorridor-3x3,146.4\n")
    assert results.read_reference(ref) == {"corridor-3x3": 146.4}


@pytest.mark.parametrize("value", ["-3", "nan", "inf", "-inf", "1e999"])
def test_a_negative_or_non_finite_reference_is_one_line_naming_file_line_and_value(tmp_path,
                                                                                   value):
    ref = tmp_path / "ref.csv"
    ref.write_text(f"instance,bound,optimum\nopen-3x3,,70\ncorridor-3x3,{value},\n")
    with pytest.raises(MrtaError) as err:
        results.read_reference(ref)
    assert str(err.value) == (f"--reference {ref}: line 3: bound {value!r} of 'corridor-3x3' "
                              "is not a finite number >= 0")


def test_a_reference_that_is_not_text_is_one_line(tmp_path):
    ref = tmp_path / "ref.csv"
    ref.write_bytes(b"instance,optimum\n\xff\xfe,1\n")
    run = mrta("compare", CORRIDOR, "--methods", "exact", "--reference", ref, "--out",
               tmp_path / "r.csv", "--quiet")
    assert one_error_line(run).endswith("not a readable CSV (line 2 is not UTF-8 text)")


# -- 8. --jobs ---------------------------------------------------------------------------------


class RecordingPool:
    """A stand-in for ProcessPoolExecutor that runs in threads and records its size."""

    sizes: ClassVar[list[int]] = []

    def __init__(self, max_workers: int):
        from concurrent.futures import ThreadPoolExecutor

        RecordingPool.sizes.append(max_workers)
        self.pool = ThreadPoolExecutor(max_workers)

    def __enter__(self) -> Any:
        return self.pool.__enter__()

    def __exit__(self, *exc: Any) -> Any:
        return self.pool.__exit__(*exc)


@pytest.mark.parametrize(("jobs", "cores", "seeds", "pools", "note"), [
    (1000, 8, [1, 2], [3], "note: --jobs 1000: running 3 at once (3 runs to do, 8 cores)"),
    (1000, 2, [1, 2], [2], "note: --jobs 1000: running 2 at once (3 runs to do, 2 cores)"),
    (2, 8, [1, 2], [2], ""),
    (3, 1, [1, 2], [], "note: --jobs 3: running 1 at once (3 runs to do, 1 core)"),
], ids=["runs", "cores", "asked", "one-core"])
def test_the_pool_has_at_most_one_process_per_run_and_core_and_says_so(
        tmp_path, instant, monkeypatch, capsys, jobs, cores, seeds, pools, note):
    import concurrent.futures

    monkeypatch.setattr(concurrent.futures, "ProcessPoolExecutor", RecordingPool)
    monkeypatch.setattr(harness, "usable_cores", lambda: cores)
    RecordingPool.sizes = []
    sweep = {**SWEEP, "seeds": seeds}
    harness.compare([CORRIDOR], out=tmp_path / "r.csv", jobs=jobs, progress=False, **sweep)
    assert len(table_rows(tmp_path / "r.csv")) == 1 + len(seeds)
    assert RecordingPool.sizes == pools  # one process: the runs run here, without a pool
    err = capsys.readouterr().err
    assert (note in err) if note else "--jobs" not in err


# -- 9. fuzz -----------------------------------------------------------------------------------

TOKENS = [b"\n", b",", b'"', b"\r", BOM, b"\x00", b"\xff", b"notanumber", b"optimal", b"-1",
          b"nan", b"inf", "é".encode(), b"=1+2", b",,,,,,,,,,,,,,,,,,,,,,,,,,,,,,,\n"]
GARBAGE = st.lists(st.one_of(st.sampled_from(TOKENS), st.binary(max_size=12),
                             st.text(max_size=12).map(str.encode)), min_size=1, max_size=4
                   ).map(b"".join)


def assert_table_parses(out: Path) -> None:
    """Every row of the table mrta left is one it writes: known status, numbers that read as
    numbers, a finite cost where a plan was found, each run once; the summary reads."""
    rows = table_rows(out)
    assert len({r["key"] for r in rows}) == len(rows)
    for r in rows:
        assert results.row_problem(r) is None
        assert r["status"] in results.STATUSES
        if r["status"] in SOLVED:
            assert math.isfinite(float(r["objective"]))
    t = pd.read_csv(out, dtype=str, keep_default_na=False)
    for c in results.NUMBER_COLUMNS:
        pd.to_numeric(t.loc[t[c] != "", c], errors="raise")
    pd.read_csv(results.summary_path(out))
    assert len(harness.ResultLog(out).rows()) == len(rows)


def test_garbage_put_anywhere_in_a_resumed_table_is_refused_or_leaves_rows_that_parse(
        tmp_path, base, instant):
    data = base[0]
    out = tmp_path / "r.csv"

    @settings(max_examples=25, deadline=None, suppress_health_check=list(HealthCheck))
    @given(at=st.integers(0, len(data)), garbage=GARBAGE, at_line_start=st.booleans())
    def resume(at: int, garbage: bytes, at_line_start: bool) -> None:
        if at_line_start:
            at = data.rfind(b"\n", 0, at) + 1
        damaged = data[:at] + garbage + data[at:]
        out.write_bytes(damaged)
        try:
            harness.compare([CORRIDOR], out=out, progress=False, **SWEEP)
        except MrtaError as exc:
            assert "\n" not in str(exc)
            assert out.read_bytes() == damaged[: len(out.read_bytes())]  # cut torn end at most
            return
        assert_table_parses(out)

    resume()
    shutil.rmtree(tmp_path / "r.solutions", ignore_errors=True)


SEED_TEXTS = st.one_of(st.text(alphabet="0123456789-,+ x", max_size=10), st.text(max_size=8),
                       st.sampled_from(["1-3,2", "-3", "0", "4294967296", "1-99999999999",
                                        "1" * 5000]))
JOB_TEXTS = st.one_of(st.text(alphabet="0123456789-+ ", max_size=6), st.text(max_size=4),
                      st.integers(-2, 5000).map(str),
                      st.sampled_from(["1000", "0", "-1", "2", "9" * 30]))


def test_any_seeds_and_jobs_text_ends_in_exit_0_1_or_2_without_a_traceback(tmp_path):
    out = tmp_path / "r.csv"

    @settings(max_examples=25, deadline=None, suppress_health_check=list(HealthCheck))
    @given(seeds=SEED_TEXTS, jobs=JOB_TEXTS)
    def compare(seeds: str, jobs: str) -> None:
        run = mrta("compare", CORRIDOR, "--methods", "exact", f"--seeds={seeds}",
                   f"--jobs={jobs}", "--out", out, "--quiet")
        assert run.returncode in (0, 1, 2), run.stderr
        assert "Traceback" not in run.stderr, run.stderr
        if run.returncode == 2:
            assert len(run.stderr.strip().splitlines()) <= 2, run.stderr  # argparse adds a hint

    compare()
