"""The house keeps its shape: one import name, floors that import only downwards, no import
circle, and the code clean by ruff and mypy (so that CI, which runs this suite, refuses a change
that breaks any of them)."""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
SOLVERS = ("milp", "heuristics", "exact", "peers")


def _tool(name: str) -> str:
    """The console script of a test extra, beside this Python or on PATH."""
    here = Path(sys.executable).with_name(name)
    found = str(here) if here.exists() else shutil.which(name)
    if found is None:
        pytest.fail(f"{name} is not installed: pip install -e '.[test]'")
    return found


def _clean_env() -> dict[str, str]:
    return {k: v for k, v in os.environ.items() if k != "PYTHONPATH"}


def test_every_solver_is_a_sub_package_of_mrta_and_no_generic_name_is_importable(
        tmp_path: Path) -> None:
    """From a folder outside the clone, mrta.milp etc. import and milp etc. do not: the
    installed distribution puts one name, mrta, into site-packages."""
    probe = "\n".join([
        "import importlib",
        *(f"import mrta.{name}" for name in SOLVERS),
        "missing = []",
        f"for name in {SOLVERS!r}:",
        "    try:",
        "        importlib.import_module(name)",
        "    except ModuleNotFoundError:",
        "        missing.append(name)",
        "print(','.join(missing))",
    ])
    out = subprocess.run([sys.executable, "-c", probe], cwd=tmp_path, env=_clean_env(),
                         capture_output=True, text=True, check=True).stdout.strip()
    assert out == ",".join(SOLVERS)


def test_the_solver_folders_are_the_sub_packages() -> None:
    """The repository's milp/, heuristics/, exact/ and peers/ are what mrta.milp etc. load
    (mrta/milp is a link to ../milp), so there is one copy of each."""
    for name in SOLVERS:
        link = ROOT / "mrta" / name
        assert link.is_symlink() and link.resolve() == (ROOT / name).resolve()


def _import_graph() -> dict[str, set[str]]:
    import grimp

    graph = grimp.build_graph("mrta", cache_dir=None)
    return {m: set(graph.find_modules_directly_imported_by(m)) for m in graph.modules}


def _circles(adjacent: dict[str, set[str]]) -> list[list[str]]:
    """The strongly connected components of more than one module (Tarjan, iteratively)."""
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    stack: list[str] = []
    on_stack: set[str] = set()
    found: list[list[str]] = []
    for root in sorted(adjacent):
        if root in index:
            continue
        work = [(root, iter(sorted(adjacent[root])))]
        index[root] = low[root] = len(index)
        stack.append(root)
        on_stack.add(root)
        while work:
            v, children = work[-1]
            for w in children:
                if w not in index:
                    index[w] = low[w] = len(index)
                    stack.append(w)
                    on_stack.add(w)
                    work.append((w, iter(sorted(adjacent.get(w, ())))))
                    break
                if w in on_stack:
                    low[v] = min(low[v], index[w])
            else:
                work.pop()
                if work:
                    low[work[-1][0]] = min(low[work[-1][0]], low[v])
                if low[v] == index[v]:
                    part = []
                    while True:
                        w = stack.pop()
                        on_stack.discard(w)
                        part.append(w)
                        if w == v:
                            break
                    if len(part) > 1:
                        found.append(sorted(part))
    return found


def test_the_circle_finder_finds_a_circle() -> None:
    assert _circles({"a": {"b"}, "b": {"c"}, "c": {"a"}, "d": {"a"}}) == [["a", "b", "c"]]
    assert _circles({"a": {"b"}, "b": set()}) == []


def test_no_two_modules_import_each_other_not_even_inside_a_function() -> None:
    """grimp reads every import statement, those in function bodies included."""
    assert _circles(_import_graph()) == []


def test_the_floors_contract_is_kept() -> None:
    """pyproject.toml's import-linter contract: each floor imports only from those below."""
    run = subprocess.run([_tool("lint-imports"), "--no-cache"], cwd=ROOT, capture_output=True,
                         text=True)
    assert run.returncode == 0, run.stdout[-3000:] + run.stderr[-2000:]


def test_ruff_finds_nothing() -> None:
    run = subprocess.run([_tool("ruff"), "check", "."], cwd=ROOT, capture_output=True,
                         text=True)
    assert run.returncode == 0, run.stdout[-3000:]


def test_mypy_finds_nothing() -> None:
    run = subprocess.run([_tool("mypy")], cwd=ROOT, capture_output=True, text=True)
    assert run.returncode == 0, run.stdout[-3000:]
