# The IEEJ dual-stage benchmark's disturbances (IEEJ_DUAL_STAGE.md section 5), on the fast step
# Tsc = Ts/20: rotational vibration at the VCM input, fan-induced vibration at the head, RRO at
# the error (e = dRRO - y).  Every choice the port makes is a named key here.
name: ieej-ds
description: IEEJ rotational vibration + fan vibration + RRO, the port's legacy-seed recipe
# port:   np.random.seed(k); rand(N, 1) - 0.5 for k = 1..14 -> replays the port bit for bit (1 seed)
# seeded: the project's streams default_rng([100 + k, seed]) (any number of seeds)
mode: port
rotational_vibration: {enabled: true, scale: 1.0}
fan: {enabled: true, scale: 1.0}
rro: {enabled: true, scale: 1.0}        # file: my_rro.csv (one value per sector, x 0.5e-10 m)
# The port's quirks (section 11); unset = the mode's default (port mode: the port's behaviour).
rv_feedthrough: null       # port: false (D_f's 3e-10 feedthrough dropped); seeded: true
evaluation_window: null    # port: "port" (off by one, 1,007,999 samples); seeded: "exact"
transient_s: 0.1           # evaluation starts at t = 0.1 s
# The PZT normalisation is the plant set's: ieej-ds (the port's divisors) or ieej-ds-exact-dc.
