# %% [markdown]
# # The IEEJ dual-stage benchmark (VCM + PZT)
#
# The benchmark's example controller (a VCM controller and a PZT controller at Ts, each followed
# by a multirate filter at Ts/2) on its 9 cases: three temperatures times three PZT gains.  The
# figures are 3σ of the head position over every fast sample of the window, in % of the track
# width, and the PZT's largest stroke in nm; the source's own figures are printed next to them.
# `--quick` runs cases 1 and 9 only (the whole window each: the benchmark fixes it).

# %%
from __future__ import annotations

import argparse

from _shared import repository

import hddbench

parser = argparse.ArgumentParser()
parser.add_argument("--quick", action="store_true", help="cases 1 and 9 only")
args, _ = parser.parse_known_args()
EXPERIMENT = repository() / "configs" / "experiments" / "ieej-ds-example.yaml"
CASES = [0, 8] if args.quick else None

# %%
run = hddbench.run(EXPERIMENT, cases=CASES, analyse=False)
print(run.table())
run

# %% [markdown]
# The source's figures, read off its plots (±0.02): 3σ(yc) [%TW] and max |ycp| [nm] of cases 1-9.

# %%
SOURCE_YC = [13.51, 13.17, 14.08, 13.17, 12.80, 13.66, 13.88, 13.58, 14.55]
SOURCE_YCP = [14.33, 13.70, 14.30, 14.57, 13.76, 14.42, 14.14, 13.62, 14.12]
for case, c in zip(CASES or range(9), run.cases, strict=True):
    print(f"case {case + 1} ({c['label']}): 3σ(yc) {c['yc_3sigma']:.3f} %TW "
          f"(source {SOURCE_YC[case]:.2f}), max|ycp| {c['ycp_max_abs']:.3f} nm "
          f"(source {SOURCE_YCP[case]:.2f})")
    assert abs(c["yc_3sigma"] - SOURCE_YC[case]) <= 0.02 + 1e-9
    assert abs(c["ycp_max_abs"] - SOURCE_YCP[case]) <= 0.02 + 1e-9
