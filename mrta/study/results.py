"""Result tables read and summed up: the columns of a sweep's CSV, what a row of it may hold,
which instance a row is, the best proven bound per instance (rows, optima and a reference
table), gaps, the best known cost per instance and the gap to it, each run's progress and its
primal integral (Berthold 2013), and the summary per (instance, method). The harness writes
these tables; statistics and plots read them.

An instance is its content (``instance_hash``), not its name: two instances of one name with
different content (an edited file, or two files naming their instance alike) are summed up and
drawn apart, each labelled ``name [hash8]`` (:func:`instance_labels`); a name with one content
keeps its plain name. A reference table (``--reference``) is matched by name, so its bound
applies to every content of that name, and one above a checked plan's cost is refused
(:func:`check_reference`).
"""

from __future__ import annotations

import math
import re
from collections.abc import Callable, Mapping, Sequence
from pathlib import Path
from typing import Any

from mrta.errors import MrtaError, display_path, read_input, show
from mrta.solution import SOLVED, Status, tol

COLUMNS = ["instance", "method", "seed", "status", "objective", "bound", "gap", "robots_used",
           "distance", "collisions", "runtime_s", "proof",
           # against the best known cost of the instance (:func:`best_known_costs`)
           "bks_gap", "primal_integral",
           # the instance: its size, for scaling plots, and its collision mode (SPEC §2)
           "tasks", "free_cells", "robots_available", "collision_mode",
           # method-specific
           "variables", "constraints", "build_s", "compile_s", "solve_s", "nodes",
           "generations", "best_generation", "iterations", "milp_calls",
           # bookkeeping
           "time_limit", "params", "instance_hash", "key", "solution_file", "message",
           # the run's incumbents over time (:func:`progress_text`), last: it is the longest
           "progress"]
# The columns a results table must have to be one (older tables may lack the others).
REQUIRED_COLUMNS = ["instance", "method", "status", "objective", "key"]
# Columns whose cells are numbers (or empty); ``seed`` is an integer >= 0 (or empty).
NUMBER_COLUMNS = ["objective", "bound", "gap", "robots_used", "distance", "collisions",
                  "runtime_s", "bks_gap", "primal_integral", "tasks", "free_cells",
                  "robots_available", "variables", "constraints", "build_s", "compile_s",
                  "solve_s", "nodes", "generations", "best_generation", "iterations",
                  "milp_calls", "time_limit"]
STATUSES = tuple(str(s) for s in Status)
# A number as str(int) or repr(float) writes it (so also as pandas reads it back): ASCII only,
# no spaces or underscores, which float() would take but a CSV reader may not.
NUMBER_TEXT = re.compile(r"[+-]?(?:(?:[0-9]+\.?[0-9]*|\.[0-9]+)(?:[eE][+-]?[0-9]+)?|inf|nan)",
                         re.IGNORECASE)
SEED_TEXT = re.compile(r"[0-9]+")
SUMMARY_COLUMNS = ["instance", "method", "collision_mode", "runs", "solved", "optimal_hit_rate",
                   "best_bound", "mean_cost", "min_cost", "max_cost", "std_cost", "mean_gap",
                   "min_gap", "max_gap", "std_gap", "mean_bks_gap", "mean_runtime_s",
                   "mean_primal_integral"]
# A run's progress cell keeps at most this many (time, cost) points (:func:`thin_progress`).
MAX_PROGRESS_POINTS = 200


def row_problem(row: Mapping[str, str]) -> str | None:
    """What is wrong with one row of a results table as read from its CSV (every cell a
    string), in words, or None when it is a row mrta could have written: a key, an instance and
    a method; a status among :class:`~mrta.solution.Status`; a number as Python writes one (or
    nothing) where a number belongs, and a finite cost where the status says a plan was
    found."""
    for c in ("key", "instance", "method"):
        if c in row and not row[c]:
            return f"{c} is empty"
    status = row.get("status", "")
    if status not in STATUSES:
        return f"status {show(status)} is not one of {', '.join(STATUSES)}"
    seed = row.get("seed", "")
    if seed and not SEED_TEXT.fullmatch(seed):
        return f"seed {show(seed)} is not an integer >= 0"
    for c in NUMBER_COLUMNS:
        text = row.get(c, "")
        if text and not NUMBER_TEXT.fullmatch(text):
            return f"{c} {show(text)} is not a number"
    if status in SOLVED and number(row.get("objective")) is None:
        return (f"status {status!r} says a plan was found, but objective "
                f"{show(row.get('objective', ''))} is not a finite number")
    progress = row.get("progress", "")
    if progress:
        try:
            read_progress(progress)
        except ValueError as exc:
            return f"progress {show(progress)}: {exc}"
    return None


# -- progress and the primal integral (Berthold 2013) -------------------------------------------


def short_number(x: float) -> str:
    """A float as ``repr`` writes it, without a trailing ``.0``: 1200.0 -> '1200', 0.41 ->
    '0.41' (what a CSV cell and :data:`NUMBER_TEXT` take)."""
    text = repr(float(x))
    return text[:-2] if text.endswith(".0") else text


def thin_progress(points: Sequence[tuple[float, float]],
                  limit: int = MAX_PROGRESS_POINTS) -> list[tuple[float, float]]:
    """At most ``limit`` (>= 2) of ``points``: the first, the last, and evenly spaced ones
    between. A dropped point is a later improvement, so the incumbent of the thinned steps is
    never below the run's: a primal integral read from them is at least the run's own."""
    if len(points) <= limit:
        return list(points)
    n = len(points)
    keep = sorted({round(i * (n - 1) / (limit - 1)) for i in range(limit)})
    return [points[i] for i in keep]


def progress_text(points: Sequence[tuple[float, float]]) -> str:
    """A run's ``progress`` cell: ``time:cost`` points joined by ``;``, e.g.
    ``0.41:1234.5;2.3:1200``. Time is seconds since the run started, rounded to 3 decimals;
    cost is the incumbent's (:func:`short_number`). At most :data:`MAX_PROGRESS_POINTS`
    (:func:`thin_progress`)."""
    return ";".join(f"{short_number(round(t, 3))}:{short_number(c)}"
                    for t, c in thin_progress(points))


def read_progress(text: str) -> list[tuple[float, float]]:
    """The (time s, cost) points of a ``progress`` cell (:func:`progress_text`); raises
    ValueError, saying why, for a cell mrta could not have written."""
    points: list[tuple[float, float]] = []
    if not text:
        return points
    for k, part in enumerate(text.split(";"), start=1):
        t, sep, c = part.partition(":")
        if not sep or not NUMBER_TEXT.fullmatch(t) or not NUMBER_TEXT.fullmatch(c):
            raise ValueError(f"point {k} is not TIME:COST")
        time, cost = float(t), float(c)
        if not (math.isfinite(time) and math.isfinite(cost)) or time < 0:
            raise ValueError(f"point {k} is not a time >= 0 and a finite cost")
        points.append((time, cost))
    return points


def primal_gap(incumbent: float | None, best_known: float | None) -> float:
    """Berthold's (2013) primal gap of an incumbent cost against the best known cost: 0 where
    both are 0 (or equal, up to :func:`~mrta.solution.tol`), 1 where there is no incumbent
    (or no best known cost) or their signs differ, else ``|best - inc| / max(|best|, |inc|)``;
    a number in [0, 1]."""
    if incumbent is None or best_known is None:
        return 1.0
    if abs(incumbent - best_known) <= tol(best_known):
        return 0.0
    if incumbent * best_known < 0:
        return 1.0
    return abs(best_known - incumbent) / max(abs(best_known), abs(incumbent))


def horizon(row: Mapping[str, Any]) -> float | None:
    """The span of a run's primal integral, in seconds: its ``time_limit``, or its
    ``runtime_s`` where the run had no limit (the method's own budget applied) or ended later
    than its limit; None where neither is known."""
    limit, runtime = number(row.get("time_limit")), number(row.get("runtime_s"))
    if limit is None:
        return runtime
    return limit if runtime is None else max(limit, runtime)


def run_progress(row: Mapping[str, Any]) -> list[tuple[float, float]]:
    """A row's incumbents as (time s, cost) points: its ``progress`` cell, or, where that is
    empty (a table from before the column, or a method that told nothing), its final
    (``runtime_s``, ``objective``) where it found a plan; none where it found none."""
    if row.get("status") not in SOLVED:
        return []
    text = row.get("progress")
    if isinstance(text, str) and text:
        return read_progress(text)
    obj, runtime = number(row.get("objective")), number(row.get("runtime_s"))
    return [] if obj is None or runtime is None else [(runtime, obj)]


def primal_integral(points: Sequence[tuple[float, float]], best_known: float | None,
                    span: float) -> float:
    """Berthold's (2013) primal integral, in seconds: the integral over [0, ``span``] of the
    :func:`primal_gap` of the incumbent at time t, a step function of ``points`` (time s,
    cost); the incumbent is the lowest cost of the points up to t, none before the first.
    0 for a run at the best known cost from t = 0; ``span`` for a run that never has one."""
    total, since, gap_now, best = 0.0, 0.0, 1.0, math.inf
    for t, cost in sorted(points):
        t = min(max(t, 0.0), span)
        total += gap_now * (t - since)
        since, best = t, min(best, cost)
        gap_now = primal_gap(best, best_known)
    return total + gap_now * max(0.0, span - since)


def primal_gap_curve(points: Sequence[tuple[float, float]], best_known: float | None,
                     times: Any) -> Any:
    """The primal gap of a run at each of ``times`` (s, ascending): the step function that
    :func:`primal_integral` integrates."""
    import numpy as np

    times = np.asarray(times, dtype=float)
    out = np.ones(len(times))
    best = math.inf
    for t, cost in sorted(points):
        best = min(best, cost)
        out[times >= t] = primal_gap(best, best_known)
    return out


def best_known_costs(rows: Sequence[Mapping[str, Any]],
                     best_known: Mapping[str, float] | None = None) -> dict[str, float]:
    """Per instance (:func:`instance_key`): the best known cost, the lowest cost of a checked
    plan in ``rows``, or ``best_known``'s ({instance name: cost}) where that is lower."""
    best: dict[str, float] = {}
    for r in rows:
        h = instance_key(r)
        obj = number(r.get("objective"))
        if r.get("status") in SOLVED and obj is not None:
            best[h] = min(best.get(h, math.inf), obj)
        if best_known and str(r.get("instance")) in best_known:
            best[h] = min(best.get(h, math.inf), best_known[str(r["instance"])])
    return best


def check_best_known(rows: Sequence[Mapping[str, Any]], best_known: Mapping[str, float],
                     bounds: Mapping[str, float]) -> None:
    """Refuse a reference's best known cost below a proven lower bound of the same instance
    name (``bounds``, per :func:`instance_key`): it belongs to another instance."""
    for r in rows:
        name, b = str(r.get("instance")), bounds.get(instance_key(r))
        if name in best_known and b is not None and best_known[name] < b - tol(b):
            raise MrtaError(f"--reference: {name}'s best known cost {best_known[name]:g} is "
                            f"below its proven bound {b:g}; the reference is for another "
                            "instance of that name")


def bks_gap(objective: Any, best_known: float | None) -> float | None:
    """``(objective - best_known) / best_known``, a fraction (0.05: 5 % above the best known
    cost); None without a plan, without a best known cost, or where that cost is 0 and the
    plan's is not."""
    obj = number(objective)
    if obj is None or best_known is None:
        return None
    if abs(obj - best_known) <= tol(best_known):
        return 0.0
    if best_known == 0:
        return None
    return (obj - best_known) / abs(best_known)


def read_references(path: str | Path) -> tuple[dict[str, float], dict[str, float]]:
    """(proven bounds, best known costs) of a reference table: :func:`read_reference`'s and
    :func:`read_best_known`'s. It needs a column ``instance`` and at least one of
    ``optimum``, ``bound`` and ``best_known``; either part may be {}."""
    bounds = _read_reference(path, ("optimum", "bound"), "", max, required=False)
    known = _read_reference(path, ("best_known", "optimum"), "", min, required=False)
    if not bounds and not known:  # no such column, or all its cells empty: say which
        _read_reference(path, ("optimum", "bound", "best_known"),
                        "'optimum', 'bound' or 'best_known'", max)
    return bounds, known


def read_reference(path: str | Path) -> dict[str, float]:
    """A table of known optima or bounds: {instance name: proven lower bound}.

    A CSV (UTF-8, with or without a byte-order mark) with a column ``instance`` and a column
    ``optimum`` or ``bound`` (or both: the larger counts; an optimum is a proven bound); other
    columns are ignored, so ``instances/optima.csv`` and a bench's ``bks.csv`` read as they are.
    Empty cells are skipped; an instance listed twice keeps its largest bound. A value that is
    not a finite number >= 0 (a cost is never negative) is refused, naming the file, the line
    and the value. Its best known costs are :func:`read_best_known`'s.
    """
    return _read_reference(path, ("optimum", "bound"), "'optimum' or 'bound'", max)


def read_best_known(path: str | Path, required: bool = True) -> dict[str, float]:
    """The best known costs of a reference table: {instance name: cost of a known plan}.

    The same CSV as :func:`read_reference`'s, read in its columns ``best_known`` (the cost of
    the best plan known, not a bound) and ``optimum`` (an optimum is a known cost too); the
    smaller counts, and an instance listed twice keeps its smallest. A table with neither
    column is refused, or (``required=False``, for a table of bounds only) reads as {}.
    """
    return _read_reference(path, ("best_known", "optimum"), "'best_known' or 'optimum'", min,
                           required)


def _read_reference(path: str | Path, wanted: tuple[str, ...], words: str,
                    keep: Callable[[float, float], float], required: bool = True
                    ) -> dict[str, float]:
    """{instance: value} from the ``wanted`` columns of the reference table, ``keep`` (max or
    min) choosing between two values of one instance; a table without any of them is refused,
    or reads as {} where not ``required``."""
    import csv
    import io

    name = display_path(path)

    def fail(reason: str) -> MrtaError:
        return MrtaError(f"--reference {name}: {reason}")

    data = read_input(path, fail)
    try:
        text = data.decode("utf-8-sig")
    except UnicodeDecodeError as exc:
        line = data.count(b"\n", 0, exc.start) + 1
        raise fail(f"not a readable CSV (line {line} is not UTF-8 text)") from None
    if "\0" in text:
        raise fail("not a readable CSV (it holds binary data: a NUL byte)")
    try:
        reader = csv.DictReader(io.StringIO(text, newline=""))
        fields = reader.fieldnames or []
        columns = [c for c in wanted if c in fields]
        if "instance" in fields and not columns and not required:
            return {}
        if "instance" not in fields or not columns:
            raise fail(f"expected a CSV with columns 'instance' and {words}, "
                       f"found {show(fields, 120)}")
        out: dict[str, float] = {}
        for row in reader:
            line = reader.line_num  # the row's last line: its only one, unless a cell spans lines
            inst = (row.get("instance") or "").strip()
            for c in columns:
                cell = (row.get(c) or "").strip()
                if not cell:
                    continue
                value = number(cell)
                if not inst:
                    raise fail(f"line {line}: a {c} {show(cell)} with no instance name")
                if value is None or value < 0:
                    raise fail(f"line {line}: {c} {show(cell)} of {show(inst)} is not a finite "
                               "number >= 0")
                out[inst] = keep(out[inst], value) if inst in out else value
    except csv.Error as exc:
        raise fail(f"not a readable CSV ({exc})") from None
    return out


def instance_key(row: Mapping[str, Any]) -> str:
    """What identifies a row's instance: its content hash, or its name in tables without one."""
    h = row.get("instance_hash")
    return str(h) if h not in (None, "") and not (isinstance(h, float) and math.isnan(h)) \
        else str(row["instance"])


def best_bounds(rows: Sequence[Mapping[str, Any]],
                reference: Mapping[str, float] | None = None) -> dict[str, float]:
    """Per instance (:func:`instance_key`): the best proven lower bound from any row (a bound,
    or an optimum) or from ``reference`` ({instance name: bound})."""
    best: dict[str, float] = {}
    for r in rows:
        vals = []
        if number(r.get("bound")) is not None:
            vals.append(number(r["bound"]))
        if r.get("status") == "optimal" and number(r.get("objective")) is not None:
            vals.append(number(r["objective"]))
        if reference and str(r.get("instance")) in reference:
            vals.append(reference[str(r["instance"])])
        for v in vals:
            assert v is not None
            h = instance_key(r)
            best[h] = max(best.get(h, -math.inf), v)
    return best


def check_reference(rows: Sequence[Mapping[str, Any]], reference: Mapping[str, float]) -> None:
    """Refuse a reference bound above the cost of a checked plan of the same instance name: it
    belongs to another instance (a lower bound never exceeds a feasible cost)."""
    for r in rows:
        obj, name = number(r.get("objective")), str(r.get("instance"))
        if (name in reference and obj is not None and r.get("status") in SOLVED
                and reference[name] > obj + tol(obj)):
            seed = "" if r.get("seed") in (None, "") else f", seed {r['seed']}"
            raise MrtaError(f"--reference: {name}'s bound {reference[name]:g} is above the cost "
                            f"{obj:g} of a checked plan ({r.get('method')}{seed}); the reference "
                            "is for another instance of that name")


def gap(objective: Any, bound: float | None) -> float | None:
    """``(objective - bound) / objective`` (SPEC §5), a fraction; None where unknown."""
    obj = number(objective)
    if obj in (None, 0) or bound is None:
        return None
    assert obj is not None
    return max(0.0, (obj - bound) / obj)


def number(v: Any) -> float | None:
    if v in (None, ""):
        return None
    try:
        x = float(v)
    except (TypeError, ValueError):
        return None
    return x if math.isfinite(x) else None


def pairs_path(path: str | Path) -> Path:
    """``OUT.pairs.csv`` beside the results table ``OUT.csv``."""
    p = Path(path)
    return p.with_name(p.stem + ".pairs.csv")


def summary_path(path: str | Path) -> Path:
    """``OUT.summary.csv`` beside the results table ``OUT.csv``."""
    p = Path(path)
    return p.with_name(p.stem + ".summary.csv")


def instance_labels(table: Any) -> list[str]:
    """Per row of ``table``: its instance's name, or ``name [hash8]`` where the table holds
    several instances (contents, :func:`instance_key`) of that name."""
    rows = table.to_dict("records")
    keys: dict[str, set[str]] = {}
    for r in rows:
        keys.setdefault(str(r["instance"]), set()).add(instance_key(r))
    return [str(r["instance"]) if len(keys[str(r["instance"])]) == 1
            else f"{r['instance']} [{instance_key(r)[:8]}]" for r in rows]


def summarise(table: Any, bounds: dict[str, float] | None = None) -> Any:
    """Per (instance, method): runs, optimal-hit rate, cost and gap statistics (gaps as
    fractions), the mean gap to the best known cost (``bks_gap``, over the runs with a plan),
    mean runtime and mean primal integral (s, over the runs that have one). Instances are told
    apart by content (:func:`instance_labels`)."""
    import pandas as pd

    t = table.copy()
    for c in ("objective", "gap", "runtime_s", "bks_gap", "primal_integral"):
        t[c] = pd.to_numeric(t[c], errors="coerce") if c in t else float("nan")
    bounds = bounds if bounds is not None else best_bounds(t.to_dict("records"))
    t["_label"] = instance_labels(t) if len(t) else []
    out = []
    for (name, method), g in t.groupby(["_label", "method"], sort=False):
        ok = g[g["status"].isin(SOLVED)]
        b = bounds.get(instance_key(g.iloc[0]))
        hit = None
        if b is not None and len(g):
            hit = float((ok["objective"] <= b + tol(b)).sum()) / len(g)
        cost, gap = ok["objective"], ok["gap"]
        modes = g["collision_mode"].dropna().unique() if "collision_mode" in g else []
        out.append({"instance": name, "method": method,
                    "collision_mode": "/".join(sorted(str(m) for m in modes)) or None,
                    "runs": len(g),
                    "solved": len(ok), "optimal_hit_rate": hit, "best_bound": b,
                    "mean_cost": cost.mean(), "min_cost": cost.min(), "max_cost": cost.max(),
                    "std_cost": cost.std(ddof=1) if len(cost) > 1 else 0.0 if len(cost) else None,
                    "mean_gap": gap.mean(), "min_gap": gap.min(), "max_gap": gap.max(),
                    "std_gap": gap.std(ddof=1) if gap.notna().sum() > 1 else None,
                    "mean_bks_gap": ok["bks_gap"].mean(),
                    "mean_runtime_s": g["runtime_s"].mean(),
                    "mean_primal_integral": g["primal_integral"].mean()})
    return pd.DataFrame(out, columns=SUMMARY_COLUMNS)


def with_gaps(table: Any, reference: Mapping[str, float] | None) -> Any:
    """The table with ``best_bound`` and ``gap`` (a fraction) recomputed per row from the
    table's own bounds and optima and ``reference`` ({instance name: bound})."""
    import pandas as pd

    t = table.copy()
    rows = t.to_dict("records")
    if reference:
        check_reference(rows, reference)
    bounds = best_bounds(rows, reference)
    keys = [instance_key(r) for r in rows]
    t["best_bound"] = [bounds.get(k) for k in keys]
    t["gap"] = [gap(r.get("objective") if r.get("status") in SOLVED else None,
                            bounds.get(k)) for r, k in zip(rows, keys, strict=True)]
    t["gap"] = pd.to_numeric(t["gap"], errors="coerce")
    return t
