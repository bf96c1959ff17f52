"""Design time of the sampled-data H-infinity designer (target: under 60 s in total).

Prints the time of one GHF design at Nf = 32 (lifting + checked bisection), of the SLSQP
fit of a non-uniform 4-segment hold (both objectives), and of the full design with its
implementation table (five implementations, each with a direct design).

Run: ``python benchmarks/bench_design.py``.
"""

from __future__ import annotations

import time

from hddbench.controllers.sdhinf import SdhinfConfig, build_generalised_plant, design
from hddbench.controllers.sdhinf._threads import single_threaded_blas
from hddbench.controllers.sdhinf.design import _observable_coordinates, lifted_problem
from hddbench.controllers.sdhinf.holds import HoldQuality, fit_nonuniform_segments, hold_function
from hddbench.controllers.sdhinf.synthesis import synthesise
from hddbench.core.lifting import uniform_boundaries
from hddbench.problems.nss_common.plants import load_plant_set


def main() -> None:
    """Time the stages and print them."""
    plants = load_plant_set("double-integrator")
    Ts = plants.timing.sample_time
    cfg = SdhinfConfig(cells=32)
    total = time.perf_counter()
    with single_threaded_blas():
        t0 = time.perf_counter()
        gp = build_generalised_plant(cfg.weights(Ts), plants.nominal, Ts)
        problem = lifted_problem(gp, Ts, 32, tuple([1 / 32] * 32))
        t1 = time.perf_counter()
        res = synthesise(problem, cfg.gamma_factor)
        t2 = time.perf_counter()
        H = hold_function(res.controller)
        cells = uniform_boundaries(32)
        A, B = _observable_coordinates(plants.nominal, Ts)
        quality = HoldQuality(A, B, Ts, H, cells)
        t3 = time.perf_counter()
        seg_j = fit_nonuniform_segments(4, "J", H, cells, quality)
        t4 = time.perf_counter()
        seg_s = fit_nonuniform_segments(4, "sigma", H, cells, quality)
        t5 = time.perf_counter()
    ctrl = design(cfg, plants)
    t6 = time.perf_counter()
    print(f"lifting Nf=32             {t1 - t0:8.3f} s")
    print(f"synthesis (bisection)     {t2 - t1:8.3f} s  gamma_opt {res.gamma_opt:.5f}, "
          f"{res.iterations} sb10dd calls")
    print(f"SLSQP nonuniform-4, J     {t4 - t3:8.3f} s  segments {[round(s, 3) for s in seg_j]}")
    print(f"SLSQP nonuniform-4, sigma {t5 - t4:8.3f} s  segments {[round(s, 3) for s in seg_s]}")
    print(f"full design + table       {t6 - t5:8.3f} s  ({len(ctrl.info['implementations'])} "
          "implementations, direct designs included)")
    print(f"total                     {time.perf_counter() - total:8.3f} s")


if __name__ == "__main__":
    main()
