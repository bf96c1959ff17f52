"""The one controller type: a discrete state space at Ts plus a hold schedule per actuator.

A controller reads the error ``e[k] = -PES[k]`` at ``t = k Ts`` and holds its output piecewise
constant on ``r`` segments of the period (fractions ``T_1..T_r`` of Ts summing to 1):

    x[k+1]   = A x[k] + B e[k]
    u_i[k]   = C[i] x[k] + D[i] e[k]     on  [k Ts + t_{i-1}, k Ts + t_i),  i = 1..r

Single-rate ZOH (r = 1), the benchmark's 2x notch stage, uniform r-times multirate, non-uniform
segments (Ohno & Hara eq. (5)) and a fine generalized hold (their eq. (2) with H(t) piecewise
constant) are all this type; designers only differ in how they fill it.

A multi-actuator controller (a dual-stage VCM + PZT loop) has one output per actuator, each
with its own hold schedule: the rows of ``C`` and ``D`` are the hold segments of the first
actuator, then those of the second, and so on (:meth:`Controller.stack`).  A single-actuator
controller is the one-actuator case (``actuators = ("vcm",)``).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ..errors import ConfigError
from ..limits import order_problem, rate_problem, segments_problem
from ..user_files import real_array

__all__ = ["HoldSchedule", "Controller", "tf_to_ss"]

_SUM_TOL = 1e-9


@dataclass(frozen=True)
class HoldSchedule:
    """Segment lengths of one period as fractions of Ts (each > 0, summing to 1)."""

    segments: tuple[float, ...]

    def __post_init__(self) -> None:
        seg = tuple(float(s) for s in self.segments)
        if not seg:
            raise ConfigError("a hold schedule needs at least one segment")
        too_many = segments_problem(len(seg))
        if too_many is not None:
            raise ConfigError(too_many)
        if not all(np.isfinite(seg)):
            raise ConfigError(f"hold segments must be finite fractions of Ts, got {list(seg)}")
        if any(s <= 0.0 for s in seg):
            raise ConfigError(f"hold segments must be > 0 (fractions of Ts), got {list(seg)}")
        total = sum(seg)
        if abs(total - 1.0) > _SUM_TOL:
            raise ConfigError(
                f"hold segments must sum to 1 (fractions of Ts), they sum to {total:.12g}"
            )
        object.__setattr__(self, "segments", seg)

    @classmethod
    def uniform(cls, r: int) -> HoldSchedule:
        """``r`` equal segments (uniform r-times input multirate; r = 1 is single-rate ZOH)."""
        return cls(tuple([1.0 / r] * r))

    @property
    def count(self) -> int:
        """Number of segments r."""
        return len(self.segments)

    @property
    def boundaries(self) -> NDArray[np.float64]:
        """Segment boundaries ``[0, t_1, ..., t_r = 1]`` as fractions of Ts."""
        b = np.concatenate([[0.0], np.cumsum(self.segments)])
        b[-1] = 1.0
        return b

    @property
    def is_uniform(self) -> bool:
        """True when every segment has the same length."""
        return bool(np.allclose(self.segments, self.segments[0], rtol=0, atol=1e-12))


@dataclass(frozen=True)
class Controller:
    """A discrete controller at rate ``sample_time`` with a hold schedule.

    Attributes
    ----------
    A, B, C, D : ndarray
        ``A`` (n, n), ``B`` (n, 1), ``C`` (r, n), ``D`` (r, 1); input e = -PES [track],
        output the plant-input current [A] on each hold segment.
    sample_time : float
        Ts [s].
    hold : HoldSchedule
        The r segments the output rows are held on.
    name, kind : str
        Display name and designer kind (``discrete``, ``cra-pid``, ``sdhinf`` ...).
    info : dict
        Designer-specific record (gains, gamma, ...), JSON-serialisable.
    actuators : tuple of str
        Plant input each output drives (one per actuator, matched by name).
    holds : tuple of HoldSchedule
        Hold schedule of each actuator; empty means ``(hold,)``.  ``hold`` is the first one's.
    """

    A: NDArray[np.float64]
    B: NDArray[np.float64]
    C: NDArray[np.float64]
    D: NDArray[np.float64]
    sample_time: float
    hold: HoldSchedule
    name: str = "controller"
    kind: str = "discrete"
    info: dict[str, Any] = field(default_factory=dict, compare=False)
    actuators: tuple[str, ...] = ("vcm",)
    holds: tuple[HoldSchedule, ...] = ()

    def __post_init__(self) -> None:
        holds = tuple(self.holds) or (self.hold,)
        if len(holds) != len(self.actuators):
            raise ConfigError(
                f"controller '{self.name}' has {len(self.actuators)} actuator(s) "
                f"{list(self.actuators)} but {len(holds)} hold schedule(s)"
            )
        if len(set(self.actuators)) != len(self.actuators):
            raise ConfigError(
                f"controller '{self.name}' names an actuator twice: {list(self.actuators)}"
            )
        object.__setattr__(self, "holds", holds)
        object.__setattr__(self, "hold", holds[0])
        A = np.atleast_2d(np.asarray(self.A, dtype=float))
        n = A.shape[0] if A.size else 0
        too_big = order_problem(n)
        if too_big is not None:
            raise ConfigError(too_big)
        A = A.reshape(n, n)
        B = np.asarray(self.B, dtype=float).reshape(n, 1)
        r = sum(h.count for h in holds)
        C = np.asarray(self.C, dtype=float).reshape(r, n)
        D = np.asarray(self.D, dtype=float).reshape(r, 1)
        for name, mat in (("A", A), ("B", B), ("C", C), ("D", D)):
            if not np.all(np.isfinite(mat)):
                raise ConfigError(f"controller matrix {name} has non-finite entries")
        if self.sample_time <= 0:
            raise ConfigError(f"controller sample time must be > 0 s, got {self.sample_time}")
        object.__setattr__(self, "A", A)
        object.__setattr__(self, "B", B)
        object.__setattr__(self, "C", C)
        object.__setattr__(self, "D", D)

    # ----------------------------------------------------------------------------- builders
    @classmethod
    def single_rate(
        cls,
        A: Any,
        B: Any,
        C: Any,
        D: Any,
        sample_time: float,
        name: str = "controller",
        kind: str = "discrete",
        info: dict[str, Any] | None = None,
    ) -> Controller:
        """A single-rate (ZOH at Ts) controller from its state space."""
        return cls(
            np.asarray(A, float),
            np.asarray(B, float),
            np.asarray(C, float),
            np.asarray(D, float),
            sample_time,
            HoldSchedule((1.0,)),
            name,
            kind,
            info or {},
        )

    @classmethod
    def from_transfer_function(
        cls,
        num: ArrayLike,
        den: ArrayLike,
        sample_time: float,
        name: str = "controller",
        kind: str = "discrete",
        info: dict[str, Any] | None = None,
    ) -> Controller:
        """A single-rate controller from ``num(z)/den(z)`` (highest power first)."""
        A, B, C, D = tf_to_ss(num, den)
        return cls.single_rate(A, B, C, D, sample_time, name, kind, info)

    def followed_by(self, A2: Any, B2: Any, C2: Any, D2: Any, rate_multiple: int) -> Controller:
        """This controller in series with a stage running at ``Ts / rate_multiple``.

        The stage samples this controller's held output at the start of each of its periods,
        ``v_j = u(j Ts/m)``, updates ``n_{j+1} = A2 n_j + B2 v_j`` and outputs
        the output ``C2 n_j + D2 v_j`` held for Ts/m (the benchmark's sys_C2 behind sys_C1).
        The result is lifted back to Ts with ``m`` uniform output segments.
        """
        if len(self.actuators) != 1:
            raise ConfigError(
                f"followed_by works on one actuator's controller; stack the actuators after "
                f"adding each one's stage ('{self.name}' drives {list(self.actuators)})"
            )
        m = int(rate_multiple)
        if m < 1:
            raise ConfigError(
                f"rate multiple of a stage must be an integer >= 1, got {rate_multiple}"
            )
        too_fast = rate_problem(m)
        if too_fast is not None:  # before the m sub-periods are lifted
            raise ConfigError(too_fast)
        A2 = np.atleast_2d(np.asarray(A2, float))
        n2 = A2.shape[0]
        B2 = np.asarray(B2, float).reshape(n2, 1)
        C2 = np.asarray(C2, float).reshape(1, n2)
        D2 = np.asarray(D2, float).reshape(1, 1)
        n1 = self.order
        bounds = self.hold.boundaries
        # Row of C1/D1 active at the start of each sub-period j/m.
        seg_of = [int(np.searchsorted(bounds, j / m + 1e-12, side="right") - 1) for j in range(m)]
        # Stack state [x1; n]: during the period x1 is frozen (it updates once per Ts).
        # Track n_j = Pn_j n_0 + Qx_j x1 + Qe_j e as j goes 0..m.
        Pn = np.eye(n2)
        Qx = np.zeros((n2, n1))
        Qe = np.zeros((n2, 1))
        Cout = np.zeros((m, n1 + n2))
        Dout = np.zeros((m, 1))
        for j in range(m):
            i = min(seg_of[j], self.hold.count - 1)
            v_x, v_e = self.C[i : i + 1], self.D[i : i + 1]
            # output at sub-period j
            Cout[j, :n1] = (C2 @ Qx + D2 @ v_x)[0]
            Cout[j, n1:] = (C2 @ Pn)[0]
            Dout[j] = (C2 @ Qe + D2 @ v_e)[0]
            # advance n
            Pn, Qx, Qe = A2 @ Pn, A2 @ Qx + B2 @ v_x, A2 @ Qe + B2 @ v_e
        A = np.block([[self.A, np.zeros((n1, n2))], [Qx, Pn]])
        B = np.vstack([self.B, Qe])
        return Controller(
            A,
            B,
            Cout,
            Dout,
            self.sample_time,
            HoldSchedule.uniform(m),
            self.name,
            self.kind,
            dict(self.info),
            self.actuators,
        )

    @classmethod
    def stack(
        cls,
        parts: Sequence[Controller],
        actuators: Sequence[str],
        name: str = "controller",
        kind: str = "discrete",
        info: dict[str, Any] | None = None,
    ) -> Controller:
        """One controller driving several actuators from the same error: ``parts[i]`` drives
        ``actuators[i]``.

        The states are stacked block-diagonally (``A = diag(A_i)``, ``B = [B_1; B_2; ...]``),
        the output rows of each part follow each other (``C = diag(C_i)``, ``D = [D_1; ...]``)
        and each part keeps its own hold schedule.

        Raises
        ------
        ConfigError
            Parts at different sample times, a multi-actuator part, or a name count mismatch.
        """
        parts = list(parts)
        if len(parts) != len(actuators) or not parts:
            raise ConfigError(
                f"stack needs one single-actuator controller per actuator, got {len(parts)} "
                f"for {list(actuators)}"
            )
        Ts = parts[0].sample_time
        for p in parts:
            if len(p.actuators) != 1:
                raise ConfigError(f"controller '{p.name}' drives {len(p.actuators)} actuators")
            if not np.isclose(p.sample_time, Ts, rtol=1e-12, atol=0):
                raise ConfigError(
                    f"controllers '{parts[0].name}' and '{p.name}' run at different sample "
                    f"times ({Ts:.6g} s, {p.sample_time:.6g} s)"
                )
        from scipy.linalg import block_diag

        ns = [p.order for p in parts]
        rs = [p.hold.count for p in parts]
        A = block_diag(*[p.A for p in parts]) if sum(ns) else np.zeros((0, 0))
        B = np.vstack([p.B for p in parts])
        C = np.zeros((sum(rs), sum(ns)))
        r0 = n0 = 0
        for p, n, r in zip(parts, ns, rs, strict=True):
            C[r0 : r0 + r, n0 : n0 + n] = p.C
            r0, n0 = r0 + r, n0 + n
        D = np.vstack([p.D for p in parts])
        holds = tuple(p.hold for p in parts)
        return cls(A, B, C, D, Ts, holds[0], name, kind, dict(info or {}), tuple(actuators),
                   holds)

    def rows_of(self, actuator: str) -> slice:
        """Rows of ``C``/``D`` (hold segments) of one actuator."""
        i = self.actuators.index(actuator)
        start = sum(h.count for h in self.holds[:i])
        return slice(start, start + self.holds[i].count)

    @property
    def output_rows(self) -> int:
        """Total output rows (hold segments of every actuator)."""
        return int(self.C.shape[0])

    def part(self, actuator: str) -> Controller:
        """The single-actuator controller of one actuator (the same states, its rows only)."""
        rows = self.rows_of(actuator)
        return Controller(self.A, self.B, self.C[rows], self.D[rows], self.sample_time,
                          self.holds[self.actuators.index(actuator)], self.name, self.kind,
                          dict(self.info), (actuator,))

    def with_hold(self, C: Any, D: Any, hold: HoldSchedule, name: str | None = None) -> Controller:
        """Same state recursion, other output rows on another hold schedule."""
        return Controller(
            self.A,
            self.B,
            np.asarray(C, float),
            np.asarray(D, float),
            self.sample_time,
            hold,
            name or self.name,
            self.kind,
            dict(self.info),
            self.actuators,
        )

    # ----------------------------------------------------------------------------- views
    @property
    def order(self) -> int:
        """Number of controller states."""
        return int(self.A.shape[0])

    @property
    def is_single_rate(self) -> bool:
        """True when the output is one ZOH value per Ts."""
        return self.hold.count == 1

    def lifted(self) -> Any:
        """The controller as a python-control ``StateSpace`` at Ts: input e, outputs u_1..u_r."""
        import control

        return control.ss(self.A, self.B, self.C, self.D, self.sample_time)

    def to_control(self) -> Any:
        """The controller as a python-control ``StateSpace`` at Ts (input e = -PES [track]).

        A single-rate controller gives its SISO system ``(A, B, C, D, Ts)``.  A multirate one
        (r hold segments, e.g. the benchmark's Ts/2 notch stage) gives its *lifted* LTI system
        at Ts: one input, r outputs, output ``i`` is the current [A] held on segment ``i``
        (``hold.segments``); the same matrices as ``controller.mat``.

        Examples
        --------
        >>> from hddbench.controllers import Controller
        >>> c = Controller.from_transfer_function([0.5, -0.4], [1.0, -1.0], 1e-4)
        >>> c.to_control().dt
        0.0001
        """
        import control

        return control.ss(self.A, self.B, self.C, self.D, self.sample_time, name=self.name)

    def single_rate_equivalent(self) -> Any:
        """Single-rate python-control system whose output is the hold-weighted mean of the rows.

        Exact for a single-rate controller; for a multirate one it is the averaged
        implementation (Ohno & Hara's single-rate approximation).
        """
        import control

        w = np.asarray(self.hold.segments)[None, :]
        return control.ss(self.A, self.B, w @ self.C, w @ self.D, self.sample_time)

    def frequency_response(self, f_hz: Any) -> NDArray[np.complex128]:
        """Response of each output row, shape (r, len(f)), at ``z = exp(j 2 pi f Ts)``."""
        f = np.atleast_1d(np.asarray(f_hz, float))
        z = np.exp(2j * np.pi * f * self.sample_time)
        n = self.order
        out = np.empty((self.output_rows, f.size), dtype=complex)
        for k, zk in enumerate(z):
            if n:
                out[:, k] = (self.C @ np.linalg.solve(zk * np.eye(n) - self.A, self.B) + self.D)[
                    :, 0
                ]
            else:
                out[:, k] = self.D[:, 0]
        return out

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready matrices and hold schedule (per actuator when there are several)."""
        out: dict[str, Any] = {
            "name": self.name,
            "kind": self.kind,
            "sample_time": self.sample_time,
            "hold_schedule": list(self.hold.segments),
            "state_space": {
                "A": self.A.tolist(),
                "B": self.B.tolist(),
                "C": self.C.tolist(),
                "D": self.D.tolist(),
            },
        }
        if len(self.actuators) > 1:
            out["actuators"] = {
                a: {"rows": [self.rows_of(a).start, self.rows_of(a).stop],
                    "hold_schedule": list(h.segments)}
                for a, h in zip(self.actuators, self.holds, strict=True)
            }
        return out

    def to_mat_dict(self) -> dict[str, Any]:
        """Variables for ``scipy.io.savemat`` (MATLAB: ``ss(A, B, C, D, Ts)``, a row a segment)."""
        return {
            "A": self.A,
            "B": self.B,
            "C": self.C,
            "D": self.D,
            "Ts": self.sample_time,
            "hold_segments": np.asarray(self.hold.segments),
            "name": self.name,
            "kind": self.kind,
            **(
                {"actuators": np.array(self.actuators, dtype=object),
                 "actuator_rows": np.array([h.count for h in self.holds])}
                if len(self.actuators) > 1 else {}
            ),
        }


def tf_to_ss(
    num: ArrayLike, den: ArrayLike
) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.float64], NDArray[np.float64]]:
    """Controllable-canonical realisation of a proper SISO ``num/den`` (highest power first).

    Raises
    ------
    ConfigError
        When ``den`` is empty or zero-leading-only, or the transfer function is not proper.
    """
    num_a = np.trim_zeros(np.atleast_1d(real_array(num, "num")), "f")
    den_a = np.trim_zeros(np.atleast_1d(real_array(den, "den")), "f")
    if den_a.size == 0:
        raise ConfigError("denominator is zero")
    if num_a.size == 0:
        num_a = np.zeros(1)
    if num_a.size > den_a.size:
        raise ConfigError(
            f"transfer function is not proper: numerator degree {num_a.size - 1} > denominator "
            f"degree {den_a.size - 1}; a causal controller needs deg(num) <= deg(den)"
        )
    lead = den_a[0]
    den_a = den_a / lead
    num_a = np.concatenate([np.zeros(den_a.size - num_a.size), num_a]) / lead
    n = den_a.size - 1
    d = num_a[0]
    if n == 0:
        return np.zeros((0, 0)), np.zeros((0, 1)), np.zeros((1, 0)), np.array([[d]])
    # x1..xn with x_{i+1} = x_i delayed; y = (b - d a) x + d u
    A = np.zeros((n, n))
    A[0, :] = -den_a[1:]
    A[1:, :-1] = np.eye(n - 1)
    B = np.zeros((n, 1))
    B[0, 0] = 1.0
    C = (num_a[1:] - d * den_a[1:]).reshape(1, n)
    D = np.array([[d]])
    return A, B, C, D
