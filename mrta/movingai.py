"""MovingAI benchmark files (Stern et al., SoCS 2019): ``.map`` grids (four header lines, then
``height`` rows of ``width`` characters) and ``.scen`` scenarios (start/goal pairs on a map).

Both readers check sizes before building anything, and every failure is one
:class:`~mrta.errors.InstanceError` naming the file, the line and the rule.
"""

from __future__ import annotations

import re
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from mrta.errors import MAX_CELLS, InstanceError, read_input, show

FREE_CHARS = frozenset(".GS")
# ASCII digits only: str.isdigit() accepts '³' and '٣', which int() then refuses or reads.
_NATURAL = re.compile(r"[0-9]{1,18}")
_DECIMAL = re.compile(r"[0-9]{1,18}(\.[0-9]{0,18})?")


def _text(path: Path, field: str, what: str) -> str:
    def fail(reason: str) -> InstanceError:
        return InstanceError(f"{what} {str(path)!r}: {reason}", field=field)

    raw = read_input(path, fail)
    try:
        return raw.decode("utf-8")
    except UnicodeDecodeError:
        raise fail("not a UTF-8 text file") from None


def _lines(text: str) -> list[str]:
    # Only '\n' ends a line (with an optional '\r'): str.splitlines() would also split rows at
    # '\x0c', '\x1c' or '\u2028', characters a map row may hold (they are blocked cells).
    lines = [line.removesuffix("\r") for line in text.split("\n")]
    while lines and lines[-1] == "":
        lines.pop()
    return lines


def check_size(width: int, height: int, field: str, where: str = "") -> None:
    """Refuse a grid of more than ``MAX_CELLS`` cells before any array is built."""
    cells = width * height
    if cells > MAX_CELLS:
        count = f"{cells:,}" if cells < 10**40 else show(cells)
        raise InstanceError(f"{where}a {show(width)} x {show(height)} grid has {count} cells, "
                            f"more than the limit of {MAX_CELLS:,}", field=field)


def free_mask(rows: list[str], free_chars: frozenset[str] = FREE_CHARS) -> np.ndarray:
    """The bool mask (one row per string) of the characters in ``free_chars``; rows of equal
    length. Vectorised: a character per cell as one uint32 code point, not a Python bool."""
    h, w = len(rows), len(rows[0])
    text = "".join(rows)
    codes = np.frombuffer(text.encode("utf-32-le"), dtype="<u4")
    free = np.isin(codes, np.array([ord(c) for c in free_chars], dtype="<u4"))
    return free.reshape(h, w)


def read_map(path: str | Path, *, field: str = "grid.map") -> np.ndarray:
    """The free-cell mask (bool, shape (height, width)) of a MovingAI map.

    ``.``, ``G`` and ``S`` are free; every other character is blocked.
    """
    path = Path(path)
    name = f"map file {str(path)!r}"
    lines = _lines(_text(path, field, "map file"))
    header: dict[str, str] = {}
    i = 0
    while i < len(lines) and lines[i].strip() != "map":
        parts = lines[i].split()
        if len(parts) != 2:
            raise InstanceError(
                f"{name}, line {i + 1}: expected a header line 'type octile', 'height H', "
                f"'width W' or 'map', got {_cut(lines[i])}", field=field)
        header[parts[0]] = parts[1]
        i += 1
    if i == len(lines):
        raise InstanceError(f"{name}: no 'map' line ends the header", field=field)
    for key in ("height", "width"):
        value = header.get(key)
        if value is None or not _NATURAL.fullmatch(value) or int(value) <= 0:
            raise InstanceError(
                f"{name}: header needs '{key} N' with N a positive integer (ASCII digits), got "
                f"{'nothing' if value is None else _cut(value)}", field=field)
    h, w = int(header["height"]), int(header["width"])
    check_size(w, h, field, f"{name}: header says ")
    rows = lines[i + 1 :]
    if len(rows) != h:
        raise InstanceError(f"{name}: header says height {h} but {len(rows)} rows follow",
                            field=field)
    for k, row in enumerate(rows):
        if len(row) != w:
            raise InstanceError(f"{name}: header says width {w} but row {k} has {len(row)} "
                                "characters", field=field)
    return free_mask(rows)


@dataclass(frozen=True, slots=True)
class ScenarioRow:
    """One line of a ``.scen`` file; ``x`` is the column, ``y`` the row (0-based)."""

    line: int  # 1-based line number in the file
    bucket: int
    map: str
    width: int
    height: int
    start_x: int
    start_y: int
    goal_x: int
    goal_y: int
    optimal_length: float


def read_scen(path: str | Path, *, field: str = "--scen") -> list[ScenarioRow]:
    """The rows of a MovingAI scenario: ``version 1``, then one tab-separated line per pair:
    bucket, map, width, height, start x, start y, goal x, goal y, optimal octile length."""
    path = Path(path)
    name = f"scenario file {str(path)!r}"
    lines = _lines(_text(path, field, "scenario file"))
    if not lines or not re.fullmatch(r"version\s+[0-9]+(\.[0-9]+)?", lines[0].strip()):
        raise InstanceError(f"{name}, line 1: expected 'version 1', got "
                            f"{_cut(lines[0]) if lines else 'an empty file'}", field=field)
    rows = []
    for n, line in enumerate(lines[1:], start=2):
        if not line.strip():
            continue
        parts = line.split("\t")
        if len(parts) != 9:
            parts = line.split()  # some copies use spaces; then a map name has none
        if len(parts) != 9:
            raise InstanceError(
                f"{name}, line {n}: expected 9 tab-separated columns (bucket, map, width, "
                f"height, start x, start y, goal x, goal y, optimal length), got {len(parts)}",
                field=field)
        ints = []
        for col, text in zip(("bucket", "width", "height", "start x", "start y", "goal x",
                              "goal y"), (parts[0], *parts[2:8]), strict=True):
            if not _NATURAL.fullmatch(text.strip()):
                raise InstanceError(f"{name}, line {n}: {col} must be a non-negative integer "
                                    f"(ASCII digits), got {_cut(text)}", field=field)
            ints.append(int(text))
        if not _DECIMAL.fullmatch(parts[8].strip()):
            raise InstanceError(f"{name}, line {n}: optimal length must be a non-negative "
                                f"number, got {_cut(parts[8])}", field=field)
        bucket, w, h, sx, sy, gx, gy = ints
        rows.append(ScenarioRow(n, bucket, parts[1].strip(), w, h, sx, sy, gx, gy,
                                float(parts[8])))
    if not rows:
        raise InstanceError(f"{name}: no start/goal rows after the version line", field=field)
    return rows


def _cut(text: str, limit: int = 40) -> str:
    return repr(text if len(text) <= limit else text[: limit - 3] + "...")
