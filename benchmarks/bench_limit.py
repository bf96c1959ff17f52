"""Speed of the minimum-variance limit against a simulation of the same cases, same process.

``hddbench limit`` on the 30 nss-v1 cases: one hold structure (Ts/2, NRPE cost only: one
filter and one control Riccati equation per case), and the full table (holds 1, 2, 4, both
costs); the baseline is ``hddbench simulate`` of the demo (``analyse=False``, 1000 revolutions,
one seed) on the same cases.  Minimum of several repeats (the machine is shared); one BLAS
thread, as the CLI.  Run: ``python benchmarks/bench_limit.py [--repeats N]``.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from threadpoolctl import threadpool_limits

from hddbench.config import load_experiment
from hddbench.problems.nss_tf.limit import limit_experiment
from hddbench.problems.nss_tf.run import run_experiment

sys.path.insert(0, str(Path(__file__).resolve().parent))
from bench_predict import best  # noqa: E402  (the same min-of-repeats timer)

DEMO = Path(__file__).resolve().parents[1] / "configs" / "experiments" / "nss-v1-demo.yaml"


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--repeats", type=int, default=3)
    args = ap.parse_args()
    cfg = load_experiment(DEMO)
    with threadpool_limits(limits=1, user_api="blas"):
        one = best(lambda: limit_experiment(cfg, (2,), intersample=False), args.repeats)
        full = best(lambda: limit_experiment(cfg), args.repeats)
        sim = best(lambda: run_experiment(cfg, analyse=False), args.repeats)
    print(f"limit, 30 cases, Ts/2 hold, NRPE cost:      {one:7.3f} s")
    print(f"limit, 30 cases, holds 1/2/4, both costs:   {full:7.3f} s")
    print(f"simulate (demo, 30 cases x 1000 rev):      {sim:7.3f} s  "
          f"(ratio simulate / limit {sim / one:.2f}, {sim / full:.2f})")


if __name__ == "__main__":
    main()
