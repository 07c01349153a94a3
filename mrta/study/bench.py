"""mrta-bench: the project's fixed, versioned set of instances, its named suites, and the table
of best known plans and proven bounds that gaps are measured against.

The set lives in ``instances/bench/`` of a clone (made by ``instances/bench/make.py`` from the
MovingAI maps and fixed seeds; every file embeds its grid, so a clone without the maps still
has it). ``index.csv`` there lists each instance with what it is (family, map, tasks, fleet,
battery, waits, collision mode, seed); ``bks.csv`` holds the best known cost of each, the run
that found it (its plan beside it in ``plans/``) and the best proven lower bound. A suite is a
named subset of the index with the seeds and time limit that ``mrta compare --suite NAME``
uses unless told otherwise.
"""

from __future__ import annotations

import csv
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from pathlib import Path

from mrta.errors import MrtaError, display_path, show

INDEX = "index.csv"
BKS = "bks.csv"
PLANS = "plans"
INDEX_COLUMNS = ["instance", "file", "family", "map", "tasks", "robots", "battery",
                 "allow_wait", "collision_mode", "seed", "instance_hash"]
BKS_COLUMNS = ["instance", "tasks", "collision_mode", "best_known", "best_method",
               "best_time_limit", "best_seed", "plan", "bound", "bound_method",
               "bound_time_limit", "optimal", "instance_hash"]
# The folder of the clone this module was imported from (``mrta/study/bench.py`` -> root).
CLONE_BENCH = Path(__file__).resolve().parents[2] / "instances" / "bench"


@dataclass(frozen=True)
class Suite:
    name: str
    description: str
    seeds: str  # as --seeds takes them
    time_limit: float  # seconds per run
    select: Callable[[Mapping[str, str]], bool]

    def __str__(self) -> str:
        return (f"{self.name}: {self.description} (seeds {self.seeds}, "
                f"{self.time_limit:g} s a run)")


def _tasks(row: Mapping[str, str]) -> int:
    return int(row["tasks"])


SUITES: dict[str, Suite] = {s.name: s for s in (
    Suite("small", "up to 20 tasks, both collision modes", "1-3", 5.0,
          lambda r: _tasks(r) <= 20),
    Suite("medium", "40 to 100 tasks, both collision modes", "1-3", 20.0,
          lambda r: 40 <= _tasks(r) <= 100),
    Suite("large", "200 to 1000 tasks, both collision modes", "1", 30.0,
          lambda r: _tasks(r) >= 200),
    Suite("forbid", "up to 100 tasks, collisions.mode = 'forbid' only", "1-3", 20.0,
          lambda r: r["collision_mode"] == "forbid" and _tasks(r) <= 100),
    Suite("penalty", "up to 100 tasks, the paper's penalised collisions only", "1-3", 20.0,
          lambda r: r["collision_mode"] == "penalty" and _tasks(r) <= 100),
    Suite("all", "every instance of the set", "1", 30.0, lambda r: True),
)}


def describe_suites() -> str:
    """One line per suite, for ``--help``."""
    return "; ".join(str(s) for s in SUITES.values())


def find_bench(path: str | Path | None = None) -> Path:
    """The bench folder: ``path`` if given, else ``instances/bench`` in the current folder, else
    the one of the clone mrta runs from. Raises MrtaError where none holds an ``index.csv``."""
    if path is not None:
        folder = Path(path)
        if not (folder / INDEX).is_file():
            raise MrtaError(f"--bench {display_path(folder)}: no {INDEX} there (a bench folder "
                            "is instances/bench of an mrta clone)")
        return folder
    for folder in (Path.cwd() / "instances" / "bench", CLONE_BENCH):
        if (folder / INDEX).is_file():
            return folder
    raise MrtaError("--suite: no instances/bench/ here or in the clone mrta runs from; run it in "
                    "an mrta clone or give --bench DIR")


def read_index(folder: Path) -> list[dict[str, str]]:
    """The rows of the bench's index, each checked for its columns and its file."""
    path = folder / INDEX
    with open(path, newline="", encoding="utf-8") as f:
        reader = csv.DictReader(f)
        missing = [c for c in INDEX_COLUMNS if c not in (reader.fieldnames or [])]
        if missing:
            raise MrtaError(f"{display_path(path)}: no column {', '.join(missing)}; not an "
                            "mrta-bench index")
        rows = list(reader)
    for k, r in enumerate(rows, start=2):
        if not (folder / r["file"]).is_file():
            raise MrtaError(f"{display_path(path)} line {k}: {show(r['file'])} is absent")
    return rows


def suite_instances(name: str, folder: Path) -> list[Path]:
    """The instance files of suite ``name``, in the index's order."""
    suite = get_suite(name)
    return [folder / r["file"] for r in read_index(folder) if suite.select(r)]


def get_suite(name: str) -> Suite:
    if name not in SUITES:
        raise MrtaError(f"--suite {show(name)}: expected one of {', '.join(SUITES)}")
    return SUITES[name]


def bks_path(folder: Path) -> Path:
    return folder / BKS


def read_bks(folder: Path) -> dict[str, dict[str, str]]:
    """bks.csv as {instance name: its row} (empty where the file is absent)."""
    path = bks_path(folder)
    if not path.is_file():
        return {}
    with open(path, newline="", encoding="utf-8") as f:
        return {r["instance"]: r for r in csv.DictReader(f)}
