"""A user's controller given as coefficients: a stage at Ts, optionally a stage at Ts/m behind it.

YAML (``kind: discrete``)::

    stage1:                  # at Ts, the benchmark's sys_C1
      num: [0.0432, -0.0853, 0.0420]      # z-polynomials, highest power first
      den: [1, -1, 0]
      # or A, B, C, D; C and D may have r rows with hold_segments (a multirate controller)
      # hold_segments: [0.74, 0.16, 0.05, 0.05]
    stage2:                  # optional, the benchmark's sys_C2
      rate_multiple: 2       # runs at Ts / 2
      sections:              # in series, each num/den or A, B, C, D
        - {A: [[1.606, -0.8177], [1, 0]], B: [0.935, 0], C: [-0.1059, 0.1206], D: 0.935}

Either stage may come from a MATLAB/Octave ``.mat`` file (relative to the YAML file) holding
``num``/``den`` or ``A``, ``B``, ``C``, ``D`` and optionally ``Ts`` (checked: the plant's Ts for
stage1, Ts / rate_multiple for stage2) and ``hold_segments``; ``variables`` renames them::

    stage1: {file: my_controller.mat, variables: {num: Nc, den: Dc}}
    stage2: {rate_multiple: 2, file: notches.mat}

``controller.mat`` written by ``hddbench design`` is such a file.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any, Literal

import numpy as np
from pydantic import BaseModel, ConfigDict, Field, model_serializer, model_validator

from ..errors import ConfigError
from ..plants import PlantSet
from .base import Controller, HoldSchedule, tf_to_ss
from .baseline import series_state_space
from .interop import MatSystem, check_mat_sample_time, load_mat_system

__all__ = ["LinearSection", "Stage2", "DiscreteConfig", "design"]

Matrix = list[list[float]] | list[float] | float

#: Keys left out of the resolved config while unset, so configs without a .mat file keep the
#: resolved form (and config hash) they had before files were accepted.
_FILE_KEYS = ("file", "variables")


def _drop_unset_file_keys(data: dict[str, Any]) -> dict[str, Any]:
    return {k: v for k, v in data.items() if not (k in _FILE_KEYS and v is None)}


class LinearSection(BaseModel):
    """A SISO discrete section: ``num``/``den`` or ``A``, ``B``, ``C``, ``D``."""

    model_config = ConfigDict(extra="forbid", frozen=True)
    num: list[float] | None = None
    den: list[float] | None = None
    A: Matrix | None = None
    B: Matrix | None = None
    C: Matrix | None = None
    D: Matrix | None = None
    hold_segments: list[float] | None = Field(
        None, description="fractions of Ts, one per output row of C/D (stage1 only)"
    )
    file: str | None = Field(None, description="MATLAB/Octave .mat file with num/den or A..D")
    variables: dict[str, str] | None = Field(
        None, description="names in the file: num, den, A, B, C, D, Ts, hold_segments"
    )

    @model_serializer(mode="wrap")
    def _serialise(self, handler: Any) -> dict[str, Any]:
        return _drop_unset_file_keys(handler(self))

    @model_validator(mode="after")
    def _one_form(self) -> LinearSection:
        tf = self.num is not None or self.den is not None
        ss = any(getattr(self, k) is not None for k in "ABCD")
        if self.file is not None:
            if tf or ss:
                raise ValueError("give either file or coefficients (num/den, A..D), not both")
            return self
        if self.variables is not None:
            raise ValueError("variables names the arrays of a .mat file: give file too")
        if tf and ss:
            raise ValueError("give either num/den or A, B, C, D, not both")
        if tf and (self.num is None or self.den is None):
            raise ValueError("a transfer function needs both num and den")
        if not tf and not ss:
            raise ValueError("give num/den or A, B, C, D")
        if ss and self.D is None:
            raise ValueError("a state space needs at least D (and A, B, C when it has states)")
        if tf:
            tf_to_ss(self.num or [], self.den or [])  # raises on an improper or zero denominator
        return self

    def load(self) -> MatSystem:
        """The system in :attr:`file` (the config resolved it relative to its YAML file)."""
        assert self.file is not None
        return load_mat_system(self.file, self.variables)

    def matrices(self) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """(A, B, C, D) with B a column and C, D one row per output."""
        if self.file is not None:
            return self.load().matrices()
        if self.num is not None:
            return tf_to_ss(self.num, self.den or [])
        D = np.atleast_2d(np.asarray(self.D, float))
        if D.shape[1] != 1:
            D = D.reshape(-1, 1)
        r = D.shape[0]
        if self.A is None:
            return np.zeros((0, 0)), np.zeros((0, 1)), np.zeros((r, 0)), D
        A = np.atleast_2d(np.asarray(self.A, float))
        n = A.shape[0]
        if A.shape != (n, n):
            raise ConfigError(f"A must be square, got shape {A.shape}")
        B = np.asarray(self.B if self.B is not None else np.zeros(n), float).reshape(-1, 1)
        C = np.atleast_2d(np.asarray(self.C if self.C is not None else np.zeros(n), float))
        if B.shape[0] != n:
            raise ConfigError(f"B must have {n} entries (one per state), got {B.shape[0]}")
        if C.shape != (r, n):
            raise ConfigError(f"C must be {r} x {n} (outputs x states), got {C.shape}")
        return A, B, C, D


class Stage2(BaseModel):
    """Sections in series, run at ``Ts / rate_multiple`` behind stage 1."""

    model_config = ConfigDict(extra="forbid", frozen=True)
    rate_multiple: int = Field(2, ge=1)
    sections: list[LinearSection] | None = Field(None, min_length=1)
    file: str | None = Field(None, description=".mat file of the whole stage at Ts/m")
    variables: dict[str, str] | None = None

    @model_serializer(mode="wrap")
    def _serialise(self, handler: Any) -> dict[str, Any]:
        return _drop_unset_file_keys(handler(self))

    @model_validator(mode="after")
    def _one_source(self) -> Stage2:
        if (self.sections is None) == (self.file is None):
            raise ValueError("give either sections or file (a .mat file of the stage)")
        return self

    def parts(self) -> list[LinearSection]:
        """The sections in series (one from :attr:`file`)."""
        if self.file is not None:
            return [LinearSection(file=self.file, variables=self.variables)]
        assert self.sections is not None
        return list(self.sections)


class DiscreteConfig(BaseModel):
    """``kind: discrete``: a controller given as coefficients (module docstring)."""

    model_config = ConfigDict(extra="forbid", frozen=True)
    kind: Literal["discrete"]
    name: str = "discrete"
    description: str = ""
    stage1: LinearSection
    stage2: Stage2 | None = None

    def with_base(self, base: Path, source: str, prefix: str = "") -> DiscreteConfig:
        """Resolve ``file`` entries relative to ``base`` and check they can be read.

        Raises
        ------
        ConfigError
            Naming ``source`` and the key of the file (``stage1.file``, ``stage2.file``).
        """
        from ..errors import ConfigError

        def resolve(file: str | None, variables: dict[str, str] | None, key: str) -> str | None:
            if file is None:
                return None
            path = (Path(base) / file).resolve()
            full = ".".join(filter(None, [prefix, key]))
            if not path.is_file():
                raise ConfigError(f".mat file '{file}' not found (relative to {base})", source,
                                  full)
            try:
                load_mat_system(path, variables)
            except ConfigError as exc:
                raise ConfigError(f"{path.name}: {exc.detail}", source, full) from None
            return str(path)

        s1 = self.stage1
        stage1 = s1.model_copy(update={"file": resolve(s1.file, s1.variables, "stage1.file")})
        stage2 = self.stage2
        if stage2 is not None:
            stage2 = stage2.model_copy(
                update={"file": resolve(stage2.file, stage2.variables, "stage2.file")}
            )
            if stage2.sections is not None:
                secs = [
                    sec.model_copy(update={"file": resolve(
                        sec.file, sec.variables, f"stage2.sections.{i}.file")})
                    for i, sec in enumerate(stage2.sections)
                ]
                stage2 = stage2.model_copy(update={"sections": secs})
        return self.model_copy(update={"stage1": stage1, "stage2": stage2})


def _checked_matrices(
    section: LinearSection, sample_time: float, key: str
) -> tuple[tuple[np.ndarray, ...], tuple[float, ...] | None]:
    """Matrices of a section and the file's hold segments, its ``Ts`` checked."""
    if section.file is None:
        return section.matrices(), None
    mat = section.load()
    check_mat_sample_time(mat, sample_time, section.file, key)
    return mat.matrices(), mat.hold_segments


def design(cfg: DiscreteConfig, plants: PlantSet) -> Controller:
    """Build the controller at the plant set's Ts (nothing to design: coefficients are given)."""
    Ts = plants.timing.sample_time
    (A, B, C, D), file_segs = _checked_matrices(cfg.stage1, Ts, "Ts")
    r = C.shape[0]
    segs = cfg.stage1.hold_segments or (list(file_segs) if file_segs else None)
    if segs is None:
        if r != 1:
            raise ConfigError(f"stage1 has {r} output rows: give hold_segments with {r} entries")
        hold = HoldSchedule((1.0,))
    else:
        if len(segs) != r:
            raise ConfigError(f"hold_segments has {len(segs)} entries but C/D have {r} rows")
        hold = HoldSchedule(tuple(segs))
    ctrl = Controller(A, B, C, D, Ts, hold, cfg.name, "discrete", {"description": cfg.description})
    if cfg.stage2 is not None:
        m = cfg.stage2.rate_multiple
        sections = [_checked_matrices(s, Ts / m, "Ts")[0] for s in cfg.stage2.parts()]
        if any(s[2].shape[0] != 1 for s in sections):
            raise ConfigError("stage2 sections must be single-output")
        ctrl = ctrl.followed_by(*series_state_space(sections), m)  # type: ignore[arg-type]
    return ctrl
