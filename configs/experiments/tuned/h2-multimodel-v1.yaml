# Multi-model H2 design (hddbench/problems/nss_tf/h2_design.py, SLSQP, analytic gradients) on the nss-v1 cases:
# order 4 at Ts + the benchmark's notch stage at Ts/2; constraints Gm >= 5 dB, Pm >= 30 deg on every case (margin disc).
name: tuned-h2-multimodel-v1
description: multi-model H2 design (order 4 + benchmark notch stage), nss-v1 cases
plant: nss-v1
disturbances: ../../disturbances/nss.yaml
controller: ../../controllers/tuned/h2-multimodel-v1.yaml
simulation:
  revolutions: 1000
  seeds: 5
  seed: 0
  intersample_points: 8
