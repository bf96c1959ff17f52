"""The minimum-variance limit of every NSS track-following case: what no controller can beat.

For one case (plant, loop gain) and one hold structure (r segments of Ts), the lifted plant of
:func:`hddbench.loop.open_plant` (the exact period map with the input delay, the same lifting
as every loop) is joined with the disturbance models of :mod:`hddbench.predict` (unit white
drives, BENCHMARK.md "Disturbances"): the torque samples at the plant input, the nine flutter
filters ``xf+ = Af xf + Bf ef``, ``flutter = Cf xf + Df ef`` and the sensor noise, so that::

    x = [X; xf]      (X = plant states and the delayed hold values, :func:`open_plant`)
    w = [e_s, e_f (9), e_t (T)]
    PES[k] = Cy X + Cf xf + Df e_f + sigma_s e_s                  (the measurement y)
    p_i[k] = Cp_i X + Dpu_i u + sigma_t Dpd_i e_t + Cf xf + Df e_f  (position on the grid)

and :func:`hddbench.core.h2.h2_limit` gives the minimum over every causal controller with that
sampling, delay and hold (``u[k]`` from ``PES[0..k]``, as the loop allows: the controller has
a feedthrough and the 10 us delay keeps ``u[k]`` out of ``PES[k]``).  Two costs:

- **samples**: ``z = PES``.  The minimum stationary PES variance of the random sources; the
  RRO is deterministic and periodic, so this is also the minimum NRPE (the per-sector
  variance tends to the random PES variance as the revolutions grow; predict's finite-window
  NRPE of the optimal controller is within 0.1 % of it at 1000 revolutions).
- **intersample**: ``z = [p_1..p_g] / sqrt(g)`` on the experiment's intersample grid (what
  ``position_3sigma`` measures): the continuous position, so the optimum cannot ring between
  samples.  Its NRPE at the samples is reported beside it.

The RRO is left out of both (it is the repeatable part; NRPE excludes it).  Figures are
3 sigma in %TP.  The control penalty ``rho`` is taken to zero relative to the plant's scale
(:data:`hddbench.core.h2.RHO_STEPS`); :func:`case_limit` with ``convergence=True`` keeps every
step so the convergence can be shown.
"""

from __future__ import annotations

import time
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray
from threadpoolctl import threadpool_limits

from ...core.controller import Controller, HoldSchedule
from ...core.h2 import RHO_STEPS, H2Plant, H2Solution, h2_filter, rho_scale, solve_h2
from ...core.loop import OpenPlant, open_plant
from ...core.metrics import PERCENT_PER_TRACK
from ...core.timing import Timing
from ...errors import ConfigError
from ..nss_common.plants import Plant
from .predict import NoiseModel, check_predictable, noise_model

__all__ = [
    "LIMIT_HOLDS",
    "COSTS",
    "CaseLimit",
    "LimitResult",
    "limit_plant",
    "case_limit",
    "limit_controller",
    "plant_set_limits",
    "limit_experiment",
]

#: Hold structures of the limit table: single-rate, Ts/2 and Ts/4 (uniform segments).
LIMIT_HOLDS = (1, 2, 4)
#: The two costs (module docstring).
COSTS = ("samples", "intersample")
_SCALE = 3.0 * PERCENT_PER_TRACK


def limit_plant(op: OpenPlant, noise: NoiseModel, cost: str = "samples") -> H2Plant:
    """The lifted plant :func:`hddbench.loop.open_plant` with the disturbance models and a cost.

    Parameters
    ----------
    op : OpenPlant
        One case and hold structure, lifted over one period.
    noise : NoiseModel
        The random sources as unit white drives
        (:func:`hddbench.problems.nss_tf.predict.noise_model`).
    cost : {"samples", "intersample"}
        The error penalised (module docstring).
    """
    if cost not in COSTS:
        raise ConfigError(f"unknown limit cost '{cost}' (allowed: {', '.join(COSTS)})")
    nX, nf = op.A.shape[0], noise.Af.shape[0]
    nd, T, r, g = noise.Bf.shape[1], op.Bd.shape[1], op.Bu.shape[1], op.grid.size
    n, nw = nX + nf, 1 + nd + T
    A = np.zeros((n, n))
    A[:nX, :nX] = op.A
    A[nX:, nX:] = noise.Af
    B = np.zeros((n, nw))
    B[:nX, 1 + nd :] = op.Bd * noise.torque_sigma
    B[nX:, 1 : 1 + nd] = noise.Bf
    Bu = np.vstack([op.Bu, np.zeros((nf, r))])
    Cy = np.hstack([op.Cy, noise.Cf])
    Dy = np.zeros((1, nw))
    Dy[0, 0] = noise.sensor_sigma
    Dy[0, 1 : 1 + nd] = noise.Df
    Cp, Dp, Dpu = _position(op.Cp, op.Dpu, op.Dpd, noise, nd, nw)
    if cost == "samples":
        return H2Plant(A, B, Bu, Cy, Dy, np.zeros((1, r)), Cy, Dy)
    s = 1.0 / np.sqrt(g)
    return H2Plant(A, B, Bu, Cp * s, Dp * s, Dpu * s, Cy, Dy)


def _position(
    Cp: NDArray[np.float64], Dpu: NDArray[np.float64], Dpd: NDArray[np.float64],
    noise: NoiseModel, nd: int, nw: int,
) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.float64]]:
    """``p = C x + D w + Du u`` on the grid: the head position plus the held flutter."""
    g = Cp.shape[0]
    C = np.hstack([Cp, np.repeat(noise.Cf, g, axis=0)])
    D = np.zeros((g, nw))
    D[:, 1 : 1 + nd] = noise.Df
    D[:, 1 + nd :] = Dpd * noise.torque_sigma
    return C, D, Dpu


@dataclass(frozen=True)
class CaseLimit:
    """The limit of one case and hold structure (3 sigma, %TP).

    Attributes
    ----------
    label : str
    hold_segments : int
    nrpe_3sigma : float
        Minimum NRPE 3sigma at the samples (cost ``samples``): the limit.
    nrpe_optimal_position_3sigma : float
        Position 3sigma on the grid of the controller that reaches it (its intersample ringing).
    position_3sigma : float, optional
        Minimum position 3sigma on the grid (cost ``intersample``).
    position_optimal_nrpe_3sigma : float, optional
        NRPE 3sigma at the samples of the controller that reaches that.
    convergence : tuple of (float, float)
        ``(rho / rho_scale, nrpe_3sigma)`` of every penalty step (cost ``samples``), or empty.
    solutions : dict of str to H2Solution
        The optimal controller of each cost at the smallest penalty.
    rho : float
        The smallest penalty of the NRPE limit (relative to the plant's scale).
    """

    label: str
    hold_segments: int
    nrpe_3sigma: float
    nrpe_optimal_position_3sigma: float
    position_3sigma: float | None
    position_optimal_nrpe_3sigma: float | None
    convergence: tuple[tuple[float, float], ...]
    solutions: dict[str, H2Solution]
    rho: float = RHO_STEPS[-1]

    def as_dict(self) -> dict[str, Any]:
        """The figures (no matrices), JSON-serialisable."""
        return {
            "label": self.label,
            "hold_segments": self.hold_segments,
            "nrpe_3sigma": self.nrpe_3sigma,
            "nrpe_optimal_position_3sigma": self.nrpe_optimal_position_3sigma,
            "position_3sigma": self.position_3sigma,
            "position_optimal_nrpe_3sigma": self.position_optimal_nrpe_3sigma,
            "convergence": [list(c) for c in self.convergence],
            "rho": self.rho,
        }


def _three_sigma(variance: float) -> float:
    return float(_SCALE * np.sqrt(max(variance, 0.0)))


def case_limit(
    plant: Plant,
    hold: HoldSchedule,
    timing: Timing,
    noise: NoiseModel,
    grid_points: int = 8,
    *,
    intersample: bool = True,
    convergence: bool = False,
) -> CaseLimit:
    """The limit of one case (module docstring).

    Parameters
    ----------
    plant : Plant
    hold : HoldSchedule
        The hold segments of the controllers considered.
    timing : Timing
    noise : NoiseModel
    grid_points : int
        Intersample grid of the position (``i Ts / grid_points``).
    intersample : bool
        Also solve the cost on the continuous position.
    convergence : bool
        Solve every step of :data:`RHO_STEPS` (else only the smallest penalty).

    Raises
    ------
    ConfigError
        When a Riccati equation has no stabilising solution (in words).
    """
    op = open_plant(plant, hold, timing, grid_points)
    sampled = limit_plant(op, noise, "samples")
    what = f"case '{plant.label}' with {hold.count} hold segment(s)"
    try:
        filt = h2_filter(sampled)
    except (np.linalg.LinAlgError, ValueError) as exc:
        raise ConfigError(
            f"no minimum-variance estimator for {what}: the filter Riccati equation has no "
            f"stabilising solution ({exc})"
        ) from None
    sols = _solve_down(sampled, filt, convergence, what)
    best = sols[-1]
    nd, nw = noise.Bf.shape[1], sampled.B.shape[1]
    Cp, Dp, Dpu = _position(op.Cp, op.Dpu, op.Dpd, noise, nd, nw)
    g = Cp.shape[0]
    pos_of_best = best.output_variance(Cp, Dp, Dpu) / g
    solutions = {"samples": best}
    pos3 = nrpe_of_pos = None
    if intersample:
        inter = limit_plant(op, noise, "intersample")
        sol = _solve_down(inter, filt, False, what)[-1]
        solutions["intersample"] = sol
        pos3 = _three_sigma(sol.error_variance)
        nrpe_of_pos = _three_sigma(sol.output_variance(sampled.Cy, sampled.Dy, sampled.Dzu))
    scale = rho_scale(sampled)
    conv = tuple((x.rho / scale, _three_sigma(x.error_variance)) for x in sols)
    return CaseLimit(
        plant.label,
        hold.count,
        _three_sigma(best.error_variance),
        _three_sigma(pos_of_best),
        pos3,
        nrpe_of_pos,
        conv if convergence else (),
        solutions,
        best.rho / scale,
    )


def _solve_down(
    plant: H2Plant, filt: Any, every: bool, what: str
) -> list[H2Solution]:
    """:func:`solve_h2` for the penalty steps (all, or the smallest that solves).

    With many hold segments the control Riccati equation at the smallest penalties can be too
    ill-conditioned for the QZ reordering; the next larger penalty is taken (its cost is an
    upper estimate of the limit, within the convergence shown by the steps above it).
    """
    scale = rho_scale(plant)
    sols: list[H2Solution] = []
    steps = RHO_STEPS if every else RHO_STEPS[::-1]
    last: Exception | None = None
    for step in steps:
        try:
            sols.append(solve_h2(plant, step * scale, filt))
        except (np.linalg.LinAlgError, ValueError) as exc:
            last = exc
            continue
        if not every:
            break
    if not sols:
        raise ConfigError(
            f"no minimum-variance controller for {what}: the control Riccati equation has no "
            f"stabilising solution ({last})"
        )
    return sols


def limit_controller(
    solution: H2Solution, hold: HoldSchedule, sample_time: float, name: str = "lqg-limit"
) -> Controller:
    """The optimal controller as a hddbench controller (input ``e = -PES``, kind ``lqg``)."""
    return Controller(
        solution.Ac, -solution.Bc, solution.Cc, -solution.Dc, sample_time, hold, name, "lqg",
        {"rho": solution.rho, "error_variance": solution.error_variance},
    )


@dataclass
class LimitResult:
    """The limit table of an experiment's plant set.

    Attributes
    ----------
    name : str
        Experiment name.
    holds : tuple of int
    cases : list of list of CaseLimit
        ``cases[i][j]``: case i, hold ``holds[j]``.
    elapsed_s : float
    """

    name: str
    holds: tuple[int, ...]
    cases: list[list[CaseLimit]]
    elapsed_s: float

    def summary(self) -> dict[str, Any]:
        """Mean and worst (largest) of each figure over the cases, per hold."""
        out: dict[str, Any] = {}
        for j, r in enumerate(self.holds):
            row: dict[str, Any] = {}
            for key in ("nrpe_3sigma", "nrpe_optimal_position_3sigma", "position_3sigma",
                        "position_optimal_nrpe_3sigma"):
                vals = [getattr(c[j], key) for c in self.cases]
                if any(v is None for v in vals):
                    continue
                row[key] = {"mean": float(np.mean(vals)), "worst": float(np.max(vals))}
            out[str(r)] = row
        return out

    def as_dict(self) -> dict[str, Any]:
        """JSON layout: per case and hold, and the summary."""
        return {
            "name": self.name,
            "holds": list(self.holds),
            "units": "%TP (3 sigma)",
            "cases": [{str(r): c.as_dict() for r, c in zip(self.holds, row, strict=True)}
                      for row in self.cases],
            "summary": self.summary(),
            "elapsed_s": self.elapsed_s,
        }


def plant_set_limits(
    plants: Sequence[Plant],
    timing: Timing,
    noise: NoiseModel,
    holds: Sequence[HoldSchedule],
    grid_points: int = 8,
    *,
    intersample: bool = True,
    convergence: bool = False,
) -> list[list[CaseLimit]]:
    """:func:`case_limit` of every case and hold structure."""
    return [
        [case_limit(p, h, timing, noise, grid_points, intersample=intersample,
                    convergence=convergence) for h in holds]
        for p in plants
    ]


def limit_experiment(
    cfg: Any,
    holds: Sequence[int] = LIMIT_HOLDS,
    *,
    intersample: bool = True,
    convergence: bool = False,
) -> LimitResult:
    """The limit table of a :class:`hddbench.config.RunConfig` (its plants and disturbances).

    Raises
    ------
    ConfigError
        Plant sets of other problems, replayed disturbances (no noise model), a hold count
        below 1.
    """
    check_predictable(cfg, "limit")
    if not holds or any(int(r) < 1 for r in holds):
        raise ConfigError(f"hold segments of the limit must be integers >= 1, got {list(holds)}",
                          cfg.source, "--holds")
    timing = cfg.plants.timing
    t0 = time.perf_counter()
    noise = noise_model(cfg.disturbances.to_spec(), timing)
    schedules = [HoldSchedule.uniform(int(r)) for r in holds]
    with threadpool_limits(limits=1, user_api="blas"):  # small matrices: one BLAS thread
        cases = plant_set_limits(list(cfg.plants), timing, noise, schedules,
                                 cfg.simulation.intersample_points, intersample=intersample,
                                 convergence=convergence)
    return LimitResult(cfg.name, tuple(int(r) for r in holds), cases, time.perf_counter() - t0)
