# The IEEJ dual-stage disturbances (IEEJ_DUAL_STAGE.md section 5) drawn from the project's own
# seeded streams instead of the port's one legacy recipe: any number of seeds, so a study can
# average over them (what hddbench predict's expectation is judged against).  The filters, the
# RRO and the fast step are those of ieej-ds.yaml; seeded mode keeps D_f's feedthrough and
# evaluates 120 whole revolutions from t = 0.1 s (the mode's defaults, section 11).
name: ieej-ds
description: IEEJ rotational vibration + fan vibration + RRO, seeded streams (any number of seeds)
mode: seeded
rotational_vibration: {enabled: true, scale: 1.0}
fan: {enabled: true, scale: 1.0}
rro: {enabled: true, scale: 1.0}
transient_s: 0.1
