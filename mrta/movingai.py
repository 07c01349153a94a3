"""MovingAI ``.map`` files: four header lines, then ``height`` rows of ``width`` characters."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from mrta.errors import InstanceError

FREE_CHARS = frozenset(".GS")


def read_map(path: str | Path, *, field: str = "grid.map") -> np.ndarray:
    """The free-cell mask (bool, shape (height, width)) of a MovingAI map.

    ``.``, ``G`` and ``S`` are free; every other character is blocked.
    """
    path = Path(path)
    try:
        text = path.read_text(encoding="utf-8")
    except FileNotFoundError:
        raise InstanceError(f"map file {str(path)!r} does not exist", field=field) from None
    except (OSError, UnicodeDecodeError) as exc:
        raise InstanceError(f"map file {str(path)!r} cannot be read: {exc}", field=field) from None
    lines = text.splitlines()
    header: dict[str, str] = {}
    i = 0
    while i < len(lines) and lines[i].strip() != "map":
        parts = lines[i].split()
        if len(parts) != 2:
            raise InstanceError(
                f"map file {str(path)!r}, line {i + 1}: expected a header line "
                f"'type octile', 'height H', 'width W' or 'map', got {lines[i]!r}", field=field)
        header[parts[0]] = parts[1]
        i += 1
    if i == len(lines):
        raise InstanceError(f"map file {str(path)!r}: no 'map' line ends the header", field=field)
    for key in ("height", "width"):
        value = header.get(key)
        if value is None or not value.isdigit() or int(value) <= 0:
            raise InstanceError(
                f"map file {str(path)!r}: header needs '{key} N' with N a positive integer",
                field=field)
    h, w = int(header["height"]), int(header["width"])
    rows = [r.rstrip("\r") for r in lines[i + 1 :]]
    while rows and rows[-1] == "":
        rows.pop()
    if len(rows) != h:
        raise InstanceError(
            f"map file {str(path)!r}: header says height {h} but {len(rows)} rows follow",
            field=field)
    for k, row in enumerate(rows):
        if len(row) != w:
            raise InstanceError(
                f"map file {str(path)!r}: header says width {w} but row {k} has {len(row)} "
                "characters", field=field)
    return np.array([[ch in FREE_CHARS for ch in row] for row in rows], dtype=bool)
