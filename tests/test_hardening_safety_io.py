"""Hostile input to the safety layer, the batch studies' supervision and the file writers (issue 10).

Every case found by an audit of the public API and the command line: a safety input that is not what it claims
(a string for the deadman), thresholds that would disable an interlock, a clock that goes backwards, a reset
without readings, replayed events after a trip, and writers that must never replace something that is not a
regular file (a FIFO here; a device such as /dev/null in real life)."""

from __future__ import annotations

import json
import os

import numpy as np
import pytest
from typed_errors import NAN, assert_one_line_error, assert_typed_error

from tfs_kin.report import StudyResult, write_json
from tfs_kin.safety import beam
from tfs_kin.safety.faults import FaultInjector
from tfs_kin.safety.replay import brake_trajectory, supervise
from tfs_kin.safety.supervisor import SafetyInputs, Supervisor, SupervisorConfig
from tfs_kin.studies import linear


@pytest.mark.parametrize(
    "kw",
    [dict(deadman="False"), dict(heartbeat=NAN), dict(heartbeat="no"), dict(deadman=None), dict(estop=1),
     dict(perimeter_hits=()), dict(perimeter_hits=(False,)), dict(perimeter_hits=None),
     dict(perimeter_hits=(0, 0, 0, 0)), dict(rx_m="0.1"), dict(rx_m=None), dict(lz_m=1j), dict(rz_m=True)],
)  # fmt: skip
def test_safety_inputs_are_what_they_claim(kw):
    assert_typed_error(lambda: SafetyInputs(**kw))


def test_nan_encoder_is_a_reading_and_trips():
    sup = Supervisor()
    sup.arm("auto")
    out = sup.step(0.0, SafetyInputs(rx_m=NAN))
    assert not out.drives_enabled and not out.xray_on and "encoder-invalid" in out.trips


@pytest.mark.parametrize(
    "kw",
    [dict(misalign_tol_m=1e300), dict(misalign_tol_m=0.05), dict(horizontal_soft_limit_m=100.0),
     dict(vertical_soft_limits_m=(0.1, 0.5, 0.9)), dict(vertical_soft_limits_m=(-5.0, 0.5)),
     dict(watchdog_missed_ticks=True), dict(beam_leak_stops_drives="yes")],
)  # fmt: skip
def test_config_cannot_disable_an_interlock(kw):
    assert_typed_error(lambda: SupervisorConfig(**kw))


def test_supervisor_construction_and_operator_commands_are_checked():
    assert_typed_error(lambda: Supervisor(config=None))
    assert_typed_error(lambda: Supervisor(injector=[1, 2]))
    sup = Supervisor()
    assert_typed_error(lambda: sup.arm("turbo"))
    assert_typed_error(lambda: sup.arm("auto", xray="yes"))
    assert_typed_error(lambda: sup.operator_reset())  # a reset needs the current readings
    assert_typed_error(lambda: sup.operator_reset({"estop": False}))


def test_reset_never_clears_a_pressed_estop_and_the_clock_only_goes_forward():
    sup = Supervisor(injector=FaultInjector(["estop@0.5"]))
    sup.arm("auto")
    assert sup.step(0.0, SafetyInputs()).drives_enabled
    assert not sup.step(0.5, SafetyInputs()).drives_enabled
    assert not sup.operator_reset(SafetyInputs())  # at the last tick's time the injected E-stop is still pressed
    assert not sup.operator_reset(SafetyInputs(), t_s=0.6)
    assert_typed_error(lambda: sup.operator_reset(SafetyInputs(), t_s=0.1))  # before the last tick
    assert_typed_error(lambda: sup.step(0.4, SafetyInputs()))  # clock backwards
    assert_typed_error(lambda: sup.step(-100.0, SafetyInputs()))
    assert not sup.step(0.6, SafetyInputs()).drives_enabled  # still latched
    clean = Supervisor()
    clean.arm("auto")
    clean.step(0.0, SafetyInputs(bumper=True))
    assert not clean.operator_reset(SafetyInputs(bumper=True))
    assert clean.operator_reset(SafetyInputs())


def test_fault_injector_and_injection_times():
    assert_typed_error(lambda: FaultInjector(["estop@1"]).active(NAN))
    assert_typed_error(lambda: FaultInjector(["estop@1e308"]))
    t = np.arange(0.0, 1.0, 1e-3)
    assert_typed_error(lambda: supervise(t, ["bumper@2.0"]))  # after the end of the run: could never act


def test_replay_evaluates_the_beam_geometry():
    """The perimeter detectors are computed from the encoders' source-to-detector offset, so a misalignment
    that grows past the leak offset trips the beam interlock too (after the encoder watchdog)."""
    t = np.arange(0.0, 1.0, 1e-3)
    lx = np.linspace(0.0, 2.0 * beam.leak_offset_m(), t.size)
    run = supervise(t, (), rx=np.zeros_like(t), lx=lx)
    faults = [e["fault"] for e in run.events]
    assert faults[0] == "misalign" and "beam-leak" in faults
    leak = next(e for e in run.events if e["fault"] == "beam-leak")
    k = int(np.searchsorted(t, leak["detected_at"]))
    assert any(beam.perimeter_hits(0.0 - lx[k], 0.0)) and not any(beam.perimeter_hits(0.0 - lx[k - 1], 0.0))


def test_linear_events_after_a_trip_are_those_of_the_braked_motion():
    sim, _, _ = linear.simulate("gait", "coupled", "identified")
    _, events = linear.supervised(sim, ["estop@1.0"])
    assert [e["fault"] for e in events] == ["estop"]  # the unbraked run would add a phantom soft-limit trip


@pytest.mark.parametrize(
    "kw",
    [dict(decel_mps2=NAN), dict(decel_mps2=0.0), dict(decel_mps2=-1.0), dict(k=-1), dict(k=10), dict(k=1.5),
     dict(v_mps=np.zeros((10, 3)))],
)  # fmt: skip
def test_brake_trajectory_bad_input(kw):
    t = np.arange(10) * 0.1
    args = dict(t_s=t, y_m=np.zeros((10, 2)), v_mps=np.ones((10, 2)), k=3, decel_mps2=1.0) | kw
    assert_typed_error(lambda: brake_trajectory(**args))


@pytest.fixture
def fifo(tmp_path):
    path = tmp_path / "pipe"
    os.mkfifo(path)
    return path


def _still_a_fifo(path):
    import stat

    assert stat.S_ISFIFO(os.stat(path).st_mode)


def test_writers_never_replace_what_is_not_a_regular_file(fifo, tmp_path):
    import tfs_kin as tk
    from tfs_kin.viz import write_scene_html
    from tfs_kin.viz.plots import plot_timeseries_grid

    res = StudyResult("x", {}, {"a": 1.0}, 0.1)
    assert_typed_error(lambda: write_json(res, fifo))
    assert_typed_error(lambda: write_json(res, tmp_path))  # a folder
    assert_typed_error(lambda: write_json(res, ""))
    assert_typed_error(lambda: write_scene_html(fifo, tk.load_pa10()))
    t = np.linspace(0.0, 1.0, 20)
    assert_typed_error(lambda: plot_timeseries_grid(fifo, t, {"a": np.sin(t)}))
    _still_a_fifo(fifo)
    ok = write_json(res, tmp_path / "sub" / "r.json")
    assert json.loads(ok.read_text())["metrics"] == {"a": 1.0}
    assert [p.name for p in ok.parent.iterdir()] == ["r.json"]  # no temporary file left behind


def test_cli_writers_refuse_a_fifo(fifo, capsys):
    assert_one_line_error(["linear", "--activity", "virtual-step", "--json", fifo], capsys)
    assert_one_line_error(["view", "pa10", "--static", fifo], capsys)
    _still_a_fifo(fifo)


@pytest.mark.parametrize(
    "argv",
    [["pitch", "--seed", "-1"], ["pitch", "--trial", "-1"], ["pitch", "--trial", "999"], ["pitch", "--trial", "abc"],
     ["view", "tfs", "--static", ""], ["linear", "--noise-mm", "1e308"], ["linear", "--quantization-um", "nan"],
     ["linear", "--activity", "virtual-step", "--inject", "estop@100"]],
)  # fmt: skip
def test_cli_hostile_options_exit_2_with_one_line(argv, capsys):
    assert_one_line_error(argv, capsys)


def test_identification_of_absurd_data_is_refused(tmp_path, capsys):
    t = np.arange(200) * 0.01
    data = np.column_stack([t, np.where(t > 0.5, 1e300, -1e300), np.full(t.size, 1e300)])
    path = tmp_path / "huge.csv"
    np.savetxt(path, data, delimiter=",", header="t,u,x", comments="")
    assert_one_line_error(["linear", "--identify", path], capsys, contains="units")


def _streams(seed, m=3000):
    rng = np.random.default_rng(seed)
    t = np.arange(m) * 1e-3
    enc = np.empty((m, 4))
    enc[:, 0] = 0.2 * np.sin(2 * np.pi * 0.7 * t)
    enc[:, 1] = enc[:, 0]
    enc[:, 2] = 0.5 + 0.1 * np.sin(2 * np.pi * 0.3 * t)
    enc[:, 3] = enc[:, 2]
    kind = seed % 5
    k = int(rng.integers(200, m - 200))
    if kind == 1:
        enc[k:, 1] += 0.006  # misalignment
    elif kind == 2:
        enc[k:, 0] = enc[k:, 1] = 0.39  # soft limit
    elif kind == 3:
        enc[k, 2] = np.nan  # invalid encoder
    elif kind == 4:
        enc[k:, 1] += 0.05  # misalignment growing into a beam leak
    return t, enc


@pytest.mark.parametrize("seed", range(10))
@pytest.mark.parametrize("inject", [(), ("bumper@1.2",), ("estop@0.3", "watchdog@2.0")])
def test_step_encoders_equals_tick_by_tick_steps(seed, inject):
    """The batch entry point gives the same outputs, events and state as one step() per tick, also when it is
    asked to stop at the first change of verdict and resumed (as the follow loop does)."""
    t, enc = _streams(seed)
    ref = Supervisor(injector=FaultInjector(inject))
    ref.arm("auto")
    outs = [ref.step(float(tk_), SafetyInputs.from_encoders(*e)) for tk_, e in zip(t, enc, strict=True)]
    want = np.array([[o.drives_enabled, o.brakes_engaged, o.xray_on] for o in outs])
    sup = Supervisor(injector=FaultInjector(inject))
    sup.arm("auto")
    got, start, guess = [], 0, (True, False)
    while start < t.size:
        end = min(start + 10, t.size)  # controller periods of 10 ticks
        n, d, b, x = sup.step_encoders(t[start:end], enc[start:end],
                                       stop=lambda dd, bb, g=guess: dd != g[0] or (not dd and bb != g[1]))  # fmt: skip
        got.append(np.column_stack([d, b, x]))
        guess = (bool(d[-1]), bool(b[-1]))
        start += n
    assert np.array_equal(np.vstack(got), want)
    assert sup.event_dicts() == ref.event_dicts() and sup.mode == ref.mode
    assert_typed_error(lambda: sup.step_encoders(t[:5], enc[:4]))
    assert_typed_error(lambda: sup.step_encoders(t[:5] - 10.0, enc[:5]))  # clock backwards
