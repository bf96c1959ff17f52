"""The README's Python API example and examples/ run as written (so they cannot rot)."""

from __future__ import annotations

import os
import re
import subprocess
import sys
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[1]


def _readme_python_api_example() -> str:
    text = (REPO / "README.md").read_text()
    section = text.split("## Quickstart", 1)[1].split("\n## ", 1)[0]
    blocks = re.findall(r"```python\n(.*?)```", section, flags=re.S)
    assert blocks, "README section 'Quickstart' has no python example"
    return blocks[0]


def test_readme_python_api_example_runs(tmp_path, monkeypatch, capsys):
    """Executed verbatim: evaluate the PID + benchmark notches, print the table, plot the PSD."""
    from matplotlib.image import imread

    code = _readme_python_api_example()
    monkeypatch.chdir(tmp_path)
    exec(compile(code, "README.md (Quickstart)", "exec"), {"__name__": "__readme__"})
    out = capsys.readouterr().out
    assert "NRPE 3σ" in out and "m10 k-10%" in out and "worst" in out
    worst_nrpe, worst_gm_case = out.strip().split("\n")[-1].split(" ", 1)
    assert 7.0 < float(worst_nrpe) < 10.5  # the toolbox's summary-plot range, about
    assert worst_gm_case == "m05 k+10%"  # README "Loop analysis": the demo's worst Gm case
    img = imread(tmp_path / "pes_psd.png")
    assert img.shape[0] > 300 and img.shape[1] > 600


@pytest.mark.slow
def test_tune_pid_gain_example_runs():
    env = {**os.environ, "PYTHONPATH": str(REPO), "MPLBACKEND": "Agg"}
    res = subprocess.run(
        [sys.executable, str(REPO / "examples" / "tune_pid_gain.py"), "--revolutions", "30",
         "--maxiter", "6"],
        env=env, capture_output=True, text=True, timeout=600,
    )
    assert res.returncode == 0, res.stderr
    m = re.search(r"optimal gain k = ([0-9.]+): mean NRPE 3σ ([0-9.]+) %TP", res.stdout)
    assert m, res.stdout
    k, nrpe = float(m.group(1)), float(m.group(2))
    assert 0.5 <= k <= 1.6
    base = re.search(r"k = 1\.0000: NRPE 3σ mean ([0-9.]+)", res.stdout)
    assert base and nrpe <= float(base.group(1)) + 1e-9  # never worse than the start
