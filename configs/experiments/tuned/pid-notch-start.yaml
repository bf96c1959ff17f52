# The starting point of the PID + notch tuning (README "Tuned designs").
name: tuned-pid-notch-start
description: starting point of the PID + notch tuning (benchmark gains, benchmark-equivalent notches)
plant: nss-v1
disturbances: ../../disturbances/nss.yaml
controller: ../../controllers/tuned/pid-notch-start.yaml
simulation:
  revolutions: 1000
  seeds: 5
  seed: 0
  intersample_points: 8
