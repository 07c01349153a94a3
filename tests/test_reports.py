"""The committed small-instance report regenerates: the same rows, up to run-time columns."""

from __future__ import annotations

import csv
from pathlib import Path

import pytest
from conftest import ROOT, SMALL

from mrta.study import harness

COMMITTED = ROOT / "reports" / "small" / "results.csv"
IGNORE = set(harness.RUNTIME_COLUMNS)


def rows(path: Path) -> dict[str, dict[str, str]]:
    with open(path, newline="") as f:
        return {r["key"]: {k: v for k, v in r.items() if k not in IGNORE}
                for r in csv.DictReader(f)}


@pytest.mark.skipif(not COMMITTED.exists(), reason="reports/small/results.csv not committed")
def test_small_report_regenerates(tmp_path):
    """Exactly the compare command of reports/make.sh, into a fresh folder."""
    out = tmp_path / "results.csv"
    harness.compare(SMALL, ["milp", "exact", "ga", "hga"], list(range(1, 11)), out,
                    progress=False)
    assert rows(out) == rows(COMMITTED)
