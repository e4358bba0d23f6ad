"""Tests of aocs.model.controller against independently built discrete loops (thesis 5.1.3)."""

from __future__ import annotations

import dataclasses
import math
import warnings

import control
import numpy as np
import pytest

import aocs
from aocs.model.controller import (
    AttitudeController,
    AxisController,
    design_attitude_controller,
    loop_transfer,
)

CASE = aocs.load_case()
DT = CASE.simulation.dt_s
J_DIAG = np.diagonal(CASE.spacecraft.inertia_kg_m2)
SIGMA = CASE.sensors.star_tracker_noise_rad
T_DIST = 1.6e-4  # N m, the constant solar torque of the study case (on Y; applied to each axis)
METHODS = ("auto", "pid")  # the mixsyn design and the forced PID fallback


@pytest.fixture(scope="module", params=METHODS)
def ctrl(request) -> AttitudeController:
    return design_attitude_controller(CASE, method=request.param)


def _axes(ctrl: AttitudeController):
    return [(i, ax, float(J_DIAG[i])) for i, ax in enumerate(ctrl.axes)]


def _closed_loop_matrices(ax: AxisController, inertia: float, dt: float):
    """Closed loop built here: exact ZOH double integrator, state [angle, rate, x].

    e = angle + n (n: star-tracker noise), T = -(C x + D e), torque held over the step.
    Returns (Acl, Bn, Bd, Ccl, Dn) with Bd the input of a constant body torque.
    """
    a, b, c, d = ax.A, ax.B, ax.C, ax.D
    n = a.shape[0]
    phi = np.array([[1.0, dt], [0.0, 1.0]])  # double integrator, exact
    gam = np.array([dt**2 / (2 * inertia), dt / inertia])  # ZOH torque input
    top = np.hstack([phi - np.outer(gam, [d, 0.0]), -np.outer(gam, c)])
    bottom = np.hstack([np.outer(b, [1.0, 0.0]), a])
    acl = np.vstack([top, bottom])
    bn = np.concatenate([-gam * d, b])
    bd = np.concatenate([gam, np.zeros(n)])
    ccl = np.concatenate([[-d, 0.0], -c])
    return acl, bn, bd, ccl, -d


def _k_of_z(ax: AxisController, z: complex) -> complex:
    n = ax.A.shape[0]
    return complex(ax.C @ np.linalg.solve(z * np.eye(n) - ax.A, ax.B) + ax.D)


def _g_zoh(z: complex, inertia: float, dt: float) -> complex:
    return dt**2 * (z + 1) / (2 * inertia * (z - 1) ** 2)


def test_report_table(ctrl):
    table = ctrl.report()
    print()
    print(ctrl.report().to_string())
    assert list(table.index) == ["X", "Y", "Z"]
    assert list(table.columns) == [
        "method",
        "order",
        "crossover_rad_s",
        "phase_margin_deg",
        "gain_margin_db",
        "torque_noise_Nm",
    ]
    assert set(table["method"]) <= {"mixsyn", "pid"}
    for ax in ctrl.axes:
        n = ax.A.shape[0]
        assert ax.B.shape == (n,) and ax.C.shape == (n,) and isinstance(ax.D, float)
        assert ax.dt_s == DT
    # the mixsyn design must not have needed the fallback on the study case
    if ctrl.axes[0].method != "pid":
        assert list(table["method"]) == ["mixsyn"] * 3


def test_stacked_is_zero_padded(ctrl):
    a, b, c, d = ctrl.stacked()
    n = max(ax.A.shape[0] for ax in ctrl.axes)
    assert a.shape == (3, n, n) and b.shape == (3, n) and c.shape == (3, n) and d.shape == (3,)
    for i, ax in enumerate(ctrl.axes):
        m = ax.A.shape[0]
        np.testing.assert_array_equal(a[i, :m, :m], ax.A)
        np.testing.assert_array_equal(b[i, :m], ax.B)
        np.testing.assert_array_equal(c[i, :m], ax.C)
        assert d[i] == ax.D
        assert not a[i, m:].any() and not a[i, :, m:].any()
        assert not b[i, m:].any() and not c[i, m:].any()


def test_phase_margin_with_control_margin(ctrl):
    for _i, ax, inertia in _axes(ctrl):
        k = control.ss(ax.A, ax.B[:, None], ax.C[None, :], [[ax.D]], DT)
        g = control.c2d(control.tf(1, [inertia, 0, 0]), DT, "zoh")
        loop = control.tf(k) * g
        with warnings.catch_warnings():
            # python-control switches to its 'frd' method for this discrete loop
            warnings.simplefilter("ignore", UserWarning)
            gm, pm, _wpc, wgc = control.margin(loop)
        assert pm >= CASE.controller.min_phase_margin_deg, (ax.axis, pm)
        assert pm == pytest.approx(ax.phase_margin_deg, abs=0.05)
        assert wgc == pytest.approx(ax.crossover_rad_s, rel=1e-4)
        assert 20 * math.log10(gm) == pytest.approx(ax.gain_margin_db, abs=0.05)


def test_closed_loop_poles_inside_unit_circle(ctrl):
    for _i, ax, inertia in _axes(ctrl):
        acl = _closed_loop_matrices(ax, inertia, DT)[0]
        assert np.max(np.abs(np.linalg.eigvals(acl))) < 1.0
        # same answer from the characteristic polynomial den_K den_G + num_K num_G
        k = control.ss2tf(control.ss(ax.A, ax.B[:, None], ax.C[None, :], [[ax.D]], DT))
        num_k, den_k = np.ravel(k.num[0][0]), np.ravel(k.den[0][0])
        h = DT**2 / (2 * inertia)
        char = np.polyadd(np.polymul(den_k, [1.0, -2.0, 1.0]), np.polymul(num_k, [h, h]))
        assert np.max(np.abs(np.roots(char))) < 1.0


def test_reported_crossover_has_unit_loop_gain(ctrl):
    for _i, ax, inertia in _axes(ctrl):
        w = ax.crossover_rad_s
        z = np.exp(1j * w * DT)
        mag = abs(_k_of_z(ax, z) * _g_zoh(z, inertia, DT))
        assert mag == pytest.approx(1.0, rel=1e-6)
        # "near" the 0.1 rad/s target of the study case
        assert w == pytest.approx(CASE.controller.crossover_rad_s, rel=0.05)
        # loop_transfer gives the same L(z); its polynomial form (poles and zeros
        # clustered near z = 1) limits its own evaluation to about 1e-5 relative
        big_l = loop_transfer(ax, inertia)
        assert big_l.dt == DT
        assert abs(complex(big_l(z))) == pytest.approx(1.0, rel=1e-4)


def test_constant_disturbance_leaves_no_steady_error(ctrl):
    """Final value theorem: e(inf) = T_d G(1) S(1) = T_d / K(1) = 0 if K(z) has a pole at 1."""
    for _i, ax, inertia in _axes(ctrl):
        # integral action: an eigenvalue of A exactly at z = 1, so K(1) is infinite
        assert np.min(np.abs(np.linalg.eigvals(ax.A) - 1.0)) < 1e-12
        angle = rate = 0.0
        x = np.zeros(ax.A.shape[0])
        errors = np.empty(12_000)  # 1200 s; the slowest closed-loop mode is ~70-110 s
        for k in range(errors.size):
            e = angle  # measured minus reference (reference 0, no noise)
            torque = -(ax.C @ x + ax.D * e)
            x = ax.A @ x + ax.B * e
            total = torque + T_DIST
            angle += DT * rate + DT**2 / (2 * inertia) * total
            rate += DT / inertia * total
            errors[k] = e
        assert np.max(np.abs(errors)) > 1e-8  # the disturbance did disturb
        assert np.max(np.abs(errors[-500:])) < 1e-9, (ax.axis, errors[-1])
        assert torque == pytest.approx(-T_DIST, rel=1e-4)  # the controller cancels T_d


def test_torque_noise_matches_monte_carlo(ctrl):
    # The torque noise is narrow-band (~0.5 rad/s of the 31 rad/s Nyquist band), so one
    # 20 000-sample record gives its standard deviation to only ~4 % (1 sigma); pool
    # 16 independent records of 20 000 samples each (vectorised) for a ~1 % estimate.
    rng = np.random.default_rng(20190513)
    n_samples, burn_in, n_records = 20_000, 1_000, 16
    for i, ax, inertia in _axes(ctrl):
        acl, bn, _bd, ccl, dn = _closed_loop_matrices(ax, inertia, DT)
        noise = SIGMA[i] * rng.standard_normal((n_samples, n_records))
        xi = np.zeros((acl.shape[0], n_records))
        torque = np.empty((n_samples, n_records))
        for k in range(n_samples):
            torque[k] = ccl @ xi + dn * noise[k]
            xi = acl @ xi + np.outer(bn, noise[k])
        mc = float(np.sqrt(np.mean(torque[burn_in:] ** 2)))
        assert mc == pytest.approx(ax.torque_noise_Nm, rel=0.05), (ax.axis, mc)
        # the tracker noise must leave the wheels their authority: the torque it drives
        # stays below the torque limit at 3 sigma (0.04-0.09 N m of 0.2 with the
        # tracker noise of issue 11; under 2 % of the limit with the spec's,
        # environment-notes.md item 58)
        assert 3 * ax.torque_noise_Nm < CASE.wheels.torque_limit_Nm


@pytest.mark.parametrize("bad", [0.0, -173312.0, float("nan")])
def test_non_positive_inertia_is_rejected(bad):
    inertia = np.array(CASE.spacecraft.inertia_kg_m2)
    inertia[1, 1] = bad
    spacecraft = dataclasses.replace(CASE.spacecraft, inertia_kg_m2=inertia)
    case = dataclasses.replace(CASE, spacecraft=spacecraft)
    with pytest.raises(ValueError, match="positive finite inertia"):
        design_attitude_controller(case)
    with pytest.raises(ValueError, match="positive finite inertia"):
        loop_transfer(design_attitude_controller(CASE).axes[1], bad)


def test_bad_method_is_rejected():
    with pytest.raises(ValueError, match="'auto', 'mixsyn' or 'pid'"):
        design_attitude_controller(CASE, method="lqr")


def test_design_is_cached_and_deterministic():
    first = design_attitude_controller(CASE)
    again = design_attitude_controller(aocs.load_case())
    assert again is first  # cached on the values, not on the case object
    transfer = first.axes[2].transfer_function()
    assert transfer.dt == DT
    z = np.exp(1j * 0.05 * DT)
    assert complex(transfer(z)) == pytest.approx(_k_of_z(first.axes[2], z), rel=1e-9)
    # K has positive low-frequency gain (torque is -K e)
    assert _k_of_z(first.axes[2], np.exp(1j * 1e-5 * DT)).real > 0
