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


#: How every table and figure labels a case whose closed loop is not stable.
UNSTABLE = "UNSTABLE"


def stable_cell(stable: Any) -> str:
    """The ``stable`` column of a case: ``yes``, ``UNSTABLE`` or ``-`` (not known); text (a
    count such as ``15/30``) as it is."""
    if stable is None:
        return "-"
    if isinstance(stable, str):
        return stable
    return "yes" if stable else UNSTABLE


def unstable_headline(unstable: int, cases: int) -> str | None:
    """The line a summary leads with when cases are unstable, e.g. ``16/30 cases UNSTABLE
    (mean and worst are over the 14 stable cases)``; None when every case is stable."""
    if not unstable:
        return None
    stable = cases - unstable
    over = (f"mean and worst are over the {stable} stable case{'s' if stable != 1 else ''}"
            if stable else "no stable case: no mean or worst")
    return f"{unstable}/{cases} case{'s' if cases != 1 else ''} {UNSTABLE} ({over})"
