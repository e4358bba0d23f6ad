"""Quaternion, Gibbs and Euler algebra against scipy.spatial.transform.Rotation."""

import math

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from aocs.core import quaternion as qm


@pytest.fixture(scope="module")
def quats():
    return Rotation.random(200, random_state=np.random.default_rng(7)).as_quat()


def same_rotation(q, p, tol=1e-12):
    return min(np.max(np.abs(q - p)), np.max(np.abs(q + p))) < tol


def test_attitude_matrix_is_transpose_of_scipy_active_matrix(quats):
    for q in quats:
        np.testing.assert_allclose(
            qm.attitude_matrix(q), Rotation.from_quat(q).as_matrix().T, atol=1e-14
        )


def test_product_composes_attitude_matrices_in_natural_order(quats):
    for q, p in zip(quats[:-1], quats[1:], strict=True):
        qp = qm.quat_multiply(q, p)
        np.testing.assert_allclose(
            qm.attitude_matrix(qp), qm.attitude_matrix(q) @ qm.attitude_matrix(p), atol=1e-14
        )
        expected = (Rotation.from_quat(p) * Rotation.from_quat(q)).as_quat()
        assert same_rotation(qp, expected)


def test_conjugate_is_inverse(quats):
    for q in quats:
        e = qm.quat_multiply(q, qm.quat_conjugate(q))
        np.testing.assert_allclose(e, [0, 0, 0, 1], atol=1e-15)
        assert same_rotation(qm.quat_conjugate(q), Rotation.from_quat(q).inv().as_quat())


def test_euler_xyz_matches_scipy_intrinsic_xyz(quats):
    for q in quats:
        np.testing.assert_allclose(
            qm.quat_to_euler_xyz(q), Rotation.from_quat(q).as_euler("XYZ"), atol=1e-12
        )
        back = qm.euler_xyz_to_quat(qm.quat_to_euler_xyz(q))
        assert same_rotation(back, q)
        angles = Rotation.from_quat(q).as_euler("XYZ")
        assert same_rotation(
            qm.euler_xyz_to_quat(angles), Rotation.from_euler("XYZ", angles).as_quat()
        )
    batch = qm.quats_to_euler_xyz(quats)
    np.testing.assert_allclose(batch, Rotation.from_quat(quats).as_euler("XYZ"), atol=1e-12)


def test_gibbs_round_trip_and_rotation_angle():
    rng = np.random.default_rng(3)
    for _ in range(100):
        g = rng.normal(size=3) * 0.3
        q = qm.gibbs_to_quat(g)
        assert abs(np.linalg.norm(q) - 1) < 1e-15
        np.testing.assert_allclose(qm.quat_to_gibbs(q), g, rtol=1e-14)
        # |g| = tan(theta / 2) about g's direction (2.2-2.3)
        rv = Rotation.from_quat(q).as_rotvec()
        np.testing.assert_allclose(rv, 2 * np.arctan(np.linalg.norm(g)) * g / np.linalg.norm(g))


def test_kinematics_matrix_and_derivative_agree():
    rng = np.random.default_rng(4)
    for _ in range(50):
        q = qm.quat_normalize(rng.normal(size=4))
        w = rng.normal(size=3)
        np.testing.assert_allclose(
            qm.quat_derivative(q, w), 0.5 * qm.omega_matrix(w) @ q, atol=1e-15
        )
        # W(w) q = [w, 0] ⊗ q: the body rate acts on the left (body side)
        np.testing.assert_allclose(
            qm.omega_matrix(w) @ q, qm.quat_multiply(np.append(w, 0.0), q), atol=1e-15
        )


def test_kinematics_turn_body_about_its_own_axis():
    """A small step of q̇ = ½ W(ω) q turns the body right-handed about body ω."""
    q0 = Rotation.random(random_state=np.random.default_rng(5)).as_quat()
    w = np.array([0.0, 1e-3, 0.0])
    dt = 1e-3
    q1 = qm.quat_normalize(q0 + dt * qm.quat_derivative(q0, w))
    # body-axis rotation of the frame: scipy active convention puts it on the right
    expected = (Rotation.from_quat(q0) * Rotation.from_rotvec(w * dt)).as_quat()
    assert same_rotation(q1, expected, tol=1e-11)


def test_axis_angle_and_rodrigues_match_scipy():
    rng = np.random.default_rng(6)
    for _ in range(50):
        axis = rng.normal(size=3)
        axis /= np.linalg.norm(axis)
        angle = rng.uniform(-3, 3)
        v = rng.normal(size=3)
        r = Rotation.from_rotvec(axis * angle)
        np.testing.assert_allclose(qm.rotate_about_axis(v, axis, angle), r.apply(v), atol=1e-14)
        assert same_rotation(qm.axis_angle_quat(axis, angle), r.as_quat())


def test_error_angles_are_body_frame_rotation_from_reference():
    rng = np.random.default_rng(8)
    q_ref = Rotation.random(random_state=rng).as_quat()
    small = np.array([2e-5, -3e-5, 1e-5])
    # the actual body frame is the reference turned by `small` about its own axes
    q = (Rotation.from_quat(q_ref) * Rotation.from_rotvec(small)).as_quat()
    err = qm.attitude_error_angles(q, q_ref)
    np.testing.assert_allclose(err, Rotation.from_rotvec(small).as_euler("XYZ"), atol=1e-16)
    np.testing.assert_allclose(err, small, atol=1e-9)  # small angles: Euler ≈ rotation vector


@pytest.mark.parametrize(
    ("x", "expected"),
    [
        (0.0, 0.0),
        (math.pi, math.pi),
        (-math.pi, math.pi),
        (3 * math.pi / 2, -math.pi / 2),
        (-7.0, -7.0 + 2 * math.pi),
        (1e-3, 1e-3),
    ],
)
def test_wrap_angle(x, expected):
    assert qm.wrap_angle(x) == pytest.approx(expected, abs=1e-15)
    assert -math.pi < qm.wrap_angle(x) <= math.pi


def test_normalize_into_overwrites_in_place_with_scalar_part_non_negative(quats):
    rng = np.random.default_rng(3)
    for q in quats[:50]:
        scaled = q * rng.uniform(0.1, 10.0) * rng.choice([-1.0, 1.0])
        out = scaled.copy()
        qm.quat_normalize_into(out, out)  # the kernel's use: out is q
        assert out[3] >= 0.0
        assert math.isclose(np.linalg.norm(out), 1.0, rel_tol=1e-15, abs_tol=1e-15)
        assert same_rotation(out, Rotation.from_quat(scaled).as_quat())
