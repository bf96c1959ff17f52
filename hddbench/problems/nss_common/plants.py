"""The benchmark's actuator models: full modal plants, perturbed sets, nominal and design models.

Every model maps the plant input current [A] to the head position [track]:

    Pf(s) = (Kf / m / Tp) * sum_i gain_i / (s^2 + 2 zeta_i wn_i s + wn_i^2) * exp(-s Td)

(BENCHMARK.md "Plant"; the CRA paper's eqs. (1)-(2)).  This module builds models and never
simulates them.  A :class:`PlantSet` is the stack of cases one experiment runs: perturbed models
times loop gains, each case labelled.
"""

from __future__ import annotations

import itertools
from collections.abc import Iterator, Sequence
from dataclasses import dataclass, field, replace
from typing import Any

import numpy as np
from numpy.typing import NDArray

from ...core.timing import Timing
from ...errors import ConfigError

__all__ = [
    "Plant",
    "PlantSet",
    "ModalParameters",
    "modal_state_space",
    "load_plant_set",
    "plant_set_names",
    "NSS_TIMING",
    "NSS_LOOP_GAINS",
    "NSS_SEEK_LOOP_GAINS",
    "NSS_SEEK_TOOLBOX_LOOP_GAINS",
    "nss_seek_nominal",
]

#: Benchmark timing: 7200 rpm, 220 servo sectors, Tu = Ts/2 (BENCHMARK.md "Timing").
NSS_TIMING = Timing(rpm=7200.0, sectors=220, torque_per_sample=2)
#: Loop-gain set 1 + DeltaKp, DeltaKp = [0, +10, -10] %.
NSS_LOOP_GAINS = (1.0, 1.1, 0.9)
NSS_DELAY_S = 10.0e-6
NSS_MASS_KG = 1.0e-3
NSS_TRACK_PITCH_M = 2.54e-7


@dataclass(frozen=True)
class Plant:
    """One continuous-time plant case with named inputs (actuators) and the head position output.

    ``x' = A x + sum_a B[:, a] loop_gain v_a(t - Td_a)``, ``y = C x`` (head position),
    ``y_mon = monitor_C x`` (monitored outputs, e.g. a PZT stroke).  A single-input plant (the
    NSS benchmark's VCM) is the one-actuator case.

    Attributes
    ----------
    A, B, C : ndarray
        State-space matrices.  ``B`` is (n, m), one column per input in :attr:`inputs` order;
        ``C`` is (1, n), the head position [track for NSS, m for IEEJ].
    delay : float
        Input delay Td [s] of every input (unless :attr:`input_delays` is given).
    loop_gain : float
        Multiplier 1 + DeltaKp applied to every plant input (controller output plus input noise).
    label : str
        Case label, e.g. ``"m01 k+0%"``.
    model : int
        1-based index of the perturbed model within its set.
    parameters : dict
        What the case was built from (modal Fn [Hz], zeta, gain and any perturbation factors).
    inputs : tuple of str
        Input (actuator) names, one per column of ``B``.
    input_delays : tuple of float, optional
        Per-input delay [s]; None: every input has :attr:`delay`.
    monitors : tuple of str
        Names of the monitored outputs, one per row of ``monitor_C``.
    monitor_C : ndarray (q, n), optional
        Monitored outputs (not fed back), read on the intersample grid.
    """

    A: NDArray[np.float64]
    B: NDArray[np.float64]
    C: NDArray[np.float64]
    delay: float
    loop_gain: float = 1.0
    label: str = "plant"
    model: int = 1
    parameters: dict[str, Any] = field(default_factory=dict, compare=False)
    inputs: tuple[str, ...] = ("vcm",)
    input_delays: tuple[float, ...] | None = None
    monitors: tuple[str, ...] = ()
    monitor_C: NDArray[np.float64] | None = field(default=None, compare=False)

    def __post_init__(self) -> None:
        m = int(np.shape(self.B)[1]) if np.ndim(self.B) == 2 else 1
        if len(self.inputs) != m:
            raise ConfigError(
                f"plant '{self.label}' has {m} input column(s) in B but {len(self.inputs)} "
                f"input name(s) {list(self.inputs)}"
            )
        if len(set(self.inputs)) != len(self.inputs):
            raise ConfigError(f"plant '{self.label}' has repeated input names {list(self.inputs)}")
        if self.input_delays is not None and len(self.input_delays) != m:
            raise ConfigError(
                f"plant '{self.label}' has {m} inputs but {len(self.input_delays)} input delays"
            )
        q = 0 if self.monitor_C is None else int(np.atleast_2d(self.monitor_C).shape[0])
        if q != len(self.monitors):
            raise ConfigError(
                f"plant '{self.label}' has {q} monitored output row(s) but names "
                f"{list(self.monitors)}"
            )

    @property
    def order(self) -> int:
        """Number of states."""
        return int(self.A.shape[0])

    @property
    def delays(self) -> tuple[float, ...]:
        """Input delay [s] of each input, in :attr:`inputs` order."""
        if self.input_delays is not None:
            return tuple(float(d) for d in self.input_delays)
        return (float(self.delay),) * len(self.inputs)

    def input_index(self, name: str) -> int:
        """Column of ``B`` of input ``name``.

        Raises
        ------
        ConfigError
            When the plant has no input of that name.
        """
        try:
            return self.inputs.index(name)
        except ValueError:
            raise ConfigError(
                f"actuator '{name}' is not an input of plant '{self.label}' "
                f"(its inputs: {', '.join(self.inputs)})"
            ) from None

    def frequency_response(self, f_hz: ArrayLike, input: int = 0) -> NDArray[np.complex128]:
        """``loop_gain * C (j w I - A)^-1 B_a exp(-j w Td_a)`` of input ``a`` at ``f_hz`` [Hz]."""
        f = np.atleast_1d(np.asarray(f_hz, dtype=float))
        w = 2.0 * np.pi * f
        n = self.order
        eye = np.eye(n)
        Ba = self.B[:, input : input + 1]
        resp = np.empty(f.shape, dtype=complex)
        for i, wi in enumerate(w.flat):
            resp.flat[i] = (self.C @ np.linalg.solve(1j * wi * eye - self.A, Ba))[0, 0]
        return self.loop_gain * resp * np.exp(-1j * w * self.delays[input])

    def with_loop_gain(self, loop_gain: float, label: str | None = None) -> Plant:
        """The same model at another loop gain."""
        return replace(self, loop_gain=float(loop_gain), label=label or self.label)

    def transfer_function(self) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """Numerator and denominator (highest power first) of the delay-free part with loop gain.

        Of the first input (the only one of a single-input plant).
        """
        from scipy.signal import ss2tf

        num, den = ss2tf(self.A, self.B[:, :1] * self.loop_gain, self.C, np.zeros((1, 1)))
        return np.atleast_1d(np.squeeze(num)), den


ArrayLike = Any


@dataclass(frozen=True)
class PlantSet:
    """The cases one experiment runs, with the drive's timing and the design model.

    Iterating yields :class:`Plant` objects in case order.  ``problem`` names the benchmark
    problem whose disturbances, evaluation and report apply (``nss``, or one of
    :data:`hddbench.problems.PROBLEMS`).
    """

    name: str
    plants: tuple[Plant, ...]
    timing: Timing
    nominal: Plant
    description: str = ""
    problem: str = "nss"

    def __iter__(self) -> Iterator[Plant]:
        return iter(self.plants)

    def __len__(self) -> int:
        return len(self.plants)

    def __getitem__(self, index: int) -> Plant:
        return self.plants[index]

    @property
    def labels(self) -> list[str]:
        """Case labels in order."""
        return [p.label for p in self.plants]

    @property
    def inputs(self) -> tuple[str, ...]:
        """Input (actuator) names of the cases (the nominal model's)."""
        return self.nominal.inputs

    def select(self, indices: Sequence[int]) -> PlantSet:
        """A subset of the cases, by 0-based index (order kept as given)."""
        n = len(self.plants)
        bad = [i for i in indices if not 0 <= i < n]
        if bad:
            raise ConfigError(
                f"case index {bad[0]} out of range: this plant set has cases 0..{n - 1}"
            )
        return replace(self, plants=tuple(self.plants[i] for i in indices))

    def with_loop_gains(self, loop_gains: Sequence[float]) -> PlantSet:
        """Each distinct model of this set at each of ``loop_gains`` (model-major order)."""
        models: dict[int, Plant] = {}
        for p in self.plants:
            models.setdefault(p.model, p)
        plants = tuple(
            p.with_loop_gain(g, _case_label(p.model, g))
            for p in models.values()
            for g in loop_gains
        )
        return replace(self, plants=plants)


@dataclass(frozen=True)
class ModalParameters:
    """Resonance-mode table: natural frequencies Fn [Hz], damping ratios, modal gains."""

    fn_hz: tuple[float, ...]
    zeta: tuple[float, ...]
    gain: tuple[float, ...]

    def perturbed(
        self,
        d_fn_pct: Sequence[float] | None = None,
        d_zeta_pct: Sequence[float] | None = None,
        d_gain_pct: Sequence[float] | None = None,
    ) -> ModalParameters:
        """Each value times ``1 + delta/100`` (BENCHMARK.md perturbation convention)."""

        def apply(values: tuple[float, ...], pct: Sequence[float] | None) -> tuple[float, ...]:
            if pct is None:
                return values
            return tuple(v * (1.0 + d / 100.0) for v, d in zip(values, pct, strict=True))

        return ModalParameters(
            apply(self.fn_hz, d_fn_pct), apply(self.zeta, d_zeta_pct), apply(self.gain, d_gain_pct)
        )

    def as_dict(self) -> dict[str, list[float]]:
        """Plain lists for JSON."""
        return {"fn_hz": list(self.fn_hz), "zeta": list(self.zeta), "gain": list(self.gain)}


def modal_state_space(
    modes: ModalParameters, input_gain: float
) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.float64]]:
    """Block-diagonal modal realisation of ``input_gain * sum_i gain_i / (s^2 + 2 z w s + w^2)``.

    Each mode is ``[[0, 1], [-wn^2, -2 zeta wn]]``, ``B = [0, input_gain * gain]``, ``C = [1, 0]``
    (BENCHMARK.md), wn = 2 pi Fn [rad/s].
    """
    n_modes = len(modes.fn_hz)
    A = np.zeros((2 * n_modes, 2 * n_modes))
    B = np.zeros((2 * n_modes, 1))
    C = np.zeros((1, 2 * n_modes))
    for i, (fn, z, g) in enumerate(zip(modes.fn_hz, modes.zeta, modes.gain, strict=True)):
        if fn < 0.0:
            raise ConfigError(
                f"mode {i + 1} has natural frequency {fn:g} Hz; it must be >= 0 "
                "(0 with zeta 0 is a rigid-body mode, 1/s^2)"
            )
        wn = 2.0 * np.pi * fn
        A[2 * i : 2 * i + 2, 2 * i : 2 * i + 2] = [[0.0, 1.0], [-wn * wn, -2.0 * z * wn]]
        B[2 * i + 1, 0] = input_gain * g
        C[0, 2 * i] = 1.0
    return A, B, C


def _case_label(model: int, loop_gain: float) -> str:
    return f"m{model:02d} k{(loop_gain - 1.0) * 100:+.0f}%"


# ---------------------------------------------------------------------------------------------
# The NSS benchmark, Ver.1 and Ver.2 (BENCHMARK.md tables)
# ---------------------------------------------------------------------------------------------

NSS_V1_MODES = ModalParameters(
    fn_hz=(90.0, 4100.0, 8200.0, 12300.0, 16400.0, 3000.0, 5000.0),
    zeta=(0.5, 0.02, 0.02, 0.02, 0.02, 0.005, 0.001),
    gain=(1.0, -1.0, 1.0, -1.0, 1.0, 0.01, 0.03),
)
NSS_V1_FN_ROWS = (
    (0, 0, 0, 0, 0, 0, 0),
    (0, 15, 15, 10, 10, 5, 5),
    (0, -15, -15, -10, -10, -5, -5),
    (0, 15, -15, -10, 10, 5, 5),
    (0, -15, 15, 10, -10, -5, -5),
)
NSS_V1_GAIN_ROWS = ((0, 0, 0, 0, 0, 0, 0), (0, 0, 0, 0, 0, -200, -200))
NSS_V1_KF = 0.9512

NSS_V2_MODES = ModalParameters(
    fn_hz=(90.0, 3000.0, 4100.0, 5000.0, 7000.0, 12300.0, 16400.0),
    zeta=(0.5, 0.01, 0.03, 0.01, 0.01, 0.005, 0.005),
    gain=(1.0, -0.01, -1.0, 0.3, -1.0, 1.0, -1.0),
)
NSS_V2_FN_ROWS = (
    (0, 0, 0, 0, 0, 0, 0),
    (0, 1, 2.5, 0.5, 0.5, 0.5, 0.5),
    (0, -2, -5, -2, -2, -2, -2),
)
NSS_V2_ZETA_ROWS = ((0, 0, 0, 0, 0, 0, 0), (0, 0, 0, 0, -50, -50, -50), (0, 0, 0, 0, 100, 100, 100))
NSS_V2_GAIN_ROWS = ((0, 0, 0, 0, 0, 0, 0), (0, -200, 20, -200, 0, 0, 0))
NSS_V2_KF = 1.0


def nss_input_gain(kf: float) -> float:
    """Kg / Tp = Kf / m / Tp [track / (A s^2)]."""
    return kf / NSS_MASS_KG / NSS_TRACK_PITCH_M


def _modal_plant(
    modes: ModalParameters, kf: float, model: int, loop_gain: float, extra: dict[str, Any]
) -> Plant:
    A, B, C = modal_state_space(modes, nss_input_gain(kf))
    params = {"kf": kf, **modes.as_dict(), **extra}
    return Plant(A, B, C, NSS_DELAY_S, loop_gain, _case_label(model, loop_gain), model, params)


def nss_v1_models() -> list[tuple[ModalParameters, dict[str, Any]]]:
    """The 10 Ver.1 models in the toolbox order (Fn row, gain row) = (1,1) (1,2) ... (5,2)."""
    out = []
    for fn_row, gain_row in itertools.product(range(5), range(2)):
        modes = NSS_V1_MODES.perturbed(NSS_V1_FN_ROWS[fn_row], None, NSS_V1_GAIN_ROWS[gain_row])
        out.append((modes, {"fn_row": fn_row + 1, "gain_row": gain_row + 1}))
    return out


def nss_v2_models() -> list[tuple[ModalParameters, dict[str, Any]]]:
    """The 18 Ver.2 models: (Fn, zeta, gain) rows with gain fastest, then zeta, then Fn."""
    out = []
    for fn_row, zeta_row, gain_row in itertools.product(range(3), range(3), range(2)):
        modes = NSS_V2_MODES.perturbed(
            NSS_V2_FN_ROWS[fn_row], NSS_V2_ZETA_ROWS[zeta_row], NSS_V2_GAIN_ROWS[gain_row]
        )
        out.append(
            (modes, {"fn_row": fn_row + 1, "zeta_row": zeta_row + 1, "gain_row": gain_row + 1})
        )
    return out


def _nss_set(name: str, version: int, loop_gains: Sequence[float]) -> PlantSet:
    kf = NSS_V1_KF if version == 1 else NSS_V2_KF
    models = nss_v1_models() if version == 1 else nss_v2_models()
    plants = tuple(
        _modal_plant(modes, kf, m + 1, g, extra)
        for m, (modes, extra) in enumerate(models)
        for g in loop_gains
    )
    base = NSS_V1_MODES if version == 1 else NSS_V2_MODES
    nominal = _modal_plant(
        ModalParameters(base.fn_hz[:1], base.zeta[:1], base.gain[:1]), kf, 1, 1.0, {}
    )
    nominal = replace(nominal, label="Pn")
    n_models = len(models)
    return PlantSet(
        name,
        plants,
        NSS_TIMING,
        nominal,
        f"NSS benchmark Ver.{version}: {n_models} models x {len(loop_gains)} loop gains",
    )


def _single(name: str, plant: Plant, timing: Timing, description: str) -> PlantSet:
    return PlantSet(name, (plant,), timing, plant, description)


def nss_nominal(version: int = 1) -> Plant:
    """The nominal design model Pn: mode 1 alone, with the 10 us input delay."""
    return _nss_set("nss", version, (1.0,)).nominal


# ---------------------------------------------------------------------------------------------
# The benchmark's second problem, short seeking (BENCHMARK.md "The second problem")
# ---------------------------------------------------------------------------------------------

#: Loop-gain set of the seek problem: 1 + DeltaKp, DeltaKp = [0, +5, -5] % (the short-seeking
#: readme, ``example2/00Readme.txt``).
NSS_SEEK_LOOP_GAINS = (1.0, 1.05, 0.95)
#: The toolbox's own loop-gain set, ``DeltaKp = [0, 10, -10] / 100`` in ``hdd_plantparam_v2.m``
#: (the Ver.2 parameter file the seek demo loads): the ``nss-v2-seek-10pct`` plant set.
NSS_SEEK_TOOLBOX_LOOP_GAINS = NSS_LOOP_GAINS


def _rigid_body(modes: ModalParameters) -> ModalParameters:
    """Mode 1 replaced by the pure double integrator (Fn = 0, zeta = 0, gain = 1)."""
    return ModalParameters(
        (0.0, *modes.fn_hz[1:]), (0.0, *modes.zeta[1:]), (1.0, *modes.gain[1:])
    )


def nss_seek_nominal() -> Plant:
    """The seek design model: ``Kg / Tp / s^2`` (Ver.2, Kf = 1) with the 10 us input delay."""
    rigid = ModalParameters((0.0,), (0.0,), (1.0,))
    return replace(_modal_plant(rigid, NSS_V2_KF, 1, 1.0, {}), label="Pn seek")


def _nss_seek_set(name: str, loop_gains: Sequence[float], note: str = "") -> PlantSet:
    plants = tuple(
        _modal_plant(_rigid_body(modes), NSS_V2_KF, m + 1, g, extra)
        for m, (modes, extra) in enumerate(nss_v2_models())
        for g in loop_gains
    )
    return PlantSet(
        name,
        plants,
        NSS_TIMING,
        nss_seek_nominal(),
        f"NSS seek problem: 18 Ver.2 models with a rigid-body mode x {len(loop_gains)} loop gains"
        + note,
    )


def _cra_second_order() -> PlantSet:
    # The CRA paper's eq. (34) as printed: (1.137e-13 s + 3.745e9) / (s^2 + 565.5 s + 3.198e5).
    p1, p0, q1, q0 = 1.137e-13, 3.745e9, 565.5, 3.198e5
    A = np.array([[0.0, 1.0], [-q0, -q1]])
    B = np.array([[0.0], [1.0]])
    C = np.array([[p0, p1]])
    plant = Plant(A, B, C, 0.0, 1.0, "eq34", 1, {"num": [p1, p0], "den": [1.0, q1, q0]})
    return _single("cra-2nd-order", plant, NSS_TIMING, "CRA paper eq. (34), no delay")


#: Sampling of the second seed paper's drive: 10 kRPM, 10 kHz.
OHNO_HARA_TIMING = Timing(rpm=10000.0, sectors=60, torque_per_sample=2)


def double_integrator(sample_rate_hz: float = 1.0e4, delay_s: float = 2.0e-5) -> Plant:
    """``Fs^2 / s^2`` with input delay (the second seed paper's nominal plant).

    The paper says only "with some time delay"; the default 20 us (0.2 Ts at 10 kHz) is ours.
    """
    fs2 = sample_rate_hz**2
    A = np.array([[0.0, 1.0], [0.0, 0.0]])
    B = np.array([[0.0], [fs2]])
    C = np.array([[1.0, 0.0]])
    return Plant(A, B, C, delay_s, 1.0, "Fs^2/s^2", 1, {"sample_rate_hz": sample_rate_hz})


def _double_integrator_set() -> PlantSet:
    plant = double_integrator()
    return _single(
        "double-integrator", plant, OHNO_HARA_TIMING, "Fs^2/s^2 with 20 us delay, 10 kHz"
    )


def _nss_nominal_set(version: int) -> PlantSet:
    pn = nss_nominal(version)
    return _single(
        f"nss-v{version}-nominal", pn, NSS_TIMING, f"Pn of Ver.{version}: mode 1 + delay"
    )


_PLANT_SETS = {
    "nss-v1": lambda: _nss_set("nss-v1", 1, NSS_LOOP_GAINS),
    "nss-v2": lambda: _nss_set("nss-v2", 2, NSS_LOOP_GAINS),
    "nss-v1-nominal": lambda: _nss_nominal_set(1),
    "nss-v2-nominal": lambda: _nss_nominal_set(2),
    "cra-2nd-order": _cra_second_order,
    "double-integrator": _double_integrator_set,
    "nss-v2-seek": lambda: _nss_seek_set("nss-v2-seek", NSS_SEEK_LOOP_GAINS),
    "nss-v2-seek-10pct": lambda: _nss_seek_set(
        "nss-v2-seek-10pct", NSS_SEEK_TOOLBOX_LOOP_GAINS,
        ": 0, +10, -10 % (the toolbox's DeltaKp; the seek readme says +-5 %)"),
    "nss-v2-seek-nominal": lambda: _single(
        "nss-v2-seek-nominal", nss_seek_nominal(), NSS_TIMING, "seek design model: 1/s^2 + delay"
    ),
    "ieej-ds": lambda: _problem_plant_set("ieej_ds", "port"),
    "ieej-ds-exact-dc": lambda: _problem_plant_set("ieej_ds", "exact"),
}


def _problem_plant_set(problem: str, variant: str) -> PlantSet:
    """A plant set registered by a problem module (imported only now)."""
    import importlib

    mod = importlib.import_module(f"hddbench.problems.{problem}.plants")
    ps: PlantSet = mod.ieej_plant_set(variant)
    return ps


def plant_set_names() -> list[str]:
    """Names :func:`load_plant_set` accepts."""
    return sorted(_PLANT_SETS)


def load_plant_set(name: str) -> PlantSet:
    """Build a named plant set.

    Parameters
    ----------
    name : str
        One of :func:`plant_set_names`: ``nss-v1`` (30 cases), ``nss-v2`` (54 cases),
        ``nss-v1-nominal``, ``nss-v2-nominal``, ``cra-2nd-order``, ``double-integrator``,
        ``nss-v2-seek`` (54 seek cases at 0, +5, -5 %), ``nss-v2-seek-10pct`` (the same
        models at the toolbox's 0, +10, -10 %), ``nss-v2-seek-nominal`` (its design model),
        ``ieej-ds`` (the IEEJ dual-stage benchmark's 9 cases), ``ieej-ds-exact-dc``.

    Raises
    ------
    ConfigError
        For an unknown name, with the closest known name.
    """
    try:
        factory = _PLANT_SETS[name]
    except KeyError:
        from ...registry import unknown_name_message

        raise ConfigError(unknown_name_message("plant set", name, plant_set_names())) from None
    return factory()


def perturbed_modal_plant(
    base: ModalParameters,
    kf: float,
    *,
    fn_factors: Sequence[float] | None = None,
    zeta_factors: Sequence[float] | None = None,
    gain_factors: Sequence[float] | None = None,
    loop_gain: float = 1.0,
    delay: float = NSS_DELAY_S,
    label: str = "perturbed",
    model: int = 1,
    parameters: dict[str, Any] | None = None,
) -> Plant:
    """A benchmark modal plant with every mode's Fn, zeta and gain multiplied by a factor.

    Mode i gets ``Fn_i * fn_factors[i]`` [Hz], ``zeta_i * zeta_factors[i]`` and
    ``gain_i * gain_factors[i]``, i.e. the benchmark's ``1 + delta/100`` convention
    (:meth:`ModalParameters.perturbed`) with ``delta = 100 (factor - 1)`` [%]; a factor of exactly
    1 leaves the value bit-identical.  The plant is ``(Kf / m / Tp) * sum_i mode_i(s) exp(-s Td)``.

    Parameters
    ----------
    base : ModalParameters
        Modal table before the factors.
    kf : float
        Force constant Kf [N/A] (0.9512 for Ver.1, 1.0 for Ver.2).
    fn_factors, zeta_factors, gain_factors : sequence of float, optional
        One multiplier per mode (None: all 1).
    loop_gain : float
        1 + DeltaKp, multiplying the plant input.
    delay : float
        Input delay Td [s].
    label, model, parameters
        Case label, 1-based model index, and extra labels stored in ``Plant.parameters``.

    Raises
    ------
    ConfigError
        A factor makes a natural frequency <= 0 Hz.
    """

    def pct(factors: Sequence[float] | None) -> list[float] | None:
        return None if factors is None else [(float(f) - 1.0) * 100.0 for f in factors]

    modes = base.perturbed(pct(fn_factors), pct(zeta_factors), pct(gain_factors))
    A, B, C = modal_state_space(modes, nss_input_gain(kf))
    params = {"kf": kf, **modes.as_dict(), **(parameters or {})}
    return Plant(A, B, C, float(delay), float(loop_gain), label, model, params)


__all__ += ["perturbed_modal_plant"]


def nominal_index(plants: Any) -> int:
    """Case of model 1 at loop gain 1 (else case 0): the nominal case of a plant set."""
    for i, p in enumerate(plants):
        if p.model == 1 and abs(p.loop_gain - 1.0) < 1e-12:
            return i
    return 0


__all__ += ["nominal_index"]
