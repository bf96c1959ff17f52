"""Feedforward inputs of a seek: a table at Ts and its nominal trajectory, from a file or FSC.

The toolbox's ``fscsim`` feeds the table ``U`` through a From Workspace block at Ts without
interpolation, holding the final value after the table ends (BENCHMARK.md "The second problem").
A :class:`FeedforwardInput` is that table for one seek distance, with the designer's nominal
head position at ``t = k Ts`` (the reference trajectory of a two-degree-of-freedom loop).
"""

from __future__ import annotations

import io
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from ...errors import ConfigError
from ..nss_common.plants import PlantSet

__all__ = ["FeedforwardInput", "read_table", "table_feedforward", "build_feedforward",
           "feedforward_records"]


@dataclass(frozen=True)
class FeedforwardInput:
    """One seek's feedforward, sampled at Ts.

    Attributes
    ----------
    name : str
    distance_track : float
        Target position [track] (the head starts at 0).
    control : ndarray (n,)
        Input [A] held over ``[k Ts, (k+1) Ts)``; after the table the last value is held.
    reference : ndarray (n,)
        Nominal head position [track] at ``k Ts``; after the table it stays at
        ``distance_track``.
    info : dict
        Designer record (cost, N, design model, ...), JSON-serialisable.
    """

    name: str
    distance_track: float
    control: NDArray[np.float64]
    reference: NDArray[np.float64]
    info: dict[str, Any] = field(default_factory=dict, compare=False)

    def held(self, periods: int) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """Input [A] and reference [track] over ``periods`` samples (final values held)."""
        n = self.control.size
        if n > periods:
            raise ConfigError(
                f"feedforward '{self.name}' has {n} samples but the seek lasts only {periods} "
                "periods; lengthen seek.duration_s or shorten the table"
            )
        u = np.full(periods, self.control[-1])
        u[:n] = self.control
        ref = np.full(periods, self.distance_track)
        ref[:n] = self.reference
        return u, ref

    def scaled(self, distance_track: float) -> FeedforwardInput:
        """The same seek scaled to another distance (the loop is linear)."""
        s = distance_track / self.distance_track
        return FeedforwardInput(self.name, distance_track, self.control * s, self.reference * s,
                                {**self.info, "scaled_from_track": self.distance_track})


def read_table(path: Path, source: str, key: str) -> dict[str, NDArray[np.float64]]:
    """Columns of a ``.csv`` (header row, ``#`` comment lines) or arrays of a ``.npz``."""
    try:
        if path.suffix == ".npz":  # headers checked first: real arrays only (hddbench.npz_files)
            from ...npz_files import read_table_arrays

            return read_table_arrays(path, source, f"{key}.file")
        lines = [ln for ln in path.read_text().splitlines() if ln.strip() and
                 not ln.lstrip().startswith("#")]
        data = np.genfromtxt(io.StringIO("\n".join(lines)), delimiter=",", names=True,
                             dtype=float, deletechars="")
    except (OSError, ValueError) as exc:
        raise ConfigError(f"cannot read feedforward table {path.name} ({exc})", source,
                          f"{key}.file") from None
    names = data.dtype.names or ()
    return {n: np.atleast_1d(np.asarray(data[n], float)) for n in names}


def table_feedforward(spec: Any, distance_track: float) -> FeedforwardInput:
    """The table of a :class:`~hddbench.problems.nss_seek.config.TableFeedforward` at one distance.

    Raises
    ------
    ConfigError
        A missing column, NaN or infinite entries, columns of different lengths, a length that
        differs from ``samples``, or no distance to scale by.
    """
    cfg, source, key = spec.config, spec.source, spec.key
    cols = read_table(spec.path, source, key)

    def column(name: str, what: str) -> NDArray[np.float64]:
        if name not in cols:
            raise ConfigError(f"{what} column '{name}' is not in {spec.path.name} (columns: "
                              f"{', '.join(cols) or 'none'})", source, f"{key}.{what}")
        v = cols[name]
        if v.size == 0:
            raise ConfigError(f"{what} column '{name}' is empty", source, f"{key}.{what}")
        bad = np.flatnonzero(~np.isfinite(v))
        if bad.size:
            raise ConfigError(f"{what} column '{name}' has a NaN or infinite entry at sample "
                              f"{int(bad[0])}", source, f"{key}.{what}")
        return v

    u = column(cfg.column, "column")
    if cfg.samples is not None and u.size != cfg.samples:
        raise ConfigError(f"column '{cfg.column}' has {u.size} samples, the config expects "
                          f"{cfg.samples}", source, f"{key}.samples")
    ref = None
    if cfg.reference is not None:
        ref = column(cfg.reference, "reference")
        if ref.size != u.size:
            raise ConfigError(f"reference column '{cfg.reference}' has {ref.size} samples but "
                              f"column '{cfg.column}' has {u.size}: they must match", source,
                              f"{key}.reference")
    dist = cfg.distance_track
    if dist is None:
        if ref is None or ref[-1] == 0.0:
            raise ConfigError("give distance_track (the seek the table was designed for) or a "
                              "reference column ending at the target", source, key)
        dist = float(ref[-1])
    if ref is None:
        ref = np.full(u.size, dist)  # no nominal trajectory: the reference is the target
    info = {"kind": "table", "file": cfg.file, "column": cfg.column,
            "reference": cfg.reference, "table_distance_track": dist, "samples": int(u.size)}
    return FeedforwardInput(spec.name, dist, u, ref, info).scaled(distance_track)


def build_feedforward(spec: Any, plants: PlantSet, distance_track: float) -> FeedforwardInput:
    """The feedforward of one spec (table replay or FSC design) for one seek distance."""
    from .config import TableFeedforward

    if isinstance(spec.config, TableFeedforward):
        return table_feedforward(spec, distance_track)
    from .fsc import design_fsc

    return design_fsc(spec, plants.timing, distance_track)


def feedforward_records(ffs: list[FeedforwardInput]) -> list[dict[str, Any]]:
    """The feedforward entries of ``design.json``: designer record, table and reference."""
    return [{"name": f.name, "distance_track": f.distance_track, **f.info,
             "control_a": f.control.tolist(), "reference_track": f.reference.tolist()}
            for f in ffs]
