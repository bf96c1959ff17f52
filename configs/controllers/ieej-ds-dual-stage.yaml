# A dual-stage design for the IEEJ benchmark by sensitivity decoupling (controllers/dual_stage.py;
# Mori et al., IEEE Trans. Magn. 27(6), 1991): the VCM loop for an 800 Hz crossover, the PZT loop
# for 2.5 kHz, on the plant set's nominal model (case 2, RT), notches at Ts/2 on each actuator's
# largest resonances.
kind: dual-stage
name: ieej-ds-dual-stage
description: sensitivity-decoupling dual-stage design, VCM 800 Hz / PZT 2.5 kHz crossovers
plant: ieej-ds
vcm_crossover_hz: 800
pzt_crossover_hz: 2500
