# Sampled-data H-infinity servo with a generalized hold: Ohno & Hara's design parameters
# (section III.D; SDHINF.md section 6) on their nominal plant Fs^2/s^2 with 20 us input delay
# at 10 kHz. Interconnection: hddbench.controllers.sdhinf.generalised_plant (docstring).
kind: sdhinf
name: sdhinf-ohno-hara
description: Ohno & Hara SD-Hinf servo, GHF with Nf = 32, non-uniform 4-segment implementation
plant: double-integrator          # design and simulation model (Fs^2/s^2, 10 kHz)
# W = Qe/(s + eps) + beta/(s + alpha), eq. (3)
qe: 638.0                         # [1/s]
eps: 30.0                         # [rad/s], eps Ts = 3e-3 (SDHINF.md section 3)
alpha: 62831.853071795864         # 2 pi 1e4 [rad/s]
beta: 10000.0                     # [1/s]
# Wt, eq. (4)
zeta1: 0.4
omega1: 25132.741228718345        # 2 pi 4000 [rad/s]
zeta2: 0.05
omega2: 30159.289474462014        # 2 pi 4800 [rad/s]
k3: 25200.0                       # [rad/s]
omega3: 25000.0                   # [rad/s]
# Fig. 2 reading: the closest of benchmarks/study_ohno_hara.py (order 6 and
# sigma_max(M - Btilde Hc) ratio 0.21 as in the paper; README "Sampled-data H-inf"):
# w1 at the plant input, z1 = eta Wt u_p, plus a small direct control penalty z3 = effort u
uncertainty_channel: plant-input
effort: 0.01
# scalar knobs
eta: 1.0                          # z1 = eta Wt u_p
g: 0.316                          # output disturbance g W w2
d: 80.0                           # torque disturbance w3 / d
sensor_noise: 0.1                 # discrete measurement noise (ours)
# lifting, synthesis, implementation
cells: 32
gamma_factor: 1.02
implementation: nonuniform-4
direct: false
sqp_objective: J                  # the paper's eq. (6); "sigma" for sigma_max(M - Btilde Hc)
min_segment: 0.05
