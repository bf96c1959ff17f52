# seek-fsc-2dof (the same frequency-shaped FSC feedforward, reference and PID + notch feedback)
# on the toolbox's loop gains: the 18 seek models at 0, +10, -10 % (hdd_plantparam_v2.m's
# DeltaKp) instead of the short-seeking readme's 0, +5, -5 %. The inputs were sized on +-5 %.
name: seek-fsc-2dof-10pct
task: seek
description: seek-fsc-2dof at the toolbox's loop gains 0, +10, -10 % (54 seek cases)
plant: ../plants/nss-v2-seek-10pct.yaml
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
feedback: ../controllers/nss-demo-pid-notch.yaml
