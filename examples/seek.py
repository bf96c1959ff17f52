# %% [markdown]
# # Short seeking: a final-state-control feedforward with feedback
#
# The NSS benchmark's second problem: move the head 1 or 10 tracks and settle within
# ±0.1 track.  `configs/experiments/seek-fsc-2dof.yaml` designs a frequency-shaped final-state
# control (FSC) input per distance and adds the benchmark's example PID + notches as feedback
# (a two-degree-of-freedom seek); it runs on the 54 `nss-v2-seek` cases.
#
# Seek experiments run through the CLI (`hddbench simulate`, `design`, `report`, `sweep`);
# here the notebook calls it and reads the run folder.  `--quick` runs 6 cases.

# %%
from __future__ import annotations

import argparse
import json
from pathlib import Path

from _shared import hddbench_cli, repository

parser = argparse.ArgumentParser()
parser.add_argument("--quick", action="store_true", help="6 of the 54 cases")
args, _ = parser.parse_known_args()
EXPERIMENT = repository() / "configs" / "experiments" / "seek-fsc-2dof.yaml"
OUT = Path("results/examples/seek-fsc-2dof")
cases = ["--cases", "0-5"] if args.quick else []

# %% [markdown]
# The experiment: the FSC inputs are designed on the double-integrator model with its 10 µs
# delay, the reference trajectory is the nominal full model's response.

# %%
print(EXPERIMENT.read_text())

# %%
hddbench_cli("simulate", str(EXPERIMENT), "--out", str(OUT), "--force", *cases)

# %% [markdown]
# The run folder holds `metrics.json` (per case and seek distance: seek time, overshoot,
# residual vibration, control peak), the report and its figures.

# %%
metrics = json.loads((OUT / "metrics.json").read_text())
worst = metrics["summary"]["worst"]
print(json.dumps(worst, indent=1))
print(sorted(p.name for p in OUT.glob("*.png")))

# %% [markdown]
# In a notebook, show a figure with `IPython.display.Image(OUT / "seek_response.png")`.
