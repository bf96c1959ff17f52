# Tuned by hddbench tune: nrpe_3sigma:mean --constraint gain_margin_db:worst>=5 --constraint phase_margin_deg:worst>=30
# values: controller.qe = 4723.92, controller.beta = 16096.9, controller.eta = 50.3329, controller.design_model.zeta.1 = 0.0999666, controller.wt_sections.3.zeta_den = 0.185288
# simulated nrpe_3sigma:mean = 8.6627
kind: sdhinf
name: sdhinf-nss-v1-uniform-2-tuned
description: SD-Hinf servo for nss-v1, uniform-2 implementation of its GHF (Nf = 32)
design_plant: null
design_model:
  modes:
  - 1
  - 2
  - 3
  zeta:
  - 0.5
  - 0.09996660246447724
  - 0.1
qe: 4723.920123454622
eps: null
alpha: 62831.853071795864
beta: 16096.924636747393
zeta1: 0.7
omega1: 9424.77796076938
zeta2: 0.7
omega2: 25132.741228718343
k3: 6283.185307179587
omega3: 125663.70614359173
wt_sections:
- zeta_num: 0.7
  omega_num: 9424.77796076938
  zeta_den: 0.7
  omega_den: 25132.741228718343
- zeta_num: 0.7
  omega_num: 9424.77796076938
  zeta_den: 0.7
  omega_den: 25132.741228718343
- zeta_num: 0.3
  omega_num: 31415.926535897932
  zeta_den: 0.075
  omega_den: 31415.926535897932
- zeta_num: 0.3
  omega_num: 45238.93421169302
  zeta_den: 0.18528756906220592
  omega_den: 45238.93421169302
eta: 50.332900481440795
g: 1.0
d: 1000.0
sensor_noise: 0.1
uncertainty_channel: control
effort: 0.0
delay: null
integrator: eps-shift
integrator_noise: 0.001
delay_position: after-hold
cells: 32
gamma_factor: 1.02
gamma_rtol: 0.0001
minreal_tol: 1.0e-07
implementation: uniform-2
direct: false
sqp_objective: J
min_segment: 0.05
table: false
plant: nss-v1
