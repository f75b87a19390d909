# %% [markdown]
# # demwf from Python: a run, a sweep, a plot
#
# This script is the tutorial's Python part (jupytext percent format: open it as a notebook with
# `jupytext --to notebook examples/tutorial.py`, or run it with `python examples/tutorial.py`).
# It pulls two cohesive particles apart (E5, `pair-tensile`) on the reference engine, reads the
# run's result, sweeps the cohesion energy density and plots the pull-off force against it with
# the analytic value.  Everything is in SI units.  The test suite runs it (tests/test_api.py).

# %%
import sys
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

import demwf  # noqa: E402

out = Path(sys.argv[1]) if len(sys.argv) > 1 else Path("tutorial-output")
runs = out / "runs"

# %% [markdown]
# ## One run
# `demwf.run` takes the experiment's parameters as keywords (`demwf params pair-tensile` lists them
# with units); `gamma` is the cohesion energy density [J/m^3].  A run with the same hash is reused.

# %%
run = demwf.run("pair-tensile", engine="reference", gamma=1e10, runs_dir=runs, progress=False)
print(run.dir)
print(f"pull-off force {run.summary['pull_off_force']:.4g} N "
      f"(analytic {run.summary['analytic_pull_off_force']:.4g} N)")

# %% [markdown]
# ## Its result
# `run.result` is the lazy result file: arrays come off disk when asked for.  The upper particle's
# probe holds its position [m], velocity [m/s] and the force on it [N] at every sample time [s].

# %%
res = run.result
upper = res.probe("upper")
print(res.time.shape, upper["force"].shape, f"{res.time[-1]:.3g} s")

# %% [markdown]
# ## A sweep
# `demwf.sweep` runs every combination of the grid (resumable) and returns a pandas DataFrame.

# %%
table = demwf.sweep("pair-tensile", grid={"gamma": [2e9, 5e9, 1e10]}, engines=["reference"], runs_dir=runs,
                    progress=False)
table = table[table["status"] == "ok"].sort_values("gamma")
print(table[["gamma", "pull_off_force", "analytic_pull_off_force", "pull_off_force_rel_error"]])

# %% [markdown]
# ## A plot

# %%
fig, ax = plt.subplots(figsize=(5, 3.5))
g = table["gamma"].astype(float)
ax.plot(g, table["analytic_pull_off_force"] * 1e6, "k-", label="analytic")
ax.plot(g, table["pull_off_force"] * 1e6, "o", label="reference engine")
ax.set_xlabel("cohesion energy density gamma [J/m^3]")
ax.set_ylabel("pull-off force [uN]")
ax.legend()
fig.tight_layout()
png = out / "pull_off_vs_gamma.png"
fig.savefig(png, dpi=120)
print(png)
