"""The committed small-instance report regenerates: the same rows, up to run-time columns."""

from __future__ import annotations

import csv
from pathlib import Path

import pytest
from conftest import ROOT, SMALL

from mrta.study import harness

COMMITTED = ROOT / "reports" / "small" / "results.csv"
# run-time columns, and bks_gap: it is against the cheapest plan in the table, which the
# committed table's seeds 3-10 may hold
IGNORE = set(harness.RUNTIME_COLUMNS) | {"bks_gap"}


def rows(path: Path) -> dict[str, dict[str, str]]:
    with open(path, newline="") as f:
        return {r["key"]: {k: v for k, v in r.items() if k not in IGNORE}
                for r in csv.DictReader(f)}


@pytest.mark.skipif(not COMMITTED.exists(), reason="reports/small/results.csv not committed")
def test_small_report_regenerates(tmp_path):
    """The compare command of reports/make.sh, into a fresh folder, with the first two of its
    ten seeds (the GAs' runs are independent per seed; the other eight are make.sh's to
    check): every row it writes is the committed row of the same key."""
    out = tmp_path / "results.csv"
    harness.compare(SMALL, ["milp", "exact", "ga", "hga"], [1, 2], out, progress=False)
    now, committed = rows(out), rows(COMMITTED)
    assert len(now) == len(SMALL) * (2 + 2 * 2)
    assert now == {key: committed.get(key) for key in now}
