"""The hardware-abstraction layer: safety for every backend, the simulated rig's fidelity, replay exactness."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from dea_cli.backends import available_backends, open_rig
from dea_cli.backends.sim import SimRig
from dea_cli.config import load_case
from dea_cli.errors import BackendError, SafetyStop
from dea_cli.rig import Channel, Reading, Rig, SafeRig
from dea_cli.sim.plant import PlantArrays, simulate_plant


class RecordingBackend(Rig):
    """A fake hardware backend that records every command it receives (to check what leaves the layer)."""

    name = "recording"

    def __init__(self, limits: list[float], x: float = 0.0) -> None:
        self._ch = tuple(Channel(f"a{i}", v) for i, v in enumerate(limits))
        self.received: list[np.ndarray] = []
        self.stops = 0
        self.x = x

    @property
    def channels(self) -> tuple[Channel, ...]:
        return self._ch

    @property
    def Ts(self) -> float:
        return 1e-3

    def _r(self, u: np.ndarray) -> Reading:
        n = len(self._ch)
        x = np.full(n, self.x)
        return Reading(x, u, np.abs(x) < 0.02)

    def arm(self) -> Reading:
        return self._r(np.zeros(len(self._ch)))

    def make_step(self, u_kv: np.ndarray) -> Reading:
        self.received.append(np.array(u_kv, dtype=float))
        return self._r(np.array(u_kv))

    def safe_stop(self) -> None:
        self.stops += 1


def test_no_command_outside_limits_ever_leaves_the_layer() -> None:
    rng = np.random.default_rng(1)
    back = RecordingBackend([5.0, 4.0])
    rig = SafeRig(back)
    rig.arm()
    for _ in range(5000):
        u = rng.normal(0, 20, 2) * rng.choice([1e-3, 1, 1e3], 2)
        rig.make_step(u)
    sent = np.array(back.received)
    assert sent.min() >= 0.0
    assert np.all(sent[:, 0] <= 5.0) and np.all(sent[:, 1] <= 4.0)
    assert rig.clamped.sum() > 0


@pytest.mark.parametrize("bad", [np.nan, np.inf, -np.inf])
def test_non_finite_command_stops_with_zero_voltage(bad: float) -> None:
    back = RecordingBackend([5.0])
    rig = SafeRig(back)
    rig.arm()
    with pytest.raises(SafetyStop, match="non-finite"):
        rig.make_step(np.array([bad]))
    assert back.received == [] and back.stops >= 1


@pytest.mark.parametrize("bad", [["3.0", "abc"], [object(), 1.0]], ids=["text", "object"])
def test_a_command_that_is_not_numbers_stops_with_zero_voltage_and_latches(bad: list[object]) -> None:
    """After a valid command, one of the right size that is not numbers: 0 kV, and nothing more until armed."""
    back = RecordingBackend([5.0, 4.0])
    rig = SafeRig(back)
    rig.arm()
    rig.make_step(np.array([4.0, 4.0]))
    with pytest.raises(SafetyStop, match="not numeric"):
        rig.make_step(bad)  # type: ignore[arg-type]
    assert back.stops >= 1 and rig.last_sent.tolist() == [0.0, 0.0]
    with pytest.raises(SafetyStop, match="arm"):
        rig.make_step(np.array([4.5, 4.5]))
    with pytest.raises(SafetyStop, match="not numeric"):  # a ragged block
        rig.arm()
        rig.play_block([[1.0, 1.0], [1.0]])  # type: ignore[arg-type]
    assert [u.tolist() for u in back.received] == [[4.0, 4.0]]


@pytest.mark.parametrize("limits", [[np.nan], [-2.0], [-np.inf], [0.0], ["x"]])
def test_limits_that_are_not_positive_finite_voltages_are_refused(limits: list[object]) -> None:
    """The limits a caller gives the layer (the config's are validated before): never a NaN or negative clamp."""
    with pytest.raises(SafetyStop, match="invalid voltage limits"):
        SafeRig(RecordingBackend([5.0]), limits)  # type: ignore[arg-type]


def test_wrong_number_of_channels_is_refused() -> None:
    rig = SafeRig(RecordingBackend([5.0, 4.0]))
    with pytest.raises(SafetyStop, match="2 channels"):
        rig.make_step(np.array([1.0]))


def test_out_of_range_reading_stops_the_run() -> None:
    back = RecordingBackend([5.0], x=0.03)
    rig = SafeRig(back)
    with pytest.raises(SafetyStop, match="out of range"):
        rig.arm()
    assert back.stops >= 1


def test_sim_sensor_out_of_range_stops_safely() -> None:
    """A stroke beyond the laser's range (here a range shrunk to 0.5 mm) stops the run at 0 kV."""
    case = load_case(case="conical", overrides=["rig.sensor.range_m=[-0.0005, 0.0005]"])
    rig = open_rig(case)
    rig.arm()
    with pytest.raises(SafetyStop, match="axis x"):
        for _ in range(5000):
            rig.make_step(np.array([5.0]))
    assert rig.backend.amp_out[0] == 0.0


def test_sim_records_what_the_plant_saw_so_runs_replay_exactly() -> None:
    """The applied voltage u, replayed through the plant from rest, reproduces x_true to rounding."""
    case = load_case(case="2dof")
    rig = open_rig(case)
    r = rig.arm()
    rng = np.random.default_rng(0)
    us, xs = [], [r.extras["x_true"]]
    for _ in range(3000):
        r = rig.make_step(rng.uniform(0, 4, 2))
        us.append(r.u)
        xs.append(r.extras["x_true"])
    rep = simulate_plant(rig.backend.plant, np.array(us), case.rig.Ts)[:, :, 0]
    np.testing.assert_allclose(rep, np.array(xs), rtol=0, atol=1e-15)


def test_sim_amplifier_slew_and_dac_quantization() -> None:
    case = load_case(case="planar")
    rig = SimRig(case)
    rig.arm()
    u1 = rig.make_step(np.array([5.0])).u[0]
    assert u1 == pytest.approx(case.plant.amplifier.slew_rate_kv_per_s * case.rig.Ts, rel=1e-9)
    for _ in range(20):
        u = rig.make_step(np.array([1.23456789])).u[0]
    lsb_kv = 20.0 / 2**16  # 16-bit DAC on +-10 V, gain 1000 V/V
    assert 1.23456789 - lsb_kv < u <= 1.23456789  # the code at or below the request
    assert abs(u / lsb_kv - round(u / lsb_kv)) < 1e-6


def test_sim_sensor_noise_and_adc_resolution_are_seeded() -> None:
    case = load_case(case="conical")

    def record(seed: int) -> np.ndarray:
        rig = SimRig(case, seed=seed)
        rig.arm()
        return np.array([rig.make_step(np.array([0.0])).x[0] for _ in range(4000)])

    a, b, c = record(3), record(3), record(4)
    np.testing.assert_array_equal(a, b)
    assert not np.array_equal(a, c)
    assert 0.4e-6 < a.std() < 0.7e-6  # 0.5 um noise plus ADC rounding (0.61 um LSB)
    lsb_m = 0.04 / 2**16
    assert np.allclose(np.round((a + 0.02) / lsb_m) * lsb_m - 0.02, a, atol=1e-12)


def test_noise_off_gives_the_plant_exactly_up_to_adc() -> None:
    case = load_case(case="mes", overrides=["plant.sensor.noise_std=0"])
    rig = SimRig(case)
    rig.arm()
    for _ in range(500):
        r = rig.make_step(np.array([4.0]))
    assert abs(r.x[0] - r.extras["x_true"][0]) <= 0.04 / 2**16


def test_lab_profile_changes_the_plant_and_twin_is_the_model() -> None:
    twin = SimRig(load_case(case="conical"))
    lab = SimRig(load_case(case="conical", overrides=["plant.profile=lab"]))
    model = PlantArrays.from_models([load_case(case="conical").axes[0].model.parameters()])
    np.testing.assert_array_equal(twin.plant.scal, model.scal)
    assert lab.plant.n_units > twin.plant.n_units and lab.plant.scal[0, 8] > 0 and lab.plant.scal[0, 7] > 0


class HotBackend(RecordingBackend):
    """Claims a 50 kV channel; the config says 5 kV."""

    def __init__(self, case: object = None, seed: object = None) -> None:
        super().__init__([50.0])
        self._ch = (Channel("x", 50.0),)


class FlakyBackend(RecordingBackend):
    """Fails after three samples, like a USB link dropping."""

    def __init__(self, case: object = None, seed: object = None) -> None:
        super().__init__([5.0])
        self._ch = (Channel("x", 5.0),)

    def make_step(self, u_kv: np.ndarray) -> Reading:
        if len(self.received) == 3:
            raise OSError("USB disconnected")
        return super().make_step(u_kv)


def _with_backend(monkeypatch: pytest.MonkeyPatch, name: str, target: str) -> None:
    import dea_cli.backends as registry

    monkeypatch.setitem(registry._BUILTIN, name, target)


def test_config_limit_wins_over_a_backend_that_claims_more(monkeypatch: pytest.MonkeyPatch) -> None:
    _with_backend(monkeypatch, "hot", f"{__name__}:HotBackend")
    rig = open_rig(load_case(case="conical"), "hot")
    rig.arm()
    rig.make_step(np.array([9.0]))
    assert rig.backend.received[-1][0] == 5.0 and rig.limits_kv.tolist() == [5.0]


def test_backend_channels_must_match_the_config(monkeypatch: pytest.MonkeyPatch) -> None:
    _with_backend(monkeypatch, "hot", f"{__name__}:HotBackend")
    with pytest.raises(BackendError, match=r"channels \['x'\], the config's axes are \['x', 'y'\]"):
        open_rig(load_case(case="2dof"), "hot")


def test_backend_failure_mid_run_stops_and_latches(monkeypatch: pytest.MonkeyPatch) -> None:
    _with_backend(monkeypatch, "flaky", f"{__name__}:FlakyBackend")
    rig = open_rig(load_case(case="conical"), "flaky")
    rig.arm()
    for _ in range(3):
        rig.make_step(np.array([2.0]))
    with pytest.raises(BackendError, match="failed in make_step: OSError: USB disconnected; voltage set to 0 kV"):
        rig.make_step(np.array([2.0]))
    assert rig.backend.stops >= 1 and rig.last_sent[0] == 0.0
    with pytest.raises(SafetyStop, match="arm"):  # latched until armed again
        rig.make_step(np.array([2.0]))
    rig.arm()


def test_backend_failure_in_a_block_keeps_the_rows_played_before_it(
    monkeypatch: pytest.MonkeyPatch, tmp_path: Path
) -> None:
    _with_backend(monkeypatch, "flaky", f"{__name__}:FlakyBackend")
    rig = open_rig(load_case(case="conical"), "flaky")
    rig.arm()
    with pytest.raises(BackendError, match="USB disconnected; voltage set to 0 kV") as e:
        rig.play_block(np.full((10, 1), 2.0))
    played = e.value.block  # type: ignore[attr-defined]
    assert played.rows == 3 and rig.backend.stops >= 1 and rig.last_sent[0] == 0.0

    from dea_cli.io.runfile import read_run
    from dea_cli.workflows import recording
    from dea_cli.workflows.characterize import sinusoid_plan

    case = load_case(case="conical")
    path = tmp_path / "r.h5"
    with pytest.raises(BackendError):
        recording.record(case, "sinusoid", sinusoid_plan(case, [1.0]), backend="flaky", path=path)
    seg = read_run(path).segments[0]  # the three samples played, then the row of the stop at 0 kV
    assert seg.n_samples == 4 and seg["u_sent"][:3, 0].tolist() == seg["u_cmd"][:3, 0].tolist()
    assert seg["u_sent"][3, 0] == 0.0 and not seg.attrs["complete"]


def test_sim_never_applies_more_than_the_limit() -> None:
    """The DAC rounds toward zero, so even a limit between two DAC codes is never exceeded."""
    case = load_case(
        case="conical",
        overrides=["axes.0.voltage_limit_kv=4.9999", "experiments.sweep.A2=2.9999", "experiments.sinusoid.B2=2.9999"],
    )
    rig = open_rig(case)
    rig.arm()
    applied = [rig.make_step(np.array([7.0])).u[0] for _ in range(200)]
    assert max(applied) <= 4.9999 and max(applied) > 4.999


def test_backend_registry() -> None:
    assert "sim" in available_backends()
    with pytest.raises(BackendError, match="unknown backend"):
        open_rig(load_case(case="planar"), "nosuch")


def test_a_block_plays_as_the_same_samples_one_at_a_time() -> None:
    """play_block (one compiled loop) gives the readings, noise and true states of one make_step per row, on the
    profile with every effect (the paper's: hysteresis, drift, a second mode, sensor lag)."""
    case = load_case(case="2dof", overrides=["plant.profile=paper"])
    u = np.random.default_rng(3).uniform(0, 4, (2500, 2))
    one, blk = open_rig(case), open_rig(case)
    one.arm(), blk.arm()
    steps = [one.make_step(row) for row in u]
    b = blk.play_block(u[:1200])
    b2 = blk.play_block(u[1200:])  # a second block continues where the first ended
    for name in ("x", "u"):
        ref = np.array([getattr(r, name) for r in steps])
        np.testing.assert_allclose(np.concatenate([getattr(b, name), getattr(b2, name)]), ref, rtol=1e-12, atol=1e-15)
    for name in ("x_true", "z_true"):
        ref = np.array([r.extras[name] for r in steps])
        np.testing.assert_allclose(np.concatenate([b.extras[name], b2.extras[name]]), ref, rtol=1e-12, atol=1e-15)
    assert b.in_range.all() and b2.in_range.all()


def test_a_block_is_checked_whole_before_any_of_it_is_sent() -> None:
    back = RecordingBackend([5.0, 4.0])
    rig = SafeRig(back)
    rig.arm()
    u = np.random.default_rng(1).normal(0, 20, (400, 2))
    rig.play_block(u)  # the default play_block: one make_step per row
    sent = np.array(back.received)
    assert len(sent) == 400 and sent.min() >= 0 and sent[:, 0].max() <= 5.0 and sent[:, 1].max() <= 4.0
    assert rig.clamped.tolist() == np.sum((u < 0) | (u > [5.0, 4.0]), axis=0).tolist()
    bad = np.ones((300, 2))
    bad[250, 1] = np.nan
    with pytest.raises(SafetyStop, match=r"non-finite voltage command .* at t = 0\.650 s"):
        rig.play_block(bad)
    assert len(back.received) == 400 and rig.last_sent.tolist() == [0.0, 0.0]  # nothing of the block was sent
    with pytest.raises(SafetyStop, match="stopped"):
        rig.play_block(np.ones((3, 2)))
    with pytest.raises(SafetyStop, match="shape"):
        SafeRig(RecordingBackend([5.0, 4.0])).play_block(np.ones((3, 3)))


def test_a_block_stops_at_the_first_reading_out_of_range_and_keeps_the_rows_before() -> None:
    case = load_case(case="conical", overrides=["rig.sensor.range_m=[-0.0005, 0.0005]"])
    rig = open_rig(case)
    rig.arm()
    with pytest.raises(SafetyStop, match="axis x reads") as e:
        rig.play_block(np.full((5000, 1), 5.0))
    played = e.value.block  # type: ignore[attr-defined]
    assert 0 < played.rows < 5000 and np.all(np.abs(played.x) <= 0.0005) and played.in_range.all()
    assert rig.backend.amp_out[0] == 0.0 and rig.last_sent[0] == 0.0
    assert f"t = {(played.rows + 1) * case.rig.Ts:.3f} s" in str(e.value)
