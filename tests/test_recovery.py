"""Recovery, the R of FDIR (aocs.recovery, issue 14).

The recovered schedule against the RCS equations (3.7)-(3.9): the remaining thrusters'
delivered force and torque plus the faulty thruster's must equal the feed-forward
command of each cycle (to the valve quantum), a dropped thruster is never commanded, and
a balance outside the envelope is refused. One closed-loop run shows the whole chain.
"""

import numpy as np
import pandas as pd
import pytest

import aocs
from aocs.fdi.thruster_faults import ThrusterDiagnosis
from aocs.model.rcs import thrust_matrix
from aocs.recovery import delivered_impulse, recovered_schedule, simulate_with_recovery

DT = 0.1


def _diagnosis(kind, thruster, magnitude):
    return ThrusterDiagnosis(kind, thruster, magnitude, 0.01, pd.DataFrame(), 0.0)


def _cycle_wrench(openings, thrusters):
    """Mean force and torque (6,) of each 3-s cycle of the openings (3.7)-(3.9)."""
    a = thrust_matrix(thrusters)
    per = int(round(thrusters.cycle_s / DT))
    return np.array(
        [
            a @ openings[s : s + per].sum(axis=0) * DT / thrusters.cycle_s
            for s in range(0, len(openings), per)
        ]
    )


@pytest.fixture(scope="module")
def thrusters():
    return aocs.load_case().thrusters


@pytest.fixture(scope="module")
def torque_ff():
    """Six cycles: two quiet, two of a y slew's acceleration, one braking, one quiet."""
    t = np.zeros((180, 3))
    t[60:120, 1] = 0.4
    t[120:150, 1] = -0.4
    return t


def test_a_leak_is_balanced_by_the_others(thrusters, torque_ff):
    d = _diagnosis("leakage", 4, 0.3)
    u = recovered_schedule(torque_ff, thrusters, d, DT)
    assert np.all(u[:, 3] == 0.0)  # the leaking thruster is not relied on
    leak = 0.3 * thrust_matrix(thrusters)[:, 3]
    got = _cycle_wrench(u, thrusters) + leak
    want = np.zeros((6, 6))
    want[:, 3:] = torque_ff[::30]
    # the quantiser's 10-ms quantum on 12 thrusters of ~1.2 N at arms of ~1 m
    quantum = 12 * thrusters.on_time_quantum_s * 1.3 / thrusters.cycle_s
    np.testing.assert_allclose(got, want, atol=quantum)
    # even the quiet cycles fire: the leak is cancelled all the time
    assert u[:60].sum() > 0.0


def test_a_stuck_closed_thruster_is_dropped_and_a_weak_rcs_scaled(thrusters, torque_ff):
    u = recovered_schedule(torque_ff, thrusters, _diagnosis("stuck_closed", 7, 1.0), DT)
    assert np.all(u[:, 6] == 0.0)
    np.testing.assert_allclose(_cycle_wrench(u, thrusters)[:, 3:], torque_ff[::30], atol=0.02)
    # a loss of effectiveness of 25 %: openings that deliver the torque at 75 % thrust
    u = recovered_schedule(torque_ff, thrusters, _diagnosis("loe", None, 0.25), DT)
    np.testing.assert_allclose(
        0.75 * _cycle_wrench(u, thrusters)[:, 3:], torque_ff[::30], atol=0.02
    )
    assert np.all(u[:60] == 0.0)  # nothing to balance in the quiet cycles


def test_a_fault_the_others_cannot_balance_is_refused(thrusters):
    import dataclasses

    # thruster 2 at 20 N: no combination of the other eleven cancels its torque
    thrust = np.array(thrusters.max_thrust_N, dtype=float)
    thrust[1] = 20.0
    big = dataclasses.replace(thrusters, max_thrust_N=thrust)
    with pytest.raises(ValueError, match="cannot balance its torque"):
        recovered_schedule(np.zeros((30, 3)), big, _diagnosis("stuck_open", 2, 1.0), DT)


def test_beyond_the_envelope_the_torque_comes_first(thrusters):
    """A slew's torque on top of a balance the LP cannot realise: the nearest torque."""
    torque = np.zeros((30, 3))
    torque[:, 0] = 5.0  # beyond what the RCS can give about x
    d = _diagnosis("stuck_open", 2, 1.0)
    u = recovered_schedule(torque, thrusters, d, DT)
    assert np.all((u >= 0.0) & (u <= 1.0)) and np.all(u[:, 1] == 0.0)
    a = thrust_matrix(thrusters)
    got = a[3:] @ u.sum(axis=0) * DT / thrusters.cycle_s + a[3:, 1]
    # the x torque as large as the remaining thrusters can make it, the others balanced
    assert got[0] > 0.5 and np.abs(got[1:]).max() < 0.3


def test_the_impulse_counts_the_faulty_valve(thrusters):
    case = aocs.load_case()
    u = np.zeros((100, 12))
    u[:, 0] = 0.5
    f = aocs.Fault("leakage", 2, 0.2, t_f_s=5.0)  # from step 50
    impulse = delivered_impulse(u, f, case, 0)
    thrust = np.asarray(case.thrusters.max_thrust_N)
    assert impulse == pytest.approx((100 * 0.5 * thrust[0] + 50 * 0.2 * thrust[1]) * DT)


@pytest.mark.parametrize(
    "kwargs, match",
    [
        ({"fdi": False}, "must name an FDI system"),
        ({"diagnosis_s": 1.0}, "diagnosis_s must be"),
        ({"unload_s": 0.0}, "unload_s must be"),
        ({"fault": "stuck_open"}, "fault must be"),
    ],
)
def test_bad_recovery_arguments_are_refused(kwargs, match):
    args = {"fault": aocs.Fault("stuck_open", 3, t_f_s=3000.0), **kwargs}
    with pytest.raises(ValueError, match=match):
        simulate_with_recovery(**args)


def test_a_stuck_open_thruster_is_recovered_in_the_closed_loop():
    r = simulate_with_recovery(aocs.Fault("stuck_open", 3, t_f_s=3000.0), seed=3)
    assert r.diagnosis.label == "thruster3" and r.diagnosis.kind == "stuck_open"
    # the switch: the first RCS cycle after the 30 s the diagnosis reads
    assert 3000.0 + 30.0 <= r.recovery_step * DT <= 3000.0 + 30.0 + 60.0
    assert r.pointing_rms_without_arcsec > 3600.0  # the attitude is lost without it
    assert r.pointing_rms_with_arcsec < 10.0
    # the wheels: unloaded at first, then drifting back towards their limit while the
    # filter still predicts with the nominal openings (environment-notes 89)
    w = r.recovered.traces.wheel_speed[r.recovered.t_s >= r.unloaded_step * DT]
    assert np.abs(w[0]).max() < 0.5 * aocs.load_case().wheels.speed_limit_rad_s
    assert r.impulse_with_Ns > r.impulse_without_Ns  # balancing costs fuel


def test_the_recovery_summary_counts_a_hand_made_table():
    from aocs.montecarlo.recovery_study import recovery_summary

    limit = aocs.load_case().wheels.speed_limit_rad_s
    table = pd.DataFrame(
        {
            "kind": ["leakage"] * 4,
            "status": ["ok", "ok", "ok", "failed"],
            "recovery_s": [3000.0, 4000.0, np.nan, np.nan],
            "pointing_without_arcsec": [5e4, 8.0, 3.0, np.nan],
            "pointing_with_arcsec": [4.0, 12.0, np.nan, np.nan],
            "wheel_speed_with_rad_s": [100.0, limit + 1.0, np.nan, np.nan],
            "impulse_without_Ns": [100.0, 200.0, np.nan, np.nan],
            "impulse_with_Ns": [150.0, 260.0, np.nan, np.nan],
        }
    )
    s = recovery_summary(table).loc["leakage"]
    assert (s["n_runs"], s["n_refused"], s["n_recovered"]) == (4, 1, 2)
    assert s["within_goal_without_pct"] == 50.0 and s["within_goal_with_pct"] == 50.0
    assert s["wheels_within_limit_with_pct"] == 50.0
    assert s["extra_impulse_median_Ns"] == 55.0
