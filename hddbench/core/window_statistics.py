"""Expected figures over a finite window of a stable LTI recursion driven by white noise from rest.

Core numerics of the predictors (:mod:`hddbench.problems.nss_tf.predict` for NSS track following,
:mod:`hddbench.problems.ieej_ds.predict` for the IEEJ dual-stage benchmark); no problem here.

**Windowed covariance.**  ``Z[k+1] = A Z[k] + B v[k]`` with unit white ``v`` and ``Z[0] = 0`` has
``cov Z[k] = P_k = P - A^k P A'^k`` with ``P = A P A' + B B'``.  With ``Q = A Q A' + P`` the
window mean over ``k in [a, b)`` is exact:

    (1 / (b - a)) sum_{k=a}^{b-1} P_k = P - (A^a Q A'^a - A^b Q A'^b) / (b - a)

**Sampled-error figures** (the NSS definitions of :func:`hddbench.core.metrics.pes_metrics` over the
window of ``N`` samples, ``rd = floor(N / N_s)`` revolutions): from the random part's variance
over the first ``rd N_s`` samples and over all ``N``, its spectrum ``Phi(z_q)`` at the ``N_s``
revolution harmonics, and the periodic (RRO) response ``d_j`` of one revolution,

- NRPE: ``E[var_j] = rd / (rd - 1) (sigma^2 - V)``, ``V = mean_q Phi(z_q) / rd`` (Poisson
  summation of the per-sector mean's variance);
- PES 3 sigma (ddof 1): ``N / (N - 1) sigma_N^2 + sum_j w_j (d_j - dbar)^2 / (N - 1)``;
- RPEpp: ``E[ptp(d + n)]`` with ``n`` the random revolution mean (circulant, spectrum
  ``Phi / rd``), averaged over fixed unit-white draws (common random numbers).

See :mod:`hddbench.problems.nss_tf.predict` for the derivations and how close they are.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property, lru_cache
from typing import Any

import numpy as np
from numpy.typing import NDArray

__all__ = [
    "Window",
    "Prediction",
    "Draws",
    "draws",
    "lyapunov_pair",
    "window_covariance",
    "sampled_error_figures",
    "WindowedRecursion",
]

_DRAW_SEED = 20240


@dataclass(frozen=True)
class Window:
    """A window of controller samples ``[start, total)`` with per-sector statistics (the NSS
    window of :mod:`hddbench.core.metrics` starts at t = 10 ms; the IEEJ one at 0.1 s).

    Attributes
    ----------
    start : int
        First evaluated sample k0.
    total : int
        Simulated samples (revolutions x sectors).
    sectors : int
        N_s.
    """

    start: int
    total: int
    sectors: int

    @property
    def samples(self) -> int:
        """N evaluated samples."""
        return self.total - self.start

    @property
    def revolutions(self) -> int:
        """rd = floor(N / N_s), the revolutions of the per-sector statistics."""
        return self.samples // self.sectors

    @cached_property
    def sector_counts(self) -> NDArray[np.float64]:
        """w_j: how many of the N evaluated samples fall on sector j (of the RRO's phase)."""
        k = np.arange(self.start, self.total) % self.sectors
        return np.bincount(k, minlength=self.sectors).astype(float)


@dataclass
class Prediction:
    """Predicted figures of an experiment, in the layout of a run's ``metrics.json``.

    Attributes
    ----------
    metrics : dict
        ``{"cases": [...], "summary": {...}}`` as :func:`hddbench.core.metrics.summarise` (figures
        [%TP] per case, mean and worst over the stable cases).
    cases : list of dict
        The predictor's per-case dicts (:func:`hddbench.problems.nss_tf.predict.predict_loop`,
        :func:`hddbench.problems.ieej_ds.predict.predict_loops`).
    elapsed_s : float
        Wall time of the prediction, loops and design excluded [s].
    """

    metrics: dict[str, Any]
    cases: list[dict[str, Any]]
    elapsed_s: float


@dataclass(frozen=True)
class Draws:
    """Common random numbers: unit white revolutions and uniform phases."""

    white: NDArray[np.complex128]  # rfft of unit white revolutions, (M, N_s // 2 + 1)
    phases: NDArray[np.float64]  # (M, h)


@lru_cache(maxsize=4)
def draws(samples: int, sectors: int, harmonics: int) -> Draws:
    """``samples`` fixed draws (one seed for every case: nearby designs predict smoothly)."""
    rng = np.random.default_rng(_DRAW_SEED)
    return Draws(
        np.fft.rfft(rng.standard_normal((samples, sectors)), axis=1),
        rng.uniform(0.0, 2.0 * np.pi, (samples, harmonics)),
    )


def lyapunov_pair(A: NDArray, BB: NDArray, method: str = "schur") -> tuple[NDArray, NDArray]:
    """``P = A P A' + B B'`` and ``Q = A Q A' + P`` (module docstring).

    ``method="schur"``: :func:`hddbench.core.lyapunov.solve_stein` (Schur basis with
    extended-precision refinement; the NSS predictor's fallback route); ``"doubling"``: Smith's
    doubling ``P <- P + A_j P A_j'``, ``A_j <- A_j^2`` (a sum of positive semidefinite terms, no
    cancellation; numpy alone), for the IEEJ loops, whose poles crowd both z = 1 (lightly damped
    disturbance filters) and z = -1 (aliased resonances).
    """
    if method == "schur":
        # scipy is loaded only here: a prediction that never takes this route loads none
        from .lyapunov import solve_stein

        P = solve_stein(A, BB)
        return P, solve_stein(A, P)
    P = _doubling(A, BB)
    return P, _doubling(A, P)


def _doubling(A: NDArray, X: NDArray) -> NDArray:
    """``sum_k A^k X A'^k`` by doubling, until ``A^(2^j)`` has vanished (at most 64 steps)."""
    P = np.array(X, dtype=float)
    Aj = np.array(A, dtype=float)
    for _ in range(64):
        P = P + Aj @ P @ Aj.T
        Aj = Aj @ Aj
        if not np.all(np.isfinite(Aj)):
            raise ValueError("the recursion is not stable: its Lyapunov sum diverges")
        if np.max(np.abs(Aj)) < 1e-20:
            break
    return 0.5 * (P + P.T)


def window_covariance(A: NDArray, P: NDArray, Q: NDArray, a: int, b: int) -> NDArray:
    """Mean of ``P_k`` over ``k in [a, b)`` for a start from rest (module docstring)."""
    Aa, Ab = np.linalg.matrix_power(A, a), np.linalg.matrix_power(A, b)
    return P - (Aa @ Q @ Aa.T - Ab @ Q @ Ab.T) / (b - a)


def sampled_error_figures(
    var_rev: NDArray,
    var_all: NDArray,
    phi_half: NDArray,
    d_pes: NDArray,
    sector_counts: NDArray,
    samples: int,
    white: NDArray,
    per_draw_phases: bool,
) -> dict[str, Any]:
    """Expected variances behind NRPE, PES 3 sigma and the RPEpp of the sampled error.

    Parameters
    ----------
    var_rev, var_all : ndarray (c,)
        Random part's variance over the first ``rd N_s`` window samples and over all ``N``.
    phi_half : ndarray (c, N_s // 2 + 1)
        Its spectrum at the revolution harmonics ``q = 0 .. N_s / 2``.
    d_pes : ndarray (c, S, N_s)
        Periodic response of one revolution per phase set ``S`` (sector j = sample mod N_s).
    sector_counts : ndarray (N_s,)
        How often sector j occurs in the window.
    samples : int
        ``N``.
    white : ndarray (M, N_s // 2 + 1)
        rfft of unit white revolutions (:func:`draws`).
    per_draw_phases : bool
        ``d_pes`` has one phase set per draw (``S = M``, expectation over phases) instead of
        one per seed.

    Returns
    -------
    dict
        ``nrpe_var`` (c,), ``pes_var`` (c, S), ``rpe_pp`` (c, S) [units of the inputs] and
        ``det_pes`` (c, S), the periodic part's share of ``pes_var``.
    """
    ns = sector_counts.size
    N = samples
    rd = N // ns
    phi = np.concatenate([phi_half, phi_half[:, 1 : (ns + 1) // 2][:, ::-1]], axis=1)
    V = phi.mean(axis=1) / rd
    nrpe_var = rd / (rd - 1) * (var_rev - V)
    w = sector_counts
    mean_pes = d_pes @ w / N
    det_pes = (((d_pes - mean_pes[..., None]) ** 2) @ w) / (N - 1)
    pes_var = (var_all * N / (N - 1))[:, None] + det_pes
    noise_rev = np.fft.irfft(
        white[None] * np.sqrt(np.maximum(phi_half, 0.0) / rd)[:, None], n=ns, axis=2
    )  # (c, M, N_s)
    if not per_draw_phases:
        rpe_pp = np.stack(
            [np.ptp(d_pes[:, s, None, :] + noise_rev, axis=2).mean(axis=1)
             for s in range(d_pes.shape[1])],
            axis=1,
        )
    else:
        rpe_pp = np.ptp(d_pes + noise_rev, axis=2)
    return {"nrpe_var": nrpe_var, "pes_var": pes_var, "rpe_pp": rpe_pp, "det_pes": det_pes}


class WindowedRecursion:
    """``Z[k+1] = A Z + B v`` (unit white ``v``, ``Z[0] = 0``): window covariances, responses.

    ``P`` and ``Q`` by doubling (:func:`lyapunov_pair`; no eigenvectors: the IEEJ loops'
    eigenvector matrices have condition numbers ~1e15), powers ``A^k`` cached for the window
    means (:func:`window_covariance`).

    Parameters
    ----------
    A, B : ndarray
        (n, n) Schur-stable, (n, p) white-noise input.
    """

    def __init__(self, A: NDArray, B: NDArray):
        self.A = np.asarray(A, float)
        self.B = np.asarray(B, float)
        self.n = self.A.shape[0]
        self.P, self.Q = lyapunov_pair(self.A, self.B @ self.B.T, method="doubling")
        self._powers: dict[int, NDArray] = {}

    def power(self, k: int) -> NDArray:
        """``A^k`` (cached; ``A^(k+1)`` from ``A^k`` by one product)."""
        if k not in self._powers:
            prev = self._powers.get(k - 1)
            self._powers[k] = (self.A @ prev if prev is not None
                               else np.linalg.matrix_power(self.A, k))
        return self._powers[k]

    def window(self, a: int, b: int) -> NDArray:
        """Mean state covariance over ``k in [a, b)`` (:func:`window_covariance`)."""
        Aa, Ab = self.power(a), self.power(b)
        return self.P - (Aa @ self.Q @ Aa.T - Ab @ self.Q @ Ab.T) / (b - a)
