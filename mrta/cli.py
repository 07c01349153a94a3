"""The ``mrta`` command line. Every input error is one line on stderr and exit status 2."""

from __future__ import annotations

import argparse
import sys
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import NoReturn, TypeVar

from mrta.errors import MrtaError
from mrta.grid import UNREACHABLE
from mrta.instance import read_instance
from mrta.solution import read_solution
from mrta.validate import validate

EXIT_OK, EXIT_INFEASIBLE, EXIT_INPUT, EXIT_INTERRUPTED = 0, 1, 2, 130
N = TypeVar("N", int, float)


class UsageError(MrtaError):
    """A command-line argument that parses but makes no sense."""


class Parser(argparse.ArgumentParser):
    """argparse, but a usage error is one line and a hint, not the whole usage block."""

    def error(self, message: str) -> NoReturn:
        sys.stderr.write(f"{self.prog}: error: {message}\n"
                         f"(see '{self.prog} --help')\n")
        sys.exit(EXIT_INPUT)


def number_type(convert: Callable[[str], N], ok: Callable[[N], bool],
                what: str) -> Callable[[str], N]:
    """An argparse ``type=`` that converts, checks and names what it expected."""

    def parse(text: str) -> N:
        try:
            value = convert(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"expected {what}, got {text!r}") from None
        if not ok(value):
            raise argparse.ArgumentTypeError(f"expected {what}, got {text!r}")
        return value

    return parse


_positive_int = number_type(int, lambda v: v > 0, "a positive integer")
_non_negative_int = number_type(int, lambda v: v >= 0, "an integer >= 0")
_positive_float = number_type(float, lambda v: 0 < v < float("inf"), "a positive number")


def _size(text: str) -> tuple[int, int]:
    parts = text.lower().split("x")
    if len(parts) != 2 or not all(p.isdigit() and int(p) > 0 for p in parts):
        raise argparse.ArgumentTypeError(f"expected WIDTHxHEIGHT such as 8x8, got {text!r}")
    return int(parts[0]), int(parts[1])


def _conflicts(text: str) -> tuple[str, ...]:
    kinds = tuple(k.strip() for k in text.split(",") if k.strip())
    bad = [k for k in kinds if k not in ("vertex", "swap")]
    if bad or not kinds:
        raise argparse.ArgumentTypeError(f"expected a comma list of vertex, swap; got {text!r}")
    return kinds


# -- info ------------------------------------------------------------------------------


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
    print(f"collisions    {', '.join(inst.conflicts) or 'none counted'}, penalty {inst.penalty:g}")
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


# -- check -----------------------------------------------------------------------------


def cmd_check(args: argparse.Namespace) -> int:
    inst = read_instance(args.instance)
    sol = read_solution(args.solution)
    report = validate(inst, sol)
    if sol.instance and sol.instance != inst.name:
        print(f"note: the solution names instance {sol.instance!r}, checked against "
              f"{inst.name!r}")
    print(f"robots used   {report.robots_used}")
    print(f"distance      {report.distance} moves ({report.waits} waits)")
    print(f"collisions    {report.collisions} (vertex {report.vertex_collisions}, swap "
          f"{report.swap_collisions}; counted: {', '.join(inst.conflicts) or 'none'})")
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


# -- generate --------------------------------------------------------------------------


def cmd_generate(args: argparse.Namespace) -> int:
    from mrta.generate import generate_instance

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
        allow_wait=args.allow_wait, conflicts=args.conflicts, name=args.name)
    text = inst.to_toml()
    if args.out:
        Path(args.out).write_text(text, encoding="utf-8")
        print(f"wrote {args.out}: {inst.name}", file=sys.stderr)
    else:
        sys.stdout.write(text)
    return EXIT_OK


def _check_out_suffix(out: str, allowed: tuple[str, ...]) -> None:
    if Path(out).suffix.lower() not in allowed:
        raise UsageError(f"--out {out}: expected a file ending in {', '.join(allowed)}")


# -- parser ----------------------------------------------------------------------------


def build_parser() -> argparse.ArgumentParser:
    from mrta import __version__

    p = Parser(
        prog="mrta",
        description="Multi-robot task allocation and path planning on warehouse grids "
                    "(Li & Li 2017): read instances, check and draw solutions, generate "
                    "random instances.",
        epilog="Run 'mrta COMMAND --help' for each command's options. Exit status: 0 done, "
               "1 infeasible solution (check), 2 bad input or usage, 130 interrupted.")
    p.add_argument("--version", action="version", version=f"mrta {__version__}")
    sub = p.add_subparsers(dest="command", required=True, metavar="COMMAND")

    info = sub.add_parser("info", help="describe an instance: grid, depot, tasks, distances",
                          description="Print an instance's grid, depot, tasks, robots and "
                                      "battery, the shortest-path distance matrix between the "
                                      "depot and the tasks, and a lower bound on the robots.")
    info.add_argument("instance", help="instance file (TOML, see docs/instance-format.md)")
    info.add_argument("--max-matrix", type=_non_negative_int, default=20, metavar="N",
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
    where.add_argument("--size", type=_size, metavar="WxH", help="a random grid of this size")
    gen.add_argument("--scen", metavar="FILE.scen",
                     help="with --map: a MovingAI scenario; the depot is the start of its first "
                          "row, the tasks the goals of its rows in order (skipping the depot and "
                          "repeats)")
    gen.add_argument("--blocked-ratio", type=float, default=0.0, metavar="R",
                     help="with --size: block round(R*W*H) random cells (default 0)")
    gen.add_argument("--tasks", type=_positive_int, required=True, metavar="N")
    gen.add_argument("--robots", type=_positive_int, required=True, metavar="K")
    gen.add_argument("--battery", type=_positive_int, required=True, metavar="B",
                     help="time steps a robot may be out")
    gen.add_argument("--service-time", type=_non_negative_int, default=2, metavar="S",
                     help="steps a robot stays at each task (default 2, the paper's)")
    gen.add_argument("--connectivity", type=int, choices=(4, 8), default=8,
                     help="4 or 8 neighbours (default 8, the paper's)")
    gen.add_argument("--allow-wait", action="store_true",
                     help="let robots wait in a cell (default: no waits, the paper's rule)")
    gen.add_argument("--conflicts", type=_conflicts, default=("vertex",), metavar="KINDS",
                     help="collision kinds counted: vertex or vertex,swap (default vertex)")
    gen.add_argument("--seed", type=int, metavar="S",
                     help="random seed (required, except with --scen, which draws nothing)")
    gen.add_argument("--name", help="instance name (default describes the arguments)")
    gen.add_argument("--out", metavar="FILE.toml", help="write here (default: stdout)")
    gen.set_defaults(func=cmd_generate)

    for register in EXTRA_COMMANDS:
        register(sub)
    return p


# Commands contributed by later modules (solve, runs, plot, compare) register here.
EXTRA_COMMANDS: list[Callable[[argparse._SubParsersAction], None]] = []


def main(argv: Sequence[str] | None = None) -> int:
    _load_extra_commands()
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        code: int = args.func(args)
        return code
    except MrtaError as exc:
        print(f"mrta {args.command}: error: {exc}", file=sys.stderr)
        return EXIT_INPUT
    except KeyboardInterrupt:
        print(f"mrta {args.command}: interrupted", file=sys.stderr)
        return EXIT_INTERRUPTED
    except MemoryError:
        print(f"mrta {args.command}: error: out of memory (try a smaller instance, a time "
              "limit, or another method)", file=sys.stderr)
        return EXIT_INPUT
    except BrokenPipeError:
        return EXIT_OK


def _load_extra_commands() -> None:
    if EXTRA_COMMANDS:
        return
    from mrta import commands, export

    EXTRA_COMMANDS.extend([*commands.REGISTER, export.add_parser])


if __name__ == "__main__":
    sys.exit(main())
