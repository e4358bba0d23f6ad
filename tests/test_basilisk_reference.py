"""The Basilisk yardstick of the benchmark is the study case's spacecraft (issue 13).

Runs only where Basilisk is installed (``pip install bsk``, in its own environment: it
pins older matplotlib and pandas); CI does not install it.
"""

from __future__ import annotations

import numpy as np
import pytest

from aocs.model.case import load_case

pytest.importorskip("Basilisk")

from aocs.basilisk_reference import BasiliskRun  # noqa: E402


@pytest.fixture(scope="module")
def case():
    return load_case()


def _column(v) -> np.ndarray:
    return np.asarray(v, dtype=float).ravel()


def test_the_basilisk_model_carries_the_case_values(case):
    run = BasiliskRun(case, t_end_s=1.0)
    hub = run.spacecraft.hub
    assert hub.mHub == case.spacecraft.mass_kg
    np.testing.assert_array_equal(np.asarray(hub.IHubPntBc_B), case.spacecraft.inertia_kg_m2)
    wheels = run.wheels.ReactionWheelData
    assert len(wheels) == case.wheels.count
    for i, rw in enumerate(wheels):
        np.testing.assert_allclose(_column(rw.gsHat_B), case.wheels.axes[:, i], rtol=1e-15)
        assert rw.Js == case.wheels.inertia_kg_m2
        assert rw.u_max == case.wheels.torque_limit_Nm
        assert rw.fCoulomb == case.wheels.coulomb_friction_Nm
        # Basilisk keeps the speed limit in rad/s after the factory's rpm
        assert rw.Omega_max == pytest.approx(case.wheels.speed_limit_rad_s, rel=1e-12)
    thrusters = run.thrusters.thrusterData
    assert len(thrusters) == case.thrusters.count
    for th, r, f, f_max in zip(
        thrusters,
        case.thrusters.positions_m,
        case.thrusters.force_directions,
        case.thrusters.max_thrust_N,
        strict=True,
    ):
        np.testing.assert_allclose(_column(th.thrLoc_B), r, rtol=1e-15)
        np.testing.assert_allclose(_column(th.thrDir_B), f, rtol=1e-15)
        assert th.MaxThrust == f_max


def test_the_wheels_take_up_the_disturbance_impulse_while_the_attitude_holds(case):
    # holding the attitude against a constant external torque T_D with the wheels only
    # (the command stays far below the thrusters' firing level): the body keeps no
    # momentum, so the wheels' momentum grows by the impulse T_D t (Euler's law)
    t = 600.0
    run = BasiliskRun(case, t_end_s=t)
    run.run()
    end = run.final_state()
    assert np.abs(end["omega_BN_B"]).max() < 1e-9
    assert np.abs(end["sigma_BN"]).max() < 1e-6
    axes, jw = case.wheels.axes, case.wheels.inertia_kg_m2
    gained = jw * axes @ (end["wheel_speed"] - case.wheels.initial_speed_rad_s)
    impulse = case.spacecraft.disturbance_torque_Nm * t
    np.testing.assert_allclose(gained, impulse, atol=1e-4 * np.abs(impulse).max())


def test_a_run_is_timed_once(case):
    run = BasiliskRun(case, t_end_s=1.0)
    assert run.run() > 0.0
    with pytest.raises(RuntimeError, match="runs once"):
        run.run()


def test_a_bad_length_is_refused(case):
    with pytest.raises(ValueError, match="t_end_s must be > 0"):
        BasiliskRun(case, t_end_s=0.0)
