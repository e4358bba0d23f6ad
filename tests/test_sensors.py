"""Sensor models (3.14-3.16, 3.22): geometry exact, noise statistics as specified."""

import numpy as np
from scipy.spatial.transform import Rotation

from aocs.core.quaternion import attitude_error_angles, axis_angle_quat
from aocs.core.sensors import rate_unit, star_tracker, tachometers


def test_star_tracker_noise_is_body_frame_small_angles_with_given_sigma():
    rng = np.random.default_rng(0)
    q = Rotation.random(random_state=rng).as_quat()
    sigma = np.array([3.4e-6, 3.4e-6, 9.2e-6])
    ident = np.array([0, 0, 0, 1.0])
    n = 20_000
    errs = np.array(
        [attitude_error_angles(star_tracker(q, ident, rng.normal(0, sigma)), q) for _ in range(n)]
    )
    # 3 % is ~ 4 standard errors of a sample std over 20 000 draws
    np.testing.assert_allclose(errs.std(axis=0), sigma, rtol=0.03)
    assert np.all(np.abs(errs.mean(axis=0)) < 4 * sigma / np.sqrt(n))


def test_star_tracker_misalignment_rotates_about_body_axes():
    rng = np.random.default_rng(1)
    q = Rotation.random(random_state=rng).as_quat()
    axis = np.array([0.0, 0.6, 0.8])
    angle = np.radians(0.01)
    qm = star_tracker(q, axis_angle_quat(axis, angle), np.zeros(3))
    expected = Rotation.from_quat(q) * Rotation.from_rotvec(axis * angle)
    assert (Rotation.from_quat(qm) * expected.inv()).magnitude() < 1e-15


def test_rate_unit_misalignment_and_noise():
    w = np.array([1e-3, -2e-3, 5e-4])
    axis = np.array([1.0, 0, 0])
    angle = np.radians(0.01)
    out = rate_unit(w, axis, angle, np.zeros(3))
    np.testing.assert_allclose(out, Rotation.from_rotvec(axis * angle).apply(w), atol=1e-18)
    noise = np.array([1e-8, 2e-8, -3e-8])
    np.testing.assert_array_equal(rate_unit(w, axis, 0.0, noise), w + noise)


def test_tachometer_scale_acts_on_its_wheel_only():
    speeds = np.array([50.0, -50.0, 50.0, -50.0])
    scale = np.array([2.743, 1.0, 1.0, 1.0])
    out = tachometers(speeds, scale, np.zeros(4))
    np.testing.assert_array_equal(out, [2.743 * 50.0, -50.0, 50.0, -50.0])
