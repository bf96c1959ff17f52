"""Table cells: one value (figure, flag or missing) as the text a report table shows."""

from __future__ import annotations

from typing import Any


def cell(
    v: Any,
    digits: int = 3,
    *,
    dash: str = "-",
    false: str = "NO",
    style: str = "f",
    sci: tuple[float, float] | None = None,
) -> str:
    """One table cell.

    Parameters
    ----------
    v
        The value: ``None`` (not computed), a bool (a yes/no flag), a float (a figure) or
        anything else (shown with ``str``).
    digits
        Digits of a float: after the point for ``style="f"``, significant for ``style="g"``.
    dash
        What a missing value shows.
    false
        What ``False`` shows (``True`` shows ``yes``).
    style
        ``"f"`` fixed point or ``"g"`` significant digits.
    sci
        ``(low, high)``: a non-zero float with ``|v| < low`` or ``|v| >= high`` is shown as
        ``1.234e-05`` (three decimals) instead; ``None`` never.
    """
    if v is None:
        return dash
    if isinstance(v, bool):
        return "yes" if v else false
    if isinstance(v, float):
        if sci is not None and v != 0 and (abs(v) < sci[0] or abs(v) >= sci[1]):
            return f"{v:.3e}"
        return f"{v:.{digits}{style}}"
    return str(v)
