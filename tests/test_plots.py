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


# -- performance profile and primal gap over time ------------------------------------------

PROFILED = pd.DataFrame([{"instance": i, "method": m, "seed": s, "status": "feasible",
                          "objective": c, "runtime_s": 1.0, "time_limit": 4.0,
                          "progress": p}
                         for i, m, s, c, p in (
                             ("a", "exact", None, 100.0, "1:120;2:100"),
                             ("a", "hga", 1, 104.0, "0.5:104"),
                             ("a", "hga", 2, 100.0, "0.5:110;1:100"),
                             ("b", "exact", None, 50.0, "3:50"),
                             ("b", "hga", 1, 50.5, "0.25:50.5"))])


def test_the_profile_figure_is_steps_on_a_log2_axis_and_says_against_what(tmp_path,
                                                                         monkeypatch):
    import matplotlib.pyplot as plt

    from mrta.study import stats

    seen = {}
    monkeypatch.setattr(plt, "close", lambda fig: seen.setdefault("fig", fig))
    prof = stats.performance_profile(PROFILED)  # hga: median 102 on a, 50.5 on b
    plots.profile(prof, tmp_path / "p.png")
    ax = seen["fig"].axes[0]
    assert ax.get_xscale() == "log" and ax.get_xlim() == pytest.approx((1, 1.05 * 1.02))
    assert "against best known" not in ax.get_title() and "median over seeds" in ax.get_title()
    hga = next(line for line in ax.lines if line.get_label() == "hga")
    assert list(hga.get_ydata()) == pytest.approx([0, 0.5, 1.0, 1.0])  # at 1, 1.01, 1.02, top
    seen.clear()
    plots.profile(stats.performance_profile(PROFILED, {"a": 90.0}), tmp_path / "q.png")
    assert "against best known" in seen["fig"].axes[0].get_title()


def test_plot_profile_prints_rho_at_the_usual_taus_and_plot_integral_draws(tmp_path):
    PROFILED.to_csv(tmp_path / "r.csv", index=False)
    out = subprocess.run([sys.executable, "-m", "mrta", "plot", "profile", str(tmp_path / "r.csv"),
                          "--out", str(tmp_path / "p.png")], capture_output=True, text=True,
                         timeout=120)
    assert out.returncode == 0, out.stderr
    head, exact, hga = out.stdout.splitlines()
    assert "tau=1.01" in head and "of 2 instances" in head
    assert exact.split() == ["exact", "100.0", "100.0", "100.0", "100.0"]
    assert hga.split() == ["hga", "0.0", "50.0", "100.0", "100.0"]  # 1.02 on a, 1.01 on b
    out = subprocess.run([sys.executable, "-m", "mrta", "plot", "integral",
                          str(tmp_path / "r.csv"), "--reference", str(OPTIMA), "--out",
                          str(tmp_path / "i.png")], capture_output=True, text=True, timeout=120)
    assert out.returncode == 0, out.stderr
    assert (tmp_path / "i.png").read_bytes()[:4] == b"\x89PNG"


def test_the_integral_figure_draws_the_median_gap_and_gives_each_methods_mean_integral(
        tmp_path, monkeypatch):
    import matplotlib.pyplot as plt

    seen = {}
    monkeypatch.setattr(plt, "close", lambda fig: seen.setdefault("fig", fig))
    means = plots.integral(PROFILED, tmp_path / "i.png")
    # best known: a 100, b 50. exact: a 1 + 1 * (20 / 120), b 3; hga: a 0.5 + 3.5 * (4 / 104),
    # a 0.5 + 0.5 * (10 / 110), b 0.25 + 3.75 * (0.5 / 50.5)
    assert means["exact"] == pytest.approx((1 + 20 / 120 + 3) / 2)
    assert means["hga"] == pytest.approx((0.5 + 3.5 * 4 / 104 + 0.5 + 0.5 * 10 / 110
                                          + 0.25 + 3.75 * 0.5 / 50.5) / 3)
    ax = seen["fig"].axes[0]
    assert ax.get_xlim() == (0.0, 4.0) and "median" in ax.get_title()
    labels = [t.get_text() for t in ax.get_legend().get_texts()]
    assert labels[0] == f"exact: 2 runs, mean integral {means['exact']:.3g} s"


@pytest.mark.parametrize(("progress", "message"), [
    (None, "no progress column"), ("", "no run has progress to draw")])
def test_plot_integral_refuses_a_table_without_progress_in_one_line(tmp_path, progress,
                                                                      message):
    t = PROFILED.drop(columns=["progress"])
    if progress is not None:
        t["progress"] = progress
    t.to_csv(tmp_path / "r.csv", index=False)
    out = subprocess.run([sys.executable, "-m", "mrta", "plot", "integral", str(tmp_path / "r.csv"),
                          "--out", str(tmp_path / "i.png")], capture_output=True, text=True,
                         timeout=120)
    assert out.returncode == 2 and len(out.stderr.strip().splitlines()) == 1, out.stderr
    assert message in out.stderr and not (tmp_path / "i.png").exists()
