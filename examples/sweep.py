# %% [markdown]
# # Robustness sweep: the example controller on perturbed plants
#
# `hddbench sweep EXPERIMENT --perturb SPEC` runs an experiment's controller on plants other
# than the benchmark's cases: a grid of loop gains and resonance-frequency shifts here (`fn`
# scales modes 2..n of every model).  The folder holds `sweep.csv` (one row per perturbed
# plant), `summary.json` and figures; `--resume` would reuse finished chunks.
#
# `--quick` sweeps a 3 x 3 grid over 20 revolutions.

# %%
from __future__ import annotations

import argparse
import csv
from pathlib import Path

from _shared import hddbench_cli, repository

parser = argparse.ArgumentParser()
parser.add_argument("--quick", action="store_true", help="3 x 3 grid, 20 revolutions")
args, _ = parser.parse_known_args()
EXPERIMENT = repository() / "configs" / "experiments" / "nss-v1-demo.yaml"
OUT = Path("results/examples/sweep-demo")
grid, revolutions = (("loop_gain=0.8:1.2:3,fn=-10%:+10%:3", "20") if args.quick
                     else ("loop_gain=0.7:1.3:7,fn=-15%:+15%:7", "200"))

# %%
hddbench_cli("sweep", str(EXPERIMENT), "--perturb", grid, "--revolutions", revolutions,
             "--out", str(OUT), "--force")

# %% [markdown]
# Each row of `sweep.csv` is one perturbed plant: its parameters, stability and figures.

# %%
with open(OUT / "sweep.csv", newline="") as f:
    rows = list(csv.DictReader(f))
print(len(rows), "plants;", "columns:", ", ".join(list(rows[0])[:8]), "...")
unstable = [r for r in rows if r.get("stable") in ("False", "false", "0")]
print(f"{len(unstable)} unstable")
