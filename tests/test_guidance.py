"""Tests of aocs.model.guidance and aocs.core.reference against independent truths.

Convention used for the independent truth (aocs.core.quaternion docstring):
``Rotation.from_quat(q)`` turns the inertial axes into the body axes, and
``q ⊗ p == Rotation.from_quat(p) * Rotation.from_quat(q)``. Turning the body frame by
``θ`` about its own axis ``e`` gives ``A_new = A(δ) A_old`` with ``δ = [sin(θ/2) e,
cos(θ/2)]``, i.e. ``q_new = δ ⊗ q_old``, i.e. ``R_new = R_old * Rotation.from_rotvec(θ e)``:
body-axis rotations compose on the right. ``test_body_axis_fixed_in_inertial_space``
checks this directly: during a sub-manoeuvre the turning body axis does not move in
inertial space, and the other axes turn about it by the right-hand rule.
"""

from __future__ import annotations

import dataclasses
import math
import time

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

import aocs
from aocs.core.reference import integrate_reference
from aocs.model.case import Slew
from aocs.model.guidance import GuidanceProfile, Manoeuvre, guidance_profile, plan_manoeuvres

E = np.eye(3)
AX = {"X": 0, "Y": 1, "Z": 2}


@pytest.fixture(scope="module")
def case():
    return aocs.load_case()


@pytest.fixture(scope="module")
def profile(case) -> GuidanceProfile:
    t0 = time.perf_counter()
    p = guidance_profile(case)
    t1 = time.perf_counter()
    assert guidance_profile(case) is p
    t2 = time.perf_counter()
    print(f"\nguidance_profile: first call {t1 - t0:.3f} s, cached {1e3 * (t2 - t1):.3f} ms")
    return p


def _rot(q: np.ndarray) -> Rotation:
    return Rotation.from_quat(np.asarray(q))


def test_shapes_readonly_and_cache(case, profile):
    n = case.simulation.n_steps
    assert profile.q_ref.shape == (n + 1, 4)
    assert profile.omega_ref.shape == (n + 1, 3)
    assert profile.alpha_ref.shape == (n, 3)
    assert profile.torque_ff.shape == (n, 3)
    assert profile.t_s.shape == (n + 1,)
    assert profile.t_s[-1] == pytest.approx(case.simulation.t_end_s)
    for a in (profile.q_ref, profile.omega_ref, profile.alpha_ref, profile.torque_ff):
        assert not a.flags.writeable
        with pytest.raises(ValueError):
            a[0, 0] = 1.0
    np.testing.assert_allclose(np.linalg.norm(profile.q_ref, axis=1), 1.0, atol=1e-14)
    np.testing.assert_array_equal(profile.q_ref[0], case.spacecraft.initial_quaternion)
    assert len(profile.manoeuvres) == 9
    # A changed guidance section is a different profile; an unrelated change is not.
    other = case.with_values({"guidance.torque_budget_Nm": 0.7})
    assert guidance_profile(other) is not profile
    same = case.with_values({"wheels.torque_noise_Nm": 0.0})
    assert guidance_profile(same) is profile


def test_plan_against_spec(case, profile):
    dt = case.simulation.dt_s
    j = case.spacecraft.inertia_kg_m2
    budget = case.guidance.torque_budget_Nm
    ms = profile.manoeuvres
    print("\nslew axis   angle_deg   start_s  switch_s     end_s   alpha_rad_s2  |alpha|J_aa")
    for m in ms:
        jaa = j[AX[m.axis], AX[m.axis]]
        print(
            f"{m.slew:4d} {m.axis:>4} {math.degrees(m.angle_rad):11.3f} {m.start_s:9.1f} "
            f"{m.switch_s:9.1f} {m.end_s:9.1f} {m.alpha_rad_s2:14.6e} "
            f"{abs(m.alpha_rad_s2) * jaa:12.6f}"
        )
        assert abs(m.alpha_rad_s2) * jaa <= budget
        # Independent half-duration: the smallest whole number of steps within budget.
        t_min = math.sqrt(abs(m.angle_rad) * jaa / budget)
        assert (m.half_steps - 1) * dt < t_min <= m.half_steps * dt + 1e-9
        assert m.alpha_rad_s2 * (m.half_steps * dt) ** 2 == pytest.approx(m.angle_rad, rel=1e-12)
        assert m.end_s - m.start_s == pytest.approx(2 * m.half_steps * dt)
    for slew_idx, slew in enumerate(case.guidance.slews):
        mine = [m for m in ms if m.slew == slew_idx]
        assert "".join(m.axis for m in mine) == slew.axes
        np.testing.assert_allclose([math.degrees(m.angle_rad) for m in mine], slew.angles_deg)
        assert mine[0].start_s == pytest.approx(slew.start_s)
        for a, b in zip(mine[:-1], mine[1:], strict=True):
            assert b.start_step == a.end_step  # back to back
    ends = [end for _, end in profile.slew_windows()]
    print("slew end times [s]:", [round(e, 1) for e in ends])
    for end, want in zip(ends, (2330.0, 4990.0, 7430.0), strict=True):
        assert abs(end - want) < 20.0
    obs = profile.observation_windows()
    assert len(obs) == 4
    assert obs[0] == (0.0, 600.0)
    assert obs[-1][1] == pytest.approx(case.simulation.t_end_s)
    for (_, e0), (s1, _) in zip(profile.slew_windows(), obs[1:], strict=True):
        assert s1 == e0
    # The acceleration profile: exactly one axis at a time, +alpha then -alpha.
    for m in ms:
        a = profile.alpha_ref[m.start_step : m.end_step]
        want = np.zeros_like(a)
        want[: m.half_steps, AX[m.axis]] = m.alpha_rad_s2
        want[m.half_steps :, AX[m.axis]] = -m.alpha_rad_s2
        np.testing.assert_array_equal(a, want)
    busy = np.zeros(profile.n_steps, dtype=bool)
    for m in ms:
        busy[m.start_step : m.end_step] = True
    assert np.all(profile.alpha_ref[~busy] == 0.0)


def test_slews_end_at_rest_on_target(case, profile):
    target = _rot(case.spacecraft.initial_quaternion)
    windows = profile.slew_windows()
    dt = profile.dt_s
    for slew_idx, slew in enumerate(case.guidance.slews):
        for letter, ang in zip(slew.axes, slew.angles_deg, strict=True):
            target = target * Rotation.from_rotvec(math.radians(ang) * E[AX[letter]])
        k_end = round(windows[slew_idx][1] / dt)
        rate = np.linalg.norm(profile.omega_ref[k_end])
        err = math.degrees((target.inv() * _rot(profile.q_ref[k_end])).magnitude())
        print(
            f"\nslew {slew_idx}: end {k_end * dt:.1f} s, |omega| {rate:.2e} rad/s, "
            f"attitude error {err:.3e} deg"
        )
        assert rate < 1e-6
        assert err < 0.01
        # And the attitude holds through the following observation.
        k_next = round(windows[slew_idx + 1][0] / dt) if slew_idx + 1 < len(windows) else None
        hold = profile.q_ref[k_end:k_next]
        drift = (_rot(hold[0]).inv() * _rot(hold)).magnitude().max()
        assert drift < 1e-12
    final_err = math.degrees((target.inv() * _rot(profile.q_ref[-1])).magnitude())
    print(f"final attitude error at t_end: {final_err:.3e} deg")
    assert final_err < 0.01


def test_bang_bang_closed_form(profile):
    dt = profile.dt_s
    for m in profile.manoeuvres:
        e = E[AX[m.axis]]
        h = m.half_steps
        k = np.arange(2 * h + 1)
        t = k * dt
        th = m.half_steps * dt
        a = m.alpha_rad_s2
        theta = np.where(k <= h, 0.5 * a * t**2, m.angle_rad - 0.5 * a * (2 * th - t) ** 2)
        rate = np.where(k <= h, a * t, a * (2 * th - t))
        seg_q = profile.q_ref[m.start_step : m.end_step + 1]
        rel = _rot(seg_q[0]).inv() * _rot(seg_q)
        rotvec = rel.as_rotvec()
        np.testing.assert_allclose(rotvec, theta[:, None] * e[None, :], rtol=0, atol=1e-9)
        seg_w = profile.omega_ref[m.start_step : m.end_step + 1]
        np.testing.assert_allclose(seg_w, rate[:, None] * e[None, :], rtol=0, atol=1e-12)


def test_body_axis_fixed_in_inertial_space(profile):
    """The turning body axis stays put in inertial space; the others turn right-handed."""
    for m in profile.manoeuvres[:3]:
        seg = _rot(profile.q_ref[m.start_step : m.end_step + 1])
        a = AX[m.axis]
        axis_inertial = seg.apply(E[a])  # body axis a in inertial components
        assert np.abs(axis_inertial - axis_inertial[0]).max() < 1e-12
        b = (a + 1) % 3  # e_b × e_(b+1) = e_a: right-handed about e_a
        b0, b1 = seg[0].apply(E[b]), seg[-1].apply(E[b])
        turned = math.atan2(np.dot(np.cross(b0, b1), axis_inertial[0]), np.dot(b0, b1))
        assert turned == pytest.approx(m.angle_rad, abs=1e-9)


def test_sun_exclusion(case, profile):
    ang = profile.sun_angle_deg()
    # Independent: body +Z in inertial components from scipy.
    zb = _rot(profile.q_ref[::50]).apply(E[2])
    sun = case.guidance.sun_direction_inertial / np.linalg.norm(
        case.guidance.sun_direction_inertial
    )
    ref = np.degrees(np.arccos(np.clip(zb @ sun, -1, 1)))
    np.testing.assert_allclose(ang[::50], ref, atol=1e-9)
    print(
        f"\nminimum Sun angle to body +Z: {ang.min():.3f} deg at t = "
        f"{profile.t_s[np.argmin(ang)]:.1f} s"
    )
    assert ang.min() >= case.guidance.sun_exclusion_deg
    assert ang[0] == pytest.approx(90.0)


def test_feedforward_torque(case, profile):
    j = np.asarray(case.spacecraft.inertia_kg_m2)
    dt = profile.dt_s
    for m in profile.manoeuvres:
        e = E[AX[m.axis]]
        seg = profile.torque_ff[m.start_step : m.end_step]
        # Independent gyroscopic term at the step midpoints of the closed-form rate.
        k = np.arange(2 * m.half_steps)
        tm = (k + 0.5) * dt
        th = m.half_steps * dt
        rate = np.where(k < m.half_steps, m.alpha_rad_s2 * tm, m.alpha_rad_s2 * (2 * th - tm))
        w = rate[:, None] * e[None, :]
        gyro = np.cross(w, w @ j.T)
        sign = np.where(k < m.half_steps, 1.0, -1.0)
        j_alpha = sign[:, None] * (m.alpha_rad_s2 * (j @ e))[None, :]
        np.testing.assert_allclose(seg, j_alpha + gyro, rtol=0, atol=1e-12)
        # Accelerating: J alpha up to the gyroscopic term, which is small.
        acc = seg[: m.half_steps]
        np.testing.assert_allclose(acc - gyro[: m.half_steps], j_alpha[: m.half_steps], atol=1e-12)
        assert np.abs(gyro).max() < 1e-3
        # Rest to rest: the mean over the sub-manoeuvre is only the (small) gyroscopic mean.
        mean = seg.mean(axis=0)
        np.testing.assert_allclose(mean, gyro.mean(axis=0), atol=1e-12)
        assert np.linalg.norm(mean) < 1e-3 * case.guidance.torque_budget_Nm
        # The on-axis torque is the budget-limited bang-bang torque.
        assert abs(seg[0] @ e) <= case.guidance.torque_budget_Nm + 1e-12
    busy = np.zeros(profile.n_steps, dtype=bool)
    for m in profile.manoeuvres:
        busy[m.start_step : m.end_step] = True
    assert np.abs(profile.torque_ff[~busy]).max() < 1e-15


def test_integrate_reference_kernel():
    # Constant rate about a tilted axis from a non-identity start: exact rotation.
    q0 = Rotation.from_rotvec([0.3, -0.2, 0.5]).as_quat()
    axis = np.array([1.0, 2.0, -2.0]) / 3.0
    n, dt, a = 400, 0.1, 1e-4
    alpha = np.zeros((n, 3))
    alpha[:200] = a * axis
    alpha[200:] = -a * axis
    q, w = integrate_reference(q0, alpha, dt)
    assert q.shape == (n + 1, 4) and w.shape == (n + 1, 3)
    theta = a * (200 * dt) ** 2
    want = _rot(q0) * Rotation.from_rotvec(theta * axis)
    assert (want.inv() * _rot(q[-1])).magnitude() < 1e-12
    np.testing.assert_allclose(w[-1], 0.0, atol=1e-15)
    np.testing.assert_allclose(w[200], a * 200 * dt * axis, rtol=1e-13)


def test_to_frame(profile):
    df = profile.to_frame()
    assert df.index.name == "t_s"
    assert len(df) == profile.n_steps + 1
    cols = ["q1", "q2", "q3", "q4", "omega_x_rad_s", "euler_z_rad", "torque_ff_y_Nm"]
    assert set(cols) <= set(df.columns)
    assert "sun_angle_deg" in df.columns
    k = profile.manoeuvres[4].switch_step
    np.testing.assert_allclose(
        df[["euler_x_rad", "euler_y_rad", "euler_z_rad"]].iloc[k],
        _rot(profile.q_ref[k]).as_euler("XYZ"),
        atol=1e-12,
    )
    np.testing.assert_array_equal(df["torque_ff_x_Nm"].iloc[:-1], profile.torque_ff[:, 0])
    assert np.isnan(df["torque_ff_x_Nm"].iloc[-1])
    df.iloc[0, 0] = 5.0  # a copy: the cached profile is untouched
    assert profile.q_ref[0, 0] == 0.0


def _with_slews(case, slews):
    return dataclasses.replace(case, guidance=dataclasses.replace(case.guidance, slews=slews))


def test_bad_input(case):
    s = case.guidance.slews
    bad_axis = _with_slews(case, (Slew(600.0, "YWY", (10.0, 10.0, 10.0)),))
    with pytest.raises(ValueError, match="unknown axis 'W'.*'X', 'Y', 'Z'"):
        plan_manoeuvres(bad_axis)
    with pytest.raises(ValueError, match="unknown axis"):
        guidance_profile(bad_axis)
    overlap = _with_slews(case, (s[0], dataclasses.replace(s[1], start_s=2000.0), s[2]))
    with pytest.raises(ValueError, match="must not overlap"):
        guidance_profile(overlap)
    past_end = _with_slews(case, (s[0], s[1], dataclasses.replace(s[2], start_s=8500.0)))
    with pytest.raises(ValueError, match="after the end of the run.*t_end_s"):
        guidance_profile(past_end)
    short_run = case.with_values({"simulation.t_end_s": 7000.0})
    with pytest.raises(ValueError, match="every slew must end by t_end_s"):
        guidance_profile(short_run)
    mismatch = _with_slews(case, (Slew(600.0, "YX", (10.0,)),))
    with pytest.raises(ValueError, match="one angle per axis"):
        plan_manoeuvres(mismatch)
    with pytest.raises(ValueError, match="torque_budget_Nm must be positive"):
        plan_manoeuvres(case.with_values({"guidance.torque_budget_Nm": 0.0}))
    # Touching slews (the next starts exactly when the previous ends) are allowed.
    end0 = plan_manoeuvres(case)[2].end_s
    touching = _with_slews(case, (s[0], dataclasses.replace(s[1], start_s=end0)))
    ms = plan_manoeuvres(touching)
    assert ms[3].start_step == ms[2].end_step
    assert isinstance(ms[0], Manoeuvre)
