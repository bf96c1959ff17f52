# Tuned by hddbench tune: nrpe_3sigma:mean 
# values: controller.tau = 0.0023337, controller.alpha.0 = 1.3639, controller.alpha.1 = 7.21979, controller.alpha.2 = 4.12315, controller.k = 1.29668
# simulated nrpe_3sigma:mean = 8.2263
kind: cra-pid
name: cra-pid-k1.25-tuned
tau: 0.0023337024478042832
alpha:
- 1.363904746197353
- 7.219788633873288
- 4.123145775413731
k: 1.296684213998883
scaling: paper-eq39
prewarp_hz: null
notch: true
solver: auto
plant: nss-v1
