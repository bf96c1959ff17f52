"""The port's loop as IEEJ_DUAL_STAGE.md section 6 orders it, one fast step (Ts/20) at a time.

A reference, deliberately written without hddbench's lifted loop, plant or disturbance code:
each block discretised on its own at ``Tsc = Ts / 20`` from the spec's tables (section 2.1
realisation, exact ZOH), the RV filter and the 13 fan filters stepped alongside, the legacy
``RandomState(k).rand`` inputs (section 5.1), Cd every 20 fast steps on the error
``e = RRO - yc`` and Fm every 10 (section 6).  Slow by design (numpy mat-vecs in a Python
loop): the tests check the engine against it, and ``benchmarks/bench_ieej.py`` times it as the
per-sample baseline.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from importlib.resources import files
from typing import Any

import numpy as np
import yaml
from numpy.typing import NDArray

__all__ = ["Section6Loop", "section6_loop"]

#: Fan-induced vibration modes (section 5.3): amplitude, frequency [Hz], damping.
FAN_MODES = (
    (0.6, 2200, 0.008), (0.3, 2937, 0.005), (1, 3300, 0.005), (0.5, 3545, 0.005),
    (0.3, 3980, 0.002), (1, 4220, 0.01), (1, 4380, 0.008), (0.5, 5072, 0.002),
    (2, 5370, 0.003), (15, 5850, 0.04), (10, 6660, 0.008), (1.5, 7670, 0.003),
    (2.5, 9200, 0.07),
)

Block = tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.float64]]


def _modes(f_hz: Any, kappa: Any, zeta: Any, gain: float, aw: float, az: float) -> Block:
    """Section 2.1 realisation of a modal plant (written out independently of plants.py)."""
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


def _zoh(A: NDArray, B: NDArray, C: NDArray, h: float) -> Block:
    from scipy.signal import cont2discrete

    Ad, Bd, Cd, _, _ = cont2discrete((A, B, C, np.zeros((1, 1))), h, method="zoh")
    return Ad, Bd, Cd


@dataclass
class Section6Loop:
    """One case's blocks at Tsc and its random inputs, ready to step (:meth:`run`)."""

    n_fast: int
    vcm: Block
    pzt: Block
    rv: Block
    fans: list[Block]
    controller: dict[str, list[NDArray[np.float64]]]
    rro_track: NDArray[np.float64]
    drives: list[NDArray[np.float64]] = field(repr=False)

    def run(self) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """``(yc, ycp)`` [m] at every fast step, in the port's update order (section 6)."""
        Pv, Gv, Cv = self.vcm
        Pp, Gp, Cp = self.pzt
        Pf, Gf, Cf = self.rv
        blk, u, rro = self.controller, self.drives, self.rro_track
        x = {name: np.zeros(b[0].shape[0]) for name, b in blk.items()}
        xv, xp, xf = np.zeros(Pv.shape[0]), np.zeros(Pp.shape[0]), np.zeros(Pf.shape[0])
        xfan = [np.zeros(2) for _ in self.fans]
        ud = {"vcm": 0.0, "pzt": 0.0}
        uc = {"vcm": 0.0, "pzt": 0.0}
        yc = np.zeros(self.n_fast)
        ycp = np.zeros(self.n_fast)
        for n in range(self.n_fast):
            y_p = float(Cp[0] @ xp)
            dp = sum(float(c[0] @ xi) for (_, _, c), xi in zip(self.fans, xfan, strict=True))
            yc_n = float(Cv[0] @ xv) + y_p + dp
            if n % 20 == 0:
                e = rro[(n // 20) % rro.size] - yc_n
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
            for i, (Pi, Gi, _) in enumerate(self.fans):
                xfan[i] = Pi @ xfan[i] + Gi[:, 0] * u[1 + i][n]
            yc[n], ycp[n] = yc_n, y_p
        return yc, ycp


def section6_loop(case_index: int, n_fast: int) -> Section6Loop:
    """Build case ``case_index`` (0-based, ``cases.yaml``) for ``n_fast`` fast steps.

    The spec's data files shipped with hddbench (``data/ieej_ds``): the cases, the example
    controller's Cd/Fm blocks and the RRO sequence (scaled by 0.5e-10 to metres, section 5.4).
    """
    from scipy.signal import tf2ss

    data_dir = files(__package__).joinpath("data")
    data = yaml.safe_load(data_dir.joinpath("cases.yaml").read_text())
    ctrl = yaml.safe_load(data_dir.joinpath("example_controller.yaml").read_text())
    rro = np.array([float(v) for v in data_dir.joinpath("rro.csv").read_text().splitlines()
                    if v.strip() and not v.startswith("#")]) * 0.5e-10
    case, nom = data["cases"][case_index], data["plant_nominal"]
    Tsc = 1.0 / (7200 / 60 * 420) / 20
    v, p = case["vcm"], case["pzt"]
    vcm = _zoh(*_modes(nom["vcm"]["f_hz"], nom["vcm"]["kappa"], nom["vcm"]["zeta"],
                       nom["vcm"]["Kp"], v["omega_factor"], v["zeta_factor"]), Tsc)
    Ap, Bp, Cp = _modes(nom["pzt"]["f_hz"], nom["pzt"]["kappa"], nom["pzt"]["zeta"], 1.0,
                        p["omega_factor"], p["zeta_factor"])
    pzt = _zoh(Ap, Bp / p["dc_normaliser"], Cp * p["gain_factor"], Tsc)
    tau = 2 * math.pi
    num = np.convolve([3e-10, 3e-10 * tau * 50], [1.0, 2 * 20 * (tau * 2000), (tau * 2000) ** 2])
    den = np.convolve([1.0, tau * 3], [1.0, 2 * 0.1 * (tau * 250), (tau * 250) ** 2])
    Af, Bf, Cf, _ = tf2ss(num, den)
    rv = _zoh(Af, Bf, Cf, Tsc)
    fans = []
    for a, f, z in FAN_MODES:
        A = np.array([[-2 * z * f * 2 * math.pi, -((f * 2 * math.pi) ** 2)], [1.0, 0.0]])
        fans.append(_zoh(A, np.array([[1.0], [0.0]]), np.array([[0.0, a]]), Tsc))
    drives = [np.random.RandomState(k).rand(n_fast, 1)[:, 0] - 0.5 for k in range(1, 15)]
    blocks = {name: [np.array(ctrl[name][k], float) for k in "ABCD"]
              for name in ("Cd_vcm", "Cd_pzt", "Fm_vcm", "Fm_pzt")}
    return Section6Loop(n_fast, vcm, pzt, rv, fans, blocks, rro, drives)
