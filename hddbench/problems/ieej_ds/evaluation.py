"""The IEEJ benchmark's evaluation window and figures (IEEJ_DUAL_STAGE.md sections 7-8).

Simulation length: ``N = revolutions 8400 + 1`` fast steps (the port's ``round(Tsim/Tsc) + 1``,
n = 0..N-1), i.e. ``revolutions 420 + 1`` controller periods.  Window (fast steps):

- ``port``: ``Nt`` = first n with the port's time label ``t[n] = (n - 1) Tsc >= transient``
  (100,802 for 0.1 s, by round-off), then ``[Nt, Nt + 8400 R)`` cut at N: 1,007,999 samples
  for the benchmark's 1.1 s (spec section 11 item 1);
- ``exact``: ``[n0, n0 + 8400 R)``, ``n0 = round(transient / Tsc)``: R whole revolutions,

with ``R = floor((N - 1 - n0) / 8400)`` (120 for 1.1 s).  Figures per case and seed:

- ``yc_3sigma`` [%TW]: ``3 std(yc) / Tp 100`` over every fast sample of the window (numpy's
  population std, ddof = 0), yc the absolute head position including dp;
- ``ycp_max_abs`` [nm]: ``max |ycp|`` over the window (the PZT stroke alone);
- ``e_nrpe_3sigma``, ``e_rpe_pp``, ``e_3sigma`` [%TW]: the NSS definitions (metrics.py:
  per-sector statistics over whole revolutions, 420 sectors) on the sampled error
  ``e[k] = dRRO_k - yc[20k]`` of the controller samples inside the window.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from ...core.metrics import pes_metrics
from ...errors import ConfigError
from .disturbances import fast_step
from .plants import FAST_STEPS, IEEJ_TIMING, TRACK_PITCH_M

__all__ = ["IEEJ_FIGURES", "Window", "evaluation_window", "figures"]

#: Figures of a run, in table order.
IEEJ_FIGURES = ("yc_3sigma", "ycp_max_abs", "e_nrpe_3sigma", "e_rpe_pp", "e_3sigma")
_REV_STEPS = FAST_STEPS * IEEJ_TIMING.sectors  # 8400 fast steps a revolution


@dataclass(frozen=True)
class Window:
    """The evaluation window.

    Attributes
    ----------
    n_fast : int
        Fast steps simulated (n = 0 .. n_fast - 1).
    periods : int
        Controller periods simulated (``ceil(n_fast / 20)``).
    start, stop : int
        Fast-step window ``[start, stop)``.
    k_start, k_stop : int
        Controller samples ``k`` with ``20 k`` in the window.
    revolutions : int
        Whole revolutions the window is meant to hold.
    rule : str
        ``port`` or ``exact``.
    """

    n_fast: int
    periods: int
    start: int
    stop: int
    k_start: int
    k_stop: int
    revolutions: int
    rule: str

    @property
    def samples(self) -> int:
        """Fast samples in the window."""
        return self.stop - self.start


def evaluation_window(
    revolutions: int, rule: str, transient_s: float, source: str | None = None
) -> Window:
    """The window of a run of ``revolutions`` revolutions (module docstring).

    Raises
    ------
    ConfigError
        Fewer than 2 whole revolutions after the transient.
    """
    tsc = fast_step()
    n_fast = int(revolutions) * _REV_STEPS + 1
    n0 = int(round(transient_s / tsc))
    revs = (n_fast - 1 - n0) // _REV_STEPS
    if revs < 2:
        need = -(-(n0 + 2 * _REV_STEPS) // _REV_STEPS)
        raise ConfigError(
            f"{revolutions} revolution(s) leave {max(revs, 0)} whole revolution(s) after the "
            f"{transient_s:g} s transient; the evaluation needs 2: use at least {need}",
            source, "simulation.revolutions",
        )
    if rule == "port":
        labels = (np.arange(n_fast) - 1) * tsc  # the port's time vector t[n] = (n - 1) Tsc
        start = int(np.argmax(labels >= transient_s))
        stop = min(start + revs * _REV_STEPS, n_fast)
    else:
        start, stop = n0, n0 + revs * _REV_STEPS
    periods = -(-n_fast // FAST_STEPS)
    k_start = -(-start // FAST_STEPS)
    k_stop = -(-stop // FAST_STEPS)
    return Window(n_fast, periods, start, stop, k_start, k_stop, revs, rule)


def three_sigma_pct_tw(moments: NDArray[np.float64]) -> NDArray[np.float64]:
    """``3 std / Tp 100`` [%TW] (population std) from (count, sum, sum of squares) [m]."""
    count, s1, s2 = moments[..., 0], moments[..., 1], moments[..., 2]
    with np.errstate(invalid="ignore", divide="ignore"):
        mean = s1 / count
        var = s2 / count - mean * mean
    return 3.0 * np.sqrt(np.maximum(var, 0.0)) / TRACK_PITCH_M * 100.0


def figures(
    pes_m: NDArray[np.float64],
    position_moments: NDArray[np.float64],
    monitor_peak: NDArray[np.float64],
    window: Window,
) -> dict[str, NDArray[np.float64]]:
    """The figures per (case, seed) (module docstring).

    Parameters
    ----------
    pes_m : ndarray (C, S, N)
        ``-e`` [m] at the controller samples.
    position_moments : ndarray (C, S, 3)
        Moments of yc [m] over the window.
    monitor_peak : ndarray (C, S, 1)
        max |ycp| [m] over the window.
    window : Window
    """
    e = np.asarray(pes_m, float)[..., : window.k_stop] / TRACK_PITCH_M  # [track widths]
    nss = pes_metrics(e, IEEJ_TIMING.sectors, window.k_start)  # x 100 inside: %TW
    return {
        "yc_3sigma": three_sigma_pct_tw(position_moments),
        "ycp_max_abs": monitor_peak[..., 0] * 1e9,
        "e_nrpe_3sigma": nss["nrpe_3sigma"],
        "e_rpe_pp": nss["rpe_pp"],
        "e_3sigma": nss["pes_3sigma"],
    }

