"""Evaluation figures against a direct, loop-based implementation of the toolbox definitions."""

from __future__ import annotations

import numpy as np
import pytest

from hddbench.core.metrics import evaluation_start, pes_metrics, position_3sigma, summarise


def _reference(pes_track, sectors, start):
    """The toolbox's evperf written out with loops (track -> %TP, ddof = 1)."""
    x = [v * 100 for v in pes_track[start:]]
    rd = len(x) // sectors
    rpe, var = [], []
    for j in range(sectors):
        col = [x[r * sectors + j] for r in range(rd)]
        m = sum(col) / rd
        rpe.append(m)
        var.append(sum((c - m) ** 2 for c in col) / (rd - 1))
    mean = sum(x) / len(x)
    std = (sum((v - mean) ** 2 for v in x) / (len(x) - 1)) ** 0.5
    return {
        "nrpe_3sigma": 3 * (sum(var) / sectors) ** 0.5,
        "rpe_pp": max(rpe) - min(rpe),
        "pes_3sigma": 3 * std,
        "tpe_pp": max(x) - min(x),
    }


def test_evaluation_window_drops_first_10_ms():
    Ts = 60 / 7200 / 220
    assert evaluation_start(Ts) == 264
    assert 263 * Ts < 0.01 <= 264 * Ts + 1e-15


def test_pes_metrics_match_loop_reference():
    rng = np.random.default_rng(0)
    sectors, start = 20, 7
    rro = rng.normal(size=sectors) * 0.05
    pes = np.tile(rro, 13)[: 20 * 13 - 3] + rng.normal(size=20 * 13 - 3) * 0.02
    got = pes_metrics(pes, sectors, start)
    ref = _reference(pes, sectors, start)
    for k in ref:
        assert got[k] == pytest.approx(ref[k], rel=1e-12), k


def test_pure_repeatable_signal_has_zero_nrpe():
    sectors = 220
    seq = np.sin(2 * np.pi * np.arange(sectors) / sectors) * 0.1
    pes = np.tile(seq, 10)
    got = pes_metrics(pes, sectors, 0)
    assert got["nrpe_3sigma"] == pytest.approx(0.0, abs=1e-12)
    assert got["rpe_pp"] == pytest.approx(20.0 * np.ptp(seq) / 0.2, rel=1e-12)


def test_batched_shapes_and_position_moments():
    rng = np.random.default_rng(1)
    pes = rng.normal(size=(3, 2, 1000)) * 0.01
    got = pes_metrics(pes, 50, 100)
    assert got["nrpe_3sigma"].shape == (3, 2)
    x = rng.normal(size=5000) * 0.03 + 0.01
    moments = np.array([x.size, x.sum(), (x * x).sum()])
    assert position_3sigma(moments) == pytest.approx(300 * x.std(ddof=1), rel=1e-10)


def test_too_short_run_is_a_clear_error():
    with pytest.raises(ValueError, match="at least 2 revolutions"):
        pes_metrics(np.zeros(300), 220, 264)


def test_summary_mean_worst_and_unstable_cases():
    per_seed = {"nrpe_3sigma": np.array([[8.0, 9.0], [7.0, 7.0], [np.nan, np.nan]])}
    stable = np.array([True, True, False])
    info = [{"label": "a"}, {"label": "b"}, {"label": "c"}]
    out = summarise(per_seed, stable, info)
    assert out["cases"][0]["nrpe_3sigma"] == 8.5
    assert out["cases"][0]["nrpe_3sigma_std"] == pytest.approx(np.std([8, 9], ddof=1))
    assert out["cases"][2]["nrpe_3sigma"] is None and out["cases"][2]["stable"] is False
    assert out["summary"]["mean"]["nrpe_3sigma"] == pytest.approx(7.75)
    assert out["summary"]["worst"]["nrpe_3sigma"] == 8.5
    assert out["summary"]["worst_case"]["nrpe_3sigma"] == "a"
    assert out["summary"]["unstable_cases"] == ["c"]
