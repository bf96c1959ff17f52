"""Validation (issue 16, findings 5-7): every bad number, file or record is one line naming the
file, the key and what is allowed, exit 2; nothing silently wrong, nothing half-written."""

from __future__ import annotations

import io
import json
import shutil
import time
import zipfile
from pathlib import Path

import numpy as np
import pytest
from typer.testing import CliRunner

from hddbench.cli import app

REPO = Path(__file__).resolve().parents[1]
CONFIGS = REPO / "configs"
DEMO_CTRL = CONFIGS / "controllers" / "nss-demo-pid-notch.yaml"
runner = CliRunner()
N10 = 10 * 220  # samples of a 10-revolution nss-v1 run


def _one_line(res, code: int = 2) -> str:
    assert res.exit_code == code, res.output
    text = res.output.strip()
    assert "Traceback" not in text and "allow_pickle" not in text, text
    assert len(text.splitlines()) == 1, text
    return text


def _simulate(folder: Path, body: str, *extra: str):
    shutil.copy(DEMO_CTRL, folder / "ctrl.yaml")
    (folder / "exp.yaml").write_text(body)
    out = folder / "out"
    res = runner.invoke(app, ["simulate", str(folder / "exp.yaml"), "--out", str(out),
                              "--no-report", *extra])
    if res.exit_code != 0:
        assert not out.exists()
        assert not [p for p in folder.iterdir() if p.name.startswith(".out")]
    return res


HEAD = "name: t\nplant: nss-v1\ncontroller: ctrl.yaml\nsimulation: {revolutions: 10}\n"
BAD_CONFIGS = {
    "inf scale": (HEAD + "disturbances: {sensor: {scale: .inf}}\n",
                  ["disturbances.sensor.scale", "finite"]),
    "nan text scale": (HEAD + "disturbances: {sensor: {scale: 'nan'}}\n",
                       ["disturbances.sensor.scale", "finite number"]),
    "huge scale": (HEAD + "disturbances: {torque: {scale: 1.0e300}}\n",
                   ["disturbances.torque.scale", "less than or equal to 1000"]),
    "nan loop gain": ("name: t\nplant: {set: nss-v1, loop_gains: [1.0, .nan]}\n"
                      "controller: ctrl.yaml\n", ["plant.loop_gains.1", "finite"]),
    "huge loop gain": ("name: t\nplant: {set: nss-v1, loop_gains: [1.0e9]}\n"
                       "controller: ctrl.yaml\n", ["plant.loop_gains", "<= 100"]),
    "duplicate loop gains": ("name: t\nplant: {set: nss-v1, loop_gains: [1.0, 1.0]}\n"
                             "controller: ctrl.yaml\n", ["plant.loop_gains", "once"]),
    "empty cases": ("name: t\nplant: {set: nss-v1, cases: []}\ncontroller: ctrl.yaml\n",
                    ["plant.cases", "at least 1"]),
    "duplicate cases": ("name: t\nplant: {set: nss-v1, cases: [3, 3]}\ncontroller: ctrl.yaml\n",
                        ["plant.cases", "case 3 is listed twice"]),
    "huge seed": (HEAD.replace("revolutions: 10", "revolutions: 10, seed: 99999999999999999999"),
                  ["simulation.seed", "4294967295"]),
    "seed range overflows": (HEAD.replace("revolutions: 10", "revolutions: 10, seed: 4294967295,"
                                          " seeds: 2"), ["simulation", "exceeds 4294967295"]),
    "duplicate key": (HEAD + "plant: nss-v2\n", ["duplicate key 'plant'", "line 5"]),
    "deep nesting": ("name: t\nplant: nss-v1\ncontroller: ctrl.yaml\ndescription: "
                     + "[" * 200 + "]" * 200 + "\n", ["nested more than 32 levels"]),
    "very deep nesting": ("name: t\nx: " + "[" * 20000 + "]" * 20000 + "\n", ["nested"]),
    "num empty": ("name: t\nplant: nss-v1\ncontroller: {kind: discrete, stage1: "
                  "{num: [], den: [1, 0]}}\n", ["controller.stage1.num", "at least 1"]),
    "num zero": ("name: t\nplant: nss-v1\ncontroller: {kind: discrete, stage1: "
                 "{num: [0, 0], den: [1, 0]}}\n", ["controller.stage1", "identically zero"]),
    "ragged A": ("name: t\nplant: nss-v1\ncontroller: {kind: discrete, stage1: "
                 "{A: [[1, 2], [3]], B: [1, 0], C: [1, 0], D: 0}}\n",
                 ["controller.stage1", "not a rectangular matrix"]),
    "non-square A": ("name: t\nplant: nss-v1\ncontroller: {kind: discrete, stage1: "
                     "{A: [[1, 2, 3], [4, 5, 6]], B: [1, 0], C: [1, 0], D: 0}}\n",
                     ["controller.stage1", "A must be square, got shape (2, 3)"]),
    "hold on stage2": ("name: t\nplant: nss-v1\ncontroller: {kind: discrete, stage1: "
                       "{num: [1], den: [1, 0]}, stage2: {sections: [{num: [1], den: [1, 0], "
                       "hold_segments: [1.0]}]}}\n",
                       ["controller.stage2", "hold_segments applies to stage1 only"]),
    "nan hold": ("name: t\nplant: nss-v1\ncontroller: {kind: discrete, stage1: "
                 "{D: [1, 2], hold_segments: [0.5, .nan]}}\n",
                 ["controller.stage1.hold_segments.1", "finite"]),
}


@pytest.mark.parametrize("case", sorted(BAD_CONFIGS))
def test_bad_numbers_and_structures_are_refused_naming_file_and_key(tmp_path, case):
    body, fragments = BAD_CONFIGS[case]
    text = _one_line(_simulate(tmp_path, body))
    assert "exp.yaml" in text, text
    for f in fragments:
        assert f in text, (f, text)


def test_non_utf8_yaml_is_refused(tmp_path):
    shutil.copy(DEMO_CTRL, tmp_path / "ctrl.yaml")
    (tmp_path / "exp.yaml").write_bytes(b"name: t\ndescription: caf\xe9\nplant: nss-v1\n")
    text = _one_line(runner.invoke(app, ["simulate", str(tmp_path / "exp.yaml")]))
    assert "exp.yaml: not UTF-8 text (byte 0xe9 on line 2)" in text


def test_duplicate_cases_on_the_command_line(tmp_path):
    text = _one_line(_simulate(tmp_path, HEAD, "--cases", "0,2,0"))
    assert "--cases" in text and "selected twice" in text
    text = _one_line(_simulate(tmp_path, HEAD, "--cases", "0-99999999999999"))
    assert "not within 0..29" in text


def test_controller_file_errors_name_the_file_and_key(tmp_path):
    (tmp_path / "c.yaml").write_text("kind: discrete\nname: c\nstage1: {A: [[1, 0]], B: [1], "
                                     "C: [1], D: 0}\n")
    (tmp_path / "exp.yaml").write_text("name: t\nplant: nss-v1\ncontroller: c.yaml\n")
    text = _one_line(runner.invoke(app, ["simulate", str(tmp_path / "exp.yaml")]))
    assert "c.yaml: stage1: A must be square, got shape (1, 2)" in text


# ----------------------------------------------------------------------------- replay files
def _savez(path: Path, **over):
    arrays = {"torque": np.zeros(2 * N10), "sensor": np.zeros(N10), "flutter": np.zeros(N10),
              "rro": np.zeros(N10)}
    arrays.update(over)
    np.savez(path, **arrays)


def _npy_bytes(header: dict, data: bytes) -> bytes:
    buf = io.BytesIO()
    np.lib.format.write_array_header_1_0(buf, header)
    return buf.getvalue() + data


def _bomb(path: Path, shape: tuple[int, ...]) -> None:
    """An .npz whose torque header declares ``shape`` but which holds almost no data."""
    _savez(path)
    with zipfile.ZipFile(path) as zf:
        members = {n: zf.read(n) for n in zf.namelist()}
    members["torque.npy"] = _npy_bytes(
        {"descr": "<f8", "fortran_order": False, "shape": shape}, b"\0" * 64)
    with zipfile.ZipFile(path, "w", zipfile.ZIP_DEFLATED) as zf:
        for n, b in members.items():
            zf.writestr(n, b)


def _replays(folder: Path) -> dict[str, tuple[Path, list[str]]]:
    cases: dict[str, tuple[Path, list[str]]] = {}

    def add(name, fragments, maker):
        path = folder / f"{name}.npz"
        maker(path)
        cases[name] = (path, fragments)

    add("complex", ["array 'sensor' holds complex"],
        lambda p: _savez(p, sensor=np.zeros(N10, complex)))
    add("bool", ["array 'rro' holds boolean"], lambda p: _savez(p, rro=np.zeros(N10, bool)))
    add("strings", ["array 'flutter' holds text"],
        lambda p: _savez(p, flutter=np.array(["a"] * N10)))
    add("pickled", ["array 'sensor' holds Python objects (pickled)"],
        lambda p: np.savez(p, torque=np.zeros(2 * N10), sensor=np.array([{}] * N10, object),
                           flutter=np.zeros(N10), rro=np.zeros(N10)))
    add("3-D", ["array 'sensor' is 3-D"], lambda p: _savez(p, sensor=np.zeros((1, 1, N10))))
    add("empty", ["array 'rro' is empty"], lambda p: _savez(p, rro=np.zeros((0, N10))))
    add("nan", ["array 'flutter' has a non-finite value (nan) at seed row 0, sample 7"],
        lambda p: _savez(p, flutter=np.where(np.arange(N10) == 7, np.nan, 0.0)))
    add("huge value", ["array 'sensor' has a value of magnitude 1e+300"],
        lambda p: _savez(p, sensor=np.full(N10, 1e300)))
    add("missing", ["has no array 'rro'"],
        lambda p: np.savez(p, torque=np.zeros(2 * N10), sensor=np.zeros(N10),
                           flutter=np.zeros(N10)))
    add("rows differ", ["different numbers of seeds"],
        lambda p: _savez(p, sensor=np.zeros((2, N10))))
    add("npy", ["single-array .npy file"], lambda p: p.write_bytes(
        _npy_bytes({"descr": "<f8", "fortran_order": False, "shape": (3,)}, b"\0" * 24)))
    add("truncated", ["not a readable .npz"], lambda p: (_savez(p), p.write_bytes(
        p.read_bytes()[: len(p.read_bytes()) // 2])))
    add("text file", ["not a readable .npz"], lambda p: p.write_text("torque,sensor\n1,2\n"))
    add("bomb length", ["has 1000000000000 samples per seed but the simulation needs 4400"],
        lambda p: _bomb(p, (10**12,)))
    add("bomb rows", ["array 'torque' is truncated"], lambda p: _bomb(p, (10**6, 2 * N10)))
    return cases


def test_bad_replay_files_are_refused_from_their_headers(tmp_path):
    shutil.copy(DEMO_CTRL, tmp_path / "ctrl.yaml")
    for name, (path, fragments) in _replays(tmp_path).items():
        (tmp_path / "exp.yaml").write_text(
            f"name: t\nplant: {{set: nss-v1, cases: [0]}}\ncontroller: ctrl.yaml\n"
            f"disturbances: {{replay: {path.name}}}\nsimulation: {{revolutions: 10}}\n")
        t0 = time.perf_counter()
        res = runner.invoke(app, ["simulate", str(tmp_path / "exp.yaml"), "--out",
                                  str(tmp_path / "out"), "--no-report"])
        elapsed = time.perf_counter() - t0
        text = _one_line(res)
        assert f"{path.name}" in text, (name, text)
        for f in fragments:
            assert f in text, (name, f, text)
        assert elapsed < 30, (name, elapsed)  # refused before loading or computing much
        assert not (tmp_path / "out").exists()


def test_the_replay_headers_are_read_before_any_data(tmp_path, monkeypatch):
    from hddbench.errors import ConfigError
    from hddbench.npz_files import read_arrays

    _bomb(tmp_path / "b.npz", (4096, 2 * N10))  # 144 MB declared, 64 bytes stored
    loaded = []
    monkeypatch.setattr(np, "load", lambda *a, **k: loaded.append(a))
    needs = {"torque": 2 * N10, "sensor": N10, "flutter": N10, "rro": N10}
    with pytest.raises(ConfigError, match="truncated: its header declares 144179200 bytes"):
        read_arrays(tmp_path / "b.npz", needs)
    assert loaded == []


def test_replay_with_too_many_rows_is_refused_by_size(tmp_path):
    from hddbench.errors import ConfigError
    from hddbench.npz_files import MAX_REPLAY_BYTES, read_headers

    rows = MAX_REPLAY_BYTES // (8 * 5 * N10) + 1
    path = tmp_path / "big.npz"
    with zipfile.ZipFile(path, "w") as zf:  # honest sizes in the zip directory, data absent
        for name, n in (("torque", 2 * N10), ("sensor", N10), ("flutter", N10), ("rro", N10)):
            zf.writestr(name + ".npy", _npy_bytes(
                {"descr": "<f8", "fortran_order": False, "shape": (rows, n)}, b""))
    assert read_headers(path, ("torque",))["torque"].shape == (rows, 2 * N10)
    from hddbench import npz_files

    def stored(h, need, where):  # pretend the data is there: the total must still be refused
        return None

    orig = npz_files._check_header
    npz_files._check_header = stored
    try:
        with pytest.raises(ConfigError, match="GiB in memory"):
            npz_files.read_arrays(path, {"torque": 2 * N10, "sensor": N10, "flutter": N10,
                                         "rro": N10})
    finally:
        npz_files._check_header = orig


# ----------------------------------------------------------------------------- stored results
@pytest.fixture(scope="module")
def run_dir(tmp_path_factory):
    out = tmp_path_factory.mktemp("runs") / "base"
    res = runner.invoke(app, ["simulate", str(CONFIGS / "experiments" / "nss-v1-demo.yaml"),
                              "--out", str(out), "--revolutions", "30", "--cases", "0,1"])
    assert res.exit_code == 0, res.output
    return out


@pytest.fixture(scope="module")
def baseline(run_dir, tmp_path_factory):
    path = tmp_path_factory.mktemp("bl") / "base.json"
    assert runner.invoke(app, ["baseline", str(run_dir), "--to", str(path)]).exit_code == 0
    return path


def _copy(src: Path, dst: Path) -> Path:
    shutil.copytree(src, dst)
    return dst


def _edited(baseline: Path, tmp_path: Path, edit) -> Path:
    data = json.loads(baseline.read_text())
    edit(data)
    path = tmp_path / "edited.json"
    path.write_text(json.dumps(data))
    return path


def _drop_everywhere(d, name):
    d["metrics"].pop(name)
    for c in d["cases"]:
        c.pop(name)
    for scope in ("mean", "worst", "worst_case"):
        d["summary"][scope].pop(name)


CORRUPT_BASELINES = {
    "garbage": (lambda p: p.write_bytes(b"\x00\xff\x13garbage"), "not valid JSON"),
    "stable as text": (lambda d: d["cases"][0].update(stable="yes"), "cases.0.stable"),
    "cases not a list": (lambda d: d.update(cases={"a": 1}), "malformed at cases"),
    "figure as text": (lambda d: d["cases"][1].update(rpe_pp="1.0"), "rpe_pp: not a finite"),
    "figure missing in a case": (lambda d: d["cases"][1].pop("tpe_pp"), "lacks metric tpe_pp"),
    "metric deleted everywhere": (lambda d: _drop_everywhere(d, "tpe_pp"),
                                  "tpe_pp of the run are not in the baseline"),
    "summary missing a metric": (lambda d: d["summary"]["mean"].pop("rpe_pp"),
                                 "summary.mean lacks metric(s) rpe_pp"),
    "bad direction": (lambda d: d["metrics"]["rpe_pp"].update(better="sideways"),
                      "metrics.rpe_pp.better"),
}


@pytest.mark.parametrize("case", sorted(CORRUPT_BASELINES))
def test_a_corrupted_baseline_is_unusable_exit_2(run_dir, baseline, tmp_path, case):
    edit, fragment = CORRUPT_BASELINES[case]
    if case == "garbage":
        path = tmp_path / "g.json"
        edit(path)
    else:
        path = _edited(baseline, tmp_path, edit)
    res = runner.invoke(app, ["check", str(run_dir), "--baseline", str(path)])
    assert res.exit_code == 2, res.output
    assert fragment in res.output and "Traceback" not in res.output, res.output


@pytest.mark.parametrize("content", [b"[]", b"\xff\xfe\x00", b'{"api_version": 1, "config": 5}',
                                     b"{" * 100000])
def test_a_corrupted_run_json_is_unusable_for_check_and_report(run_dir, baseline, tmp_path,
                                                               content):
    run = _copy(run_dir, tmp_path / "run")
    (run / "run.json").write_bytes(content)
    for args in (["check", str(run), "--baseline", str(baseline)], ["report", str(run)],
                 ["baseline", str(run), "--to", str(tmp_path / "b.json")]):
        res = runner.invoke(app, args)
        # a report needs only the api_version of run.json (its header shows '?' for the rest)
        lenient = args[0] == "report" and content.startswith(b'{"api_version": 1')
        assert res.exit_code in ((0, 2) if lenient else (2,)), (args, res.output)
        assert "Traceback" not in res.output and "run" in res.output
    assert not (tmp_path / "b.json").exists()


@pytest.mark.parametrize("damage", ["truncate", "objects", "garbage", "flip"])
def test_a_corrupted_pes_npz_is_named_by_report_never_a_temp_folder(run_dir, tmp_path, damage):
    run = _copy(run_dir, tmp_path / "run")
    pes = run / "pes.npz"
    if damage == "truncate":
        pes.write_bytes(pes.read_bytes()[:2000])
    elif damage == "objects":
        np.savez(pes, pes=np.array([None, {}], object))
    elif damage == "garbage":
        pes.write_bytes(b"PK\x03\x04" + b"\x00" * 100)
    else:
        raw = bytearray(pes.read_bytes())
        raw[len(raw) // 2] ^= 0xFF
        pes.write_bytes(bytes(raw))
    before = {p.name: p.read_bytes() for p in run.iterdir() if p.is_file()}
    text = _one_line(runner.invoke(app, ["report", str(run)]))
    assert f"{run}/pes.npz" in text and ".tmp-" not in text, text
    assert {p.name: p.read_bytes() for p in run.iterdir() if p.is_file()} == before
    res = runner.invoke(app, ["compare", str(run), "--out", str(tmp_path / "cmp")])
    assert res.exit_code == 2 and "pes.npz" in res.output and not (tmp_path / "cmp").exists()


def test_report_errors_name_the_users_folder(run_dir, tmp_path):
    run = _copy(run_dir, tmp_path / "run")
    (run / "analysis.json").write_text("{}")
    text = _one_line(runner.invoke(app, ["report", str(run)]))
    assert str(run) in text and ".tmp-" not in text


# ----------------------------------------------------------------------------- sweep chunks
def test_a_tampered_resume_chunk_is_recomputed_not_used(tmp_path, caplog):
    from hddbench.config import load_experiment
    from hddbench.errors import SimulationError
    from hddbench.tasks.sweep import parse_perturb, plan_sweep, run_sweep
    from hddbench.tasks.sweep.executors import LocalExecutor
    from hddbench.tasks.sweep.store import partial_root

    cfg = load_experiment(CONFIGS / "experiments" / "nss-v1-demo.yaml").with_simulation(
        revolutions=30)
    plan = plan_sweep(cfg, parse_perturb("loop_gain=0.9:1.1:4"), chunk_size=2)
    run_sweep(plan, tmp_path / "ref", plots=False)

    class DiesAfterOne(LocalExecutor):
        def run(self, ctx, chunks):
            for i, res in enumerate(super().run(ctx, chunks)):
                if i == 1:
                    raise SimulationError("worker killed")
                yield res

    out = tmp_path / "run"
    with pytest.raises(SimulationError):
        run_sweep(plan, out, executor=DiesAfterOne(), plots=False)
    chunk = partial_root(out) / plan.key / "chunk-00000.json"
    record = json.loads(chunk.read_text())
    rows = record["chunk"]
    key = next(k for k, v in rows.items() if isinstance(v, list) and v)
    rows[key] = rows[key][::-1] if len(rows[key]) > 1 else rows[key]
    record["chunk"]["edited"] = True  # a hand edit, checksum left as it was
    chunk.write_text(json.dumps(record))
    with caplog.at_level("WARNING", logger="hddbench"):
        res = run_sweep(plan, out, resume=True, plots=False)
    assert "fails its checksum" in caplog.text
    assert 0 in res.computed and res.reused == []
    assert (out / "sweep.csv").read_bytes() == (tmp_path / "ref" / "sweep.csv").read_bytes()


@pytest.mark.parametrize("bad, fragment", [
    (lambda: {"u": np.zeros(8, complex)}, "holds complex"),
    (lambda: {"u": np.zeros(8, bool)}, "holds boolean"),
    (lambda: {"u": np.array([{}], object)}, "Python objects"),
    (lambda: {"u": np.zeros((2, 2, 2))}, "is 3-D"),
])
def test_a_seek_feedforward_npz_table_is_checked_from_its_headers(tmp_path, bad, fragment):
    from hddbench.errors import ConfigError
    from hddbench.problems.nss_seek.feedforward import read_table

    path = tmp_path / "ff.npz"
    np.savez(path, **bad())
    with pytest.raises(ConfigError, match=fragment) as err:
        read_table(path, "exp.yaml", "feedforward.0")
    assert err.value.key == "feedforward.0.file" and "allow_pickle" not in str(err.value)
    np.savez(path, u=np.arange(4.0), ts=np.float64(1e-4))
    got = read_table(path, "exp.yaml", "feedforward.0")
    assert got["u"].tolist() == [0.0, 1.0, 2.0, 3.0] and got["ts"].tolist() == [1e-4]
    path.write_bytes(b"PK\x03\x04 damaged")
    with pytest.raises(ConfigError, match="not a readable .npz"):
        read_table(path, "exp.yaml", "feedforward.0")


@pytest.mark.parametrize("params", ["tau: 1.0e+300\nalpha: [1.2, 6, 6]",
                                    "tau: 0.0016\nalpha: [1.0e+300, 6, 6]",
                                    "tau: 1.0e-300\nalpha: [1.2, 6, 6]"])
def test_a_design_that_breaks_down_numerically_is_a_design_error(tmp_path, params):
    (tmp_path / "c.yaml").write_text(f"kind: cra-pid\nname: c\n{params}\n")
    res = runner.invoke(app, ["design", str(tmp_path / "c.yaml"), "--out", str(tmp_path / "d")])
    text = _one_line(res)
    assert text.startswith(f"error: {tmp_path / 'c.yaml'}") and "RuntimeWarning" not in text
    assert not (tmp_path / "d").exists()
