"""Regenerate instances/optima.csv (the proven optimum of every instance in instances/small) and
instances/variants/optima.csv (the same for the rule variants motion.corner_cutting and
tasks.pass_through, kept apart so that instances/optima.csv stays the small set's table).

    python tests/make_optima.py

Each optimum is proven by the exhaustive joint-state search of tests/brute.py (independent of
every solver). The columns give the cost, and the robots, moves and collisions of one optimal
solution (ties between optima may differ in those).
"""

from __future__ import annotations

import csv
import sys
import time
from pathlib import Path

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE))

from brute import brute_force  # noqa: E402

import mrta  # noqa: E402

COLUMNS = ["instance", "optimum", "moves", "collisions", "proven_by"]


def main() -> None:
    for folder, out in (("small", HERE.parent / "instances" / "optima.csv"),
                        ("variants", HERE.parent / "instances" / "variants" / "optima.csv")):
        write(sorted((HERE.parent / "instances" / folder).glob("*.toml")), out)


def write(paths: list[Path], out: Path) -> None:
    rows = []
    for path in paths:
        inst = mrta.read_instance(path)
        t0 = time.perf_counter()
        cost, moves, collisions = brute_force(inst)
        print(f"{inst.name}: {cost:g} ({time.perf_counter() - t0:.1f} s)", file=sys.stderr)
        rows.append({"instance": inst.name, "optimum": round(cost, 6), "moves": moves,
                     "collisions": collisions, "proven_by": "exhaustive search (tests/brute.py)"})
    with open(out, "w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=COLUMNS, lineterminator="\n")
        w.writeheader()
        w.writerows(rows)
    print(f"wrote {out}", file=sys.stderr)


if __name__ == "__main__":
    main()
