"""The paper's 30-run statistics beside ours: python reports/paper_table.py reports/paper"""

from __future__ import annotations

import sys
from pathlib import Path

import pandas as pd

from mrta.cli.solve import runs_statistics

# Li & Li (2017), section 4: 30 runs of their GA in MATLAB on their (blocked) layout
PAPER = {"distance": (86.13, 90, 80, 2.36), "total cost": (357.62, 364, 340, 5.51),
         "run time s": (33.65, 37.86, 29.96, 2.39)}


def main() -> None:
    folder = Path(sys.argv[1])
    print("# The paper's 30-run table, side by side\n")
    print("Paper: Li & Li (2017), 30 runs of their GA (population 50, 100 generations) in "
          "MATLAB, on their Figure 1 layout with its gray cells blocked; 3 robots in every "
          "reported solution. Ours: `mrta runs instances/paper/li2017-open.toml --runs 30` "
          "(seeds 1-30) on the same depot, tasks and costs with **every cell free**, since the "
          "gray cells are lost from our copy of the paper. Free cells make legs shorter, so two "
          "robots suffice and every figure is lower; the run times differ by language and "
          "machine as well. docs/paper.md checks the paper's figures against each other (its "
          "routes V1-V3 need at least 87 moves on any layout, so they cost at least 354, not "
          "340), and `sensitivity.md` solves the case on layouts with gray cells.\n")
    print("| quantity | statistic | paper GA | ga (ours) | hga (ours) |")
    print("| --- | --- | --- | --- | --- |")
    ours = {m: {r[0]: r[1:] for r in runs_statistics(pd.read_csv(folder / f"{m}-runs.csv"))}
            for m in ("ga", "hga")}
    for q, vals in PAPER.items():
        for k, stat in enumerate(("mean", "max", "min", "std")):
            cells = [f"{ours[m][q][k]:.2f}" for m in ("ga", "hga")]
            print(f"| {q} | {stat} | {vals[k]:g} | {cells[0]} | {cells[1]} |")
    for m in ("ga", "hga"):
        t = pd.read_csv(folder / f"{m}-runs.csv")
        used = t["robots_used"].value_counts().sort_index()
        print(f"\n{m}: robots used " + ", ".join(f"{k} in {v} runs" for k, v in used.items())
              + f"; runs at cost 244 (the proven optimum): {(t['objective'] == 244).sum()} of "
              f"{len(t)}.")


if __name__ == "__main__":
    main()
