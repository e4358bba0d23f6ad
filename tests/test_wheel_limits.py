"""Wheel limits with the FDI system in the loop (issue 9: the compensation defeated them).

After a thruster fault the filter takes unmodelled body torque into its friction states;
the friction compensation must not turn that into wheel torque past the speed limit.
"""

import pytest

import aocs
from aocs.simulation import friction_compensation_limit

CASE = aocs.load_case()
W = CASE.wheels


def one_step_margin() -> float:
    """How far past the limit a wheel can be when the limiter acts, rad/s.

    The limiter sees the measured speed: the true speed may be above the limit by the
    tachometer's noise (6 σ) while the reading is below it, and it then gains at most one
    step of the largest wheel torque: motor limit plus the friction compensation bound
    plus 6 σ of the torque noise (3.10).
    """
    b_c, b_v = friction_compensation_limit(CASE)
    compensation = b_c + b_v * W.speed_limit_rad_s**W.viscous_exponent
    torque = W.torque_limit_Nm + compensation + 6 * W.torque_noise_Nm
    return (
        torque * CASE.simulation.dt_s / W.inertia_kg_m2 + 6 * CASE.sensors.tachometer_noise_rad_s
    )


def test_margin_is_a_small_fraction_of_the_limit():
    # the bound of the test below is tight: under 0.3 % of the limit (faults drove wheels
    # to 6-22 times the limit before the fix)
    assert one_step_margin() < 0.003 * W.speed_limit_rad_s


@pytest.fixture(scope="module")
def stuck_open_runs():
    return {
        i: aocs.simulate(aocs.Fault("stuck_open", component=i, t_f_s=2000.0), seed=20261214)
        for i in range(1, 13)
    }


def test_no_wheel_exceeds_its_speed_limit_after_stuck_open_thrusters(stuck_open_runs):
    limit = W.speed_limit_rad_s + one_step_margin()
    for i, run in stuck_open_runs.items():
        assert run.max_wheel_speed_rad_s <= limit, f"thruster {i}"
        assert run.max_wheel_command_Nm <= W.torque_limit_Nm
        # the fault drives the wheels to their limit: the test exercises the limiter
        assert run.max_wheel_speed_rad_s > 0.9 * W.speed_limit_rad_s, f"thruster {i}"
        assert run.outcome()["detected"], f"thruster {i}: FDI in the loop must have fired"


def test_no_wheel_exceeds_its_speed_limit_after_the_worst_half_leak(stuck_open_runs):
    worst = max(stuck_open_runs, key=lambda i: stuck_open_runs[i].max_wheel_speed_rad_s)
    run = aocs.simulate(
        aocs.Fault("leakage", component=worst, magnitude=0.5, t_f_s=2000.0), seed=20261214
    )
    assert run.outcome()["detected"]
    assert run.max_wheel_speed_rad_s <= W.speed_limit_rad_s + one_step_margin()
    assert run.max_wheel_command_Nm <= W.torque_limit_Nm


def test_filter_stays_bounded_when_a_wheel_crosses_zero_with_a_large_friction_estimate():
    # a study run (leakage, seed 2019 run 138) in which three wheels ride their limit and
    # the fourth crosses zero with T̂_f ≈ 5 N m taken up from the body torque: the sign
    # logic (4.28) flipping that estimate made the filter diverge (ZeroDivisionError)
    from aocs.montecarlo.sampling import run_seed

    fault = aocs.Fault("leakage", component=4, magnitude=0.27418548298614126, t_f_s=3956.28)
    run = aocs.simulate(fault, seed=run_seed(2019, "leakage", 138), record_every=100)
    df = run.to_frame()
    for i in range(1, 5):
        err = (df[f"wheel{i}_speed_rad_s"] - df[f"est_wheel{i}_speed"]).abs()
        assert err.max() < 50.0, f"wheel {i}"
    assert run.max_wheel_speed_rad_s <= W.speed_limit_rad_s + one_step_margin()
