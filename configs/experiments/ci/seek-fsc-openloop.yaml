# CI regression experiment (hddbench check --all configs/experiments/ci/): seek-fsc-openloop as is.
# Baseline: results/baselines/ci-seek-fsc-openloop.json (re-baseline deliberately with --update).
# The toolbox's short-seeking demo (example2/seekdemo.m): each of its three example feedforward
# inputs (FSC, two frequency-shaped FSC; 10 tracks in N = 23 samples) replayed open loop on the
# 18 seek models at 0 % loop gain, output on the Ts/10 grid, 20 ms, no disturbances.
name: ci-seek-fsc-openloop
task: seek
description: toolbox example feedforward inputs, open loop, 18 seek models at 0 % loop gain
plant: {set: nss-v2-seek, loop_gains: [1.0]}
disturbances: none
seek:
  distances_track: [10]
  duration_s: 0.02
  output_points: 10
feedforward:
  - {name: fsc, file: "package:nss_seek_feedforward.csv", column: u_fsc, reference: y_fsc}
  - {name: fsfsc1, file: "package:nss_seek_feedforward.csv", column: u_fsfsc1, reference: y_fsfsc1}
  - {name: fsfsc2, file: "package:nss_seek_feedforward.csv", column: u_fsfsc2, reference: y_fsfsc2}
