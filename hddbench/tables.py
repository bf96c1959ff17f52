"""A table as data (title, columns, rows of raw values, notes), rendered in one of the output
formats of the command line: a rich table, CSV, JSON or Markdown.

The values stay numbers until rendered: CSV and JSON carry them at full precision (``None`` as
an empty cell / ``null``), the rich table and Markdown show them through
:func:`hddbench.cells.cell`.
"""

from __future__ import annotations

import csv
import io
import json
import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from typing import Any

from .cells import cell
from .errors import ConfigError

__all__ = [
    "FORMATS", "Column", "DataTable", "render", "render_with_notes", "check_format", "parse_cell",
]

#: The values of ``--format``.
FORMATS = ("table", "csv", "json", "md")


@dataclass(frozen=True)
class Column:
    """One column: its key (CSV/JSON), its head (rich/Markdown), how a value is shown."""

    key: str
    head: str
    right: bool = True
    show: Callable[[Any], str] = field(default=cell)


@dataclass
class DataTable:
    """A table: ``rows`` hold one raw value per column; ``styles`` one rich style (or None)
    per row; ``sections`` the row indices before which a rule is drawn; ``lead`` the line the
    table is introduced with (e.g. ``15/30 cases UNSTABLE ...``); ``notes`` lines after it."""

    title: str
    columns: Sequence[Column]
    rows: list[list[Any]] = field(default_factory=list)
    styles: list[str | None] = field(default_factory=list)
    sections: set[int] = field(default_factory=set)
    caption: str | None = None
    lead: str | None = None
    notes: list[str] = field(default_factory=list)

    def add(self, row: Sequence[Any], style: str | None = None) -> None:
        """Append one row (one value per column)."""
        self.rows.append(list(row))
        self.styles.append(style)

    def records(self) -> list[dict[str, Any]]:
        """The rows as ``{column key: value}`` (what JSON carries)."""
        return [{c.key: _plain(v) for c, v in zip(self.columns, r, strict=True)}
                for r in self.rows]

    def rich(self) -> Any:
        """A ``rich.table.Table``."""
        from rich.table import Table
        from rich.text import Text

        # Text, not markup: a head such as "Gm [dB]" must not be read as a rich style tag
        t = Table(title=Text(self.title), caption=Text(self.caption) if self.caption else None)
        for c in self.columns:
            t.add_column(Text(c.head), justify="right" if c.right else "left")
        for i, (row, style) in enumerate(zip(self.rows, self.styles, strict=True)):
            if i in self.sections:
                t.add_section()
            t.add_row(*(Text(c.show(v)) for c, v in zip(self.columns, row, strict=True)),
                      style=style)
        return t

    def csv(self) -> str:
        """CSV: a header of column keys, one line per row, full-precision numbers."""
        buf = io.StringIO()
        wr = csv.writer(buf, lineterminator="\n")
        wr.writerow([c.key for c in self.columns])
        for row in self.rows:
            wr.writerow(["" if v is None else _plain(v) for v in row])
        return buf.getvalue()

    def markdown(self) -> str:
        """A Markdown table under a bold title, the notes after it."""
        def esc(s: str) -> str:
            return s.replace("|", "\\|")

        lines = [f"**{esc(self.lead)}**", ""] if self.lead else []
        lines += [f"**{esc(self.title)}**", ""] if self.title else []
        lines.append("| " + " | ".join(esc(c.head) for c in self.columns) + " |")
        lines.append("| " + " | ".join("---:" if c.right else "---" for c in self.columns) + " |")
        lines += ["| " + " | ".join(esc(c.show(v)) for c, v in zip(self.columns, r, strict=True))
                  + " |" for r in self.rows]
        if self.caption:
            lines += ["", f"*{self.caption}*"]
        return "\n".join(lines + ([""] + self.notes if self.notes else [])) + "\n"

    def as_json(self) -> dict[str, Any]:
        """``{"title", "lead", "columns": [{key, head}], "rows": [records], "notes"}``."""
        return {"title": self.title, "lead": self.lead,
                "columns": [{"key": c.key, "head": c.head} for c in self.columns],
                "rows": self.records(), "notes": list(self.notes)}


def _plain(v: Any) -> Any:
    """A JSON-safe value: numpy scalars as Python numbers, NaN/inf as None."""
    if hasattr(v, "item") and not isinstance(v, (str, bytes)):
        v = v.item()
    if isinstance(v, float) and not math.isfinite(v):
        return None
    return v


def check_format(fmt: str) -> str:
    """``fmt`` if it is one of :data:`FORMATS`.

    Raises
    ------
    ConfigError
        Another value (naming the allowed ones).
    """
    if fmt not in FORMATS:
        raise ConfigError(f"unknown format {fmt!r}; allowed: {', '.join(FORMATS)}", "--format")
    return fmt


def render(tables: Sequence[DataTable], fmt: str, console: Any) -> None:
    """Print ``tables`` on ``console`` (a rich Console) in ``fmt``.

    ``table``: rich tables, each after its lead line (bold red) and before its notes; ``csv``:
    the tables one after another, a blank line between them (lead and notes are not data: print
    them elsewhere); ``json``: one document, an object for one table and ``{"tables": [...]}``
    for several; ``md``: Markdown.
    """
    if fmt == "table":
        for t in tables:
            if t.lead:
                console.print(t.lead, style="bold red", highlight=False, markup=False,
                              soft_wrap=True)
            console.print(t.rich())
            for note in t.notes:
                console.print(note, highlight=False, markup=False, soft_wrap=True)
        return
    if fmt == "json":
        doc: Any = tables[0].as_json() if len(tables) == 1 else {
            "tables": [t.as_json() for t in tables]}
        text = json.dumps(doc, indent=2, ensure_ascii=False, allow_nan=False)
    elif fmt == "csv":
        text = "\n".join(t.csv() for t in tables).rstrip("\n")
    else:
        text = "\n".join(t.markdown() for t in tables).rstrip("\n")
    console.print(text, highlight=False, markup=False, soft_wrap=True, emoji=False)


def render_with_notes(table: DataTable, fmt: str, console: Any, err_console: Any,
                      note_style: str = "bold red") -> None:
    """:func:`render` one table, its lead and notes where the format wants them: ``json``
    carries both in the document; otherwise the notes go to ``err_console`` (``note_style``),
    and with ``csv`` (stdout the CSV alone) the lead too."""
    notes, table.notes = table.notes, ([] if fmt != "json" else table.notes)
    lead = table.lead
    if fmt == "csv":
        table.lead = None
    render([table], fmt, console)
    if fmt == "csv" and lead:
        err_console.print(lead, style="bold red", highlight=False, markup=False, soft_wrap=True)
    if fmt != "json":
        for note in notes:
            err_console.print(note, style=note_style, highlight=False, markup=False,
                              soft_wrap=True)


def parse_cell(text: str) -> Any:
    """A CSV cell back as a value: ``""`` -> None, a number -> float (int when integral text),
    ``True``/``False`` -> bool, else the text."""
    if text == "":
        return None
    if text in ("True", "False"):
        return text == "True"
    try:
        return int(text)
    except ValueError:
        pass
    try:
        return float(text)
    except ValueError:
        return text
