"""Helpers the example notebooks share: where the repository's configs are, how to call the CLI.

Not an example itself (the leading underscore keeps it out of the executed examples).
"""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path


def repository() -> Path:
    """The hddbench checkout: this file's parent folder, or the first parent of the current
    folder that holds ``configs/`` (in a notebook, ``__file__`` is not defined)."""
    here = Path(__file__).resolve().parent.parent
    if (here / "configs").is_dir():
        return here
    for folder in [Path.cwd(), *Path.cwd().parents]:  # pragma: no cover - notebooks elsewhere
        if (folder / "configs").is_dir():
            return folder
    raise FileNotFoundError("run the examples from inside an hddbench checkout (configs/)")


def hddbench_cli(*args: str) -> str:
    """Run ``hddbench ARGS`` with this interpreter (as ``!hddbench ...`` in a notebook), print
    and return its output; a non-zero exit is an error carrying the CLI's one-line message."""
    res = subprocess.run([sys.executable, "-m", "hddbench", *args], capture_output=True,
                         text=True)
    print(res.stdout, end="")
    if res.returncode != 0:
        raise RuntimeError(f"hddbench {' '.join(args)} exited {res.returncode}: {res.stderr}")
    return res.stdout
