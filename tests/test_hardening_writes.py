"""Nothing a user owns is written through (issue 25, class 1): locks and single files are
created with O_EXCL/O_NOFOLLOW or renamed into place, never through a link; an existing file is
replaced only with --force and only if hddbench wrote it; an output that is an input is refused;
a failed write (a full disk) leaves nothing behind, not even a lock."""

from __future__ import annotations

import errno
import hashlib
import json
import os
import shutil
from pathlib import Path

import pytest
from typer.testing import CliRunner

from hddbench.cli import app
from hddbench.errors import ResultsError
from hddbench.output_folders import check_not_an_input, reserve, write_file

REPO = Path(__file__).resolve().parents[1]
DEMO_CTRL = REPO / "configs" / "controllers" / "nss-demo-pid-notch.yaml"
runner = CliRunner()
SHORT = ["--revolutions", "30", "--cases", "0", "--no-report"]


def _tree(root: Path) -> dict[str, str]:
    out = {}
    for p in sorted(root.rglob("*")):
        rel = str(p.relative_to(root))
        if p.is_symlink():
            out[rel] = "link->" + os.readlink(p)
        else:
            out[rel] = hashlib.sha256(p.read_bytes()).hexdigest() if p.is_file() else "dir"
    return out


def _experiment(folder: Path) -> Path:
    shutil.copy(DEMO_CTRL, folder / "ctrl.yaml")
    path = folder / "exp.yaml"
    path.write_text("name: exp\nplant: nss-v1\ncontroller: ctrl.yaml\n")
    return path


def _one_line_error(res, code: int = 2) -> str:
    assert res.exit_code == code, res.output
    text = res.output.strip()
    assert "Traceback" not in text and len(text.splitlines()) == 1, text
    return text


# ----------------------------------------------------------------------------------- locks
@pytest.mark.parametrize("kind", ["symlink", "hardlink", "text", "folder", "fifo"])
def test_a_lock_path_that_is_not_an_hddbench_lock_is_refused_and_left_untouched(tmp_path, kind):
    notes = tmp_path / "notes.txt"
    notes.write_text("my notes\n")
    lock = tmp_path / ".out.lock"
    if kind == "symlink":
        lock.symlink_to(notes.name)
    elif kind == "hardlink":
        os.link(notes, lock)
    elif kind == "text":
        lock.write_text("not a pid\n")
    elif kind == "folder":
        lock.mkdir()
    else:
        os.mkfifo(lock)
    exp = _experiment(tmp_path)
    before = _tree(tmp_path)
    text = _one_line_error(runner.invoke(app, ["simulate", str(exp), "--out",
                                               str(tmp_path / "out"), *SHORT]))
    assert f"{lock} exists and is not an hddbench lock" in text and "left untouched" in text
    assert _tree(tmp_path) == before  # notes.txt not truncated, the link still there
    assert notes.read_text() == "my notes\n"


def test_the_lock_of_a_killed_run_is_reused_and_removed(tmp_path):
    (tmp_path / ".out.lock").write_text("999999\n")  # kill -9 leaves the pid behind
    with reserve(tmp_path / "out"):
        assert (tmp_path / ".out.lock").read_text() == f"{os.getpid()}\n"
    assert not (tmp_path / ".out.lock").exists()


def test_a_full_disk_while_locking_leaves_no_lock_and_no_folder(tmp_path, monkeypatch):
    def full(*_a, **_k):
        raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC))

    monkeypatch.setattr(os, "write", full)
    with pytest.raises(ResultsError, match="disk full.*nothing was written"):
        with reserve(tmp_path / "new" / "deeper" / "out"):
            pass
    assert list(tmp_path.iterdir()) == []  # no lock, and the parents it created are gone


def test_a_failed_run_removes_the_parent_folders_it_created(tmp_path):
    with pytest.raises(RuntimeError):
        with reserve(tmp_path / "a" / "b" / "out"):
            raise RuntimeError("the run failed")
    assert list(tmp_path.iterdir()) == []


# ----------------------------------------------------------------------------- single files
def test_write_file_refuses_links_foreign_files_and_replaces_only_its_own(tmp_path):
    mine = tmp_path / "p.json"
    write_file(mine, '{"written_by": "hddbench", "n": 1}\n')
    with pytest.raises(ResultsError, match="already exists"):
        write_file(mine, '{"written_by": "hddbench", "n": 2}\n')
    write_file(mine, '{"written_by": "hddbench", "n": 2}\n', force=True)
    assert json.loads(mine.read_text())["n"] == 2
    foreign = tmp_path / "notes.json"
    foreign.write_text('{"mine": 1}\n')
    with pytest.raises(ResultsError, match="not written by hddbench"):
        write_file(foreign, "{}", force=True)
    link = tmp_path / "link.json"
    link.symlink_to(mine.name)
    with pytest.raises(ResultsError, match="symbolic link"):
        write_file(link, "{}", force=True)
    assert foreign.read_text() == '{"mine": 1}\n' and json.loads(mine.read_text())["n"] == 2
    dangling = tmp_path / "dangling.json"
    dangling.symlink_to("nowhere.json")
    with pytest.raises(ResultsError, match="already exists"):
        write_file(dangling, "{}")
    assert not (tmp_path / "nowhere.json").exists()
    assert sorted(p.name for p in tmp_path.iterdir()) == ["dangling.json", "link.json",
                                                           "notes.json", "p.json"]


@pytest.mark.parametrize("fail", ["write", "replace"])
def test_a_full_disk_while_writing_a_file_leaves_nothing_behind(tmp_path, monkeypatch, fail):
    old = tmp_path / "p.json"
    old.write_text('{"written_by": "hddbench", "n": 1}\n')

    def full(*_a, **_k):
        raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC))

    monkeypatch.setattr(os, fail, full)
    with pytest.raises(ResultsError, match="disk full"):
        write_file(old, '{"written_by": "hddbench", "n": 2}\n', force=True)
    if fail == "replace":  # a new file is linked (or renamed) into place, not replaced
        monkeypatch.setattr(os, "link", full)
        monkeypatch.setattr(os, "rename", full)
    with pytest.raises(ResultsError, match="disk full"):
        write_file(tmp_path / "sub" / "new.json", "{}")
    assert sorted(p.name for p in tmp_path.iterdir()) == ["p.json"]  # no temporary, no sub/
    assert json.loads(old.read_text())["n"] == 1


def test_predict_json_never_overwrites_follows_or_leaves_a_partial_file(tmp_path, monkeypatch):
    exp = str(_experiment(tmp_path))
    args = ["predict", exp, "--cases", "m01", "--revolutions", "50", "--json"]
    notes = tmp_path / "notes.txt"
    notes.write_text("keep me\n")
    link = tmp_path / "link.json"
    link.symlink_to(notes.name)
    for target in (notes, link):
        text = _one_line_error(runner.invoke(app, [*args, str(target)]))
        assert "already exists" in text
        text = _one_line_error(runner.invoke(app, [*args, str(target), "--force"]))
        assert "left untouched" in text
    assert notes.read_text() == "keep me\n" and link.is_symlink()
    out = tmp_path / "p.json"
    assert runner.invoke(app, [*args, str(out)]).exit_code == 0
    first = json.loads(out.read_text())
    assert first["written_by"] == "hddbench" and first["kind"] == "prediction"
    assert runner.invoke(app, [*args, str(out), "--force"]).exit_code == 0  # its own file

    def full(*_a, **_k):
        raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC))

    monkeypatch.setattr(os, "write", full)
    res = runner.invoke(app, [*args, str(tmp_path / "q.json")])  # the table, then one line
    assert res.exit_code == 2 and "Traceback" not in res.output
    text = res.output.strip().splitlines()[-1]
    assert "disk full" in text and "nothing was written" in text
    assert sorted(p.name for p in tmp_path.iterdir()) == ["ctrl.yaml", "exp.yaml", "link.json",
                                                           "notes.txt", "p.json"]


def test_baseline_to_a_link_is_refused_and_the_link_target_kept(tmp_path):
    run = tmp_path / "run"
    assert runner.invoke(app, ["simulate", str(_experiment(tmp_path)), "--out", str(run),
                               *SHORT]).exit_code == 0
    good = tmp_path / "b.json"
    assert runner.invoke(app, ["baseline", str(run), "--to", str(good)]).exit_code == 0
    link = tmp_path / "link.json"
    link.symlink_to(good.name)
    before = good.read_bytes()
    for extra in ([], ["--force"]):
        _one_line_error(runner.invoke(app, ["baseline", str(run), "--to", str(link), *extra]))
    assert good.read_bytes() == before and link.is_symlink()


# ---------------------------------------------------------------------- outputs that are inputs
def test_compare_out_an_input_is_refused_and_the_input_kept(tmp_path):
    exp = _experiment(tmp_path)
    a, b = tmp_path / "A", tmp_path / "B"
    for run in (a, b):
        assert runner.invoke(app, ["simulate", str(exp), "--out", str(run), "--revolutions",
                                   "30", "--cases", "0"]).exit_code == 0
    before = _tree(tmp_path)
    for out in (a, tmp_path, a / "inside"):
        text = _one_line_error(runner.invoke(app, ["compare", str(a), str(b), "--out", str(out),
                                                   "--force"]))
        assert "the input" in text and "never replaces or changes an input" in text
    assert _tree(tmp_path) == before


def test_check_not_an_input_sees_through_spellings(tmp_path):
    (tmp_path / "A").mkdir()
    with pytest.raises(ResultsError, match="is the input"):
        check_not_an_input(tmp_path / "x" / ".." / "A", [tmp_path / "A"])
    check_not_an_input(tmp_path / "B", [tmp_path / "A"])
