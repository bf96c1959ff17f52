"""Exit codes and messages (issue 16, findings 5 and 7): 2 for user errors, 3 and a saved
traceback for internal errors, one plain line each (no rich boxes, markup or emoji)."""

from __future__ import annotations

import re
import shutil
from pathlib import Path

import pytest
from typer.testing import CliRunner

from hddbench.cli import app

CONFIGS = Path(__file__).resolve().parents[1] / "configs"
DEMO = CONFIGS / "experiments" / "nss-v1-demo.yaml"
runner = CliRunner()


def _one_line(res, code: int) -> str:
    assert res.exit_code == code, res.output
    text = res.output.strip()
    assert "Traceback" not in text and "╭" not in text and "│" not in text, text
    assert len(text.splitlines()) == 1, text
    return text


@pytest.mark.parametrize("args, fragment", [
    (["simulate", str(DEMO), "--revolutions", "0"], "--revolutions"),
    (["simulate", str(DEMO), "--seeds", "x"], "--seeds"),
    (["simulate"], "Missing argument"),
    (["simulate", str(DEMO), "--no-such-option"], "--no-such-option"),
    (["no-such-command"], "no-such-command"),
    (["sweep", str(DEMO), "--perturb", "loop_gain=1", "--chunk-size", "0"], "--chunk-size"),
])
def test_usage_errors_are_one_line_exit_2(args, fragment):
    text = _one_line(runner.invoke(app, args), 2)
    assert text.startswith("error: ") and fragment in text and "--help" in text


def test_user_text_is_printed_literally_no_emoji_no_markup(tmp_path):
    text = _one_line(runner.invoke(app, ["sweep", str(DEMO), "--perturb", "loop_gain=a:b:c",
                                         "--out", str(tmp_path / "s")]), 2)
    assert "loop_gain=a:b:c" in text and "\U0001f171" not in text
    text = _one_line(runner.invoke(app, ["report", str(tmp_path / "[bold]x[/]:smile:")]), 2)
    assert "[bold]x[/]:smile:" in text


def test_an_unexpected_error_is_exit_3_with_the_saved_traceback(tmp_path, monkeypatch):
    import hddbench.problems.nss_tf.run

    def broken(*_a, **_k):
        raise ZeroDivisionError("float division by zero")

    monkeypatch.setattr(hddbench.problems.nss_tf.run, "run_experiment", broken)
    out = tmp_path / "run"
    text = _one_line(runner.invoke(app, ["simulate", str(DEMO), "--out", str(out)]), 3)
    assert text.startswith("internal error: ZeroDivisionError: float division by zero")
    saved = Path(re.search(r"the traceback is saved in (\S+?);", text).group(1))
    try:
        body = saved.read_text()
        assert "Traceback (most recent call last)" in body and "ZeroDivisionError" in body
        assert "in broken" in body
    finally:
        saved.unlink()
    assert not out.exists() and list(tmp_path.iterdir()) == []


def test_memory_error_is_a_clean_user_error(tmp_path, monkeypatch):
    import hddbench.problems.nss_tf.run

    def too_big(*_a, **_k):
        raise MemoryError

    monkeypatch.setattr(hddbench.problems.nss_tf.run, "run_experiment", too_big)
    text = _one_line(runner.invoke(app, ["simulate", str(DEMO), "--out", str(tmp_path / "r")]), 2)
    assert "not enough memory" in text


def test_check_all_reports_an_unusable_experiment_and_goes_on(tmp_path):
    ci = tmp_path / "ci"
    ci.mkdir()
    shutil.copy(CONFIGS / "controllers" / "nss-demo-pid-notch.yaml", tmp_path / "ctrl.yaml")
    (ci / "a-broken.yaml").write_bytes(b"name: \xff\xfe\nplant: nss-v1\n")
    (ci / "b-good.yaml").write_text(
        "name: b-good\nplant: {set: nss-v1, cases: [0]}\ncontroller: ../ctrl.yaml\n"
        "simulation: {revolutions: 30}\n")
    base = tmp_path / "baselines"
    res = runner.invoke(app, ["check", "--all", str(ci), "--baselines", str(base), "--update"])
    assert res.exit_code == 2, res.output  # the broken one is unusable; the good one was judged
    assert "a-broken.yaml" in res.output and "not UTF-8" in res.output
    assert "b-good: baseline rewritten" in res.output and (base / "b-good.json").exists()
    assert "Traceback" not in res.output


def test_check_all_goes_on_after_an_internal_error_and_exits_3(tmp_path, monkeypatch):
    import hddbench.problems.nss_tf.run

    ci = tmp_path / "ci"
    ci.mkdir()
    shutil.copy(CONFIGS / "controllers" / "nss-demo-pid-notch.yaml", tmp_path / "ctrl.yaml")
    for name in ("a", "b"):
        (ci / f"{name}.yaml").write_text(
            f"name: {name}\nplant: {{set: nss-v1, cases: [0]}}\ncontroller: ../ctrl.yaml\n"
            "simulation: {revolutions: 30}\n")
    real = hddbench.problems.nss_tf.run.run_experiment

    def first_one_breaks(cfg, *a, **k):
        if cfg.name == "a":
            raise IndexError("boom")
        return real(cfg, *a, **k)

    monkeypatch.setattr(hddbench.problems.nss_tf.run, "run_experiment", first_one_breaks)
    res = runner.invoke(app, ["check", "--all", str(ci), "--baselines", str(tmp_path / "bl"),
                              "--update"])
    assert res.exit_code == 3, res.output
    assert "internal error: IndexError: boom" in res.output
    assert "traceback is saved in" in res.output
    assert (tmp_path / "bl" / "b.json").exists() and not (tmp_path / "bl" / "a.json").exists()
