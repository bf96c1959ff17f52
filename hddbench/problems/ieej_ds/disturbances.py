"""The IEEJ disturbance set on the fast step Tsc = Ts/20 (IEEJ_DUAL_STAGE.md section 5).

- **rotational vibration** ``df`` (section 5.2): ``D_f(s)`` driven by ``u_1``, added to the VCM
  input over each fast step;
- **fan-induced vibration** ``dp`` (section 5.3): 13 second-order filters ``D_p,i`` driven by
  ``u_2..u_14``, added to the head position at every fast step;
- **repeatable run-out** ``dRRO`` (section 5.4): 420 values per revolution [m], added to the
  error ``e = dRRO - y`` at the controller samples.

The random inputs ``u_k`` are uniform on [-0.5, 0.5), one per fast step, unscaled (section 5.1).
Two modes:

- ``port``: the port's legacy recipe ``np.random.seed(k); np.random.rand(N, 1) - 0.5``
  (``RandomState(k)``, k = 1..14), so a run replays the port bit for bit; one seed only;
- ``seeded``: the project's own streams ``default_rng([stream, seed])`` (stream 101 for
  ``u_1``, 102..114 for ``u_2..u_14``), any number of seeds (the default for new studies).

The port's quirks are named options whose ``port``-mode default is the port's behaviour
(section 11): ``rv_feedthrough`` (the port drops ``D_f``'s feedthrough 3e-10, so ``df[n] =
C_f x_f[n]``) and ``evaluation_window`` (``port``: the off-by-one window of 1,007,999 samples,
``exact``: 120 whole revolutions from t = 0.1 s).  The PZT normalisation is the plant set's
(``ieej-ds`` or ``ieej-ds-exact-dc``).  This module never sees a controller.
"""

from __future__ import annotations

import math
import os
from collections.abc import Sequence
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass
from functools import cache
from importlib.resources import files
from pathlib import Path
from typing import Literal

import numpy as np
from numpy.typing import NDArray
from pydantic import Field
from scipy.signal import cont2discrete, lfilter, tf2ss
from threadpoolctl import threadpool_limits

from ...config import SourceConfig, StrictModel
from ...errors import ConfigError
from ...user_files import check_values, cut, read_user_text
from .plants import FAST_STEPS, IEEJ_TIMING

__all__ = [
    "RRO_SCALE_M",
    "FAN_MODES",
    "RroSource",
    "IeejDisturbanceConfig",
    "IeejDisturbances",
    "random_inputs",
    "rv_filter",
    "fan_filters",
    "rro_values",
    "generate",
    "resolve_files",
    "IEEJ_SOURCES",
]

#: dRRO [m] per unit of ``rro.csv`` (section 5.4).
RRO_SCALE_M = 0.5e-10
#: Fan filters (a_i, f_i [Hz], zeta_i), section 5.3.
FAN_MODES = tuple(zip(
    (0.6, 0.3, 1, 0.5, 0.3, 1, 1, 0.5, 2, 15, 10, 1.5, 2.5),
    (2200, 2937, 3300, 3545, 3980, 4220, 4380, 5072, 5370, 5850, 6660, 7670, 9200),
    (0.008, 0.005, 0.005, 0.005, 0.002, 0.01, 0.008, 0.002, 0.003, 0.04, 0.008, 0.003, 0.07),
    strict=True,
))
IEEJ_SOURCES = ("rotational_vibration", "fan", "rro")
_STREAM_BASE = 100


class RroSource(SourceConfig):
    """RRO: enable, scale, and optionally another one-revolution file (one value a sector)."""

    file: str | None = Field(None, description="CSV of one value per sector (x 0.5e-10 m)")


class IeejDisturbanceConfig(StrictModel):
    """``configs/disturbances/ieej-ds.yaml`` (module docstring)."""

    name: Literal["ieej-ds"] = "ieej-ds"
    description: str = ""
    mode: Literal["port", "seeded"] = "port"
    rotational_vibration: SourceConfig = SourceConfig()
    fan: SourceConfig = SourceConfig()
    rro: RroSource = RroSource()
    rv_feedthrough: bool | None = Field(
        None, description="keep D_f's feedthrough 3e-10 (default: false in port mode)"
    )
    evaluation_window: Literal["port", "exact"] | None = Field(
        None, description="port: the port's off-by-one window; exact: 120 revolutions"
    )
    transient_s: float = Field(0.1, ge=0.0, description="evaluation starts after this [s]")

    @property
    def feedthrough(self) -> bool:
        """Whether ``df`` keeps ``D_f``'s feedthrough (mode default when unset)."""
        return self.rv_feedthrough if self.rv_feedthrough is not None else self.mode != "port"

    @property
    def window(self) -> str:
        """The evaluation window rule (mode default when unset)."""
        if self.evaluation_window is not None:
            return self.evaluation_window
        return "port" if self.mode == "port" else "exact"


def resolve_files(cfg: IeejDisturbanceConfig, base: Path, source: str | None = None,
                  key: str = "rro.file") -> IeejDisturbanceConfig:
    """``cfg`` with a relative ``rro.file`` made relative to ``base`` (the file naming it),
    and that file checked at once (:func:`rro_values`), so its errors name ``source``, the
    file that holds ``key``."""
    if cfg.rro.file is None:
        return cfg
    if not Path(cfg.rro.file).is_absolute():
        rro = cfg.rro.model_copy(update={"file": str((base / cfg.rro.file).resolve())})
        cfg = cfg.model_copy(update={"rro": rro})
    rro_values(cfg.rro.file, IEEJ_TIMING.sectors, source, key)
    return cfg


def fast_step() -> float:
    """Tsc = Ts / 20 [s], as the port forms it (``Ts = 1 / (rpm / 60 * sectors)``)."""
    Ts = 1.0 / (IEEJ_TIMING.rpm / 60.0 * IEEJ_TIMING.sectors)
    return Ts / FAST_STEPS


def _uniform(mode: str, k: int, n_fast: int, seed: int) -> NDArray[np.float64]:
    """Sequence ``u_k`` (section 5.1): ``port``: ``RandomState(k)``, else the project's stream."""
    if mode == "port":
        u = np.random.RandomState(k).random_sample(n_fast)
    else:
        u = np.random.default_rng([_STREAM_BASE + k, int(seed)]).random(n_fast)
    u -= 0.5  # in place: the same operation (and bits) as ``draw - 0.5``, one array fewer
    return u


def random_inputs(mode: str, n_fast: int, seed: int = 0) -> NDArray[np.float64]:
    """The 14 sequences ``u_1..u_14`` (14, n_fast), uniform on [-0.5, 0.5) (section 5.1)."""
    return np.stack([_uniform(mode, k, n_fast, seed) for k in range(1, 15)])


def _zoh(A: NDArray, B: NDArray, C: NDArray, D: NDArray, h: float) -> tuple[NDArray, ...]:
    Ad, Bd, Cd, Dd, _ = cont2discrete((A, B, C, D), h, method="zoh")
    return Ad, Bd, Cd, Dd


def rv_filter() -> tuple[NDArray, NDArray, NDArray, float]:
    """``(Phi_f, Gamma_f, C_f, D_f)`` of the RV filter at Tsc (section 5.2, tf2ss realisation)."""
    tau = 2 * math.pi
    num = 3e-10 * np.polymul([1.0, tau * 50], [1.0, 2 * 20 * (tau * 2000), (tau * 2000) ** 2])
    den = np.polymul([1.0, tau * 3], [1.0, 2 * 0.1 * (tau * 250), (tau * 250) ** 2])
    A, B, C, D = tf2ss(num, den)
    Ad, Bd, Cd, Dd = _zoh(A, B, C, D, fast_step())
    return Ad, Bd, Cd, float(Dd[0, 0])


def fan_filters() -> list[tuple[NDArray, NDArray, NDArray]]:
    """``(Phi_i, Gamma_i, C_i)`` of the 13 fan filters at Tsc, each discretised on its own."""
    out = []
    for a, f, z in FAN_MODES:
        c1 = 2 * z * f * 2 * math.pi
        c0 = (f * 2 * math.pi) ** 2
        A = np.array([[-c1, -c0], [1.0, 0.0]])
        B = np.array([[1.0], [0.0]])
        C = np.array([[0.0, float(a)]])
        Ad, Bd, Cd, _ = _zoh(A, B, C, np.zeros((1, 1)), fast_step())
        out.append((Ad, Bd, Cd))
    return out


def real_sections(
    Phi: NDArray, Gamma: NDArray, C: NDArray
) -> list[tuple[NDArray[np.float64], NDArray[np.float64]]]:
    """``C (zI - Phi)^-1 Gamma`` as a sum of real first- and second-order sections ``(b, a)``.

    Partial fractions over the eigenvalues ``lam_i`` of Phi (distinct, inside the unit circle)
    with residues ``r_i = (C V)_i (V^-1 Gamma)_i``: a real pole gives ``r z^-1 / (1 - lam z^-1)``;
    a complex pair ``(lam, conj lam)`` gives ``(2 Re r z^-1 - 2 Re(r conj lam) z^-2) /
    (1 - 2 Re lam z^-1 + |lam|^2 z^-2)``.  The numerators start with a zero: the state filter
    has no feedthrough, ``y[n]`` depends on ``u[n - 1]`` and before.
    """
    lam, V = np.linalg.eig(Phi)
    res = (C[0] @ V) * np.linalg.solve(V, Gamma[:, 0].astype(complex))
    out = []
    done: set[int] = set()
    for i in range(lam.size):
        if i in done:
            continue
        if lam[i].imag != 0.0:  # a complex pair: fold in the partner nearest the conjugate
            partner = [j for j in range(lam.size) if j not in done and j != i]
            j = min(partner, key=lambda j: abs(lam[j] - np.conj(lam[i])))
            done.add(j)
            b = [0.0, 2.0 * res[i].real, -2.0 * (res[i] * np.conj(lam[i])).real]
            a = [1.0, -2.0 * lam[i].real, abs(lam[i]) ** 2]
        else:
            b, a = [0.0, res[i].real], [1.0, -lam[i].real]
        out.append((np.array(b), np.array(a)))
        done.add(i)
    return out


def state_filter(Phi: NDArray, Gamma: NDArray, C: NDArray, u: NDArray) -> NDArray[np.float64]:
    """``y[n] = C x[n]``, ``x[n+1] = Phi x[n] + Gamma u[n]``, ``x[0] = 0``, over the last axis.

    The sum of the real sections of :func:`real_sections`, each a real-coefficient ``lfilter``
    (a C loop in float64); exact up to round-off (1e-11 relative against the state recursion
    for the benchmark's lightly damped filters at Tsc: tests/test_ieej_ds.py).
    """
    return filter_sections(real_sections(Phi, Gamma, C), u)


def filter_sections(
    sections: Sequence[tuple[NDArray, NDArray]], u: NDArray
) -> NDArray[np.float64]:
    """The sum of the sections ``(b, a)`` applied to ``u`` over its last axis."""
    y = lfilter(sections[0][0], sections[0][1], u, axis=-1)
    for b, a in sections[1:]:
        y += lfilter(b, a, u, axis=-1)
    return np.ascontiguousarray(y, dtype=np.float64)


@cache
def _default_rro() -> tuple[float, ...]:
    text = files(__package__).joinpath("data/rro.csv").read_text()
    return tuple(float(v) for v in text.splitlines() if v.strip() and not v.startswith("#"))


#: Largest |value| of an RRO file [units of 0.5e-10 m]: 5 um, tens of tracks (the benchmark's
#: file peaks at 29 units, 1.46 nm).
MAX_RRO_UNITS = 1.0e5
#: Largest RRO file read [bytes] (420 numbers take about 8 KiB).
MAX_RRO_BYTES = 2**20


def rro_values(file: str | None, sectors: int, source: str | None = None,
               key: str = "rro.file") -> NDArray[np.float64]:
    """dRRO of one revolution [m]: ``rro.csv`` (or ``file``) times 0.5e-10.

    ``file`` is read through :func:`hddbench.user_files.read_user_text` (a regular file of at
    most :data:`MAX_RRO_BYTES`), one number a line (``#`` lines are comments), each finite and
    at most :data:`MAX_RRO_UNITS` in magnitude (:func:`hddbench.user_files.check_values`).

    Raises
    ------
    ConfigError
        Naming ``source`` (the file that holds ``key``): the RRO file is missing, not a regular
        file, too large, not numbers, out of range, or has another number of values than
        sectors.
    """
    if file is None:
        vals = np.asarray(_default_rro())
        where = "the benchmark's rro.csv"
    else:
        text = read_user_text(Path(file), MAX_RRO_BYTES, source, key, "RRO file")
        name = Path(file).name
        numbers = []
        for line_no, line in enumerate(text.splitlines(), 1):
            body = line.strip()
            if not body or body.startswith("#"):
                continue
            try:
                numbers.append(float(body))
            except ValueError:
                raise ConfigError(f"RRO file {name}, line {line_no}: {cut(body, quote=True)} is "
                                  "not a number (one number a line)", source, key) from None
        vals = np.asarray(numbers, dtype=np.float64)
        check_values(vals, MAX_RRO_UNITS, what=f"RRO file {name}", source=source, key=key,
                     unit="(units of 0.5e-10 m)", axes=("value",))
        where = f"RRO file {name}"
    if vals.size != sectors:
        raise ConfigError(
            f"{where} has {vals.size} values but the drive has {sectors} sectors (one value per "
            "sector is needed)", source, key,
        )
    return vals * RRO_SCALE_M


@dataclass(frozen=True)
class IeejDisturbances:
    """The IEEJ disturbances of S seeds on the fast grid.

    Attributes
    ----------
    df : ndarray (S, n_fast)
        Rotational vibration at the VCM input [VCM input unit], one value per fast step.
    dp : ndarray (S, n_fast)
        Fan-induced vibration at the head [m], one value per fast step.
    rro : ndarray (sectors,)
        dRRO of one revolution [m]; controller sample k uses entry ``k mod sectors``.
    seeds : tuple of int
    mode : str
    """

    df: NDArray[np.float64]
    dp: NDArray[np.float64]
    rro: NDArray[np.float64]
    seeds: tuple[int, ...]
    mode: str

    @property
    def n_seeds(self) -> int:
        """S."""
        return int(self.df.shape[0])

    def loop_inputs(self, n_periods: int) -> NDArray[np.float64]:
        """``w = [sensor, r, torque_1..20, dg_1..20]`` (S, N, 42) of the lifted loop.

        The sensor channel is ``-dRRO`` (``PES = y + s = -e``), ``r = 0``, the torque channels
        are ``df`` of the period's 20 fast steps, the grid channels ``dp`` (loop.py).
        """
        S, g = self.n_seeds, FAST_STEPS
        need = n_periods * g
        if self.df.shape[1] < need:
            raise ValueError(f"{self.df.shape[1]} fast steps drawn, {need} needed")
        w = np.zeros((S, n_periods, 2 + 2 * g))
        w[:, :, 0] = -np.resize(self.rro, n_periods)[None, :]
        w[:, :, 2 : 2 + g] = self.df[:, :need].reshape(S, n_periods, g)
        w[:, :, 2 + g :] = self.dp[:, :need].reshape(S, n_periods, g)
        return w

    def only(self, source: str) -> IeejDisturbances:
        """A copy with every source but ``source`` (:data:`IEEJ_SOURCES`) set to zero."""
        keep = {
            "df": self.df if source == "rotational_vibration" else np.zeros_like(self.df),
            "dp": self.dp if source == "fan" else np.zeros_like(self.dp),
            "rro": self.rro if source == "rro" else np.zeros_like(self.rro),
        }
        return IeejDisturbances(keep["df"], keep["dp"], keep["rro"], self.seeds, self.mode)


def generate(
    cfg: IeejDisturbanceConfig, n_fast: int, seeds: Sequence[int], source: str | None = None
) -> IeejDisturbances:
    """Draw the sources for each seed (module docstring).

    Parameters
    ----------
    cfg : IeejDisturbanceConfig
    n_fast : int
        Fast steps to draw (each sequence is the first ``n_fast`` of its stream).
    seeds : sequence of int
        Run seeds (``port`` mode: exactly one; its value does not matter, the legacy seeds are
        1..14).
    source : str, optional
        The config file, for error messages.

    Raises
    ------
    ConfigError
        More than one seed in ``port`` mode; a bad RRO file.
    """
    seeds = tuple(int(s) for s in seeds)
    if cfg.mode == "port" and len(seeds) != 1:
        raise ConfigError(
            f"port mode replays the port's one legacy-seed recipe: use seeds: 1 (got {len(seeds)})"
            " or mode: seeded for several seeds", source, "mode",
        )
    rro = rro_values(cfg.rro.file, IEEJ_TIMING.sectors, source)  # a bad file fails first
    rro = rro * (cfg.rro.scale if cfg.rro.enabled else 0.0)
    with threadpool_limits(limits=1, user_api="blas"):  # tiny expm/eig: one BLAS thread is
        Pf, Gf, Cf, Df = rv_filter()  # fastest (many threads cost 50x on these 3x3 matrices)
        rv_sections = real_sections(Pf, Gf, Cf)
        fan_sections = [real_sections(*f) for f in fan_filters()]
    df = np.zeros((len(seeds), n_fast))
    dp = np.zeros((len(seeds), n_fast))
    rv_on = cfg.rotational_vibration.enabled and cfg.rotational_vibration.scale != 0.0
    fan_on = cfg.fan.enabled and cfg.fan.scale != 0.0
    for i, s in enumerate(seeds):

        def stream(k: int, seed: int = s) -> NDArray[np.float64]:
            """Sequence u_k drawn and filtered (k = 1: RV filter, k >= 2: fan filter k - 1)."""
            u = _uniform(cfg.mode, k, n_fast, seed)
            if k == 1:
                d = filter_sections(rv_sections, u)
                return d + Df * u if cfg.feedthrough else d
            return filter_sections(fan_sections[k - 2], u)

        ks = ([1] if rv_on else []) + (list(range(2, 15)) if fan_on else [])
        # the 14 streams are independent: drawn and filtered in threads (numpy and scipy release
        # the GIL there), summed in a fixed order, so the bits never depend on the threads
        with ThreadPoolExecutor(max(1, min(len(ks), os.cpu_count() or 1))) as pool:
            out: dict[int, NDArray[np.float64]] = dict(
                zip(ks, pool.map(stream, ks), strict=True)
            )
        if rv_on:
            df[i] = out[1] * cfg.rotational_vibration.scale
        if fan_on:
            acc = np.zeros(n_fast)
            for k in range(2, 15):
                acc += out[k]
            dp[i] = acc * cfg.fan.scale
    return IeejDisturbances(df, dp, rro, seeds, cfg.mode)
