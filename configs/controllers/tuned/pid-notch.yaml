# Tuned by hddbench tune: nrpe_3sigma:mean --constraint gain_margin_db:worst>=3 --constraint phase_margin_deg:worst>=30 --constraint nrpe_3sigma:worst<=9.3
# values: controller.kp = 0.00125963, controller.ki = 9.44356e-06, controller.kd = 0.0461914, controller.notches.0.f_hz = 4100.34, controller.notches.0.zeta_pole = 0.425685, controller.notches.3.f_hz = 5215.5, controller.notches.3.zeta_pole = 0.229638
# simulated nrpe_3sigma:mean = 8.2920
kind: pid
name: pid-notch-tuned
description: ''
kp: 0.0012596275442903599
ki: 9.44356070102788e-06
kd: 0.046191430215699894
notch: true
notches:
- f_hz: 4100.339521404652
  zeta_zero: 0.065
  zeta_pole: 0.42568533504052486
- f_hz: 8200.0
  zeta_zero: 0.036
  zeta_pole: 0.362
- f_hz: 12300.0
  zeta_zero: 0.03
  zeta_pole: 0.303
- f_hz: 5215.5039726494815
  zeta_zero: 0.0136
  zeta_pole: 0.2296383793003406
