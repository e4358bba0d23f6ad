"""The closed loop: pointing, limits, reproducibility, and what each fault changes."""

import numpy as np
import pytest

import aocs
from aocs import Fault
from aocs.bench import run_allocations
from aocs.core.wheels import friction_torque

SEED = 20_191


@pytest.fixture(scope="module")
def case():
    return aocs.load_case()


@pytest.fixture(scope="module")
def nominal(case):
    return aocs.simulate(seed=SEED, case=case)


def test_fault_free_pointing_below_10_arcsec_and_wheels_inside_limits(case):
    for seed in (1, 2):
        run = aocs.simulate(seed=seed, record_every=0)
        print(
            f"seed {seed}: pointing RMS [arcsec] {np.round(run.pointing_rms_arcsec, 3)}, "
            f"max wheel speed {run.max_wheel_speed_rad_s:.1f} rad/s, "
            f"max command {run.max_wheel_command_Nm:.4f} N m"
        )
        assert np.all(run.pointing_rms_arcsec < 10.0)
        assert run.max_wheel_speed_rad_s < case.wheels.speed_limit_rad_s
        assert run.max_wheel_command_Nm <= case.wheels.torque_limit_Nm + 1e-15


def test_pointing_statistics_match_the_trace(nominal, case):
    """The in-kernel RMS equals the RMS of the recorded error over the scored steps."""
    df = nominal.to_frame()
    mask = nominal._scenario.score_mask
    err = df[[f"pointing_error_{a}_rad" for a in "xyz"]].to_numpy()[mask]
    np.testing.assert_allclose(
        nominal.pointing_rms_rad, np.sqrt((err**2).mean(axis=0)), rtol=1e-12
    )
    # the scored steps are the observation phases minus the settling after each slew
    t = df.index.to_numpy()
    assert mask[t < 600].all() and not mask[(t >= 600) & (t < 2427)].any()


def test_controller_margins_reported(nominal, case):
    report = nominal._scenario.controller.report()
    print(report)
    assert (report["phase_margin_deg"] >= case.controller.min_phase_margin_deg).all()


def test_same_seed_gives_bit_identical_run(nominal):
    again = aocs.simulate(seed=SEED)
    for a, b in zip(nominal.traces, again.traces, strict=True):
        assert np.array_equal(a, b)
    assert np.array_equal(nominal.x_final, again.x_final)
    other = aocs.simulate(seed=SEED + 1, record_every=0)
    assert not np.array_equal(nominal.x_final, other.x_final)


def _address(array):
    return array.__array_interface__["data"][0]


def test_trace_memory_of_a_released_run_is_reused_and_fully_overwritten(nominal, monkeypatch):
    """A traced run written over a poisoned block of a collected run equals the first."""
    from aocs.core import closed_loop

    # a memory of its own, so that the blocks other tests left behind are not in it
    monkeypatch.setattr(closed_loop, "_TRACE_MEMORY", closed_loop._TraceMemory())
    kept = [trace.copy() for trace in nominal.traces]
    other = aocs.simulate(seed=SEED + 7)
    block = other.traces.glr.base
    assert all(t.base is block for t in other.traces if t.size)  # one block for the traces
    block[:] = np.nan  # poison: a value not written by the next run would show
    address = _address(block)
    # the block stays with any view of it: a column outlives its run
    column = other.traces.glr[:, 3]
    del other, block
    again = aocs.simulate(seed=SEED)  # the column holds the block: fresh memory
    assert _address(again.traces.q) != address
    assert np.isnan(column).all()  # not written over
    del column, again
    again = aocs.simulate(seed=SEED)  # now the poisoned block is free
    assert _address(again.traces.q) == address
    for a, b, c in zip(kept, nominal.traces, again.traces, strict=True):
        assert np.array_equal(a, b) and np.array_equal(a, c)
    # a run alive is never written over: the next run of the same size gets other memory
    third = aocs.simulate(seed=SEED + 1)
    assert not np.shares_memory(third.traces.q, again.traces.q)
    for a, b in zip(kept, again.traces, strict=True):
        assert np.array_equal(a, b)


def test_frame_columns_documented_and_index(nominal):
    from aocs.fdi.estimator import (
        INERTIA_STATE_NAMES,
        RATE_UNIT_STATE_NAMES,
        THRUSTER_ALIGNMENT_STATE_NAMES,
    )

    df = nominal.to_frame()
    # the thesis' design has no inertia, thruster or rate-unit states (issue 12): every
    # other column
    added = INERTIA_STATE_NAMES + THRUSTER_ALIGNMENT_STATE_NAMES + RATE_UNIT_STATE_NAMES
    extra = tuple(f"est_{n}" for n in added)
    assert list(df.columns) == [c for c in aocs.COLUMNS if not c.startswith(extra)]
    assert df.index.name == "t_s" and len(df) == 90_000
    assert df.index[1] == pytest.approx(0.1)
    sparse = aocs.simulate(seed=SEED, record_every=10).to_frame()
    assert len(sparse) == 9_000
    np.testing.assert_array_equal(sparse.to_numpy(), df.iloc[::10].to_numpy())


def test_fault_free_run_delivers_commanded_openings(nominal):
    df = nominal.to_frame()
    for i in range(1, 13):
        np.testing.assert_array_equal(df[f"thruster{i}_opening"], df[f"thruster{i}_command"])


def faulty_run(fault):
    return aocs.simulate(fault, seed=SEED)


def assert_unchanged_before(run, nominal, step):
    for a, b in zip(run.traces, nominal.traces, strict=True):
        assert np.array_equal(a[:step], b[:step])


def openings(df, i):
    return df[f"thruster{i}_opening"].to_numpy(), df[f"thruster{i}_command"].to_numpy()


@pytest.mark.parametrize(
    ("fault", "expected"),
    [
        (Fault("stuck_open", component=3, t_f_s=1460.0), lambda u: np.ones_like(u)),
        (Fault("stuck_closed", component=4, t_f_s=1868.0), lambda u: np.zeros_like(u)),
        (
            Fault("leakage", component=6, magnitude=0.216, t_f_s=3071.6),
            lambda u: np.maximum(0.216, u),
        ),
    ],
)
def test_single_thruster_fault_changes_only_that_thruster_from_t_f(nominal, fault, expected):
    run = faulty_run(fault)
    k_f = round(fault.t_f_s / 0.1)
    assert_unchanged_before(run, nominal, k_f)
    df = run.to_frame()
    for i in range(1, 13):
        delivered, commanded = openings(df, i)
        if i == fault.component:
            np.testing.assert_array_equal(delivered[k_f:], expected(commanded[k_f:]))
            np.testing.assert_array_equal(delivered[:k_f], commanded[:k_f])
        else:
            np.testing.assert_array_equal(delivered, commanded)
    if fault.kind == "stuck_open":
        # full thrust from t_f on: F_i plus its noise, every step
        force = df[f"thruster{fault.component}_force_N"].to_numpy()[k_f:]
        thrust = run.case.thrusters.max_thrust_N[fault.component - 1]
        assert np.all(np.abs(force - thrust) < 6 * run.case.thrusters.force_noise_N)


def test_loss_of_effectiveness_scales_all_openings_from_t_f(nominal):
    fault = Fault("loe", magnitude=0.105, t_f_s=1468.0)
    run = faulty_run(fault)
    k_f = 14680
    assert_unchanged_before(run, nominal, k_f)
    df = run.to_frame()
    for i in range(1, 13):
        delivered, commanded = openings(df, i)
        np.testing.assert_allclose(delivered[k_f:], (1 - 0.105) * commanded[k_f:], rtol=1e-15)


def test_friction_fault_scales_only_that_wheels_friction(nominal, case):
    fault = Fault(
        "rw_friction", component=3, coulomb_magnitude=2.95, viscous_magnitude=14.6, t_f_s=2091.0
    )
    run = faulty_run(fault)
    k_f = 20910
    assert_unchanged_before(run, nominal, k_f)
    df = run.to_frame()
    w = case.wheels
    for i in range(1, 5):
        speed = df[f"wheel{i}_speed_rad_s"].to_numpy()
        f_c = -w.coulomb_friction_Nm * np.tanh(speed)
        f_v = -w.viscous_friction_Nm * np.sign(speed) * np.abs(speed) ** w.viscous_exponent
        m_c, m_v = (2.95, 14.6) if i == 3 else (1.0, 1.0)
        expected = np.where(np.arange(len(speed)) >= k_f, m_c * f_c + m_v * f_v, f_c + f_v)
        np.testing.assert_allclose(df[f"wheel{i}_friction_Nm"], expected, rtol=1e-13)
    # the thrusters are untouched
    for i in range(1, 13):
        np.testing.assert_array_equal(*openings(df, i))
    assert friction_torque(50.0, 5e-3, 1e-5, 0.5, 2.95, 14.6) < friction_torque(
        50.0, 5e-3, 1e-5, 0.5, 1.0, 1.0
    )


def test_tachometer_fault_scales_only_that_wheels_reading(nominal):
    fault = Fault("rw_tachometer", component=1, magnitude=2.743, t_f_s=1447.0)
    run = faulty_run(fault)
    k_f = 14470
    assert_unchanged_before(run, nominal, k_f)
    df, ref = run.to_frame(), nominal.to_frame()
    for i in range(1, 5):
        scale = 2.743 if i == 1 else 1.0
        # reading minus scale times truth is the same noise sample in both runs (3.22)
        noise_faulty = df[f"tacho{i}_speed_rad_s"] - scale * df[f"wheel{i}_speed_rad_s"]
        noise_nominal = ref[f"tacho{i}_speed_rad_s"] - ref[f"wheel{i}_speed_rad_s"]
        np.testing.assert_allclose(noise_faulty.iloc[k_f:], noise_nominal.iloc[k_f:], atol=1e-9)
    for i in range(1, 13):
        np.testing.assert_array_equal(*openings(df, i))


def test_uncertain_run_draws_its_parameters_from_the_seed():
    a = aocs.simulate(seed=5, uncertain=True, record_every=0)
    b = aocs.simulate(seed=5, uncertain=True, record_every=0)
    assert a.uncertainty.as_dict() == b.uncertainty.as_dict()
    assert np.array_equal(a.x_final, b.x_final)
    assert np.any(a.uncertainty.inertia_rel_error != 0)


def test_a_truth_state_gone_non_finite_fails_the_run(monkeypatch):
    """The kernels divide as numpy does (``error_model="numpy"``): a division by zero gives
    inf or NaN instead of raising. A run whose truth state ends non-finite is failed, with
    the fault and seed named, rather than scored."""
    import aocs.simulation as sim

    def diverging_kernel(params, noise, record_every, summary, traces):
        x = params.truth.x0.copy()
        x[4] = np.nan
        return x

    monkeypatch.setattr(sim, "run_closed_loop", diverging_kernel)
    with pytest.raises(FloatingPointError, match=r"truth state became non-finite.*seed 3"):
        aocs.simulate(seed=3, record_every=0)


def test_the_step_loop_allocates_nothing(case):
    """Issue 13: "no allocation inside the step loop". numba's own allocation counter
    over one untraced 90 000-step leak run (:func:`aocs.bench.run_allocations`, a fresh
    process), detected and isolated on the way: what the run's set-up allocates, a few
    hundred arrays, and nothing per step (one array a step would be 90 000 more), for the
    thesis' 14-state and the robust 44-state design."""
    counts = [run_allocations(fdi, "leakage", record_every=0) for fdi in (True, "robust")]
    # the counter counts (the set-up allocates its arrays), and far below one a step
    assert all(0 < c < case.simulation.n_steps // 100 for c in counts), counts


def test_allocations_refuse_a_bad_fault_kind_or_design_before_running():
    with pytest.raises(ValueError, match="leakage"):
        run_allocations(True, "leak")
    with pytest.raises(ValueError, match="robust"):
        run_allocations("robustest")


def _assert_same_decisions(got, want):
    from aocs.core.closed_loop import SUMMARY_FIELDS

    for name, a, b in zip(SUMMARY_FIELDS, got.fdi, want.fdi, strict=True):
        assert a.shape == b.shape and np.array_equal(a, b, equal_nan=True), name
    assert np.array_equal(got.x_final, want.x_final)
    assert repr(got.outcome()) == repr(want.outcome())
    assert repr(got.thruster_diagnosis()) == repr(want.thruster_diagnosis())
    assert repr(got.wheel_diagnosis()) == repr(want.wheel_diagnosis())


@pytest.mark.parametrize(
    ("fdi", "fault", "uncertain"),
    [
        ("thesis", Fault("leakage", component=4, magnitude=0.2, t_f_s=3000.0), True),
        ("thesis", Fault("stuck_open", component=6, t_f_s=2000.0), False),
        (
            "robust",
            Fault(
                "rw_friction",
                component=1,
                coulomb_magnitude=2.95,
                viscous_magnitude=14.6,
                t_f_s=4000.0,
            ),
            True,
        ),  # fmt: skip
    ],
)
def test_a_run_decided_with_two_calibrations_is_each_run_alone(case, fdi, fault, uncertain):
    """The detectors only observe: a second calibration decides as a run of its own would."""
    import dataclasses

    from aocs.fdi.calibration import default_calibration

    first = default_calibration(case, fdi=fdi)
    if fdi == "thesis":
        second = default_calibration(case, uncertain=True)
    else:  # the robust design's baseline and friction hold with other means and thresholds
        second = dataclasses.replace(
            first, mu=first.mu * 1.1, thresholds=first.thresholds * np.linspace(0.5, 2.0, 17)
        )
    kw = {"seed": SEED, "uncertain": uncertain, "record_every": 0, "fdi": fdi, "case": case}
    both = aocs.simulate(fault, calibration=first, extra_calibrations=[second], **kw)
    (other,) = both.other_calibrations
    assert other.calibration is second and both.calibration is first
    _assert_same_decisions(both, aocs.simulate(fault, calibration=first, **kw))
    _assert_same_decisions(other, aocs.simulate(fault, calibration=second, **kw))
    # and the two decide differently
    assert not np.array_equal(both.fdi.glr_max_after, other.fdi.glr_max_after)


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"record_every": 1}, "record_every=0"),
        ({"fdi": False}, "needs an FDI system"),
        ({"recovery": True}, "recovery=False"),
        ({"extra_calibrations": "cal"}, "tuple or list of aocs.fdi.calibration.Calibration"),
        ({"extra_calibrations": [object()]}, "tuple or list of"),
        ({"fdi": "robust", "extra_calibrations": "thesis"}, "made for the FDI design 'thesis'"),
        ({"extra_calibrations": "drift"}, "CUSUM drift"),
    ],
)
def test_extra_calibrations_refused_before_running(case, monkeypatch, kwargs, match):
    import dataclasses

    from aocs import simulation
    from aocs.fdi.calibration import default_calibration

    def fail(*args, **kw):  # pragma: no cover - must not be reached
        raise AssertionError("the kernel ran")

    monkeypatch.setattr(simulation, "run_closed_loop", fail)
    thesis = default_calibration(case)
    given = {
        "thesis": [thesis],
        "drift": [dataclasses.replace(thesis, cusum_drift=thesis.cusum_drift + 0.5)],
    }
    kw = {"record_every": 0, "extra_calibrations": [thesis], **kwargs}
    if isinstance(kw["extra_calibrations"], str) and kw["extra_calibrations"] in given:
        kw["extra_calibrations"] = given[kw["extra_calibrations"]]
    with pytest.raises(ValueError, match=match):
        aocs.simulate(case=case, **kw)
