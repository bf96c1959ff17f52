"""The report of a run, its atomic rebuild from the stored files, and comparisons of runs."""

from __future__ import annotations

import csv
import json
import shutil
from pathlib import Path

import numpy as np
import pytest
from PIL import Image
from typer.testing import CliRunner

from hddbench.cli import app
from hddbench.core import plots
from hddbench.problems.nss_tf.report import REPORT_FILES, rebuild_report

CONFIGS = Path(__file__).resolve().parents[1] / "configs"
DEMO = CONFIGS / "experiments" / "nss-v1-demo.yaml"
runner = CliRunner()


def _simulate(out: Path, *extra: str) -> Path:
    res = runner.invoke(app, ["simulate", str(DEMO), "--out", str(out), "--revolutions", "80",
                              "--cases", "0,1,2,12", *extra])
    assert res.exit_code == 0, res.output
    return out


@pytest.fixture(scope="module")
def run_dir(tmp_path_factory):
    return _simulate(tmp_path_factory.mktemp("runs") / "demo")


def test_simulate_writes_the_full_report(run_dir):
    for name in REPORT_FILES:  # the demo's notch stage is a 2-segment hold
        assert (run_dir / name).exists(), name
    for name in REPORT_FILES[1:]:
        with Image.open(run_dir / name) as im:
            assert im.size[0] >= 900 and im.size[1] >= 400
    md = (run_dir / "report.md").read_text()
    run = json.loads((run_dir / "run.json").read_text())
    assert run["config_hash"] in md
    assert f"numpy {run['versions']['numpy']}" in md
    assert "| K | NRPE | Bw(Hz) | Gm(dB) | Pm(deg) |" in md
    for name in REPORT_FILES[1:]:
        assert f"]({name})" in md
    metrics = json.loads((run_dir / "metrics.json").read_text())
    nominal = metrics["cases"][0]
    assert nominal["label"] == "m01 k+0%"
    # Table I row of the nominal case carries the metrics.json figures
    row = (f"| nss-demo-pid-notch, m01 k+0% | {nominal['nrpe_3sigma']:.3f} | "
           f"{nominal['bandwidth_hz']:.0f} | {nominal['gain_margin_db']:.2f} | "
           f"{nominal['phase_margin_deg']:.2f} |")
    assert row in md
    # every per-case row is present, and "|S|max" does not break the table
    table = md.split("## Per case")[1].split("## Definitions")[0]
    lines = [ln for ln in table.splitlines() if ln.startswith("| m")]
    assert len(lines) == 4
    n_cols = table.splitlines()[2].replace("\\|", "").count("|")
    assert all(ln.replace("\\|", "").count("|") == n_cols for ln in lines)
    with (run_dir / "metrics.csv").open() as fh:
        rows = list(csv.DictReader(fh))
    assert float(rows[0]["gain_margin_db"]) == pytest.approx(nominal["gain_margin_db"])


def test_report_rebuilds_from_the_stored_files(run_dir, tmp_path):
    copy = tmp_path / "copy"
    shutil.copytree(run_dir, copy)
    before = (copy / "report.md").read_text()
    (copy / "cases.png").unlink()
    (copy / "report.md").write_text("stale")
    res = runner.invoke(app, ["report", str(copy)])
    assert res.exit_code == 0, res.output
    assert (copy / "report.md").read_text() == before
    assert (copy / "cases.png").exists()
    assert sorted(p.name for p in tmp_path.iterdir()) == ["copy"]  # no staging folder left
    with np.load(copy / "pes.npz") as a, np.load(run_dir / "pes.npz") as b:
        np.testing.assert_array_equal(a["pes"], b["pes"])


def test_a_failed_rebuild_leaves_the_run_untouched(run_dir, tmp_path, monkeypatch):
    copy = tmp_path / "copy"
    shutil.copytree(run_dir, copy)
    before = {p.name: p.read_bytes() for p in copy.iterdir()}

    def boom(*args, **kwargs):
        raise RuntimeError("disk full")

    monkeypatch.setattr(plots, "plot_cases", boom)
    with pytest.raises(RuntimeError, match="disk full"):
        rebuild_report(copy)
    assert {p.name: p.read_bytes() for p in copy.iterdir()} == before
    assert sorted(p.name for p in tmp_path.iterdir()) == ["copy"]


@pytest.mark.parametrize("remove", [None, "analysis.npz", "run.json"])
def test_report_on_an_incomplete_folder_exits_2(run_dir, tmp_path, remove):
    target = tmp_path / "run"
    if remove is None:
        target.mkdir()
    else:
        shutil.copytree(run_dir, target)
        (target / remove).unlink()
    res = runner.invoke(app, ["report", str(target)])
    assert res.exit_code == 2
    assert "not a complete run folder" in res.output
    assert remove is None or remove in res.output
    assert "Traceback" not in res.output


def test_compare_writes_one_table_and_overlays(run_dir, tmp_path):
    other = _simulate(tmp_path / "two-seeds", "--seeds", "2")
    out = tmp_path / "cmp"
    res = runner.invoke(app, ["compare", str(run_dir), str(other), "--out", str(out)])
    assert res.exit_code == 0, res.output
    for name in ("compare.md", "compare.csv", "compare_psd.png", "compare_sensitivity.png",
                 "compare_cases.png"):
        assert (out / name).exists(), name
    with (out / "compare.csv").open() as fh:
        rows = list(csv.DictReader(fh))
    assert [r["run"] for r in rows] == ["demo", "two-seeds"]
    m = json.loads((other / "metrics.json").read_text())
    assert float(rows[1]["nrpe_3sigma worst [%TP]"]) == pytest.approx(
        m["summary"]["worst"]["nrpe_3sigma"])
    assert float(rows[1]["gain_margin_db nominal [dB]"]) == pytest.approx(
        m["cases"][0]["gain_margin_db"])
    md = (out / "compare.md").read_text()
    assert md.count("| demo |") == 1 and "![PES spectrum" in md
    again = runner.invoke(app, ["compare", str(run_dir), "--out", str(out)])
    assert again.exit_code == 2 and "--force" in again.output
    bad = runner.invoke(app, ["compare", str(run_dir), str(tmp_path), "--out",
                              str(tmp_path / "cmp2")])
    assert bad.exit_code == 2 and "not a complete run folder" in bad.output


@pytest.mark.parametrize("plant,stable", [("nss-v1-nominal", True), ("{set: nss-v1, cases: [0]}",
                                                                       False)])
def test_single_rate_report_without_hold_function(tmp_path, plant, stable):
    """The PID alone: single-rate (no hold_function.png); unstable on the resonant model."""
    exp = tmp_path / "pid.yaml"
    exp.write_text(
        "name: pid-only\nplant: " + plant + "\ndisturbances: nss\n"
        "controller: {kind: discrete, name: pid, stage1: {num: [0.043243243243243246, "
        "-0.08525525525525526, 0.042042042042042045], den: [1, -1, 0]}}\n"
        "simulation: {revolutions: 80}\n"
    )
    out = tmp_path / "run"
    res = runner.invoke(app, ["simulate", str(exp), "--out", str(out)])
    assert res.exit_code == 0, res.output
    assert not (out / "hold_function.png").exists()
    for name in ("report.md", "bode_open_loop.png", "sensitivity.png", "cases.png"):
        assert (out / name).exists(), name
    assert (out / "pes_psd.png").exists() == stable
    md = (out / "report.md").read_text()
    summary = md.split("## Summary\n\n", 1)[1]
    if stable:
        assert summary.startswith("Stable on all 1 cases.")
        assert "Figures not drawn" not in md
    else:  # the summary leads with the count; the PES figures are listed as not drawn, why
        assert summary.startswith("**1/1 case UNSTABLE (no stable case: no mean or worst).** "
                                  "UNSTABLE: m01 k+0%.")
        for name in ("pes_time", "pes_psd", "histograms"):
            assert f"- `{name}.png`: the nominal case m01 k+0% is UNSTABLE" in md
        assert "| m01 k+0% | **UNSTABLE** |" in md


def test_segment_averages_of_a_cellwise_hold():
    """Heights of an implementation = mean of H(t) over each segment (cells may be split)."""
    from hddbench.core.plots import segment_averages

    H = np.arange(8.0)[:, None] * np.array([[1.0, -2.0]])  # 8 equal cells, 2 entries
    avg = segment_averages(H, np.array([0.25, 0.5, 0.25]))
    np.testing.assert_allclose(avg[:, 0], [0.5, 3.5, 6.5])
    np.testing.assert_allclose(avg[:, 1], [-1.0, -7.0, -13.0])
    odd = segment_averages(H, np.array([0.0625 * 3, 1 - 0.0625 * 3]))  # 1.5 cells, 6.5 cells
    np.testing.assert_allclose(odd[0, 0], (0 * 1 + 1 * 0.5) / 1.5)
