"""Wall time of one robustness sweep on the ``local``, ``processes`` and ``dask`` executors.

The sweep: ``--perturb loop_gain=0.8:1.2:20,mc=100,seed=1,fn=uniform:10%`` (20 loop gains x 100
random resonance sets, every resonance mode's Fn uniform within +-10 %: 2,000 cases) for CRA-PID
k = 1.25 (``configs/experiments/cra-k1.25.yaml``; the demo PID + notches when it does not exist),
50 revolutions each, one seed.  Prints the wall time of each executor, its ratio to ``local``
(the baseline, run in this process) and checks that the three ``summary.json`` are identical.

BLAS runs single-threaded here (set before numpy is imported), so ``local`` is one core and the
other executors scale it by their worker count; their workers are single-threaded too.

Usage::

    python benchmarks/bench_sweep.py [--cases-per-gain 100] [--revolutions 50] [--workers 2]
"""

from __future__ import annotations

import os

for _var in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_var, "1")

import argparse  # noqa: E402
import json  # noqa: E402
import tempfile  # noqa: E402
import time  # noqa: E402
from pathlib import Path  # noqa: E402

REPO = Path(__file__).resolve().parents[1]


def _experiment() -> Path:
    exp = REPO / "configs" / "experiments"
    cra = exp / "cra-k1.25.yaml"
    return cra if cra.exists() else exp / "nss-v1-demo.yaml"


def main() -> None:
    """Run the sweep on each executor and print the table."""
    from hddbench.config import load_experiment
    from hddbench.tasks.sweep import parse_perturb, plan_sweep, run_sweep

    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--gains", type=int, default=20, help="loop gains in 0.8..1.2")
    ap.add_argument("--cases-per-gain", type=int, default=100, help="random resonance sets")
    ap.add_argument("--revolutions", type=int, default=50)
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--chunk-size", type=int, default=32)
    ap.add_argument("--executors", default="local,processes,dask")
    args = ap.parse_args()

    experiment = _experiment()
    cfg = load_experiment(experiment).with_simulation(revolutions=args.revolutions)
    spec = parse_perturb(f"loop_gain=0.8:1.2:{args.gains},mc={args.cases_per_gain},seed=1,"
                         "fn=uniform:10%")
    plan = plan_sweep(cfg, spec, args.chunk_size)
    n = len(plan.cases)
    print(f"sweep: {experiment.name}, {n} cases x {args.revolutions} revolutions "
          f"({n * args.revolutions * cfg.plants.timing.sectors:.3g} case-periods), "
          f"{len(plan.chunks())} chunks of {args.chunk_size}, {os.cpu_count()} cpus")
    times: dict[str, float] = {}
    summaries: dict[str, str] = {}
    with tempfile.TemporaryDirectory() as tmp:
        for name in args.executors.split(","):
            out = Path(tmp) / name
            t0 = time.perf_counter()
            res = run_sweep(plan, out, executor=name, workers=args.workers, plots=False)
            times[name] = time.perf_counter() - t0
            summaries[name] = (out / "summary.json").read_text()
            s = res.summary
            print(f"  {name:<10} {times[name]:7.2f} s  {n / times[name]:8.1f} cases/s  "
                  f"stable {s['stable_cases']}/{s['cases']}  "
                  f"NRPE 3σ mean {s['metrics']['nrpe_3sigma']['mean']:.4f} %TP  "
                  f"worst {s['metrics']['nrpe_3sigma']['worst']:.4f} %TP")
    base = times.get("local")
    if base:
        print("ratio to local (wall time): " + ", ".join(
            f"{k} {v / base:.2f}" for k, v in times.items()))
    same = len(set(summaries.values())) == 1
    print(f"summary.json identical on {', '.join(summaries)}: {'yes' if same else 'NO'}")
    if not same:
        first = json.loads(next(iter(summaries.values())))
        print(json.dumps(first["metrics"]["nrpe_3sigma"], indent=1))
        raise SystemExit(1)


if __name__ == "__main__":
    main()
