# The uniform-2 implementation of the GHF design sdhinf-nss-v1.yaml (Ohno & Hara section IV):
# the same keys except name, description, implementation and table (tests/test_sdhinf.py
# checks that they stay identical).
#
# Sampled-data H-infinity servo with a generalized hold (Ohno & Hara) tuned for the NSS benchmark
# Ver.1 (26.4 kHz, 30 cases). Interconnection: hddbench.controllers.sdhinf.generalised_plant
# (docstring); design model: hddbench.controllers.sdhinf.design_model.
#
# Design logic (the numbers are in the keys below):
# - the design model keeps modes 1-3 of the nominal model 1 (90 Hz, 4.1 kHz, 8.2 kHz) with mode 2
#   and 3 damped more than the drive (0.05 and 0.1 instead of 0.02): the controller sees the
#   4.1 kHz mode and phase-stabilises it over its +-15 % range instead of notching one frequency;
# - eta Wt (the uncertainty weight seen by z1 = eta u) is 0.006 below 1 kHz, 0.045 at 2 kHz,
#   0.3 at 3 kHz, 1.3 at 4 kHz and 2 above 10 kHz, with two peaks (6 at 5 kHz, 6.3 at 7.2 kHz)
#   that force gain stabilisation where the 30 cases have lightly damped modes the design model
#   lacks or misplaces: mode 7 (5 kHz +-5 %, 15x the rigid body, sign-flipped in half of the
#   cases) and mode 3 at -15 % (7 kHz). The largest |P_case / P_design - 1| over the 30 cases is
#   0.03 at 1 kHz, 0.17 at 2 kHz, 0.9 at 3 kHz, 7.4 at 3.5 kHz, 6.1 at 5 kHz, 9 at 7 kHz: Wt
#   deliberately leaves the 3.4-4.8 kHz band (mode 2 +-15 %, phase-stabilised) uncovered, so
#   the small-gain bound ||w1 -> z1|| = 0.68 < 1 is no guarantee for the 30 cases, which are
#   checked one by one. eta = 40 (eta |K| = 0.2 at crossover, 0.5-0.6 from 2 to 4 kHz) keeps
#   the cross term w1 -> z2 = Wt P S near 1: gamma_opt = 1.48 comes from it (1.38) and from
#   the performance channel w2 -> z2 = g W S (1.24); with the paper's eta = 1 it is ~40x larger;
# - W = Qe/(s + eps) + beta/(s + alpha) asks |S| <= gamma w/(g Qe) at low frequency (Qe/(2 pi)
#   = 850 Hz) and <= gamma alpha/(g beta) = 3 gamma above; d = 1000 keeps S P / d below 1.
kind: sdhinf
name: sdhinf-uniform-2
description: SD-Hinf servo for nss-v1, uniform-2 implementation of its GHF (Nf = 32)
plant: nss-v1
design_model:
  modes: [1, 2, 3]
  zeta: [0.5, 0.05, 0.1]          # drive: 0.5, 0.02, 0.02
# W = Qe/(s + eps) + beta/(s + alpha), eq. (3)
qe: 5340.707511102648             # 2 pi 850 [1/s]
alpha: 62831.853071795864         # 2 pi 1e4 [rad/s]
beta: 20943.951023931953          # alpha / 3 [1/s]
# eps: default 3e-3 / Ts = 79.2 rad/s (SDHINF.md section 3)
# Wt, eq. (4): (1.5 kHz -> 4 kHz, zeta 0.7)^3 x peaks at 5 and 7.2 kHz x k3 / (s + w3)
zeta1: 0.7
omega1: 9424.77796076938          # 2 pi 1500 [rad/s]
zeta2: 0.7
omega2: 25132.741228718343        # 2 pi 4000 [rad/s]
wt_sections:
  - {zeta_num: 0.7, omega_num: 9424.77796076938, zeta_den: 0.7, omega_den: 25132.741228718343}
  - {zeta_num: 0.7, omega_num: 9424.77796076938, zeta_den: 0.7, omega_den: 25132.741228718343}
  - {zeta_num: 0.3, omega_num: 31415.926535897932, zeta_den: 0.075, omega_den: 31415.926535897932}
  - {zeta_num: 0.3, omega_num: 45238.93421169302, zeta_den: 0.1, omega_den: 45238.93421169302}
k3: 6283.185307179587             # eta Wt -> 2 at high frequency: k3 = 2 w3 / eta [rad/s]
omega3: 125663.70614359173        # 2 pi 20e3 [rad/s]
# scalar knobs
eta: 40.0
g: 1.0
d: 1000.0
sensor_noise: 0.1
# lifting, synthesis, implementation
cells: 32
gamma_factor: 1.02
implementation: uniform-2
direct: false
sqp_objective: J
min_segment: 0.05
table: false                      # the implementation table: sdhinf-nss-v1.yaml
