"""``scipy.signal.lfilter`` of one sequence, without the price of importing scipy.signal.

Importing scipy.signal costs 0.6-1 s with scipy 1.17 (it imports scipy.stats and rewrites about
800 docstrings at import), more than the whole demo simulation.  The flutter sequences must be
lfilter's own bits: every figure and regression baseline depends on them, and another filter
(another order of the same additions) gives other bits.  For a real 1-D float64 sequence, a
denominator of more than one coefficient and no initial state, ``lfilter(b, a, x)`` is exactly
one call of its compiled kernel ``_linear_filter(b, a, x, axis)`` (direct form II transposed)
in the extension module ``scipy.signal._sigtools``, whose initialisation needs only numpy.

:func:`lfilter` loads that extension module from scipy's installation by its file and calls the
kernel.  The module and its signature are scipy's private API: if either is missing or changed
(another scipy), or the call is outside the case above, it calls ``scipy.signal.lfilter``
itself, so the result is always lfilter's.  tests/test_disturbances.py asserts that both
routes give identical bits.
"""

from __future__ import annotations

import importlib.machinery
import importlib.util
from collections.abc import Callable
from functools import lru_cache
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

__all__ = ["lfilter", "compiled_kernel"]

_KERNEL_MODULE = "scipy.signal._sigtools"


@lru_cache(maxsize=1)
def compiled_kernel() -> Callable[..., Any] | None:
    """scipy's compiled ``_linear_filter``, loaded without the scipy.signal package, or None.

    None when scipy.signal's directory holds no ``_sigtools`` extension module or the module
    has no ``_linear_filter`` (then :func:`lfilter` calls ``scipy.signal.lfilter``).
    """
    scipy_spec = importlib.util.find_spec("scipy")
    if scipy_spec is None or scipy_spec.origin is None:
        return None
    signal_dir = Path(scipy_spec.origin).parent / "signal"
    for suffix in importlib.machinery.EXTENSION_SUFFIXES:
        path = signal_dir / f"_sigtools{suffix}"
        if not path.is_file():
            continue
        loader = importlib.machinery.ExtensionFileLoader(_KERNEL_MODULE, str(path))
        spec = importlib.util.spec_from_file_location(_KERNEL_MODULE, path, loader=loader)
        if spec is None:
            return None
        try:
            module = importlib.util.module_from_spec(spec)
            loader.exec_module(module)
        except ImportError:
            return None
        kernel = getattr(module, "_linear_filter", None)
        return kernel if callable(kernel) else None
    return None


def lfilter(b: ArrayLike, a: ArrayLike, x: ArrayLike) -> NDArray[np.float64]:
    """``scipy.signal.lfilter(b, a, x)`` of a real sequence from zero initial state.

    Parameters
    ----------
    b, a : array_like
        Numerator and denominator coefficients (descending powers of z; ``a[0] != 0``).
    x : array_like
        The input sequence.

    Returns
    -------
    ndarray
        The output, of x's shape: lfilter's bits (module docstring).
    """
    b_arr = np.array(b, dtype=float, ndmin=1)
    a_arr = np.array(a, dtype=float, ndmin=1)
    x_arr = np.asarray(x)
    kernel = compiled_kernel()
    if (
        kernel is not None
        and b_arr.ndim == 1
        and a_arr.ndim == 1
        and a_arr.size > 1
        and x_arr.ndim == 1
        and x_arr.dtype == np.float64
    ):
        try:
            out = kernel(b_arr, a_arr, x_arr, -1)
        except (TypeError, ValueError):  # another private signature: take the public route
            out = None
        if isinstance(out, np.ndarray) and out.shape == x_arr.shape:
            return out
    from scipy.signal import lfilter as scipy_lfilter

    return np.asarray(scipy_lfilter(b, a, x))
