"""Uncertain parameters of the second campaign (3.1.5, Table 5.3)."""

import math

import numpy as np
import pytest
from scipy import stats

import aocs
from aocs.model.uncertainty import draw_uncertainty, nominal_uncertainty


def test_draws_follow_the_specified_normal_distributions():
    case = aocs.load_case()
    rng = np.random.default_rng(123)
    draws = [draw_uncertainty(case, rng) for _ in range(2000)]
    deg = math.pi / 180
    u = case.uncertainty
    samples = {
        u.inertia_rel_sigma: np.concatenate([d.inertia_rel_error for d in draws]),
        u.star_tracker_misalignment_deg * deg: np.concatenate(
            [d.star_tracker_angles_rad for d in draws]
        ),
        u.rmu_misalignment_deg * deg: np.array([d.rmu_angle_rad for d in draws]),
        u.wheel_misalignment_deg * deg: np.concatenate([d.wheel_angles_rad for d in draws]),
        u.thruster_misalignment_deg * deg: np.concatenate([d.thruster_angles_rad for d in draws]),
    }
    for sigma, x in samples.items():
        p = stats.kstest(x, stats.norm(0, sigma).cdf).pvalue
        assert p > 1e-3, (sigma, p)


def test_misalignment_turns_each_unit_by_its_angle_about_a_normal_axis():
    case = aocs.load_case()
    d = draw_uncertainty(case, np.random.default_rng(9))
    m_nom, m_true = case.wheels.axes, d.wheel_axes(case)
    for i in range(4):
        assert abs(d.wheel_rotation_axes[i] @ m_nom[:, i]) < 1e-15
        cos = np.clip(m_nom[:, i] @ m_true[:, i], -1, 1)
        assert math.acos(cos) == pytest.approx(abs(d.wheel_angles_rad[i]), rel=1e-6)
    f_nom, f_true = case.thrusters.force_directions, d.thruster_directions(case)
    for i in range(12):
        assert abs(d.thruster_rotation_axes[i] @ f_nom[i]) < 1e-15
        cos = np.clip(f_nom[i] @ f_true[i], -1, 1)
        assert math.acos(cos) == pytest.approx(abs(d.thruster_angles_rad[i]), rel=1e-6)
    j = d.inertia(case)
    j0 = case.spacecraft.inertia_kg_m2
    np.testing.assert_allclose(np.diag(j), np.diag(j0) * (1 + d.inertia_rel_error))
    np.testing.assert_array_equal(j - np.diag(np.diag(j)), j0 - np.diag(np.diag(j0)))


def test_same_generator_state_same_draw_and_nominal_is_exact():
    case = aocs.load_case()
    a = draw_uncertainty(case, np.random.default_rng(4)).as_dict()
    b = draw_uncertainty(case, np.random.default_rng(4)).as_dict()
    assert a == b
    n = nominal_uncertainty(case)
    np.testing.assert_array_equal(n.wheel_axes(case), case.wheels.axes)
    np.testing.assert_array_equal(n.thruster_directions(case), case.thrusters.force_directions)
    np.testing.assert_array_equal(n.inertia(case), case.spacecraft.inertia_kg_m2)
    np.testing.assert_array_equal(n.star_tracker_quaternions(), [[0, 0, 0, 1.0]] * 2)
