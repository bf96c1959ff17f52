"""The predictor against the simulation it predicts: the README's accuracy table.

For each experiment (30 nss-v1 cases, 1000 revolutions, 5 seeds), every stable case: the
relative difference [%] of :func:`hddbench.problems.nss_tf.predict.predict_experiment` from the
seeds' mean of
:func:`hddbench.problems.nss_tf.run.run_experiment`, worst and mean over the cases, per figure.
tests/test_predict.py asserts the tolerances; this prints the numbers.

Run: ``python benchmarks/predict_accuracy.py [EXPERIMENT ...]`` (names under
configs/experiments/, default the five of the README).
"""

from __future__ import annotations

import sys
import warnings
from pathlib import Path

import numpy as np
from threadpoolctl import threadpool_limits

from hddbench.config import load_experiment
from hddbench.core.loop import close_loop
from hddbench.problems.nss_tf.predict import predict_experiment
from hddbench.problems.nss_tf.run import design_controller, run_experiment

EXPERIMENTS = Path(__file__).resolve().parents[1] / "configs" / "experiments"
DEFAULT = ("nss-v1-demo", "cra-k1", "cra-k1.25", "sdhinf-nss-v1-ghf", "sdhinf-nss-v1-uniform-2")
FIGURES = ("nrpe_3sigma", "pes_3sigma", "position_3sigma", "rpe_pp")


def main(names: list[str]) -> None:
    print("| experiment | stable | " + " | ".join(f"{m} worst / mean [%]" for m in FIGURES) + " |")
    for name in names:
        cfg = load_experiment(EXPERIMENTS / f"{name}.yaml").with_simulation(seeds=5)
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            ctrl = design_controller(cfg.controller, cfg.plants)
        timing = cfg.plants.timing
        loops = [close_loop(p, ctrl, timing, cfg.simulation.intersample_points)
                 for p in cfg.plants]
        pred = predict_experiment(cfg, loops=loops).metrics["cases"]
        sim = run_experiment(cfg, controller=ctrl, analyse=False).metrics["cases"]
        err: dict[str, list[float]] = {m: [] for m in FIGURES}
        for p, s in zip(pred, sim, strict=True):
            if s["stable"]:
                for m in FIGURES:
                    err[m].append(abs(p[m] - s[m]) / s[m] * 100.0)
        cells = [f"{max(err[m]):.2f} / {np.mean(err[m]):.2f}" for m in FIGURES]
        print(f"| {name} | {len(err['rpe_pp'])}/{len(sim)} | " + " | ".join(cells) + " |",
              flush=True)


if __name__ == "__main__":
    with threadpool_limits(limits=1, user_api="blas"):
        main(sys.argv[1:] or list(DEFAULT))
