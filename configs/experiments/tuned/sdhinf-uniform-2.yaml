# Tuned sdhinf-uniform-2 on the 30 nss-v1 cases (hddbench tune; README "Tuned designs").
name: tuned-sdhinf-uniform-2
description: tuned by hddbench tune, 30 nss-v1 cases
plant: nss-v1
disturbances: ../../disturbances/nss.yaml
controller: ../../controllers/tuned/sdhinf-uniform-2.yaml
simulation:
  revolutions: 1000
  seeds: 5
  seed: 0
  intersample_points: 8
