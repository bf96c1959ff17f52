"""Controller kinds: ``kind`` name -> (config model, design function), imported on demand."""

from __future__ import annotations

import importlib
from collections.abc import Callable
from dataclasses import dataclass
from functools import cache
from typing import Any

__all__ = ["ControllerKind", "controller_kind", "controller_kind_names"]

#: kind -> (module, config model class, design function)
_KINDS = {
    "discrete": ("hddbench.controllers.custom", "DiscreteConfig", "design"),
    "dual-stage": ("hddbench.controllers.dual_stage", "DualStageConfig", "design"),
    "cra-pid": ("hddbench.controllers.cra_pid", "CraPidConfig", "design"),
    "pid": ("hddbench.controllers.pid", "PidConfig", "design"),
    "sdhinf": ("hddbench.controllers.sdhinf", "SdhinfConfig", "design"),
    "h2-multimodel": ("hddbench.problems.nss_tf.h2_design", "H2MultiModelConfig", "design"),
}


@dataclass(frozen=True)
class ControllerKind:
    """A designer: its config model and ``design(config, plant_set) -> Controller``."""

    name: str
    config_model: Any
    design: Callable[..., Any]


def controller_kind_names() -> list[str]:
    """Every controller kind a config may name."""
    return sorted(_KINDS)


@cache
def controller_kind(name: str) -> ControllerKind:
    """The designer of one kind (its module is imported only now)."""
    module, model, fn = _KINDS[name]
    mod = importlib.import_module(module)
    return ControllerKind(name, getattr(mod, model), getattr(mod, fn))
