# The IEEJ dual-stage benchmark (VCM + PZT) with its example controller on all 9 cases, as the
# public Python port runs it: 1.1 s (132 revolutions), 20 fast steps per Ts, the port's
# disturbance recipe.  Figures: 3 sigma(yc) [%TW] on the fast grid, max|ycp| [nm], NRPE 3 sigma
# and RPEpp of the sampled error [%TW] (IEEJ_DUAL_STAGE.md section 8).
name: ieej-ds-example
description: IEEJ dual-stage example controller on the 9 ieej-ds cases, port mode, 1.1 s
plant: ieej-ds
disturbances: ../disturbances/ieej-ds.yaml
controller: ../controllers/ieej-ds-example.yaml
simulation:
  revolutions: 132
  seeds: 1
  seed: 0
