# CI regression experiment (hddbench check --all configs/experiments/ci/): the IEEJ dual-stage
# example controller on all 9 ieej-ds cases in port mode, shortened to 16 revolutions (the
# window then holds the 4 whole revolutions after t = 0.1 s).
# Baseline: results/baselines/ci-ieej-ds-example.json (re-baseline deliberately with --update).
name: ci-ieej-ds-example
description: CI gate - IEEJ dual-stage example controller, 9 ieej-ds cases, port mode, 16 revolutions
plant: ieej-ds
disturbances: ../../disturbances/ieej-ds.yaml
controller: ../../controllers/ieej-ds-example.yaml
simulation:
  revolutions: 16
  seeds: 1
  seed: 0
