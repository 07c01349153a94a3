"""How the time-expanded MILP grows and how long HiGHS takes, family by family.

    python benchmarks/milp_scaling.py [--time-limit 60] [--families side,tasks,robots,battery]
    python benchmarks/milp_scaling.py --switches     # what each strengthening does to one model
    python benchmarks/milp_scaling.py --seeds 1-5    # the base 8x8 case, seed by seed
    python benchmarks/milp_scaling.py --memory       # measure what milp.model.estimate assumes

``--memory`` builds models from 0.5 to 13 million nonzeros, each in a fresh process, passes
them to HiGHS through each back end with a 0.5 s limit, and prints peak memory and seconds per
nonzero: building, passing (cvxpy's compile, highspy's copy) and HiGHS' overrun of its limit
(its presolve does not watch the clock). The constants in milp/model.py come from this table.

Instances are generated (seed 1 unless --seed): an 8x8 grid with 6 blocked cells, 5 tasks,
3 robots, battery 24, service 2, costs 60/2/0.6, no waits, varied one parameter at a time.
Each row: variables, constraints, build s, cvxpy compile s, HiGHS s, status, gap, and the share
of the HiGHS time that building and compiling took.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import subprocess
import sys
import time

from _common import print_table

from mrta import milp
from mrta.instance import Instance
from mrta.milp import Options, build
from mrta.study.generate import generate_instance

BASE = {"side": 8, "tasks": 5, "robots": 3, "battery": 24}
FAMILIES = {"side": [6, 8, 10, 12], "tasks": [3, 5, 7, 9], "robots": [2, 3, 4, 5],
            "battery": [16, 24, 32, 40]}


def instance(seed: int, side: int, tasks: int, robots: int, battery: int) -> Instance:
    blocked = 6 / 64  # the 8x8 case's 6 cells, the same share on every side
    return generate_instance(size=(side, side), blocked_ratio=blocked, tasks=tasks,
                             robots=robots, battery=battery, seed=seed)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--time-limit", type=float, default=60.0)
    ap.add_argument("--families", default="side,tasks,robots,battery")
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--switches", action="store_true")
    ap.add_argument("--seeds", help="solve the base case for these seeds (e.g. 1-5) instead")
    ap.add_argument("--bare", action="store_true",
                    help="solve with every strengthening switched off (the direct model)")
    ap.add_argument("--memory", action="store_true",
                    help="measure peak memory and seconds per nonzero of build + HiGHS")
    ap.add_argument("--child", nargs=6, help=argparse.SUPPRESS)
    args = ap.parse_args()
    if args.child:
        return measure_child(*args.child)
    if args.memory:
        return memory()
    if args.switches:
        return switches(args.seed)
    opts = Options(prune=False, symmetry=False, robot_lower_bound=False, robot_upper_bound=False,
                   cutoff=False, routing_bound=False) if args.bare else Options()
    if args.seeds:
        from mrta.study.harness import parse_seeds

        runs = [("seed", seed, dict(BASE), seed) for seed in parse_seeds(args.seeds)]
    else:
        runs = [(family, value, dict(BASE, **{family: value}), args.seed)
                for family in args.families.split(",") for value in FAMILIES[family]]
    rows = []
    for family, value, params, seed in runs:
        inst = instance(seed, **params)
        t0 = time.perf_counter()
        sol = milp.solve(inst, time_limit=args.time_limit, options=opts)
        total = time.perf_counter() - t0
        st = sol.stats
        highs = float(st.get("solve_s", 0.0))
        overhead = float(st.get("build_s", 0.0)) + float(st.get("compile_s", 0.0))
        rows.append([family, value, st.get("variables"), st.get("constraints"),
                     st.get("robots"), st.get("build_s"), st.get("compile_s"), highs,
                     round(total, 2), str(sol.status),
                     None if sol.gap is None else f"{100 * sol.gap:.2f}%",
                     f"{100 * overhead / highs:.1f}%" if highs > 0 else None])
    print_table(["family", "value", "variables", "constraints", "robot copies", "build s",
                 "compile s", "HiGHS s", "total s", "status", "gap", "build+compile/HiGHS"],
                rows)


MEMORY_CASES = [  # (side, tasks, robots, battery, robot copies)
    (12, 7, 4, 40, 4), (16, 8, 5, 60, 5), (24, 10, 4, 100, 3), (32, 12, 6, 150, 4),
]


def memory() -> None:
    """One fresh process per (model, back end): peak memory and seconds per nonzero."""
    rows = []
    for case in MEMORY_CASES:
        for backend in ("cvxpy", "highspy"):
            out = subprocess.run([sys.executable, __file__, "--child", backend,
                                  *(str(c) for c in case)],
                                 capture_output=True, text=True, check=False)
            if out.returncode:
                print(f"{case} {backend} failed: {out.stderr.strip()[-300:]}", file=sys.stderr)
                continue
            r = json.loads(out.stdout.strip().splitlines()[-1])
            nnz = r["nonzeros"]
            rows.append([*case, backend, nnz, r["columns"] + r["rows"],
                         round(r["peak_gb"], 3), round(r["peak_gb"] * 2**30 / nnz),
                         round(r["estimate_gb"], 3), round(1e9 * r["build_s"] / nnz),
                         round(1e9 * r["pass_s"] / nnz), round(1e9 * r["overrun_s"] / nnz),
                         round(r["estimate_s"], 2), round(r["build_s"] + r["pass_s"]
                                                          + r["overrun_s"], 2)])
    print_table(["side", "tasks", "robots", "battery", "copies", "backend", "nonzeros",
                 "columns+rows", "peak GB", "bytes/nz", "estimate GB", "build ns/nz",
                 "pass ns/nz", "HiGHS overrun ns/nz", "estimate s", "measured s"], rows)


def measure_child(backend: str, side: str, tasks: str, fleet: str, battery: str,
                  copies: str) -> None:
    """(in a fresh process) build, pass to HiGHS, run it 0.5 s; print the figures as JSON."""
    import resource

    from mrta.milp.model import estimate
    from mrta.milp.solver import solve_model

    robots = int(copies)
    inst = instance(1, int(side), int(tasks), int(fleet), int(battery))
    __import__(backend)
    _ = inst.paths
    base = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss * 1024
    size = estimate(inst, robots=robots, cutoff=True)
    t0 = time.perf_counter()
    model = build(inst, robots=robots, cutoff=1e6)
    build_s = time.perf_counter() - t0
    raw = solve_model(model, backend=backend, time_limit=0.5)
    peak = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss * 1024 - base
    print(json.dumps({"nonzeros": size.nonzeros, "columns": size.columns, "rows": size.rows,
                      "peak_gb": peak / 2**30, "estimate_gb": size.memory_bytes(backend) / 2**30,
                      "estimate_s": size.seconds(backend), "build_s": build_s,
                      "pass_s": raw.get("compile_s", 0.0),
                      "overrun_s": max(0.0, raw.get("solve_s", 0.0) - 0.5)}))


def switches(seed: int) -> None:
    """Model size with everything off, each switch alone, and everything on."""
    inst = instance(seed, **BASE)
    bare = Options(prune=False, symmetry=False, robot_lower_bound=False,
                   robot_upper_bound=False, cutoff=False, routing_bound=False)
    rows = []
    incumbent = milp.solve(inst, time_limit=60).objective
    for label, opts in [("all off", bare), *[(f"{s} only", dataclasses.replace(bare, **{s: True}))
                                             for s in ("prune", "symmetry", "robot_lower_bound")],
                        ("all on", Options())]:
        robots = inst.robots
        m = build(inst, robots=robots, options=opts)
        fixed = int((m.upper == 0).sum() + (m.lower == 1).sum())
        rows.append([label, robots, m.stats["variables"], m.stats["constraints"],
                     m.stats["nonzeros"], fixed])
    ub = milp.robots_upper_bound(inst, float(incumbent or 0))
    m = build(inst, robots=ub, options=Options())
    rows.append([f"all on, robots <= {ub} (incumbent {incumbent:g})", ub, m.stats["variables"],
                 m.stats["constraints"], m.stats["nonzeros"],
                 int((m.upper == 0).sum() + (m.lower == 1).sum())])
    print(f"{inst.name}")
    print_table(["model", "robot copies", "variables", "constraints", "nonzeros",
                 "fixed by symmetry/bounds"], rows)


if __name__ == "__main__":
    main()
