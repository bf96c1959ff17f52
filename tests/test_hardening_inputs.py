"""One input-checking layer for every problem (issue 25, class 3): seek configs and
feedforward tables, IEEJ RRO files, .mat files, perturbation factors, tune options and API
arguments are refused in one line naming the file and key, before any work."""

from __future__ import annotations

import os
import shutil
import threading
import time
from pathlib import Path

import pytest
from typer.testing import CliRunner

from hddbench.cli import app
from hddbench.errors import ConfigError
from hddbench.user_files import check_values, cut, read_user_bytes

REPO = Path(__file__).resolve().parents[1]
CONFIGS = REPO / "configs"
runner = CliRunner()


def _one_line(res, code: int = 2) -> str:
    assert res.exit_code == code, res.output
    text = res.output.strip()
    assert "Traceback" not in text and "Warning" not in text, text
    assert len(text.splitlines()) == 1, text
    assert len(text) < 600, text  # no 8 KB line
    return text


def _files(folder: Path) -> list[str]:
    return sorted(p.name for p in folder.iterdir())


# ------------------------------------------------------------------------- the shared layer
@pytest.mark.parametrize("special", ["fifo", "/dev/zero", "/dev/urandom", "folder"])
def test_only_regular_files_are_read_and_never_a_byte_of_the_others(tmp_path, special):
    if special == "fifo":
        path = tmp_path / "f"
        os.mkfifo(path)
    elif special == "folder":
        path = tmp_path
    else:
        path = Path(special)
    out: list[BaseException] = []
    worker = threading.Thread(target=lambda: out.append(pytest.raises(
        ConfigError, read_user_bytes, path, 1024, "exp.yaml", "rro.file", "RRO file").value),
        daemon=True)
    worker.start()
    worker.join(10)
    assert not worker.is_alive(), f"reading {path} blocked"
    msg = str(out[0])
    assert msg.startswith("exp.yaml: rro.file: RRO file") and "not a regular file" in msg


def test_a_file_is_refused_by_its_size_before_reading(tmp_path, monkeypatch):
    big = tmp_path / "big.csv"
    with big.open("wb") as fh:
        fh.truncate(3 * 2**20)  # sparse: its size, no data
    monkeypatch.setattr(os, "read", lambda *_a: pytest.fail("read before the size check"))
    with pytest.raises(ConfigError, match=r"larger than 1 MiB \(3 MiB\)"):
        read_user_bytes(big, 2**20, "exp.yaml", "k", "table")


def test_values_are_checked_for_finiteness_and_range_naming_where():
    check_values([1.0, -2.0], 10.0, what="column 'u'", source="f.yaml", key="k")
    with pytest.raises(ConfigError, match=r"f.yaml: k: column 'u' has a non-finite value \(nan\) "
                                          "at sample 1"):
        check_values([1.0, float("nan")], 10.0, what="column 'u'", source="f.yaml", key="k")
    with pytest.raises(ConfigError, match="magnitude 1e\\+308 at seed row 1, sample 0; allowed at "
                                          "most 1e\\+01 A"):
        check_values([[1.0], [1e308]], 10.0, what="x", source="f", key="k", unit="A",
                     axes=("seed row", "sample"))


def test_long_values_are_cut():
    assert cut(10**300) == "1e+300" and "digits" in cut(10**5000)
    long = cut("x" * 8192)
    assert len(long) < 80 and "8192 characters" in long


# ------------------------------------------------------------------------------------ seek
SEEK = """name: s
task: seek
plant: {set: nss-v2-seek, cases: [0], loop_gains: [1.0]}
disturbances: none
seek: {distances_track: [10], duration_s: 0.02, output_points: 10}
feedforward: {name: t, file: t.csv, column: u, reference: y}
"""


def _seek(tmp_path: Path, body: str = SEEK, table: str | None = "u,y\n0.1,1\n-0.1,10\n"):
    (tmp_path / "exp.yaml").write_text(body)
    if table is not None:
        (tmp_path / "t.csv").write_text(table)
    before = _files(tmp_path)
    res = runner.invoke(app, ["simulate", str(tmp_path / "exp.yaml"), "--out",
                              str(tmp_path / "out"), "--no-report"])
    if res.exit_code != 0:
        assert _files(tmp_path) == before  # no out/, no lock, no temporary
    return res


BAD_SEEKS = {
    "distance 1e308": ("distances_track: [10]", "distances_track: [1.0e+308]",
                       ["seek.distances_track", "at most 1e+06"]),
    "duration 1e300": ("duration_s: 0.02", "duration_s: 1.0e+300",
                       ["seek.duration_s", "less than or equal to 1"]),
    "fft points": ("output_points: 10}", "output_points: 10, fft_points: 1000000000}",
                   ["seek.fft_points", "1048576"]),
    "ieej disturbances": ("disturbances: none", "disturbances: ieej-ds",
                          ["disturbances", "another benchmark problem"]),
    "seed": ("disturbances: none", "disturbances: none\nsimulation: {seed: 4294967296}",
             ["simulation.seed", "4294967295"]),
    "fsc samples": ("feedforward: {name: t, file: t.csv, column: u, reference: y}",
                    "feedforward: {kind: fsc, samples: 10000}",
                    ["feedforward.samples", "less than or equal to 2000"]),
    "fsc reference time": ("feedforward: {name: t, file: t.csv, column: u, reference: y}",
                           "feedforward: {kind: fsc, reference_plant: nss-v2-seek, "
                           "reference_time_s: 1000}",
                           ["feedforward.reference_time_s", "less than or equal to 1"]),
    "fsc longer than the seek": ("feedforward: {name: t, file: t.csv, column: u, reference: y}",
                                 "feedforward: {kind: fsc, reference_plant: nss-v2-seek, "
                                 "reference_time_s: 0.5}",
                                 ["exp.yaml: feedforward:", "13225 samples but the seek lasts "
                                  "only 529 periods"]),
    "fsc no rest state": ("feedforward: {name: t, file: t.csv, column: u, reference: y}",
                          "feedforward: {kind: fsc, plant: nss-v1}",
                          ["exp.yaml: feedforward.plant: design model 'nss-v1'",
                           "no rest state"]),
}


@pytest.mark.parametrize("case", sorted(BAD_SEEKS))
def test_seek_values_that_cannot_run_are_refused_naming_file_and_key(tmp_path, case):
    old, new, fragments = BAD_SEEKS[case]
    assert old in SEEK
    t0 = time.process_time()
    text = _one_line(_seek(tmp_path, SEEK.replace(old, new)))
    assert time.process_time() - t0 < 10.0
    for f in fragments:
        assert f in text, (f, text)


BAD_TABLES = {
    "empty": ("", "t.csv is empty (or only comments)"),
    "comments only": ("# a comment\n\n  # another\n", "t.csv is empty (or only comments)"),
    "header only": ("u,y\n", "t.csv has a header row but no data rows"),
    "ragged": ("u,y\n0.1,1\n0.2\n", "t.csv, line 3: 1 values for 2 columns"),
    "text": ("u,y\n0.1,one\n", "t.csv, line 2: not a row of numbers (0.1,one)"),
    "nan": ("u,y\n0.1,1\nnan,10\n", "column 'u' of t.csv has a non-finite value (nan) at sample 1"),
    "huge": ("u,y\n0.1,1\n1e308,10\n", "column 'u' of t.csv has a value of magnitude 1e+308"),
    "long header": ("u," + "y" * 8000 + "\n0.1,1\n", "column 'y' is not in t.csv"),
}


@pytest.mark.parametrize("case", sorted(BAD_TABLES))
def test_bad_feedforward_tables_are_refused_naming_file_and_key(tmp_path, case):
    table, fragment = BAD_TABLES[case]
    text = _one_line(_seek(tmp_path, table=table))
    assert text.startswith(f"error: {tmp_path / 'exp.yaml'}: feedforward."), text
    assert fragment in text and "replay" not in text, text


def test_a_feedforward_npz_table_speaks_of_a_table_not_a_replay(tmp_path):
    (tmp_path / "t.npz").write_bytes(b"PK\x03\x04 damaged")
    text = _one_line(_seek(tmp_path, SEEK.replace("t.csv", "t.npz"), table=None))
    assert "feedforward.file" in text and "a feedforward table is an .npz" in text
    assert "replay" not in text


def test_a_good_table_still_runs(tmp_path):
    res = _seek(tmp_path)
    assert res.exit_code == 0, res.output


# ------------------------------------------------------------------------------- IEEJ RRO
def _ieej(tmp_path: Path, rro_file: str):
    shutil.copy(CONFIGS / "controllers" / "ieej-ds-example.yaml", tmp_path / "ctrl.yaml")
    (tmp_path / "dist.yaml").write_text(
        f"name: ieej-ds\nmode: port\nrro: {{enabled: true, scale: 1.0, file: '{rro_file}'}}\n")
    (tmp_path / "exp.yaml").write_text("name: i\nplant: ieej-ds\ndisturbances: dist.yaml\n"
                                       "controller: ctrl.yaml\nsimulation: {revolutions: 20}\n")
    before = _files(tmp_path)
    done: list = []
    worker = threading.Thread(target=lambda: done.append(runner.invoke(
        app, ["simulate", str(tmp_path / "exp.yaml"), "--out", str(tmp_path / "out"),
              "--no-report"])), daemon=True)
    worker.start()
    worker.join(60)
    assert not worker.is_alive(), "the run blocked on its RRO file"
    assert _files(tmp_path) == before
    return done[0]


def _rro(tmp_path: Path, bad: str) -> str:
    lines = ["1.0"] * 420
    lines[10] = bad
    (tmp_path / "r.csv").write_text("# header\n" + "\n".join(lines) + "\n")
    return "r.csv"


@pytest.mark.parametrize("bad, fragment", [
    ("nan", "RRO file r.csv has a non-finite value (nan) at value 10"),
    ("inf", "RRO file r.csv has a non-finite value (inf) at value 10"),
    ("1e308", "RRO file r.csv has a value of magnitude 1e+308 at value 10; allowed at most "
              "1e+05"),
    ("one", "RRO file r.csv, line 12: 'one' is not a number"),
])
def test_rro_values_are_refused_naming_the_disturbance_file(tmp_path, bad, fragment):
    text = _one_line(_ieej(tmp_path, _rro(tmp_path, bad)))
    assert text.startswith(f"error: {tmp_path / 'dist.yaml'}: rro.file: "), text
    assert fragment in text, text


@pytest.mark.parametrize("special", ["fifo", "/dev/zero", "/dev/urandom", "."])
def test_rro_files_that_are_not_regular_files_are_refused_without_reading(tmp_path, special):
    if special == "fifo":
        os.mkfifo(tmp_path / "fifo")
    text = _one_line(_ieej(tmp_path, special))
    assert text.startswith(f"error: {tmp_path / 'dist.yaml'}: rro.file: "), text
    assert "not a regular file: refused without reading it" in text
