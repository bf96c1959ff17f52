# %% [markdown]
# # Tune a controller on the predictor: `hddbench tune`
#
# `hddbench tune` searches numeric keys of a controller config (here the CRA-PID's
# adjustment `k` and time constant `tau`) on the analytic predictor, which gives the expected
# benchmark figures of every case in milliseconds, under stability on every case; then it
# simulates the best candidates and keeps the best *by simulation*.  The run folder holds the
# verified run, the tuned `controller.yaml`, the search trace and `tune.json`.
#
# `--quick` uses a tiny budget and a short verification; `examples/tune_pid_gain.py` shows the
# same idea with scipy over `hddbench.evaluate`.

# %%
from __future__ import annotations

import argparse
import json
from pathlib import Path

import yaml
from _shared import hddbench_cli, repository

parser = argparse.ArgumentParser()
parser.add_argument("--quick", action="store_true", help="8 evaluations, 20 revolutions")
args, _ = parser.parse_known_args()
EXPERIMENT = repository() / "configs" / "experiments" / "cra-k1.yaml"
OUT = Path("results/examples/tune-cra")
budget, revolutions = ("8", "20") if args.quick else ("60", "200")

# %%
hddbench_cli(
    "tune", str(EXPERIMENT),
    "--vary", "controller.k=0.9:1.3", "--vary", "controller.tau=0.0014:0.0024:log",
    "--objective", "nrpe_3sigma:mean", "--constraint", "gain_margin_db:worst>=4",
    "--budget", budget, "--revolutions", revolutions, "--seeds", "1", "--candidates", "1",
    "--seed", "0", "--no-report", "--out", str(OUT), "--force",
)

# %% [markdown]
# The tuned controller is a config like any other: use it with `controller: controller.yaml`.

# %%
tuned = yaml.safe_load((OUT / "controller.yaml").read_text())
print({k: tuned[k] for k in ("kind", "tau", "alpha", "k")})
summary = json.loads((OUT / "tune.json").read_text())
print(sorted(summary))
