"""The IEEJ dual-stage HDD benchmark (VCM + PZT, T. Atsumi), as its public Python port runs it.

IEEJ_DUAL_STAGE.md is the specification; section numbers below refer to it.

- :mod:`.plants`: the 9 cases of the dual-stage plant (plant sets ``ieej-ds``,
  ``ieej-ds-exact-dc``);
- :mod:`.controller`: the example controller (Cd at Ts, Fm at Ts/2, per actuator);
- :mod:`.disturbances`: rotational vibration, fan-induced vibration and RRO on the fast step
  Ts/20, ``port`` (legacy-seed recipe) and ``seeded`` modes;
- :mod:`.evaluation`: the window and the figures (3 sigma(yc) on the fast grid, max|ycp|, NRPE
  and RPEpp of the sampled error);
- :mod:`.run`: one experiment through the shared loop and engine;
- :mod:`.report`: its report section.
"""

from __future__ import annotations

__all__: list[str] = []
