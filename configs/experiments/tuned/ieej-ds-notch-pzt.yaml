# The IEEJ dual-stage benchmark (port mode, 1.1 s, 9 cases) with the example controller's PZT
# multirate filter replaced by two notches (configs/controllers/tuned/ieej-ds-notch-pzt.yaml):
# the start point of the tuned designs.
name: ieej-ds-notch-pzt
description: IEEJ example with two notches in place of the PZT multirate filter, port mode, 1.1 s
plant: ieej-ds
disturbances: ../../disturbances/ieej-ds.yaml
controller: ../../controllers/tuned/ieej-ds-notch-pzt.yaml
simulation:
  revolutions: 132
  seeds: 1
  seed: 0
