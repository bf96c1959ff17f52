# The starting point of the tuned PID + notch design (README "Tuned designs"): the benchmark
# example's gains (Kp = 2/1665, Ki = 0.05/1665, Kd = 70/1665) and four notches at Ts/2 designed
# with the continuous-time frequencies and damping ratios of the benchmark's notch stage
# (its zeros' and poles' log-mapped equivalents).
kind: pid
name: pid-notch
kp: 0.0012012012012012011
ki: 3.003003003003003e-05
kd: 0.042042042042042045
notches:
  - {f_hz: 4100.0, zeta_zero: 0.065, zeta_pole: 0.206}
  - {f_hz: 8200.0, zeta_zero: 0.036, zeta_pole: 0.362}
  - {f_hz: 12300.0, zeta_zero: 0.030, zeta_pole: 0.303}
  - {f_hz: 5000.0, zeta_zero: 0.0136, zeta_pole: 0.136}
