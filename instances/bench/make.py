"""Make mrta-bench: every instance file of instances/bench/ and its index.csv, from the MovingAI
maps in ../shared/maps/ (and the paper's case in instances/paper/) with fixed seeds.

    python instances/bench/make.py          # writes the files; the same files every time
    python instances/bench/make.py --check  # regenerates in memory, says which file differs

Each family is a map with a battery, a fleet rule and whether robots may wait; each size of a
family is one instance in the paper's penalised collision mode and one in
``collisions.mode = "forbid"`` (with waits allowed, which collision-free plans need: a forbid
instance has the same depot and tasks as its penalty twin). The fleet is ``max(min_robots,
tasks // 10)`` robots; each instance's generator checks that the fleet can serve every task
within the battery (mrta.study.generate). The seed is 11 for every generated instance: the
seeds the methods were tuned on are 1-3, so the set is held out from them.
"""

from __future__ import annotations

import argparse
import csv
import dataclasses
import io
import sys
from dataclasses import dataclass
from pathlib import Path
from typing import Any

HERE = Path(__file__).resolve().parent
ROOT = HERE.parent.parent
MAPS = ROOT.parent / "shared" / "maps"
PAPER = ROOT / "instances" / "paper" / "li2017-open.toml"
SEED = 11
VERSION = "mrta-bench 1.0 (2026-12-16)"
MOVINGAI = ("MovingAI benchmark map (Sturtevant 2012, https://movingai.com/benchmarks/; the MAPF "
            "set of Stern et al. 2019)")


@dataclass(frozen=True)
class Family:
    name: str  # the family's short name in the index
    map: str  # a MovingAI map of ../shared/maps
    battery: int
    allow_wait: bool  # in penalty mode; forbid instances always allow waits
    min_robots: int
    sizes: tuple[int, ...]


FAMILIES = (
    Family("random", "random-32-32-20", 120, False, 4, (10, 20, 40, 100, 200, 400)),
    Family("room", "room-32-32-4", 120, False, 4, (10, 20, 40, 100)),
    Family("maze", "maze-32-32-2", 200, False, 4, (10, 20, 40, 100)),
    Family("warehouse", "warehouse-10-20-10-2-1", 300, True, 6, (10, 20, 40, 100, 200, 400)),
    Family("warehouse-large", "warehouse-20-40-10-2-2", 600, True, 20, (200, 400, 1000)),
    Family("city", "Berlin_1_256", 600, True, 10, (20, 100, 400, 1000)),
    Family("game", "den520d", 600, True, 10, (40, 200)),
)
MODES = ("penalty", "forbid")


def stem(base: str, tasks: int, wait: bool, mode: str) -> str:
    return f"{base}-{tasks}t-{'wait' if wait else 'nowait'}-{mode}"


def build() -> list[tuple[dict[str, object], str]]:
    """Every instance as (its index row, its TOML text), in the index's order."""
    from mrta.instance import read_instance

    out: list[tuple[dict[str, object], str]] = []
    paper = read_instance(PAPER)
    for mode in MODES:
        name = stem("li2017-open", paper.n_tasks, False, mode)
        inst = dataclasses.replace(paper, collision_mode=mode, name=name, description=(
            f"{VERSION}: the case study of Li & Li (2017) as instances/paper/li2017-open.toml "
            "(every cell free: the paper's gray cells are lost in this project's copy), "
            f"collisions.mode = {mode!r}"))
        out.append((_row(inst, "paper", "(paper)", None, f"{name}.toml"), inst.to_toml()))
    for fam in FAMILIES:
        for tasks in fam.sizes:
            for mode in MODES:
                out.append(generated(fam, tasks, mode))
    return out


def generated(fam: Family, tasks: int, mode: str) -> tuple[dict[str, object], str]:
    """One instance of a family: its index row and its TOML text."""
    from mrta.study.generate import generate_instance

    path = MAPS / f"{fam.map}.map"
    if not path.is_file():
        sys.exit(f"{path} is absent: mrta-bench is made from the maps in ../shared/maps")
    wait = fam.allow_wait or mode == "forbid"
    name = stem(fam.map, tasks, wait, mode)
    robots = max(fam.min_robots, tasks // 10)
    inst = generate_instance(map_path=path, tasks=tasks, robots=robots, battery=fam.battery,
                             seed=SEED, allow_wait=wait, collision_mode=mode, name=name)
    inst = dataclasses.replace(inst, description=(
        f"{VERSION}: {tasks} tasks on {fam.map}.map, a {MOVINGAI}, drawn by mrta generate with "
        f"seed {SEED}; {robots} robots, battery {fam.battery}, waits "
        f"{'allowed' if wait else 'not allowed'}, collisions.mode = {mode!r}. Regenerate with "
        "python instances/bench/make.py"))
    return _row(inst, fam.name, fam.map, SEED, f"{name}.toml"), inst.to_toml()


def _row(inst: Any, family: str, map_name: str, seed: int | None, file: str) -> dict[str, object]:
    return {"instance": inst.name, "file": file, "family": family, "map": map_name,
            "tasks": inst.n_tasks, "robots": inst.robots, "battery": inst.battery,
            "allow_wait": str(inst.allow_wait).lower(), "collision_mode": inst.collision_mode,
            "seed": "" if seed is None else seed, "instance_hash": inst.content_hash()}


def index_text(rows: list[dict[str, object]]) -> str:
    from mrta.study.bench import INDEX_COLUMNS

    buf = io.StringIO()
    w = csv.DictWriter(buf, fieldnames=INDEX_COLUMNS, lineterminator="\n")
    w.writeheader()
    w.writerows(rows)
    return buf.getvalue()


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--check", action="store_true",
                    help="write nothing; exit 1 naming each file that differs from a fresh build")
    args = ap.parse_args()
    from mrta.files import write_text_atomic

    made = build()
    files = {str(row["file"]): text for row, text in made}
    files["index.csv"] = index_text([row for row, _ in made])
    if args.check:
        differ = [f for f, text in files.items()
                  if not (HERE / f).is_file() or (HERE / f).read_text(encoding="utf-8") != text]
        for f in differ:
            print(f"differs: {f}")
        print(f"{len(files) - len(differ)} of {len(files)} files as made")
        return 1 if differ else 0
    for f, text in files.items():
        write_text_atomic(HERE / f, text)
    print(f"wrote {len(made)} instances and index.csv to {HERE}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
