"""The IEEJ report's per-path margin table and the marks on bode_paths.png."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

import hddbench
from hddbench.problems.ieej_ds.analysis import IeejAnalysis
from hddbench.problems.ieej_ds.report import handoff, sampled_margins

CI = Path(__file__).resolve().parents[1] / "configs" / "experiments" / "ci" / "ieej-ds-example.yaml"


def test_path_table_matches_the_run_margins_and_marks_the_handoff(tmp_path):
    """Combined-loop margins from the stored samples equal the run's refined margins (0.1 dB,
    0.1 deg); each path's crossover is where its stored |L| is 1; the hand-off is where the two
    paths' |L| meet; the report shows the table and bode_paths.png."""
    run = hddbench.run(str(CI), cases=[1, 8])
    folder = run.save(tmp_path / "r")
    an = IeejAnalysis.read(folder)
    f = an.cases[0].frequency_hz
    for c, case in zip(an.cases, run.cases, strict=True):
        m = sampled_margins(f, c.open_loop)
        assert m["gain_margin_db"] == pytest.approx(case["gain_margin_db"], abs=0.1)
        assert m["phase_margin_deg"] == pytest.approx(case["phase_margin_deg"], abs=0.1)
    for i, _ in enumerate(an.cases):
        for j in range(2):
            fc = sampled_margins(f, an.path_open_loop[i, j])["crossover_hz"]
            assert abs(np.interp(fc, f, np.abs(an.path_open_loop[i, j])) - 1.0) < 0.02
        fh, dphi = handoff(f, an.path_open_loop[i, 0], an.path_open_loop[i, 1])
        a = np.interp(fh, f, np.abs(an.path_open_loop[i, 0]))
        b = np.interp(fh, f, np.abs(an.path_open_loop[i, 1]))
        assert a == pytest.approx(b, rel=0.02) and 0 <= dphi <= 180
    text = (folder / "report.md").read_text()
    assert "## Each path alone and the sum" in text and "paths cross [Hz]" in text
    assert (folder / "bode_paths.png").stat().st_size > 10_000
