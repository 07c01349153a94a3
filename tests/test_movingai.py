"""The MovingAI readers: .map grids and .scen scenarios; every malformed file is one error
naming the file, the line and the rule, and sizes are checked before anything is built."""

from __future__ import annotations

import os

import pytest
from conftest import shared_map

import mrta
from mrta.movingai import read_map, read_scen

HEADER = "type octile\nheight {h}\nwidth {w}\nmap\n"


def write(tmp_path, name: str, text: str | bytes):
    f = tmp_path / name
    if isinstance(text, bytes):
        f.write_bytes(text)
    else:
        f.write_text(text, encoding="utf-8")
    return f


def test_free_characters_are_dot_g_and_s(tmp_path):
    free = read_map(write(tmp_path, "m.map", HEADER.format(h=2, w=4) + ".GS@\nTOW.\n"))
    assert free.tolist() == [[True, True, True, False], [False, False, False, True]]


def test_crlf_lines_and_trailing_blank_lines_are_accepted(tmp_path):
    text = HEADER.format(h=2, w=2).replace("\n", "\r\n") + "..\r\n.@\r\n\r\n"
    assert read_map(write(tmp_path, "m.map", text)).sum() == 3


def test_only_a_newline_ends_a_row(tmp_path):
    """A form feed or U+2028 in a row is a blocked character, not a line break (splitlines
    would split there and report a wrong height)."""
    free = read_map(write(tmp_path, "m.map", HEADER.format(h=1, w=4) + ".\x0c\u2028.\n"))
    assert free.tolist() == [[True, False, False, True]]


@pytest.mark.parametrize("header,words", [
    ("type octile\nheight ³\nwidth 4\nmap\n", "height N' with N a positive integer (ASCII"),
    ("type octile\nheight ٣\nwidth 4\nmap\n", "(ASCII digits), got '٣'"),
    ("type octile\nheight 0\nwidth 4\nmap\n", "positive integer"),
    ("type octile\nheight 1" + "0" * 30 + "\nwidth 4\nmap\n", "positive integer"),
    ("type octile\nwidth 4\nmap\n", "got nothing"),
    ("type octile\nheight 100000\nwidth 100000\nmap\n", "10,000,000,000 cells, more than"),
    ("type octile\nheight 3\n", "no 'map' line"),
    ("type octile extra\nheight 3\nwidth 3\nmap\n", "line 1: expected a header line"),
])
def test_a_bad_header_is_one_error(tmp_path, header, words):
    f = write(tmp_path, "m.map", header + ("....\n" * 3 if header.endswith("map\n") else ""))
    with pytest.raises(mrta.InstanceError) as info:
        read_map(f)
    assert words in str(info.value) and "m.map" in str(info.value)
    assert "\n" not in str(info.value)


def test_a_row_of_the_wrong_width_is_one_error(tmp_path):
    with pytest.raises(mrta.InstanceError, match="row 1 has 3 characters"):
        read_map(write(tmp_path, "m.map", HEADER.format(h=2, w=4) + "....\n...\n"))


@pytest.mark.parametrize("path,words", [("/dev/zero", "not a regular file"),
                                        ("/nonexistent/m.map", "does not exist")])
def test_a_device_or_missing_map_is_refused_without_reading(path, words):
    with pytest.raises(mrta.InstanceError, match=words):
        read_map(path)


def test_a_map_that_is_not_utf8_is_one_error(tmp_path):
    with pytest.raises(mrta.InstanceError, match="not a UTF-8 text file"):
        read_map(write(tmp_path, "m.map", b"type octile\nheight 1\nwidth 1\nmap\n\xff\n"))


@pytest.mark.skipif(not hasattr(os, "mkfifo"), reason="no FIFOs on this system")
def test_a_fifo_map_is_refused_without_blocking(tmp_path):
    os.mkfifo(tmp_path / "m.map")
    with pytest.raises(mrta.InstanceError, match="not a regular file"):
        read_map(tmp_path / "m.map")


def test_the_benchmark_maps_read_with_their_documented_sizes():
    for name, (w, h, free) in {"warehouse-20-40-10-2-2.map": (340, 164, 38_756),
                               "orz900d.map": (1491, 656, 96_603)}.items():
        grid = read_map(shared_map(name))
        assert grid.shape == (h, w) and int(grid.sum()) == free


# -- scenarios -----------------------------------------------------------------------------

ROW = "{b}\tm.map\t{w}\t{h}\t{sx}\t{sy}\t{gx}\t{gy}\t{d}\n"


def test_scenario_rows_read_x_as_the_column_and_y_as_the_row(tmp_path):
    f = write(tmp_path, "s.scen", "version 1\n" + ROW.format(b=0, w=4, h=3, sx=1, sy=2, gx=3,
                                                             gy=0, d="3.5"))
    (row,) = read_scen(f)
    assert (row.start_x, row.start_y, row.goal_x, row.goal_y) == (1, 2, 3, 0)
    assert (row.width, row.height, row.map, row.line, row.optimal_length) == (4, 3, "m.map", 2,
                                                                              3.5)


def test_the_shared_scenario_has_461_rows():
    rows = read_scen(shared_map("random-32-32-10-random-1.scen"))
    assert len(rows) == 461
    assert (rows[0].start_x, rows[0].start_y, rows[0].goal_x, rows[0].goal_y) == (11, 6, 7, 18)


@pytest.mark.parametrize("text,words", [
    ("", "expected 'version 1', got an empty file"),
    ("version one\n", "line 1: expected 'version 1'"),
    ("version 1\n", "no start/goal rows"),
    ("version 1\n0\tm.map\t4\t3\t1\t2\t3\n", "line 2: expected 9 tab-separated columns"),
    ("version 1\n0\tm.map\t4\t3\t1\t²\t3\t0\t1\n", "start y must be a non-negative integer"),
    ("version 1\n0\tm.map\t4\t3\t-1\t2\t3\t0\t1\n", "start x must be a non-negative integer"),
    ("version 1\n0\tm.map\t4\t3\t1\t2\t3\t0\tfar\n", "optimal length must be"),
])
def test_a_malformed_scenario_is_one_error(tmp_path, text, words):
    with pytest.raises(mrta.InstanceError) as info:
        read_scen(write(tmp_path, "s.scen", text))
    assert words in str(info.value) and "s.scen" in str(info.value)
    assert str(info.value).startswith("--scen: ")
