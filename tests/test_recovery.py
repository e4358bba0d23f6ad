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
from aocs.fdi.reconfiguration import (
    RECOVERY_MIN_DIAGNOSIS_S,
    RecoveryMeasurements,
    plan_recovery,
)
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
    case = aocs.load_case()
    r = simulate_with_recovery(aocs.Fault("stuck_open", 3, t_f_s=3000.0), seed=3)
    assert r.diagnosis.label == "thruster3" and r.diagnosis.kind == "stuck_open"
    # the switch: the first RCS cycle after the diagnosis is decisive, within seconds
    # for a torque of 1 N m, five times what the wheels hold
    assert 3000.0 + RECOVERY_MIN_DIAGNOSIS_S <= r.recovery_step * DT <= 3000.0 + 15.0
    assert r.pointing_rms_without_arcsec > 3600.0  # the attitude is lost without it
    assert r.pointing_rms_with_arcsec < 10.0
    # the wheels stay well inside their limit to the end: the filter predicts with the
    # diagnosed openings, so its friction states hold the physical friction (3.11), at
    # most ζ_c + ζ_v |ω|^p, not the thruster's torque, and the compensation drives no
    # wheel along the null space of M
    after = r.recovered.t_s >= r.unloaded_step * DT
    assert (
        np.abs(r.recovered.traces.wheel_speed[after]).max() < 0.5 * case.wheels.speed_limit_rad_s
    )
    settled = r.recovered.t_s >= r.recovery_step * DT + 300.0
    w = case.wheels
    physical = (
        w.coulomb_friction_Nm + w.viscous_friction_Nm * w.speed_limit_rad_s**w.viscous_exponent
    )
    friction_hat = r.recovered.traces.estimate[settled][:, 10:14]
    assert np.abs(friction_hat).max() < 3.0 * physical
    assert r.impulse_with_Ns > r.impulse_without_Ns  # balancing costs fuel


@pytest.mark.parametrize(
    "kind, thruster, magnitude",
    [("leakage", 5, 0.3), ("stuck_open", 2, 1.0), ("stuck_closed", 7, 1.0), ("loe", None, 0.2)],
)
def test_the_filter_is_told_the_openings_the_truth_model_delivers(kind, thruster, magnitude):
    """With the true magnitude, the assumed openings are those of the fault model (3.21)."""
    from aocs.core.thrusters import faulty_openings
    from aocs.fdi.reconfiguration import assumed_openings

    u = np.random.default_rng(4).uniform(0.0, 1.0, (50, 12)) * (np.arange(50) % 3 > 0)[:, None]
    got = assumed_openings(u, _diagnosis(kind, thruster, magnitude))
    sized = kind in ("leakage", "loe")
    code = aocs.Fault(kind, thruster, magnitude if sized else None).code
    index = 0 if thruster is None else thruster - 1
    want = np.array([faulty_openings(row, code, index, magnitude, True) for row in u])
    np.testing.assert_array_equal(got, want)
    assert not np.shares_memory(got, u)


def test_simulate_recovers_and_leaves_the_run_before_the_switch_as_it_was():
    fault = aocs.Fault("leakage", 5, 0.3, t_f_s=3000.0)
    plain = aocs.simulate(fault, seed=3, record_every=30)
    run = aocs.simulate(fault, seed=3, record_every=30, recovery=True)
    action = run.recovery
    assert plain.recovery is None and action is not None
    assert (action.diagnosis.label, action.diagnosis.kind) == ("thruster5", "leakage")
    # read within seconds, the leak's opening is rough; refitted at the window's end from
    # the torque error left after the switch, it is sharp
    assert abs(action.diagnosis.magnitude - 0.3) < 4.0 * action.diagnosis.magnitude_sigma
    step, refined = action.correction
    assert step > action.switch_step and refined.label == "thruster5"
    assert refined.magnitude == pytest.approx(0.3, rel=0.01)
    assert abs(refined.magnitude - 0.3) < 4.0 * refined.magnitude_sigma
    # causality: the recovery acts on what was measured before it, the same draws
    before = plain.t_s < action.switch_step * DT
    for name in ("q", "rate", "wheel_speed", "estimate", "glr"):
        np.testing.assert_array_equal(
            getattr(run.traces, name)[before], getattr(plain.traces, name)[before]
        )
    # the alarm and the isolation are those of the run without recovery
    assert run.outcome()["isolated_as"] == plain.outcome()["isolated_as"] == "thrusters"
    # the leak's momentum unloaded: the pointing holds, the wheels stay inside their limit
    assert run.pointing_rms_arcsec.max() < 10.0 < plain.pointing_rms_arcsec.max()
    assert run.max_wheel_speed_rad_s < aocs.load_case().wheels.speed_limit_rad_s
    # the leaking valve is never commanded after the switch
    assert np.all(run.to_frame()["thruster5_command"].to_numpy()[~before] == 0.0)


def test_without_a_thruster_diagnosis_the_recovery_changes_nothing():
    fault = aocs.Fault("rw_friction", 2, coulomb_magnitude=3, viscous_magnitude=5, t_f_s=3000.0)
    plain = aocs.simulate(fault, seed=5, record_every=0)
    run = aocs.simulate(fault, seed=5, record_every=0, recovery=True)
    assert run.recovery is None
    np.testing.assert_array_equal(run.x_final, plain.x_final)


@pytest.mark.parametrize(
    "kwargs, match",
    [
        ({"recovery": "yes"}, "recovery must be"),
        ({"recovery": True, "fdi": False}, "needs an FDI"),
    ],
)
def test_bad_recovery_switches_are_refused(kwargs, match):
    with pytest.raises(ValueError, match=match):
        aocs.simulate(aocs.Fault("stuck_open", 3, t_f_s=3000.0), record_every=0, **kwargs)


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


@pytest.mark.parametrize(
    "isolated_as, start, count",
    [("rw2_friction", 100, 300), (None, -1, 0), ("thrusters", 100, 2), ("thrusters", -1, 300)],
)
def test_the_rule_leaves_runs_it_cannot_act_on(isolated_as, start, count):
    case = aocs.load_case()
    n, cycles = 900, 30
    measured = RecoveryMeasurements(
        isolated_as,
        start,
        np.zeros((count, 3)),
        np.zeros((cycles, 3)),
        np.zeros((cycles, 3)),
        np.zeros((cycles, 3)),
        np.zeros((cycles, 4)),
    )
    schedule = np.zeros((n, case.thrusters.count))
    zeros = np.zeros((case.thrusters.count, 3))
    # another equipment, no alarm, or fewer segments than the shortest diagnosis reads
    assert plan_recovery(measured, schedule, np.zeros((n, 3)), zeros, case) is None


# ------------------------------------------------------------ the sequential diagnosis


def _window(rng, kind, thruster, magnitude, n_seg=300, noise=0.0):
    """Segments of a window made by the (3.21) fault model, on the scenario's openings."""
    from aocs.fdi.estimator import estimator_model
    from aocs.fdi.thruster_faults import torque_error_model
    from aocs.model.scenario import scenario_for

    case = aocs.load_case()
    arms = estimator_model(case, aocs.fdi.designs.FDI_DESIGNS["thesis"]).thrust_torque
    start = 6000  # the first slew's start: thrusters 2, 5, 6, 9-11 fire in its first 3 s
    u = np.array(scenario_for(case).schedule[start : start + n_seg * 10])
    e = torque_error_model(kind, thruster - 1 if thruster else 0, magnitude, u, arms)
    y = e.reshape(n_seg, 10, 3).sum(axis=1) * DT + noise * rng.standard_normal((n_seg, 3))
    return y, u, arms


@pytest.mark.parametrize("kind, thruster", [("leakage", 9), ("stuck_closed", 5), ("loe", None)])
def test_a_clean_fault_is_decided_at_once_and_named(kind, thruster):
    from aocs.fdi.reconfiguration import decisive_diagnosis

    magnitude = {"leakage": 0.4, "stuck_closed": 1.0, "loe": 0.3}[kind]
    y, u, arms = _window(np.random.default_rng(0), kind, thruster, magnitude, noise=1e-4)
    diagnosis, used = decisive_diagnosis(y, u, arms, DT, 10)
    assert used * DT * 10 == pytest.approx(RECOVERY_MIN_DIAGNOSIS_S)
    assert (diagnosis.kind, diagnosis.thruster) == (kind, thruster)
    assert diagnosis.magnitude == pytest.approx(magnitude, rel=0.01)


def test_a_fault_that_has_not_shown_is_not_acted_on():
    from aocs.fdi.reconfiguration import decisive_diagnosis

    # thruster 1 is not commanded in the window: stuck closed, it makes no error at all
    y, u, arms = _window(np.random.default_rng(0), "stuck_closed", 1, 1.0, noise=1e-4)
    assert not u[:, 0].any()
    diagnosis, used = decisive_diagnosis(y, u, arms, DT, 10)
    assert used == 300  # the whole window read, no decisive answer on the way


def test_a_faint_leak_waits_for_the_evidence_and_a_strong_one_does_not():
    from aocs.fdi.reconfiguration import RECOVERY_EVIDENCE, _evidence, decisive_diagnosis
    from aocs.fdi.thruster_faults import diagnose_segments

    rng = np.random.default_rng(1)
    sd = 2e-3  # N m s a segment: the rate unit's noise on J ω
    used = {}
    for m in (0.003, 0.4):
        y, u, arms = _window(rng, "leakage", 6, m, noise=sd)
        diagnosis, used[m] = decisive_diagnosis(y, u, arms, DT, 10)
        assert (diagnosis.kind, diagnosis.thruster) == ("leakage", 6)
        k = used[m]
        assert _evidence(diagnosis, k) >= RECOVERY_EVIDENCE
        if 3 < k <= 30:  # checked every segment there: the one before was not decisive
            before = diagnose_segments(y[: k - 1], u[: (k - 1) * 10], arms, DT, 10)
            assert _evidence(before, k - 1) < RECOVERY_EVIDENCE
    assert used[0.4] == 3 < used[0.003] < 300


def test_the_evidence_is_the_gaussian_generalised_likelihood_ratio():
    from aocs.fdi.reconfiguration import _evidence

    table = pd.DataFrame(
        {
            "kind": ["leakage", "leakage", "stuck_closed", "loe"],
            "thruster": [3, 5, 3, None],
            "magnitude": [0.2, 0.1, 0.5, 0.05],
            "magnitude_sigma": [0.01] * 4,
            "rss": [2.0, 5.0, 9.0, 12.0],
        }
    )
    d = ThrusterDiagnosis("leakage", 3, 0.2, 0.01, table, 20.0)
    m = 10  # 30 components, each hypothesis at its own variance RSS / 30
    assert _evidence(d, m) == pytest.approx(15.0 * np.log(5.0 / 2.0))
    # the same thruster stuck closed is another recovery; no fault weighs the same way
    d = ThrusterDiagnosis("leakage", 3, 0.2, 0.01, table.iloc[[0, 2, 3]], 4.0)
    assert _evidence(d, m) == pytest.approx(15.0 * np.log(4.0 / 2.0))


@pytest.mark.parametrize(
    "kind, thruster, first, true", [("leakage", 7, 0.31, 0.3), ("loe", None, 0.18, 0.2)]
)
def test_the_refit_recovers_the_magnitude_from_the_error_left(kind, thruster, first, true):
    from aocs.fdi.reconfiguration import _refined, assumed_openings
    from aocs.fdi.thruster_faults import torque_error_model

    rng = np.random.default_rng(2)
    y, u, arms = _window(rng, kind, thruster, 0.0)  # only the openings and arms
    d = _diagnosis(kind, thruster, first)
    assumed = assumed_openings(u, d)
    # what the truth delivers (3.21) minus what the filter assumes
    if kind == "loe":
        delivered = (u * (1.0 - true)) @ arms
    else:
        delivered = u @ arms + torque_error_model(kind, thruster - 1, true, u, arms)
    error = (delivered - assumed @ arms).reshape(300, 10, 3).sum(axis=1) * DT
    sd = 1e-3
    refined = _refined(d, error + sd * rng.standard_normal(error.shape), u, arms, DT, 10)
    assert abs(refined.magnitude - true) < 4.0 * refined.magnitude_sigma
    assert refined.magnitude == pytest.approx(true, abs=0.003)
