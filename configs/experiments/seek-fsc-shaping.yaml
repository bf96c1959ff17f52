# Plain vs frequency-shaped final-state control, open loop on the 18 seek models at 0 % loop
# gain, 10 tracks in N = 23 samples (the toolbox demo's setting): the shaped input puts little
# energy within +-5 % of the Ver.2 resonances and excites them less (residual-vibration peak).
name: seek-fsc-shaping
task: seek
description: plain (input-rate) vs frequency-shaped FSC, open loop, 18 seek models at 0 %
plant: {set: nss-v2-seek, loop_gains: [1.0]}
disturbances: none
seek:
  distances_track: [10]
feedforward:
  - {kind: fsc, name: fsc-rate, samples: 23, cost: rate}
  - {kind: fsc, name: fsc-energy, samples: 23, cost: energy}
  - kind: fsc
    name: fs-fsc
    samples: 23
    cost: shaped
    base: rate
    frequencies_hz: [3000, 4100, 5000, 7000, 12300, 16400]
    band_pct: 5
    weight: 100
