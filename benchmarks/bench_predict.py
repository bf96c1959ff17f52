"""Speed of the analytic predictor against the simulation it predicts, in the same process.

For each experiment (30 nss-v1 cases, 1000 revolutions, one seed) and the same designed
controller:

- ``from loops``: :func:`hddbench.problems.nss_tf.predict.predict_loops` against ``simulate_loops``
plus the
  metrics (disturbances drawn first, as in benchmarks/bench_simulate.py), on the same lifted
  loops;
- ``end to end``: :func:`hddbench.problems.nss_tf.predict.predict_experiment` against
  :func:`hddbench.problems.nss_tf.run.run_experiment` (``analyse=False``), both closing the 30
  loops themselves.

Times are the minimum of several repeats (the machine is shared); the ratio is simulate /
predict.  Run: ``python benchmarks/bench_predict.py``.
"""

from __future__ import annotations

import time
import warnings
from pathlib import Path

from threadpoolctl import threadpool_limits

from hddbench.config import load_experiment
from hddbench.core.loop import close_loop
from hddbench.core.metrics import evaluation_start, pes_metrics, position_3sigma
from hddbench.core.simulate import simulate_loops
from hddbench.problems.nss_common.disturbances import generate
from hddbench.problems.nss_tf.predict import (
    evaluation_window,
    noise_model,
    predict_experiment,
    predict_loops,
    rro_model,
)
from hddbench.problems.nss_tf.run import design_controller, run_experiment

EXPERIMENTS = Path(__file__).resolve().parents[1] / "configs" / "experiments"
REPEATS = 3


def best(fn, repeats: int = REPEATS) -> float:
    """Minimum wall time of ``fn()`` over ``repeats`` calls [s]."""
    times = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t0)
    return min(times)


def bench(name: str) -> None:
    cfg = load_experiment(EXPERIMENTS / f"{name}.yaml").with_simulation(seeds=1, revolutions=1000)
    timing = cfg.plants.timing
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        ctrl = design_controller(cfg.controller, cfg.plants)
    loops = [close_loop(p, ctrl, timing, cfg.simulation.intersample_points) for p in cfg.plants]
    spec = cfg.disturbances.to_spec()
    n = 1000 * timing.sectors
    start = evaluation_start(timing.sample_time)
    w = generate(spec, timing, n, [0]).loop_inputs()

    def simulate() -> None:
        res = simulate_loops(loops, w, sample_time=timing.sample_time, skip=start,
                             keep_control=False)
        pes_metrics(res.pes, timing.sectors, start)
        position_3sigma(res.position_moments)

    nm, rm, win = noise_model(spec, timing), rro_model(spec, timing, [0]), evaluation_window(
        timing, 1000
    )

    def predict() -> None:
        predict_loops(loops, nm, rm, win)

    t_sim, t_pred = best(simulate), best(predict)
    t_run = best(lambda: run_experiment(cfg, controller=ctrl, keep_control=False, analyse=False),
                 3)
    t_pe = best(lambda: predict_experiment(cfg, controller=ctrl))
    print(f"{name} ({len(loops)} cases, loop order {loops[0].order}):")
    print(f"  from loops:  simulate + metrics {t_sim:.3f} s, predict {t_pred * 1e3:.1f} ms "
          f"-> {t_sim / t_pred:.1f}x")
    print(f"  end to end:  run_experiment {t_run:.3f} s, predict_experiment {t_pe * 1e3:.1f} ms "
          f"-> {t_run / t_pe:.1f}x")


def main() -> None:
    print(f"min of {REPEATS} repeats; one BLAS thread per worker; shared 2-core machine")
    with threadpool_limits(limits=1, user_api="blas"):
        for name in ("nss-v1-demo", "cra-k1.25", "sdhinf-nss-v1-uniform-2", "sdhinf-nss-v1-ghf"):
            bench(name)


if __name__ == "__main__":
    main()
