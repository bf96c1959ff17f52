"""Speed of the IEEJ dual-stage benchmark: hddbench against a per-sample loop, same process.

- **hddbench**: :func:`hddbench.problems.ieej_ds.run.run_ieej` on the example experiment (all 9
  cases, 1.1 s = 1,108,801 fast steps each, the full window; disturbances drawn, loops built,
  simulated, figures computed; no loop analysis or report), min of several repeats.
- **per-sample loop**: the port's algorithm as IEEJ_DUAL_STAGE.md section 6 describes it, one
  fast step (Ts/20) at a time in Python with numpy mat-vecs: each block discretised on its own
  at Tsc, Cd every 20 and Fm every 10 steps, the RV and 13 fan filters stepped alongside.  It
  runs a slice of one case (``--steps``, default 20,000 fast steps) and is scaled linearly to
  9 cases x 1,108,801 steps (it is linear in both); the ratio says so.

Peak resident memory of the hddbench run is measured in a fresh process.  The machine is
shared (2 cores, several users): the timings are the min of the repeats and the load average
is printed.

Run: ``python benchmarks/bench_ieej.py [--steps N] [--repeats R]``.
"""

from __future__ import annotations

import argparse
import math
import os
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import yaml
from scipy.signal import cont2discrete, tf2ss

REPO = Path(__file__).resolve().parents[1]
EXPERIMENT = REPO / "configs" / "experiments" / "ieej-ds-example.yaml"
DATA = REPO / "hddbench" / "data" / "ieej_ds"
FULL_STEPS = 1_108_801
CASES = 9


def _modes(f_hz, kappa, zeta, gain, aw, az):
    n = len(f_hz)
    A = np.zeros((2 * n, 2 * n))
    B = np.zeros((2 * n, 1))
    C = np.zeros((1, 2 * n))
    for i, (f, k, z) in enumerate(zip(f_hz, kappa, zeta, strict=True)):
        w = (f * 2) * math.pi
        A[2 * i, 2 * i] = -(2 * z * az * w * aw)
        A[2 * i, 2 * i + 1] = -((w * aw) ** 2)
        A[2 * i + 1, 2 * i] = 1.0
        B[2 * i, 0] = 1.0
        C[0, 2 * i + 1] = k * gain
    return A, B, C


def _zoh(A, B, C, h):
    Ad, Bd, Cd, _, _ = cont2discrete((A, B, C, np.zeros((1, 1))), h, method="zoh")
    return Ad, Bd, Cd


def per_sample_loop(steps: int, case_index: int = 1) -> tuple[float, float, np.ndarray]:
    """Wall and CPU seconds of ``steps`` fast steps of one case, and yc (section 6)."""
    data = yaml.safe_load((DATA / "cases.yaml").read_text())
    ctrl = yaml.safe_load((DATA / "example_controller.yaml").read_text())
    rro = np.array([float(v) for v in (DATA / "rro.csv").read_text().splitlines()
                    if v.strip() and not v.startswith("#")]) * 0.5e-10
    case, nom = data["cases"][case_index], data["plant_nominal"]
    Tsc = 1.0 / (7200 / 60 * 420) / 20
    v, p = case["vcm"], case["pzt"]
    Pv, Gv, Cv = _zoh(*_modes(nom["vcm"]["f_hz"], nom["vcm"]["kappa"], nom["vcm"]["zeta"],
                              nom["vcm"]["Kp"], v["omega_factor"], v["zeta_factor"]), Tsc)
    Ap, Bp, Cp = _modes(nom["pzt"]["f_hz"], nom["pzt"]["kappa"], nom["pzt"]["zeta"], 1.0,
                        p["omega_factor"], p["zeta_factor"])
    Pp, Gp, Cp = _zoh(Ap, Bp / p["dc_normaliser"], Cp * p["gain_factor"], Tsc)
    tau = 2 * math.pi
    num = 3e-10 * np.polymul([1.0, tau * 50], [1.0, 2 * 20 * (tau * 2000), (tau * 2000) ** 2])
    den = np.polymul([1.0, tau * 3], [1.0, 2 * 0.1 * (tau * 250), (tau * 250) ** 2])
    Pf, Gf, Cf = _zoh(*tf2ss(num, den)[:3], Tsc)
    fans = []
    for a, f, z in zip((0.6, 0.3, 1, 0.5, 0.3, 1, 1, 0.5, 2, 15, 10, 1.5, 2.5),
                       (2200, 2937, 3300, 3545, 3980, 4220, 4380, 5072, 5370, 5850, 6660, 7670,
                        9200),
                       (0.008, 0.005, 0.005, 0.005, 0.002, 0.01, 0.008, 0.002, 0.003, 0.04,
                        0.008, 0.003, 0.07), strict=True):
        A = np.array([[-2 * z * f * 2 * math.pi, -((f * 2 * math.pi) ** 2)], [1.0, 0.0]])
        fans.append(_zoh(A, np.array([[1.0], [0.0]]), np.array([[0.0, a]]), Tsc))
    u = [np.random.RandomState(k).rand(steps, 1)[:, 0] - 0.5 for k in range(1, 15)]
    blk = {n: [np.array(ctrl[n][k], float) for k in "ABCD"]
           for n in ("Cd_vcm", "Cd_pzt", "Fm_vcm", "Fm_pzt")}
    x = {n: np.zeros(b[0].shape[0]) for n, b in blk.items()}
    xv, xp, xf = np.zeros(Pv.shape[0]), np.zeros(Pp.shape[0]), np.zeros(3)
    xfan = [np.zeros(2) for _ in fans]
    ud = {"vcm": 0.0, "pzt": 0.0}
    uc = {"vcm": 0.0, "pzt": 0.0}
    yc = np.zeros(steps)
    t0, c0 = time.perf_counter(), time.process_time()
    for n in range(steps):
        y_p = float(Cp[0] @ xp)
        yc_n = float(Cv[0] @ xv) + y_p + sum(float(c[0] @ xi) for (_, _, c), xi in
                                             zip(fans, xfan, strict=True))
        if n % 20 == 0:
            e = rro[(n // 20) % 420] - yc_n
            for act in ("vcm", "pzt"):
                A, B, C, D = blk[f"Cd_{act}"]
                ud[act] = float(C[0] @ x[f"Cd_{act}"] + D[0, 0] * e)
                x[f"Cd_{act}"] = A @ x[f"Cd_{act}"] + B[:, 0] * e
        if n % 10 == 0:
            for act in ("vcm", "pzt"):
                A, B, C, D = blk[f"Fm_{act}"]
                uc[act] = float(C[0] @ x[f"Fm_{act}"] + D[0, 0] * ud[act])
                x[f"Fm_{act}"] = A @ x[f"Fm_{act}"] + B[:, 0] * ud[act]
        df = float(Cf[0] @ xf)
        xf = Pf @ xf + Gf[:, 0] * u[0][n]
        xv = Pv @ xv + Gv[:, 0] * (uc["vcm"] + df)
        xp = Pp @ xp + Gp[:, 0] * uc["pzt"]
        for i, (Pi, Gi, _) in enumerate(fans):
            xfan[i] = Pi @ xfan[i] + Gi[:, 0] * u[1 + i][n]
        yc[n] = yc_n
    return time.perf_counter() - t0, time.process_time() - c0, yc


def hddbench_run() -> tuple[float, float, dict]:
    """Wall and CPU seconds of the full 9-case run (no analysis), and its metrics."""
    from hddbench.cache import clear_caches
    from hddbench.config import load_experiment
    from hddbench.problems.ieej_ds.run import run_ieej

    cfg = load_experiment(EXPERIMENT)
    clear_caches()  # every timed run discretises its plants and closes its loops afresh
    t0, c0 = time.perf_counter(), time.process_time()
    out = run_ieej(cfg, keep_control=False, analyse=False)
    return time.perf_counter() - t0, time.process_time() - c0, out.metrics


def _peak_memory_mib() -> float:
    code = (
        "import resource, sys; sys.path.insert(0, sys.argv[1]); "
        "from benchmarks.bench_ieej import hddbench_run; hddbench_run(); "
        "print(resource.getrusage(resource.RUSAGE_SELF).ru_maxrss)"
    )
    out = subprocess.run([sys.executable, "-c", code, str(REPO)], capture_output=True,
                         text=True, check=True, cwd=REPO)
    return int(out.stdout.strip().splitlines()[-1]) / 1024.0


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--steps", type=int, default=20_000, help="fast steps of the loop's slice")
    ap.add_argument("--repeats", type=int, default=3)
    args = ap.parse_args()
    print(f"machine: {os.cpu_count()} cores, shared; load average "
          f"{', '.join(f'{x:.2f}' for x in os.getloadavg())}")
    hddbench_run()  # warm-up: imports (the run caches are cleared before each timed run)
    runs = [hddbench_run() for _ in range(args.repeats)]
    wall = min(r[0] for r in runs)
    cpu = min(r[1] for r in runs)
    m = runs[0][2]
    print(f"hddbench, 9 cases x {FULL_STEPS:,} fast steps (full window, figures): "
          f"{wall:.3f} s wall, {cpu:.3f} s CPU (min of {args.repeats})")
    print("  3sigma(yc) [%TW]: " + " ".join(f"{c['yc_3sigma']:.3f}" for c in m["cases"]))
    loops = [per_sample_loop(args.steps)[:2] for _ in range(2)]
    t_loop = min(t for t, _ in loops)
    c_loop = min(c for _, c in loops)
    scale = FULL_STEPS * CASES / args.steps
    print(f"per-sample loop (section 6): {args.steps:,} fast steps of case 2 in {t_loop:.3f} s "
          f"wall, {c_loop:.3f} s CPU = {t_loop / args.steps * 1e6:.1f} us/step; scaled to "
          f"9 cases x {FULL_STEPS:,} steps: {t_loop * scale:.0f} s wall, {c_loop * scale:.0f} s "
          "CPU (linear in steps and cases)")
    print(f"ratio (per-sample loop / hddbench): {t_loop * scale / wall:,.0f}x wall, "
          f"{c_loop * scale / cpu:,.0f}x CPU")
    mib = _peak_memory_mib()
    print(f"peak resident memory of the hddbench run (fresh process): {mib:,.0f} MiB")
    print(f"load average at the end: {', '.join(f'{x:.2f}' for x in os.getloadavg())}")


if __name__ == "__main__":
    main()
