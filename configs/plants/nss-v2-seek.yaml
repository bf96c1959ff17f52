# The NSS short-seeking problem: the 18 Ver.2 models with mode 1 replaced by the pure double
# integrator (rigid body), loop gains 1 + DeltaKp, DeltaKp = [0, +5, -5] % = 54 cases.
set: nss-v2-seek
description: NSS seek problem, 54 cases (18 Ver.2 models x loop gains 0, +5, -5 %)
