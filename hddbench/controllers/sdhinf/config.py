"""``SdhinfConfig``: the YAML keys of the sampled-data H-infinity designer (kind ``sdhinf``).

Defaults are the paper's design parameters (Ohno & Hara section III.D, SDHINF.md section 6)
for the interconnection of :mod:`.generalised_plant`; ``eps`` and ``sensor_noise`` are ours
(SDHINF.md sections 1 and 3).
"""

from __future__ import annotations

import math
from typing import Any, Literal

from pydantic import (
    BaseModel,
    ConfigDict,
    Field,
    SerializerFunctionWrapHandler,
    field_validator,
    model_serializer,
    model_validator,
)

from ...limits import cells_problem, segments_problem
from .generalised_plant import WeightParameters
from .holds import parse_implementation

__all__ = ["SdhinfConfig", "WtSection", "DesignModel", "HoldBasis", "STANDARD_IMPLEMENTATIONS"]

#: Implementations tabulated in every design's ``info["implementations"]``.
STANDARD_IMPLEMENTATIONS = ("ghf", "uniform-2", "uniform-4", "nonuniform-4", "single-rate")


class WtSection(BaseModel):
    """An extra second-order factor of ``Wt`` [rad/s]: a resonance treated as uncertainty.

    ``(s^2 + 2 zeta_num w_num s + w_num^2) / (s^2 + 2 zeta_den w_den s + w_den^2)``.
    """

    model_config = ConfigDict(extra="forbid")
    zeta_num: float = Field(gt=0)
    omega_num: float = Field(gt=0, description="rad/s")
    zeta_den: float = Field(gt=0)
    omega_den: float = Field(gt=0, description="rad/s")


class DesignModel(BaseModel):
    """Resonance modes kept in the design model (:mod:`.design_model`).

    ``modes`` are 1-based mode numbers of the modal table of the design plant set's model 1
    (for ``nss-v1``: 1 = 90 Hz, 2 = 4100 Hz, 3 = 8200 Hz, ... as in BENCHMARK.md); ``zeta``, one
    damping ratio per listed mode, replaces the drive's values (default: keep them).
    """

    model_config = ConfigDict(extra="forbid")
    modes: list[int] = Field(min_length=1, description="1-based mode numbers")
    zeta: list[float] | None = Field(None, description="damping ratio per listed mode")

    @model_validator(mode="after")
    def _consistent(self) -> DesignModel:
        if len(set(self.modes)) != len(self.modes):
            raise ValueError(f"modes must not repeat, got {self.modes}")
        if any(m < 1 for m in self.modes):
            raise ValueError(f"modes are 1-based mode numbers (>= 1), got {self.modes}")
        if self.zeta is not None:
            if len(self.zeta) != len(self.modes):
                raise ValueError(
                    f"zeta needs one damping ratio per mode: {len(self.modes)} modes, "
                    f"{len(self.zeta)} values"
                )
            if any(not (z > 0 and math.isfinite(z)) for z in self.zeta):
                raise ValueError(f"damping ratios must be finite and > 0, got {self.zeta}")
        return self


class HoldBasis(BaseModel):
    """A finite-dimensional generalized hold ``H(t) = Cc e^{Dc t} Bc`` (:mod:`.finite_hold`).

    ``kind``: ``polynomial`` (degree < ``order``), ``adjoint`` / ``hamiltonian`` (built from
    the generalised plant; ``order`` keeps that many leading functions, default all) or
    ``matrix`` (``dc`` [1/Ts, time normalised to Ts] and ``cc`` given).
    """

    model_config = ConfigDict(extra="forbid")
    kind: Literal["polynomial", "adjoint", "hamiltonian", "matrix"]
    order: int | None = Field(None, ge=1, le=64, description="n_h (polynomial: required)")
    dc: list[list[float]] | None = Field(None, description="Dc, n_h x n_h [1/Ts] (matrix)")
    cc: list[float] | None = Field(None, description="Cc, n_h values (matrix)")

    @model_validator(mode="after")
    def _complete(self) -> HoldBasis:
        if self.kind == "polynomial" and self.order is None:
            raise ValueError("a polynomial hold basis needs its order (the number of functions)")
        if self.kind == "matrix" and (self.dc is None or self.cc is None):
            raise ValueError("a matrix hold basis needs dc (n_h x n_h) and cc (n_h values)")
        if self.kind != "matrix" and (self.dc is not None or self.cc is not None):
            raise ValueError(f"dc and cc belong to a matrix hold basis, not to '{self.kind}'")
        return self


class SdhinfConfig(BaseModel):
    """Sampled-data H-infinity servo with a generalized hold (Ohno & Hara; SDHINF.md)."""

    model_config = ConfigDict(extra="forbid")

    kind: Literal["sdhinf"] = "sdhinf"
    name: str = "sdhinf"
    description: str = ""
    design_plant: str | None = Field(
        None, description="plant set whose nominal model is designed on (default: the given set)"
    )
    design_model: DesignModel | None = Field(
        None, description="resonance modes in the design model (default: the set's nominal Pn)"
    )
    # W = Qe / (s + eps) + beta / (s + alpha), eq. (3)
    qe: float = Field(638.0, gt=0, description="servo integrator gain Qe [1/s]")
    eps: float | None = Field(
        None, gt=0, description="servo weight pole eps [rad/s]; default 3e-3 / Ts"
    )
    alpha: float = Field(2 * math.pi * 1e4, gt=0, description="Ws pole [rad/s]")
    beta: float = Field(1e4, ge=0, description="Ws gain [1/s]")
    # Wt, eq. (4)
    zeta1: float = Field(0.4, gt=0)
    omega1: float = Field(2 * math.pi * 4000, gt=0, description="Wt numerator frequency [rad/s]")
    zeta2: float = Field(0.05, gt=0)
    omega2: float = Field(2 * math.pi * 4800, gt=0, description="Wt denominator frequency [rad/s]")
    k3: float = Field(2.52e4, gt=0, description="Wt lag gain [rad/s]")
    omega3: float = Field(2.5e4, gt=0, description="Wt lag pole [rad/s]")
    wt_sections: list[WtSection] = Field(default_factory=list)
    # scalar knobs
    eta: float = Field(1.0, gt=0, description="weight of z1 = eta u (uncertainty and effort)")
    g: float = Field(0.316, ge=0, description="output-disturbance scale (w2 through g W)")
    d: float = Field(80.0, gt=0, description="torque-disturbance divisor (w3 / d at the input)")
    sensor_noise: float = Field(0.1, gt=0, description="discrete measurement noise sigma [track]")
    # readings of the paper's Fig. 2 that it leaves open (defaults: the interconnection of
    # .generalised_plant; the Ohno-Hara study varies them)
    uncertainty_channel: Literal["control", "plant-input"] = Field(
        "control", description="z1 = eta u, or z1 = eta Wt u_p with w1 at the plant input"
    )
    effort: float = Field(0.0, ge=0, description="extra control penalty z3 = effort u")
    delay: float | None = Field(
        None, ge=0, description="design-model input delay [s] (default: the design model's)"
    )
    integrator: Literal["eps-shift", "accumulator"] = Field(
        "eps-shift", description="servo integrator: Qe/(s + eps) in W, or a lifted accumulator"
    )
    integrator_noise: float = Field(
        1e-3, gt=0, description="accumulator measurement noise (integrator: accumulator)"
    )
    delay_position: Literal["after-hold", "before-hold"] = Field(
        "after-hold", description="actuator delay, or computation delay (penalties see it)"
    )
    # lifting and synthesis
    cells: int = Field(32, ge=1, description="Nf hold/w cells per period (at most 128)")
    hold_basis: HoldBasis | None = Field(
        None, description="finite-dimensional hold H(t) = Cc e^{Dc t} Bc (default: free on the "
        "Nf cells)"
    )
    gamma_factor: float = Field(1.02, ge=1.0, description="design gamma / gamma_opt")
    gamma_rtol: float = Field(1e-4, gt=0, lt=0.1, description="bisection tolerance (relative)")
    minreal_tol: float = Field(
        1e-7, gt=0, lt=1e-2, description="rank tolerance of the minimal realisation (relative)"
    )
    # implementation
    implementation: str = Field("ghf", description="ghf, single-rate, uniform-<r>, nonuniform-<r>")
    direct: bool = Field(False, description="return the direct design at the implementation's hold")
    sqp_objective: Literal["J", "sigma"] = Field(
        "J", description="non-uniform fit: eq. (6) J, or sigma_max(M - Btilde Hc)"
    )
    min_segment: float = Field(0.05, gt=0, lt=1, description="shortest segment [Ts]")
    table: bool = Field(True, description="tabulate every standard implementation in info")

    @model_serializer(mode="wrap")
    def _without_default_hold(self, handler: SerializerFunctionWrapHandler) -> dict[str, Any]:
        """The dump of a config without ``hold_basis`` is the one from before the key existed
        (config hashes of existing experiments unchanged)."""
        data: dict[str, Any] = handler(self)
        if data.get("hold_basis") is None:
            data.pop("hold_basis", None)
        return data

    @field_validator("cells")
    @classmethod
    def _cells_within_limit(cls, value: int) -> int:
        problem = cells_problem(value)
        if problem is not None:
            raise ValueError(problem)
        return value

    @field_validator("implementation")
    @classmethod
    def _known_implementation(cls, value: str) -> str:
        kind, r = parse_implementation(value, 1)
        problem = segments_problem(r, f"implementation {value}: hold segments")
        if problem is not None:  # before any synthesis
            raise ValueError(problem)
        return value

    @model_validator(mode="after")
    def _segments_fit(self) -> SdhinfConfig:
        kind, r = parse_implementation(self.implementation, self.cells)
        if kind == "nonuniform" and r * self.min_segment > 1.0 + 1e-12:
            raise ValueError(
                f"implementation {self.implementation}: {r} segments of at least min_segment = "
                f"{self.min_segment:g} Ts take {r * self.min_segment:g} Ts, more than one period"
                f" (use at most {int(1.0 / self.min_segment + 1e-9)} segments or a smaller "
                "min_segment)"
            )
        return self

    def weights(self, sample_time: float) -> WeightParameters:
        """The weights for a controller at Ts = ``sample_time`` [s]."""
        sections = ((self.zeta1, self.omega1, self.zeta2, self.omega2),) + tuple(
            (s.zeta_num, s.omega_num, s.zeta_den, s.omega_den) for s in self.wt_sections
        )
        return WeightParameters(
            qe=self.qe,
            eps=self.eps if self.eps is not None else 3e-3 / sample_time,
            alpha=self.alpha,
            beta=self.beta,
            sections=sections,
            k3=self.k3,
            omega3=self.omega3,
            eta=self.eta,
            g=self.g,
            d=self.d,
            sensor_noise=self.sensor_noise,
            uncertainty_channel=self.uncertainty_channel,
            effort=self.effort,
            delay_before_hold=self.delay_position == "before-hold",
            integrator=self.integrator,
        )
