"""End-to-end time of ``hddbench simulate nss-v1-demo.yaml --no-report`` against ``import numpy``.

Each repeat runs, in fresh processes and interleaved (so both see the same load):

- the baseline ``python -c "import numpy"``;
- ``python -c "import scipy.signal"``, for scale: what the run no longer imports;
- ``python -c "import hddbench.cli"`` (the CLI's import cost alone);
- ``python -m hddbench simulate configs/experiments/nss-v1-demo.yaml --no-report`` into a
  temporary folder: 30 cases x 1000 revolutions, design, simulation, metrics, run folder.

The machine may be shared, so the minimum over the repeats is reported, with the ratio to the
baseline's minimum (a machine-independent figure: the target of 1.2 s on an idle machine whose
``import numpy`` takes about 0.1 s is a ratio of about 12).

hddbench's bytecode is compiled first (``python -m compileall``), as ``pip install`` and
``make install`` do: an editable install run with ``PYTHONDONTWRITEBYTECODE=1`` (as on our
development machines) otherwise compiles every hddbench module from source at each start,
about 0.25 s more.

    python benchmarks/bench_startup.py [--repeats 5]
"""

from __future__ import annotations

import argparse
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
DEMO = ROOT / "configs" / "experiments" / "nss-v1-demo.yaml"


def wall(cmd: list[str]) -> float:
    """Wall time [s] of one command (output discarded; a failure stops the benchmark)."""
    t0 = time.perf_counter()
    proc = subprocess.run(cmd, cwd=ROOT, capture_output=True, text=True)
    dt = time.perf_counter() - t0
    if proc.returncode != 0:
        raise SystemExit(f"{' '.join(cmd)} failed:\n{proc.stderr[-2000:]}")
    return dt


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeats", type=int, default=5)
    args = ap.parse_args()
    py = sys.executable
    times: dict[str, list[float]] = {"numpy": [], "scipy.signal": [], "cli": [], "simulate": []}
    subprocess.run([py, "-m", "compileall", "-q", str(ROOT / "hddbench")], check=True,
                   capture_output=True)
    with tempfile.TemporaryDirectory(prefix="hddbench-bench-startup-") as tmp:
        out = Path(tmp) / "demo"
        sim = [py, "-m", "hddbench", "simulate", str(DEMO), "--no-report", "--out", str(out),
               "--force"]
        wall(sim)  # warm the file cache once (not counted)
        for _ in range(args.repeats):
            times["numpy"].append(wall([py, "-c", "import numpy"]))
            times["scipy.signal"].append(wall([py, "-c", "import scipy.signal"]))
            times["cli"].append(wall([py, "-c", "import hddbench.cli"]))
            times["simulate"].append(wall(sim))
    base = min(times["numpy"])
    print(f"min of {args.repeats} interleaved repeats (machine shared: the minimum is the "
          "least disturbed)")
    labels = {"numpy": 'python -c "import numpy"',
              "scipy.signal": 'python -c "import scipy.signal" (not on the run)',
              "cli": 'python -c "import hddbench.cli"',
              "simulate": "hddbench simulate nss-v1-demo.yaml --no-report"}
    for key, label in labels.items():
        t = min(times[key])
        print(f"  {label:<48} {t:6.3f} s   {t / base:5.1f} x import numpy   "
              f"(all: {', '.join(f'{x:.2f}' for x in times[key])})")
    ratio = min(times["simulate"]) / base
    print(f"simulate --no-report / import numpy = {ratio:.1f} (1.2 s at import numpy = 0.1 s "
          "is 12)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
