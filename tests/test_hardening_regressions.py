"""Track-following regressions of issue 25 (class 2): YAML alias bombs refused before any
walk, designer options that cannot be met refused in words (exit 2), up front."""

from __future__ import annotations

import os
import threading
import time
from pathlib import Path

import pytest
from typer.testing import CliRunner

from hddbench.cli import app
from hddbench.config import MAX_YAML_VALUES, load_yaml
from hddbench.errors import ConfigError

runner = CliRunner()

LAUGHS = 'a: &a ["lol","lol","lol","lol","lol","lol","lol","lol","lol"]\n' + "".join(
    f"{b}: &{b} [{', '.join([f'*{a}'] * 9)}]\n" for a, b in zip("abcdefgh", "bcdefghi"))
BOMB = LAUGHS + "name: x\nplant: nss-v1\ncontroller: {kind: pid}\n"


def _one_line(res, code: int = 2) -> str:
    assert res.exit_code == code, res.output
    text = res.output.strip()
    assert "Traceback" not in text and len(text.splitlines()) == 1, text
    return text


def test_a_billion_laughs_config_is_refused_in_under_a_second(tmp_path):
    path = tmp_path / "bomb.yaml"
    path.write_text(BOMB)  # 9**9 = 387 million strings once expanded
    t0 = time.process_time()
    with pytest.raises(ConfigError, match=f"more than {MAX_YAML_VALUES} values once its aliases"):
        load_yaml(path)
    assert time.process_time() - t0 < 1.0
    for command in (["simulate", str(path), "--out", str(tmp_path / "o")],
                    ["design", str(path), "--out", str(tmp_path / "o")],
                    ["predict", str(path)]):
        text = _one_line(runner.invoke(app, command))
        assert str(path) in text and "alias" in text
    assert sorted(p.name for p in tmp_path.iterdir()) == ["bomb.yaml"]


def test_an_anchor_that_refers_to_itself_is_refused(tmp_path):
    path = tmp_path / "self.yaml"
    path.write_text("name: &n [1, *n]\n")
    with pytest.raises(ConfigError, match="contains an alias of itself"):
        load_yaml(path)


def test_aliases_within_the_bound_still_load(tmp_path):
    path = tmp_path / "ok.yaml"
    path.write_text("base: &g [0.8, 1.0, 1.2]\nname: x\nplant: {set: nss-v1, loop_gains: *g}\n")
    data = load_yaml(path)
    assert data["plant"]["loop_gains"] == [0.8, 1.0, 1.2] == data["base"]


def test_an_alias_bomb_in_a_run_folders_config_is_refused_by_report(tmp_path):
    run = tmp_path / "run"
    exp = tmp_path / "exp.yaml"
    ctrl = Path(__file__).resolve().parents[1] / "configs/controllers/nss-demo-pid-notch.yaml"
    exp.write_text(f"name: exp\nplant: nss-v1\ncontroller: {ctrl}\n")
    assert runner.invoke(app, ["simulate", str(exp), "--out", str(run), "--revolutions", "30",
                               "--cases", "0"]).exit_code == 0
    (run / "config.yaml").write_text(LAUGHS)
    before = sorted(p.name for p in run.iterdir())
    t0 = time.process_time()
    text = _one_line(runner.invoke(app, ["report", str(run)]))
    assert time.process_time() - t0 < 5.0
    assert f"{run / 'config.yaml'}" in text and "alias" in text
    assert sorted(p.name for p in run.iterdir()) == before


def test_a_fifo_config_is_refused_without_waiting_for_a_writer(tmp_path):
    fifo = tmp_path / "exp.yaml"
    os.mkfifo(fifo)
    done: list[BaseException] = []

    def load() -> None:
        try:
            load_yaml(fifo)
        except ConfigError as exc:
            done.append(exc)

    worker = threading.Thread(target=load, daemon=True)
    worker.start()
    worker.join(10)
    if worker.is_alive():  # unblock it before failing
        with open(fifo, "w"):
            pass
        pytest.fail("load_yaml blocked on a FIFO")
    assert "FIFO" in str(done[0]) and "refused without reading" in str(done[0])


@pytest.mark.parametrize("body, fragments", [
    ("kind: sdhinf\nname: c\nimplementation: uniform-1000\n",
     ["implementation", "hold segments 1000 is above the limit of 256"]),
    ("kind: sdhinf\nname: c\nimplementation: nonuniform-30\nmin_segment: 0.05\n",
     ["30 segments of at least min_segment = 0.05 Ts take 1.5 Ts", "at most 20 segments"]),
    ("kind: discrete\nname: c\nstage1: {num: [1.0e+308, -1.0e+308], den: [1.0, -1.0]}\n",
     ["stage1", "magnitude 1e+308", "at most 1e+12"]),
    ("kind: discrete\nname: c\nstage1: {num: [1.0, 1.0], den: [1.0e-300, -1.0]}\n",
     ["stage1", "den[0] is not near zero"]),
    ("kind: discrete\nname: c\nstage1: {A: [[1.0e+300]], B: [1], C: [1], D: 0}\n",
     ["stage1", "A of the realisation"]),
])
def test_designer_options_that_cannot_be_met_are_refused_up_front(tmp_path, body, fragments):
    (tmp_path / "c.yaml").write_text(body)
    t0 = time.process_time()
    text = _one_line(runner.invoke(app, ["design", str(tmp_path / "c.yaml"), "--out",
                                         str(tmp_path / "d")]))
    assert time.process_time() - t0 < 5.0  # refused from the config, before any synthesis
    assert text.startswith(f"error: {tmp_path / 'c.yaml'}")
    for f in fragments:
        assert f in text, (f, text)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["c.yaml"]


def test_an_overflowing_lifted_loop_is_unstable_not_a_linalg_error():
    import numpy as np

    from hddbench.core.loop import ClosedLoop

    loop = ClosedLoop.__new__(ClosedLoop)
    object.__setattr__(loop, "F", np.array([[np.inf, 0.0], [0.0, 0.5]]))
    assert loop.spectral_radius == np.inf and not loop.stable
