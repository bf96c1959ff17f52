"""The example notebooks (jupytext percent scripts under examples/) run, quickly, as written."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[1]
#: every example notebook and a line its quick run must print (beyond finishing with exit 0)
NOTEBOOKS = {
    "own_controller.py": "nrpe_3sigma  mean over the cases: ",
    "seek.py": '"seek_time_ms"',
    "ieej_dual_stage.py": "case 9 (c9 HT g-5%): 3σ(yc) 14.54",
    "tune.py": "'kind': 'cra-pid'",
    "sweep.py": "9 plants; columns: ",
}


def test_every_example_is_listed():
    """A new example notebook is executed here too (tune_pid_gain.py has its own test)."""
    found = {p.name for p in (REPO / "examples").glob("*.py")}
    assert found - {"tune_pid_gain.py"} - {p for p in found if p.startswith("_")} == set(NOTEBOOKS)


@pytest.mark.parametrize("name", sorted(NOTEBOOKS))
def test_notebook_is_a_jupytext_percent_script(name):
    jupytext = pytest.importorskip("jupytext")
    nb = jupytext.read(REPO / "examples" / name)
    kinds = [c.cell_type for c in nb.cells]
    assert kinds[0] == "markdown" and nb.cells[0].source.startswith("# "), name  # a title
    assert kinds.count("code") >= 2 and kinds.count("markdown") >= 2, kinds


@pytest.mark.parametrize("name", sorted(NOTEBOOKS))
def test_notebook_runs(name, tmp_path):
    """Each notebook with ``--quick`` in a fresh folder: exit 0, its result printed, and every
    file it writes inside that folder's results/examples/."""
    env = {**os.environ, "PYTHONPATH": str(REPO), "MPLBACKEND": "Agg"}
    res = subprocess.run([sys.executable, str(REPO / "examples" / name), "--quick"], cwd=tmp_path,
                         env=env, capture_output=True, text=True, timeout=600)
    assert res.returncode == 0, res.stdout[-2000:] + res.stderr[-2000:]
    assert NOTEBOOKS[name] in res.stdout, res.stdout[-2000:]
    written = {p.relative_to(tmp_path).parts[:2] for p in tmp_path.rglob("*") if p.is_file()}
    assert written <= {("results", "examples")}, written
