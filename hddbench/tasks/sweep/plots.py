"""Figures of a sweep, drawn from its table (never recomputed).

- ``models.png``: NRPE 3sigma and RPEpp [%TP] per model, one series per loop gain: the CRA
  paper's Figs. 16-17 (the toolbox's summary plots, y ranges [7, 10] and [10, 14] %TP when the
  data fit in them).
- ``vs_<parameter>.png``: NRPE 3sigma and RPEpp against each swept parameter (every case, with the
  mean and the worst per grid value); unstable cases marked on the top edge.
- ``heatmap_<p1>_<p2>.png``: with two or more swept grid parameters, the worst NRPE 3sigma over the
  other parameters on the grid of the first two, unstable cells hatched and the stability
  boundary (where the fraction of stable cases crosses 1/2) drawn.
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

import numpy as np
from numpy.typing import NDArray

from ...cells import UNSTABLE
from ...perturbation import PerturbationSpec
from .tables import SweepTable, parameter_names

__all__ = ["swept_parameters", "plot_models", "plot_vs_parameter", "plot_heatmap", "write_plots"]

PANELS = (("nrpe_3sigma", "NRPE 3σ [%TP]", (7.0, 10.0)), ("rpe_pp", "RPEpp [%TP]", (10.0, 14.0)))


def _panels(table: SweepTable) -> tuple[tuple[str, str, tuple[float, float] | None], ...]:
    """The NSS panels, or another problem's first two figures with their units."""
    if "nrpe_3sigma" in table.per_seed:
        return PANELS
    from ...core.metrics import METRICS

    return tuple((m, f"{m} [{METRICS[m].unit}]", None) for m in table.metrics[:2])


def _pyplot():  # noqa: ANN202 - matplotlib module
    """pyplot with hddbench's one backend set-up (:mod:`hddbench.core.plots`)."""
    from ...core.plots import plt

    return plt


def _values(table: SweepTable, name: str) -> NDArray[np.float64]:
    if name == "loop_gain":
        return np.array([c.loop_gain for c in table.cases], float)
    return np.array([np.nan if c.parameters.get(name) is None else float(c.parameters[name])
                     for c in table.cases])


def swept_parameters(table: SweepTable) -> list[str]:
    """Parameters that take more than one value (loop gain first), excluding the sample index and
    a benchmark case number (``models.png`` shows those)."""
    out = []
    for name in ["loop_gain", *parameter_names(table.cases)]:
        if name in ("mc", "case"):
            continue
        v = _values(table, name)
        if np.unique(v[~np.isnan(v)]).size > 1:
            out.append(name)
    return out


def _limits(ax, data: NDArray, paper: tuple[float, float] | None) -> None:  # noqa: ANN001
    if paper is None:
        return
    d = data[np.isfinite(data)]
    if d.size and paper[0] <= d.min() and d.max() <= paper[1]:
        ax.set_ylim(*paper)


def plot_models(table: SweepTable, path: Path) -> None:
    """Per-model NRPE 3sigma and RPEpp, a series per loop gain (the CRA paper's Figs. 16-17)."""
    plt = _pyplot()
    model = np.array([c.model for c in table.cases])
    gains = np.array([c.loop_gain for c in table.cases])
    fig, axes = plt.subplots(2, 1, figsize=(7.0, 6.0), sharex=True)
    distinct = list(dict.fromkeys(gains.tolist()))
    markers = "os^vD<>px*h"
    for ax, (name, label, paper) in zip(axes, _panels(table), strict=True):
        y = table.case_mean(name)
        if len(distinct) <= len(markers):
            for g, mk in zip(distinct, markers, strict=False):
                sel = gains == g
                ax.plot(model[sel], y[sel], mk, mfc="none", label=f"ΔKp = {(g - 1) * 100:+.3g} %")
            ax.legend(fontsize=8, ncol=min(3, len(distinct)))
        else:
            sc = ax.scatter(model, y, c=gains, s=10, cmap="viridis")
            fig.colorbar(sc, ax=ax, label="loop gain")
        bad = ~table.ok
        if bad.any():
            top = np.nanmax(y) if np.isfinite(y).any() else 1.0
            ax.plot(model[bad], np.full(bad.sum(), top), "rx", label=f"{UNSTABLE} / failed")
        _limits(ax, y, paper)
        ax.set_ylabel(label)
        ax.grid(True, alpha=0.3)
    ticks, names = model_ticks(table)
    if ticks is not None:
        axes[-1].set_xticks(ticks, names, fontsize=8)
        axes[-1].set_xlabel("perturbed model: " + ", ".join(_perturbed(table)) + " (factor of "
                            "the base value)")
    elif np.unique(model).size <= 20:
        axes[-1].set_xticks(np.unique(model))
        axes[-1].set_xlabel("model")
    else:
        axes[-1].set_xlabel("model")
    axes[0].set_title("figures per perturbed model (cf. CRA-PID paper Figs. 16-17)")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def _perturbed(table: SweepTable) -> list[str]:
    """The swept parameters other than the loop gain (what makes the models differ)."""
    return [n for n in swept_parameters(table) if n != "loop_gain"]


def model_ticks(table: SweepTable) -> tuple[list[int] | None, list[str]]:
    """Tick positions and labels naming each model by its perturbed parameters' values
    (``fn 0.9``), when every model has one set of them and there are at most 20; else
    ``(None, [])``."""
    names = _perturbed(table)
    models = sorted({c.model for c in table.cases})
    if not names or len(models) > 20:
        return None, []
    labels = []
    for m in models:
        sets = {tuple(c.parameters.get(n) for n in names) for c in table.cases if c.model == m}
        if len(sets) != 1:
            return None, []
        values = next(iter(sets))
        labels.append("\n".join(f"{n} {v:.4g}" if isinstance(v, int | float) else f"{n} {v}"
                                 for n, v in zip(names, values, strict=True)))
    return models, labels


def _axis_label(name: str) -> str:
    return "loop gain 1 + ΔKp [-]" if name == "loop_gain" else f"{name} factor [-]"


def plot_vs_parameter(table: SweepTable, name: str, path: Path) -> None:
    """NRPE 3sigma and RPEpp against one parameter: every case, grid mean and worst."""
    plt = _pyplot()
    x = _values(table, name)
    fig, axes = plt.subplots(1, 2, figsize=(10.0, 4.0))
    for ax, (metric, label, _) in zip(axes, _panels(table), strict=True):
        y = table.case_mean(metric)
        ax.plot(x, y, ".", ms=3, alpha=0.4, color="0.4", label="case")
        ux = np.unique(x[np.isfinite(x)])
        if ux.size <= 200:
            mean = [np.nanmean(y[x == u]) if np.isfinite(y[x == u]).any() else np.nan for u in ux]
            worst = [np.nanmax(y[x == u]) if np.isfinite(y[x == u]).any() else np.nan for u in ux]
            ax.plot(ux, mean, "-", color="C0", label="mean")
            ax.plot(ux, worst, "--", color="C3", label="worst")
        bad = ~table.ok
        if bad.any() and np.isfinite(y).any():
            ax.plot(x[bad], np.full(bad.sum(), np.nanmax(y)), "rx", label=f"{UNSTABLE} / failed")
        ax.set_xlabel(_axis_label(name))
        ax.set_ylabel(label)
        ax.grid(True, alpha=0.3)
        ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def plot_heatmap(table: SweepTable, p1: str, p2: str, path: Path,
                 metric: str | None = None) -> None:
    """Worst ``metric`` (default: the first figure) over the other parameters on the (p1, p2)
    grid; stability boundary."""
    from ...core.metrics import METRICS

    plt = _pyplot()
    metric = metric or table.metrics[0]
    x, y = _values(table, p1), _values(table, p2)
    ux, uy = np.unique(x), np.unique(y)
    z = np.full((uy.size, ux.size), np.nan)
    frac = np.zeros((uy.size, ux.size))
    vals = table.case_mean(metric)
    ok = table.ok
    stable = table.status != "unstable"
    for a, xa in enumerate(ux):
        for b, yb in enumerate(uy):
            sel = (x == xa) & (y == yb)
            if not sel.any():
                continue
            frac[b, a] = stable[sel].mean()
            if ok[sel].all():
                z[b, a] = np.max(vals[sel])
    fig, ax = plt.subplots(figsize=(6.5, 5.0))
    mesh = ax.pcolormesh(ux, uy, np.ma.masked_invalid(z), shading="nearest", cmap="viridis")
    fig.colorbar(mesh, ax=ax, label=f"worst {metric} [{METRICS[metric].unit}]")
    miss = ~np.isfinite(z)
    if miss.any():
        ax.pcolormesh(ux, uy, np.ma.masked_where(~miss, np.ones_like(z)), shading="nearest",
                      cmap="Greys", vmin=0, vmax=2, hatch="xx", alpha=0.6)
    if (frac < 0.5).any() and (frac >= 0.5).any() and ux.size > 1 and uy.size > 1:
        cs = ax.contour(ux, uy, frac, levels=[0.5], colors="r", linewidths=1.5)
        ax.clabel(cs, fmt={0.5: "stability boundary"}, fontsize=8)
    ax.set_xlabel(_axis_label(p1))
    ax.set_ylabel(_axis_label(p2))
    ax.set_title(f"worst {metric} [{METRICS[metric].unit}] over the other parameters",
                 fontsize=10)
    if miss.any():
        ax.text(0.5, -0.16, "hatched: unstable (or failed) in some case of the cell",
                transform=ax.transAxes, ha="center", va="top", fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def write_plots(table: SweepTable, spec: PerturbationSpec, folder: Path) -> list[Path]:
    """Every figure of the module docstring into ``folder``; returns the paths written."""
    folder.mkdir(parents=True, exist_ok=True)
    written = [folder / "models.png"]
    plot_models(table, written[0])
    swept = swept_parameters(table)
    for name in swept:
        p = folder / f"vs_{name}.png"
        plot_vs_parameter(table, name, p)
        written.append(p)
    grid_names: Sequence[str] = [a.target.name for a in spec.axes if len(a.factors) > 1]
    if spec.base_set and "loop_gain" not in grid_names:
        grid_names = [*grid_names, "loop_gain"]
    grid_names = [n for n in grid_names if n in swept]
    if len(grid_names) >= 2:
        p1, p2 = grid_names[0], grid_names[1]
        p = folder / f"heatmap_{p1}_{p2}.png"
        plot_heatmap(table, p1, p2, p)
        written.append(p)
    return written
