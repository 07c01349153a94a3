"""The comparison harness: every (instance, method, seed) run once with the same time limit,
each row checked by the validator and appended to a CSV as soon as it finishes.

- Rows are appended with one ``write`` each (a killed sweep leaves no half row; a torn last
  line from a crash elsewhere is dropped on the next run).
- Rerunning the same command skips the runs already in the file (keyed on the instance's
  content hash, the method, its parameters and the seed) and runs only what is missing.
- A run that raises becomes a row with status ``error`` and its message; the sweep goes on.
- Runs go to a local process pool (``jobs``) or a Dask cluster (``scheduler``); results are
  appended in the order they finish.
- When the sweep ends, ``gap`` is filled against the best proven bound per instance (from any
  row, or from a reference table of known optima and bounds), a summary per (instance, method)
  is written beside the CSV (``OUT.summary.csv``), and the paired comparison of each two methods
  (win/tie/loss and the Wilcoxon signed-rank test, :mod:`mrta.study.stats`) beside it
  (``OUT.pairs.csv``). Gaps are fractions in every CSV: 0.05 is 5 %.
"""

from __future__ import annotations

import contextlib
import fcntl
import json
import os
import time
import tomllib
import traceback
from collections.abc import Callable, Iterable, Iterator, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from mrta import methods
from mrta.errors import MrtaError
from mrta.instance import Instance, instance_from_dict, read_instance
from mrta.solution import Status
from mrta.study import stats
from mrta.study.results import (
    COLUMNS,
    best_bounds,
    check_reference,
    gap,
    instance_key,
    pairs_path,
    read_reference,
    summarise,
    summary_path,
)
from mrta.validate import validate

STAT_COLUMNS = ["variables", "constraints", "build_s", "compile_s", "solve_s", "nodes",
                "generations", "best_generation", "iterations", "milp_calls"]
RUNTIME_COLUMNS = ["runtime_s", "build_s", "compile_s", "solve_s"]

SCHEDULER_TIMEOUT_S = 10  # how long --scheduler waits for the Dask scheduler to answer


@dataclass(frozen=True)
class RunSpec:
    """One run, self-contained so a remote worker needs no file of ours."""

    instance_toml: str
    instance_name: str
    instance_hash: str
    method: str
    seed: int | None
    time_limit: float | None
    params: str  # JSON of method options

    @property
    def key(self) -> str:
        return f"{self.instance_hash}|{self.method}|{self.params}|{self.seed}"


def parse_seeds(text: str) -> list[int]:
    """'1-30', '1,2,5' or '3' -> a list of seeds."""
    seeds: list[int] = []
    try:
        for part in text.split(","):
            if "-" in part.strip()[1:]:
                a, b = part.split("-", 1)
                lo, hi = int(a), int(b)
                if hi < lo:
                    raise ValueError
                seeds += range(lo, hi + 1)
            else:
                seeds.append(int(part))
    except ValueError:
        raise MrtaError(f"--seeds {text!r}: expected a range like 1-30 or a list like 1,2,5") \
            from None
    return seeds


def plan(instances: Sequence[Instance], method_names: Sequence[str], seeds: Sequence[int],
         time_limit: float | None, params: dict[str, dict[str, Any]] | None = None
         ) -> list[RunSpec]:
    """Every run of the sweep; a deterministic method runs once per instance (seed empty)."""
    specs = []
    for inst in instances:
        text, digest = inst.to_toml(), inst.content_hash()
        for name in method_names:
            method = methods.get(name)
            options = json.dumps((params or {}).get(name, {}), sort_keys=True)
            for seed in ([None] if method.deterministic else seeds):
                specs.append(RunSpec(text, inst.name, digest, name, seed, time_limit, options))
    return specs


def execute(spec: RunSpec) -> dict[str, Any]:
    """Run one spec and return its row (with the solution JSON under ``_solution``).

    Never raises for a failing method: the row says ``error`` and why.
    """
    inst = instance_from_dict(tomllib.loads(spec.instance_toml))
    row: dict[str, Any] = {c: None for c in COLUMNS}
    row.update(instance=spec.instance_name, method=spec.method, seed=spec.seed,
               time_limit=spec.time_limit, params=spec.params, instance_hash=spec.instance_hash,
               key=spec.key, tasks=inst.n_tasks, free_cells=int(inst.grid.free.sum()),
               robots_available=inst.robots)
    t0 = time.perf_counter()
    try:
        sol = methods.run(spec.method, inst, seed=spec.seed if spec.seed is not None else 0,
                          time_limit=spec.time_limit, **json.loads(spec.params))
    except Exception as exc:  # a failing method is a row, not the end of the sweep
        row.update(status=str(Status.ERROR), runtime_s=round(time.perf_counter() - t0, 4),
                   message=f"{type(exc).__name__}: {exc}"[:500])
        row["_trace"] = traceback.format_exc(limit=3)
        return row
    if sol.status.has_solution:
        report = validate(inst, sol)
        if not report.feasible:
            row.update(status=str(Status.ERROR), runtime_s=sol.runtime_s,
                       message="invalid solution: " + "; ".join(str(v)
                                                                for v in report.violations[:3]))
            return row
        sol.objective, sol.robots_used = report.cost, report.robots_used
        sol.distance, sol.collisions = report.distance, report.collisions
    row.update(status=str(sol.status), objective=sol.objective, bound=sol.bound, proof=sol.proof,
               robots_used=sol.robots_used, distance=sol.distance, collisions=sol.collisions,
               runtime_s=None if sol.runtime_s is None else round(sol.runtime_s, 4))
    for c in STAT_COLUMNS:
        if c in sol.stats:
            row[c] = sol.stats[c]
    if "message" in sol.stats:
        row["message"] = str(sol.stats["message"])[:500]
    row["_solution"] = sol.to_json()
    return row


# -- the CSV ------------------------------------------------------------------------------


class ResultLog:
    """An append-only CSV of rows, one ``write`` a row."""

    def __init__(self, path: Path):
        self.path = path
        self.folder = path.with_name(path.stem + ".solutions")

    @contextlib.contextmanager
    def locked(self) -> Iterator[None]:
        """Hold a lock on the sweep's solutions folder (``OUT.solutions/``, which every sweep
        has): a second sweep on the same table stops at once (two writers would run the same
        keys twice). The lock goes with its holder, however it ends."""
        self.folder.mkdir(parents=True, exist_ok=True)
        fd = os.open(self.folder, os.O_RDONLY)
        try:
            try:
                fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
            except BlockingIOError:
                raise MrtaError(f"{self.path}: another mrta compare is writing this table "
                                f"(it holds {self.folder.name}/); wait for it to end or "
                                "choose another --out") from None
            yield
        finally:
            os.close(fd)  # closing releases the lock

    def done_keys(self) -> set[str]:
        return {r["key"] for r in self.rows() if r.get("key")}

    def rows(self) -> list[dict[str, Any]]:
        import csv

        if not self.path.exists():
            return []
        self._drop_torn_line()
        with open(self.path, newline="", encoding="utf-8") as f:
            reader = csv.DictReader(f)
            if reader.fieldnames is None:
                return []
            if "key" not in reader.fieldnames:
                raise MrtaError(f"{self.path}: not a results table of mrta compare (no 'key' "
                                "column); choose another --out")
            return [dict(r) for r in reader]

    def _drop_torn_line(self) -> None:
        data = self.path.read_bytes()
        if data and not data.endswith(b"\n"):
            cut = data.rfind(b"\n") + 1
            with open(self.path, "r+b") as f:
                f.truncate(cut)

    def append(self, row: dict[str, Any]) -> None:
        new = not self.path.exists() or self.path.stat().st_size == 0
        text = (_csv_line(COLUMNS) if new else "") + _csv_line([row.get(c) for c in COLUMNS])
        fd = os.open(self.path, os.O_WRONLY | os.O_APPEND | os.O_CREAT, 0o644)
        try:
            os.write(fd, text.encode("utf-8"))  # one write: the row lands whole or not at all
            os.fsync(fd)
        finally:
            os.close(fd)

    def save_solution(self, row: dict[str, Any], text: str) -> str:
        self.folder.mkdir(parents=True, exist_ok=True)
        seed = "" if row.get("seed") in (None, "") else f".s{row['seed']}"
        name = f"{row['instance']}.{row['method']}{seed}.{row['instance_hash'][:8]}.json"
        tmp = self.folder / (name + ".tmp")
        tmp.write_text(text, encoding="utf-8")
        os.replace(tmp, self.folder / name)
        return str(Path(self.folder.name) / name)


def _csv_line(values: Iterable[Any]) -> str:
    import csv
    import io

    buf = io.StringIO()
    csv.writer(buf, lineterminator="\n").writerow(["" if v is None else v for v in values])
    return buf.getvalue()


# -- the sweep ----------------------------------------------------------------------------


def compare(instance_paths: Sequence[str | Path], method_names: Sequence[str],
            seeds: Sequence[int], out: str | Path, *, time_limit: float | None = None,
            jobs: int = 1, scheduler: str | None = None,
            params: dict[str, dict[str, Any]] | None = None, progress: bool = True,
            on_row: Callable[[dict[str, Any]], None] | None = None,
            reference: str | Path | Mapping[str, float] | None = None) -> Path:
    """Run the sweep, appending rows to ``out``; then fill gaps and write the summary and the
    method pairs.

    ``reference`` is a CSV of known optima or bounds (see :func:`read_reference`), or its
    contents as {instance name: bound}; gaps use the best of it and the table's own bounds.
    Returns the path of the summary CSV.
    """
    for name in method_names:
        methods.get(name)
    ref = read_reference(reference) if isinstance(reference, str | Path) else reference
    instances = [read_instance(p) for p in instance_paths]
    log = ResultLog(Path(out))
    with log.locked():
        return _sweep(log, instances, method_names, seeds, time_limit, jobs, scheduler, params,
                      progress, on_row, ref)


def _sweep(log: ResultLog, instances: Sequence[Instance], method_names: Sequence[str],
           seeds: Sequence[int], time_limit: float | None, jobs: int, scheduler: str | None,
           params: dict[str, dict[str, Any]] | None, progress: bool,
           on_row: Callable[[dict[str, Any]], None] | None,
           reference: Mapping[str, float] | None = None) -> Path:
    specs = plan(instances, method_names, seeds, time_limit, params)
    done = log.done_keys()
    todo = [s for s in specs if s.key not in done]

    def record(row: dict[str, Any]) -> None:
        text = row.pop("_solution", None)
        row.pop("_trace", None)
        if text is not None:
            row["solution_file"] = log.save_solution(row, text)
        log.append(row)
        if on_row:
            on_row(row)

    if todo:
        _run(todo, record, jobs=jobs, scheduler=scheduler, progress=progress,
             skipped=len(specs) - len(todo))
    return finish(log, reference)


def _run(todo: list[RunSpec], record: Callable[[dict[str, Any]], None], *, jobs: int,
         scheduler: str | None, progress: bool, skipped: int) -> None:
    import sys

    from tqdm import tqdm

    bar = tqdm(total=len(todo) + skipped, initial=skipped, unit="run", disable=not progress,
               file=sys.stderr, desc="compare")
    try:
        if scheduler:
            _run_dask(todo, record, scheduler, bar)
        elif jobs > 1:
            from concurrent.futures import ProcessPoolExecutor, as_completed

            with ProcessPoolExecutor(max_workers=jobs) as pool:
                futures = [pool.submit(execute, s) for s in todo]
                try:
                    for fut in as_completed(futures):
                        record(fut.result())
                        bar.update()
                except KeyboardInterrupt:
                    for f in futures:
                        f.cancel()
                    raise
        else:
            for s in todo:
                record(execute(s))
                bar.update()
    finally:
        bar.close()


def _run_dask(todo: list[RunSpec], record: Callable[[dict[str, Any]], None], address: str,
              bar: Any) -> None:
    try:
        from dask.distributed import Client, as_completed
    except ImportError:
        raise MrtaError("--scheduler needs Dask: pip install 'mrta[dist]'") from None
    try:
        client = Client(address, timeout=f"{SCHEDULER_TIMEOUT_S}s")
    except OSError as exc:
        raise MrtaError(f"--scheduler {address}: cannot reach the Dask scheduler ({exc})") \
            from None
    try:
        futures = client.map(execute, todo, pure=False)
        for fut in as_completed(futures):
            record(fut.result())
            bar.update()
    finally:
        client.close()


# -- gaps and summaries -------------------------------------------------------------------


















def finish(log: ResultLog, reference: Mapping[str, float] | None = None) -> Path:
    """Fill ``gap`` against each instance's best bound (the table's and ``reference``'s),
    rewrite the CSV atomically, and write the summary and the method pairs; returns the
    summary's path."""
    import pandas as pd

    rows = log.rows()
    if reference:
        check_reference(rows, reference)
    bounds = best_bounds(rows, reference)
    for r in rows:
        g = gap(r.get("objective"), bounds.get(instance_key(r)))
        r["gap"] = "" if g is None else f"{g:.6g}"
    tmp = log.path.with_suffix(".tmp")
    with open(tmp, "w", encoding="utf-8", newline="") as f:
        f.write(_csv_line(COLUMNS))
        for r in rows:
            f.write(_csv_line([r.get(c) for c in COLUMNS]))
    os.replace(tmp, log.path)
    table = pd.DataFrame(rows, columns=COLUMNS)
    summary = summarise(table, bounds)
    path = summary_path(log.path)
    summary.to_csv(path, index=False)
    stats.pairwise(table).to_csv(pairs_path(log.path), index=False)
    return path



