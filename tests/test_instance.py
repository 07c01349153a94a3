"""The instance reader and writer (SPEC §3): round trips, defaults, and one bad file per error."""

from __future__ import annotations

import dataclasses
import os
import tomllib
from pathlib import Path

import pytest
from conftest import DATA, PAPER, SMALL, shared_map

import mrta
from mrta.errors import MAX_CELLS, MAX_STEPS, read_input
from mrta.instance import Instance, _pair_time, instance_from_dict

BAD = DATA / "bad"

# file -> (field named in the message, words of the rule)
BAD_FILES = {
    "not-toml.toml": ("", "not valid TOML"),
    "unknown-field.toml": ("grid.colour", "unknown field"),
    "missing-field.toml": ("robots.battery", "missing field"),
    "missing-section.toml": ("[depot]", "missing section"),
    "wrong-type.toml": ("robots.count", "expected an integer"),
    "zero-size.toml": ("grid.width", "positive"),
    "negative-battery.toml": ("robots.battery", "positive integer"),
    "bad-connectivity.toml": ("grid.connectivity", "expected 4 or 8"),
    "unknown-conflict.toml": ("collisions.conflicts", "unknown conflict kind 'edge'"),
    "unknown-mode.toml": ("collisions.mode", "expected one of 'penalty', 'forbid', got 'never'"),
    "cell-outside.toml": ("tasks.cells[1]", "outside the 4x4 grid"),
    "pair-outside.toml": ("tasks.cells[1]", "outside the 4x4 grid"),
    "blocked-depot.toml": ("depot.cell", "is blocked"),
    "blocked-task.toml": ("tasks.cells[1]", "is blocked"),
    "duplicate-task.toml": ("tasks.cells[2]", "listed twice"),
    "depot-among-tasks.toml": ("tasks.cells[1]", "is the depot"),
    "ragged-rows.toml": ("grid.rows", "equal length"),
    "missing-map.toml": ("grid.map", "does not exist"),
    "malformed-map.toml": ("grid.map", "header says height 4 but 3 rows follow"),
    "unreachable-task.toml": ("tasks.cells[1]", "cannot be reached"),
    "battery-too-short.toml": ("tasks.cells[0]", "cannot be served and returned within"),
    "two-obstacle-forms.toml": ("grid", "exactly one of blocked, rows, map"),
    "too-few-robots.toml": ("robots.count", "at least 2 robots are needed"),
    # caps, checked before anything is built (issue 10)
    "huge-width.toml": ("grid", "cells, more than the limit of 33,554,432"),
    "huge-grid.toml": ("grid", "1,000,000,000,000,000,000 cells, more than the limit"),
    "huge-battery.toml": ("robots.battery", "more than the limit of 2,147,483,647"),
    "huge-service-time.toml": ("tasks.service_time", "more than the limit of 2,147,483,647"),
    "huge-cost.toml": ("robots.fixed_cost", "more than the limit of 1e+09"),
    "huge-integer-cost.toml": ("robots.distance_cost", "more than the limit of 1e+09"),
    "deep-nesting.toml": ("", "nested too deeply"),
    "non-ascii-digit-map.toml": ("grid.map", "positive integer (ASCII digits), got '³'"),
    "device-map.toml": ("grid.map", "not a regular file"),
    "control-name.toml": ("name", "expected no control characters"),
    # the rule variants (issue 14)
    "wrong-type-pass-through.toml": ("tasks.pass_through", "expected true or false, got 'no'"),
    "wrong-type-corner-cutting.toml": ("motion.corner_cutting", "expected true or false, got 1"),
    "task-behind-a-task.toml": ("tasks.cells[1]", "without passing through another task cell"),
}


def test_every_bad_fixture_is_listed():
    """No fixture in tests/data/bad goes untested."""
    assert {p.name for p in BAD.glob("*.toml")} == set(BAD_FILES)


@pytest.mark.parametrize("name", sorted(BAD_FILES))
def test_bad_file_gives_one_error_naming_file_field_and_rule(name):
    fld, words = BAD_FILES[name]
    with pytest.raises(mrta.InstanceError) as info:
        mrta.read_instance(BAD / name)
    message = str(info.value)
    assert message.startswith(str(BAD / name))
    assert fld in message
    assert words in message
    assert "\n" not in message


def test_paper_instance_reads_as_the_paper_describes(paper):
    assert (paper.width, paper.height, paper.connectivity) == (17, 17, 8)
    assert paper.blocked == ()
    assert paper.serial(paper.depot) == 264
    assert [paper.serial(t) for t in paper.tasks] == [18, 30, 112, 135, 157, 196, 223, 235,
                                                       245, 267]
    assert (paper.robots, paper.battery, paper.service_time) == (10, 60, 2)
    assert (paper.fixed_cost, paper.distance_cost, paper.penalty) == (60, 2, 0.6)
    assert paper.conflicts == ("vertex",) and paper.allow_wait is False


VARIANTS = sorted((PAPER.parent.parent / "variants").glob("*.toml"))


@pytest.mark.parametrize("path", [PAPER, *SMALL, *VARIANTS], ids=lambda p: p.stem)
def test_to_toml_round_trips(path):
    inst = mrta.read_instance(path)
    again = instance_from_dict(tomllib.loads(inst.to_toml()))
    assert again == inst


def test_defaults_are_the_papers_and_come_from_the_dataclass(tmp_path):
    """Optional fields left out take the Instance's field defaults (the paper's values)."""
    f = tmp_path / "minimal.toml"
    f.write_text('[grid]\nwidth = 3\nheight = 3\nblocked = []\n[depot]\ncell = 5\n'
                 '[tasks]\ncells = [1]\n[robots]\ncount = 1\nbattery = 10\n')
    inst = mrta.read_instance(f)
    defaults = {fl.name: fl.default for fl in dataclasses.fields(Instance)
                if fl.default is not dataclasses.MISSING}
    for name, value in defaults.items():
        if name != "description":
            assert getattr(inst, name) == value, name
    assert inst.name == "minimal"  # the file's stem


def test_cells_may_be_serials_or_row_column_pairs(tmp_path):
    f = tmp_path / "pairs.toml"
    f.write_text('[grid]\nwidth = 4\nheight = 3\nblocked = [[1, 1]]\n[depot]\ncell = [2, 3]\n'
                 '[tasks]\ncells = [1, [0, 3]]\n[robots]\ncount = 1\nbattery = 20\n')
    inst = mrta.read_instance(f)
    assert inst.blocked == (5,)
    assert inst.depot == 11
    assert inst.tasks == (0, 3)


def test_rows_and_map_give_the_same_grid(tmp_path):
    m = tmp_path / "tiny.map"
    m.write_text("type octile\nheight 2\nwidth 3\nmap\n.@.\nG.T\n")
    common = '[depot]\ncell = 1\n[tasks]\ncells = [5]\n[robots]\ncount = 1\nbattery = 10\n'
    (tmp_path / "a.toml").write_text('name = "x"\n[grid]\nmap = "tiny.map"\n' + common)
    (tmp_path / "b.toml").write_text('name = "x"\n[grid]\nrows = [".@.", "..@"]\n' + common)
    a, b = mrta.read_instance(tmp_path / "a.toml"), mrta.read_instance(tmp_path / "b.toml")
    assert a == b
    assert a.blocked == (1, 5)


def test_reads_a_real_movingai_map(tmp_path):
    path = shared_map("random-32-32-20.map")
    f = tmp_path / "r.toml"
    f.write_text(f'[grid]\nmap = "{path}"\n[depot]\ncell = 34\n[tasks]\ncells = [36]\n'
                 '[robots]\ncount = 1\nbattery = 30\n')
    try:
        inst = mrta.read_instance(f)
    except mrta.InstanceError as exc:  # the chosen cells may be blocked on this map
        pytest.fail(f"cells 34 and 36 should be free and close on random-32-32-20: {exc}")
    assert (inst.width, inst.height) == (32, 32)
    assert 0.15 < len(inst.blocked) / 1024 < 0.25


def test_instance_is_frozen_and_arrays_read_only(paper):
    with pytest.raises(dataclasses.FrozenInstanceError):
        paper.battery = 5  # type: ignore[misc]
    assert not paper.grid.free.flags.writeable
    assert not paper.paths.matrix.flags.writeable


def test_replace_revalidates(paper):
    with pytest.raises(mrta.InstanceError, match="battery"):
        dataclasses.replace(paper, battery=10)
    assert dataclasses.replace(paper, allow_wait=True).allow_wait


def test_robots_lower_bound_is_never_above_a_known_optimum(small):
    """The corridor needs two robots (battery 11 < 12 for one), and the bound sees it."""
    assert small["corridor-3x3"].robots_lower_bound() == 2
    assert small["open-3x3"].robots_lower_bound() == 1


def test_content_hash_ignores_file_layout(tmp_path, paper):
    f = tmp_path / "p.toml"
    f.write_text(Path(PAPER).read_text().replace("cell = 264", "cell = [15, 8]"))
    assert mrta.read_instance(f).content_hash() == paper.content_hash()


# -- caps and hostile input (issue 10) ------------------------------------------------------


def grid_toml(width: int, height: int, robots: str = "count = 1\nbattery = 10",
              top: str = "") -> dict:
    return tomllib.loads(f'{top}\n[grid]\nwidth = {width}\nheight = {height}\nblocked = [2]\n'
                         f'[depot]\ncell = 1\n[tasks]\ncells = [3]\n[robots]\n{robots}\n')


def test_a_5000_by_5000_grid_passes_the_size_cap():
    """25M cells is under the cap: the reader gets past it to the next rule (cell 2 blocked is
    checked before any array is built), while one more row of 5793 columns does not."""
    inst = tomllib.loads('[grid]\nwidth = 5000\nheight = 5000\nblocked = [1]\n[depot]\n'
                         'cell = 1\n[tasks]\ncells = [3]\n[robots]\ncount = 1\nbattery = 10\n')
    with pytest.raises(mrta.InstanceError, match="is blocked"):
        instance_from_dict(inst)
    assert 5000 * 5000 <= MAX_CELLS < 5793 * 5793
    with pytest.raises(mrta.InstanceError, match="more than the limit of 33,554,432"):
        instance_from_dict(grid_toml(5793, 5793))


def test_the_size_cap_holds_for_instances_built_in_code(paper):
    with pytest.raises(mrta.InstanceError, match="more than the limit"):
        dataclasses.replace(paper, width=2**40)


def test_a_battery_of_a_billion_is_an_instance():
    inst = instance_from_dict(grid_toml(3, 3, "count = 1\nbattery = 1000000000"))
    assert inst.battery == 10**9 and inst.robots_lower_bound() == 1


@pytest.mark.parametrize("robots,field", [
    (f"count = 1\nbattery = {MAX_STEPS + 1}", "robots.battery"),
    ("count = 1\nbattery = 1e30", "robots.battery"),  # a float: a type error, not a ValueError
    ("count = 1000000000000000000000000000000\nbattery = 10", "robots.count"),
])
def test_counts_beyond_the_cap_are_refused_with_the_rule(robots, field):
    with pytest.raises(mrta.InstanceError, match=f"{field}: "):
        instance_from_dict(grid_toml(3, 3, robots))


def test_pair_time_is_exact_for_a_service_time_near_two_to_the_62():
    """No int64 overflow: the sum is done in Python integers."""
    import numpy as np

    d = np.array([[0, 1, 2], [1, 0, 1], [2, 1, 0]], dtype=np.int64)
    assert _pair_time(d, 1, 2, 2**62) == 4 + 2**63


def test_names_with_a_slash_or_400_characters_are_valid_and_round_trip():
    for name in ("aisle/7", "x" * 400, "caf\u00e9 \u2603"):
        inst = instance_from_dict(grid_toml(3, 3, top=f"name = {name!r}".replace("'", '"')))
        assert inst.name == name
        assert instance_from_dict(tomllib.loads(inst.to_toml())) == inst


def test_a_description_with_delete_and_c1_controls_round_trips():
    """JSON leaves U+007F raw, which TOML forbids in a string: to_toml escapes it."""
    inst = instance_from_dict(grid_toml(3, 3, top='description = "a\\u007fb\\u0085c\\nd"'))
    assert inst.description == "a\x7fb\x85c\nd"
    assert instance_from_dict(tomllib.loads(inst.to_toml())) == inst


def test_an_integer_of_5000_digits_is_one_error(tmp_path):
    f = tmp_path / "digits.toml"
    f.write_text("name = 1" + "0" * 5000 + "\n")
    with pytest.raises(mrta.InstanceError, match="not valid TOML"):
        mrta.read_instance(f)


@pytest.mark.skipif(not hasattr(os, "mkfifo"), reason="no FIFOs on this system")
def test_a_fifo_is_refused_without_blocking(tmp_path):
    fifo = tmp_path / "pipe.toml"
    os.mkfifo(fifo)
    with pytest.raises(mrta.InstanceError, match="not a regular file"):
        mrta.read_instance(fifo)


def test_a_directory_is_refused(tmp_path):
    with pytest.raises(mrta.InstanceError, match="a directory"):
        mrta.read_instance(tmp_path)


def test_reading_stops_past_the_size_cap(tmp_path):
    f = tmp_path / "big.toml"
    f.write_bytes(b"#" * 1001)
    assert read_input(f, mrta.InstanceError, limit=1001) == b"#" * 1001
    with pytest.raises(mrta.InstanceError, match="larger than 1,000 bytes"):
        read_input(f, mrta.InstanceError, limit=1000)


def test_a_file_name_with_a_newline_keeps_the_error_on_one_line(tmp_path):
    with pytest.raises(mrta.InstanceError) as info:
        mrta.read_instance(tmp_path / "two\nlines.toml")
    assert "\n" not in str(info.value) and "does not exist" in str(info.value)


def test_long_values_are_cut_in_messages():
    data = grid_toml(3, 3)
    data["tasks"]["cells"] = "x" * 10_000
    with pytest.raises(mrta.InstanceError) as info:
        instance_from_dict(data)
    assert len(str(info.value)) < 200
