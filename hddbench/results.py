"""Results folders: written complete or not at all, versioned, with provenance.

A run folder is built under a temporary sibling name and renamed into place when every file is
written; an existing folder is never replaced without ``force``.  ``run.json`` carries the
results ``api_version``, package versions, git commit, machine, config hash and timings; readers
refuse a folder of another ``api_version``.
"""

from __future__ import annotations

import contextlib
import json
import os
import platform
import subprocess
from collections.abc import Iterator
from datetime import datetime, timezone
from pathlib import Path
from typing import Any

from .errors import ResultsError
from .output_folders import staged_folder
from .user_files import regular_file_problem

__all__ = [
    "API_VERSION",
    "atomic_directory",
    "provenance",
    "write_json",
    "read_json",
    "read_run",
    "read_metrics",
    "read_record",
    "check_metrics",
    "REQUIRED_RUN_FILES",
]

#: Version of the results layout; bump when a file's meaning changes.
API_VERSION = 1
REQUIRED_RUN_FILES = ("run.json", "config.yaml", "metrics.json", "design.json")


def write_json(path: Path, data: Any) -> None:
    """Pretty JSON, keys in insertion order."""
    path.write_text(json.dumps(data, indent=2, allow_nan=False) + "\n")


#: Largest JSON file of a results folder read [bytes] (a 54-case metrics.json is ~200 KiB).
MAX_RESULT_JSON_BYTES = 256 * 2**20
_REDO = "re-run the experiment to write it again"


def read_json(path: Path) -> Any:
    """Load a JSON file, naming the file on failure.

    Only a regular file of at most :data:`MAX_RESULT_JSON_BYTES` is read (a FIFO or device
    put in its place is refused from its status, without reading).
    """
    problem = regular_file_problem(Path(path))
    if problem == "file not found":
        raise ResultsError(f"{path}: file not found")
    if problem is not None:
        raise ResultsError(f"{path}: {problem}; refused without reading it")
    if os.path.getsize(path) > MAX_RESULT_JSON_BYTES:
        raise ResultsError(f"{path}: larger than {MAX_RESULT_JSON_BYTES // 2**20} MiB: not a "
                           "results file hddbench wrote")
    try:
        return json.loads(Path(path).read_text(encoding="utf-8"))
    except FileNotFoundError:
        raise ResultsError(f"{path}: file not found") from None
    except json.JSONDecodeError as exc:
        raise ResultsError(f"{path}: not valid JSON ({exc.msg} at line {exc.lineno})") from None
    except UnicodeDecodeError as exc:
        raise ResultsError(f"{path}: not valid JSON (not UTF-8 text at byte {exc.start})") from None
    except RecursionError:
        raise ResultsError(f"{path}: not valid JSON (nested too deeply)") from None
    except OSError as exc:
        raise ResultsError(f"{path}: cannot read ({exc.strerror or exc})") from None


@contextlib.contextmanager
def atomic_directory(
    target: Path, force: bool = False, kind: str = "simulate", require_marker: bool = True
) -> Iterator[Path]:
    """Yield a temporary folder that becomes ``target`` when the block ends without error.

    See :mod:`hddbench.output_folders`: ``target`` is locked for this process, ``force``
    replaces only a folder hddbench wrote (its marker records ``kind`` and :data:`API_VERSION`),
    and a folder that appeared meanwhile is never deleted.

    Raises
    ------
    ResultsError
        If ``target`` exists and ``force`` is False (nothing already computed is lost), or it
        is not hddbench's to replace, or another run is writing it.
    """
    with staged_folder(
        target, force, kind=kind, api_version=API_VERSION, require_marker=require_marker
    ) as tmp:
        yield tmp


def _git_commit() -> str | None:
    here = Path(__file__).resolve().parent
    try:
        out = subprocess.run(
            ["git", "rev-parse", "HEAD"], cwd=here, capture_output=True, text=True, timeout=5
        )
    except (OSError, subprocess.SubprocessError):
        return None
    if out.returncode != 0:
        return None
    dirty = subprocess.run(
        ["git", "status", "--porcelain", "--untracked-files=no"],
        cwd=here,
        capture_output=True,
        text=True,
        timeout=5,
    ).stdout.strip()
    return out.stdout.strip() + ("-dirty" if dirty else "")


def _versions() -> dict[str, str | None]:
    from importlib.metadata import PackageNotFoundError, version

    out: dict[str, str | None] = {}
    for pkg in ("hddbench", "numpy", "scipy", "control", "slycot", "matplotlib", "pydantic"):
        try:
            out[pkg] = version(pkg)
        except PackageNotFoundError:
            out[pkg] = None
    return out


def now_iso() -> str:
    """Current UTC time, ISO 8601."""
    return datetime.now(timezone.utc).isoformat(timespec="seconds")


def provenance(config_hash: str, resolved: dict[str, Any], started: str, **extra: Any) -> dict:
    """The ``run.json`` record."""
    return {
        "api_version": API_VERSION,
        "kind": extra.pop("kind", "simulate"),
        "config_hash": config_hash,
        "config": resolved,
        "versions": _versions(),
        "git_commit": _git_commit(),
        "machine": {
            "platform": platform.platform(),
            "python": platform.python_version(),
            "processor": platform.machine(),
            "cpus": os.cpu_count(),
        },
        "started": started,
        "finished": now_iso(),
        **extra,
    }


def _kind(value: Any) -> str:
    return {dict: "a mapping", list: "a list", str: "text", type(None): "null", bool: "true/false",
            int: "a number", float: "a number"}.get(type(value), type(value).__name__)


def check_metrics(data: Any, path: Path) -> dict[str, Any]:
    """``data`` if it has the shape every problem's ``metrics.json`` has, else a refusal.

    The shape: a mapping; ``cases`` a list of mappings, each with a text ``label``;
    ``summary`` a mapping whose ``mean`` and ``worst`` are mappings; ``by_input`` (a seek's),
    when present, a mapping of mappings.

    Raises
    ------
    ResultsError
        ``{path}: cases is null, not a list of case records; ...``: one line naming the file
        and the key.
    """
    def bad(what: str) -> ResultsError:
        return ResultsError(f"{path}: {what}; the folder is damaged: {_REDO}")

    if not isinstance(data, dict):
        raise bad(f"holds {_kind(data)}, not a metrics record (a mapping with cases and summary)")
    cases = data.get("cases")
    if not isinstance(cases, list):
        raise bad(f"cases is {_kind(cases)}, not a list of case records")
    for i, case in enumerate(cases):
        if not isinstance(case, dict) or not isinstance(case.get("label"), str):
            raise bad(f"cases.{i} is {_kind(case)}, not a case record with a label")
    summary = data.get("summary")
    if not isinstance(summary, dict):
        raise bad(f"summary is {_kind(summary)}, not a mapping")
    for scope in ("mean", "worst"):
        if not isinstance(summary.get(scope), dict):
            raise bad(f"summary.{scope} is {_kind(summary.get(scope))}, not a mapping of figures")
    by_input = data.get("by_input", {})
    if not isinstance(by_input, dict) or not all(isinstance(v, dict) for v in by_input.values()):
        raise bad("by_input is not a mapping of per-input records")
    return data


def read_metrics(folder: Path) -> dict[str, Any]:
    """``metrics.json`` of a run folder, its shape checked (:func:`check_metrics`)."""
    path = Path(folder) / "metrics.json"
    return check_metrics(read_json(path), path)


def read_record(path: Path) -> dict[str, Any]:
    """A JSON file of a results folder that must hold a mapping (``design.json``)."""
    data = read_json(path)
    if not isinstance(data, dict):
        raise ResultsError(f"{path}: holds {_kind(data)}, not a record (a mapping); the folder is "
                           f"damaged: {_REDO}")
    return data


def read_run(run_dir: Path, required: tuple[str, ...] = REQUIRED_RUN_FILES) -> dict[str, Any]:
    """``run.json`` of a complete run folder of this ``api_version``.

    Raises
    ------
    ResultsError
        Not a folder, files missing (an incomplete run), or another ``api_version``.
    """
    run_dir = Path(run_dir)
    if not run_dir.is_dir():
        raise ResultsError(f"{run_dir} is not a run folder (no such directory)")
    missing = [f for f in required if not (run_dir / f).exists()]
    if missing:
        raise ResultsError(f"{run_dir} is not a complete run folder: missing {', '.join(missing)}")
    run = read_json(run_dir / "run.json")
    if not isinstance(run, dict):
        raise ResultsError(f"{run_dir / 'run.json'}: not a run record (a JSON object)")
    api = run.get("api_version")
    if api != API_VERSION:
        raise ResultsError(
            f"{run_dir} was written with results api_version {api}; this hddbench reads "
            f"api_version {API_VERSION}: re-run the experiment"
        )
    return run
