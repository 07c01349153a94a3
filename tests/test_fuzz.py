"""Fuzz the readers and the validator with hostile input (issue 10): every input either reads
(and validates) or raises one MrtaError of one line; no other exception escapes.

The strategies aim at the classes seen in the issue: sizes and counts beyond any array
(2**70, 1e9 x 1e9), integers beyond 64 bits, floats beyond any cost (1e308, inf, nan),
non-ASCII digits, deep nesting, control characters, non-regular files, and path cells far
outside the grid. ``max_examples`` is modest: this runs with the rest of the suite.
"""

from __future__ import annotations

import json
import math
import os
import tempfile
import tomllib
from pathlib import Path
from typing import Any

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

import mrta
from mrta.errors import MrtaError
from mrta.instance import instance_from_dict
from mrta.movingai import read_map, read_scen
from mrta.solution import Route, Solution, Status, solution_from_dict

SETTINGS = settings(max_examples=60, deadline=None, suppress_health_check=list(HealthCheck))

BIG_INTS = [0, -1, 1, 2, 3, 4, 8, 16, 17, 2**31 - 1, 2**31, 2**62, 2**63, 2**64, 2**70, 10**30,
            5000 * 5000, 10**9, -(10**6)]
HOSTILE_INTS = st.one_of(st.integers(-3, 20), st.sampled_from(BIG_INTS))
HOSTILE_FLOATS = st.one_of(st.floats(allow_nan=True, allow_infinity=True),
                           st.sampled_from([1e308, 1e9, 1e9 + 1, 1e20, -0.0, 0.6]))
ODD_CHARS = ".@GST\x00\x07\x0c\x1b\x7f\x85\u2028³٣ /é\"\\\n\r\t"
HOSTILE_TEXT = st.text(alphabet=st.sampled_from(ODD_CHARS) | st.characters(), max_size=12)
LEAVES = st.one_of(HOSTILE_INTS, HOSTILE_FLOATS, HOSTILE_TEXT, st.booleans())
VALUES = st.recursive(LEAVES, lambda inner: st.lists(inner, max_size=3), max_leaves=8)

BASE: dict[str, Any] = {
    "name": "fuzz",
    "grid": {"width": 4, "height": 4, "connectivity": 8, "blocked": [6]},
    "depot": {"cell": 1},
    "tasks": {"cells": [4, 16], "service_time": 1},
    "robots": {"count": 2, "battery": 20, "fixed_cost": 60, "distance_cost": 2},
    "motion": {"allow_wait": False},
    "collisions": {"conflicts": ["vertex", "swap"], "penalty": 0.6},
}
FIELDS = [("", "name"), ("", "description"), ("grid", "width"), ("grid", "height"),
          ("grid", "connectivity"), ("grid", "blocked"), ("grid", "rows"), ("depot", "cell"),
          ("tasks", "cells"), ("tasks", "service_time"), ("robots", "count"),
          ("robots", "battery"), ("robots", "fixed_cost"), ("robots", "distance_cost"),
          ("motion", "allow_wait"), ("collisions", "conflicts"), ("collisions", "penalty")]


def one_line_error(exc: BaseException) -> None:
    """The contract for bad input: an MrtaError whose message is one line."""
    assert isinstance(exc, MrtaError), f"{type(exc).__name__}: {exc}"
    assert "\n" not in str(exc), str(exc)


def toml_value(v: Any) -> str:
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, int):
        return str(v)
    if isinstance(v, float):
        return "nan" if math.isnan(v) else ("inf" if v > 0 else "-inf") if math.isinf(v) \
            else repr(v)
    if isinstance(v, str):
        return json.dumps(v)  # JSON escapes are TOML escapes (raw DEL then fails to parse)
    if isinstance(v, list):
        return "[" + ", ".join(toml_value(x) for x in v) + "]"
    raise TypeError(type(v))


def toml_text(data: dict[str, Any]) -> str:
    lines = [f"{k} = {toml_value(v)}" for k, v in data.items() if not isinstance(v, dict)]
    for section, table in data.items():
        if isinstance(table, dict):
            lines.append(f"[{section}]")
            lines += [f"{k} = {toml_value(v)}" for k, v in table.items()]
    return "\n".join(lines) + "\n"


@st.composite
def hostile_instances(draw: st.DrawFn) -> dict[str, Any]:
    """The base instance with a few fields replaced by hostile values (or dropped)."""
    data = json.loads(json.dumps(BASE))
    for section, key in draw(st.lists(st.sampled_from(FIELDS), min_size=1, max_size=3)):
        table = data if section == "" else data[section]
        if draw(st.integers(0, 9)) == 0:
            table.pop(key, None)
            continue
        table[key] = draw(VALUES)
        if key == "rows":
            table.pop("blocked", None)
            table.pop("width", None)
    return data


def read_text(text: str | bytes, suffix: str = ".toml") -> None:
    with tempfile.TemporaryDirectory() as tmp:
        f = Path(tmp) / f"x{suffix}"
        f.write_bytes(text.encode("utf-8", "surrogatepass") if isinstance(text, str) else text)
        mrta.read_instance(f)


@SETTINGS
@given(hostile_instances())
def test_hostile_instance_files_read_or_give_one_error(data):
    try:
        text = toml_text(data)
    except TypeError:
        return
    try:
        read_text(text)
    except Exception as exc:
        one_line_error(exc)


@SETTINGS
@given(hostile_instances())
def test_hostile_instance_dicts_build_or_give_one_error(data):
    try:
        instance_from_dict(data)
    except Exception as exc:
        one_line_error(exc)


@SETTINGS
@given(st.integers(1, 4000), st.sampled_from(["[", "{a = ", "[[", "{a = ["]),
       st.sampled_from(["x = ", "grid.rows = ", "[tasks]\ncells = "]))
def test_deep_nesting_gives_one_error(depth, opener, prefix):
    closer = {"[": "]", "{a = ": "}", "[[": "]]", "{a = [": "]}"}[opener]
    try:
        read_text(prefix + opener * depth + "1" + closer * depth + "\n")
    except Exception as exc:
        one_line_error(exc)


@SETTINGS
@given(st.sampled_from(["width", "height", "count", "battery", "service_time", "cell",
                        "fixed_cost"]),
       st.one_of(st.integers(4300, 6000).map(lambda n: "9" * n), st.sampled_from(
           ["1e400", "-1e400", "inf", "nan", "0x7fffffffffffffffff", "1_000_000_000_000",
            "³", '"3"', "1e9", "4e9"])))
def test_hostile_numbers_in_a_file_give_one_error(key, literal):
    text = toml_text(BASE)
    text = "\n".join(f"{key} = {literal}" if line.startswith(f"{key} = ") else line
                     for line in text.splitlines())
    try:
        read_text(text)
    except Exception as exc:
        one_line_error(exc)


HEADER_VALUES = st.one_of(st.sampled_from(["4", "0", "³", "٣", "4.0", "-4", "0x4", "99999999999",
                                           "1" + "0" * 5000, "४"]),
                          st.text(alphabet="0123456789³٣", min_size=1, max_size=6))


@SETTINGS
@given(HEADER_VALUES, HEADER_VALUES,
       st.lists(st.text(alphabet=st.sampled_from(ODD_CHARS), min_size=0, max_size=6),
                max_size=6))
def test_hostile_maps_read_or_give_one_error(height, width, rows):
    text = f"type octile\nheight {height}\nwidth {width}\nmap\n" + "\n".join(rows) + "\n"
    with tempfile.TemporaryDirectory() as tmp:
        f = Path(tmp) / "m.map"
        f.write_text(text, encoding="utf-8")
        try:
            free = read_map(f)
        except Exception as exc:
            one_line_error(exc)
            return
        assert free.shape == (int(height), int(width))


SCEN_CELLS = st.one_of(st.integers(0, 40).map(str),
                       st.sampled_from(["-1", "³", "1" + "0" * 30, "", "x", "1.5"]))


@SETTINGS
@given(st.lists(st.tuples(*[SCEN_CELLS] * 6), min_size=0, max_size=5),
       st.sampled_from(["version 1", "version 1.0", "version", "", "Version 1"]),
       st.integers(1, 6))
def test_hostile_scenarios_give_an_instance_or_one_error(rows, version, tasks):
    lines = [version] + [f"0\tm.map\t{w}\t{h}\t{sx}\t{sy}\t{gx}\t{gy}\t1.0"
                         for w, h, sx, sy, gx, gy in rows]
    with tempfile.TemporaryDirectory() as tmp:
        (Path(tmp) / "m.map").write_text("type octile\nheight 4\nwidth 4\nmap\n"
                                         "....\n.@..\n....\n....\n")
        scen = Path(tmp) / "m.scen"
        scen.write_text("\n".join(lines) + "\n")
        from mrta.study.generate import generate_instance

        try:
            read_scen(scen)
            generate_instance(map_path=Path(tmp) / "m.map", scen_path=scen, tasks=tasks,
                              robots=2, battery=30, seed=0)
        except Exception as exc:
            one_line_error(exc)


# -- files that are not regular files -------------------------------------------------------


def special_paths(tmp: Path) -> list[Path]:
    paths = [Path("/dev/zero"), Path("/dev/null"), tmp, tmp / "missing", Path("bad\0name"),
             tmp / "new\nline"]
    if hasattr(os, "mkfifo"):
        os.mkfifo(tmp / "fifo")
        paths.append(tmp / "fifo")
    return paths


@pytest.mark.parametrize("reader", [mrta.read_instance, mrta.read_solution, read_map, read_scen],
                         ids=["instance", "solution", "map", "scen"])
def test_non_regular_files_give_one_error_without_being_read(tmp_path, reader):
    for path in special_paths(tmp_path):
        with pytest.raises(MrtaError) as info:
            reader(path)
        one_line_error(info.value)


# -- solutions and the validator ------------------------------------------------------------

CELLS = st.one_of(st.integers(-2, 20), st.sampled_from([10**20, 2**40, -(10**6), 2**63, 2**25,
                                                        2**25 + 1]))
JSON_CELLS = st.one_of(CELLS, st.floats(allow_nan=False), st.booleans(), st.text(max_size=2),
                       st.none(), st.lists(st.integers(0, 9), max_size=2))


@st.composite
def hostile_solutions(draw: st.DrawFn) -> Any:
    routes = draw(st.lists(st.fixed_dictionaries({
        "tasks": st.lists(draw(st.sampled_from([CELLS, JSON_CELLS])), max_size=3),
        "path": st.lists(draw(st.sampled_from([CELLS, CELLS, JSON_CELLS])), max_size=12)}),
        max_size=4))
    data: dict[str, Any] = {"status": draw(st.sampled_from(["feasible", "optimal", "bogus", 3])),
                            "routes": routes}
    for key in draw(st.lists(st.sampled_from(["objective", "robots_used", "distance",
                                              "collisions", "seed", "instance", "proof"]),
                             max_size=3)):
        data[key] = draw(LEAVES)
    return data


@SETTINGS
@given(hostile_solutions())
def test_hostile_solution_files_read_and_validate_or_give_one_error(small, data):
    inst = small["corridor-3x3-swap"]
    with tempfile.TemporaryDirectory() as tmp:
        f = Path(tmp) / "s.json"
        f.write_text(json.dumps(data), encoding="utf-8")
        try:
            sol = mrta.read_solution(f)
        except Exception as exc:
            one_line_error(exc)
            return
    report = mrta.validate(inst, sol)
    assert math.isfinite(report.cost)


@SETTINGS
@given(st.lists(st.lists(CELLS, max_size=10), max_size=5))
def test_the_validator_names_any_cell_of_a_solution_built_in_code(small, paths):
    """Solvers build Solutions in code: any int a path holds is judged, never a crash."""
    inst = small["corridor-3x3-swap"]
    sol = Solution(inst.name, "fuzz", Status.FEASIBLE, [Route((), tuple(p)) for p in paths])
    report = mrta.validate(inst, sol)
    outside = any(not 0 <= c < inst.grid.size for p in paths for c in p)
    assert ("outside" in report.kinds()) == outside


def test_a_valid_solution_survives_the_fuzz_helpers(small):
    """The helpers above do not refuse good input: the known corridor plan still reads."""
    data = {"status": "feasible", "routes": [{"tasks": [1], "path": [8, 5, 2, 1, 1, 1, 2, 5, 8]}]}
    sol = solution_from_dict(data)
    assert mrta.validate(small["corridor-3x3"], sol).distance == 6
    assert tomllib.loads(toml_text(BASE))["grid"]["blocked"] == [6]
    read_text(toml_text(BASE))
