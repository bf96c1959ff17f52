"""The notebook view of a run (:meth:`hddbench.Run._repr_html_`): stability, summary, folder.

Plain HTML with inline styles (Jupyter, VS Code and JupyterLab render it without a stylesheet);
every value is escaped.
"""

from __future__ import annotations

import html
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

from .cells import UNSTABLE, unstable_headline

__all__ = ["run_html"]

_CELL = "padding:2px 8px;text-align:right;border-bottom:1px solid #ddd"
_HEAD = "padding:2px 8px;text-align:right;border-bottom:2px solid #888"
_RED = "color:#b00020;font-weight:bold"


def _row(cells: Sequence[str], style: str, first_left: bool = True) -> str:
    out = []
    for i, text in enumerate(cells):
        align = ";text-align:left" if first_left and i == 0 else ""
        out.append(f'<td style="{style}{align}">{text}</td>')
    return "<tr>" + "".join(out) + "</tr>"


def run_html(metrics: dict[str, Any], title: str, columns: Sequence[tuple[str, str]],
             fmt: Callable[[Any], str], folder: Path | None) -> str:
    """A run as HTML: the stability line first, the mean / worst / worst-case table, the cases.

    Parameters
    ----------
    metrics : dict
        What ``metrics.json`` holds (cases, summary, units).
    title : str
        The heading (experiment name, revolutions, seeds).
    columns : sequence of (key, header)
        The figures to show, as the CLI's table shows them.
    fmt : callable
        Formats one value as the CLI's table does (a dash for a missing one).
    folder : Path, optional
        Where the run folder was written (``None``: not saved).

    Returns
    -------
    str
        An HTML fragment.
    """
    esc = html.escape
    cases = metrics["cases"]
    summary = metrics["summary"]
    unstable = [c["label"] for c in cases if not c["stable"]]
    n = len(cases)
    headline = unstable_headline(len(unstable), n)  # the CLI's summary line
    if headline:
        stability = (f'<span style="{_RED}">{esc(headline)}</span>: '
                     + esc(", ".join(unstable)))
    else:
        stability = f"stable on all {n} cases"
    if folder is None:
        where = "not saved: <code>run.save(folder)</code> writes the run folder"
    else:
        where = f"run folder <code>{esc(str(folder))}</code>"
    heads = [esc(h) for _, h in columns]
    keys = [k for k, _ in columns]
    header = "".join(f'<th style="{_HEAD}">{h}</th>' for h in ["", *heads])
    rows = [
        _row(["mean", *(esc(fmt(summary["mean"].get(k))) for k in keys)], _CELL),
        _row(["worst", *(esc(fmt(summary["worst"].get(k))) for k in keys)], _CELL),
        _row(["worst case", *(esc(str(summary.get("worst_case", {}).get(k) or "-"))
                              for k in keys)], _CELL),
    ]
    case_head = "".join(f'<th style="{_HEAD}">{h}</th>' for h in ["case", "stable", *heads])
    case_rows = []
    for c in cases:
        mark = "yes" if c["stable"] else f'<span style="{_RED}">{UNSTABLE}</span>'
        case_rows.append(_row([esc(c["label"]), mark, *(esc(fmt(c.get(k))) for k in keys)],
                              _CELL))
    units = metrics.get("units", {})
    unit_note = ", ".join(sorted({u for k, u in units.items() if k in keys and u}))
    return (
        '<div class="hddbench-run">'
        f"<strong>{esc(title)}</strong><br>{stability}<br>{where}"
        + (f"<br>figures in {esc(unit_note)}" if unit_note else "")
        + f'<table style="border-collapse:collapse;margin-top:4px"><tr>{header}</tr>'
        + "".join(rows) + "</table>"
        + f"<details><summary>{n} cases</summary>"
        + f'<table style="border-collapse:collapse"><tr>{case_head}</tr>'
        + "".join(case_rows) + "</table></details></div>"
    )
