"""Result tables read and summed up: the columns of a sweep's CSV, which instance a row is,
the best proven bound per instance (rows, optima and a reference table), gaps, and the summary
per (instance, method). The harness writes these tables; statistics and plots read them.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

from mrta.errors import MrtaError
from mrta.solution import SOLVED, tol

COLUMNS = ["instance", "method", "seed", "status", "objective", "bound", "gap", "robots_used",
           "distance", "collisions", "runtime_s", "proof",
           # instance size, for scaling plots
           "tasks", "free_cells", "robots_available",
           # method-specific
           "variables", "constraints", "build_s", "compile_s", "solve_s", "nodes",
           "generations", "best_generation", "iterations", "milp_calls",
           # bookkeeping
           "time_limit", "params", "instance_hash", "key", "solution_file", "message"]




def read_reference(path: str | Path) -> dict[str, float]:
    """A table of known optima or bounds: {instance name: proven lower bound}.

    A CSV with a column ``instance`` and a column ``optimum`` or ``bound`` (or both: the larger
    counts; an optimum is a proven bound); other columns are ignored, so
    ``instances/optima.csv`` reads as it is. Empty cells are skipped; an instance listed twice
    keeps its largest bound.
    """
    import csv

    name = str(path)
    try:
        with open(path, newline="", encoding="utf-8") as f:
            reader = csv.DictReader(f)
            fields = reader.fieldnames or []
            columns = [c for c in ("optimum", "bound") if c in fields]
            if "instance" not in fields or not columns:
                raise MrtaError(f"--reference {name}: expected a CSV with columns 'instance' and "
                                f"'optimum' or 'bound', found {fields}")
            out: dict[str, float] = {}
            for line, row in enumerate(reader, start=2):
                inst = (row.get("instance") or "").strip()
                for c in columns:
                    text = (row.get(c) or "").strip()
                    if not text:
                        continue
                    value = number(text)
                    if value is None or not inst:
                        raise MrtaError(f"--reference {name}, line {line}: expected an instance "
                                        f"name and a finite number in '{c}', got {text!r}")
                    out[inst] = max(out.get(inst, -math.inf), value)
    except FileNotFoundError:
        raise MrtaError(f"--reference {name}: file does not exist") from None
    except (UnicodeDecodeError, csv.Error, IsADirectoryError) as exc:
        raise MrtaError(f"--reference {name}: not a readable CSV ({exc})") from None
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


def summarise(table: Any, bounds: dict[str, float] | None = None) -> Any:
    """Per (instance, method): runs, optimal-hit rate, cost and gap statistics (gaps as
    fractions), mean runtime."""
    import pandas as pd

    t = table.copy()
    for c in ("objective", "gap", "runtime_s"):
        t[c] = pd.to_numeric(t[c], errors="coerce")
    bounds = bounds if bounds is not None else best_bounds(t.to_dict("records"))
    out = []
    for (name, method), g in t.groupby(["instance", "method"], sort=False):
        ok = g[g["status"].isin(SOLVED)]
        b = bounds.get(instance_key(g.iloc[0]))
        hit = None
        if b is not None and len(g):
            hit = float((ok["objective"] <= b + tol(b)).sum()) / len(g)
        cost, gap = ok["objective"], ok["gap"]
        out.append({"instance": name, "method": method, "runs": len(g),
                    "solved": len(ok), "optimal_hit_rate": hit, "best_bound": b,
                    "mean_cost": cost.mean(), "min_cost": cost.min(), "max_cost": cost.max(),
                    "std_cost": cost.std(ddof=1) if len(cost) > 1 else 0.0 if len(cost) else None,
                    "mean_gap": gap.mean(), "min_gap": gap.min(), "max_gap": gap.max(),
                    "std_gap": gap.std(ddof=1) if gap.notna().sum() > 1 else None,
                    "mean_runtime_s": g["runtime_s"].mean()})
    return pd.DataFrame(out)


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
