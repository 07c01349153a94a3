"""The README's Python example runs as written, from the project's root, and its method table
lists every built-in method."""

from __future__ import annotations

import re
import subprocess
import sys

from conftest import ROOT

from mrta import methods

README = (ROOT / "README.md").read_text()


def test_the_readme_python_example_runs_as_written(tmp_path):
    block = README.split("## The Python API", 1)[1].split("```python", 1)[1].split("```", 1)[0]
    script = tmp_path / "example.py"
    # run from a copy of the paths the example names, in a scratch folder, as a user would
    script.write_text(f"import os\nos.chdir({str(ROOT)!r})\n" + block.replace(
        '"sol.json"', repr(str(tmp_path / "sol.json"))).replace(
        'out="small.csv"', f"out={str(tmp_path / 'small.csv')!r}"))
    out = subprocess.run([sys.executable, str(script)], capture_output=True, text=True,
                         timeout=300)
    assert out.returncode == 0, out.stderr
    assert "optimal decomposition 244.0 244" in out.stdout
    assert "detour-4x4,exact" in out.stdout


def test_the_readme_method_table_lists_every_built_in_method():
    table = README.split("Methods (`--method`", 1)[1].split("\n\n", 2)[1]
    listed = re.findall(r"^\| `(\w+)`", table, flags=re.M)
    builtin = [m for m in methods.METHODS.values() if m.target.split(":")[0].split(".")[:2] in
               (["mrta", s] for s in ("heuristics", "milp", "exact", "peers"))]
    assert sorted(listed) == sorted(m.name for m in builtin)
