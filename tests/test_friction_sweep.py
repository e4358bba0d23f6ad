"""The friction sweep: sizing both friction factors by driving the faulty wheel (issue 14).

The null-space torque against the body reaction it must not change (5.2: ``M n = 0``);
the balance fit against wheel data made step by step by (3.10)-(3.11) with the drawn
noises, over many draws (the estimate within its stated σ); one closed-loop run against
the drawn truth and against the run without the sweep up to its start (causality).
"""

import numpy as np
import pandas as pd
import pytest
from scipy import stats

import aocs
from aocs.core.wheels import command_wheels, friction_torque, null_motion_torque
from aocs.fdi.friction_sweep import (
    GUARD,
    LOW_SPEED_RAD_S,
    SEGMENT_S,
    SPEED_MARGIN,
    balance_segments,
    null_vector,
    plan_sweep,
    replanned_targets,
    size_friction,
    speed_room,
    sweep_targets,
)
from aocs.montecarlo.recovery_study import friction_sweep_draws, friction_sweep_summary
from aocs.recovery import simulate_friction_sweep
from aocs.simulation import friction_compensation_limit

CASE = aocs.load_case()


def test_the_null_vector_of_the_pyramid():
    m = CASE.wheels.axes
    n = null_vector(m)
    np.testing.assert_allclose(m @ n, 0.0, atol=1e-15)
    assert np.linalg.norm(n) == pytest.approx(1.0, abs=1e-15)
    # a classical pyramid's null motion moves all four wheels equally, in pairs opposed
    np.testing.assert_allclose(np.abs(n), 0.5, atol=1e-12)


def test_axes_without_a_one_dimensional_null_space_are_refused():
    flat = np.array([[1.0, 0, 1, 0], [0, 1, 0, 1], [0, 0, 0, 0]])
    with pytest.raises(ValueError, match="span the body"):
        null_vector(flat)
    with pytest.raises(ValueError, match=r"shape \(3, 4\)"):
        null_vector(np.eye(3))


def test_the_null_torque_leaves_the_body_torque_and_drives_the_wheel():
    m = CASE.wheels.axes
    n = null_vector(m)
    j_w = CASE.wheels.inertia_kg_m2
    speeds = np.array([60.0, -40.0, 55.0, -70.0])
    null = np.empty(4)
    # a small speed error: the lag's torque, J_w (ω* - ω) / τ, on wheel 2
    null_motion_torque(1, -41.0, speeds[1], n, j_w, 10.0, 0.1, null)
    assert null[1] == pytest.approx(j_w * (-1.0) / 10.0, rel=1e-14)
    np.testing.assert_allclose(m @ null, 0.0, atol=1e-17)
    # a large one: bounded on the driven wheel
    null_motion_torque(1, -400.0, speeds[1], n, j_w, 10.0, 0.1, null)
    assert null[1] == pytest.approx(-0.1, rel=1e-14)
    # with the wheel command: the body sees the commanded torque, the null part does not
    # touch it (perfect friction estimate, no saturation)
    t_cmd = np.array([0.01, -0.02, 0.005])
    t_f = np.array([friction_torque(w, 5e-3, 1e-5, 0.5, 1.0, 1.0) for w in speeds])
    limit = friction_compensation_limit(CASE)
    u = command_wheels(t_cmd, np.linalg.pinv(m), t_f, speeds, 0.2, 629.6, limit, 0.5, null)
    np.testing.assert_allclose(-m @ (u + t_f), t_cmd, atol=1e-15)
    np.testing.assert_allclose(u + t_f - null, -np.linalg.pinv(m) @ t_cmd, atol=1e-15)


LIMIT = CASE.wheels.speed_limit_rad_s


def test_the_plan_takes_the_widest_speeds_the_wheels_allow():
    n = null_vector(CASE.wheels.axes)
    speeds = np.array([60.0, -40.0, -35.0, 120.0])
    plan = plan_sweep(3, 1000, speeds, 9000, n, LIMIT)
    assert plan.switch_step == 5000
    # the faulty wheel keeps its direction, from the lowest allowed speed ...
    assert plan.low_speed_rad_s == pytest.approx(-LOW_SPEED_RAD_S)
    # ... to where the first other wheel reaches the margin (here wheel 4, the fastest,
    # moving up with wheel 3's speed magnitude)
    for target in (plan.low_speed_rad_s, plan.high_speed_rad_s):
        s = (target - speeds[2]) / n[2]
        moved = speeds + s * n
        assert np.all(np.abs(moved) <= SPEED_MARGIN * LIMIT + 1e-9)
    s_high = (plan.high_speed_rad_s - speeds[2]) / n[2]
    assert np.max(np.abs(speeds + s_high * n)) == pytest.approx(SPEED_MARGIN * LIMIT)
    assert abs(plan.high_speed_rad_s) > 300.0
    target = sweep_targets(plan, 9000)
    assert np.isnan(target[:1000]).all()
    assert (target[1000:5000] == plan.low_speed_rad_s).all()
    assert (target[5000:] == plan.high_speed_rad_s).all()


def test_the_plan_shrinks_with_the_room_and_holds_without_any():
    n = null_vector(CASE.wheels.axes)
    wide = plan_sweep(1, 0, np.array([60.0, -60.0, 60.0, -60.0]), 100, n, LIMIT)
    narrow = plan_sweep(1, 0, np.array([60.0, -60.0, 60.0, -300.0]), 100, n, LIMIT)
    assert abs(narrow.high_speed_rad_s) < abs(wide.high_speed_rad_s)
    # a wheel beyond the margin is brought back within it by the sweep ...
    back = plan_sweep(1, 0, np.array([60.0, 0.0, 0.0, 0.95 * LIMIT]), 100, n, LIMIT)
    assert abs(back.low_speed_rad_s) > 60.0
    # ... but two that only opposite motions would bring back leave no interval: the
    # faulty wheel is held where it is
    held = plan_sweep(1, 0, np.array([60.0, 0.95 * LIMIT, 0.0, -0.95 * LIMIT]), 100, n, LIMIT)
    assert held.low_speed_rad_s == held.high_speed_rad_s == 60.0


def test_the_switch_takes_the_room_measured_there():
    n = null_vector(CASE.wheels.axes)
    start = np.array([60.0, -60.0, 60.0, -60.0])
    plan = plan_sweep(1, 10, start, 100, n, LIMIT)
    targets = sweep_targets(plan, 100)
    # the run: the wheels as planned up to the switch, where wheel 2 has drifted to -300
    measured = np.tile(start, (100, 1))
    measured[plan.switch_step :, 1] = -300.0
    new, step = replanned_targets(plan, targets, measured, n, LIMIT, plan.start_step)
    assert step == plan.switch_step
    np.testing.assert_array_equal(new[:step], targets[:step])  # nothing before it changes
    high = speed_room(1, measured[step], n, LIMIT)[1]
    assert (new[step:] == high).all() and abs(high) < abs(plan.high_speed_rad_s)
    # once taken, the same run asks for nothing more
    assert replanned_targets(plan, new, measured, n, LIMIT, step + 1) is None


def test_a_wheel_near_its_limit_brings_the_targets_into_the_room():
    n = null_vector(CASE.wheels.axes)
    start = np.array([60.0, -60.0, 60.0, -60.0])
    plan = plan_sweep(1, 10, start, 100, n, LIMIT)
    targets = sweep_targets(plan, 100)
    measured = np.tile(start, (100, 1))
    # the switch as planned; then wheel 4 crosses the guard at step 70
    measured[plan.switch_step :, 0] = plan.high_speed_rad_s
    measured[70:, 3] = -(GUARD * LIMIT + 1.0)
    measured[: plan.switch_step] = start
    high = speed_room(1, measured[plan.switch_step], n, LIMIT)[1]
    targets[plan.switch_step :] = high  # the switch re-planned already
    new, step = replanned_targets(plan, targets, measured, n, LIMIT, plan.switch_step + 1)
    assert step == 70
    np.testing.assert_array_equal(new[:70], targets[:70])
    low, high = speed_room(1, measured[70], n, LIMIT)
    assert np.all((np.abs(new[70:]) >= abs(low) - 1e-12) & (np.abs(new[70:]) <= abs(high)))
    assert abs(new[70]) < abs(targets[70])  # the faulty wheel slows: wheel 4 comes back
    # only an upward crossing re-plans: the same run from step 71 on asks for nothing
    assert replanned_targets(plan, new, measured, n, LIMIT, 71) is None


@pytest.mark.parametrize(
    ("args", "match"),
    [
        ((0, 10, np.full(4, 50.0), 100), "wheel must be 1-4"),
        ((5, 10, np.full(4, 50.0), 100), "wheel must be 1-4"),
        ((1, 100, np.full(4, 50.0), 100), r"start_step must be in \[0, 100\)"),
        ((1, -1, np.full(4, 50.0), 100), "start_step"),
        ((1, 10, np.full(3, 50.0), 100), r"shape \(4,\)"),
    ],
)
def test_a_bad_plan_is_refused(args, match):
    n = null_vector(CASE.wheels.axes)
    with pytest.raises(ValueError, match=match):
        plan_sweep(*args, n, LIMIT)


def _wheel_data(rng, m_c, m_v, plan, n):
    """One wheel under the sweep, step by step by (3.10)-(3.12), with the case's noises.

    The motor command holds the target speed by the measured speed, as the kernel's
    null-space lag does; the torque noise and the tachometer noise are drawn.
    """
    w, dt = CASE.wheels, CASE.simulation.dt_s
    j_w = w.inertia_kg_m2
    sd_tau, sd_t = w.torque_noise_Nm, CASE.sensors.tachometer_noise_rad_s
    omega = np.empty(n)
    meas = np.empty(n)
    u = np.empty(n)
    omega[0] = 45.0
    for k in range(n):
        meas[k] = omega[k] + sd_t * rng.standard_normal()
        if k < plan.start_step:
            target = 45.0
        elif k < plan.switch_step:
            target = plan.low_speed_rad_s
        else:
            target = plan.high_speed_rad_s
        u[k] = np.clip(j_w * (target - meas[k]) / 10.0, -0.1, 0.1)
        t_f = friction_torque(
            omega[k], w.coulomb_friction_Nm, w.viscous_friction_Nm, w.viscous_exponent, m_c, m_v
        )
        if k + 1 < n:
            omega[k + 1] = omega[k] + (u[k] + t_f + sd_tau * rng.standard_normal()) * dt / j_w
    return meas, u


def test_the_balance_fit_finds_both_factors_within_their_sigma():
    """z-scores of m̂_c and m̂_v over draws of (3.11)'s data: mean 0, spread 1."""
    rng = np.random.default_rng(20261218)
    n, start, switch = 20000, 500, 10250
    plan = plan_sweep(
        1, start, np.array([45.0, -45, 45, -45]), n, null_vector(CASE.wheels.axes), LIMIT
    )
    assert plan.switch_step == switch
    z_c, z_v = [], []
    for _ in range(60):
        m_c, m_v = rng.uniform(1.0, 9.0), rng.uniform(1.0, 20.0)
        meas, u = _wheel_data(rng, m_c, m_v, plan, n)
        found = size_friction(plan, meas, u, CASE)
        assert found.n_segments == (n - start) // round(SEGMENT_S / CASE.simulation.dt_s)
        z_c.append((found.coulomb - m_c) / found.coulomb_sigma)
        z_v.append((found.viscous - m_v) / found.viscous_sigma)
    for z in (np.array(z_c), np.array(z_v)):
        assert abs(z.mean()) < 3.0 / np.sqrt(len(z))
        assert 0.75 < z.std(ddof=1) < 1.3
        assert stats.kstest(z, "norm").pvalue > 0.01
    # and the information is what the sweep was designed for: σ(m_v) well under the
    # 10 % of a mid-range m_v
    assert found.viscous_sigma < 0.5


def test_the_segments_are_the_balance_of_their_steps():
    """balance_segments against the balance written out for one segment."""
    rng = np.random.default_rng(5)
    meas = 50.0 + rng.standard_normal(40)
    u = 0.01 * rng.standard_normal(40)
    seg = balance_segments(meas, u, 7, 10, CASE)
    assert seg.shape == (3, 3)  # 33 steps from the start: three whole segments
    w, dt = CASE.wheels, CASE.simulation.dt_s
    k = np.arange(17, 27)  # the second segment
    level = [w.inertia_kg_m2 * meas[i] - u[7:i].sum() * dt for i in k]
    coulomb = [-w.coulomb_friction_Nm * np.tanh(meas[7:i]).sum() * dt for i in k]
    viscous = [-w.viscous_friction_Nm * (np.abs(meas[7:i]) ** 0.5).sum() * dt for i in k]
    np.testing.assert_allclose(seg[1], [np.mean(level), np.mean(coulomb), np.mean(viscous)])


@pytest.fixture(scope="module")
def swept():
    fault = aocs.Fault(
        "rw_friction", 2, coulomb_magnitude=4.0, viscous_magnitude=6.0, t_f_s=2500.0
    )
    return fault, simulate_friction_sweep(fault, seed=11)


def test_the_sweep_sizes_the_viscous_factor_in_the_loop(swept):
    fault, r = swept
    assert r.without.outcome()["isolated_as"] == "rw2_friction"
    s = r.sweep
    assert s.wheel == 2
    assert abs(s.viscous - 6.0) < 4.0 * s.viscous_sigma
    assert s.viscous_sigma < 0.1 * 6.0
    assert abs(s.coulomb - 4.0) < 4.0 * s.coulomb_sigma
    # the passive window could not: its σ(m_v) is the prior's
    assert r.diagnosis.viscous_sigma > 10.0 * s.viscous_sigma


def test_the_sweep_acts_only_after_the_isolation_and_leaves_the_body_alone(swept):
    fault, r = swept
    s = r.sweep
    assert s.start_step * CASE.simulation.dt_s > r.without.outcome()["first_alarm_s"]
    # the same draws: identical up to the sweep's start (the traced rows before it)
    before = r.without.t_s < s.start_step * CASE.simulation.dt_s
    rows = np.flatnonzero(before) * r.without.record_every
    np.testing.assert_array_equal(
        r.swept.traces.wheel_speed_meas[rows], r.without.traces.wheel_speed_meas[before]
    )
    # the wheels reached both speeds, and none its limit
    tr = r.swept.traces.wheel_speed[:, 1]
    assert abs(tr[s.switch_step - 1] - s.low_speed_rad_s) < 5.0
    assert abs(tr[-1] - s.high_speed_rad_s) < 5.0
    assert r.wheel_speed_with_rad_s < CASE.wheels.speed_limit_rad_s
    # nominal axes: no body torque, so the pointing after the start is as without
    assert r.pointing_rms_with_arcsec == pytest.approx(r.pointing_rms_without_arcsec, rel=0.02)


def test_no_sweep_without_a_friction_isolation():
    fault = aocs.Fault("rw_tachometer", 3, magnitude=1.3, t_f_s=3000.0)
    r = simulate_friction_sweep(fault, seed=4)
    assert r.without.outcome()["isolated_as"] == "rw3_tachometer"
    assert r.sweep is None and r.swept is None
    assert np.isnan(r.pointing_rms_with_arcsec)


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"fdi": False}, "fdi must name an FDI system"),
        ({"fdi": "nope"}, "fdi"),
        ({"uncertain": "yes"}, "uncertain"),
        ({"seed": -1}, "seed"),
    ],
)
def test_bad_arguments_are_refused(kwargs, match):
    fault = aocs.Fault("rw_friction", 1, coulomb_magnitude=2.0, viscous_magnitude=3.0, t_f_s=100.0)
    with pytest.raises(ValueError, match=match):
        simulate_friction_sweep(fault, **kwargs)


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"n_runs": 0}, "n_runs"),
        ({"n_runs": 2, "seed": -3}, "seed"),
        ({"n_runs": 2, "workers": 0}, "workers"),
        ({"n_runs": 2, "fdi": False}, "fdi must name an FDI system"),
    ],
)
def test_bad_campaign_arguments_are_refused_before_any_run(kwargs, match):
    with pytest.raises(ValueError, match=match):
        friction_sweep_draws(**kwargs)


def test_the_summary_counts_only_runs_isolated_to_the_right_wheel():
    """bias, RMS and coverage against the closed forms on a hand-made table."""
    rows = {
        "status": ["ok", "ok", "ok", "failed"],
        "component": [1, 2, 3, 4],
        "isolated_as": ["rw1_friction", "rw2_friction", "thrusters", None],
        "coulomb_magnitude": [2.0, 4.0, 3.0, 5.0],
        "viscous_magnitude": [10.0, 5.0, 7.0, 9.0],
        "passive_coulomb": [2.2, 3.6, 1.0, np.nan],
        "passive_coulomb_sigma": [0.1, 0.1, 0.1, np.nan],
        "passive_viscous": [10.5, 10.5, 10.5, np.nan],
        "passive_viscous_sigma": [5.0, 5.0, 5.0, np.nan],
        "sweep_coulomb": [2.02, 3.96, np.nan, np.nan],
        "sweep_coulomb_sigma": [0.01, 0.01, np.nan, np.nan],
        "sweep_viscous": [11.0, 5.5, np.nan, np.nan],
        "sweep_viscous_sigma": [0.2, 0.3, np.nan, np.nan],
        "pointing_without_arcsec": [1.0, 2.0, 3.0, np.nan],
        "pointing_with_arcsec": [1.1, 12.0, np.nan, np.nan],
        "wheel_speed_without_rad_s": [100.0, 120.0, 90.0, np.nan],
        "wheel_speed_with_rad_s": [450.0, 470.0, np.nan, np.nan],
        "wheel_command_with_Nm": [0.2, 0.15, np.nan, np.nan],
    }
    out = friction_sweep_summary(pd.DataFrame(rows))
    v = out.loc[("sweep", "viscous")]
    assert v["n_sized"] == 2
    assert v["magnitude_bias_pct"] == pytest.approx(10.0)  # +10 % and +10 %
    assert v["magnitude_rms_pct"] == pytest.approx(10.0)
    assert v["coverage_pct"] == pytest.approx(50.0)  # 1.0 > 1.96 × 0.2; 0.5 < 1.96 × 0.3
    c = out.loc[("passive", "coulomb")]
    assert c["magnitude_rms_pct"] == pytest.approx(10.0)  # +10 %, -10 %
    cost = out.loc[("sweep", "cost")]
    assert cost["pointing_within_goal_pct"] == pytest.approx(50.0)
    assert cost["wheel_speed_max_rad_s"] == 470.0
    assert cost["wheel_speed_without_max_rad_s"] == 120.0
    with pytest.raises(ValueError, match="level"):
        friction_sweep_summary(pd.DataFrame(rows), level=1.5)
