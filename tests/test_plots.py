"""Figures from result tables: gaps from --reference when the table has no bound, zero gaps
drawn and written, the spread of several instances per size, the optimum in convergence."""

from __future__ import annotations

import json
import subprocess
import sys

import matplotlib
import pandas as pd
import pytest
from conftest import ROOT

from mrta.errors import MrtaError
from mrta.study import plots, results

matplotlib.use("Agg")
OPTIMA = ROOT / "instances" / "optima.csv"


def table(rows: list[tuple[str, str, object, float, int]]) -> pd.DataFrame:
    """A compare table: (instance, method, seed, objective, tasks) per row, no bounds."""
    return pd.DataFrame([{"instance": i, "method": m, "seed": s, "status": "feasible",
                          "objective": o, "bound": None, "gap": None, "runtime_s": 0.1 * (1 + k),
                          "tasks": t, "instance_hash": i + "-h"}
                         for k, (i, m, s, o, t) in enumerate(rows)])


GA_ONLY = table([("detour-4x4", "ga", 1, 141.0, 3), ("detour-4x4", "ga", 2, 140.0, 3),
                 ("open-3x3", "ga", 1, 70.0, 1), ("open-3x3", "hga", 1, 70.0, 1)])


def test_gaps_come_from_the_reference_when_the_table_has_no_bound():
    assert results.with_gaps(GA_ONLY, None)["gap"].isna().all()
    t = results.with_gaps(GA_ONLY, results.read_reference(OPTIMA))
    assert list(t["best_bound"]) == [140.0, 140.0, 70.0, 70.0]
    assert t["gap"].tolist() == pytest.approx([1 / 141, 0.0, 0.0, 0.0])


def test_a_reference_above_a_checked_cost_is_refused():
    with pytest.raises(MrtaError, match="above the cost 70 of a checked plan"):
        results.with_gaps(GA_ONLY, {"open-3x3": 75.0})


def test_the_gap_figure_writes_every_zero_gap_and_says_when_no_bound_is_known(tmp_path,
                                                                             monkeypatch):
    import matplotlib.pyplot as plt

    seen = {}
    monkeypatch.setattr(plt, "close", lambda fig: seen.setdefault("fig", fig))
    t = results.with_gaps(GA_ONLY, results.read_reference(OPTIMA))
    assert plots.gaps(t, tmp_path / "g.png") == []
    texts = [x.get_text() for x in seen["fig"].axes[0].texts]
    assert texts.count("0") == 2 and "0.35" in texts  # open-3x3 ga and hga; detour mean
    seen.clear()
    notes = plots.gaps(results.with_gaps(GA_ONLY, None), tmp_path / "n.png")
    assert notes and "--reference" in notes[0]
    assert [x.get_text() for x in seen["fig"].axes[0].texts].count("no bound") == 3


def test_scaling_uses_integer_task_ticks_and_draws_the_spread_of_several_instances(tmp_path,
                                                                                   monkeypatch):
    import matplotlib.pyplot as plt

    seen = {}
    monkeypatch.setattr(plt, "close", lambda fig: seen.setdefault("fig", fig))
    rows = [(f"g{t}-{i}", m, s, 100.0 + i + (m == "ga") * s, t) for t in (4, 6, 9)
            for i in range(3) for m in ("ga", "hga") for s in (1, 2)]
    t = results.with_gaps(table(rows), {f"g{t}-{i}": 100.0 + i for t in (4, 6, 9)
                                      for i in range(3)})
    plots.scaling(t, tmp_path / "s.png")
    left, right = seen["fig"].axes[:2]
    assert list(left.get_xticks()) == [4, 6, 9] and list(right.get_xticks()) == [4, 6, 9]
    assert "instances per size: 4: 3, 6: 3, 9: 3" in left.get_xlabel()
    assert len(right.collections) >= 2  # a min-max band per method
    xs = {tuple(line.get_xdata()) for line in right.lines if len(line.get_xdata()) == 3}
    assert len(xs) == 2  # the two methods are set apart on the task axis


def test_convergence_draws_the_reference_optimum(tmp_path, monkeypatch):
    import matplotlib.pyplot as plt

    seen = {}
    monkeypatch.setattr(plt, "close", lambda fig: seen.setdefault("fig", fig))
    runs = pd.DataFrame([{"instance": "open-3x3", "method": "ga", "seed": s, "status": "feasible",
                          "objective": h[-1], "bound": None, "history": json.dumps(h),
                          "history_mean": json.dumps([x + 5 for x in h])}
                         for s, h in ((1, [80.0, 74.0, 70.0]), (2, [90.0, 75.0, 72.0]))])
    plots.convergence(runs, tmp_path / "c.png", results.read_reference(OPTIMA))
    labels = [t.get_text() for t in seen["fig"].axes[0].get_legend().get_texts()]
    assert "optimum 70; 1 of 2 runs reach it" in labels


def test_plot_commands_take_reference_and_read_optima_csv_as_it_is(tmp_path):
    GA_ONLY.to_csv(tmp_path / "r.csv", index=False)
    for figure in ("gaps", "scaling"):
        out = subprocess.run([sys.executable, "-m", "mrta", "plot", figure, str(tmp_path / "r.csv"),
                              "--reference", str(OPTIMA), "--out", str(tmp_path / f"{figure}.png")],
                             capture_output=True, text=True, timeout=120)
        assert out.returncode == 0, out.stderr
        assert "note:" not in out.stderr
        assert (tmp_path / f"{figure}.png").read_bytes()[:4] == b"\x89PNG"
