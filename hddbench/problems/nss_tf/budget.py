"""The PES budget of a design and its distance to the minimum-variance limit.

Per case, each disturbance source's share of the predicted PES and NRPE variances
(:mod:`hddbench.predict`, step 4: the sources are independent, so their variances add up to the
total exactly), as 3sigma contributions [%TP] and variance shares; the cumulative PES 3sigma
against frequency (how much of the total lies below each frequency, per source); and the
achieved NRPE 3sigma over the case's limit with the controller's own hold
(:mod:`hddbench.problems.nss_tf.limit`).

A 3sigma contribution ``3 sqrt(var_s)`` does not add linearly: ``sum_s var_s = var`` does.
The cumulative spectrum and its figure are in :mod:`hddbench.problems.nss_tf.budget_plot` (they
need the loop analysis and matplotlib, which a run without a report never imports).
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np

from ...core.controller import Controller
from ...core.metrics import PERCENT_PER_TRACK
from ..nss_common.disturbances import SOURCES
from .limit import case_limit
from .predict import Prediction, noise_model, predict_experiment

__all__ = [
    "BUDGET_FIGURES",
    "source_budget",
    "summary_budget",
    "add_limit",
    "predict_with_budget",
    "BUDGET_FILE",
    "budget_record",
    "budget_markdown",
]

#: The run folder's budget file (written with the report's inputs, read by the report).
BUDGET_FILE = "budget.json"

#: The figures a budget splits: predicted key -> variance key of ``entry["budget"]``.
BUDGET_FIGURES = {"pes_3sigma": "pes_variance", "nrpe_3sigma": "nrpe_variance"}
_SCALE = 3.0 * PERCENT_PER_TRACK


def source_budget(entry: dict[str, Any]) -> dict[str, dict[str, float]]:
    """3sigma contribution [%TP] and variance share of every source of one predicted case.

    Parameters
    ----------
    entry : dict
        A case of :func:`hddbench.problems.nss_tf.predict.predict_loops` with ``budget=True``.

    Returns
    -------
    dict
        ``{source: {"pes_3sigma", "pes_share", "nrpe_3sigma", "nrpe_share"}}`` plus
        ``"total"`` (``3 sqrt(sum var)``; for one seed the predicted PES 3sigma itself).
    """
    b = entry["budget"]
    out: dict[str, dict[str, float]] = {s: {} for s in SOURCES}
    out["total"] = {}
    for fig, key in BUDGET_FIGURES.items():
        total = sum(b[s][key] for s in SOURCES)
        for s in SOURCES:
            v = b[s][key]
            out[s][fig] = float(_SCALE * np.sqrt(max(v, 0.0)))
            out[s][fig.replace("3sigma", "share")] = float(v / total) if total > 0 else 0.0
        out["total"][fig] = float(_SCALE * np.sqrt(max(total, 0.0)))
        out["total"][fig.replace("3sigma", "share")] = 1.0
    return out


def summary_budget(entries: Sequence[dict[str, Any]]) -> dict[str, dict[str, float]]:
    """The budget of the mean variance over the stable cases (shares of the mean)."""
    stable = [e for e in entries if e.get("stable") and "budget" in e]
    if not stable:
        return {}
    mean = {
        s: {k: float(np.mean([e["budget"][s][k] for e in stable])) for k in BUDGET_FIGURES.values()}
        for s in SOURCES
    }
    return source_budget({"budget": mean})


def add_limit(pred: Prediction, cfg: Any, controller: Controller) -> None:
    """Add the NRPE limit with the controller's hold and the distance to it, per case and in the
    summary (``nrpe_limit_3sigma``, ``limit_ratio`` = achieved / limit)."""
    timing = cfg.plants.timing
    noise = noise_model(cfg.disturbances.to_spec(), timing)
    ratios = []
    for plant, case, entry in zip(cfg.plants, pred.cases, pred.metrics["cases"], strict=True):
        lim = case_limit(plant, controller.hold, timing, noise,
                         cfg.simulation.intersample_points, intersample=False)
        case["nrpe_limit_3sigma"] = entry["nrpe_limit_3sigma"] = lim.nrpe_3sigma
        if case.get("stable"):
            ratio = case["nrpe_3sigma"] / lim.nrpe_3sigma
            case["limit_ratio"] = entry["limit_ratio"] = ratio
            ratios.append(ratio)
    if ratios:
        pred.metrics["summary"]["limit_ratio"] = {"mean": float(np.mean(ratios)),
                                                  "worst": float(np.max(ratios))}


def predict_with_budget(
    cfg: Any, controller: Controller, *, limit: bool = True, phases: str = "seeds"
) -> Prediction:
    """:func:`hddbench.predict.predict_experiment` with the budget per case and in the summary
    (``metrics["cases"][i]["budget"]``, ``metrics["summary"]["budget"]``) and, with ``limit``,
    the distance to the limit (:func:`add_limit`)."""
    pred = predict_experiment(cfg, controller=controller, phases=phases, budget=True)
    for case, entry in zip(pred.cases, pred.metrics["cases"], strict=True):
        if case.get("stable"):
            entry["budget"] = case["budget_3sigma"] = source_budget(case)
    pred.metrics["summary"]["budget"] = summary_budget(pred.cases)
    if limit:
        add_limit(pred, cfg, controller)
    return pred


def budget_record(cfg: Any, controller: Controller) -> dict[str, Any]:
    """The predicted budget and the distance to the limit of a run, for ``budget.json``."""
    pred = predict_with_budget(cfg, controller)
    keys = ("label", "stable", "nrpe_3sigma", "pes_3sigma", "budget", "nrpe_limit_3sigma",
            "limit_ratio")
    return {
        "note": "predicted (hddbench predict --budget): 3sigma [%TP] and variance share per "
                "source; NRPE limit with the controller's hold; limit_ratio = NRPE / limit",
        "cases": [{k: c[k] for k in keys if k in c} for c in pred.metrics["cases"]],
        "summary": {k: pred.metrics["summary"][k] for k in ("budget", "limit_ratio")
                    if k in pred.metrics["summary"]},
    }


def budget_markdown(record: dict[str, Any]) -> str:
    """The report's section: the mean budget, then NRPE, limit and distance per case."""
    lines = ["| source | " + " | ".join(SOURCES) + " | total |",
             "| --- | " + " | ".join("---" for _ in SOURCES) + " | --- |"]
    b = record["summary"].get("budget", {})
    if b:
        lines.append("| PES 3σ (share), mean of the cases | " + " | ".join(
            f"{b[s]['pes_3sigma']:.2f} ({100 * b[s]['pes_share']:.0f} %)" for s in SOURCES)
            + f" | {b['total']['pes_3sigma']:.2f} |")
        lines.append("| NRPE 3σ (share) | " + " | ".join(
            f"{b[s]['nrpe_3sigma']:.2f} ({100 * b[s]['nrpe_share']:.0f} %)" for s in SOURCES)
            + f" | {b['total']['nrpe_3sigma']:.2f} |")
    lr = record["summary"].get("limit_ratio")
    out = "\n".join(lines)
    if lr:
        out += (f"\n\nDistance to the minimum-variance limit (NRPE / limit with this "
                f"controller's hold): mean {lr['mean']:.3f}, worst {lr['worst']:.3f}.\n\n")
    rows = ["| case | NRPE 3σ | limit | NRPE / limit |", "| --- | --- | --- | --- |"]
    for c in record["cases"]:
        if c.get("stable"):
            rows.append(f"| {c['label']} | {c['nrpe_3sigma']:.3f} | "
                        f"{c.get('nrpe_limit_3sigma', float('nan')):.3f} | "
                        f"{c.get('limit_ratio', float('nan')):.3f} |")
    return out + "\n".join(rows)
