"""Shared fixtures: the benchmark plant sets and the demo controller."""

from __future__ import annotations

from pathlib import Path

import matplotlib
import pytest

matplotlib.use("Agg")

REPO = Path(__file__).resolve().parents[1]
CONFIGS = REPO / "configs"


@pytest.fixture(scope="session")
def nss_v1():
    from hddbench.problems.nss_common.plants import load_plant_set

    return load_plant_set("nss-v1")


@pytest.fixture(scope="session")
def demo_controller(nss_v1):
    from hddbench.controllers.baseline import nss_demo_controller

    return nss_demo_controller(nss_v1.timing.sample_time)
