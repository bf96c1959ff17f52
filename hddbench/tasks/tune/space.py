"""The search space: ``--vary KEY=LO:HI[:log]`` with KEY a dotted path into the controller config.

``controller.tau``, ``controller.alpha.1`` (list index), ``controller.wt_sections.2.zeta_den``:
any numeric value of the experiment's resolved controller config (the mapping a controller YAML
holds, ``kind`` and every key with its default), so every controller kind is tunable without
code per kind.  A candidate is the unit cube ``[0, 1]^d`` mapped to the ranges (linearly, or
geometrically with ``:log``); an integer-valued key is rounded.
"""

from __future__ import annotations

import copy
import difflib
import math
import re
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

from ...errors import ConfigError

__all__ = ["Parameter", "SearchSpace", "parse_vary", "numeric_paths", "controller_data"]

_PREFIX = "controller."


@dataclass(frozen=True)
class Parameter:
    """One tuned key: its path, range and scale (``lo < hi``; ``log`` needs ``lo > 0``)."""

    key: str
    lo: float
    hi: float
    log: bool = False
    integer: bool = False

    def value(self, u: float) -> float:
        """The key's value at ``u`` in [0, 1]."""
        u = min(max(float(u), 0.0), 1.0)
        if self.log:
            v = math.exp(math.log(self.lo) + u * (math.log(self.hi) - math.log(self.lo)))
        else:
            v = self.lo + u * (self.hi - self.lo)
        return float(round(v)) if self.integer else v

    def unit(self, value: float) -> float:
        """The inverse of :meth:`value` (clipped to [0, 1])."""
        if self.log:
            u = (math.log(value) - math.log(self.lo)) / (math.log(self.hi) - math.log(self.lo))
        else:
            u = (value - self.lo) / (self.hi - self.lo)
        return min(max(u, 0.0), 1.0)

    @property
    def spec(self) -> str:
        """``KEY=LO:HI[:log]`` as given."""
        return f"{self.key}={self.lo:g}:{self.hi:g}" + (":log" if self.log else "")


def controller_data(cfg: Any) -> dict[str, Any]:
    """The experiment's controller config as plain data (``kind``, every key, ``plant``)."""
    data: dict[str, Any] = cfg.controller.as_data()
    return data


def numeric_paths(data: Any, prefix: str = "controller") -> dict[str, float]:
    """Every numeric leaf of ``data`` by dotted path (list items by index)."""
    out: dict[str, float] = {}
    if isinstance(data, dict):
        items: Any = data.items()
    elif isinstance(data, list):
        items = enumerate(data)
    else:
        if isinstance(data, (int, float)) and not isinstance(data, bool):
            out[prefix] = float(data)
        return out
    for k, v in items:
        out.update(numeric_paths(v, f"{prefix}.{k}"))
    return out


def _lookup(data: Any, parts: list[str]) -> Any:
    node = data
    for p in parts:
        if isinstance(node, dict) and p in node:
            node = node[p]
        elif isinstance(node, list) and re.fullmatch(r"\d+", p) and int(p) < len(node):
            node = node[int(p)]
        else:
            raise KeyError(p)
    return node


def _assign(data: Any, parts: list[str], value: float) -> None:
    node = data
    for p in parts[:-1]:
        node = node[int(p)] if isinstance(node, list) else node[p]
    last = parts[-1]
    if isinstance(node, list):
        node[int(last)] = value
    else:
        node[last] = value


_NUMBER = r"[-+]?(?:\d+\.?\d*|\.\d+)(?:[eE][-+]?\d+)?"
_VARY = re.compile(rf"^\s*([^=\s]+)\s*=\s*({_NUMBER})\s*:\s*({_NUMBER})\s*(?::\s*(log|lin))?\s*$")


def parse_vary(text: str, data: dict[str, Any]) -> Parameter:
    """``KEY=LO:HI[:log]`` against the controller config ``data`` (:func:`controller_data`).

    Raises
    ------
    ConfigError
        Malformed text, an unknown KEY (naming the closest valid path), a key that is not a
        number, ``LO >= HI``, or ``:log`` with ``LO <= 0``.
    """
    m = _VARY.match(text)
    if not m:
        raise ConfigError(
            f"'{text}' is not KEY=LO:HI or KEY=LO:HI:log (e.g. controller.tau=0.001:0.003:log)",
            "--vary",
        )
    key, lo, hi, scale = m.group(1), float(m.group(2)), float(m.group(3)), m.group(4)
    if not key.startswith(_PREFIX):
        key = _PREFIX + key if not key.startswith("controller") else key
    parts = key[len(_PREFIX) :].split(".") if key.startswith(_PREFIX) else []
    valid = numeric_paths(data)
    try:
        value = _lookup(data, parts) if parts else data
    except KeyError:
        close = difflib.get_close_matches(key, list(valid), n=1, cutoff=0.0)
        hint = f"; did you mean '{close[0]}'?" if close else ""
        raise ConfigError(
            f"unknown key '{key}' in the {data.get('kind')} controller config{hint}", "--vary"
        ) from None
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        shown = value if not isinstance(value, (dict, list)) else type(value).__name__
        raise ConfigError(
            f"'{key}' is not a number (it is {shown!r}); numeric keys of this config: "
            + ", ".join(list(valid)[:12])
            + (" ..." if len(valid) > 12 else ""),
            "--vary",
        )
    if not lo < hi:
        raise ConfigError(f"'{key}': LO must be < HI, got {lo:g}:{hi:g}", "--vary")
    log = scale == "log"
    if log and lo <= 0:
        raise ConfigError(f"'{key}': a :log range needs LO > 0, got {lo:g}", "--vary")
    return Parameter(key, lo, hi, log, isinstance(value, int))


@dataclass(frozen=True)
class SearchSpace:
    """The tuned parameters over a base controller config."""

    base: dict[str, Any]
    parameters: tuple[Parameter, ...]

    @property
    def dimension(self) -> int:
        """d."""
        return len(self.parameters)

    def values(self, u: NDArray[np.float64]) -> dict[str, float]:
        """Key -> value at the unit-cube point ``u``."""
        return {p.key: p.value(x) for p, x in zip(self.parameters, u, strict=True)}

    def config(self, values: dict[str, float]) -> dict[str, Any]:
        """The base controller config with ``values`` put in (a deep copy)."""
        data = copy.deepcopy(self.base)
        for key, v in values.items():
            _assign(data, key[len(_PREFIX) :].split("."), v)
        return data

    def start(self) -> NDArray[np.float64]:
        """The base config's own values as a unit-cube point (clipped into the ranges)."""
        return np.array(
            [p.unit(float(_lookup(self.base, p.key[len(_PREFIX) :].split("."))))
             for p in self.parameters]
        )
