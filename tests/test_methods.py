"""Methods are plug-ins: one declaration, and the CLI, the harness and the API know the method,
its options, their defaults and their checks."""

from __future__ import annotations

import csv
import dataclasses
import inspect
from pathlib import Path

import pytest
from conftest import PAPER

import mrta
from mrta import methods
from mrta.cli import main as cli
from mrta.methods import Method, Option, positive
from mrta.paths.routes import PathBook
from mrta.solution import Solution, Status
from mrta.validate import certify

CALLS: list[dict] = []


def toy_solve(instance, *, seed, time_limit=None, rounds=3, greeting="hi", loud=False,
              on_progress=None):
    """One robot per task, along the shortest legs: always feasible, never clever."""
    CALLS.append({"seed": seed, "time_limit": time_limit, "rounds": rounds,
                  "greeting": greeting, "loud": loud})
    book = PathBook(instance)
    routes = [mrta.Route((instance.tasks[j - 1],), tuple(book.path([j])))
              for j in range(1, instance.n_tasks + 1)]
    sol = certify(instance, Solution(instance.name, "toy", Status.FEASIBLE, routes=routes,
                                     seed=seed, stats={"rounds": rounds}))
    if on_progress is not None:
        on_progress(mrta.Progress(1, sol.objective, plan=lambda: sol))
    return sol


TOY = Method("toy", f"{__name__}:toy_solve", "a toy: one robot per task", deterministic=False,
             default_time_limit=7.0, progress=True,
             options=(Option("rounds", int, 3, "rounds to play", positive, metavar="R"),
                      Option("greeting", str, "hi", "what to say", choices=("hi", "hello")),
                      Option("loud", bool, False, "say it loudly")))


@pytest.fixture
def toy():
    methods.register(TOY)
    CALLS.clear()
    yield TOY
    methods.unregister("toy")


def run_cli(capsys, *args: str | Path) -> tuple[int, str, str]:
    with pytest.raises(SystemExit) if args and args[-1] == "--help" else _nothing():
        code = cli.main([str(a) for a in args])
    out = capsys.readouterr()
    return (0 if args[-1] == "--help" else code), out.out, out.err


class _nothing:
    def __enter__(self):
        return self

    def __exit__(self, *exc):
        return False


def test_a_declared_method_appears_in_mrta_methods_with_its_options(toy, capsys):
    code, out, _ = run_cli(capsys, "methods")
    assert code == 0
    block = out[out.index("toy:"):]
    assert "a toy: one robot per task" in block and "default budget: 7 s" in block
    for words in ("rounds", "greeting", "hi|hello", "loud", "default 3"):
        assert words in block


def test_a_declared_method_solves_from_the_cli_with_flags_and_option_pairs(toy, capsys,
                                                                          tmp_path):
    code, out, err = run_cli(capsys, "solve", PAPER, "--method", "toy", "--rounds", "5",
                             "-o", "greeting=hello", "--loud", "--seed", "4", "--out",
                             tmp_path / "t.json")
    assert code == 0, err
    assert CALLS[-1] == {"seed": 4, "time_limit": 7.0, "rounds": 5, "greeting": "hello",
                         "loud": True}
    assert "status       feasible" in out
    assert mrta.validate(mrta.read_instance(PAPER), mrta.read_solution(tmp_path / "t.json")
                         ).feasible


def test_a_declared_methods_option_checks_give_one_line_naming_method_and_option(toy, capsys,
                                                                                tmp_path):
    code, _, err = run_cli(capsys, "solve", PAPER, "--method", "toy", "-o", "rounds=0",
                           "--out", tmp_path / "t.json")
    assert code == 2 and "method toy, option rounds: expected a positive number" in err
    code, _, err = run_cli(capsys, "solve", PAPER, "--method", "toy", "--gap", "0.1",
                           "--out", tmp_path / "t.json")
    assert code == 2 and "--gap is an option of milp, not of toy" in err
    assert not CALLS


def test_a_declared_method_runs_in_runs_and_compare(toy, capsys, tmp_path):
    code, _, err = run_cli(capsys, "runs", PAPER, "--method", "toy", "--runs", "2",
                             "--rounds", "2", "--quiet", "--out", tmp_path / "r.csv")
    assert code == 0, err
    assert [c["seed"] for c in CALLS] == [1, 2] and {c["rounds"] for c in CALLS} == {2}
    code, _, err = run_cli(capsys, "compare", PAPER, "--methods", "toy,ga", "--seeds", "1-2",
                             "-o", "toy.rounds=9", "--generations", "3", "--quiet",
                             "--out", tmp_path / "c.csv")
    assert code == 0, err
    rows = list(csv.DictReader((tmp_path / "c.csv").read_text().splitlines()))
    toy_rows = [r for r in rows if r["method"] == "toy"]
    assert len(toy_rows) == 2 and all(r["status"] == "feasible" for r in toy_rows)
    assert all('"rounds": 9' in r["params"] for r in toy_rows)
    assert all('"generations": 3' in r["params"] for r in rows if r["method"] == "ga")


def test_compare_refuses_an_option_none_of_its_methods_has(toy, capsys, tmp_path):
    code, _, err = run_cli(capsys, "compare", PAPER, "--methods", "ga", "-o", "rounds=2",
                           "--out", tmp_path / "c.csv")
    assert code == 2 and "method ga has no option 'rounds'" in err
    code, _, err = run_cli(capsys, "compare", PAPER, "--methods", "ga", "-o", "toy.rounds=2",
                           "--out", tmp_path / "c.csv")
    assert code == 2 and "method 'toy' is not among ga" in err


def test_mrta_solve_checks_options_and_fills_the_default_budget(toy, paper):
    sol = mrta.solve(paper, "toy", seed=3, rounds=4)
    assert sol.status == Status.FEASIBLE and CALLS[-1]["time_limit"] == 7.0
    assert CALLS[-1]["rounds"] == 4
    with pytest.raises(methods.OptionError, match="method toy has no option 'colour'"):
        mrta.solve(paper, "toy", colour="red")
    with pytest.raises(methods.OptionError, match="option greeting: expected one of hi, hello"):
        mrta.solve(paper, "toy", greeting="yo")


def test_mrta_solve_reads_a_file_and_runs_the_default_method():
    sol = mrta.solve(PAPER, seed=1, generations=5)
    assert sol.method == "hga" and sol.status == Status.FEASIBLE
    assert mrta.validate(mrta.read_instance(PAPER), sol).feasible


def test_the_ga_declarations_defaults_are_the_solvers_own():
    """The registry's defaults and the code's defaults cannot drift apart."""
    from mrta.heuristics.hga import hga_params
    from mrta.heuristics.search import GAParams

    for name, params in (("ga", GAParams()), ("hga", hga_params())):
        declared = methods.get(name).defaults()
        for f in dataclasses.fields(params):
            assert declared[f.name] == getattr(params, f.name), (name, f.name)
    hga_sig = inspect.signature(__import__("heuristics.hga", fromlist=["solve"]).solve)
    assert methods.get("hga").defaults()["candidates"] == hga_sig.parameters["candidates"].default


def test_options_of_one_name_must_have_one_type():
    with pytest.raises(ValueError, match="one name, one type"):
        methods.register(Method("clash", "x:y", "clash", deterministic=True,
                                options=(Option("gap", int, 1, "an int gap"),)))
    assert "clash" not in methods.METHODS


def test_a_method_whose_extra_is_missing_says_which_extra(capsys, tmp_path):
    methods.register(Method("ghost", "ghost_pkg:solve", "needs a package that is not there",
                            deterministic=True, requires=("ghost_pkg_not_installed",),
                            extra="ghosts"))
    try:
        code, _, err = run_cli(capsys, "solve", PAPER, "--method", "ghost", "--out",
                               tmp_path / "g.json")
        assert code == 2 and "the optional extra 'ghosts'" in err
        assert "pip install -e '.[ghosts]'" in err
    finally:
        methods.unregister("ghost")


def _claims(instance, *, seed, time_limit=None, claim="fine"):
    """The toy's plan, then the claim asked for: a broken rule, a bound above the cost, an
    optimum with no proof, or a plan whose figures the solver did not fill."""
    sol = toy_solve(instance, seed=seed)
    if claim == "broken":
        first = sol.routes[0]
        sol.routes[0] = mrta.Route(first.tasks, first.path[:-1])  # never back at the depot
    elif claim == "bound above":
        sol.bound = float(sol.objective or 0) + 1
    elif claim == "optimal without proof":
        sol.status, sol.bound, sol.proof = Status.OPTIMAL, sol.objective, None
    elif claim == "unfilled":
        sol.objective = sol.distance = sol.robots_used = sol.collisions = None
        sol.method = ""
    return sol


@pytest.mark.parametrize(("claim", "error"), [
    ("broken", "produced an invalid solution"),
    ("bound above", "claims the bound"),
    ("optimal without proof", "claims optimal without naming its proof"),
])
def test_method_run_refuses_a_plan_or_a_claim_that_does_not_hold(paper, claim, error):
    """Method.run certifies every method's answer itself, whatever the solver did."""
    liar = Method("liar", f"{__name__}:_claims", "says what it is told", deterministic=True,
                  options=(Option("claim", str, "fine", "what to claim"),))
    with pytest.raises(RuntimeError, match=error):
        liar.run(paper, claim=claim)


def test_method_run_fills_a_plans_figures_from_the_validator(paper):
    liar = Method("liar", f"{__name__}:_claims", "says what it is told", deterministic=True,
                  options=(Option("claim", str, "fine", "what to claim"),))
    sol = liar.run(paper, claim="unfilled")
    report = mrta.validate(paper, sol)
    assert (sol.objective, sol.distance, sol.robots_used, sol.collisions) == (
        report.cost, report.distance, report.robots_used, report.collisions)
    assert sol.method == "liar"
