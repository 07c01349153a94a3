"""The command line, run as a user runs it: its output and its exit status.

Most tests call the console script's own ``main`` in this process, with its output captured
(a process start costs a second, most of it importing numba and scipy, and there are over 80
of them); the tests of what only a real process shows (the entry point, a solver's banner
written to file descriptor 1, Ctrl-C) run ``python -m mrta``. An exception that escapes
``main`` is printed as the traceback a user would see, with exit status 1.
"""

from __future__ import annotations

import contextlib
import io
import json
import os
import subprocess
import sys
import traceback
from pathlib import Path

import pytest
from conftest import DATA, PAPER, SMALL, shared_map
from test_instance import BAD_FILES


def mrta(*args: str | Path, cwd: Path | None = None,
         process: bool = False) -> subprocess.CompletedProcess[str]:
    argv = [str(a) for a in args]
    if process:
        return subprocess.run([sys.executable, "-m", "mrta", *argv], capture_output=True,
                              text=True, cwd=cwd, timeout=300)
    from mrta.cli.main import main

    out, err = io.StringIO(), io.StringIO()
    here = os.getcwd()
    try:
        if cwd is not None:
            os.chdir(cwd)
        with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
            try:
                code = main(argv)
            except SystemExit as stop:  # argparse's --help, --version and usage errors
                code = stop.code if isinstance(stop.code, int) else int(stop.code is not None)
            except Exception:
                traceback.print_exc()
                code = 1
    finally:
        os.chdir(here)
    return subprocess.CompletedProcess(argv, code, out.getvalue(), err.getvalue())


def test_the_console_entry_point_runs_as_a_process():
    out = mrta("info", PAPER, process=True)
    assert out.returncode == 0 and "17 x 17, 289 free cells" in out.stdout, out.stderr
    bad = mrta("info", DATA / "bad" / sorted(BAD_FILES)[0], process=True)
    assert bad.returncode == 2 and len(bad.stderr.strip().splitlines()) == 1


def test_help_lists_every_command():
    out = mrta("--help")
    assert out.returncode == 0
    for command in ("info", "check", "generate", "draw", "solve", "runs", "plot"):
        assert command in out.stdout


@pytest.mark.parametrize("command", ["info", "check", "generate", "draw"])
def test_every_command_has_help(command):
    out = mrta(command, "--help")
    assert out.returncode == 0 and "usage: mrta " + command in out.stdout


def test_info_prints_grid_depot_tasks_and_distances():
    out = mrta("info", PAPER)
    assert out.returncode == 0, out.stderr
    assert "17 x 17, 289 free cells" in out.stdout
    assert "depot         264  [15, 8]" in out.stdout
    assert "robots needed at least 1" in out.stdout
    assert " D264    0   14   14    9" in out.stdout  # the matrix's first row


@pytest.mark.parametrize("name", sorted(BAD_FILES))
def test_bad_instance_gives_one_line_and_exit_2(name):
    out = mrta("info", DATA / "bad" / name)
    assert out.returncode == 2
    assert out.stdout == ""
    lines = out.stderr.strip().splitlines()
    assert len(lines) == 1 and "Traceback" not in out.stderr
    assert lines[0].startswith("mrta info: error: ")


def write_corridor_solution(path: Path, objective: float) -> None:
    path.write_text(json.dumps({
        "instance": "corridor-3x3", "method": "hand", "seed": None, "status": "feasible",
        "objective": objective, "bound": None, "robots_used": 2, "distance": 12,
        "collisions": 4, "runtime_s": 0.0,
        "routes": [{"tasks": [1], "path": [8, 5, 2, 1, 1, 1, 2, 5, 8]},
                   {"tasks": [3], "path": [8, 5, 2, 3, 3, 3, 2, 5, 8]}]}))


def test_check_exit_0_on_a_feasible_solution(tmp_path):
    write_corridor_solution(tmp_path / "s.json", 146.4)
    out = mrta("check", Path("instances/small/corridor-3x3.toml").resolve(), tmp_path / "s.json")
    assert out.returncode == 0, out.stdout + out.stderr
    assert "cost          146.4" in out.stdout and "feasible" in out.stdout


def test_check_exit_1_lists_violations(tmp_path):
    write_corridor_solution(tmp_path / "s.json", 100.0)
    inst = Path(__file__).parent.parent / "instances/small/corridor-3x3.toml"
    out = mrta("check", inst, tmp_path / "s.json")
    assert out.returncode == 1
    assert "[objective]" in out.stdout


@pytest.mark.parametrize("content", ["{not json", '{"routes": []}', '{"status": "good", '
                                     '"routes": []}', '{"status": "feasible", "routes": [1]}'])
def test_check_exit_2_on_an_unreadable_solution(tmp_path, content):
    (tmp_path / "s.json").write_text(content)
    out = mrta("check", PAPER, tmp_path / "s.json")
    assert out.returncode == 2 and len(out.stderr.strip().splitlines()) == 1


def test_generate_same_seed_same_file_and_the_file_reads(tmp_path):
    args = ("generate", "--size", "8x8", "--blocked-ratio", "0.1", "--tasks", "5", "--robots",
            "3", "--battery", "24", "--seed", "7")
    a, b = mrta(*args, "--out", tmp_path / "a.toml"), mrta(*args, "--out", tmp_path / "b.toml")
    assert a.returncode == 0 and b.returncode == 0, a.stderr
    assert (tmp_path / "a.toml").read_text() == (tmp_path / "b.toml").read_text()
    c = mrta(*args[:-1], "8")
    assert c.returncode == 0 and c.stdout != (tmp_path / "a.toml").read_text()
    assert mrta("info", tmp_path / "a.toml").returncode == 0


def test_generate_on_a_benchmark_map_with_every_option(tmp_path):
    out = mrta("generate", "--map", shared_map("random-32-32-20.map"), "--tasks", "40",
               "--robots", "20", "--battery", "120", "--service-time", "1", "--connectivity",
               "4", "--allow-wait", "--conflicts", "vertex,swap", "--seed", "1", "--out",
               tmp_path / "g.toml")
    assert out.returncode == 0, out.stderr
    info = mrta("info", tmp_path / "g.toml")
    assert "40:" in info.stdout and "4-connected" in info.stdout
    assert "vertex, swap" in info.stdout and "waits allowed" in info.stdout


@pytest.mark.parametrize("args,words", [
    (("--size", "0x5"), "WIDTHxHEIGHT"),
    (("--size", "8x8", "--tasks", "0"), "positive integer"),
    (("--size", "8x8", "--conflicts", "edge"), "vertex, swap"),
    (("--size", "2x2", "--tasks", "9"), "--tasks"),
    (("--map", "no-such.map"), "does not exist"),
])
def test_generate_bad_arguments_exit_2_with_one_message(args, words):
    full = ["generate", "--tasks", "3", "--robots", "2", "--battery", "20", "--seed", "1", *args]
    out = mrta(*full)
    assert out.returncode == 2 and words in out.stderr and "Traceback" not in out.stderr


def test_draw_writes_a_png_of_an_instance_and_of_a_solution(tmp_path):
    write_corridor_solution(tmp_path / "s.json", 146.4)
    inst = Path(__file__).parent.parent / "instances/small/corridor-3x3.toml"
    assert mrta("draw", PAPER, "--out", tmp_path / "a.png").returncode == 0
    out = mrta("draw", inst, tmp_path / "s.json", "--out", tmp_path / "b.png")
    assert out.returncode == 0, out.stderr
    for f in ("a.png", "b.png"):
        assert (tmp_path / f).read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_draw_refuses_an_unknown_picture_format(tmp_path):
    out = mrta("draw", PAPER, "--out", tmp_path / "a.txt")
    assert out.returncode == 2 and ".png" in out.stderr


def test_every_shipped_instance_passes_info():
    for path in [PAPER, *SMALL]:
        assert mrta("info", path).returncode == 0, path


@pytest.mark.parametrize("command", ["solve", "runs", "plot"])
def test_solver_commands_have_help(command):
    out = mrta(command, "--help")
    assert out.returncode == 0 and "usage: mrta " + command in out.stdout


def test_solve_writes_a_checked_solution(tmp_path):
    out = mrta("solve", PAPER, "--method", "hga", "--seed", "2", "--out", tmp_path / "s.json")
    assert out.returncode == 0, out.stderr
    assert "cost         244" in out.stdout and "collisions   0" in out.stdout
    check = mrta("check", PAPER, tmp_path / "s.json")
    assert check.returncode == 0 and "cost          244" in check.stdout


def test_solve_milp_proves_a_small_optimum_and_prints_no_solver_banner(tmp_path):
    inst = Path(__file__).parent.parent / "instances/small/detour-4x4.toml"
    out = mrta("solve", inst, "--method", "milp", "--out", tmp_path / "m.json", process=True)
    assert out.returncode == 0, out.stderr
    assert out.stdout.splitlines()[0] == "detour-4x4: milp"
    assert "status       optimal" in out.stdout and "cost         140" in out.stdout
    warm = mrta("solve", inst, "--method", "milp", "--warm-start", tmp_path / "m.json",
                "--out", tmp_path / "w.json")
    assert warm.returncode == 0 and "cost         140" in warm.stdout


@pytest.mark.parametrize("args,words", [
    (("--method", "milp", "--generations", "5"), "--generations is an option of hga, ga, "
                                                 "not of milp"),
    (("--method", "hga", "--gap", "0.1"), "--gap is an option of milp, not of hga"),
    (("--method", "tabu"), "invalid choice"),
    (("--time-limit", "-1"), "positive number"),
    (("--method", "milp", "--gap", "2"), "[0, 1)"),
    (("--method", "milp", "-o", "gap=2"), "method milp, option gap: expected a number in [0, 1)"),
    (("-o", "generations=many"), "method hga, option generations: invalid literal"),
    (("-o", "colour=red"), "method hga has no option 'colour'"),
    (("-o", "generations"), "expected KEY=VALUE"),
    (("--population", "0"), "expected a positive number"),
    (("--mutation", "flip"), "expected one of swap, inversion, insertion"),
])
def test_solve_bad_arguments_exit_2_with_one_line(args, words, tmp_path):
    """Every usage error is one line (and a hint), exit 2, no traceback, no usage block."""
    out = mrta("solve", PAPER, *args, "--out", tmp_path / "x.json")
    assert out.returncode == 2 and words in out.stderr and "Traceback" not in out.stderr
    assert len(out.stderr.strip().splitlines()) <= 2 and "usage:" not in out.stderr


def test_runs_prints_the_papers_table_and_the_csv_plots(tmp_path):
    out = mrta("runs", PAPER, "--method", "ga", "--runs", "3", "--generations", "5",
               "--out", tmp_path / "r.csv", "--quiet")
    assert out.returncode == 0, out.stderr
    for words in ("distance", "total cost", "run time s", "robots used"):
        assert words in out.stdout
    rows = (tmp_path / "r.csv").read_text().splitlines()
    assert rows[0].startswith("instance,method,seed,status,objective,bound,gap,robots_used,"
                              "distance,collisions,runtime_s")
    assert len(rows) == 4
    plot = mrta("plot", "convergence", tmp_path / "r.csv", "--out", tmp_path / "c.png")
    assert plot.returncode == 0, plot.stderr
    assert (tmp_path / "c.png").read_bytes()[:4] == b"\x89PNG"


def test_plot_refuses_a_csv_that_is_not_a_runs_table(tmp_path):
    (tmp_path / "x.csv").write_text("a,b\n1,2\n")
    out = mrta("plot", "convergence", tmp_path / "x.csv", "--out", tmp_path / "c.png")
    assert out.returncode == 2 and "expected columns" in out.stderr


def test_solve_exact_proves_the_paper_instance(tmp_path):
    out = mrta("solve", PAPER, "--method", "exact", "--out", tmp_path / "e.json")
    assert out.returncode == 0, out.stderr
    assert "status       optimal" in out.stdout and "bound        244" in out.stdout
    assert "Running HiGHS" not in out.stdout
    assert mrta("check", PAPER, tmp_path / "e.json").returncode == 0


def test_version_and_usage_errors_are_one_line():
    out = mrta("--version")
    assert out.returncode == 0 and out.stdout.startswith("mrta ")
    out = mrta("solve")
    assert out.returncode == 2 and "usage:" not in out.stderr
    assert out.stderr.splitlines()[0].startswith("mrta solve: error:")
    assert "--help" in out.stderr.splitlines()[-1]


def test_solve_checks_the_output_folder_before_solving(tmp_path):
    out = mrta("solve", PAPER, "--out", tmp_path / "missing" / "s.json")
    assert out.returncode == 2 and "does not exist" in out.stderr
    assert "cost" not in out.stdout  # refused before any work


def test_solve_derives_a_safe_default_file_name(tmp_path):
    text = PAPER.read_text().replace('name = "li2017-open"', 'name = "a/b ' + "x" * 400 + '"')
    (tmp_path / "weird.toml").write_text(text)
    out = mrta("solve", tmp_path / "weird.toml", "--generations", "2", cwd=tmp_path)
    assert out.returncode == 0, out.stderr
    written = [p for p in tmp_path.iterdir() if p.suffix == ".json"]
    assert len(written) == 1 and "/" not in written[0].name and len(written[0].name) < 100


def test_summary_shows_the_collision_penalty_paid(tmp_path):
    out = mrta("solve", PAPER, "--method", "ga", "--generations", "2", "--seed", "3",
               "--out", tmp_path / "g.json")
    assert out.returncode == 0, out.stderr
    line = next(x for x in out.stdout.splitlines() if x.startswith("collisions"))
    report = json.loads((tmp_path / "g.json").read_text())
    if report["collisions"]:
        assert f"(penalty {0.6 * report['collisions']:g} paid)" in line
    else:
        assert line.split() == ["collisions", "0"]


def interrupted_solve(tmp_path: Path, generate: dict, options: list[str], wait: float) -> None:
    """``mrta solve`` on a generated instance, sent SIGINT after ``wait`` seconds: it exits 130
    having written the best plan so far, which ``mrta check`` finds feasible."""
    import signal
    import time

    from mrta.study.generate import generate_instance

    generate_instance(size=(20, 20), blocked_ratio=0.1, **generate).write(tmp_path / "g.toml")
    # SIGINT as a terminal would deliver it: the suite run as a background job (``... &`` in
    # a script, nohup) starts every child with SIGINT ignored, and Python then never raises
    # KeyboardInterrupt (this test failed so, twice, and passed in the foreground)
    proc = subprocess.Popen([sys.executable, "-m", "mrta", "solve", str(tmp_path / "g.toml"),
                             *options, "--time-limit", "600", "--quiet", "--out",
                             str(tmp_path / "s.json")], stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True,
                            preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL))
    time.sleep(wait)
    proc.send_signal(signal.SIGINT)
    stdout, stderr = proc.communicate(timeout=120)
    assert proc.returncode == 130, stderr
    assert "interrupted: the best plan so far" in stdout and "Traceback" not in stderr
    check = mrta("check", tmp_path / "g.toml", tmp_path / "s.json")
    assert check.returncode == 0, check.stdout
    assert json.loads((tmp_path / "s.json").read_text())["status"] == "feasible"


def test_ctrl_c_during_solve_writes_the_best_plan_so_far_and_exits_130(tmp_path):
    interrupted_solve(tmp_path, {"tasks": 60, "robots": 20, "battery": 80, "seed": 3},
                      ["-o", "patience=100000"], 8)


def test_a_second_compare_on_the_same_table_stops_with_one_line(tmp_path):
    from mrta.study.harness import ResultLog

    with ResultLog(tmp_path / "r.csv").locked():
        out = mrta("compare", PAPER, "--methods", "ga", "--seeds", "1", "--generations", "2",
                   "--out", tmp_path / "r.csv")
    assert out.returncode == 2 and "another mrta compare is writing this table" in out.stderr
    assert not (tmp_path / "r.csv").exists()  # refused before any run
    out = mrta("compare", PAPER, "--methods", "ga", "--seeds", "1", "--generations", "2",
               "--quiet", "--out", tmp_path / "r.csv")
    assert out.returncode == 0, out.stderr  # the lock went with its holder


def test_ctrl_c_inside_compiled_code_is_an_interrupt_and_nothing_else_is():
    """numba turns a SIGINT that lands in a compiled function into a SystemError whose
    context is the KeyboardInterrupt: the commands treat it as Ctrl-C (exit 130, the best
    plan written), and any other error stays an error."""
    from mrta.errors import interrupted

    try:
        try:
            raise KeyboardInterrupt
        except KeyboardInterrupt:
            raise SystemError("returned a result with an exception set")  # noqa: B904
    except SystemError as exc:
        assert interrupted(exc)
    assert interrupted(KeyboardInterrupt())
    assert not interrupted(SystemError("something else"))
    assert not interrupted(ValueError("bad"))


def test_ctrl_c_during_exact_writes_the_incumbent_and_exits_130(tmp_path):
    """exact past the subset master starts from hga's plan: Ctrl-C in the middle of the
    branch-and-price tree (or of a leaf's search) writes that plan or a better one, checked
    (issue 22: it used to print "interrupted" and write nothing)."""
    interrupted_solve(tmp_path, {"tasks": 80, "robots": 10, "battery": 120, "seed": 2},
                      ["--method", "exact"], 15)
