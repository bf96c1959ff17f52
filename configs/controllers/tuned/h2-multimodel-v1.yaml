# Multi-model H2 design (hddbench/problems/nss_tf/h2_design.py, SLSQP, analytic gradients) on the nss-v1 cases:
# order 4 at Ts + the benchmark's notch stage at Ts/2; constraints Gm >= 5 dB, Pm >= 30 deg on every case (margin disc).
# From the benchmark's example PID padded to order 4: 153 SLSQP iterations on a log grid (261 evaluations, each with
# its gradient, 1150 s at load 8-14) reached 7.73 but with worst Gm 3.2 dB (a |S| peak between grid points);
# then on the grid densified across every plant mode, 69 more evaluations (193 s): predicted mean NRPE 7.652,
# worst 7.851 %TP; measured worst Gm 5.39 dB, worst Pm 41.7 deg, max |S| 7.04 dB (loop_margins, all 30 cases).
kind: discrete
name: h2-multimodel-v1
description: multi-model H2 design (hddbench tune --method gradient), order 4 at Ts
  + the benchmark's notch stage at Ts/2
stage1:
  num:
  - 0.0271006368697385
  - -0.06946381663578162
  - 0.05051010934415872
  - 0.00018909820744182626
  - -0.0082634343611457
  den:
  - 1.0
  - -1.507870253753545
  - -0.22701465554481598
  - 1.168983952969154
  - -0.39173251203111636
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
