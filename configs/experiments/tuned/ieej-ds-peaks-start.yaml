# The IEEJ dual-stage benchmark (port mode, 1.1 s, 9 cases) with the example controller plus two
# identity peak sections in the PZT path (configs/controllers/tuned/ieej-ds-peaks-start.yaml):
# the start point of the tuned design ieej-ds-peaks.
name: ieej-ds-peaks-start
description: IEEJ example + identity PZT peak sections at 5850 / 6660 Hz, port mode, 1.1 s
plant: ieej-ds
disturbances: ../../disturbances/ieej-ds.yaml
controller: ../../controllers/tuned/ieej-ds-peaks-start.yaml
simulation:
  revolutions: 132
  seeds: 1
  seed: 0
