import math

import numpy as np
import pytest

from aocs.fdi.isolation import RESIDUAL_NAMES
from aocs.fdi.outcome import expected_label, first_effect_step, run_outcome
from aocs.model.faults import Fault

DT = 0.1
N = 1000
LOG_STEPS = 100


def zeros_schedule():
    return np.zeros((N, 12))


def crossings(**steps):
    first = np.full(17, -1, dtype=np.int64)
    for name, k in steps.items():
        first[RESIDUAL_NAMES.index(name)] = k
    return first


def outcome(fault, schedule, first, ends=None):
    """run_outcome with the kernel's isolation log of these first crossings.

    Each residual's decision stays 1 from its first crossing on (until ``ends[name]``, if
    given); the log opens at the first decision at or after the fault's first effect (step
    0 for a fault-free or undetectable run) and keeps LOG_STEPS vectors.
    """
    k = np.arange(N)[:, None]
    lam = (first >= 0) & (k >= first)
    for name, end in (ends or {}).items():
        lam[end:, RESIDUAL_NAMES.index(name)] = False
    effect = None if fault.kind == "none" else first_effect_step(fault, schedule, DT)
    rows = np.flatnonzero(lam[(effect or 0) :].any(axis=1))
    log = lam[(effect or 0) + rows[0] :][:LOG_STEPS] if rows.size else None
    return run_outcome(fault, schedule, DT, first, log)


def check_partition(out):
    if out["detectable"]:
        assert out["false_alarm"] + out["detected"] + out["missed"] == 1
    else:
        assert not out["detected"] and not out["missed"]


def test_expected_labels():
    assert expected_label(Fault()) is None
    assert expected_label(Fault("loe", magnitude=0.1, t_f_s=1.0)) == "thrusters"
    assert expected_label(Fault("rw_tachometer", component=2, magnitude=2.0, t_f_s=1.0)) == (
        "rw2_tachometer"
    )


def test_alarm_before_t_f_is_false_alarm():
    fault = Fault("rw_friction", component=3, coulomb_magnitude=3, viscous_magnitude=10, t_f_s=50)
    out = outcome(fault, zeros_schedule(), crossings(wheel3_friction=400))
    assert out["detectable"] and out["false_alarm"] and out["alarm_before_t_f"]
    assert not out["detected"] and not out["missed"]
    assert math.isnan(out["detection_time_s"])
    assert out["first_alarm_s"] == pytest.approx(40.0)
    assert not out["equipment_isolated"] and out["fault_type_isolated"] is False
    check_partition(out)
    # another residual crossing after t_f does not make it a detection (Table 5.5 adds up)
    out = outcome(
        fault,
        zeros_schedule(),
        crossings(rate_x=400, wheel3_friction=520),
        ends={"rate_x": 450},  # the false alarm is over when the fault acts
    )
    assert out["false_alarm"] and not out["detected"]
    # isolation characterised from the first alarm after the fault, but not scored
    assert out["isolated_as"] == "rw3_friction" and out["fired"] == "wheel3_friction"
    assert not out["equipment_isolated"]
    check_partition(out)


def test_fault_free_runs():
    out = outcome(Fault(), zeros_schedule(), crossings(rate_x=10, rate_y=10))
    assert out["false_alarm"] and out["alarm_before_t_f"]
    assert not out["detectable"] and not out["detected"] and not out["missed"]
    assert out["isolated_as"] == "thrusters" and out["fired"] == "rate_x,rate_y"
    assert out["equipment_isolated"] is False and out["fault_type_isolated"] is None
    assert math.isnan(out["first_effect_s"])
    out = outcome(Fault(), zeros_schedule(), crossings())
    assert not out["false_alarm"] and not out["detected"] and not out["missed"]
    assert math.isnan(out["first_alarm_s"]) and math.isnan(out["detection_time_s"])
    assert out["isolated_as"] == "unknown" and out["fired"] == ""


def test_undetectable_stuck_closed_is_not_missed():
    sched = zeros_schedule()
    sched[100:150, 3] = 1.0  # thruster 4 used before t_f only
    fault = Fault("stuck_closed", component=4, t_f_s=20.0)
    assert first_effect_step(fault, sched, DT) is None
    out = outcome(fault, sched, crossings())
    assert not out["detectable"] and not out["missed"] and not out["false_alarm"]
    check_partition(out)
    # an alarm in such a run is raised while the correct decision vector is zero (5.2)
    out = outcome(fault, sched, crossings(rate_z=700))
    assert out["false_alarm"] and not out["alarm_before_t_f"] and not out["detected"]
    # the same fault when thruster 4 is commanded after t_f: detection counted from there
    sched[640, 3] = 0.3
    assert first_effect_step(fault, sched, DT) == 640
    out = outcome(fault, sched, crossings(rate_z=655))
    assert out["detected"] and out["detection_time_s"] == pytest.approx(1.5)


def test_loe_detection_time_from_first_faulty_opening():
    sched = zeros_schedule()
    sched[50, 0] = 1.0  # before t_f: irrelevant
    sched[350:360, 6] = 0.5
    fault = Fault("loe", magnitude=0.2, t_f_s=20.0)
    assert first_effect_step(fault, sched, DT) == 350
    out = outcome(fault, sched, crossings(rate_y=362, rate_x=365))
    assert out["detected"] and not out["false_alarm"]
    assert out["detection_time_s"] == pytest.approx(1.2)
    assert out["first_effect_s"] == pytest.approx(35.0)
    assert out["isolated_as"] == "thrusters" and out["equipment_isolated"] is True
    assert out["fault_type_isolated"] is None
    check_partition(out)
    # an alarm after t_f but before any thruster fires cannot be caused by the fault
    out = outcome(fault, sched, crossings(rate_y=300))
    assert out["false_alarm"] and not out["alarm_before_t_f"] and not out["detected"]
    # never any command after t_f: undetectable
    assert first_effect_step(fault, zeros_schedule(), DT) is None


def test_leakage_effect_only_below_leak_opening():
    sched = zeros_schedule()
    sched[:, 1] = 0.5
    fault = Fault("leakage", component=2, magnitude=0.3, t_f_s=30.0)
    assert first_effect_step(fault, sched, DT) is None  # commanded 0.5 > m throughout
    out = outcome(fault, sched, crossings())
    assert not out["detectable"] and not out["missed"]
    sched[700:, 1] = 0.2
    assert first_effect_step(fault, sched, DT) == 700
    sched[650, 1] = 0.3  # exactly m: max(m, u) == u, no effect yet
    assert first_effect_step(fault, sched, DT) == 700
    out = outcome(fault, sched, crossings(rate_x=720))
    # leakage: time to detection from the occurrence of the fault (3.2.2)
    assert out["detected"] and out["detection_time_s"] == pytest.approx(42.0)
    out = outcome(fault, sched, crossings())
    assert out["detectable"] and out["missed"]
    check_partition(out)


def test_stuck_open_effect():
    sched = zeros_schedule()
    sched[:600, 2] = 1.0
    fault = Fault("stuck_open", component=3, t_f_s=10.0)
    assert first_effect_step(fault, sched, DT) == 600
    sched[:, 2] = 0.0
    assert first_effect_step(fault, sched, DT) == 100


def test_tachometer_correctly_isolated():
    fault = Fault("rw_tachometer", component=2, magnitude=2.7, t_f_s=30.05)  # off grid
    assert first_effect_step(fault, zeros_schedule(), DT) == 301
    first = crossings(wheel2_speed=302, wheel2_friction=305, rate_x=302, wheel4_friction=330)
    out = outcome(fault, zeros_schedule(), first)
    assert out["detected"] and out["detection_time_s"] == pytest.approx(0.1)
    assert out["isolated_as"] == "rw2_tachometer"
    assert out["fired"] == "rate_x,wheel2_speed,wheel2_friction"
    assert out["equipment_isolated"] is True and out["fault_type_isolated"] is True
    # friction residual outside the window: right wheel, wrong type
    out = outcome(fault, zeros_schedule(), crossings(wheel2_friction=302))
    assert out["isolated_as"] == "rw2_friction"
    assert out["equipment_isolated"] is True and out["fault_type_isolated"] is False


def test_wrong_wheel_not_isolated():
    fault = Fault("rw_friction", component=1, coulomb_magnitude=2, viscous_magnitude=5, t_f_s=10)
    out = outcome(fault, zeros_schedule(), crossings(wheel3_friction=105))
    assert out["detected"] and out["isolated_as"] == "rw3_friction"
    assert out["equipment_isolated"] is False and out["fault_type_isolated"] is False
    # a thruster fault seen on a wheel is an equipment miss-isolation too
    sched = zeros_schedule()
    fault = Fault("stuck_open", component=5, t_f_s=10.0)
    out = outcome(fault, sched, crossings(rate_x=101, wheel1_friction=101))
    assert out["detected"] and out["isolated_as"] == "rw1_friction"
    assert not out["equipment_isolated"]
    out = outcome(fault, sched, crossings(rate_x=101, wheel1_friction=116))
    assert out["isolated_as"] == "thrusters" and out["equipment_isolated"]


def test_fault_after_end_of_run_and_bad_input():
    fault = Fault("rw_friction", component=1, coulomb_magnitude=2, viscous_magnitude=5, t_f_s=500)
    assert first_effect_step(fault, zeros_schedule(), DT) is None
    out = outcome(fault, zeros_schedule(), crossings(rate_x=10))
    assert out["false_alarm"] and out["alarm_before_t_f"] and not out["detectable"]
    with pytest.raises(ValueError):
        outcome(fault, zeros_schedule(), np.full(16, -1))


def test_fault_before_arming_scored_from_the_logged_first_symptoms():
    """A fault at 30 s, armed at 60 s: every residual first crosses at arming, the kernel's
    log opened at the fault's own first crossing (33 s, rate residuals only)."""
    arm = 600
    fault = Fault("stuck_open", component=3, t_f_s=30.0)
    names = [n for n in RESIDUAL_NAMES if not n.startswith("att")]
    first = crossings(**dict.fromkeys(names, arm))
    log = np.zeros((100, 17), dtype=bool)
    log[:, [RESIDUAL_NAMES.index("rate_x"), RESIDUAL_NAMES.index("rate_z")]] = True
    out = run_outcome(fault, zeros_schedule(), DT, first, log)
    assert out["detected"] and out["detection_time_s"] == pytest.approx(30.0)
    assert out["isolated_as"] == "thrusters" and out["equipment_isolated"]
    assert out["fired"] == "rate_x,rate_z"
    # from the first crossings alone (the decisions at arming) the fault matches nothing
    assert outcome(fault, zeros_schedule(), first)["isolated_as"] == "unknown"
    check_partition(out)
