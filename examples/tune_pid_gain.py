# %% [markdown]
# # Tune one PID gain with `scipy.optimize.minimize_scalar` over `hddbench.evaluate`
#
# The benchmark's example controller is a PID at Ts followed by four notches at Ts/2.  Here we
# scale the PID by a gain `k` (the loop gain a servo engineer would trim first) and let scipy
# find the `k` that minimises the mean NRPE 3σ [%TP] over the 30 nss-v1 cases.  A gain that
# makes any case unstable is rejected with a penalty that grows with how unstable the loop is,
# so the optimiser is pushed back into the stable range.
#
# Run it as a script (`python examples/tune_pid_gain.py`) or cell by cell in an editor that
# understands `# %%` cells.  `--revolutions` shortens every evaluation (the tests use 30).

# %%
from __future__ import annotations

import argparse

from scipy.optimize import minimize_scalar

import hddbench
from hddbench.controllers import benchmark_notches, series

parser = argparse.ArgumentParser(description=__doc__)
parser.add_argument("--revolutions", type=int, default=100, help="per evaluation")
parser.add_argument("--maxiter", type=int, default=20, help="optimiser iterations")
args, _ = parser.parse_known_args()

# %% [markdown]
# The example PID, C1(z) = (72 z² − 141.95 z + 70) / (1665 (z² − z)), as (num, den) in z.

# %%
NUM = [72 / 1665, -141.95 / 1665, 70 / 1665]
DEN = [1.0, -1.0, 0.0]


def controller(k: float):
    """The PID scaled by k, followed by the benchmark's Ts/2 notch stage."""
    return series(([k * c for c in NUM], DEN), benchmark_notches())


def objective(k: float) -> float:
    """Mean NRPE 3σ [%TP] over the 30 cases; unstable gains get a penalty above any NRPE."""
    run = hddbench.evaluate(controller(k), revolutions=args.revolutions, analyse=False)
    if run.summary["unstable_cases"]:
        worst_radius = max(c["spectral_radius"] for c in run.cases)
        return 100.0 + 1000.0 * (worst_radius - 1.0) + len(run.summary["unstable_cases"])
    return float(run.summary["mean"]["nrpe_3sigma"])


# %% [markdown]
# Each evaluation simulates 30 cases; after the first call the disturbance draws and the plant
# discretisations are cached, so one evaluation costs little more than the simulation itself.

# %%
best = minimize_scalar(objective, bounds=(0.5, 1.6), method="bounded",
                       options={"xatol": 1e-3, "maxiter": args.maxiter})
print(f"optimal gain k = {best.x:.4f}: mean NRPE 3σ {best.fun:.4f} %TP "
      f"({best.nfev} evaluations)")

# %% [markdown]
# The example controller (k = 1) against the tuned one, with the loop analysis (margins,
# bandwidth) of every case.

# %%
for k in (1.0, float(best.x)):
    run = hddbench.evaluate(controller(k), revolutions=args.revolutions, name=f"pid-k{k:.3f}")
    s = run.summary
    print(f"k = {k:.4f}: NRPE 3σ mean {s['mean']['nrpe_3sigma']:.3f} / worst "
          f"{s['worst']['nrpe_3sigma']:.3f} %TP, worst gain margin "
          f"{s['worst']['gain_margin_db']:.2f} dB ({s['worst_case']['gain_margin_db']}), "
          f"bandwidth {s['mean']['bandwidth_hz']:.0f} Hz")
print(run.table())
