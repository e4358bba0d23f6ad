"""Thruster equipment model (3.7-3.9) and thruster faults (3.21)."""

import numpy as np
import pytest

import aocs
from aocs.core import thrusters as th


def test_delivered_force_and_torque_equal_direct_sum():
    case = aocs.load_case()
    t = case.thrusters
    rng = np.random.default_rng(3)
    for _ in range(100):
        u = rng.uniform(0, 1, 12) * (rng.uniform(size=12) > 0.4)
        eta = rng.normal(0, 5e-3, 12)
        force, torque, mags = th.delivered_force_torque(
            u, t.max_thrust_N, eta, t.force_directions, t.positions_m
        )
        b = t.force_directions * ((t.max_thrust_N + eta) * u)[:, None]  # (3.8)
        np.testing.assert_allclose(force, b.sum(axis=0), atol=1e-15)
        np.testing.assert_allclose(torque, np.cross(t.positions_m, b).sum(axis=0), atol=1e-15)
        np.testing.assert_allclose(mags, (t.max_thrust_N + eta) * u, atol=1e-16)


U = np.array([0.0, 0.3, 1.0, 0.05, 0, 0, 0.7, 0, 0, 0, 0, 0.2])


@pytest.mark.parametrize(
    ("kind", "component", "m", "expected_faulty"),
    [
        (th.FAULT_LEAKAGE, 0, 0.216, 0.216),  # closed valve leaks m
        (th.FAULT_LEAKAGE, 3, 0.216, 0.216),  # opening below m: max(m, u)
        (th.FAULT_LEAKAGE, 1, 0.216, 0.3),  # opening above m: unchanged
        (th.FAULT_STUCK_OPEN, 4, 0.0, 1.0),
        (th.FAULT_STUCK_CLOSED, 2, 0.0, 0.0),
    ],
)
def test_single_thruster_faults_change_only_their_thruster(kind, component, m, expected_faulty):
    out = th.faulty_openings(U, kind, component, m, True)
    assert out[component] == expected_faulty
    others = np.arange(12) != component
    np.testing.assert_array_equal(out[others], U[others])
    np.testing.assert_array_equal(th.faulty_openings(U, kind, component, m, False), U)


def test_loss_of_effectiveness_scales_every_thruster():
    out = th.faulty_openings(U, th.FAULT_LOE, 0, 0.105, True)
    np.testing.assert_allclose(out, (1 - 0.105) * U)


@pytest.mark.parametrize("kind", [th.FAULT_NONE, th.FAULT_RW_FRICTION, th.FAULT_RW_TACHOMETER])
def test_other_faults_leave_openings(kind):
    np.testing.assert_array_equal(th.faulty_openings(U, kind, 1, 2.0, True), U)
