"""The comparison harness: every (instance, method, seed) run once with the same time limit,
each row checked by the validator and appended to a CSV as soon as it finishes.

- Rows are appended with one ``write`` each (a killed sweep leaves no half row; a torn last
  line from a crash elsewhere is dropped on the next run).
- Rerunning the same command skips the runs already in the file (keyed on the instance's
  content hash, the method, its parameters and the seed) and runs only what is missing. A table
  read back must be one mrta writes (UTF-8, a byte-order mark allowed; the columns
  :data:`~mrta.study.results.REQUIRED_COLUMNS`; each row as
  :func:`~mrta.study.results.row_problem` checks it, each run once): anything else is refused
  with one line naming the file and the line, and the file is left as it is (but for a torn
  last line, cut as above).
- An instance is its content: two instances of one name and different content (in one sweep,
  or an edited file rerun into the same table) are two instances, with their own rows, gaps
  and summary lines (labelled ``name [hash8]``) and their own solution files. The same instance
  given twice runs once.
- Names are written to the CSVs as they are, even one that a spreadsheet would take for a
  formula (``=HYPERLINK(...)``, ``+1``, ``-x``, ``@x``): a results table is data, read back by
  mrta and matched by name against ``--reference``, and a quote put in front would change the
  name. Import the CSV as text rather than open it as a sheet. Solution files
  (``OUT.solutions/``) are named from a file-safe form of the name (letters, digits, ``.``,
  ``_``, ``-``) and the content hash, so distinct instances keep distinct files.
- A run that raises becomes a row with status ``error`` and its message; the sweep goes on.
- Runs go to a local process pool (``jobs``, at most one process per run to do and per core
  this process may use: more only cost start-up time; a note on stderr says so) or a Dask
  cluster (``scheduler``, an address such as ``tcp://host:8786``, checked before any run);
  results are appended in the order they finish.
- Each row keeps its run's incumbents over time in ``progress`` (:func:`incumbents`): the
  improvements a method that reports progress announced, then the final checked plan.
- When the sweep ends, ``gap`` is filled against the best proven bound per instance (from any
  row, or from a reference table of known optima and bounds), ``bks_gap`` and
  ``primal_integral`` against the best known cost per instance (the lowest checked cost in the
  table, or the reference's ``best_known`` or ``optimum`` where lower; Berthold 2013 for the
  integral), a summary per (instance, method) is written beside the CSV (``OUT.summary.csv``),
  and the paired comparison of each two methods (win/tie/loss, the Wilcoxon signed-rank test
  with Holm's correction, the median relative difference with a bootstrap interval,
  :mod:`mrta.study.stats`) beside it (``OUT.pairs.csv``). Gaps are fractions in every CSV:
  0.05 is 5 %.
"""

from __future__ import annotations

import contextlib
import fcntl
import hashlib
import json
import math
import os
import re
import sys
import time
import tomllib
import traceback
from collections.abc import Callable, Iterable, Iterator, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from mrta import methods
from mrta.errors import MrtaError, display_path, interrupted, show
from mrta.files import atomic_open, atomic_path, write_text_atomic
from mrta.instance import Instance, instance_from_dict, read_instance
from mrta.progress import Progress
from mrta.solution import SOLVED, Status
from mrta.study import stats
from mrta.study.results import (
    COLUMNS,
    REQUIRED_COLUMNS,
    best_bounds,
    best_known_costs,
    bks_gap,
    check_best_known,
    check_reference,
    gap,
    horizon,
    instance_key,
    pairs_path,
    primal_integral,
    progress_text,
    read_references,
    row_problem,
    run_progress,
    summarise,
    summary_path,
)
from mrta.validate import validate

STAT_COLUMNS = ["variables", "constraints", "build_s", "compile_s", "solve_s", "nodes",
                "generations", "best_generation", "iterations", "milp_calls"]
# Columns that depend on the machine's speed (two runs of one spec differ in them).
RUNTIME_COLUMNS = ["runtime_s", "build_s", "compile_s", "solve_s", "primal_integral", "progress"]

SCHEDULER_TIMEOUT_S = 10  # how long --scheduler waits for the Dask scheduler to answer
MAX_SEED = 2**32 - 1  # numpy's legacy seeding (np.random.seed, used by ils) takes no more
MAX_SEEDS = 100_000  # more seeds than any study needs; a slip such as 1-1000000000 stops here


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
    """'1-30', '1,2,5', '3' or a mix ('1-3,7') -> the seeds, each once, in the order given."""
    usage = f"--seeds {show(text)}: expected a range like 1-30 or a list like 1,2,5"
    seeds: dict[int, None] = {}  # ordered, each seed once
    for part in text.split(","):
        m = re.fullmatch(r"\s*([+-]?[0-9]+)\s*(?:-\s*([+-]?[0-9]+)\s*)?", part)
        if m is None:
            raise MrtaError(usage)
        try:
            lo = int(m[1])
            hi = lo if m[2] is None else int(m[2])
        except ValueError:  # more digits than int() reads
            raise MrtaError(usage) from None
        bad = next((v for v in (lo, hi) if not 0 <= v <= MAX_SEED), None)
        if bad is not None:
            raise MrtaError(f"--seeds: expected integers >= 0 (and <= {MAX_SEED}), got "
                            f"{show(bad, 30)} in {show(text)}")
        if hi < lo:
            raise MrtaError(f"--seeds {show(text)}: the range {lo}-{hi} goes down; write "
                            f"{hi}-{lo}")
        if len(seeds) + (hi - lo + 1) > MAX_SEEDS:
            raise MrtaError(f"--seeds {show(text)}: more than {MAX_SEEDS:,} seeds")
        for seed in range(lo, hi + 1):
            seeds.setdefault(seed)
    return list(seeds)


def plan(instances: Sequence[Instance], method_names: Sequence[str], seeds: Sequence[int],
         time_limit: float | None, params: dict[str, dict[str, Any]] | None = None
         ) -> list[RunSpec]:
    """Every run of the sweep, each once (an instance or a method given twice runs once); a
    deterministic method runs once per instance (seed empty)."""
    specs: dict[str, RunSpec] = {}
    for inst in instances:
        text, digest = inst.to_toml(), inst.content_hash()
        for name in method_names:
            method = methods.get(name)
            options = json.dumps((params or {}).get(name, {}), sort_keys=True)
            for seed in ([None] if method.deterministic else seeds):
                spec = RunSpec(text, inst.name, digest, name, seed, time_limit, options)
                specs.setdefault(spec.key, spec)
    return list(specs.values())


def execute(spec: RunSpec) -> dict[str, Any]:
    """Run one spec and return its row (with the solution JSON under ``_solution``).

    Never raises for a failing method: the row says ``error`` and why. A method that declares
    progress is given ``on_progress``; each time its best cost improves, (seconds since the
    run started, best) is kept, and the row's ``progress`` is :func:`incumbents` of them.
    """
    inst = instance_from_dict(tomllib.loads(spec.instance_toml))
    row: dict[str, Any] = {c: None for c in COLUMNS}
    row.update(instance=spec.instance_name, method=spec.method, seed=spec.seed,
               time_limit=spec.time_limit, params=spec.params, instance_hash=spec.instance_hash,
               key=spec.key, tasks=inst.n_tasks, free_cells=int(inst.grid.free.sum()),
               robots_available=inst.robots, collision_mode=inst.collision_mode)
    events: list[tuple[float, float]] = []
    t0 = time.perf_counter()
    try:
        method = methods.get(spec.method)
        method.load()  # its imports (cvxpy: seconds) before the clock of its events starts
        options = json.loads(spec.params)
        t0 = time.perf_counter()
        if method.progress:
            def heard(event: Progress) -> None:
                best = event.best
                if best is not None and math.isfinite(best) and (not events
                                                                 or best < events[-1][1]):
                    events.append((time.perf_counter() - t0, float(best)))

            options["on_progress"] = heard
        sol = methods.run(spec.method, inst, seed=spec.seed if spec.seed is not None else 0,
                          time_limit=spec.time_limit, **options)
    except Exception as exc:  # a failing method is a row, not the end of the sweep
        if interrupted(exc):  # Ctrl-C inside compiled code: the sweep's interrupt, no row
            raise KeyboardInterrupt from exc
        row.update(status=str(Status.ERROR), runtime_s=round(time.perf_counter() - t0, 4),
                   message=f"{type(exc).__name__}: {exc}"[:500].replace("\0", "\\0"))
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
    if sol.status.has_solution and sol.objective is not None:
        end = sol.runtime_s if sol.runtime_s is not None else time.perf_counter() - t0
        row["progress"] = progress_text(incumbents(events, round(end, 4), sol.objective))
    for c in STAT_COLUMNS:
        if c in sol.stats:
            row[c] = sol.stats[c]
    if "message" in sol.stats:
        row["message"] = str(sol.stats["message"])[:500].replace("\0", "\\0")
    row["_solution"] = sol.to_json()
    return row


def incumbents(events: Sequence[tuple[float, float]], runtime_s: float, objective: float
               ) -> list[tuple[float, float]]:
    """A run's incumbents as (time s, cost) points, from the (time s, best) ``events`` its
    method announced and its final checked plan: the last point is always (``runtime_s``,
    ``objective``). A method's running best may be a penalised or unchecked figure; the final
    plan's cost is the truth, and no incumbent of the run was better than it, so a best below
    it counts as it, and an event after ``runtime_s`` (the method's own clock started later
    than the harness's) as at ``runtime_s``. Only improvements are kept."""
    points: list[tuple[float, float]] = []
    for t, best in events:
        cost = max(best, objective)
        if not points or cost < points[-1][1]:
            points.append((min(t, runtime_s), cost))
    if not points or points[-1] != (runtime_s, objective):
        points.append((runtime_s, objective))
    return points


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
        return {r["key"] for r in self.rows()}

    def refuse(self, reason: str) -> MrtaError:
        return MrtaError(f"{display_path(self.path)}: not a results table of mrta compare: "
                         f"{reason}; choose another --out")

    def rows(self) -> list[dict[str, Any]]:
        """The table's rows, each checked (:func:`~mrta.study.results.row_problem`, every run
        once), or the first problem raised, naming its line. A torn last line (a crash in the
        middle of a write) is cut from the file first, once the header shows that the file is
        a results table; nothing else is ever changed here."""
        import csv
        import io

        if not self.path.exists():
            return []
        if not self.path.is_file():
            raise self.refuse("not a regular file")
        try:
            data = self.path.read_bytes()
        except OSError as exc:
            raise self.refuse(f"cannot be read ({exc.strerror})") from None
        body = data.removeprefix(BOM)
        if not body:  # empty, or only a byte-order mark: a table of no rows yet
            return []
        end = body.find(b"\n")
        if end < 0:
            if _csv_line(COLUMNS).encode().startswith(body):  # a header torn while written
                self.path.write_bytes(b"")
                return []
            try:
                body.decode("utf-8")
            except UnicodeDecodeError:
                raise self.refuse("line 1 is not UTF-8 text") from None
            raise self.refuse("no header line")
        header = self._header(body[: end + 1])
        if not data.endswith(b"\n"):  # a torn last line
            data = data[: data.rfind(b"\n") + 1]
            with open(self.path, "r+b") as f:
                f.truncate(len(data))
        if b"\0" in data:
            line = data.count(b"\n", 0, data.index(b"\0")) + 1
            raise self.refuse(f"line {line} holds binary data (a NUL byte)")
        try:
            text = data.decode("utf-8-sig")
        except UnicodeDecodeError as exc:
            line = data.count(b"\n", 0, exc.start) + 1
            raise self.refuse(f"line {line} is not UTF-8 text (byte {data[exc.start]:#04x})") \
                from None
        reader = csv.reader(io.StringIO(text, newline=""))
        out: list[dict[str, Any]] = []
        seen: dict[str, int] = {}
        try:
            if next(reader, None) != header:  # a quote in the header made it span lines
                raise self.refuse("line 1 is not a CSV header")
            start = reader.line_num + 1
            for cells in reader:
                line, start = start, reader.line_num + 1
                if not cells:  # a blank line
                    continue
                where = f"{display_path(self.path)} line {line}"
                if len(cells) != len(header):
                    fields = f"{len(cells)} field{'' if len(cells) == 1 else 's'}"
                    raise MrtaError(f"{where}: {fields} where the header has {len(header)}; "
                                    "fix or delete that line")
                row = dict(zip(header, cells, strict=True))
                problem = row_problem(row)
                if problem:
                    raise MrtaError(f"{where}: {problem}; fix or delete that line")
                if row["key"] in seen:
                    raise MrtaError(f"{where}: the same run as line {seen[row['key']]} "
                                    f"({row['instance']}, {row['method']}, seed "
                                    f"{row.get('seed') or '-'}); delete one of them")
                seen[row["key"]] = line
                out.append(row)
        except csv.Error as exc:
            raise MrtaError(f"{display_path(self.path)} line {reader.line_num}: not a CSV row "
                            f"({exc}); fix or delete that line") from None
        return out

    def _header(self, line: bytes) -> list[str]:
        """The column names of a header line, or the table refused."""
        import csv

        try:
            header = next(csv.reader([line.decode("utf-8-sig")]), [])
        except UnicodeDecodeError:
            raise self.refuse("line 1 is not UTF-8 text") from None
        except csv.Error as exc:
            raise self.refuse(f"line 1 is not a CSV header ({exc})") from None
        missing = [c for c in REQUIRED_COLUMNS if c not in header]
        if missing:
            raise self.refuse(f"no column{'s' if len(missing) > 1 else ''} "
                              f"{', '.join(repr(c) for c in missing)}")
        return header

    def _upgrade(self) -> None:
        """A table written with other columns (an older mrta: before ``collision_mode``, or
        before ``bks_gap``, ``primal_integral`` and ``progress``) is rewritten with today's,
        atomically, before a row is appended to it; a column it lacks is empty, except
        ``collision_mode``, which was "penalty" for every row then. (:func:`finish` fills
        ``bks_gap`` and ``primal_integral`` of every row; a row without ``progress`` counts
        its final plan from its ``runtime_s`` on.)"""
        import csv

        with open(self.path, newline="", encoding="utf-8-sig") as f:
            header = next(csv.reader(f), None)
        if header == COLUMNS:
            return
        rows = self.rows()
        for r in rows:
            if not r.get("collision_mode"):
                r["collision_mode"] = "penalty"
        write_table(self.path, rows)

    def append(self, row: dict[str, Any]) -> None:
        new = not self.path.exists() or self.path.stat().st_size == 0
        if not new:
            self._upgrade()
        text = (_csv_line(COLUMNS) if new else "") + _csv_line([row.get(c) for c in COLUMNS])
        fd = os.open(self.path, os.O_WRONLY | os.O_APPEND | os.O_CREAT, 0o644)
        try:
            os.write(fd, text.encode("utf-8"))  # one write: the row lands whole or not at all
            os.fsync(fd)
        finally:
            os.close(fd)

    def save_solution(self, row: dict[str, Any], text: str) -> str:
        """Write a run's solution into ``OUT.solutions/``; returns its path from the table's
        folder. The name is :func:`solution_name`'s."""
        self.folder.mkdir(parents=True, exist_ok=True)
        name = solution_name(row)
        write_text_atomic(self.folder / name, text)
        return str(Path(self.folder.name) / name)


BOM = "\ufeff".encode()


def safe_stem(text: str, limit: int = 80) -> str:
    """A file-name stem from a name: letters, digits, '.', '_' and '-' only (as ``mrta solve``
    names its files)."""
    stem = re.sub(r"[^A-Za-z0-9._-]+", "_", text).strip("._")[:limit]
    return stem or "instance"


def solution_name(row: Mapping[str, Any]) -> str:
    """``INSTANCE.METHOD[.sSEED].HASH8.json``: the instance's and the method's names made safe
    for a file (:func:`safe_stem`) and the instance's content hash, which tells two instances of
    one safe name apart (it covers the name too); a name changed on the way, or a method run
    with options other than none, also gets a short hash of the name and options, so that
    ``a/b`` and ``a_b``, or two option sets, never share a file."""
    inst, method = str(row["instance"]), str(row["method"])
    seed = "" if row.get("seed") in (None, "") else f".s{int(row['seed'])}"
    stem = f"{safe_stem(inst)}.{safe_stem(method, 40)}{seed}.{str(row['instance_hash'])[:8]}"
    params = str(row.get("params") or "{}")
    if safe_stem(inst) != inst or safe_stem(method, 40) != method or params != "{}":
        stem += "." + hashlib.sha256(f"{inst}|{method}|{params}".encode()).hexdigest()[:8]
    return stem + ".json"


def write_table(path: Path, rows: Iterable[Mapping[str, Any]]) -> None:
    """The whole table (today's :data:`COLUMNS`), written atomically (:mod:`mrta.files`)."""
    with atomic_open(path, "w", encoding="utf-8", newline="") as f:
        f.write(_csv_line(COLUMNS))
        for r in rows:
            f.write(_csv_line([r.get(c) for c in COLUMNS]))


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
            reference: str | Path | Mapping[str, float] | None = None,
            best_known: Mapping[str, float] | None = None) -> Path:
    """Run the sweep, appending rows to ``out``; then fill gaps and write the summary and the
    method pairs.

    ``reference`` is a CSV of known optima, bounds or best known costs
    (:func:`~mrta.study.results.read_references`), or its bounds as {instance name: bound};
    gaps use the best of its bounds and the table's own. ``best_known`` ({instance name: cost})
    gives known costs for ``bks_gap`` and ``primal_integral``; by default a CSV
    ``reference``'s (its ``best_known`` and ``optimum`` columns). Returns the path of the
    summary CSV.
    """
    for name in method_names:
        methods.get(name)
    if scheduler is not None:
        check_scheduler(scheduler)
    ref: Mapping[str, float] | None
    if isinstance(reference, str | Path):
        ref, known = read_references(reference)
        best_known = known if best_known is None else best_known
    else:
        ref = reference
    instances = [read_instance(p) for p in instance_paths]
    log = ResultLog(Path(out))
    with log.locked():
        return _sweep(log, instances, method_names, seeds, time_limit, jobs, scheduler, params,
                      progress, on_row, ref, best_known)


def check_scheduler(address: str) -> None:
    """Refuse, before any work, an address Dask cannot parse (it would say so only once the
    runs are planned, in its own words)."""
    try:
        from distributed.comm.addressing import get_address_host_port, parse_address
    except ImportError:
        raise MrtaError("--scheduler needs Dask: pip install 'mrta[dist]'") from None
    try:
        scheme, _ = parse_address(address)
        if scheme != "inproc":  # an in-process scheduler has no host and port
            _, port = get_address_host_port(address)
            if not 0 < port < 65536:
                raise ValueError(port)
    except (ValueError, TypeError):
        raise MrtaError("--scheduler: expected a dask scheduler address such as "
                        f"tcp://host:8786, got {show(address)}") from None


def usable_cores() -> int:
    """The cores this process may run on (its affinity, which a container or taskset sets)."""
    try:
        return len(os.sched_getaffinity(0)) or 1
    except AttributeError:  # not on Linux
        return os.cpu_count() or 1


def _sweep(log: ResultLog, instances: Sequence[Instance], method_names: Sequence[str],
           seeds: Sequence[int], time_limit: float | None, jobs: int, scheduler: str | None,
           params: dict[str, dict[str, Any]] | None, progress: bool,
           on_row: Callable[[dict[str, Any]], None] | None,
           reference: Mapping[str, float] | None = None,
           best_known: Mapping[str, float] | None = None) -> Path:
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
    return finish(log, reference, best_known)


def _run(todo: list[RunSpec], record: Callable[[dict[str, Any]], None], *, jobs: int,
         scheduler: str | None, progress: bool, skipped: int) -> None:
    from tqdm import tqdm

    workers = min(jobs, len(todo), usable_cores())
    if workers < jobs and not scheduler:
        runs, cores = len(todo), usable_cores()
        print(f"note: --jobs {jobs}: running {workers} at once ({runs} run"
              f"{'' if runs == 1 else 's'} to do, {cores} core{'' if cores == 1 else 's'})",
              file=sys.stderr)

    bar = tqdm(total=len(todo) + skipped, initial=skipped, unit="run", disable=not progress,
               file=sys.stderr, desc="compare")
    try:
        if scheduler:
            _run_dask(todo, record, scheduler, bar)
        elif workers > 1:
            from concurrent.futures import ProcessPoolExecutor, as_completed

            with ProcessPoolExecutor(max_workers=workers) as pool:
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
    except ValueError:  # an address check_scheduler let through
        raise MrtaError("--scheduler: expected a dask scheduler address such as "
                        f"tcp://host:8786, got {show(address)}") from None
    try:
        futures = client.map(execute, todo, pure=False)
        for fut in as_completed(futures):
            record(fut.result())
            bar.update()
    finally:
        client.close()


# -- gaps and summaries -------------------------------------------------------------------


def finish(log: ResultLog, reference: Mapping[str, float] | None = None,
           best_known: Mapping[str, float] | None = None) -> Path:
    """Fill the columns that depend on the whole table, rewrite the CSV atomically, and write
    the summary and the method pairs; returns the summary's path.

    - ``gap``: against each instance's best proven bound (the table's and ``reference``'s).
    - ``bks_gap``: ``(objective - best known) / best known``, a fraction, where best known is
      the instance's lowest checked cost in the table, or ``best_known``'s ({instance name:
      cost}) where lower; empty without a plan.
    - ``primal_integral`` (s): Berthold's (2013) integral of the primal gap against that same
      best known cost over [0, ``time_limit``], or over [0, ``runtime_s``] where the run had no
      limit or ran past it (:func:`~mrta.study.results.horizon`); the incumbent over time is
      the row's ``progress`` (:func:`~mrta.study.results.run_progress`). 0 for a run at the
      best known cost from the start; the whole span for a run without a plan.
    """
    import pandas as pd

    rows = log.rows()
    if reference:
        check_reference(rows, reference)
    bounds = best_bounds(rows, reference)
    if best_known:
        check_best_known(rows, best_known, bounds)
    known = best_known_costs(rows, best_known)
    for r in rows:
        key = instance_key(r)
        g = gap(r.get("objective"), bounds.get(key))
        r["gap"] = "" if g is None else f"{g:.6g}"
        solved = r.get("status") in SOLVED
        b = bks_gap(r.get("objective") if solved else None, known.get(key))
        r["bks_gap"] = "" if b is None else f"{b:.6g}"
        span = horizon(r)
        r["primal_integral"] = "" if span is None else \
            f"{primal_integral(run_progress(r), known.get(key), span):.6g}"
    write_table(log.path, rows)
    table = pd.DataFrame(rows, columns=COLUMNS)
    summary = summarise(table, bounds)
    path = summary_path(log.path)
    with atomic_path(path) as tmp:
        summary.to_csv(tmp, index=False)
    with atomic_path(pairs_path(log.path)) as tmp:
        stats.pairwise(table).to_csv(tmp, index=False)
    return path
