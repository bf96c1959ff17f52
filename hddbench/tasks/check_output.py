"""What ``hddbench check`` prints with ``--format csv|json|md`` and writes with ``--junit``.

Every judged figure of :mod:`hddbench.regress` is one row (CSV, Markdown), one object (JSON)
and one JUnit test case: a regressed figure (``worse`` for a changed design) is a failure, a
figure that cannot be judged an error; a case stable in the baseline and unstable in the run
is one more failing test case, and an experiment that could not be judged at all is one
erroring test case.
"""

from __future__ import annotations

import json
import xml.etree.ElementTree as ET
from pathlib import Path
from typing import Any

from ..cells import cell
from ..tables import Column, DataTable, render
from .regress import CheckOutcome, FigureCheck

__all__ = ["check_table", "check_document", "print_check", "write_junit"]


def _g(v: Any) -> str:
    return cell(v, 6, style="g")


_COLUMNS = (
    Column("experiment", "experiment", right=False, show=str),
    Column("scope", "figure", right=False, show=str),
    Column("case", "case", right=False, show=lambda v: "" if v is None else str(v)),
    Column("metric", "metric", right=False, show=str),
    Column("unit", "unit", show=str),
    Column("better", "better", show=str),
    Column("baseline", "baseline", show=_g),
    Column("run", "run", show=_g),
    Column("change", "change", show=_g),
    Column("allowed", "allowed", show=_g),
    Column("verdict", "verdict", right=False, show=str),
)


def _name(outcome: CheckOutcome) -> str:
    return outcome.experiment or "?"


def check_table(outcomes: list[CheckOutcome]) -> DataTable:
    """Every judged figure of every outcome, one row each (``change = run - baseline`` and
    ``allowed`` in the metric's unit); an outcome that could not be judged is in ``notes``."""
    t = DataTable("hddbench check", _COLUMNS)
    for o in outcomes:
        if o.error is not None:
            t.notes.append(f"{_name(o)}: cannot judge: {o.error}")
            continue
        cmp = o.comparison
        if cmp is None:
            continue
        for f in cmp.figures:
            t.add([_name(o), f.scope, f.case, f.metric, f.unit, f.better, f.baseline, f.run,
                   f.change, f.allowed, cmp.verdict(f.status)])
        t.notes += [f"{_name(o)}: {line}" for line in (*cmp.notes, *cmp.regressions)]
    return t


def _figure_json(f: FigureCheck, verdict: str) -> dict[str, Any]:
    return {"scope": f.scope, "case": f.case, "metric": f.metric, "unit": f.unit,
            "better": f.better, "baseline": f.baseline, "run": f.run, "change": f.change,
            "relative_change": f.relative_change, "allowed": f.allowed, "status": f.status,
            "verdict": verdict}


def check_document(outcomes: list[CheckOutcome], exit_code: int) -> dict[str, Any]:
    """The JSON of ``check --format json``: per experiment its baseline, exit code, error,
    every judged figure, the regressions, the figures that cannot be judged and the notes."""
    exps = []
    for o in outcomes:
        cmp = o.comparison
        exps.append({
            "experiment": o.experiment, "baseline": str(o.baseline_path),
            "exit_code": o.exit_code, "error": o.error, "updated": o.updated,
            "against_design": bool(cmp is not None and cmp.against_design),
            "case_status": ({k: cmp.verdict(v) for k, v in cmp.case_status.items()}
                            if cmp is not None else {}),
            "figures": ([_figure_json(f, cmp.verdict(f.status)) for f in cmp.figures]
                        if cmp is not None else []),
            "regressions": list(cmp.regressions) if cmp is not None else [],
            "undecided": list(cmp.undecided) if cmp is not None else [],
            "notes": list(cmp.notes) if cmp is not None else [],
        })
    return {"exit_code": exit_code, "experiments": exps}


def print_check(outcomes: list[CheckOutcome], fmt: str, exit_code: int, console: Any,
                err_console: Any) -> None:
    """``--format csv|json|md`` on ``console``; with CSV the notes go to ``err_console``."""
    if fmt == "json":
        console.print(json.dumps(check_document(outcomes, exit_code), indent=2,
                                 ensure_ascii=False, allow_nan=False),
                      highlight=False, markup=False, soft_wrap=True, emoji=False)
        return
    t = check_table(outcomes)
    notes, t.notes = t.notes, (t.notes if fmt == "md" else [])
    render([t], fmt, console)
    if fmt == "csv":
        for note in notes:
            err_console.print(note, highlight=False, markup=False, soft_wrap=True)


def _testcase(suite: ET.Element, counts: dict[str, int], classname: str, name: str,
              kind: str | None, message: str) -> None:
    """One ``<testcase>``: passed (the message as its output), a failure or an error."""
    tc = ET.SubElement(suite, "testcase", classname=classname, name=name)
    counts["tests"] += 1
    if kind is None:
        ET.SubElement(tc, "system-out").text = message
        return
    counts["failures" if kind == "failure" else "errors"] += 1
    ET.SubElement(tc, kind, message=message).text = message


def write_junit(path: Path, outcomes: list[CheckOutcome]) -> Path:
    """A JUnit XML file: one ``<testsuite>`` per experiment, one ``<testcase>`` per figure.

    Raises
    ------
    OSError
        The file cannot be written.
    """
    root = ET.Element("testsuites", name="hddbench check")
    totals = {"tests": 0, "failures": 0, "errors": 0}
    for o in outcomes:
        suite = ET.SubElement(root, "testsuite", name=_name(o))
        counts = {"tests": 0, "failures": 0, "errors": 0}
        cls = f"hddbench.check.{_name(o)}"
        cmp = o.comparison
        if o.error is not None:
            _testcase(suite, counts, cls, "baseline", "error", f"cannot judge: {o.error}")
        elif cmp is not None:
            for label, status in cmp.case_status.items():
                if status == "unstable":
                    _testcase(suite, counts, cls, f"case '{label}' stable", "failure",
                              f"case '{label}': stable in the baseline, unstable in the run")
            for f in cmp.figures:
                _testcase(suite, counts, cls, f"{f.metric} on {f.where}",
                          {"regressed": "failure", "undefined": "error"}.get(f.status),
                          f"{cmp.verdict(f.status)}: {f.describe()}")
        elif o.updated:
            _testcase(suite, counts, cls, "baseline rewritten", None,
                      f"baseline rewritten: {o.baseline_path}")
        for k, v in counts.items():
            suite.set(k, str(v))
            totals[k] += v
    for k, v in totals.items():
        root.set(k, str(v))
    ET.indent(root)
    Path(path).parent.mkdir(parents=True, exist_ok=True)
    ET.ElementTree(root).write(path, encoding="utf-8", xml_declaration=True)
    return Path(path)
