"""Which thruster, which kind, how large (aocs.fdi.thruster_faults, issue 14).

Against noise-free runs of each thruster's fault: with every noise off, the momentum
balance of the measured rate and wheel speeds holds the thrusters' torque error exactly
(up to the step's integration), so the bank must name the drawn thruster and kind and
return the drawn magnitude. The model functions are checked against (3.21) written out.
"""

import numpy as np
import pandas as pd
import pytest

import aocs
from aocs.core.thrusters import faulty_openings
from aocs.fdi.calibration import default_calibration
from aocs.fdi.estimator import estimator_model
from aocs.fdi.thruster_faults import (
    STUCK_OPEN_ABOVE,
    diagnose_run,
    diagnose_thruster_fault,
    torque_error_model,
    torque_error_segments,
)
from aocs.model.faults import Fault
from aocs.model.scenario import scenario_for

T_F = 1500.0  # before the second slew: every thruster is commanded after it


@pytest.fixture(scope="module")
def quiet():
    """The study case with every noise off (sensors, wheels, thrusters)."""
    return aocs.load_case().with_values(
        {
            "wheels.torque_noise_Nm": 0.0,
            "thrusters.force_noise_N": 0.0,
            "sensors.rmu_noise_rad_s": 0.0,
            "sensors.tachometer_noise_rad_s": 0.0,
        }
    )


def _quiet_run(case, fault=None):
    # fdi=False still resolves a calibration, which the noise-free case cannot derive
    # (zero σ): the shipped one stands in, unused
    cal = default_calibration(aocs.load_case())
    return aocs.simulate(fault or Fault(), seed=3, case=case, fdi=False, calibration=cal)


def _diagnose(case, fault, window_s=None, **kwargs):
    run = _quiet_run(case, fault)
    dt = case.simulation.dt_s
    k0 = int(np.ceil(T_F / dt))
    k1 = len(run.t_s) - 1 if window_s is None else k0 + int(window_s / dt)
    schedule = scenario_for(case).schedule
    tr = run.traces
    return diagnose_thruster_fault(
        tr.rate_meas[k0 : k1 + 1],
        tr.wheel_speed_meas[k0 : k1 + 1],
        schedule[k0:k1],
        estimator_model(case),
        dt,
        **kwargs,
    )


@pytest.mark.parametrize("kind", ["leakage", "loe", "stuck_open", "stuck_closed"])
def test_the_error_model_is_the_delivered_minus_commanded_torque_of_3_21(kind):
    rng = np.random.default_rng(2)
    u = rng.uniform(0, 1, (50, 12)) * (rng.uniform(size=(50, 12)) < 0.4)
    arms = rng.normal(size=(12, 3))
    code = Fault(kind, None if kind == "loe" else 5, 0.3 if kind in ("leakage", "loe") else None)
    expected = np.array([faulty_openings(row, code.code, 4, 0.3, True) - row for row in u]) @ arms
    model_kind, m = {"stuck_open": ("leakage", 1.0), "stuck_closed": ("stuck_closed", 1.0)}.get(
        kind, (kind, 0.3)
    )
    np.testing.assert_allclose(torque_error_model(model_kind, 4, m, u, arms), expected, atol=1e-14)


def test_a_fault_free_run_leaves_no_torque_error(quiet):
    run = _quiet_run(quiet)
    dt = quiet.simulation.dt_s
    schedule = scenario_for(quiet).schedule
    tr = run.traces
    model = estimator_model(quiet)
    y, _ = torque_error_segments(tr.rate_meas, tr.wheel_speed_meas, schedule[:-1], dt, 10, model)
    # the largest thruster torque over a 1-s segment is ~F r Δt = O(1) N m s
    scale = np.abs(model.thrust_torque).max() * 1.0
    assert np.abs(y).max() < 1e-4 * scale


@pytest.mark.parametrize("thruster", range(1, 13))
def test_each_thrusters_leak_is_named_and_sized(quiet, thruster):
    d = _diagnose(quiet, Fault("leakage", thruster, 0.2, t_f_s=T_F))
    assert (d.kind, d.thruster) == ("leakage", thruster)
    assert d.label == f"thruster{thruster}"
    assert d.magnitude == pytest.approx(0.2, rel=1e-3)


@pytest.mark.parametrize("thruster", [1, 6, 11])
def test_a_stuck_open_thruster_is_a_leak_of_one(quiet, thruster):
    d = _diagnose(quiet, Fault("stuck_open", thruster, t_f_s=T_F), window_s=600.0)
    assert (d.kind, d.thruster) == ("stuck_open", thruster)
    assert d.magnitude > STUCK_OPEN_ABOVE and d.magnitude == pytest.approx(1.0, rel=1e-3)


@pytest.mark.parametrize("thruster", range(1, 13))
def test_each_stuck_closed_thruster_is_named(quiet, thruster):
    d = _diagnose(quiet, Fault("stuck_closed", thruster, t_f_s=T_F))
    assert (d.kind, d.thruster) == ("stuck_closed", thruster)
    assert d.magnitude == pytest.approx(1.0, rel=1e-3)


@pytest.mark.parametrize("m", [0.05, 0.3])
def test_a_loss_of_effectiveness_is_of_all_thrusters_and_sized(quiet, m):
    d = _diagnose(quiet, Fault("loe", magnitude=m, t_f_s=T_F))
    assert (d.kind, d.thruster, d.label) == ("loe", None, "thrusters")
    assert d.magnitude == pytest.approx(m, rel=1e-3)
    # the bank holds every hypothesis, best first
    assert len(d.hypotheses) == 25 and d.hypotheses["rss"].is_monotonic_increasing
    assert d.hypotheses["rss"].iloc[0] < 1e-6 * d.rss_no_fault


def test_bad_input_is_refused_before_any_fit(quiet):
    model = estimator_model(quiet)
    ok = dict(rate=np.zeros((21, 3)), wheel_speed=np.zeros((21, 4)), openings=np.zeros((20, 12)))
    with pytest.raises(ValueError, match=r"openings must have shape \(n, 12\)"):
        diagnose_thruster_fault(**{**ok, "openings": np.zeros((20, 4))}, model=model, dt=0.1)
    with pytest.raises(ValueError, match="n \\+ 1 = 21 rows"):
        diagnose_thruster_fault(**{**ok, "rate": np.zeros((20, 3))}, model=model, dt=0.1)
    with pytest.raises(ValueError, match=r"openings must be in \[0, 1\]"):
        diagnose_thruster_fault(**{**ok, "openings": np.full((20, 12), 2.0)}, model=model, dt=0.1)
    with pytest.raises(ValueError, match="dt must be"):
        diagnose_thruster_fault(**ok, model=model, dt=-0.1)
    with pytest.raises(ValueError, match="fewer than one segment"):
        diagnose_thruster_fault(**ok, model=model, dt=0.1, segment_s=5.0)
    with pytest.raises(ValueError, match="kind must be one of"):
        torque_error_model("stuck", 0, 1.0, np.zeros((2, 12)), np.zeros((12, 3)))


def test_diagnose_run_names_the_sample_leak_from_its_own_alarm():
    """The thesis' leakage sample run (5.3.2), with every noise: thruster 6, m = 0.216."""
    from aocs.fdi.thruster_faults import diagnose_run
    from aocs.thesis import SAMPLE_FAULTS

    fault = SAMPLE_FAULTS["leakage"]
    run = aocs.simulate(fault, seed=5)
    d = diagnose_run(run)
    assert (d.kind, d.label) == ("leakage", f"thruster{fault.component}")
    assert d.magnitude == pytest.approx(fault.magnitude, rel=0.05)
    assert abs(d.magnitude - fault.magnitude) < 4.0 * d.magnitude_sigma + 1e-3


def test_diagnose_run_refuses_untraced_and_alarm_free_runs():
    with pytest.raises(ValueError, match="record_every=1"):
        diagnose_run(aocs.simulate(seed=5, record_every=0))
    with pytest.raises(ValueError, match="no alarm"):
        diagnose_run(aocs.simulate(seed=5))
    with pytest.raises(ValueError, match="window_s must be"):
        diagnose_run(aocs.simulate(seed=5), window_s=0.0)


def test_the_kept_window_is_the_traced_momentum_balance():
    """The kernel's segments after the first alarm equal torque_error_segments on traces."""
    run = aocs.simulate(Fault("leakage", 6, 0.2, t_f_s=3000.0), seed=1, record_every=1)
    start, count = run.fdi.diagnosis_window
    assert start == round(run.outcome()["first_alarm_s"] / run.case.simulation.dt_s)
    assert count == 300  # the whole 300-s window of 1-s segments
    tr = run.traces
    n = 10 * count
    y, _ = torque_error_segments(
        tr.rate_meas[start : start + n + 1],
        tr.wheel_speed_meas[start : start + n + 1],
        scenario_for(run.case).schedule[start : start + n],
        run.case.simulation.dt_s,
        10,
        estimator_model(run.case, run.design),
    )
    np.testing.assert_allclose(run.fdi.diagnosis_segments[:count], y, rtol=0, atol=1e-10)
    kept, traced = run.thruster_diagnosis(), diagnose_run(run)
    assert kept.label == traced.label == "thruster6"
    assert kept.magnitude == pytest.approx(traced.magnitude, rel=1e-6)


def test_a_run_without_alarm_has_no_diagnosis():
    assert aocs.simulate(seed=5, record_every=0).thruster_diagnosis() is None


def _rows():
    """Hand-made rows: two leaks (one named wrong), a stuck-open, an LOE, a wheel fault."""
    return pd.DataFrame(
        {
            "kind": ["leakage", "leakage", "stuck_open", "loe", "rw_friction", "leakage"],
            "component": [3, 5, 7, pd.NA, 2, 1],
            "magnitude": [0.2, 0.4, np.nan, 0.1, np.nan, 0.3],
            "status": "ok",
            "detected": [True, True, True, True, True, False],
            "isolated_as": ["thrusters"] * 5 + ["unknown"],
            "diagnosed_as": [
                "thruster3",
                "thruster4",
                "thruster7",
                "thrusters",
                "thruster1",
                None,
            ],
            "diagnosed_kind": ["leakage", "leakage", "stuck_open", "loe", "leakage", None],
            "diagnosed_magnitude": [0.21, 0.5, 0.98, 0.09, 0.1, np.nan],
            "diagnosed_magnitude_sigma": [0.004, 0.01, 0.015, 0.002, 0.01, np.nan],
        }
    )


def test_diagnosis_tables_count_the_hand_made_rows():
    from aocs.montecarlo.thruster_diagnosis import (
        diagnosis_summary,
        kind_confusion,
        thruster_confusion,
    )

    rows = _rows()
    c = thruster_confusion(rows)
    # the wheel fault and the undetected leak are left out
    assert int(c.to_numpy().sum()) == 4
    assert c.loc["thruster3", "thruster3"] == 1 and c.loc["thruster5", "thruster4"] == 1
    assert c.loc["thrusters", "thrusters"] == 1
    k = kind_confusion(rows)
    assert k.loc["leakage", "leakage"] == 2 and k.loc["stuck_open", "stuck_open"] == 1
    s = diagnosis_summary(rows)
    assert s.loc["leakage", "n_diagnosed"] == 2
    assert s.loc["leakage", "thruster_pct"] == pytest.approx(50.0)
    assert s.loc["leakage", "n_sized"] == 1
    # 0.21 against 0.2: +5 %, outside 0.21 ± 1.96 × 0.004
    assert s.loc["leakage", "magnitude_bias_pct"] == pytest.approx(5.0)
    assert s.loc["leakage", "coverage_pct"] == 0.0
    # stuck open against 1: -2 %, inside 0.98 ± 1.96 × 0.015
    assert s.loc["stuck_open", "magnitude_rms_pct"] == pytest.approx(2.0)
    assert s.loc["stuck_open", "coverage_pct"] == 100.0
    assert s.loc["loe", "magnitude_bias_pct"] == pytest.approx(-10.0)


def test_diagnosis_tables_refuse_rows_without_the_diagnosis():
    from aocs.montecarlo.thruster_diagnosis import diagnosis_summary, thruster_confusion

    with pytest.raises(ValueError, match="diagnosed_as"):
        thruster_confusion(_rows().drop(columns="diagnosed_as"))
    with pytest.raises(ValueError, match="confidence must be"):
        diagnosis_summary(_rows(), confidence=1.0)
