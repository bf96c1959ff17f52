"""Controllers from where users have them: python-control, scipy, coefficients, ``.mat`` files.

:func:`as_controller` turns any of these into the one :class:`~hddbench.controllers.Controller`
type at the plant's sample time Ts:

- a python-control ``TransferFunction`` or ``StateSpace``: discrete with ``dt == Ts`` (or
  ``dt=True``, unspecified), or continuous when ``method=`` says how to discretise it
  (``"zoh"``, ``"tustin"``, ``"matched"``, ... as ``control.sample_system``);
- a scipy ``dlti`` (``TransferFunction``/``StateSpace``/``ZerosPolesGain`` with ``dt``), or a
  continuous ``lti`` with ``method=`` (``scipy.signal.cont2discrete``'s methods);
- ``(num, den)`` or ``(A, B, C, D)``, optionally with ``dt`` last (scipy's system tuples);
- an existing :class:`Controller` (checked against Ts);
- :func:`series` of one of those and a :class:`Stage` at Ts/m, such as
  :func:`benchmark_notches`, the benchmark's four notches at Ts/2 (its ``sys_C2``).

Every controller is SISO: input ``e = -PES`` [track], output the plant-input current [A].
Anything else (MIMO, an improper transfer function, a wrong ``dt``, a continuous system without
``method``) raises :class:`~hddbench.errors.ConfigError` with the reason.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from ..core.controller import Controller, tf_to_ss
from ..errors import ConfigError
from ..mat_files import MAX_MAT_BYTES, check_mat_bytes, load_mat_bytes
from ..user_files import read_user_bytes, real_array
from .baseline import benchmark_notch_stage

__all__ = [
    "Stage",
    "Series",
    "as_controller",
    "as_stage",
    "benchmark_notches",
    "series",
    "system_matrices",
    "MatSystem",
    "MAT_VARIABLES",
    "load_mat_system",
    "check_mat_sample_time",
]

Matrices = tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.float64], NDArray[np.float64]]

#: Relative tolerance when comparing a system's dt with the plant's Ts.
DT_RTOL = 1e-9


@dataclass(frozen=True)
class Stage:
    """A SISO discrete stage that runs at ``Ts / rate_multiple`` behind the controller.

    The benchmark's ``sys_C2``: it samples the controller's held output at the start of each of
    its periods and holds its own output for ``Ts / rate_multiple``
    (:meth:`Controller.followed_by`).

    Attributes
    ----------
    A, B, C, D : ndarray
        State space at ``Ts / rate_multiple``; ``B`` a column, ``C`` and ``D`` one row.
    rate_multiple : int
        m: the stage runs m times per Ts.
    name : str
        Display name.
    """

    A: NDArray[np.float64]
    B: NDArray[np.float64]
    C: NDArray[np.float64]
    D: NDArray[np.float64]
    rate_multiple: int = 2
    name: str = "stage"

    def matrices(self) -> Matrices:
        """``(A, B, C, D)``."""
        return self.A, self.B, self.C, self.D


@dataclass(frozen=True)
class Series:
    """A controller followed by stages at faster rates (built by :func:`series`)."""

    first: Any
    stages: tuple[Stage, ...]


def benchmark_notches() -> Stage:
    """The benchmark's notch stage: four notches (4.1, 8.2, 12.3, 5 kHz) in series at Ts/2.

    BENCHMARK.md "The loop" (``sys_C2``); the same coefficients as the example controller's
    ``stage2`` in ``configs/controllers/nss-demo-pid-notch.yaml``.

    Returns
    -------
    Stage
        8 states, ``rate_multiple = 2``.

    Examples
    --------
    >>> from hddbench.controllers import benchmark_notches
    >>> benchmark_notches().A.shape
    (8, 8)
    """
    A, B, C, D = benchmark_notch_stage()
    return Stage(A, B, C, D, 2, "nss-notches")


def series(first: Any, *stages: Stage) -> Series:
    """``first`` (any form :func:`as_controller` accepts) followed by ``stages`` in order.

    Parameters
    ----------
    first : controller-like
        The stage at Ts (e.g. a user's PID as ``control.tf(num, den, Ts)`` or ``(num, den)``).
    *stages : Stage
        Stages at Ts/m behind it, e.g. :func:`benchmark_notches`.

    Returns
    -------
    Series
        Converted with the plant's Ts by :func:`as_controller` (``hddbench.evaluate`` does it).

    Examples
    --------
    >>> from hddbench.controllers import benchmark_notches, series
    >>> pid = ([0.0432, -0.0853, 0.0420], [1.0, -1.0, 0.0])
    >>> series(pid, benchmark_notches()).stages[0].rate_multiple
    2
    """
    for s in stages:
        if not isinstance(s, Stage):
            raise ConfigError(
                f"series(): stages after the first must be Stage objects (e.g. "
                f"benchmark_notches() or as_stage(system, rate_multiple)), got {type(s).__name__}"
            )
    return Series(first, tuple(stages))


# ---------------------------------------------------------------------------------- helpers
def _check_dt(dt: Any, sample_time: float, what: str, rate: str = "Ts") -> None:
    if dt is None or dt is True:
        return
    if not np.isclose(float(dt), sample_time, rtol=DT_RTOL, atol=0.0):
        where = "the plant samples at Ts" if rate == "Ts" else f"this stage runs at {rate}"
        raise ConfigError(
            f"{what} has dt = {float(dt):.10g} s but {where} = {sample_time:.10g} s; "
            f"re-discretise it at {sample_time:.10g} s"
        )


def _continuous_refused(what: str, sample_time: float) -> ConfigError:
    return ConfigError(
        f"{what} is continuous-time; discretise it at Ts = {sample_time:.10g} s first "
        f"(e.g. control.sample_system(sys, {sample_time:.10g}, method='tustin')) or pass "
        "method='zoh' / 'tustin' / 'matched' to discretise it here"
    )


def _siso_matrices(A: Any, B: Any, C: Any, D: Any, what: str) -> Matrices:
    A = np.atleast_2d(real_array(A, f"{what}: A"))
    n = A.shape[0] if A.size else 0
    A = A.reshape(n, n)
    B = real_array(B, f"{what}: B")
    C = real_array(C, f"{what}: C")
    D = np.atleast_2d(real_array(D, f"{what}: D"))
    B = B.reshape(n, -1) if n else B.reshape(0, max(D.shape[1], 1))
    C = C.reshape(-1, n) if n else C.reshape(max(D.shape[0], 1), 0)
    ins, outs = B.shape[1], C.shape[0]
    if (ins, outs) != (1, 1) or D.shape != (1, 1):
        raise ConfigError(
            f"{what} has {max(ins, D.shape[1])} input(s) and {max(outs, D.shape[0])} output(s); "
            "hddbench controllers are SISO (input e = -PES, output the actuator current); "
            "pass one channel, e.g. sys[0, 0]"
        )
    return A, B, C, D


def _tf_matrices(num: Any, den: Any, what: str) -> Matrices:
    num_a = real_array(num, f"{what}: num")
    den_a = real_array(den, f"{what}: den")
    if num_a.ndim > 1 or den_a.ndim > 1:
        if num_a.ndim > 1 and num_a.shape[0] > 1:
            raise ConfigError(
                f"{what} has {num_a.shape[0]} outputs; hddbench controllers are SISO "
                "(input e = -PES, output the actuator current)"
            )
        num_a, den_a = num_a.reshape(-1), den_a.reshape(-1)
    try:
        return tf_to_ss(num_a, den_a)
    except ConfigError as exc:
        raise ConfigError(f"{what}: {exc.detail}") from None


def _from_python_control(
    sys: Any, sample_time: float, method: str | None, rate: str = "Ts"
) -> Matrices:
    import control

    what = f"python-control {type(sys).__name__}"
    if sys.ninputs != 1 or sys.noutputs != 1:
        raise ConfigError(
            f"{what} has {sys.ninputs} input(s) and {sys.noutputs} output(s); hddbench "
            "controllers are SISO (input e = -PES, output the actuator current); pass one "
            "channel, e.g. sys[0, 0]"
        )
    if control.isctime(sys, strict=True):
        if method is None:
            raise _continuous_refused(what, sample_time)
        sys = control.sample_system(sys, sample_time, method=method)
    else:
        _check_dt(sys.dt, sample_time, what, rate)
    if isinstance(sys, control.TransferFunction):
        return _tf_matrices(sys.num[0][0], sys.den[0][0], what)
    return _siso_matrices(sys.A, sys.B, sys.C, sys.D, what)


def _from_scipy(sys: Any, sample_time: float, method: str | None, rate: str = "Ts") -> Matrices:
    from scipy import signal

    what = f"scipy.signal {type(sys).__name__}"
    if sys.dt is None:  # continuous lti
        if method is None:
            raise _continuous_refused(what, sample_time)
        sys = sys.to_discrete(sample_time, method=method)
    else:
        _check_dt(sys.dt, sample_time, what, rate)
    if isinstance(sys, signal.TransferFunction):
        return _tf_matrices(sys.num, sys.den, what)
    ss = sys.to_ss()
    return _siso_matrices(ss.A, ss.B, ss.C, ss.D, what)


def _from_tuple(sys: tuple[Any, ...] | list[Any], sample_time: float, rate: str = "Ts"
                ) -> Matrices:
    n = len(sys)
    if n in (3, 5):
        _check_dt(sys[-1], sample_time, f"the {n}-tuple system", rate)
        sys = sys[:-1]
        n -= 1
    if n == 2:
        return _tf_matrices(sys[0], sys[1], "(num, den)")
    if n == 4:
        return _siso_matrices(sys[0], sys[1], sys[2], sys[3], "(A, B, C, D)")
    raise ConfigError(
        f"a controller tuple must be (num, den) or (A, B, C, D), optionally with dt last; got "
        f"{n} elements"
    )


def _is_python_control(obj: Any) -> bool:
    mod = type(obj).__module__ or ""
    return mod.split(".")[0] == "control" and hasattr(obj, "ninputs")


def _is_scipy_lti(obj: Any) -> bool:
    mod = type(obj).__module__ or ""
    return mod.startswith("scipy.signal") and hasattr(obj, "dt") and hasattr(obj, "to_ss")


def system_matrices(
    sys: Any, sample_time: float, method: str | None = None, rate: str = "Ts"
) -> Matrices:
    """``(A, B, C, D)`` at ``sample_time`` of a SISO system in any accepted form.

    Parameters
    ----------
    sys : python-control LTI, scipy (d)lti, (num, den) or (A, B, C, D)
        Optionally with ``dt`` last in a tuple.
    sample_time : float
        The rate the system must run at [s].
    method : str, optional
        Discretisation of a continuous system.
    rate : str
        How errors name ``sample_time`` (``"Ts"``, or ``"Ts/2"`` for a stage).

    Raises
    ------
    ConfigError
        MIMO, improper, wrong dt, continuous without ``method``, or an unknown type.
    """
    if _is_python_control(sys):
        return _from_python_control(sys, sample_time, method, rate)
    if _is_scipy_lti(sys):
        return _from_scipy(sys, sample_time, method, rate)
    if isinstance(sys, (tuple, list)):
        return _from_tuple(sys, sample_time, rate)
    raise ConfigError(
        f"cannot use a {type(sys).__name__} as a controller: give a python-control "
        "TransferFunction/StateSpace, a scipy dlti, (num, den), (A, B, C, D), a Controller, "
        "hddbench.controllers.series(...), or a controller config (mapping or YAML path)"
    )


def as_stage(
    sys: Any, rate_multiple: int = 2, sample_time: float | None = None, name: str = "stage"
) -> Stage:
    """A :class:`Stage` at ``Ts / rate_multiple`` from any SISO form.

    Parameters
    ----------
    sys : python-control LTI, scipy dlti, (num, den) or (A, B, C, D)
        Discrete at ``Ts / rate_multiple``.
    rate_multiple : int
        m >= 1.
    sample_time : float, optional
        The plant's Ts [s]: a system's ``dt`` is checked against ``Ts / m``.  Without it the
        system's own ``dt`` is taken as is (a continuous system then needs it).
    name : str
        Display name.

    Raises
    ------
    ConfigError
        As :func:`as_controller`.
    """
    m = int(rate_multiple)
    if m < 1 or m != rate_multiple:
        raise ConfigError(f"rate_multiple must be an integer >= 1, got {rate_multiple}")
    if isinstance(sys, Stage):
        return sys
    if sample_time is not None:
        stage_dt = sample_time / m
    else:
        dt = getattr(sys, "dt", None)
        if isinstance(dt, bool) or dt is None or dt == 0:
            if _is_python_control(sys) or _is_scipy_lti(sys):
                raise ConfigError("as_stage(): give sample_time (the plant's Ts) for this system")
            # a tuple: its dt (last of 3 or 5 elements) or, without one, nothing to check
            has_dt = isinstance(sys, (tuple, list)) and len(sys) in (3, 5)
            stage_dt = float(sys[-1]) if has_dt else 1.0
        else:
            stage_dt = float(dt)
    A, B, C, D = system_matrices(sys, stage_dt, rate=f"Ts/{m}")
    return Stage(A, B, C, D, m, name)


def as_controller(
    controller: Any, sample_time: float, method: str | None = None, name: str | None = None
) -> Controller:
    """The :class:`Controller` at ``sample_time`` for any accepted form (module docstring).

    Parameters
    ----------
    controller : Controller, Series, python-control LTI, scipy (d)lti, tuple
        The controller.
    sample_time : float
        The plant's Ts [s].
    method : str, optional
        How to discretise a continuous system (python-control's / scipy's method names).
    name : str, optional
        Display name (default: the system's name, or ``"controller"``).

    Returns
    -------
    Controller
        Single-rate (ZOH at Ts), or lifted to Ts with m output segments behind a stage.

    Raises
    ------
    ConfigError
        With the reason (MIMO, improper, dt differs from Ts, continuous without ``method``).
    """
    if isinstance(controller, Controller):
        if not np.isclose(controller.sample_time, sample_time, rtol=DT_RTOL, atol=0.0):
            raise ConfigError(
                f"controller '{controller.name}' runs at Ts = {controller.sample_time:.10g} s but "
                f"the plant samples at Ts = {sample_time:.10g} s"
            )
        return controller
    if isinstance(controller, Series):
        ctrl = as_controller(controller.first, sample_time, method, name)
        for st in controller.stages:
            ctrl = ctrl.followed_by(*st.matrices(), st.rate_multiple)
        return ctrl
    if isinstance(controller, Stage):
        raise ConfigError(
            "a Stage runs behind a controller: use hddbench.controllers.series(pid, stage)"
        )
    A, B, C, D = system_matrices(controller, sample_time, method)
    return Controller.single_rate(A, B, C, D, sample_time, name=name or "controller")


# ---------------------------------------------------------------------------------- .mat files
#: Variable names a controller ``.mat`` file is read with unless ``variables`` renames them.
MAT_VARIABLES = ("num", "den", "A", "B", "C", "D", "Ts", "hold_segments")


@dataclass(frozen=True)
class MatSystem:
    """A SISO discrete system read from a MATLAB/Octave ``.mat`` file.

    Attributes
    ----------
    A, B, C, D : ndarray
        State space; ``C`` and ``D`` have one row, or one per entry of ``hold_segments``.
    sample_time : float or None
        ``Ts`` [s] when the file holds it (checked against the plant's by the caller).
    hold_segments : tuple of float or None
        Fractions of Ts of a lifted multirate controller (``controller.mat`` of
        ``hddbench design``).
    form : str
        ``"num/den"`` or ``"A, B, C, D"``: what the file held.
    """

    A: NDArray[np.float64]
    B: NDArray[np.float64]
    C: NDArray[np.float64]
    D: NDArray[np.float64]
    sample_time: float | None
    hold_segments: tuple[float, ...] | None
    form: str

    def matrices(self) -> Matrices:
        """``(A, B, C, D)``."""
        return self.A, self.B, self.C, self.D


_SAVE_V7 = ("Octave: [num, den] = tfdata(Cd, 'v'); save('-v7', 'c.mat', 'num', 'den', 'Ts'); "
            "MATLAB: save c.mat num den Ts -v7")


def _refuse_octave_text(head: bytes, where: str, key: str) -> None:
    """Octave's default ``save`` format is text (``# Created by Octave ...``), not MAT
    (``head``: the file's first bytes, already read as a regular file of bounded size)."""
    if head.startswith((b"# Created by Octave", b"# name:")):
        raise ConfigError(
            "this is Octave's text format (the default of Octave's save), not a MAT file: save "
            f"with -v7, e.g. {_SAVE_V7}", where, key)


def _refuse_objects(data: dict[str, Any], names: dict[str, str], where: str, key: str) -> None:
    """A ``tf``/``ss`` object saved as it is (a class object in the file) holds no plain
    arrays hddbench can read: name it and say how to save its coefficients."""
    wanted = set(names.values())
    for name, value in data.items():
        cls = getattr(value, "classname", None)  # an Octave/MATLAB old-style class object
        if cls is None and type(value).__name__ == "MatlabOpaque":  # a MATLAB classdef object
            cls = "MATLAB class"
        if name.startswith("__") or cls is None:
            continue
        if name not in wanted and wanted & set(data):
            continue  # the arrays asked for are there too: the object is not needed
        if str(cls).lower() == "ss":
            how = (f"its matrices as plain arrays, e.g. Octave [A, B, C, D] = ssdata({name}); "
                   "save('-v7', 'c.mat', 'A', 'B', 'C', 'D', 'Ts')")
        else:
            how = (f"its coefficients as plain arrays, e.g. Octave [num, den] = tfdata({name}, "
                   "'v'); save('-v7', 'c.mat', 'num', 'den', 'Ts')")
        raise ConfigError(
            f"variable '{name}' is a '{cls}' object (a control toolbox system saved as it is), "
            f"which hddbench cannot read from a .mat file: save {how}", where, key)


def load_mat_system(path: Any, variables: dict[str, str] | None = None,
                    key: str = "file") -> MatSystem:
    """Read a controller saved by MATLAB/Octave: ``num``/``den`` or ``A``, ``B``, ``C``, ``D``.

    Octave: ``[num, den] = tfdata(Cd, 'v'); save('-v7', 'c.mat', 'num', 'den', 'Ts')`` or
    ``[A, B, C, D] = ssdata(Cd); save('-v7', 'c.mat', 'A', 'B', 'C', 'D', 'Ts')``
    (MATLAB: ``save c.mat ... -v7``).  ``Ts`` and ``hold_segments`` are optional.

    Parameters
    ----------
    path : path
        The ``.mat`` file (MAT v5/v7; v7.3 HDF5 files are refused with advice).
    variables : dict, optional
        Names in the file for ``num``, ``den``, ``A``, ``B``, ``C``, ``D``, ``Ts``,
        ``hold_segments``, e.g. ``{"num": "Nc", "den": "Dc"}``.
    key : str
        Where the file is named in the config, for error messages.

    Raises
    ------
    ConfigError
        Unreadable file, missing variables (listing those it holds), MIMO or improper.
    """
    where = str(path)
    names = {v: v for v in MAT_VARIABLES}
    unknown = sorted(set(variables or {}) - set(MAT_VARIABLES))
    if unknown:
        raise ConfigError(
            f"unknown variable role(s) {unknown} (allowed: {', '.join(MAT_VARIABLES)})",
            where,
            "variables",
        )
    names.update(variables or {})
    # header, element sizes and array flags checked before anything is inflated or parsed
    raw = read_user_bytes(Path(where), MAX_MAT_BYTES, None, key, ".mat file")
    _refuse_octave_text(raw[:64], where, key)
    check_mat_bytes(raw, where, key)
    data = load_mat_bytes(raw, where, key)
    held = sorted(k for k in data if not k.startswith("__"))
    _refuse_objects(data, names, where, key)

    def get(role: str) -> NDArray[np.float64] | None:
        name = names[role]
        if name not in data:
            return None
        return real_array(data[name], f"variable '{name}' ({role})", where, key)

    num, den = get("num"), get("den")
    abcd = [get(r) for r in "ABCD"]
    what = f"{where}"
    if num is not None and den is not None:
        A, B, C, D = _tf_matrices(num, den, what)
        form = "num/den"
    elif abcd[3] is not None:
        D = np.atleast_2d(abcd[3])
        A_, B_, C_ = abcd[:3]
        if A_ is None or A_.size == 0:
            A = np.zeros((0, 0))
            B = np.zeros((0, D.shape[1]))
            C = np.zeros((D.shape[0], 0))
        elif B_ is None or C_ is None:
            raise ConfigError(
                f"has '{names['A']}' but not '{names['B']}' and '{names['C']}' (file holds: "
                f"{', '.join(held) or 'nothing'})",
                where,
                key,
            )
        else:
            A, B, C = np.atleast_2d(A_), np.atleast_2d(B_), np.atleast_2d(C_)
        form = "A, B, C, D"
    else:
        raise ConfigError(
            f"no variables '{names['num']}' and '{names['den']}' nor '{names['A']}', "
            f"'{names['B']}', '{names['C']}', '{names['D']}' (file holds: "
            f"{', '.join(held) or 'nothing'}); name them with 'variables:', e.g. "
            "{num: Nc, den: Dc}",
            where,
            key,
        )
    hs = get("hold_segments")
    segs = tuple(float(s) for s in hs.ravel()) if hs is not None else None
    rows = len(segs) if segs else 1
    n = A.shape[0]
    if A.shape != (n, n):
        raise ConfigError(f"'{names['A']}' must be square, got shape {A.shape}", where, key)
    if B.shape[1] != 1 or D.shape[1] != 1:
        raise ConfigError(
            f"the system has {max(B.shape[1], D.shape[1])} inputs; hddbench controllers are SISO "
            "(input e = -PES, output the actuator current)",
            where,
            key,
        )
    if C.shape[0] != rows or D.shape[0] != rows:
        extra = f" (one per hold segment of {names['hold_segments']})" if segs else ""
        raise ConfigError(
            f"the system has {max(C.shape[0], D.shape[0])} outputs but {rows} expected{extra}; "
            "hddbench controllers are SISO (input e = -PES, output the actuator current)",
            where,
            key,
        )
    if B.shape[0] != n or C.shape[1] != n:
        raise ConfigError(
            f"inconsistent sizes: A {A.shape}, B {B.shape}, C {C.shape}, D {D.shape}", where, key
        )
    ts = get("Ts")
    sample_time = float(ts.ravel()[0]) if ts is not None and ts.size else None
    return MatSystem(A, B, C, D, sample_time, segs, form)


def check_mat_sample_time(system: MatSystem, sample_time: float, where: str, key: str) -> None:
    """Raise when the file's ``Ts`` differs from the rate the system must run at.

    Parameters
    ----------
    system : MatSystem
        What :func:`load_mat_system` read.
    sample_time : float
        The rate the stage runs at [s] (the plant's Ts, or Ts / m for a stage 2).
    where, key : str
        The file and the variable, for the message.

    Raises
    ------
    ConfigError
        Naming both sample times.
    """
    if system.sample_time is None:
        return
    if not np.isclose(system.sample_time, sample_time, rtol=DT_RTOL, atol=0.0):
        raise ConfigError(
            f"the file's Ts = {system.sample_time:.10g} s but this stage runs at "
            f"{sample_time:.10g} s (the plant's Ts, divided by rate_multiple for stage2)",
            where,
            key,
        )
