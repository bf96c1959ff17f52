"""Speed of the Python API: ``import hddbench`` and ``hddbench.evaluate`` in an optimisation loop.

Targets (issue 13): ``import hddbench`` under 0.3 s (the numerical stack is imported on first
use), and ``hddbench.evaluate`` of a single-rate controller on the 30 nss-v1 cases x 100
revolutions with ``analyse=False`` under 0.15 s after the first call.

Measured in one process, minimum of several repeats, with named baselines:

- import: fresh interpreters running ``import hddbench``, ``import numpy`` and ``pass``
  (interpreter start-up alone); the ratio is hddbench's import over numpy's;
- evaluate: the first call (cold caches: disturbance draws and plant discretisations), then
  repeated calls with a *different* controller gain each time (what an optimiser does), against
  the engine alone (:func:`hddbench.core.simulate.simulate_loops` on the same closed loops).

The controller is a user's single-rate design: the benchmark's example PID times three notches
(4.1, 5, 8.2 kHz) discretised with python-control (Tustin, pre-warped), 8 states; it is stable
on all 30 cases.

Run: ``python benchmarks/bench_api.py`` (the machine is shared: compare ratios, not seconds;
the CPU time of the calls, all threads summed, is printed too: on a loaded machine it is the
better measure of the work).
"""

from __future__ import annotations

import subprocess
import sys
import time

REPEATS_IMPORT = 7
REPEATS_EVAL = 12


def _wall(code: str) -> float:
    t0 = time.perf_counter()
    subprocess.run([sys.executable, "-c", code], check=True)
    return time.perf_counter() - t0


def import_times() -> dict[str, float]:
    """Minimum wall time of a fresh interpreter for each import [s]."""
    codes = {"pass": "pass", "numpy": "import numpy", "hddbench": "import hddbench"}
    best = {k: float("inf") for k in codes}
    for _ in range(REPEATS_IMPORT):
        for k, code in codes.items():
            best[k] = min(best[k], _wall(code))
    return best


def user_controller(sample_time: float):
    """The example PID and three notches at Ts (python-control), single-rate."""
    import control
    import numpy as np

    from hddbench.controllers.baseline import NSS_DEMO_PID_DEN, NSS_DEMO_PID_NUM

    def notch(f_hz: float) -> control.TransferFunction:
        w = 2 * np.pi * f_hz
        c = control.tf([1.0, 2 * 0.02 * w, w * w], [1.0, 2 * 0.3 * w, w * w])
        return control.sample_system(c, sample_time, method="tustin", prewarp_frequency=w)

    pid = control.tf(list(NSS_DEMO_PID_NUM), list(NSS_DEMO_PID_DEN), sample_time)
    return pid * notch(4100.0) * notch(5000.0) * notch(8200.0)


def evaluate_times() -> dict[str, float]:
    """First call, later calls (new gain each time), and the engine alone [s]."""
    import hddbench
    from hddbench.core.memo import clear_caches
    from hddbench.core.metrics import evaluation_start
    from hddbench.core.simulate import simulate_loops

    ts = hddbench.load_plant_set("nss-v1").timing.sample_time
    base = user_controller(ts)
    clear_caches()
    t0 = time.perf_counter()
    first = hddbench.evaluate(base, revolutions=100, analyse=False)
    t_first = time.perf_counter() - t0
    assert first.summary["stable_cases"] == 30, first.summary["unstable_cases"]
    later = float("inf")
    later_cpu = float("inf")
    same = float("inf")
    for i in range(REPEATS_EVAL):
        t0, c0 = time.perf_counter(), time.process_time()
        hddbench.evaluate(base * (1.0 + 0.002 * (i + 1)), revolutions=100, analyse=False)
        later = min(later, time.perf_counter() - t0)
        later_cpu = min(later_cpu, time.process_time() - c0)
        t0 = time.perf_counter()
        again = hddbench.evaluate(base, revolutions=100, analyse=False)
        same = min(same, time.perf_counter() - t0)
        assert again.metrics == first.metrics  # caching never changes a figure
    out = first.output
    start = evaluation_start(ts)
    engine = float("inf")
    from threadpoolctl import threadpool_limits

    with threadpool_limits(limits=1, user_api="blas"):
        for _ in range(REPEATS_EVAL):
            from hddbench.problems.nss_tf.run import disturbance_sequences

            dist = disturbance_sequences(out.config, out.result.pes.shape[-1])
            t0 = time.perf_counter()
            simulate_loops(out.loops, dist.loop_inputs(), sample_time=ts, skip=start)
            engine = min(engine, time.perf_counter() - t0)
    return {"first": t_first, "later": later, "later_cpu": later_cpu, "same": same,
            "engine": engine}


def main() -> None:
    """Measure and print times and ratios."""
    imp = import_times()
    print("import (fresh interpreter, min of", REPEATS_IMPORT, "runs, start-up included):")
    for k, v in imp.items():
        print(f"  {k:9s} {v:7.3f} s")
    print(f"  import hddbench / import numpy = {imp['hddbench'] / imp['numpy']:.2f} "
          f"(target: hddbench under 0.3 s: {'met' if imp['hddbench'] < 0.3 else 'NOT met'})")
    ev = evaluate_times()
    print("hddbench.evaluate, single-rate controller, 30 cases x 100 revolutions, analyse=False "
          f"(min of {REPEATS_EVAL}):")
    print(f"  first call (cold caches)          {ev['first']:7.3f} s")
    print(f"  later calls, new gain each time   {ev['later']:7.3f} s  "
          f"(target 0.15 s: {'met' if ev['later'] < 0.15 else 'NOT met'})")
    print(f"  the same, CPU time (all threads)  {ev['later_cpu']:7.3f} s")
    print(f"  later calls, same controller      {ev['same']:7.3f} s")
    print(f"  engine alone (simulate_loops)     {ev['engine']:7.3f} s")
    print(f"  evaluate / engine = {ev['later'] / ev['engine']:.2f}; "
          f"first / later = {ev['first'] / ev['later']:.2f}")


if __name__ == "__main__":
    main()
