"""Which method is better, and how surely: each two methods of a results table compared on the
same instances, as papers in operations research do.

Two seeded methods are paired on (instance, seed). A deterministic method (one run per
instance, seed empty) is paired once per instance, with the other method's median cost over
its seeds on that instance (over the seeds that found a plan; where none did, the other
method counts as having found none there); two deterministic methods make one pair per
instance. A deterministic run is never counted once per seed of the other method: that would
count one observation many times over and make the test far surer than it is.

For each pair of methods: how often each has the lower cost (a tie within a relative 1e-6), the
pairs only one of them solved, the median and mean cost difference, the effect size (the median
of the relative differences ``(a - b) / min(a, b)``, a fraction: -0.02 means a is 2 % cheaper)
with a 95 % bootstrap confidence interval (scipy.stats.bootstrap, BCa, percentile where BCa
fails, a fixed seed so that the table is the same at every run; with one pair the interval is
empty and ``note`` says so; a pair where one cost is 0 and the other not has no relative
difference and is left out of the effect), and the two-sided Wilcoxon
signed-rank test on the cost differences (scipy.stats.wilcoxon; tied pairs are dropped from the
test, as in Wilcoxon's original procedure, and counted as ties). With fewer than
:data:`MIN_DIFFERING` pairs that differ the test cannot reach 5 % and the p-value is left
empty, with the reason in ``note``. The p-values of all rows of a table are then corrected
together for multiple comparisons by Holm's (1979) step-down method (``p_holm``, "A simple
sequentially rejective multiple test procedure", Scand. J. Statist. 6(2)); a difference is
called at the 5 % level on ``p_holm``.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any

from mrta.solution import SOLVED, tol
from mrta.study.results import instance_key, number

MIN_DIFFERING = 6  # with n differing pairs the smallest two-sided p is 2 / 2**n: n = 6 gives 0.031
PAIR_COLUMNS = ["method_a", "method_b", "instances", "pairs", "a_lower", "ties", "b_lower",
                "a_only_solved", "b_only_solved", "median_diff", "mean_diff", "effect",
                "effect_low", "effect_high", "wilcoxon_w", "p_value", "p_holm", "lower_cost",
                "note"]
CONFIDENCE = 0.95  # of the effect's bootstrap interval
BOOTSTRAP_RESAMPLES = 9999
BOOTSTRAP_SEED = 20240501  # fixed: the same table gives the same interval
LEVEL = 0.05  # the level at which describe_pairs calls a difference


def _runs(table: Any) -> dict[str, dict[str, dict[Any, float | None]]]:
    """method -> instance key -> seed (None for a deterministic run) -> cost (None: no
    solution). The first row of a (method, instance, seed) counts."""
    import pandas as pd

    out: dict[str, dict[str, dict[Any, float | None]]] = {}
    for r in table.to_dict("records"):
        raw = r.get("seed")
        missing = raw is None or raw == "" or (isinstance(raw, float) and math.isnan(raw))
        seed = None if missing else _seed(raw)
        obj = pd.to_numeric(r.get("objective"), errors="coerce")
        solved = r.get("status") in SOLVED and obj is not None \
            and not (isinstance(obj, float) and math.isnan(obj))
        runs = out.setdefault(str(r["method"]), {}).setdefault(instance_key(r), {})
        runs.setdefault(seed, float(obj) if solved else None)
    return out


def _seed(raw: Any) -> int:
    """A seed cell as an integer: '7' (read as text), 7, or 7.0 (pandas reads a column with
    empty cells as floats); text is read exactly, whatever its size."""
    try:
        return int(raw)
    except (TypeError, ValueError):
        return int(float(raw))


def _pairs(a: dict[Any, float | None], b: dict[Any, float | None]
           ) -> list[tuple[float | None, float | None]]:
    """The paired runs of two methods on one instance: on each common seed where both are
    seeded; once, against the other's median over its solved seeds, where one (or both) is
    deterministic (seed None)."""
    def order(s: Any) -> tuple[bool, int]:
        return (s is not None, s or 0)

    if list(a) == [None] or list(b) == [None]:
        return [(_median(a), _median(b))]
    return [(a[s], b[s]) for s in sorted(set(a) & set(b), key=order)]


def _median(runs: dict[Any, float | None]) -> float | None:
    """The median cost of a method's runs on one instance over those with a plan (None: no
    run found one)."""
    import numpy as np

    costs = [c for c in runs.values() if c is not None]
    return float(np.median(costs)) if costs else None


def holm(p_values: Sequence[float | None]) -> list[float | None]:
    """Holm's (1979) step-down adjusted p-values: the m given p-values sorted, the k-th
    smallest (k = 1..m) becomes max over j <= k of min(1, (m - j + 1) p_(j)); None stays None
    and is not counted in m."""
    given = [(p, i) for i, p in enumerate(p_values) if p is not None and not math.isnan(p)]
    out: list[float | None] = [None] * len(p_values)
    m, running = len(given), 0.0
    for j, (p, i) in enumerate(sorted(given), start=1):
        running = max(running, min(1.0, (m - j + 1) * p))
        out[i] = running
    return out


def effect_size(relative: Sequence[float]) -> tuple[float | None, float | None, float | None]:
    """The median of paired relative differences and a :data:`CONFIDENCE` bootstrap interval
    of it (scipy.stats.bootstrap, BCa, or percentile where BCa gives no finite interval);
    (median, None, None) with one value, all None with none."""
    import warnings

    import numpy as np

    x = np.asarray(relative, dtype=float)
    if not len(x):
        return None, None, None
    median = float(np.median(x))
    if len(x) < 2:
        return median, None, None
    if np.all(x == x[0]):  # every resample gives the same median
        return median, median, median
    from scipy.stats import bootstrap

    low = high = math.nan
    for method in ("BCa", "percentile"):
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")  # BCa on a degenerate sample warns, then fails
            res = bootstrap((x,), np.median, n_resamples=BOOTSTRAP_RESAMPLES,
                            confidence_level=CONFIDENCE, method=method, vectorized=True,
                            batch=1000, **_seeded())
        low, high = float(res.confidence_interval.low), float(res.confidence_interval.high)
        if math.isfinite(low) and math.isfinite(high):
            break
    return median, low, high


def _seeded() -> dict[str, Any]:
    """The fixed random generator for scipy.stats.bootstrap (``rng`` from scipy 1.15,
    ``random_state`` before)."""
    import inspect

    import numpy as np
    from scipy.stats import bootstrap

    name = "rng" if "rng" in inspect.signature(bootstrap).parameters else "random_state"
    return {name: np.random.default_rng(BOOTSTRAP_SEED)}


def compare_pair(name_a: str, name_b: str, a: dict[str, dict[Any, float | None]],
                 b: dict[str, dict[Any, float | None]]) -> dict[str, Any]:
    """One row of the pairs table: method ``a`` against ``b`` (cost differences a - b)."""
    import numpy as np

    instances = sorted(set(a) & set(b))
    diffs: list[float] = []
    relative: list[float] = []
    a_only = b_only = 0
    for inst in instances:
        for x, y in _pairs(a[inst], b[inst]):
            if x is None and y is None:
                continue
            if y is None:
                a_only += 1
            elif x is None:
                b_only += 1
            else:
                diff = x - y
                tie = abs(diff) <= tol(y)
                diffs.append(0.0 if tie else diff)
                if tie or min(x, y) > 0:  # a cost of 0 against a dearer one has no ratio
                    relative.append(0.0 if tie else diff / min(x, y))
    d = np.array(diffs, dtype=float)
    effect, low, high = effect_size(relative)
    row: dict[str, Any] = {
        "method_a": name_a, "method_b": name_b, "instances": len(instances), "pairs": len(d),
        "a_lower": int((d < 0).sum()), "ties": int((d == 0).sum()), "b_lower": int((d > 0).sum()),
        "a_only_solved": a_only, "b_only_solved": b_only,
        "median_diff": float(np.median(d)) if len(d) else None,
        "mean_diff": float(d.mean()) if len(d) else None,
        "effect": effect, "effect_low": low, "effect_high": high,
        "wilcoxon_w": None, "p_value": None, "p_holm": None, "lower_cost": "", "note": ""}
    differing = int((d != 0).sum())
    if differing:
        from scipy.stats import rankdata

        nz = d[d != 0]
        signed = float((np.sign(nz) * rankdata(np.abs(nz))).sum())
        # the method whose costs the signed ranks favour (a - b < 0: a is lower)
        row["lower_cost"] = name_a if signed < 0 else name_b if signed > 0 else ""
    if not instances:
        row["note"] = "no instance run by both"
    elif not len(d):
        row["note"] = "no pair of runs that both solved"
    elif differing == 0:
        row["note"] = f"all {len(d)} pairs tie: no difference to test"
    elif differing < MIN_DIFFERING:
        row["note"] = (f"only {differing} of {len(d)} pairs differ: too few for the test "
                       f"(needs {MIN_DIFFERING})")
    else:
        from scipy.stats import wilcoxon

        res = wilcoxon(d[d != 0], zero_method="wilcox", alternative="two-sided")
        row["wilcoxon_w"] = float(res.statistic)
        row["p_value"] = float(res.pvalue)
    if len(relative) < 2 and len(d):  # (no pair at all: the note says so already)
        why = f"effect interval: {len(relative)} pair{'' if len(relative) == 1 else 's'} " \
              "(needs 2)"
        row["note"] = f"{row['note']}; {why}" if row["note"] else why
    return row


def pairwise(table: Any, method_order: Sequence[str] | None = None) -> Any:
    """The pairs table (:data:`PAIR_COLUMNS`): each two methods of ``table`` (a results table
    of mrta compare), in the order they first appear, with Holm's adjusted p-values over all
    its rows that have a p-value."""
    import pandas as pd

    runs = _runs(table)
    names = [m for m in (method_order or list(dict.fromkeys(str(m) for m in table["method"])))
             if m in runs]
    rows = [compare_pair(a, b, runs[a], runs[b])
            for i, a in enumerate(names) for b in names[i + 1:]]
    for r, p in zip(rows, holm([r["p_value"] for r in rows]), strict=True):
        r["p_holm"] = p
    return pd.DataFrame(rows, columns=PAIR_COLUMNS)


def _given(v: Any) -> bool:
    return v is not None and not (isinstance(v, float) and math.isnan(v))


def describe_pairs(pairs: Any) -> list[str]:
    """The pairs table in words, one text per pair of methods: a line of counts and the median
    difference, then an indented line with the effect (the median relative difference
    ``(a - b) / min(a, b)``, in percent) and its interval, the Wilcoxon p and Holm's adjusted
    p, which decides the 5 % level."""
    lines = []
    for r in pairs.to_dict("records"):
        a, b = r["method_a"], r["method_b"]
        text = (f"{a} vs {b}: {r['pairs']} pairs on {r['instances']} instance"
                f"{'' if r['instances'] == 1 else 's'}; lower cost: {a} {r['a_lower']}, "
                f"tie {r['ties']}, {b} {r['b_lower']}")
        if r["a_only_solved"] or r["b_only_solved"]:
            text += (f"; solved by one only: {a} {r['a_only_solved']}, "
                     f"{b} {r['b_only_solved']}")
        median = r["median_diff"]
        if _given(median):
            text += f"; median cost {a} - {b} {median:+.4g}"
        more = []  # a second line: the effect and the test
        effect = r.get("effect")
        if _given(effect):
            low, high = r.get("effect_low"), r.get("effect_high")
            more.append(f"effect {100 * effect:+.3g} %" + (
                f" (95 % CI {100 * low:+.3g} to {100 * high:+.3g} %)"
                if _given(low) and _given(high) else ""))
        p, adjusted = r["p_value"], r.get("p_holm")
        if not _given(p):
            if r["note"]:
                more.append(f"Wilcoxon p -: {r['note']}")
        else:
            lower = r["lower_cost"]
            decides = adjusted if _given(adjusted) else p
            more.append(f"Wilcoxon p = {p:.2g}, Holm-adjusted {decides:.2g}"
                        + (f" ({lower} lower at the 5 % level)" if decides < LEVEL and lower
                           else " (no difference at the 5 % level)"))
        lines.append(text + ("\n    " + "; ".join(more) if more else ""))
    return lines


# -- performance profiles (Dolan and Moré 2002) -------------------------------------------------

PROFILE_TAUS = (1.0, 1.01, 1.05, 1.1)  # the values mrta plot profile prints


@dataclass(frozen=True)
class Profile:
    """A performance profile (Dolan and Moré 2002, "Benchmarking optimization software with
    performance profiles", Math. Program. 91): per method, its cost on each instance over the
    best cost on that instance.

    A method's cost on an instance is its median over its runs there (over seeds, for a
    stochastic method), a run without a plan counting as infinitely dear (so a method solves
    an instance where more than half its runs do); an instance it did not solve, or did not
    run, has the ratio ``math.inf``, within no tau. The best cost of an instance is the lowest
    of the methods' costs, or the reference's best known cost where that is lower
    (``against_best_known``: a reference was given). A best of 0 gives the ratio 1 to a cost of
    0 and ``inf`` to any other.
    """

    methods: list[str]
    instances: list[str]  # instance keys (content hashes, or names in tables without them)
    ratios: dict[str, list[float]]  # method -> its ratio on each of ``instances``, in order
    against_best_known: bool

    def rho(self, method: str, tau: float) -> float:
        """The share of instances (0 to 1) on which ``method``'s ratio is at most ``tau``."""
        if not self.instances:
            return 0.0
        return sum(r <= tau * (1 + 1e-9) for r in self.ratios[method]) / len(self.instances)

    def largest_ratio(self) -> float:
        """The largest finite ratio of any method (1 where none is finite or above 1)."""
        finite = [r for rs in self.ratios.values() for r in rs if math.isfinite(r)]
        return max([1.0, *finite])


def performance_profile(table: Any, best_known: Mapping[str, float] | None = None) -> Profile:
    """The :class:`Profile` of a results table (``instance``, ``method``, ``status``,
    ``objective``, and ``instance_hash`` where it has one); ``best_known`` is {instance name:
    best known cost} from a reference table."""
    import numpy as np

    costs: dict[str, dict[str, list[float]]] = {}
    names: dict[str, str] = {}
    for r in table.to_dict("records"):
        key = instance_key(r)
        names.setdefault(key, str(r["instance"]))
        obj = number(r.get("objective"))
        cost = obj if r.get("status") in SOLVED and obj is not None else math.inf
        costs.setdefault(str(r["method"]), {}).setdefault(key, []).append(cost)
    meths = list(costs)
    instances = list(names)
    median = {m: {k: float(np.median(c)) for k, c in costs[m].items()} for m in meths}
    ratios: dict[str, list[float]] = {m: [] for m in meths}
    for k in instances:
        best = min(median[m].get(k, math.inf) for m in meths)
        if best_known and names[k] in best_known:
            best = min(best, best_known[names[k]])
        for m in meths:
            c = median[m].get(k, math.inf)
            if not math.isfinite(c) or not math.isfinite(best):
                ratios[m].append(math.inf)
            elif best <= 0:
                ratios[m].append(1.0 if abs(c - best) <= tol(best) else math.inf)
            else:
                ratios[m].append(max(1.0, c / best))
    return Profile(meths, instances, ratios, best_known is not None)
