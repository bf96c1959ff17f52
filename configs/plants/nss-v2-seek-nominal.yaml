# The seek design model: Kg/Tp/s^2 (Ver.2, Kf = 1 N/A) with the 10 us input delay.
set: nss-v2-seek-nominal
description: NSS seek design model, double integrator with the 10 us input delay
