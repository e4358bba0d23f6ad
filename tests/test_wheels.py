"""Reaction-wheel friction (3.11, 3.23) and commanding (5.2, 4.1.7)."""

import math
from decimal import Decimal, localcontext

import numpy as np
import pytest

import aocs
from aocs.core.wheels import command_wheels, friction_torque, viscous_power
from aocs.simulation import friction_compensation_limit

#: the study case's compensation bound [b_c, b_v] (worst friction fault of Table 5.3)
BOUND = friction_compensation_limit(aocs.load_case())


@pytest.mark.parametrize("speed", [-300.0, -50.0, -0.3, 0.0, 1e-4, 2.0, 50.0, 629.6])
@pytest.mark.parametrize(("m_c", "m_v"), [(1.0, 1.0), (2.95, 14.6)])
def test_friction_closed_form(speed, m_c, m_v):
    zc, zv, p = 5e-3, 1e-5, 0.5
    expected = -m_c * zc * math.tanh(speed) - m_v * zv * np.sign(speed) * abs(speed) ** p
    assert friction_torque(speed, zc, zv, p, m_c, m_v) == pytest.approx(expected, rel=1e-15)


def test_viscous_power_is_the_correctly_rounded_root_and_pow_otherwise():
    """|ω|^0.5 as sqrt: the correctly rounded root (a 50-digit decimal one), within one ulp
    of libm's pow; any other exponent is pow itself."""
    rng = np.random.default_rng(20261224)
    speeds = np.concatenate(
        [[0.0, 1e-300, 5e-324, 1.0, 629.6, math.inf], rng.uniform(0, 700, 2000)]
    )
    for w in speeds:
        root = viscous_power(float(w), 0.5)
        if math.isfinite(w):
            with localcontext() as ctx:
                ctx.prec = 50
                assert root == float(Decimal(float(w)).sqrt())
            assert abs(root - w**0.5) <= np.spacing(root)
        else:
            assert root == math.inf
        for p in (1.0, 0.25, 1.5):
            assert viscous_power(float(w), p) == w**p


def test_friction_opposes_rotation_and_coulomb_dominates_at_bias_speed():
    case = aocs.load_case()
    w = case.wheels
    for speed in (-50.0, 50.0):
        tf = friction_torque(
            speed, w.coulomb_friction_Nm, w.viscous_friction_Nm, w.viscous_exponent, 1.0, 1.0
        )
        assert tf * speed < 0
        viscous = w.viscous_friction_Nm * abs(speed) ** w.viscous_exponent
        assert abs(tf) > 10 * viscous


def test_pyramid_axes():
    m = aocs.load_case().wheels.axes
    a = math.radians(15)
    np.testing.assert_allclose(np.linalg.norm(m, axis=0), 1.0)
    np.testing.assert_allclose(m[2], math.sin(a))
    # [1, -1, 1, -1] spans the null space: the 50 rad/s bias carries no momentum
    np.testing.assert_allclose(m @ [1, -1, 1, -1], 0, atol=1e-15)


def test_commanding_realises_body_torque_with_minimum_norm_and_compensation():
    m = aocs.load_case().wheels.axes
    alloc = np.linalg.pinv(m)
    rng = np.random.default_rng(1)
    for _ in range(50):
        t_cmd = rng.normal(0, 0.02, 3)
        t_f = rng.normal(0, 5e-3, 4)
        u = command_wheels(
            t_cmd, alloc, t_f, np.full(4, 50.0), 0.2, 629.6, BOUND, 0.5, np.zeros(4)
        )
        c = u + t_f  # (3.10) without noise, perfect friction estimate
        np.testing.assert_allclose(-m @ c, t_cmd, atol=1e-15)  # reaction on the body
        assert abs(c @ [1, -1, 1, -1]) < 1e-15  # minimum norm: no null-space component


def test_commanding_saturates_and_respects_speed_limit():
    m = aocs.load_case().wheels.axes
    alloc = np.linalg.pinv(m)
    u = command_wheels(
        np.array([5.0, 0, 0]), alloc, np.zeros(4), np.zeros(4), 0.2, 629.6, BOUND, 0.5, np.zeros(4)
    )
    assert np.max(np.abs(u)) == pytest.approx(0.2)
    # wheel 1 at its limit is not driven further; the others still are
    speeds = np.array([629.6, 0, 0, 0])
    c_des = -alloc @ np.array([-1e-2, 0, 0])
    assert c_des[0] > 0
    u = command_wheels(
        np.array([-1e-2, 0, 0]), alloc, np.zeros(4), speeds, 0.2, 629.6, BOUND, 0.5, np.zeros(4)
    )
    assert u[0] == 0.0 and u[2] == pytest.approx(c_des[2])


def test_compensation_bound_is_the_worst_friction_fault():
    # (3.23) with m_c = 9, m_v = 20 (Table 5.3) is the largest friction the case allows;
    # the bound equals it where tanh(ω) = 1 and covers it near zero speed
    w = aocs.load_case().wheels
    np.testing.assert_allclose(BOUND, [9 * 5e-3, 20 * 1e-5])
    for speed in (0.5, 50.0, 629.6):
        worst = -friction_torque(
            speed, w.coulomb_friction_Nm, w.viscous_friction_Nm, w.viscous_exponent, 9.0, 20.0
        )
        bound = BOUND[0] + BOUND[1] * speed**w.viscous_exponent
        assert worst <= bound
        if speed > 20:
            assert worst == pytest.approx(bound, rel=1e-12)


def test_compensation_beyond_physical_friction_is_cut_to_the_bound():
    alloc = np.linalg.pinv(aocs.load_case().wheels.axes)
    speeds = np.array([300.0, -300.0, 50.0, -50.0])
    bound = BOUND[0] + BOUND[1] * np.abs(speeds) ** 0.5
    # an "estimate" of 0.9 N m absorbing a body torque, either sign
    t_f = np.array([-0.9, 0.9, 0.9, -0.9])
    u = command_wheels(np.zeros(3), alloc, t_f, speeds, 0.2, 629.6, BOUND, 0.5, np.zeros(4))
    np.testing.assert_allclose(u, -np.sign(t_f) * bound, rtol=1e-15)
    # within the bound the estimate is compensated as it is
    small = np.array([-4e-3, 4e-3, -5e-3, 5e-3])
    u = command_wheels(np.zeros(3), alloc, small, speeds, 0.2, 629.6, BOUND, 0.5, np.zeros(4))
    np.testing.assert_array_equal(u, -small)


@pytest.mark.parametrize("sign", [1.0, -1.0])
def test_wheel_at_speed_limit_gets_no_torque_along_its_rotation(sign):
    # compensation included: a friction estimate opposing the rotation would ask for a
    # torque along it, which the limit must refuse; torque against the rotation is allowed
    alloc = np.linalg.pinv(aocs.load_case().wheels.axes)
    speeds = sign * np.array([629.6, 700.0, 629.5, 100.0])
    t_f = -sign * np.full(4, 0.03)
    u = command_wheels(np.zeros(3), alloc, t_f, speeds, 0.2, 629.6, BOUND, 0.5, np.zeros(4))
    assert u[0] == 0.0 and u[1] == 0.0
    assert u[2] == pytest.approx(sign * 0.03) and u[3] == pytest.approx(sign * 0.03)
    braking = command_wheels(np.zeros(3), alloc, -t_f, speeds, 0.2, 629.6, BOUND, 0.5, np.zeros(4))
    np.testing.assert_allclose(braking, -sign * 0.03)
