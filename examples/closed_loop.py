"""Closed-loop tracking with the EERLSMC on the simulated rig (Fig. 3), and the same run written to HDF5.

Builds a sinusoidal reference inside the conical actuator's open-loop range (with a smooth lead-in from rest),
tracks it with the case's controllers and observers behind the rig's safety layer, prints e_m / e_rms of
eq. (35) and the share of clamped commands, saves the figures, then reads back the run file a subscribed
``RunFileWriter`` wrote while the loop ran.

Run from the repository root (a few seconds)::

    .venv/bin/python examples/closed_loop.py

Figures and the run file go to ``$DEA_EXAMPLES_OUT`` (default ``examples/out``).
"""

# %% Setup
import os
from pathlib import Path

import numpy as np

import dea_cli as dea
from dea_cli.io.runwriter import RunFileWriter
from dea_cli.model import static_equilibrium
from dea_cli.signals import lead_in

out = Path(os.environ.get("DEA_EXAMPLES_OUT", "examples/out"))
out.mkdir(parents=True, exist_ok=True)
case = dea.load_case(case="conical")
Ts = case.rig.Ts

# %% Reference: a 0.2 Hz sine over 80% of the static range between 1.5 and 4.5 kV, after a 2 s lead-in
model = case.axes[0].model.parameters()
lo, hi = static_equilibrium(model, 1.5), static_equilibrium(model, 4.5)
x_r = dea.trajectory("sine", [(lo + hi) / 2], [0.8 * (hi - lo) / 2], Ts, period_s=5.0, cycles=2)
x_r, n0 = lead_in(x_r, Ts)
ref = dea.Reference.from_samples(x_r, Ts)
print(f"reference: {len(ref.x) * Ts:.1f} s, {1e3 * x_r[n0:].min():.3f} .. {1e3 * x_r[n0:].max():.3f} mm after lead-in")

# %% Track it; the writer follows the run as it is recorded (it refuses to overwrite a file)
path = out / "closed_loop.h5"
path.unlink(missing_ok=True)
with dea.open_rig(case) as rig:
    ctls, obs = dea.make_controllers(case), dea.make_observers(case)  # EERLSMC (Table III gains), observers
    run = dea.closed_loop(
        rig, ctls, obs, ref, subscribers=[RunFileWriter(path)], attrs={"case": case.name}, lead_in_samples=n0
    )
seg = run.segments[0]

# %% Errors of eq. (35) after the lead-in, and what the safety layer clamped
e_m, e_rms = dea.prediction_errors(seg["x_r"][n0:, 0], seg["x"][n0:, 0])
print(f"tracking error: e_m = {e_m:.3f} %, e_rms = {e_rms:.3f} % of the reference range")
print(f"peak voltage: {seg['u'][:, 0].max():.3f} kV (limit {case.axes[0].voltage_limit_kv:g} kV)")
print(f"clamped commands: {rig.clamped[0]} of {seg.n_samples} samples ({100 * rig.clamped[0] / seg.n_samples:.2f} %)")

# %% Figures (Figs. 10, 11)
for i, fig in enumerate(run.plot()):
    fig.savefig(out / f"closed_loop_{i}.png", dpi=100)
    print(f"saved {out / f'closed_loop_{i}.png'}")

# %% The same run, read back from the HDF5 file
back = dea.read_run(path)
same = np.array_equal(back.segments[0]["x"], seg["x"])
print(f"run file {path.name}: status {back.status}, {back.segments[0].n_samples} samples, same x: {same}")
