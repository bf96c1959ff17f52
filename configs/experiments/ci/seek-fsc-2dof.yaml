# CI regression experiment (hddbench check --all configs/experiments/ci/): seek-fsc-2dof as is.
# Baseline: results/baselines/ci-seek-fsc-2dof.json (re-baseline deliberately with --update).
# Short seeking with two degrees of freedom: a frequency-shaped final-state-control feedforward
# (input-rate base cost, little input energy within +-5 % of the Ver.2 resonances) designed on
# the seek design model (1/s^2 with the 10 us delay), and as the reference of the benchmark's
# example PID + notch feedback the exact response of the nominal full model (m01 at 0 %, with
# its resonances' quasi-static deflection) to that input; all 54 seek cases, 1 and 10 tracks.
# N per distance (16 samples = 0.61 ms for 1 track, 24 = 0.91 ms for 10 tracks): the shortest
# inputs whose worst case over the 54 cases (at +-5 % loop gain) the feedback still settles.
name: ci-seek-fsc-2dof
task: seek
description: frequency-shaped FSC + example PID/notch feedback, 54 seek cases, 1 and 10 tracks
plant: ../../plants/nss-v2-seek.yaml
disturbances: none
seek:
  distances_track: [1, 10]
  duration_s: 0.02
  output_points: 10
feedforward:
  kind: fsc
  name: fs-fsc
  cost: shaped
  base: rate
  frequencies_hz: [3000, 4100, 5000, 7000, 12300, 16400]
  band_pct: 5
  weight: 100
  samples: 24
  samples_by_distance: {1: 16, 10: 24}
  reference_plant: nss-v2-seek
feedback: ../../controllers/nss-demo-pid-notch.yaml
