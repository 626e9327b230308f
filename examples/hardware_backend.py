"""A skeleton hardware backend: copy it to drive your own amplifier and DAQ through dea_cli.

``DaqRig`` implements the ``Rig`` contract; all its I/O goes through ``LoopbackDAQ``, an in-memory stand-in for
a DAQ card whose "actuator" is a 50 ms first-order lag toward x = 1e-4 m/kV^2 * U^2: the real driver calls go in
its methods. Run from the repository root (a few seconds)::

    .venv/bin/python examples/hardware_backend.py

It registers the backend for this process, plays eq. (32) at 1 Hz through it, and shows the safety layer
clamping a command above the limit and stopping on a NaN; figures go to ``$DEA_EXAMPLES_OUT`` (default
``examples/out``). A lab package registers its factory in its pyproject.toml instead::

    [project.entry-points."dea_cli.backends"]
    myrig = "my_package.rig:open_my_rig"
"""

# %% The backend: a placeholder device, the Rig on top of it, and the factory
import math
import os
from pathlib import Path

import numpy as np

import dea_cli as dea
from dea_cli.errors import SafetyStop
from dea_cli.rig import Channel, Reading, Rig, SafeRig


class LoopbackDAQ:
    """Placeholder device: analog outputs (V) drive the HV amplifier, analog inputs (V) read the sensor."""

    def __init__(self, n: int, Ts: float, kv_per_v: float = 1.0, m_per_v: float = 2e-3, seed: int = 0) -> None:
        self.ao, self.x, self.rng = np.zeros(n), np.zeros(n), np.random.default_rng(seed)
        self.kv_per_v, self.m_per_v, self.alpha = kv_per_v, m_per_v, 1 - math.exp(-Ts / 0.05)

    def write_volts(self, ch: int, v: float) -> None:  # driver call: set analog output ch to v volts
        self.ao[ch] = v

    def read_volts(self, ch: int) -> float:  # driver call: read analog input ch, volts
        return self.x[ch] / self.m_per_v + self.rng.normal(0.0, 2.5e-4)

    def wait_sample(self) -> None:  # driver call: block until the next tick of the hardware sample clock
        self.x += self.alpha * (1e-4 * (self.ao * self.kv_per_v) ** 2 - self.x)

    def rest(self) -> None:  # real rig: wait (seconds to minutes: creep) until the actuator is at rest
        self.x[:] = 0.0


class DaqRig(Rig):
    """kV -> DAQ volts by the amplifier gain, DAQ volts -> m by the sensor's scale, both from the case's `rig`."""

    name = "daq"
    channels: tuple[Channel, ...] = ()  # plain attributes implement the contract's abstract properties
    Ts: float = 0.0

    def __init__(self, case: dea.CaseConfig, daq: LoopbackDAQ) -> None:
        r = case.rig
        self.daq, self.Ts, self.kv_per_v = daq, r.Ts, r.amplifier.gain / 1000
        self.channels = tuple(Channel(a.name, a.voltage_limit_kv) for a in case.axes)
        (self.x0, x1), (self.v0, self.v1) = r.sensor.range_m, r.sensor.analog_range_v
        self.m_per_v = (x1 - self.x0) / (self.v1 - self.v0)

    def _read(self, u_kv: np.ndarray) -> Reading:  # u: what the actuator saw (read the amplifier monitor if any)
        v = np.array([self.daq.read_volts(i) for i in range(len(self.channels))])
        x = self.x0 + (v - self.v0) * self.m_per_v
        return Reading(x, np.array(u_kv, dtype=float), in_range=(self.v0 < v) & (v < self.v1))

    def arm(self) -> Reading:
        self.safe_stop()
        self.daq.rest()
        return self._read(np.zeros(len(self.channels)))

    def make_step(self, u_kv: np.ndarray) -> Reading:
        for i, u in enumerate(u_kv):
            self.daq.write_volts(i, u / self.kv_per_v)
        self.daq.wait_sample()
        return self._read(u_kv)

    def safe_stop(self) -> None:
        for i in range(len(self.channels)):
            self.daq.write_volts(i, 0.0)

    def info(self) -> dict[str, str | float | int]:
        return {"daq": "LoopbackDAQ (in-memory stand-in)", "daq_serial": "none"}


def open_daq_rig(case: dea.CaseConfig, seed: int | None = None) -> DaqRig:
    """The backend factory, what ``dea.open_rig(case, "daq")`` calls: open the device here."""
    return DaqRig(case, LoopbackDAQ(len(case.axes), case.rig.Ts, seed=0 if seed is None else seed))


# %% Register it for this process (an installed package uses the entry point) and play eq. (32) at 1 Hz
if __name__ == "__main__":
    out = Path(os.environ.get("DEA_EXAMPLES_OUT", "examples/out"))
    out.mkdir(parents=True, exist_ok=True)
    case = dea.load_case(case="conical")
    dea.backends.register_backend("daq", open_daq_rig)
    run = dea.run_sinusoid(case, [1.0], backend="daq")
    x, u = run.segments[0]["x"][:, 0], run.segments[0]["u"][:, 0]
    print(f"daq run {run.status}: {len(x)} samples, u up to {u.max():.2f} kV, stroke {1e3 * np.ptp(x):.3f} mm")
    for i, fig in enumerate(run.plot()):
        fig.savefig(out / f"hardware_backend_{i}.png", dpi=100)
        print(f"saved {out / f'hardware_backend_{i}.png'}")

    # %% The safety layer, on the backend constructed directly: a command above the limit, then a NaN
    rig = SafeRig(open_daq_rig(case), limits_kv=[a.voltage_limit_kv for a in case.axes])
    rig.arm()
    rig.make_step(np.array([7.5]))
    print(f"asked 7.5 kV: sent {rig.last_sent[0]:g} kV (limit {rig.limits_kv[0]:g} kV), clamped: {rig.clamped[0]}")
    try:
        rig.make_step(np.array([math.nan]))
    except SafetyStop as e:
        print(f"SafetyStop: {e}; DAQ outputs now {rig.backend.daq.ao.tolist()} V")
