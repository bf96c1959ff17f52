"""``hddbench simulate`` on a ``task: seek`` experiment: load, run, write, print.  No numerics."""

from __future__ import annotations

from pathlib import Path
from typing import Any

from rich.table import Table

from ..errors import ConfigError
from .evaluate import SEEK_METRICS

__all__ = ["simulate_seek_command", "print_seek_table"]

_HEADS = {"seek_time_ms": "seek [ms]", "overshoot_track": "overshoot [track]",
          "residual_peak": "residual peak", "control_peak_a": "|u| max [A]",
          "control_rate_peak_a": "|Δu| max [A]"}


def _f(v: Any) -> str:
    return "-" if v is None else f"{v:.4g}"


def print_seek_table(metrics: dict[str, Any], title: str, console: Any, err_console: Any) -> None:
    """Worst over cases per seek input; the cases that never settle or are unstable."""
    t = Table(title=title)
    t.add_column("seek input")
    t.add_column("settled", justify="right")
    for m in SEEK_METRICS:
        t.add_column(f"worst {_HEADS[m]}", justify="right")
    t.add_column("worst case")
    for lab, s in metrics["by_input"].items():
        n = sum(1 for r in metrics["cases"] if r["input"] == lab)
        t.add_row(lab, f"{s['settled_rows']}/{n}", *(_f(s["worst"][m]) for m in SEEK_METRICS),
                  str(s["worst_case"].get("seek_time_ms") or "-").split(" | ")[0])
    console.print(t)
    for lab, s in metrics["by_input"].items():
        if s["not_settled"]:
            err_console.print(f"[yellow]{lab}: never settles within the simulation on "
                              f"{len(s['not_settled'])} case(s)[/]")
    bad = metrics["summary"]["unstable_cases"]
    if bad:
        err_console.print(f"[bold red]unstable feedback loop on {len(bad)} case(s):[/] "
                          + ", ".join(bad))


def simulate_seek_command(experiment: Path, *, out: Path | None, revolutions: int | None,
                          seeds: int | None, cases: str | None, force: bool, report: bool,
                          console: Any, err_console: Any) -> None:
    """The body of ``hddbench simulate`` for a seek experiment."""
    from ..output_folders import default_folder, reserve
    from .config import load_seek_experiment
    from .run import run_seek, write_seek_run

    if revolutions is not None:
        raise ConfigError("a seek runs for seek.duration_s, not for revolutions",
                          "--revolutions")
    cfg = load_seek_experiment(experiment).with_seeds(seeds)
    if cases:
        cfg = cfg.with_cases(cases)
    out_dir = out or default_folder(cfg.name, source=cfg.source, key="name")
    with reserve(out_dir, force):  # before computing: a second run to out_dir stops at once
        output = run_seek(cfg)
        write_seek_run(output, out_dir, force=force, report=report)
    print_seek_table(output.metrics, f"{cfg.name} (seek, {len(cfg.plants)} cases, "
                     f"{output.elapsed_s:.2f} s)", console, err_console)
    console.print(f"wrote {out_dir}")
