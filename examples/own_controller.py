# %% [markdown]
# # Evaluate your own controller: from YAML, from python-control, from a `.mat` file
#
# One controller, the benchmark's example PID followed by its four notches at Ts/2, entered
# three ways.  Each way runs the NSS track-following benchmark (Ver.1, 30 cases) and the three
# give the *same* figures, bit for bit: the coefficients are the same and so is the seed.
#
# Run it as a script (`python examples/own_controller.py`), cell by cell in an editor that
# understands `# %%` cells, or as a notebook (`jupytext --to notebook examples/own_controller.py`).
# `--quick` uses a few cases and revolutions (the tests do).  Files are written under
# `results/examples/` of the current folder.

# %%
from __future__ import annotations

import argparse
from pathlib import Path

import control
import numpy as np
import scipy.io
import yaml

import hddbench
from hddbench.controllers import benchmark_notches, series

parser = argparse.ArgumentParser()
parser.add_argument("--quick", action="store_true", help="3 cases x 20 revolutions")
args, _ = parser.parse_known_args()
REVOLUTIONS, CASES = (20, [0, 1, 2]) if args.quick else (200, None)
WORK = Path("results/examples/own-controller")
WORK.mkdir(parents=True, exist_ok=True)

# The PID C1(z) = (72 z^2 - 141.95 z + 70) / (1665 (z^2 - z)) at Ts; input e = -PES [track],
# output [A].
NUM = [72 / 1665, -141.95 / 1665, 70 / 1665]
DEN = [1.0, -1.0, 0.0]

# %% [markdown]
# ## 1. From YAML
#
# A controller file (`kind: discrete`: a stage at Ts, a stage at Ts/2) and an experiment that
# names the plant set, the disturbances and the controller.  On the command line this is
# `hddbench simulate experiment.yaml`; in Python, `hddbench.run`.

# %%
notches = [
    {"A": [[1.606, -0.8177], [1, 0]], "B": [0.935, 0], "C": [-0.1059, 0.1206], "D": 0.935},
    {"A": [[0.8627, -0.4936], [1, 0]], "B": [0.7434, 0], "C": [-0.2204, 0.4382], "D": 0.7434},
    {"A": [[0.2247, -0.4117], [1, 0]], "B": [0.6945, 0], "C": [0.01887, 0.5033], "D": 0.6945},
    {"A": [[1.533, -0.8506], [1, 0]], "B": [0.9308, 0], "C": [-0.1097, 0.1333], "D": 0.9308},
]
controller_yaml = {
    "kind": "discrete",
    "name": "my-pid-notch",
    "stage1": {"num": NUM, "den": DEN},
    "stage2": {"rate_multiple": 2, "sections": notches},
}
(WORK / "my-pid-notch.yaml").write_text(yaml.safe_dump(controller_yaml, sort_keys=False))
experiment = {
    "name": "my-pid-notch-nss-v1",
    "plant": "nss-v1",
    "disturbances": "nss",
    "controller": "my-pid-notch.yaml",
    "simulation": {"revolutions": REVOLUTIONS, "seeds": 1, "seed": 0},
}
(WORK / "experiment.yaml").write_text(yaml.safe_dump(experiment, sort_keys=False))

run_yaml = hddbench.run(WORK / "experiment.yaml", cases=CASES)
print(run_yaml.table())
run_yaml.save(WORK / "run-yaml", force=True)
run_yaml  # in a notebook: the summary, the stability of every case, where the folder is

# %% [markdown]
# ## 2. From python-control
#
# Any discrete `TransferFunction` or `StateSpace` with `dt` equal to the plant's Ts (a
# continuous one needs `method="zoh"` or `"tustin"`), followed by the benchmark's notch stage.

# %%
Ts = hddbench.load_plant_set("nss-v1").timing.sample_time
pid = control.tf(NUM, DEN, Ts)
run_control = hddbench.evaluate(series(pid, benchmark_notches()), revolutions=REVOLUTIONS,
                                cases=CASES)
print(run_control.table())

# %% [markdown]
# ## 3. From a MATLAB/Octave `.mat` file
#
# In Octave: `save('-v7', 'pid.mat', 'num', 'den', 'Ts')` (the default text format is not a MAT
# file).  Here scipy writes the same file.  `Ts` in the file is checked against the plant's.

# %%
scipy.io.savemat(WORK / "pid.mat", {"num": np.array([NUM]), "den": np.array([DEN]), "Ts": Ts})
controller_mat = {**controller_yaml, "name": "my-pid-notch-mat", "stage1": {"file": "pid.mat"}}
(WORK / "my-pid-notch-mat.yaml").write_text(yaml.safe_dump(controller_mat, sort_keys=False))
run_mat = hddbench.run({**experiment, "controller": str(WORK / "my-pid-notch-mat.yaml")},
                       cases=CASES)
print(run_mat.table())

# %% [markdown]
# ## The three agree
#
# Same coefficients, same seed: the same numbers to the last bit.

# %%
for name in ("nrpe_3sigma", "rpe_pp", "pes_3sigma"):
    values = [r.summary["mean"][name] for r in (run_yaml, run_control, run_mat)]
    print(f"{name:12s} mean over the cases: " + " / ".join(f"{v:.6f}" for v in values))
    assert values[0] == values[1] == values[2], values
