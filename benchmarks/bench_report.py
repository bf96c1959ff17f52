"""CPU cost of the report: each example experiment with and without it, in fresh processes.

For each example (the README's main job nss-v1-demo, the three seek examples, ieej-ds-example
and one SD-H-infinity experiment) this runs, interleaved so both see the same load,

- ``python -m hddbench simulate <experiment> --no-report --out <tmp> --force`` and
- ``python -m hddbench simulate <experiment> --out <tmp> --force`` (figures and report.md),

and prints the CPU seconds of each (the child's user + system time from
``resource.getrusage(RUSAGE_CHILDREN)``, far less sensitive to a shared machine's load than wall
time), the wall seconds, and the ratio report / no-report of each. The minimum over the repeats
is reported. The target (issue 24) is a CPU ratio of at most 2 for every example.

``--profile NAME`` adds a short cProfile summary (top functions by cumulative time, then by
own time) of the report run of that example, in a fresh process.

    python benchmarks/bench_report.py [--repeats 2] [--only nss-v1-demo,ieej-ds-example]
                                      [--profile ieej-ds-example] [--keep DIR] [--tree DIR]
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
EXPERIMENTS = ROOT / "configs" / "experiments"
EXAMPLES = [
    "nss-v1-demo",
    "seek-fsc-2dof",
    "seek-fsc-openloop",
    "seek-fsc-shaping",
    "ieej-ds-example",
    "sdhinf-nss-v1-single-rate",
]


def children_cpu() -> float:
    """User + system CPU seconds of every waited-for child so far."""
    ru = resource.getrusage(resource.RUSAGE_CHILDREN)
    return ru.ru_utime + ru.ru_stime


TREE = ROOT  # the source tree whose hddbench runs (--tree)


def timed(cmd: list[str]) -> tuple[float, float]:
    """(CPU seconds, wall seconds) of one command run to its end (a failure stops the benchmark)."""
    env = dict(os.environ, MPLBACKEND="Agg", PYTHONPATH=str(TREE))
    cpu0, t0 = children_cpu(), time.perf_counter()
    proc = subprocess.run(cmd, cwd=ROOT, capture_output=True, text=True, env=env)
    wall, cpu = time.perf_counter() - t0, children_cpu() - cpu0
    if proc.returncode != 0:
        raise SystemExit(f"{' '.join(cmd)} failed:\n{proc.stderr[-2000:]}")
    return cpu, wall


def simulate_cmd(name: str, out: Path, report: bool) -> list[str]:
    """The CLI command line of one example's run into ``out``."""
    cmd = [sys.executable, "-m", "hddbench", "simulate", str(EXPERIMENTS / f"{name}.yaml"),
           "--out", str(out), "--force"]
    return cmd if report else [*cmd, "--no-report"]


def profile(name: str, out: Path, top: int = 15) -> None:
    """Print a cProfile summary of one report run, in a fresh process."""
    stats = out.parent / f"{name}.prof"
    cmd = [sys.executable, "-m", "cProfile", "-o", str(stats), "-m", "hddbench", "simulate",
           str(EXPERIMENTS / f"{name}.yaml"), "--out", str(out), "--force"]
    timed(cmd)
    import pstats

    for key in ("cumulative", "tottime"):
        print(f"\n--- profile of {name} (report), top {top} by {key}")
        pstats.Stats(str(stats)).sort_stats(key).print_stats(top)


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeats", type=int, default=2)
    ap.add_argument("--only", default="", help="comma-separated example names (default: all)")
    ap.add_argument("--profile", default="", help="profile the report run of this example")
    ap.add_argument("--tree", default="", help="run the hddbench of this source tree (e.g. an "
                    "export of main, for a before/after table); default: this one")
    ap.add_argument("--keep", default="", help="write the run folders under this folder "
                    "(kept, e.g. to compare stored arrays before and after a change)")
    args = ap.parse_args()
    names = [n for n in args.only.split(",") if n] or EXAMPLES
    global TREE
    TREE = Path(args.tree).resolve() if args.tree else ROOT
    subprocess.run([sys.executable, "-m", "compileall", "-q", str(TREE / "hddbench")],
                   check=True, capture_output=True)
    print(f"hddbench of {TREE}")
    print(f"load average: {' '.join(f'{x:.2f}' for x in os.getloadavg())}; "
          f"{args.repeats} repeats, minimum reported")
    header = (f"{'experiment':28s} {'cpu no-rep':>10s} {'cpu report':>10s} {'ratio':>6s}"
              f" {'wall no-rep':>11s} {'wall report':>11s} {'ratio':>6s}")
    print(header)
    worst = 0.0
    with tempfile.TemporaryDirectory(prefix="hddbench-bench-report-") as tmp:
        for name in names:
            out = Path(args.keep or tmp) / name
            runs: dict[bool, list[tuple[float, float]]] = {False: [], True: []}
            for _ in range(args.repeats):
                for report in (False, True):
                    runs[report].append(timed(simulate_cmd(name, out, report)))
            cpu = {r: min(c for c, _ in v) for r, v in runs.items()}
            wall = {r: min(w for _, w in v) for r, v in runs.items()}
            ratio = cpu[True] / cpu[False]
            worst = max(worst, ratio)
            print(f"{name:28s} {cpu[False]:10.2f} {cpu[True]:10.2f} {ratio:6.2f}"
                  f" {wall[False]:11.2f} {wall[True]:11.2f} {wall[True] / wall[False]:6.2f}",
                  flush=True)
        print(f"worst CPU ratio report / no-report: {worst:.2f} (target <= 2)")
        print(f"load average at the end: {' '.join(f'{x:.2f}' for x in os.getloadavg())}")
        if args.profile:
            profile(args.profile, Path(tmp) / f"{args.profile}-profiled")
    return 0


if __name__ == "__main__":
    sys.exit(main())
