"""How the command line ends: one line on stderr and an exit code, never a traceback.

Exit codes (:mod:`hddbench.errors`): 0 success, 1 a regression (``check``), 2 a user error (bad
input, an existing folder, a failed design, a full disk ...), 3 an internal error: a bug in
hddbench, whose traceback is saved to a file in the system's temporary folder (the message says
which) so it can be reported.  130 after Ctrl-C.

User text is printed as plain text (no rich markup or emoji codes are interpreted in it), and
command-line usage errors are one line too, instead of click's and rich's boxes.
"""

from __future__ import annotations

import errno
import logging
import sys
import warnings
from typing import Any

import typer
import typer.core
from rich.console import Console
from rich.text import Text

from .errors import EXIT_INTERNAL, EXIT_USER, ConfigErrors, HddbenchError, save_traceback

try:  # typer >= 0.2x ships its own copy of click
    from typer._click import exceptions as _cx
except ImportError:  # pragma: no cover - older typer runs on click itself
    from click import exceptions as _cx  # type: ignore[no-redef]

__all__ = ["report_error", "OneLineErrorGroup", "save_traceback", "PASS_THROUGH"]

#: Exceptions a command raises to end itself (exit codes, usage errors): not errors to map.
PASS_THROUGH: tuple[type[BaseException], ...] = (typer.Exit, typer.Abort, _cx.ClickException)
_NO_ARGS = getattr(_cx, "NoArgsIsHelpError", None)


def _printable(message: str) -> str:
    """``message`` on one line: a character that is not printable (a newline, a record
    separator in a YAML key, ...) is shown as its escape (``\\n``, ``\\x1e``)."""
    if message.isprintable():
        return message
    return "".join(c if c.isprintable() else repr(c)[1:-1] for c in message)


def _line(console: Console, label: str, message: str, style: str = "bold red") -> None:
    console.print(Text.assemble((label, style), " ", _printable(message)), highlight=False,
                  soft_wrap=True, emoji=False, markup=False)


def report_error(exc: BaseException, console: Console) -> int:
    """Print ``exc`` as one line on ``console``; the exit code it maps to."""
    if isinstance(exc, ConfigErrors):  # every error of a file at once, one line each
        for line in exc.lines:
            _line(console, "error:", line)
        return int(exc.exit_code)
    if isinstance(exc, HddbenchError):
        _line(console, "error:", str(exc))
        return int(exc.exit_code)
    if isinstance(exc, KeyboardInterrupt):
        _line(console, "interrupted;", "nothing was written", style="")
        return 130
    if isinstance(exc, MemoryError):
        _line(console, "error:", "not enough memory for this run; make it smaller (fewer "
                                 "--cases or --seeds, a shorter run) or use a machine with more "
                                 "memory")
        return EXIT_USER
    if isinstance(exc, OSError) and exc.errno is not None:
        where = f"{exc.filename}: " if exc.filename else ""
        hint = " (disk full)" if exc.errno == errno.ENOSPC else ""
        _line(console, "error:", f"{where}{exc.strerror or exc}{hint}")
        return EXIT_USER
    saved = save_traceback(exc)
    where = f"the traceback is saved in {saved}" if saved else "the traceback could not be saved"
    _line(console, "internal error:", f"{type(exc).__name__}: {exc} (a bug in hddbench; {where}; "
                                      "please report it)")
    return EXIT_INTERNAL


class _WarningHandler(logging.Handler):
    """``hddbench`` log warnings as ``warning: ...`` lines on stderr."""

    def __init__(self, console: Console) -> None:
        super().__init__(logging.WARNING)
        self.console = console

    def emit(self, record: logging.LogRecord) -> None:
        _line(self.console, "warning:", record.getMessage(), style="yellow")


def _install_warnings(console: Console) -> None:
    log = logging.getLogger("hddbench")
    if not any(isinstance(h, _WarningHandler) for h in log.handlers):
        log.addHandler(_WarningHandler(console))


class OneLineErrorGroup(typer.core.TyperGroup):
    """The app's command group: usage errors and anything that escapes a command as one line."""

    err_console = Console(stderr=True, emoji=False)

    def main(self, *args: Any, **kwargs: Any) -> Any:
        """Run the command line; exit with the code of :func:`report_error` on any failure."""
        standalone_mode = kwargs.get("standalone_mode", True)
        kwargs["standalone_mode"] = False
        _install_warnings(self.err_console)
        try:
            with warnings.catch_warnings():
                # floating-point notes (overflow, invalid value) name source lines, not the
                # user's input; the outcome is judged and reported in words
                warnings.filterwarnings("ignore", category=RuntimeWarning)
                rv = super().main(*args, **kwargs)
        except _cx.UsageError as exc:
            if _NO_ARGS is not None and isinstance(exc, _NO_ARGS):
                typer.echo(exc.format_message(), err=True)
                code = exc.exit_code
            else:
                cmd = exc.ctx.command_path if exc.ctx is not None else "hddbench"
                _line(self.err_console, "error:", f"{exc.format_message()} (see {cmd} --help)")
                code = EXIT_USER
        except _cx.ClickException as exc:
            _line(self.err_console, "error:", exc.format_message())
            code = exc.exit_code
        except typer.Abort:
            _line(self.err_console, "interrupted;", "nothing was written", style="")
            code = 130
        except Exception as exc:  # noqa: BLE001 - the last line of defence
            code = report_error(exc, self.err_console)
        else:
            code = rv if isinstance(rv, int) else 0
        if not standalone_mode:
            return code
        sys.exit(code)
