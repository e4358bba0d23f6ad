"""Rigid-body dynamics and RK4: conservation laws and analytic solutions."""

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

import aocs
from aocs.core.dynamics import inertial_momentum, rk4_step, state_derivative

DT = 0.1
N = 90_000  # 9000 s


def no_friction():
    return np.zeros(3), np.ones((4, 2))


def test_total_inertial_momentum_conserved_with_wheels_exchanging_momentum():
    """No external torque: body + wheels keep their inertial momentum (3.17, 3.18)."""
    case = aocs.load_case()
    j = np.array(case.spacecraft.inertia_kg_m2)
    j_inv = np.linalg.inv(j)
    axes = np.array(case.wheels.axes)
    jw = case.wheels.inertia_kg_m2
    friction = np.array([5e-3, 1e-5, 0.5])
    factors = np.ones((4, 2))
    rng = np.random.default_rng(11)
    x = np.concatenate(
        [Rotation.random(random_state=rng).as_quat(), [1e-3, -2e-3, 1.5e-3], [50, -40, 60, -30]]
    )
    h0 = inertial_momentum(x, j, axes, jw)
    zero = np.zeros(3)
    worst = 0.0
    # motor torques that change every step, with friction and torque noise acting too
    commands = 0.02 * np.sin(np.outer(np.arange(N) * DT, [1e-2, 2e-2, 3e-2, 4e-2]))
    noise = rng.normal(0, 3e-3, (N, 4))
    for k in range(N):
        x = rk4_step(x, DT, zero, commands[k], noise[k], j, j_inv, axes, jw, friction, factors)
        if k % 1000 == 999:
            worst = max(worst, np.linalg.norm(inertial_momentum(x, j, axes, jw) - h0))
    rel = worst / np.linalg.norm(h0)
    print(f"max relative drift of inertial momentum over 9000 s: {rel:.2e}")
    assert rel < 1e-9
    # the wheels did exchange momentum with the body
    assert np.ptp(x[7:]) > 0 and abs(x[7] - 50) > 1


def test_torque_free_constant_rate_matches_analytic_rotation():
    """Constant ω (isotropic body, no wheels) over 9000 s vs the closed-form rotation."""
    j = np.eye(3) * 1000.0
    axes = np.zeros((3, 4))
    friction, factors = no_friction()
    w = np.array([0.01, -0.02, 0.015])
    q0 = Rotation.random(random_state=np.random.default_rng(2)).as_quat()
    x = np.concatenate([q0, w, np.zeros(4)])
    zero3, zero4 = np.zeros(3), np.zeros(4)
    worst_norm = 0.0
    for _ in range(N):
        x = rk4_step(x, DT, zero3, zero4, zero4, j, j, axes, 0.1, friction, factors)
        worst_norm = max(worst_norm, abs(np.linalg.norm(x[:4]) - 1.0))
    # the body turns about its own (constant) rate axis: right factor in scipy's convention
    truth = Rotation.from_quat(q0) * Rotation.from_rotvec(w * N * DT)
    err = (Rotation.from_quat(x[:4]) * truth.inv()).magnitude()
    print(f"attitude error after 9000 s: {err:.2e} rad, worst |‖q‖-1| {worst_norm:.1e}")
    assert err < 1e-9
    assert worst_norm < 1e-12
    np.testing.assert_array_equal(x[4:7], w)


def test_axisymmetric_torque_free_precession_matches_closed_form():
    """Euler's equations for J = diag(I, I, I3): ω_xy rotates at λ = (I3 - I) ω_z / I."""
    i_t, i_3 = 1000.0, 400.0
    j = np.diag([i_t, i_t, i_3])
    j_inv = np.linalg.inv(j)
    axes = np.zeros((3, 4))
    friction, factors = no_friction()
    a, c = 2e-3, 5e-3
    x = np.concatenate([[0, 0, 0, 1.0], [a, 0, c], np.zeros(4)])
    zero3, zero4 = np.zeros(3), np.zeros(4)
    for _ in range(N):
        x = rk4_step(x, DT, zero3, zero4, zero4, j, j_inv, axes, 0.1, friction, factors)
    lam = (i_3 - i_t) * c / i_t
    t = N * DT
    expected = np.array([a * np.cos(lam * t), a * np.sin(lam * t), c])
    np.testing.assert_allclose(x[4:7], expected, rtol=0, atol=1e-9 * a)


def test_wheel_torque_accelerates_wheel_and_reacts_on_body():
    """(3.10), (3.12), (3.13): one step from rest with a constant motor torque."""
    case = aocs.load_case()
    j = np.diag([100.0, 200.0, 300.0])
    axes = np.array(case.wheels.axes)
    jw = 0.108
    friction, factors = no_friction()
    u = np.array([0.1, 0.0, 0.0, 0.0])
    x = np.concatenate([[0, 0, 0, 1.0], np.zeros(3), np.zeros(4)])
    dx = np.empty(11)
    state_derivative(
        x, np.zeros(3), u, np.zeros(4), j, np.linalg.inv(j), axes, jw, friction, factors, dx
    )
    np.testing.assert_allclose(dx[:4], 0.0)
    assert dx[7] == pytest.approx(0.1 / jw)
    np.testing.assert_allclose(dx[4:7], -np.linalg.inv(j) @ axes[:, 0] * 0.1, rtol=1e-14)


def test_external_torque_integrates_to_rate_and_angle():
    """Constant torque on a body at rest: ω = T t / J and θ = ½ T t² / J about one axis."""
    j = np.diag([100.0, 200.0, 300.0])
    axes = np.zeros((3, 4))
    friction, factors = no_friction()
    torque = np.array([0.0, 1e-3, 0.0])
    x = np.concatenate([[0, 0, 0, 1.0], np.zeros(3), np.zeros(4)])
    zero4 = np.zeros(4)
    steps = 1000
    for _ in range(steps):
        x = rk4_step(
            x, DT, torque, zero4, zero4, j, np.linalg.inv(j), axes, 0.1, friction, factors
        )
    t = steps * DT
    assert x[5] == pytest.approx(1e-3 * t / 200.0, rel=1e-12)
    angle = Rotation.from_quat(x[:4]).as_rotvec()
    np.testing.assert_allclose(angle, [0, 0.5 * 1e-3 * t**2 / 200.0, 0], atol=1e-12)


def test_the_in_place_step_the_loops_take_equals_the_allocating_one():
    """``rk4_step_into(x, ..., out=x)`` (the kernel's, issue 13) is ``rk4_step`` exactly.

    With friction on, a wheel fault's factors and a work array full of NaN: a stage that
    read the work array before writing it, or ``x`` after writing ``out``, would differ.
    """
    from aocs.core.dynamics import rk4_step_into

    case = aocs.load_case()
    rng = np.random.default_rng(8)
    j = np.array([[3000.0, 12.0, -8.0], [12.0, 3500.0, 5.0], [-8.0, 5.0, 2500.0]])
    axes = np.array(case.wheels.axes)
    friction = np.array([0.005, 2e-5, 1.2])
    factors = np.array([[1.0, 1.0], [3.0, 14.0], [1.0, 1.0], [1.0, 1.0]])
    for _ in range(20):
        q = rng.normal(size=4)
        x = np.concatenate([q / np.linalg.norm(q), rng.normal(0, 0.01, 3), rng.normal(0, 200, 4)])
        args = (
            DT, rng.normal(0, 0.5, 3), rng.normal(0, 0.1, 4), rng.normal(0, 1e-4, 4), j,
            np.linalg.inv(j), axes, 0.108, friction, factors,
        )  # fmt: skip
        expected = rk4_step(x, *args)
        in_place = x.copy()
        rk4_step_into(in_place, *args, np.full((5, 11), np.nan), in_place)
        assert (in_place == expected).all()
