# Tuned PID + the benchmark's notch stage on the 30 nss-v1 cases (hddbench tune; README "Tuned designs").
name: tuned-pid-notch
description: PID gains tuned by hddbench tune, benchmark notch stage at Ts/2, 30 nss-v1 cases
plant: nss-v1
disturbances: ../../disturbances/nss.yaml
controller: ../../controllers/tuned/pid-notch.yaml
simulation:
  revolutions: 1000
  seeds: 5
  seed: 0
  intersample_points: 8
