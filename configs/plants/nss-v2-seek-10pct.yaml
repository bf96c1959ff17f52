# The NSS short-seeking models (18 Ver.2 models, mode 1 the pure double integrator) at the
# toolbox's own loop gains: hdd_plantparam_v2.m sets DeltaKp = [0, 10, -10] %, where the
# short-seeking readme (example2/00Readme.txt) asks for 0, +5, -5 % (nss-v2-seek.yaml). 54 cases.
set: nss-v2-seek-10pct
description: NSS seek problem at the toolbox's loop gains, 54 cases (18 Ver.2 models x 0, +10, -10 %)
