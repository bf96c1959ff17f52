"""Limits checked before any work: a run's peak memory and the problem sizes of the loop.

A run's memory is estimated from its size before anything is designed or simulated, and again
once the loop order is known, and refused (exit 2) when it exceeds the limit (``--max-memory``,
default half of the machine's RAM)::

    this run needs about 13.2 GiB (30 cases x 2 seeds x 20000 revolutions, loop order 24,
    8 intersample points, PES of every case and seed kept); the limit is 11.7 GiB; ...

The estimate follows the streamed evaluation of :mod:`hddbench.problems.nss_tf.streaming`: the kept
signals
(float32), the disturbance sequences of one group of seeds, the simulation of one group of
cases (float64 PES and the engine's working arrays) and the closed loops.  The groups are fixed
by the problem's size only (:func:`stream_plan`), never by the limit or the machine, so a
config's figures are the same bits everywhere.

Problem-size limits (:data:`MAX_RATE_MULTIPLE`, :data:`MAX_HOLD_SEGMENTS`,
:data:`MAX_CONTROLLER_ORDER`, :data:`MAX_CELLS`) bound what one period of the lifted loop may
hold; :func:`size_problem` words a refusal with the limit and the cost it prevents.
"""

from __future__ import annotations

import math
import re
from dataclasses import dataclass

from .errors import ConfigError, HddbenchError

__all__ = [
    "MemoryLimitError",
    "MemoryEstimate",
    "RunSize",
    "StreamPlan",
    "KEEP_SIGNALS",
    "MAX_RATE_MULTIPLE",
    "MAX_HOLD_SEGMENTS",
    "MAX_CONTROLLER_ORDER",
    "MAX_CELLS",
    "MAX_SEED",
    "MAX_TUNE_BUDGET",
    "MAX_TUNE_CANDIDATES",
    "parse_memory",
    "format_bytes",
    "physical_memory",
    "default_memory_limit",
    "resolve_memory_limit",
    "stream_plan",
    "estimate_run_memory",
    "check_memory",
    "figures_bytes",
    "problem_estimate",
    "estimate_sweep_memory",
    "size_problem",
    "order_problem",
    "segments_problem",
    "rate_problem",
    "cells_problem",
]

KiB, MiB, GiB = 1024, 1024**2, 1024**3

#: Which PES signals a run folder keeps (float32): only the nominal case's first seed (what the
#: report draws), every case's first seed (default), or every case and seed.
KEEP_SIGNALS = ("nominal", "first-seed", "all-seeds")

#: Seeds of one simulation group hold at most this many samples in all (seed-samples); runs
#: below it (every CI experiment and the demo) simulate all their seeds in one batch.  A
#: seed's last bits depend on the batch it is simulated in, so this is a constant of the code,
#: not of the machine or of the limit.
SEED_GROUP_SAMPLES = 2**21
#: Working memory of one group of cases (float64 PES, engine arrays) [bytes].
CASE_GROUP_BYTES = 256 * MiB
#: Interpreter, numpy, scipy and the rest of the process before any array [bytes].
BASE_BYTES = 160 * MiB
#: The blocked engine's block length L and time chunk [periods] (hddbench.core.simulate defaults).
_BLOCK, _CHUNK = 24, 4096

#: Largest seed (numpy seeds are unsigned; 32 bits keep them portable): simulation seeds and
#: the tune optimiser's.
MAX_SEED = 2**32 - 1
#: Most predictor evaluations of one ``tune`` search and designs it simulates.
MAX_TUNE_BUDGET = 100_000
MAX_TUNE_CANDIDATES = 50

#: Largest stage-2 rate multiple m (Ts/m): every sub-period is a hold segment of the loop.
MAX_RATE_MULTIPLE = 256
#: Largest number of hold segments per Ts (the paper's fine generalized hold has 32).
MAX_HOLD_SEGMENTS = 256
#: Largest controller order (number of states).
MAX_CONTROLLER_ORDER = 200
#: Largest number of sampled-data H-inf cells per period (the paper uses 32).
MAX_CELLS = 128

_UNITS = {
    "": 1, "b": 1,
    "k": KiB, "kib": KiB, "kb": 1000,
    "m": MiB, "mib": MiB, "mb": 1000**2,
    "g": GiB, "gib": GiB, "gb": 1000**3,
    "t": 1024**4, "tib": 1024**4, "tb": 1000**4,
}


class MemoryLimitError(HddbenchError, MemoryError):
    """A run would need more memory than the limit allows (exit 2, before any work)."""


def parse_memory(text: str, source: str = "--max-memory") -> int:
    """Bytes from ``"2GiB"``, ``"1.5G"``, ``"800MB"``, ``"512M"`` or plain bytes ``"2e9"``.

    K, M, G, T and KiB, MiB, GiB, TiB are powers of 1024; kB, MB, GB, TB powers of 1000.

    Raises
    ------
    ConfigError
        Not a positive finite size with a known unit.
    """
    m = re.fullmatch(r"\s*([0-9]*\.?[0-9]+(?:[eE][+-]?[0-9]+)?)\s*([A-Za-z]*)\s*", str(text))
    unit = m.group(2).lower() if m else ""
    if m is None or unit not in _UNITS:
        raise ConfigError(
            f"'{text}' is not a memory size (use e.g. 2GiB, 1.5G, 800MB or 512MiB)", source
        )
    value = float(m.group(1)) * _UNITS[unit]
    if not math.isfinite(value) or value < 1:
        raise ConfigError(f"'{text}' must be a positive memory size", source)
    return int(value)


def format_bytes(n: float) -> str:
    """``13.2 GiB``, ``512 MiB``, ``3.1 KiB`` (binary units, 3 significant digits)."""
    for unit, size in (("TiB", 1024**4), ("GiB", GiB), ("MiB", MiB), ("KiB", KiB)):
        if n >= size:
            v = n / size
            return f"{v:.1f} {unit}" if v < 100 else f"{v:.0f} {unit}"
    return f"{int(n)} B"


def physical_memory() -> int:
    """Total RAM of this machine [bytes] (psutil: Linux, macOS and Windows alike)."""
    import psutil

    return int(psutil.virtual_memory().total)


def default_memory_limit() -> int:
    """Half of the machine's RAM [bytes]: the default of ``--max-memory``."""
    return physical_memory() // 2


def resolve_memory_limit(limit: int | str | None) -> int:
    """``limit`` in bytes (a size string is parsed); None means :func:`default_memory_limit`."""
    if limit is None:
        return default_memory_limit()
    if isinstance(limit, str):
        return parse_memory(limit)
    return int(limit)


@dataclass(frozen=True)
class RunSize:
    """What a run's memory depends on.

    Attributes
    ----------
    cases, seeds : int
    samples : int
        PES samples N per case and seed (revolutions x sectors).
    revolutions : int
    loop_order : int
        States of the largest lifted closed loop (0 when not yet known).
    hold_segments : int
        Controller output rows r per Ts.
    intersample_points : int
        Head-position grid points g per Ts.
    torque_per_sample : int
        Torque updates T per Ts.
    keep : str
        One of :data:`KEEP_SIGNALS`.
    keep_control : bool
        Whether the control input is kept too.
    analysis : bool
        Whether the loop analysis (spectra, per-source re-simulation) runs.
    """

    cases: int
    seeds: int
    samples: int
    revolutions: int
    loop_order: int = 0
    hold_segments: int = 1
    intersample_points: int = 8
    torque_per_sample: int = 2
    keep: str = "first-seed"
    keep_control: bool = False
    analysis: bool = True

    @property
    def inputs(self) -> int:
        """Loop inputs per period: sensor, output disturbance, T torque values."""
        return 2 + self.torque_per_sample

    def kept_shape(self) -> tuple[int, int]:
        """(cases, seeds) whose PES is kept."""
        if self.keep == "nominal":
            return 1, 1
        return self.cases, (self.seeds if self.keep == "all-seeds" else 1)


@dataclass(frozen=True)
class StreamPlan:
    """Cases and seeds simulated (and reduced) together.

    A seed's bits depend on its group (BLAS batches seeds), a case's never do; both depend only
    on the problem's size.
    """

    case_group: int
    seed_group: int


def _per_case_group_bytes(size: RunSize, seed_group: int) -> float:
    """Bytes one case adds to a simulation group of ``seed_group`` seeds."""
    n, r, g, nw, L = max(size.loop_order, 1), size.hold_segments, size.intersample_points, \
        size.inputs, _BLOCK
    rows = seed_group * size.samples
    pes = 8.0 * rows * (1 + (r if size.keep_control else 0))
    periods = seed_group * min(_CHUNK, size.samples)
    engine = 8.0 * periods * (3 * (1 + r) + 8 * n / L + 2 * nw + g / L)
    npc = 1 + r
    operators = 8.0 * (L * L * (npc * nw + g * nw + nw * nw) + L * n * (npc + g + 2 * nw)
                       + 6 * n * n)
    return pes + engine + operators


def stream_plan(size: RunSize) -> StreamPlan:
    """Seed and case groups of a run (deterministic in its size; module docstring)."""
    S, N = max(size.seeds, 1), max(size.samples, 1)
    seed_group = S if S * N <= SEED_GROUP_SAMPLES else max(1, SEED_GROUP_SAMPLES // N)
    per_case = _per_case_group_bytes(size, seed_group)
    case_group = int(min(max(size.cases, 1), max(1, CASE_GROUP_BYTES // per_case)))
    return StreamPlan(case_group, seed_group)


@dataclass(frozen=True)
class MemoryEstimate:
    """Estimated peak memory of a run and its parts [bytes]."""

    size: RunSize | None
    plan: StreamPlan | None
    parts: dict[str, float]
    #: What the size is made of and what to change, in a problem's own words (its size knobs);
    #: empty for a track-following run, which :meth:`describe` words from ``size``.
    text: str = ""
    advice: tuple[str, ...] = ()

    @property
    def total(self) -> float:
        """Peak [bytes]."""
        return float(sum(self.parts.values()))

    def describe(self) -> str:
        """``30 cases x 2 seeds x 20000 revolutions, loop order 24, ...``."""
        if self.text or self.size is None:
            return self.text
        s = self.size
        kept = {"nominal": "PES of the nominal case kept",
                "first-seed": "PES of every case's first seed kept",
                "all-seeds": "PES of every case and seed kept"}[s.keep]
        if s.keep_control:
            kept += ", control too"
        # before the design (loop order 0) the controller's size is not known yet
        loop = (f", loop order {s.loop_order}, {s.hold_segments} hold segment(s)"
                if s.loop_order else "")
        return (f"{s.cases} cases x {s.seeds} seeds x {s.revolutions} revolutions ({s.samples} "
                f"samples each){loop}, {s.intersample_points} intersample points, {kept}")


def estimate_run_memory(size: RunSize) -> MemoryEstimate:
    """Peak memory of a streamed run (module docstring), before any work.

    Parts: ``base`` (process), ``signals`` (kept float32 PES and control), ``loops`` (the
    closed loops of every case), ``disturbances`` (one seed group's sequences and loop inputs,
    with the generators' temporaries), ``simulation`` (one case group), ``reduction`` (metrics
    and spectra temporaries of one case) and, with the analysis, ``sources`` (the nominal case
    re-simulated under one source at a time).
    """
    plan = stream_plan(size)
    n, r, g, nw, T = (max(size.loop_order, 1), size.hold_segments, size.intersample_points,
                      size.inputs, size.torque_per_sample)
    N, Sg, Cg = size.samples, plan.seed_group, plan.case_group
    kc, ks = size.kept_shape()
    signals = 4.0 * kc * ks * N * (1 + (r if size.keep_control else 0))
    no = 1 + r + g
    loops = 8.0 * size.cases * (n * n + n * nw + no * n + no * nw)
    disturbances = 8.0 * Sg * N * ((T + 3) + nw + 2)
    simulation = Cg * _per_case_group_bytes(size, Sg)
    reduction = 8.0 * Sg * N * 4 + (8.0 * 64 * 16384 * 4 if size.analysis else 0.0)
    parts = {"base": float(BASE_BYTES), "signals": signals, "loops": loops,
             "disturbances": disturbances, "simulation": simulation, "reduction": reduction,
             "figures": figures_bytes(size.cases, size.seeds)}
    if size.analysis:
        parts["sources"] = 8.0 * Sg * N * (nw + 2) + _per_case_group_bytes(size, Sg)
    return MemoryEstimate(size, plan, parts)


def figures_bytes(cases: int, seeds: int) -> float:
    """The per-seed figures of a run [bytes]: float64 arrays (cases, seeds) of the metrics and
    moments, and the list of seeds in ``metrics.json`` (a Python int and its JSON text each)."""
    return 8.0 * cases * seeds * 24 + 100.0 * seeds


def problem_estimate(parts: dict[str, float], text: str, advice: tuple[str, ...]
                     ) -> MemoryEstimate:
    """A :class:`MemoryEstimate` of another problem: its parts (``base`` added), its size in its
    own words (``text``) and the knobs that shrink it (``advice``)."""
    return MemoryEstimate(None, None, {"base": float(BASE_BYTES), **parts}, text, advice)


def estimate_sweep_memory(size: RunSize, chunk_size: int, processes: int = 1) -> MemoryEstimate:
    """Peak memory of a sweep: every seed's inputs, and one chunk of cases per process.

    A sweep simulates each chunk (``chunk_size`` cases) with every seed in one batch and keeps
    only figures; with the ``processes`` executor each worker holds the inputs and a chunk.
    """
    n, nw, T = max(size.loop_order, 1), size.inputs, size.torque_per_sample
    S, N = max(size.seeds, 1), size.samples
    chunk = min(max(chunk_size, 1), max(size.cases, 1))
    per_case = _per_case_group_bytes(size, S)
    workers = max(1, processes)
    parts = {
        "base": float(BASE_BYTES) * workers,
        "disturbances": 8.0 * S * N * ((T + 3) + nw + 2) + 8.0 * S * N * nw * (workers - 1),
        "simulation": workers * chunk * per_case,
        "reduction": 8.0 * N * 4 * workers,
        "loops": 8.0 * chunk * workers * (n * n + n * nw),
    }
    parts["slack"] = 0.1 * sum(parts.values())  # allocator slack, result tables, chunk records
    return MemoryEstimate(size, StreamPlan(chunk, S), parts)


def check_memory(estimate: MemoryEstimate, limit: int, what: str = "this run") -> None:
    """Refuse (:class:`MemoryLimitError`) when ``estimate`` exceeds ``limit`` [bytes].

    The message gives the estimate, its size, the limit and what to change.
    """
    if estimate.total <= limit:
        return
    s = estimate.size
    if estimate.advice or s is None:
        advice = list(estimate.advice)
    elif what == "this sweep":
        advice = ["a smaller --perturb grid", "fewer seeds (--seeds)",
                  "revolutions (--revolutions)", "a smaller --chunk-size"]
    else:
        advice = ["fewer cases (--cases)", "seeds (--seeds)", "revolutions (--revolutions)"]
        if s.keep != "nominal":
            advice.append("--signals nominal")
        if s.keep_control:
            advice.append("no --control")
    raise MemoryLimitError(
        f"{what} needs about {format_bytes(estimate.total)} ({estimate.describe()}); the limit "
        f"is {format_bytes(limit)}; use {', '.join(advice)} or raise --max-memory"
    )


def size_problem(what: str, value: int, limit: int, why: str) -> str | None:
    """A one-line refusal when ``value`` exceeds ``limit`` (None when it fits).

    ``why`` states the cost at ``value`` (memory or time) in words.
    """
    if value <= limit:
        return None
    return f"{what} {value} is above the limit of {limit}: {why}"


def order_problem(order: int) -> str | None:
    """Refusal of a controller of ``order`` states (None when within the limit)."""
    return size_problem("controller order", order, MAX_CONTROLLER_ORDER,
                        loop_cost_words(order + 20))


def segments_problem(count: int, what: str = "hold segments") -> str | None:
    """Refusal of ``count`` hold segments per Ts (None when within the limit).

    Every segment is an input segment of the lifted loop (a state per delay step) and an output
    row per period of every case.
    """
    return size_problem(what, count, MAX_HOLD_SEGMENTS,
                        "each segment adds loop states (one per delay step) and an output row "
                        "per period; " + loop_cost_words(2 * count + 20))


def rate_problem(multiple: int) -> str | None:
    """Refusal of a stage at Ts / ``multiple`` (None when within the limit)."""
    return size_problem("rate_multiple", multiple, MAX_RATE_MULTIPLE,
                        f"a stage at Ts/{multiple} is lifted to {multiple} hold segments per Ts; "
                        + loop_cost_words(2 * multiple + 20))


def cells_problem(cells: int) -> str | None:
    """Refusal of ``cells`` sampled-data H-inf cells per period (None when within the limit)."""
    factor = (cells / 64) ** 3
    return size_problem("cells", cells, MAX_CELLS,
                        "the lifted problem has an input and a hold block per cell and its "
                        f"synthesis time grows as cells^3: {cells} cells take about {factor:.3g} "
                        "times as long as 64 cells (the paper uses 32)")


def loop_cost_words(states: int) -> str:
    """Memory and time of one lifted loop of ``states`` states, in words."""
    mem = 8.0 * states * states
    flops = 10.0 * states**3  # eigenvalues, block operators, margins: O(n^3) each
    seconds = flops / 2e9
    return (f"a lifted loop of about {states} states takes {format_bytes(mem)} per case for its "
            f"state matrix alone and about {seconds:.3g} s per case for each O(n^3) step "
            "(eigenvalues, block operators, margins)")
