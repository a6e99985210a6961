"""
From CSV recordings to a conditioned primitive and a robot plan
===============================================================

The eight recordings of a 3-joint reach shipped in ``examples/data/reach`` are read with
:func:`promp.read_demos`, a ProMP is fitted, conditioned on a via-point and a final velocity,
plotted over the unconditioned primitive, and exported as a per-step plan with the feedback
controller's gains (what ``promp export --controller`` writes).

Run: ``python examples/plot_reach.py`` (needs ``promp[plot]``); it runs in a few seconds.
"""

# %%
# Read the recordings
# -------------------
# One file per demonstration, a header row ``t,shoulder,elbow,wrist``. Each recording has its
# own duration, sampling rate and clock; the model's time runs from 0 to the mean duration.
from pathlib import Path

import numpy as np

import promp

try:
    here = Path(__file__).resolve().parent
except NameError:  # sphinx-gallery runs the example in examples/, without __file__
    here = Path.cwd()
data = promp.read_demos(sorted((here / "data" / "reach").glob("*.csv")))
print(data.n_demos, "demonstrations of", data.dof_names)
print("durations:", [round(float(t[-1] - t[0]), 2) for t in data.times])

# %%
# Fit and condition
# -----------------
model = promp.ProMP.fit(
    data.positions, promp.GaussianBasis(10), times=data.times, dof_names=data.dof_names
)
via = model.condition_on(
    [
        promp.ViaPoint(1.0, position=[0.5, 0.1, 0.16], position_std=0.02),
        promp.ViaPoint(model.duration, velocity=[0.0, 0.0, 0.0], velocity_std=0.01),
    ]
)
print(f"duration {model.duration:.3f} s, {model.fit_info.n_iter} EM iterations")

# %%
# Plot
# ----
# The conditioned primitive (blue) over the prior (grey), with samples, the recordings
# (time-normalised to the model's duration) and the via-points.
from promp.plotting import plot_primitive  # noqa: E402

fig = plot_primitive(
    via,
    prior=model,
    demos=data.positions,
    demo_times=data.times,
    n_samples=5,
    rng=0,
    title="reach conditioned on a via-point and a final velocity",
)

# %%
# The plan for the robot
# ----------------------
# On a 2 ms grid: the mean and std of every joint's position and velocity, and the controller
# ``u = K y + k`` (seed Section III). ``promp export via.json --dt 0.002 --controller`` writes
# the same numbers to a CSV file, one row per step.
t = np.arange(0.0, via.duration, 0.002)
plan = via.trajectory(t)
ctl = promp.FeedbackController.from_trajectory(plan)
y = plan.mean[100]  # the state [q, qd] at step 100 on the mean
print("u at step 100:", ctl.control(100, y))
print("K shape", ctl.K.shape, "k shape", ctl.k.shape)
