"""Commands on instance and plan files: info, check, generate, export."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from mrta.cli.args import (
    EXIT_INFEASIBLE,
    EXIT_OK,
    Commands,
    UsageError,
    conflicts,
    non_negative_int,
    positive_int,
    size,
)
from mrta.collisions import MODES, PAPER_CONFLICTS, describe
from mrta.formats.vrplib import FORMATS, ExportError, write_vrplib
from mrta.grid import UNREACHABLE
from mrta.instance import read_instance
from mrta.paths.costs import ABSENT_ARC
from mrta.solution import read_solution
from mrta.study.generate import generate_instance
from mrta.validate import validate


def cmd_info(args: argparse.Namespace) -> int:
    inst = read_instance(args.instance)
    g = inst.grid
    print(f"instance      {inst.name}")
    if inst.description:
        print(f"description   {inst.description}")
    print(f"grid          {inst.width} x {inst.height}, {int(g.free.sum())} free cells, "
          f"{len(inst.blocked)} blocked, {inst.connectivity}-connected")
    r, c = g.rc(inst.depot)
    print(f"depot         {inst.serial(inst.depot)}  [{r}, {c}]")
    print(f"tasks         {inst.n_tasks}: {' '.join(str(inst.serial(t)) for t in inst.tasks)}")
    print(f"service time  {inst.service_time}")
    print(f"robots        {inst.robots} available, battery {inst.battery}, fixed cost "
          f"{inst.fixed_cost:g}, distance cost {inst.distance_cost:g}")
    print(f"motion        waits {'allowed' if inst.allow_wait else 'not allowed'}, corners "
          f"{'may be cut' if inst.corner_cutting else 'not cut'}, task cells "
          f"{'passable' if inst.pass_through else 'entered only to serve'}")
    mode = ("forbidden (collisions.mode = 'forbid': a plan with one is infeasible)"
            if inst.forbid else f"paid for, penalty {inst.penalty:g} each")
    print(f"collisions    {', '.join(inst.conflicts) or 'none counted'}, {mode}")
    for rule in inst.collision_rules:
        print(f"  {rule.name:<12}{rule.description}")
    print(f"robots needed at least {inst.robots_lower_bound()} (battery and service time)")
    d = inst.paths.matrix
    if inst.n_tasks <= args.max_matrix:
        labels = [f"D{inst.serial(inst.depot)}"] + [str(inst.serial(t)) for t in inst.tasks]
        width = max(len(x) for x in labels) + 1
        print(f"distance matrix (moves; shortest paths, {inst.paths.method}):")
        print(" " * width + "".join(f"{x:>{width}}" for x in labels))
        for label, row in zip(labels, d, strict=True):
            print(f"{label:>{width}}" + "".join(
                f"{'-' if v >= UNREACHABLE else v:>{width}}" for v in row))
        if (d >= UNREACHABLE).any():
            print("  - : no leg (the only way between the two passes the depot)")
    else:
        print(f"distance matrix: {d.shape[0]} x {d.shape[1]} (not printed; --max-matrix "
              f"{inst.n_tasks} prints it); depot-task distances {int(d[0, 1:].min())}.."
              f"{int(d[0, 1:].max())}")
    return EXIT_OK


def cmd_check(args: argparse.Namespace) -> int:
    inst = read_instance(args.instance)
    sol = read_solution(args.solution)
    report = validate(inst, sol)
    if sol.instance and sol.instance != inst.name:
        print(f"note: the solution names instance {sol.instance!r}, checked against "
              f"{inst.name!r}")
    print(f"robots used   {report.robots_used}")
    print(f"distance      {report.distance} moves ({report.waits} waits)")
    by_rule = ", ".join(f"{name} {n}" for name, n in report.by_rule.items())
    print(f"collisions    {report.collisions} ({by_rule}; counted: "
          f"{', '.join(inst.conflicts) or 'none'}"
          f"{'; forbidden: collisions.mode = forbid' if inst.forbid else ''})")
    print(f"cost          {report.cost:g}"
          + ("" if sol.objective is None else f" (claimed {sol.objective:g})"))
    returns = ", ".join(str(t) for t in report.return_times)
    print(f"returns at    t = {returns or '-'} (battery {inst.battery})")
    if report.feasible:
        print("feasible" + (", collision-free" if report.collision_free else ""))
        return EXIT_OK
    print(f"infeasible: {len(report.violations)} violation(s)")
    for v in report.violations:
        print(f"  {v}")
    return EXIT_INFEASIBLE


def cmd_generate(args: argparse.Namespace) -> int:

    if args.map is not None and args.blocked_ratio:
        raise UsageError("--blocked-ratio goes with --size, not with --map")
    if args.scen is not None and args.map is None:
        raise UsageError("--scen goes with --map (the scenario's map)")
    if args.seed is None and args.scen is None:
        raise UsageError("--seed is required (the same seed gives the same file)")
    inst = generate_instance(
        tasks=args.tasks, robots=args.robots, battery=args.battery,
        seed=0 if args.seed is None else args.seed,
        map_path=args.map, scen_path=args.scen, size=args.size, blocked_ratio=args.blocked_ratio,
        service_time=args.service_time, connectivity=args.connectivity,
        allow_wait=args.allow_wait, conflicts=args.conflicts, collision_mode=args.collisions,
        corner_cutting=args.corner_cutting, pass_through=args.pass_through, name=args.name)
    text = inst.to_toml()
    if args.out:
        Path(args.out).write_text(text, encoding="utf-8")
        print(f"wrote {args.out}: {inst.name}", file=sys.stderr)
    else:
        sys.stdout.write(text)
    return EXIT_OK


def cmd_export(args: argparse.Namespace) -> int:
    """``mrta export``: read the instance, write the relaxation, say where."""
    if args.format not in FORMATS:
        raise ExportError(f"--format {args.format}: expected one of {', '.join(FORMATS)}")
    instance = read_instance(args.instance)
    out = args.out if args.out is not None else f"{Path(args.instance).stem}.vrp"
    write_vrplib(instance, out)
    print(f"wrote {out}", file=sys.stderr)
    return EXIT_OK


HELP = "write an instance's routing relaxation for other solvers (VRPLIB)"


DESCRIPTION = (
    "Write the routing relaxation of an instance (no collisions): the depot and the tasks as "
    "nodes, shortest-path moves as an explicit full matrix, service steps, the battery as the "
    "vehicles' maximum duration, the robots as vehicles with their fixed and per-move costs. "
    "Costs are scaled to integers exactly (the COMMENT line says by how much); arcs that do "
    f"not exist get the weight {ABSENT_ARC}, more than any battery. vrplib.read_instance and "
    "pyvrp.read read the file. Needs the extra 'peers'.")


def add_parsers(sub: Commands) -> None:
    """info, check, generate and export."""
    info = sub.add_parser("info", help="describe an instance: grid, depot, tasks, distances",
                          description="Print an instance's grid, depot, tasks, robots and "
                                      "battery, the shortest-path distance matrix between the "
                                      "depot and the tasks, and a lower bound on the robots.")
    info.add_argument("instance", help="instance file (TOML, see docs/instance-format.md)")
    info.add_argument("--max-matrix", type=non_negative_int, default=20, metavar="N",
                      help="print the distance matrix only up to N tasks (default 20)")
    info.set_defaults(func=cmd_info)

    check = sub.add_parser("check", help="validate a solution against an instance",
                           description="Recompute a solution's robots, moves, collisions and "
                                       "cost from its paths and list every broken rule. Exit 0 "
                                       "when feasible, 1 when not, 2 when a file is unreadable.")
    check.add_argument("instance", help="instance file (TOML)")
    check.add_argument("solution", help="solution file (JSON)")
    check.set_defaults(func=cmd_check)

    gen = sub.add_parser("generate", help="write a random feasible instance",
                         description="Generate a random instance in which every task can be "
                                     "served and returned from within the battery. The same "
                                     "arguments and seed give the same file.")
    where = gen.add_mutually_exclusive_group(required=True)
    where.add_argument("--map", metavar="FILE.map", help="a MovingAI map for the grid")
    where.add_argument("--size", type=size, metavar="WxH", help="a random grid of this size")
    gen.add_argument("--scen", metavar="FILE.scen",
                     help="with --map: a MovingAI scenario; the depot is the start of its first "
                          "row, the tasks the goals of its rows in order (skipping the depot and "
                          "repeats)")
    gen.add_argument("--blocked-ratio", type=float, default=0.0, metavar="R",
                     help="with --size: block round(R*W*H) random cells (default 0)")
    gen.add_argument("--tasks", type=positive_int, required=True, metavar="N")
    gen.add_argument("--robots", type=positive_int, required=True, metavar="K")
    gen.add_argument("--battery", type=positive_int, required=True, metavar="B",
                     help="time steps a robot may be out")
    gen.add_argument("--service-time", type=non_negative_int, default=2, metavar="S",
                     help="steps a robot stays at each task (default 2, the paper's)")
    gen.add_argument("--connectivity", type=int, choices=(4, 8), default=8,
                     help="4 or 8 neighbours (default 8, the paper's)")
    gen.add_argument("--allow-wait", action="store_true",
                     help="let robots wait in a cell (default: no waits, the paper's rule)")
    gen.add_argument("--conflicts", type=conflicts, default=PAPER_CONFLICTS, metavar="KINDS",
                     help="collision rules counted, comma-separated (default "
                          f"{','.join(PAPER_CONFLICTS)}, the paper's). "
                          f"{describe().replace('%', '%%')}")
    gen.add_argument("--collisions", choices=MODES, default="penalty",
                     help="penalty: collisions allowed and paid for (default, the paper's); "
                          "forbid: a plan with any collision is infeasible")
    gen.add_argument("--corner-cutting", action="store_true",
                     help="a diagonal move needs only its target cell free (default: both "
                          "orthogonal neighbours too)")
    gen.add_argument("--pass-through", action=argparse.BooleanOptionalAction, default=True,
                     help="robots may pass through task cells (default); --no-pass-through: a "
                          "robot is in a task cell only while it serves it (the paper's (9))")
    gen.add_argument("--seed", type=int, metavar="S",
                     help="random seed (required, except with --scen, which draws nothing)")
    gen.add_argument("--name", help="instance name (default describes the arguments)")
    gen.add_argument("--out", metavar="FILE.toml", help="write here (default: stdout)")
    gen.set_defaults(func=cmd_generate)

    p = sub.add_parser("export", help=HELP, description=DESCRIPTION)
    p.add_argument("instance", help="instance file (TOML, see docs/instance-format.md)")
    p.add_argument("--format", choices=FORMATS, default="vrplib",
                   help="output format (default vrplib; the only one so far)")
    p.add_argument("--out", metavar="FILE.vrp",
                   help="write here (default: the instance's file name with .vrp, in the "
                        "current folder)")
    p.set_defaults(func=cmd_export)
