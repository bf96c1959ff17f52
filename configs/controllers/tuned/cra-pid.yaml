# CRA-PID of the first seed paper (Chaoraingern et al.): tau = 0.0016 s, alpha = (1.2, 6, 6), k = 1.25 (eq. 39: a3 k^3, a2 k^5, a1 k^6, a0 k^6).
# Design model: Pn of nss-v1 (eq. 34); Tustin at Ts (eq. 40); followed by the benchmark's
# Ts/2 notch stage (the paper's Fig. 7 is the toolbox model).
kind: cra-pid
name: cra-pid
plant: nss-v1
tau: 0.0016
alpha: [1.2, 6.0, 6.0]
k: 1.25
scaling: paper-eq39
notch: true
