"""The paired comparison as papers in operations research make it (a deterministic run paired
once per instance with the other method's median over seeds, Holm's correction, the effect
with a bootstrap interval) and the performance profile (Dolan and Moré 2002), on tables small
enough to check by hand."""

from __future__ import annotations

import math

import pandas as pd
import pytest

from mrta.study import stats


def test_a_deterministic_run_is_paired_once_with_the_median_of_the_solved_seeds():
    a = {"i": {None: 100.0}, "j": {None: 50.0}, "k": {None: None}}
    b = {"i": {1: 90.0, 2: 110.0, 3: None, 4: 200.0},  # median of 90, 110, 200: 110
         "j": {1: None, 2: None},  # no seed solved: a alone solved j
         "k": {1: 70.0}}  # a found no plan on k: b alone
    row = stats.compare_pair("a", "b", a, b)
    assert (row["instances"], row["pairs"]) == (3, 1)
    assert (row["a_lower"], row["ties"], row["b_lower"]) == (1, 0, 0)
    assert (row["a_only_solved"], row["b_only_solved"]) == (1, 1)
    assert row["median_diff"] == -10.0
    assert row["effect"] == pytest.approx(-10 / 100)  # (100 - 110) / min(100, 110)
    assert row["effect_low"] is None and "effect interval: 1 pair (needs 2)" in row["note"]
    back = stats.compare_pair("b", "a", b, a)  # the same pairs, the other way round
    assert (back["pairs"], back["b_lower"], back["a_only_solved"]) == (1, 1, 1)


def test_two_seeded_methods_are_paired_on_each_common_seed():
    a = {"i": {1: 10.0, 2: 12.0, 3: 11.0}}
    b = {"i": {2: 12.0, 3: 10.0, 4: 9.0}}
    row = stats.compare_pair("a", "b", a, b)
    assert (row["pairs"], row["ties"], row["b_lower"]) == (2, 1, 1)


def test_holm_adjusts_step_down_and_leaves_missing_p_values_out_of_the_family():
    # m = 3: 0.01 * 3 = 0.03; 0.03 * 2 = 0.06; 0.04 * 1 = 0.04, raised to the running 0.06
    assert stats.holm([0.01, 0.04, 0.03, None]) == pytest.approx([0.03, 0.06, 0.06, None])
    assert stats.holm([0.5, 0.9]) == pytest.approx([1.0, 1.0])  # capped at 1
    assert stats.holm([0.02]) == [0.02]
    assert stats.holm([None, float("nan")]) == [None, None]


def table(rows: list[tuple[str, str, object, object]]) -> pd.DataFrame:
    """A compare table: (instance, method, seed, cost or None for no plan) per row."""
    return pd.DataFrame([{"instance": i, "method": m, "seed": s,
                          "status": "feasible" if c is not None else "no_solution",
                          "objective": c} for i, m, s, c in rows])


def test_pairwise_corrects_the_p_values_of_all_rows_together():
    rows = [(f"i{k}", m, s, 100.0 + {"a": 0, "b": s + k, "c": 2 * (s + k)}[m])
            for k in range(4) for m in "abc" for s in (1, 2)]
    pairs = stats.pairwise(table(rows))
    assert list(pairs.columns) == stats.PAIR_COLUMNS
    assert pairs["p_value"].notna().all()
    assert pairs["p_holm"].tolist() == pytest.approx(stats.holm(pairs["p_value"].tolist()))
    assert (pairs["p_holm"] >= pairs["p_value"]).all()


def test_the_effect_is_the_median_relative_difference_with_a_reproducible_interval():
    a = {"i": {s: 100.0 for s in range(1, 11)}}
    b = {"i": {s: 100.0 + s for s in range(1, 11)}}  # (a - b) / a = -s / 100
    row = stats.compare_pair("a", "b", a, b)
    assert row["effect"] == pytest.approx(-0.055)
    assert -0.1 <= row["effect_low"] < row["effect"] < row["effect_high"] <= -0.01
    again = stats.compare_pair("a", "b", a, b)
    assert (again["effect_low"], again["effect_high"]) == (row["effect_low"],
                                                           row["effect_high"])
    same = stats.effect_size([0.02, 0.02, 0.02])  # a degenerate sample: the interval is a point
    assert same == pytest.approx((0.02, 0.02, 0.02))
    assert stats.effect_size([]) == (None, None, None)


def test_describe_pairs_gives_holm_and_the_effect_with_its_interval():
    a = {f"i{k}": {s: 100.0 for s in range(1, 4)} for k in range(3)}
    b = {f"i{k}": {s: 100.0 + s + k for s in range(1, 4)} for k in range(3)}
    pairs = pd.DataFrame([stats.compare_pair("a", "b", a, b)], columns=stats.PAIR_COLUMNS)
    pairs["p_holm"] = stats.holm(pairs["p_value"].tolist())
    (text,) = stats.describe_pairs(pairs)
    first, second = text.split("\n")
    assert first.startswith("a vs b: 9 pairs on 3 instances; lower cost: a 9, tie 0, b 0")
    assert second.startswith("    effect -3 % (95 % CI ")
    assert "Wilcoxon p = 0.0039, Holm-adjusted 0.0039 (a lower at the 5 % level)" in second


# -- performance profiles ------------------------------------------------------------------

PROFILE = table([("i1", "A", None, 100.0), ("i1", "B", 1, 110.0), ("i1", "B", 2, 90.0),
                 ("i1", "B", 3, 120.0),  # B's median 110: A best, B 1.1
                 ("i2", "A", None, 200.0), ("i2", "B", 1, 180.0), ("i2", "B", 2, 180.0),
                 ("i2", "B", 3, None),  # B's median 180 (two of three solved): A 200 / 180
                 ("i3", "A", None, None), ("i3", "B", 1, 50.0), ("i3", "B", 2, None),
                 ("i3", "B", 3, None)])  # B solved one seed of three: not solved


def test_the_profile_takes_medians_over_seeds_and_never_counts_an_unsolved_instance():
    prof = stats.performance_profile(PROFILE)
    assert prof.methods == ["A", "B"] and prof.instances == ["i1", "i2", "i3"]
    assert prof.ratios["A"] == pytest.approx([1.0, 200 / 180, math.inf])
    assert prof.ratios["B"] == pytest.approx([1.1, 1.0, math.inf])
    assert [prof.rho("A", t) for t in (1, 1.1, 1.2, 1e9)] == pytest.approx([1 / 3, 1 / 3,
                                                                              2 / 3, 2 / 3])
    assert [prof.rho("B", t) for t in (1, 1.09, 1.1)] == pytest.approx([1 / 3, 1 / 3, 2 / 3])
    assert prof.largest_ratio() == pytest.approx(200 / 180)
    assert not prof.against_best_known


def test_the_profile_against_best_known_uses_it_where_lower():
    prof = stats.performance_profile(PROFILE, {"i1": 95.0, "i2": 500.0, "i3": 40.0})
    assert prof.ratios["A"] == pytest.approx([100 / 95, 200 / 180, math.inf])
    assert prof.ratios["B"] == pytest.approx([110 / 95, 1.0, math.inf])
    assert prof.rho("A", 1.0) == 0.0 and prof.against_best_known
