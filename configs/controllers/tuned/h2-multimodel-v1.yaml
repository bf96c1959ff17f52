# Multi-model H2 design (hddbench/problems/nss_tf/h2_design.py, SLSQP, analytic gradients) on the nss-v1 cases:
# order 4 at Ts + the benchmark's notch stage at Ts/2; constraints Gm >= 5 dB, Pm >= 30 deg on every case (margin disc).
# From the benchmark's example PID (padded to order 4): 40 SLSQP iterations (91 evaluations, 391 s), then
# 113 more to convergence (170 evaluations, each with its gradient, 761 s; load 8-14 on 2 cores).
# Predicted (stationary) NRPE 3sigma: mean 7.734, worst 7.938 %TP.
kind: discrete
name: h2-multimodel-v1
description: multi-model H2 design (hddbench tune --method gradient), order 4 at Ts
  + the benchmark's notch stage at Ts/2
stage1:
  num:
  - 0.04110343870660722
  - -0.1113175949953861
  - 0.10506765470133746
  - -0.03798232442351143
  - 0.003373947456908378
  den:
  - 1.0
  - -1.2501837859366352
  - 0.0505904087450479
  - 0.11850537037458214
  - 0.19593453872520233
stage2:
  rate_multiple: 2
  sections:
  - A:
    - - 1.606
      - -0.8177
    - - 1.0
      - 0.0
    B:
    - 0.935
    - 0.0
    C:
    - -0.1059
    - 0.1206
    D: 0.935
  - A:
    - - 0.8627
      - -0.4936
    - - 1.0
      - 0.0
    B:
    - 0.7434
    - 0.0
    C:
    - -0.2204
    - 0.4382
    D: 0.7434
  - A:
    - - 0.2247
      - -0.4117
    - - 1.0
      - 0.0
    B:
    - 0.6945
    - 0.0
    C:
    - 0.01887
    - 0.5033
    D: 0.6945
  - A:
    - - 1.533
      - -0.8506
    - - 1.0
      - 0.0
    B:
    - 0.9308
    - 0.0
    C:
    - -0.1097
    - 0.1333
    D: 0.9308
