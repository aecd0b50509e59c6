"""Supervisor state machine: every interlock stops everything within one tick and stays stopped until reset."""

from __future__ import annotations

import numpy as np
import pytest

from tfs_kin.errors import InputError, SafetyError
from tfs_kin.safety import (
    BEAM,
    FAULTS,
    FaultInjector,
    Mode,
    SafetyInputs,
    Supervisor,
    field_contained,
    leak_offset_m,
    parse_inject,
    perimeter_hits,
)

DT = 1e-3


def _run(sup: Supervisor, t_end: float, inputs=None):
    out = []
    n = int(round(t_end / DT))
    for k in range(n + 1):
        t = k * DT
        out.append((t, sup.step(t, inputs or SafetyInputs())))
    return out


def test_xray_needs_every_loop_deadman_and_enable():
    sup = Supervisor()
    assert not sup.step(0.0, SafetyInputs()).xray_on  # IDLE: nothing moves, no x-ray
    sup.arm("auto", xray=False)
    o = sup.step(0.001, SafetyInputs())
    assert o.drives_enabled and not o.xray_on
    sup.arm("auto", xray=True)
    assert sup.step(0.002, SafetyInputs()).xray_on
    assert not sup.step(0.003, SafetyInputs(deadman=False)).xray_on  # deadman released
    assert sup.step(0.004, SafetyInputs()).xray_on  # deadman is not a latched fault


@pytest.mark.parametrize("fault", FAULTS)
def test_each_injected_fault_stops_within_one_tick_and_latches(fault):
    t_fault = 0.2503  # between ticks on purpose
    sup = Supervisor(injector=FaultInjector([f"{fault}@{t_fault}"]))
    sup.arm("auto")
    hist = _run(sup, 0.5)
    for t, o in hist:
        if t < t_fault:
            assert o.drives_enabled and o.xray_on, (t, o)
        else:
            assert not o.drives_enabled and o.brakes_engaged and not o.xray_on, (t, o)
            assert o.mode in (Mode.FAULT, Mode.ESTOP)
    first_stop = min(t for t, o in hist if not o.drives_enabled)
    assert 0.0 <= first_stop - t_fault <= DT
    (ev,) = [e for e in sup.event_dicts() if e["fault"] == fault]
    assert ev["t"] == pytest.approx(t_fault)
    assert ev["drives_disabled_at"] == pytest.approx(first_stop)
    assert ev["xray_off_at"] == pytest.approx(first_stop)
    # an injected fault persists in the world, so a reset is refused while it is present
    assert not sup.operator_reset(SafetyInputs(), t_s=0.6)
    assert not sup.step(0.6, SafetyInputs()).drives_enabled


def test_reset_only_when_intact_and_back_to_idle():
    sup = Supervisor()
    sup.arm("auto")
    assert not sup.step(0.0, SafetyInputs(bumper=True)).drives_enabled
    # bumper released: still latched until the operator resets
    for k in range(1, 50):
        assert not sup.step(k * DT, SafetyInputs()).drives_enabled
    assert not sup.operator_reset(SafetyInputs(bumper=True))
    assert sup.operator_reset(SafetyInputs())
    assert sup.mode is Mode.IDLE
    assert not sup.step(0.1, SafetyInputs()).drives_enabled  # needs re-arming
    sup.arm("auto")
    assert sup.step(0.101, SafetyInputs()).drives_enabled


def test_cannot_arm_from_fault():
    sup = Supervisor()
    sup.arm("manual")
    sup.step(0.0, SafetyInputs(estop=True))
    assert sup.mode is Mode.ESTOP
    with pytest.raises(SafetyError):
        sup.arm("auto")


def test_misalignment_threshold_and_nan_encoders():
    tol = Supervisor().config.misalign_tol_m
    sup = Supervisor()
    sup.arm("auto")
    assert sup.step(0.0, SafetyInputs(rx_m=0.1, lx_m=0.1 + 0.9 * tol)).drives_enabled
    assert not sup.step(0.001, SafetyInputs(rx_m=0.1, lx_m=0.1 + 1.1 * tol)).drives_enabled
    sup2 = Supervisor()
    sup2.arm("auto")
    o = sup2.step(0.0, SafetyInputs(rz_m=float("nan")))
    assert not o.drives_enabled and "encoder-invalid" in o.trips


def test_soft_limits_trip():
    sup = Supervisor()
    sup.arm("auto")
    h = sup.config.horizontal_soft_limit_m
    assert sup.step(0.0, SafetyInputs(rx_m=h - 1e-4, lx_m=h - 1e-4)).drives_enabled
    o = sup.step(0.001, SafetyInputs(rx_m=h + 1e-3, lx_m=h + 1e-3))
    assert not o.drives_enabled and "soft-limit" in o.trips


def test_watchdog_first_missed_heartbeat():
    sup = Supervisor()
    sup.arm("auto")
    assert sup.step(0.0, SafetyInputs(heartbeat=True)).drives_enabled
    o = sup.step(0.001, SafetyInputs(heartbeat=False))
    assert not o.drives_enabled and "watchdog" in o.trips


def test_beam_geometry_contained_when_aligned_and_leaks_when_offset():
    assert field_contained(0.0, 0.0)
    assert perimeter_hits(0.0, 0.0) == (False, False, False, False)
    d = leak_offset_m()
    assert d > 0
    for sx, sz, k in ((1, 0, 0), (0, 1, 1), (-1, 0, 2), (0, -1, 3)):
        hits = perimeter_hits(sx * (d + 1e-4), sz * (d + 1e-4))
        assert hits[k] and sum(hits) == 1
        assert not any(perimeter_hits(sx * (d - 1e-4), sz * (d - 1e-4)))
    # any offset that hits a perimeter detector means the field is not contained
    rng = np.random.default_rng(0)
    for dx, dz in rng.uniform(-0.08, 0.08, size=(2000, 2)):
        if any(perimeter_hits(dx, dz)):
            assert not field_contained(dx, dz)
    # the encoder watchdog trips long before the beam can leak
    assert Supervisor().config.misalign_tol_m < d
    assert BEAM.half_angle_rad > 0


def test_beam_leak_hardware_mode_keeps_drives():
    sup = Supervisor()
    sup.config.beam_leak_stops_drives = False
    sup.arm("auto")
    o = sup.step(0.0, SafetyInputs(perimeter_hits=(False, True, False, False)))
    assert o.drives_enabled and not o.xray_on and o.mode is Mode.AUTO


@pytest.mark.parametrize("bad", ["estop", "estop@", "fire@1.0", "estop@-1", "estop@nan", "a@b@c", "@1"])
def test_parse_inject_rejects_malformed(bad):
    with pytest.raises(InputError):
        parse_inject(bad)


def test_parse_inject_ok():
    inj = parse_inject("remote-estop@2.5")
    assert inj.fault == "remote-estop" and inj.t_s == 2.5
