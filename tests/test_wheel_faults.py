"""How large a wheel fault is (aocs.fdi.wheel_faults, issue 14).

The estimators against data made by their own physics with known noise (exact recovery
without noise, coverage of the stated interval with it), the kernel's kept window against
numpy on a traced run, and closed-loop runs against the drawn truth.
"""

import numpy as np
import pytest
from scipy import stats

import aocs
from aocs.fdi.wheel_faults import friction_factors, tachometer_scale, wheel_of

CASE = aocs.load_case()
W = CASE.wheels
DT = CASE.simulation.dt_s
FRICTION = (W.coulomb_friction_Nm, W.viscous_friction_Nm, W.viscous_exponent)


def _wheel_window(rng, m_c, m_v, n_seg=300, steps=10, reading_sd=0.0, walk_sd=0.0):
    """Segments of a wheel whose speed sweeps 20-60 rad/s, from (3.11) step by step."""
    n = n_seg * steps
    u = 0.02 * np.sin(np.arange(n) * DT / 200.0) + m_c * W.coulomb_friction_Nm
    speed = np.empty(n + 1)
    speed[0] = 40.0
    run = np.zeros((n + 1, 3))  # Σ u Δt, X_c, X_v from the start
    for k in range(n):
        w = speed[k]
        xc = -W.coulomb_friction_Nm * np.tanh(w)
        xv = -W.viscous_friction_Nm * np.sign(w) * abs(w) ** W.viscous_exponent
        torque = u[k] + m_c * xc + m_v * xv + walk_sd / DT * rng.standard_normal()
        speed[k + 1] = w + torque * DT / W.inertia_kg_m2
        run[k + 1] = run[k] + np.array([u[k], xc, xv]) * DT
    reading = W.inertia_kg_m2 * speed[:n] + reading_sd * rng.standard_normal(n)
    level = np.column_stack([reading - run[:n, 0], run[:n, 1], run[:n, 2]])
    return level.reshape(n_seg, steps, 3).mean(axis=1)


def test_friction_factors_are_exact_without_noise():
    seg = _wheel_window(np.random.default_rng(0), 4.0, 12.0)
    # a vanishing noise: the data decide, the prior does not
    m_c, s_c, m_v, s_v = friction_factors(seg, (10.5, 5.5), 1e-9, 1e-12, 10)
    assert m_c == pytest.approx(4.0, rel=1e-6) and m_v == pytest.approx(12.0, rel=1e-4)


def test_friction_factor_intervals_cover_the_truth_at_their_level():
    rng = np.random.default_rng(1)
    reading_sd, walk_sd = (
        W.inertia_kg_m2 * CASE.sensors.tachometer_noise_rad_s,
        W.torque_noise_Nm * DT,
    )
    z = []
    for _ in range(40):
        m_c, m_v = rng.uniform(1.0, 9.0), rng.uniform(1.0, 20.0)
        seg = _wheel_window(rng, m_c, m_v, 100, 10, reading_sd, walk_sd)
        est_c, s_c, _, _ = friction_factors(
            seg, (10.5, 19.0 / np.sqrt(12.0)), reading_sd, walk_sd, 10
        )
        z.append((est_c - m_c) / s_c)
    z = np.asarray(z)
    # standardised errors of a right interval: mean 0, spread 1 (40 draws)
    assert abs(z.mean()) < 3.0 / np.sqrt(40) * 1.5
    assert 0.6 < z.std() < 1.5
    assert stats.kstest(z, "norm").pvalue > 0.01


def _tacho_data(rng, psi, jump=120, m=200, sd=0.0, speed0=45.0, torque_sd=0.0):
    """Readings of a wheel under nominal friction (3.11), scaled by ψ from ``jump`` on.

    ``torque_sd``: the motor's torque noise per step, N m, which the commands do not show.
    """
    u = np.where(np.arange(m) < jump, 0.01, -0.08)  # the loop reacts to the misreading
    speed = np.empty(m)
    speed[0] = speed0
    for k in range(m - 1):
        w = speed[k]
        friction = -W.coulomb_friction_Nm * np.tanh(w)
        friction -= W.viscous_friction_Nm * np.sign(w) * abs(w) ** W.viscous_exponent
        torque = u[k] + friction + torque_sd * rng.standard_normal()
        speed[k + 1] = w + torque * DT / W.inertia_kg_m2
    readings = np.where(np.arange(m) < jump, speed, psi * speed) + sd * rng.standard_normal(m)
    return readings, u


def _scale(readings, u, sd=0.0, torque_sd=0.0):
    j = W.inertia_kg_m2
    return tachometer_scale(readings, u, j, FRICTION, DT, j * sd, torque_sd * DT)


@pytest.mark.parametrize("psi", [1.05, 1.5, 2.9])
def test_the_tachometer_scale_is_read_exactly_from_a_clean_jump(psi):
    readings, u = _tacho_data(np.random.default_rng(2), psi)
    got, sigma, step = _scale(readings, u)
    assert got == pytest.approx(psi, rel=1e-3) and step == 120


@pytest.mark.parametrize(
    "sd, torque_sd",
    [
        (CASE.sensors.tachometer_noise_rad_s, W.torque_noise_Nm),  # the study case
        (CASE.sensors.tachometer_noise_rad_s, 0.0),  # the readings' noise alone
        (0.02, 10.0 * W.torque_noise_Nm),  # the motor's random walk dominates
    ],
)
def test_the_tachometer_scale_interval_covers_the_truth(sd, torque_sd):
    rng = np.random.default_rng(3)
    z = []
    for _ in range(200):
        psi = rng.uniform(1.0, 3.0)
        jump = int(rng.integers(90, 110))
        readings, u = _tacho_data(rng, psi, jump=jump, sd=sd, torque_sd=torque_sd)
        got, sigma, _ = _scale(readings, u, sd, torque_sd)
        z.append((got - psi) / sigma)
    z = np.asarray(z)
    # standardised errors of a right interval: mean 0, spread 1 (200 draws)
    assert abs(np.median(z)) < 0.25
    assert 0.85 < z.std() < 1.18
    assert stats.kstest(z, "norm").pvalue > 0.01


def test_a_wheel_at_rest_gives_no_scale():
    readings, u = _tacho_data(np.random.default_rng(4), 1.5, speed0=0.0)
    readings[:] = 0.0
    u[:] = 0.0
    assert np.isnan(_scale(readings, u)[0])


def test_wheel_labels():
    assert wheel_of("rw2_friction") == ("rw_friction", 2)
    assert wheel_of("rw4_tachometer") == ("rw_tachometer", 4)
    for label in (None, "thrusters", "unknown", "rwx_friction", "rw1_bearing"):
        assert wheel_of(label) is None


@pytest.fixture(scope="module")
def tacho_run():
    fault = aocs.Fault("rw_tachometer", 3, magnitude=1.7, t_f_s=2500.0)
    return aocs.simulate(fault, seed=21, record_every=1)


def test_the_kernel_keeps_the_readings_and_commands_around_the_alarm(tacho_run):
    r = tacho_run
    k = int(r.fdi.diagnosis_window[0])
    n_ring = r.fdi.tacho_around_alarm.shape[0] // 2
    steps = np.arange(k - n_ring + 1, k + n_ring + 1)
    kept = r.fdi.tacho_around_alarm
    np.testing.assert_array_equal(kept[:, :, 0], r.traces.wheel_speed_meas[steps])
    np.testing.assert_array_equal(kept[:, :, 1], r.traces.wheel_cmd[steps])


def test_the_kernel_keeps_each_wheels_balance_over_the_window(tacho_run):
    r = tacho_run
    k, count = (int(v) for v in r.fdi.diagnosis_window)
    seg = 10
    tr = r.traces
    w = tr.wheel_speed_meas[k : k + count * seg]
    u = tr.wheel_cmd[k : k + count * seg]
    run_u = np.vstack([np.zeros(4), np.cumsum(u, axis=0)[:-1]]) * DT
    xc = -W.coulomb_friction_Nm * np.tanh(w)
    xv = -W.viscous_friction_Nm * np.sign(w) * np.abs(w) ** W.viscous_exponent
    run_c = np.vstack([np.zeros(4), np.cumsum(xc, axis=0)[:-1]]) * DT
    run_v = np.vstack([np.zeros(4), np.cumsum(xv, axis=0)[:-1]]) * DT
    want = np.stack([W.inertia_kg_m2 * w - run_u, run_c, run_v], axis=-1)
    want = want.reshape(count, seg, 4, 3).mean(axis=1)
    np.testing.assert_allclose(r.fdi.wheel_segments[:count], want, rtol=1e-9, atol=1e-12)


def test_a_tachometer_fault_is_sized_in_the_closed_loop(tacho_run):
    d = tacho_run.wheel_diagnosis()
    assert (d.kind, d.wheel) == ("rw_tachometer", 3)
    assert d.magnitude == pytest.approx(1.7, rel=0.01)
    assert abs(d.magnitude - 1.7) < 4.0 * d.magnitude_sigma


@pytest.mark.parametrize("m_c, m_v, wheel", [(2.5, 4.0, 1), (7.0, 18.0, 4)])
def test_a_friction_fault_is_sized_in_the_closed_loop(m_c, m_v, wheel):
    fault = aocs.Fault(
        "rw_friction", wheel, coulomb_magnitude=m_c, viscous_magnitude=m_v, t_f_s=2500.0
    )
    d = aocs.simulate(fault, seed=22, record_every=0).wheel_diagnosis()
    assert (d.kind, d.wheel) == ("rw_friction", wheel)
    assert d.magnitude == pytest.approx(m_c, rel=0.10)
    assert abs(d.magnitude - m_c) < 4.0 * d.magnitude_sigma
    # m_v is barely observable: its interval is about the prior's
    assert d.viscous_sigma > 3.0


def test_a_thruster_run_has_no_wheel_diagnosis():
    run = aocs.simulate(aocs.Fault("stuck_open", 4, t_f_s=2500.0), seed=2, record_every=0)
    assert run.wheel_diagnosis() is None


def test_campaign_rows_carry_the_wheel_fault_size():
    from aocs.montecarlo import campaign, sampling

    sample = sampling.sample_runs("rw_tachometer", 2, 2019, CASE).iloc[1].to_dict()
    row = campaign.run_one("rw_tachometer", 1, 2019, False, sample, CASE)
    assert row["status"] == "ok" and row["isolated_as"] == f"rw{sample['component']}_tachometer"
    assert row["diagnosed_as"] == f"wheel{sample['component']}"
    assert row["diagnosed_kind"] == "rw_tachometer" and np.isnan(row["diagnosed_viscous"])
    assert row["diagnosed_magnitude"] == pytest.approx(sample["magnitude"], rel=0.01)


def test_the_wheel_summary_counts_hand_made_rows():
    import pandas as pd

    from aocs.montecarlo.wheel_diagnosis import wheel_diagnosis_summary

    rows = pd.DataFrame(
        {
            "kind": ["rw_friction"] * 3 + ["rw_tachometer"] * 2 + ["leakage"],
            "component": [1, 2, 3, 4, 2, 5],
            "status": ["ok"] * 5 + ["ok"],
            "detected": [True, True, True, True, False, True],
            "isolated_as": [
                "rw1_friction",
                "rw2_friction",
                "thrusters",
                "rw4_tachometer",
                None,
                "thrusters",
            ],  # fmt: skip
            "coulomb_magnitude": [2.0, 4.0, 5.0, np.nan, np.nan, np.nan],
            "viscous_magnitude": [10.0, 5.0, 1.0, np.nan, np.nan, np.nan],
            "magnitude": [np.nan, np.nan, np.nan, 1.5, 2.0, 0.2],
            "diagnosed_magnitude": [2.2, 4.0, np.nan, 1.53, np.nan, 0.21],
            "diagnosed_magnitude_sigma": [0.05, 0.1, np.nan, 0.02, np.nan, 0.01],
            "diagnosed_viscous": [10.5, 10.5, np.nan, np.nan, np.nan, np.nan],
            "diagnosed_viscous_sigma": [5.0, 5.0, np.nan, np.nan, np.nan, np.nan],
        }
    )
    s = wheel_diagnosis_summary(rows)
    f, t = s.loc["rw_friction"], s.loc["rw_tachometer"]
    # the friction run isolated to the thrusters is not sized; the undetected one not counted
    assert (f["n_isolated"], f["wheel_pct"], f["n_sized"]) == (2, 100.0, 2)
    assert f["magnitude_rms_pct"] == pytest.approx(100 * np.sqrt((0.1**2 + 0.0) / 2))
    assert f["coverage_pct"] == 50.0 and f["viscous_coverage_pct"] == 100.0
    assert (t["n_isolated"], t["n_sized"]) == (1, 1) and t["magnitude_bias_pct"] == pytest.approx(
        2.0
    )
    with pytest.raises(ValueError, match="need the columns"):
        wheel_diagnosis_summary(rows.drop(columns="diagnosed_magnitude"))
