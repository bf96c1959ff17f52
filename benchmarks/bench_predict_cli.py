"""End-to-end time of ``hddbench predict nss-v1-demo.yaml`` against ``python -c "import numpy"``.

Each repeat runs, in fresh processes and interleaved (so all see the same load):

- the baseline ``python -c "import numpy"``;
- ``python -m hddbench predict configs/experiments/nss-v1-demo.yaml`` with an empty user
  cache (``HDDBENCH_CACHE_DIR`` a new temporary folder: design, 30 closed loops, prediction,
  the loops stored);
- the same command again on that cache (the loops read back: what a user's second predict of
  a config costs; no scipy is loaded).

Printed: the CPU seconds (user + system of the child, far less sensitive to a shared machine's
load than wall time) and wall seconds of each, their minimum over the repeats, and the ratio to
the baseline's minimum.  Target (issue 24): the cached predict at most 0.4 s on an idle machine,
whose ``import numpy`` takes about 0.1 s: a ratio of about 4.

    python benchmarks/bench_predict_cli.py [--repeats 5]
"""

from __future__ import annotations

import argparse
import os
import resource
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
DEMO = ROOT / "configs" / "experiments" / "nss-v1-demo.yaml"


def timed(cmd: list[str], env: dict[str, str]) -> tuple[float, float]:
    """(CPU seconds, wall seconds) of one command (output discarded; a failure stops here)."""
    ru0 = resource.getrusage(resource.RUSAGE_CHILDREN)
    t0 = time.perf_counter()
    proc = subprocess.run(cmd, cwd=ROOT, capture_output=True, text=True, env=env)
    wall = time.perf_counter() - t0
    ru = resource.getrusage(resource.RUSAGE_CHILDREN)
    if proc.returncode != 0:
        raise SystemExit(f"{' '.join(cmd)} failed:\n{proc.stderr[-2000:]}")
    return ru.ru_utime - ru0.ru_utime + ru.ru_stime - ru0.ru_stime, wall


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeats", type=int, default=5)
    args = ap.parse_args()
    py = sys.executable
    subprocess.run([py, "-m", "compileall", "-q", str(ROOT / "hddbench")], check=True,
                   capture_output=True)
    env = dict(os.environ, PYTHONPATH=str(ROOT))
    predict = [py, "-m", "hddbench", "predict", str(DEMO)]
    runs: dict[str, list[tuple[float, float]]] = {"numpy": [], "cold": [], "cached": []}
    print(f"load average: {' '.join(f'{x:.2f}' for x in os.getloadavg())}")
    for _ in range(args.repeats):
        with tempfile.TemporaryDirectory(prefix="hddbench-bench-predict-") as cache:
            env["HDDBENCH_CACHE_DIR"] = cache
            runs["numpy"].append(timed([py, "-c", "import numpy"], env))
            runs["cold"].append(timed(predict, env))
            runs["cached"].append(timed(predict, env))
    base_cpu = min(c for c, _ in runs["numpy"])
    base_wall = min(w for _, w in runs["numpy"])
    labels = {"numpy": 'python -c "import numpy" (baseline)',
              "cold": "hddbench predict nss-v1-demo.yaml, empty cache",
              "cached": "hddbench predict nss-v1-demo.yaml, cached loops"}
    print(f"min of {args.repeats} interleaved repeats"
          f"{'':14s}CPU [s]  x numpy   wall [s]  x numpy")
    for key, label in labels.items():
        cpu, wall = min(c for c, _ in runs[key]), min(w for _, w in runs[key])
        print(f"  {label:<50} {cpu:7.3f} {cpu / base_cpu:7.1f}   {wall:8.3f} "
              f"{wall / base_wall:7.1f}")
    print(f"load average at the end: {' '.join(f'{x:.2f}' for x in os.getloadavg())}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
