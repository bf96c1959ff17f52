"""Which unstated assumption reproduces Ohno & Hara's hold (their Fig. 6 and section IV.B)?

One row per variant of ``configs/controllers/sdhinf-ohno-hara.yaml``, each changing ONE
assumption the paper leaves open (issue 15), designed through the ordinary designer
(:func:`hddbench.controllers.sdhinf.design`, so a row is exactly what a config with that key
would give). Columns:

* ``order``: controller order after the minimal realisation (sb10dd's order in brackets);
  ``rank H``: the number of independent waveforms in H(t) (the paper: H(t) in R^{1x6});
* ``gamma_opt``: of the GHF design (Nf cells);
* ``flat``: ``max_{t < 0.7 Ts} ||Hp(t) - Hp(0)|| / max_t ||Hp(t)||`` with ``Hp`` the principal
  hold (:mod:`hddbench.controllers.sdhinf.coordinates`; realisation-free: the RMS change of the
  control within the period relative to its RMS size; the paper's Fig. 6: close to 0);
* ``split``: the optimal non-uniform 4-split by the config's SQP objective (the paper's J of
  eq. (6)), ``T_i >= 0.05 Ts`` (the paper: 0.74 / 0.16 / 0.05 / 0.05);
* ``sig_nu``, ``sig_u``: ``sigma_max(M - Btilde Hc)`` (eqs. (7)-(10), principal coordinates)
  for that split and for the uniform one, and ``ratio`` (the paper: 0.080 / 0.367 = 0.22).

A variant the designer cannot solve is a row with the designer's reason. The last block
(``FINITE_HOLD``, issue 26) designs over a finite-dimensional hold ``H(t) = Cc e^{Dc t} Bc``
(``hold_basis``, :mod:`hddbench.controllers.sdhinf.finite_hold`); there ``order`` is the
controller's (its outputs are the hold's coordinates).

Run: ``python benchmarks/study_ohno_hara.py`` (add ``--markdown`` for a README table,
``--rows finite-hold`` for the finite-dimensional hold's rows only).
Why a script and not ``hddbench design --study``: the study is a research question about one
paper, not a user workflow; every variant is a designer key, so a user who wants one row as a
controller writes that key into a config and runs ``hddbench design`` on it.
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path
from typing import Any

import numpy as np
import yaml

from hddbench.controllers.sdhinf import SdhinfConfig, design
from hddbench.controllers.sdhinf.design import _observable_coordinates
from hddbench.controllers.sdhinf.holds import HoldQuality
from hddbench.core.lifting import uniform_boundaries
from hddbench.errors import DesignError
from hddbench.problems.nss_common.plants import load_plant_set

CONFIG = Path(__file__).resolve().parents[1] / "configs" / "controllers" / "sdhinf-ohno-hara.yaml"

#: The reading the designer had before this study (z1 = eta u, no effort term): the
#: first block varies one assumption at a time from it.
ORIGINAL = {"uncertainty_channel": "control", "effort": 0.0}

#: (label, keys changed from the paper config). One assumption per row.
VARIANTS: list[tuple[str, dict[str, Any]]] = [
    ("original reading (z1 = eta u, 20 us, sigma 0.1)", dict(ORIGINAL)),
    ("sensor_noise 0.1", {**ORIGINAL, "sensor_noise": 0.1}),
    ("sensor_noise 0.01", {**ORIGINAL, "sensor_noise": 0.01}),
    ("sensor_noise 0.001", {**ORIGINAL, "sensor_noise": 0.001}),
    ("sensor_noise 1e-4", {**ORIGINAL, "sensor_noise": 1e-4}),
    ("delay 0 us", {**ORIGINAL, "delay": 0.0}),
    ("delay 10 us", {**ORIGINAL, "delay": 10e-6}),
    ("delay 20 us", {**ORIGINAL, "delay": 20e-6}),
    ("delay 30 us", {**ORIGINAL, "delay": 30e-6}),
    ("delay 20 us before the hold", {**ORIGINAL, "delay": 20e-6, "delay_position": "before-hold"}),
    ("eps Ts 3e-4", {**ORIGINAL, "eps": 3.0}),
    ("eps Ts 3e-3", {**ORIGINAL, "eps": 30.0}),
    ("eps Ts 3e-2", {**ORIGINAL, "eps": 300.0}),
    ("integrator: accumulator (z_q = Qe Ts q)", {**ORIGINAL, "integrator": "accumulator"}),
    ("integrator: accumulator, q noise 1e-2", {**ORIGINAL, "integrator": "accumulator",
                                              "integrator_noise": 1e-2}),
    ("uncertainty z1 = eta Wt u_p, effort 1", {**ORIGINAL, "uncertainty_channel": "plant-input",
                                               "effort": 1.0}),
    ("uncertainty z1 = eta Wt u_p, effort 0.1", {**ORIGINAL, "uncertainty_channel": "plant-input",
                                                 "effort": 0.1}),
    ("uncertainty z1 = eta Wt u_p, effort 0.01", {**ORIGINAL, "uncertainty_channel": "plant-input",
                                                  "effort": 0.01}),
    ("uncertainty z1 = eta Wt u_p, no effort", {**ORIGINAL, "uncertainty_channel": "plant-input"}),
    ("cells 16", {**ORIGINAL, "cells": 16}),
    ("cells 64", {**ORIGINAL, "cells": 64}),
    ("gamma_factor 1.2", {**ORIGINAL, "gamma_factor": 1.2}),
]

#: The same one-at-a-time changes around the closest reading (the uncertainty through Wt at
#: the plant input, effort 0.01): does a second assumption move H(t) towards Fig. 6?
_WT = {"uncertainty_channel": "plant-input", "effort": 0.01}
VARIANTS += [
    ("paper config as shipped (Wt u_p, effort 0.01)", {}),
    ("Wt u_p, effort 0.01: delay 0 us", {**_WT, "delay": 0.0}),
    ("Wt u_p, effort 0.01: delay 10 us", {**_WT, "delay": 10e-6}),
    ("Wt u_p, effort 0.01: delay 30 us", {**_WT, "delay": 30e-6}),
    ("Wt u_p, effort 0.01: sensor_noise 0.01", {**_WT, "sensor_noise": 0.01}),
    ("Wt u_p, effort 0.01: sensor_noise 0.001", {**_WT, "sensor_noise": 0.001}),
    ("Wt u_p, effort 0.01: eps Ts 3e-2", {**_WT, "eps": 300.0}),
    ("Wt u_p, effort 0.01: accumulator", {**_WT, "integrator": "accumulator"}),
    ("Wt u_p, effort 0.01: eta 0.3", {**_WT, "eta": 0.3}),
    ("Wt u_p, effort 0.01: eta 3", {**_WT, "eta": 3.0}),
]


#: The finite-dimensional hold H(t) = Cc e^{Dc t} Bc (the paper's eq. (7); issue 26): the
#: synthesis over the span of n_h functions instead of free values on the 32 cells, on the
#: shipped paper config. Does Fig. 6's shape (flat to 0.7 Ts) or the 0.74/0.16/0.05/0.05
#: split emerge for some basis and order?
FINITE_HOLD: list[tuple[str, dict[str, Any]]] = [
    ("free hold on 32 cells (as shipped)", {}),
    *[(f"polynomial basis, n_h = {n}", {"hold_basis": {"kind": "polynomial", "order": n}})
      for n in (1, 2, 3, 4, 6)],
    ("adjoint basis B2' e^{A'(1-t)} (n_h = 7)", {"hold_basis": {"kind": "adjoint"}}),
    ("adjoint basis, 3 leading functions", {"hold_basis": {"kind": "adjoint", "order": 3}}),
    ("LQ Hamiltonian basis (n_h = 14)", {"hold_basis": {"kind": "hamiltonian"}}),
    ("LQ Hamiltonian basis, 6 leading functions",
     {"hold_basis": {"kind": "hamiltonian", "order": 6}}),
    ("LQ Hamiltonian basis, 4 leading functions",
     {"hold_basis": {"kind": "hamiltonian", "order": 4}}),
    ("LQ Hamiltonian basis, z1 = eta u (original reading)",
     {**ORIGINAL, "effort": 0.0, "hold_basis": {"kind": "hamiltonian"}}),
    ("LQ Hamiltonian basis, effort 0.001",
     {"effort": 0.001, "hold_basis": {"kind": "hamiltonian"}}),
    ("LQ Hamiltonian basis, effort 0.1", {"effort": 0.1, "hold_basis": {"kind": "hamiltonian"}}),
    ("flat-then-rise basis 1, e^{10 t} (n_h = 2)",
     {"hold_basis": {"kind": "matrix", "dc": [[0.0, 0.0], [0.0, 10.0]], "cc": [1.0, 1.0]}}),
    ("flat-then-rise basis 1, t, e^{20 t} (n_h = 3)",
     {"hold_basis": {"kind": "matrix", "dc": [[0.0, 1.0, 0.0], [0.0, 0.0, 0.0],
                                              [0.0, 0.0, 20.0]], "cc": [1.0, 0.0, 1.0]}}),
]


def paper_config() -> dict[str, Any]:
    """The paper config's controller keys (without the experiment-level ``plant``)."""
    raw = yaml.safe_load(CONFIG.read_text())
    raw.pop("plant", None)
    return raw


def study_row(base: dict[str, Any], changes: dict[str, Any]) -> dict[str, Any]:
    """Design one variant; its figures, or ``error`` with the designer's reason."""
    plants = load_plant_set("double-integrator")
    keys = {**base, **changes, "implementation": "nonuniform-4", "table": False}
    cfg = SdhinfConfig(**keys)
    t0 = time.perf_counter()
    try:
        ctrl = design(cfg, plants)
    except DesignError as exc:
        return {"error": str(exc), "seconds": time.perf_counter() - t0}
    info = ctrl.info
    Hp = np.asarray(info["hold_function"])
    Ts = plants.timing.sample_time
    Ap, Bp = _observable_coordinates(plants.nominal, Ts)
    quality = HoldQuality(Ap, Bp, Ts, Hp, uniform_boundaries(cfg.cells))
    split = info["implementations"]["nonuniform-4"]["segments"]
    sig_nu = quality.sigma_max(split)
    sig_u = quality.sigma_max([0.25] * 4)
    return {
        "order": info["controller_order"],
        "order_full": info["controller_order_full"],
        "rank": Hp.shape[1],
        "gamma_opt": info["gamma_opt"],
        "flat": info["hold_flatness"],
        "split": split,
        "sig_nu": sig_nu,
        "sig_u": sig_u,
        "ratio": sig_nu / sig_u if sig_u > 0 else float("nan"),
        "seconds": time.perf_counter() - t0,
    }


def _format(label: str, row: dict[str, Any], markdown: bool) -> str:
    if "error" in row:
        cells = [label, f"cannot be designed: {row['error']}"]
        return ("| " + " | ".join(cells) + " |" + " |" * 7) if markdown else (
            f"{label:42s} cannot be designed: {row['error']}")
    split = "/".join(f"{t:.2f}" for t in row["split"])
    cells = [
        label,
        f"{row['order']} ({row['order_full']})",
        str(row["rank"]),
        f"{row['gamma_opt']:.4f}",
        f"{row['flat']:.3f}",
        split,
        f"{row['sig_nu']:.4g}",
        f"{row['sig_u']:.4g}",
        f"{row['ratio']:.3f}",
    ]
    if markdown:
        return "| " + " | ".join(cells) + " |"
    return (f"{cells[0]:42s} {cells[1]:>8s} {cells[2]:>4s} {cells[3]:>8s} {cells[4]:>6s} "
            f"{cells[5]:>20s} {cells[6]:>9s} {cells[7]:>9s} {cells[8]:>6s}")


HEADER = ["variant", "order (sb10dd)", "rank H", "gamma_opt", "flat", "4-split [Ts]",
          "sigma nu", "sigma u", "ratio"]


def main(argv: list[str] | None = None) -> int:
    """Print the study table (one row per variant) and the total time."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--markdown", action="store_true", help="print a Markdown table")
    parser.add_argument("--rows", choices=("all", "assumptions", "finite-hold"), default="all",
                        help="the one-assumption rows, the finite-dimensional hold rows, or both")
    args = parser.parse_args(argv)
    rows = {"all": VARIANTS + FINITE_HOLD, "assumptions": VARIANTS,
            "finite-hold": FINITE_HOLD}[args.rows]
    base = paper_config()
    start = time.perf_counter()
    if args.markdown:
        print("| " + " | ".join(HEADER) + " |")
        print("|" + " --- |" * len(HEADER))
    else:
        print(f"{HEADER[0]:42s} {HEADER[1]:>8s} {HEADER[2]:>4s} {HEADER[3]:>8s} {HEADER[4]:>6s} "
              f"{HEADER[5]:>20s} {HEADER[6]:>9s} {HEADER[7]:>9s} {HEADER[8]:>6s}")
    print(_format("paper (Ohno & Hara)", {"order": 6, "order_full": "-", "rank": 6,
                                           "gamma_opt": float("nan"), "flat": float("nan"),
                                           "split": [0.74, 0.16, 0.05, 0.05], "sig_nu": 0.080,
                                           "sig_u": 0.367, "ratio": 0.080 / 0.367},
                  args.markdown), flush=True)
    for label, changes in rows:
        print(_format(label, study_row(base, changes), args.markdown), flush=True)
    print(f"\n{len(rows)} variants in {time.perf_counter() - start:.1f} s "
          "(shared 2-core machine)", file=sys.stderr)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
