"""Speed of the full benchmark evaluation, against named baselines in the same process.

The full evaluation is the benchmark's problem statement: 30 nss-v1 cases x 1000 revolutions
(220,000 PES samples each), demo controller (PID + Ts/2 notches), intersample grid of 8 points,
metrics included.  Baselines run the same lifted loops on the same disturbance sequences:

- ``periodic``: hddbench's exact per-period engine (one period at a time, batched over cases);
- ``python loop``: a plain per-sample Python loop over one case (numpy mat-vec per sample);
- ``control.forced_response`` and ``scipy.signal.dlsim`` on one case's lifted closed loop.

Ratios compare ``simulate_loops`` alone (the same work as the baselines: inputs already drawn).

Slow baselines run a slice of the samples and are scaled linearly to the full evaluation (they
are linear in samples and cases); the printed ratios say so.  Also printed: the dense GEMM rate
of this machine (numpy matmul of the fast path's shapes) and the fraction of it the fast path
reaches, and the peak resident memory of the fast path (measured in a fresh process).

Run: ``python benchmarks/bench_simulate.py``.
"""

from __future__ import annotations

import json
import os
import resource
import subprocess
import sys
import time

import numpy as np

from hddbench.controllers.baseline import nss_demo_controller
from hddbench.core.loop import close_loop
from hddbench.core.metrics import evaluation_start, pes_metrics, position_3sigma
from hddbench.core.simulate import simulate_loops
from hddbench.problems.nss_common.disturbances import DisturbanceSpec, generate
from hddbench.problems.nss_common.plants import load_plant_set

REVOLUTIONS = 1000
GRID = 8


def full_evaluation(engine: str = "blocked", controller=None, block: int = 16):
    """Build loops, draw disturbances, simulate 30 cases, evaluate.

    Returns (total seconds, metrics, loops, inputs, seconds in simulate_loops alone).
    """
    t0 = time.perf_counter()
    plants = load_plant_set("nss-v1")
    timing = plants.timing
    ctrl = controller or nss_demo_controller(timing.sample_time)
    n = REVOLUTIONS * timing.sectors
    loops = [close_loop(p, ctrl, timing, GRID) for p in plants]
    w = generate(DisturbanceSpec(), timing, n, [0]).loop_inputs()
    start = evaluation_start(timing.sample_time)
    t_sim = time.perf_counter()
    res = simulate_loops(
        loops,
        w,
        sample_time=timing.sample_time,
        skip=start,
        keep_control=False,
        engine=engine,
        block=block,
    )
    t_sim = time.perf_counter() - t_sim
    m = pes_metrics(res.pes, timing.sectors, start)
    m["position_3sigma"] = position_3sigma(res.position_moments)
    return time.perf_counter() - t0, m, loops, w, t_sim


def python_loop(loop, w, n):
    """Per-sample reference: x+ = F x + G w, o = H x + J w, one numpy mat-vec pair per sample."""
    F, G, H, J = loop.F, loop.G, loop.H, loop.J
    x = np.zeros(F.shape[0])
    out = np.empty((n, H.shape[0]))
    for k in range(n):
        out[k] = H @ x + J @ w[k]
        x = F @ x + G @ w[k]
    return out


def gemm_rate(shape_m: int, shape_k: int, shape_n: int, batch: int) -> float:
    """GFLOP/s of numpy matmul on a batch of (m x k) @ (k x n) products."""
    rng = np.random.default_rng(0)
    a = rng.standard_normal((batch, shape_m, shape_k))
    b = rng.standard_normal((batch, shape_k, shape_n))
    a @ b
    reps = 0
    t0 = time.perf_counter()
    while time.perf_counter() - t0 < 1.0:
        a @ b
        reps += 1
    dt = (time.perf_counter() - t0) / reps
    return 2.0 * batch * shape_m * shape_k * shape_n / dt / 1e9


def _peak_memory_child() -> None:
    full_evaluation()
    rss_mib = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0
    print(json.dumps({"peak_rss_mib": rss_mib}))


def main() -> None:
    if "--peak-memory-child" in sys.argv:
        _peak_memory_child()
        return
    full_evaluation()  # warm-up (imports, BLAS threads)
    times, sims = [], []
    for _ in range(3):
        dt, metrics, loops, w, dt_sim = full_evaluation()
        times.append(dt)
        sims.append(dt_sim)
    total = min(times)
    fast = min(sims)
    n_total = REVOLUTIONS * 220
    cases = len(loops)
    runs = ", ".join(f"{t:.3f}" for t in times)
    print(f"full evaluation, fast path: {total:.3f} s wall (best of 3; runs {runs})")
    print(f"  of which simulate_loops: {fast:.3f} s (the figure the ratios below use)")
    print(
        f"  mean NRPE 3sigma {metrics['nrpe_3sigma'].mean():.4f} %TP, "
        f"mean RPEpp {metrics['rpe_pp'].mean():.4f} %TP"
    )

    _, m_periodic, _, _, dt_periodic = full_evaluation("periodic")
    rel = np.max(
        np.abs(m_periodic["nrpe_3sigma"] - metrics["nrpe_3sigma"]) / metrics["nrpe_3sigma"]
    )
    rows = [("exact per-period engine", dt_periodic, "30 cases x 220,000 samples")]

    # Baselines run with one BLAS thread, their fastest setting for matrices this small.
    from threadpoolctl import threadpool_limits

    blas_one = threadpool_limits(limits=1, user_api="blas")
    n_slice = 4000
    t0 = time.perf_counter()
    python_loop(loops[0], w[0], n_slice)
    dt_py = (time.perf_counter() - t0) * (n_total / n_slice) * cases
    rows.append(("per-sample Python loop", dt_py, f"{n_slice} samples x 1 case, scaled"))

    import control
    from scipy.signal import dlsim

    lp = loops[0]
    Ts = 60 / 7200 / 220
    sys_cl = control.ss(lp.F, lp.G, lp.H, lp.J, Ts)
    n_slice = 22000
    t0 = time.perf_counter()
    control.forced_response(sys_cl, T=np.arange(n_slice) * Ts, U=w[0, :n_slice].T)
    dt_fr = (time.perf_counter() - t0) * (n_total / n_slice) * cases
    rows.append(("control.forced_response", dt_fr, f"{n_slice} samples x 1 case, scaled"))
    t0 = time.perf_counter()
    dlsim((lp.F, lp.G, lp.H, lp.J, Ts), w[0, :n_slice])
    dt_dl = (time.perf_counter() - t0) * (n_total / n_slice) * cases
    rows.append(("scipy.signal.dlsim", dt_dl, f"{n_slice} samples x 1 case, scaled"))

    blas_one.restore_original_limits()
    print(f"  exact engine agrees: max relative NRPE difference {rel:.2e}")
    print(
        f"{'baseline (simulation only)':28s} {'time [s]':>10s} {'fast path is x faster':>22s}  how"
    )
    for name, dt, how in rows:
        print(f"{name:28s} {dt:10.3f} {dt / fast:22.1f}  {how}")

    # GEMM rate on the fast path's dominant shape, (blocks x L nm) @ (L nm x L npc) per case
    # (npc = PES + control rows), with one BLAS thread per worker as the engine runs it;
    # nm = inputs after merging the two that drive the state identically.
    L, nw, n = 24, w.shape[2], lp.order
    nm, npc, g = nw - 1, 1 + lp.hold_segments, lp.grid.size
    nb = 4096 // L
    with threadpool_limits(limits=1, user_api="blas"):
        rate_1 = gemm_rate(nb, L * nm, L * npc, cases)
    workers = os.cpu_count() or 1
    # per block and case: drive R W, block recursion, Obs X + T W (PES, control), and the
    # position moments' X X', X W' (W W' is shared by the cases)
    per_block = L * nm * n + n * n + n * L * npc + L * nm * L * npc + n * n + n * L * nw
    flops = 2.0 * (n_total / L) * (cases * per_block + (L * nw) ** 2)
    print(
        f"dense GEMM rate (numpy matmul, {cases} x ({nb}x{L * nm})@({L * nm}x{L * npc}), "
        f"1 BLAS thread): {rate_1:.1f} GFLOP/s per core, {rate_1 * workers:.1f} on {workers} cores"
    )
    print(
        f"fast path (simulate_loops): {flops / 1e9:.2f} GFLOP in {fast:.3f} s = "
        f"{flops / fast / 1e9:.1f} GFLOP/s = {100 * flops / fast / 1e9 / (rate_1 * workers):.0f} % "
        f"of that rate ({g} intersample points per Ts reduced without being formed)"
    )

    child = subprocess.run(
        [sys.executable, __file__, "--peak-memory-child"],
        capture_output=True,
        text=True,
        check=True,
    )
    peak = json.loads(child.stdout.strip().splitlines()[-1])["peak_rss_mib"]
    print(f"peak resident memory of one full evaluation (fresh process): {peak:.0f} MiB")

    # The same evaluation with the 32-cell generalized hold of the sampled-data H-inf design.
    from pathlib import Path

    from hddbench.config import load_controller_file
    from hddbench.problems.nss_tf.run import design_controller

    ghf_file = Path(__file__).resolve().parents[1] / "configs/controllers/sdhinf-nss-v1.yaml"
    ctrl = design_controller(load_controller_file(ghf_file), load_plant_set("nss-v1"))
    runs = [full_evaluation(controller=ctrl) for _ in range(3)]
    total_g, sim_g = min(r[0] for r in runs), min(r[4] for r in runs)
    print(
        f"full evaluation with the {ctrl.hold.count}-cell generalized hold ({ctrl.order} "
        f"controller states): {total_g:.3f} s wall, simulate_loops {sim_g:.3f} s"
    )


if __name__ == "__main__":
    main()
