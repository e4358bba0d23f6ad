"""Fault definitions and the validation of bad input (3.1.4, Table 5.3)."""

import dataclasses
import math

import numpy as np
import pytest

import aocs
from aocs import Fault


@pytest.fixture(scope="module")
def case():
    return aocs.load_case()


@pytest.mark.parametrize(
    "fault",
    [
        Fault(),
        Fault("leakage", component=6, magnitude=0.216, t_f_s=3071.6),
        Fault("loe", magnitude=0.105, t_f_s=1468.0),
        Fault("stuck_closed", component=4, t_f_s=1868.0),
        Fault("stuck_open", component=3, t_f_s=1460.0),
        Fault(
            "rw_friction",
            component=3,
            coulomb_magnitude=2.95,
            viscous_magnitude=14.6,
            t_f_s=2091.0,
        ),
        Fault("rw_tachometer", component=1, magnitude=2.743, t_f_s=1447.0),
        # closed upper ends: the largest leak, and the last step of the run (t_end - dt)
        Fault("leakage", component=12, magnitude=0.5, t_f_s=8999.9),
        # before the FDI system is armed (60 s): drawn by the campaign, so accepted
        Fault("stuck_open", component=3, t_f_s=0.05),
    ],
)
def test_thesis_sample_faults_are_valid(case, fault):
    fault.validate(case)


def test_unknown_kind_names_the_allowed_kinds():
    with pytest.raises(ValueError, match="allowed: none, leakage, loe, stuck_closed"):
        Fault("leak", component=1, magnitude=0.1, t_f_s=10.0)


@pytest.mark.parametrize(
    ("fault", "message"),
    [
        (Fault("leakage", component=13, magnitude=0.1, t_f_s=10.0), r"thruster .* 1\.\.12"),
        (Fault("leakage", component=0, magnitude=0.1, t_f_s=10.0), r"thruster .* 1\.\.12"),
        (Fault("stuck_open", t_f_s=10.0), r"thruster .* 1\.\.12"),
        (Fault("rw_tachometer", component=5, magnitude=2.0, t_f_s=10.0), r"wheel .* 1\.\.4"),
        (Fault("loe", component=2, magnitude=0.1, t_f_s=10.0), "takes no component"),
        (Fault("leakage", component=1, magnitude=0.0, t_f_s=10.0), r"\(0, 0\.5\], got 0\.0$"),
        (Fault("leakage", component=1, magnitude=0.51, t_f_s=10.0), r"\(0, 0\.5\]"),
        (Fault("loe", magnitude=0.6, t_f_s=10.0), r"\(0, 0\.5\]"),
        (Fault("rw_tachometer", component=1, magnitude=1.0, t_f_s=10.0), r"\(1, 3\]"),
        (Fault("leakage", component=1, t_f_s=10.0), r"magnitude must be in \(0, 0\.5\]"),
        (
            Fault(
                "rw_friction",
                component=1,
                coulomb_magnitude=9.5,
                viscous_magnitude=2.0,
                t_f_s=10.0,
            ),
            r"coulomb_magnitude \(Table 5\.3\) must be a finite number in \(1, 9\]",
        ),
        (
            Fault(
                "rw_friction",
                component=1,
                coulomb_magnitude=2.0,
                viscous_magnitude=21.0,
                t_f_s=10.0,
            ),
            r"viscous_magnitude \(Table 5\.3\) must be a finite number in \(1, 20\]",
        ),
        (
            Fault("rw_friction", component=1, magnitude=2.0, t_f_s=10.0),
            "takes coulomb_magnitude, viscous_magnitude",
        ),
        (Fault("stuck_closed", component=1, magnitude=0.2, t_f_s=10.0), "takes no magnitude"),
        (Fault("leakage", component=1, magnitude=0.1, t_f_s=0.0), r"\(0, 8999\.9\] s"),
        (Fault("leakage", component=1, magnitude=0.1, t_f_s=-5.0), r"\(0, 8999\.9\] s"),
        # at the end of the run, or within its last step: the fault would never act
        (Fault("leakage", component=1, magnitude=0.1, t_f_s=9000.0), r"\(0, 8999\.9\] s"),
        (Fault("rw_tachometer", component=2, magnitude=2.0, t_f_s=8999.95), r"got 8999\.95$"),
        (Fault("leakage", component=1, magnitude=0.1, t_f_s=9000.1), r"\(0, 8999\.9\] s"),
        (Fault("leakage", component=1, magnitude=0.1), r"\(0, 8999\.9\] s.*got None"),
        (Fault("none", t_f_s=5.0), "takes no t_f_s"),
    ],
)
def test_bad_faults_raise_value_error_naming_allowed_values(case, fault, message):
    with pytest.raises(ValueError, match=message):
        fault.validate(case)


@pytest.mark.parametrize(
    "bad", [math.nan, math.inf, -math.inf, "0.2", np.float32("nan"), True, np.bool_(False)]
)
def test_non_finite_numbers_are_refused(bad):
    with pytest.raises(ValueError, match="fault magnitude must be a finite number, got"):
        Fault("leakage", component=1, magnitude=bad, t_f_s=10.0)
    with pytest.raises(ValueError, match="fault t_f_s must be a finite number, got"):
        Fault("leakage", component=1, magnitude=0.1, t_f_s=bad)


@pytest.mark.parametrize("bad", [True, 7.0, np.float64(7.0), "7", np.bool_(True)])
def test_non_integer_components_are_refused(bad):
    with pytest.raises(ValueError, match=r"component \(leakage\) must be an int, got"):
        Fault("leakage", component=bad, magnitude=0.1, t_f_s=10.0)


def test_numpy_scalars_are_accepted_and_stored_as_python_values(case):
    """A stored campaign row gives np.int64 components and numpy floats (issue 9.3)."""
    f = Fault(
        np.str_("leakage"),
        component=np.int64(7),
        magnitude=np.float32(0.25),  # exactly representable: compares equal below
        t_f_s=np.float64(3071.6),
    )
    f.validate(case)
    plain = Fault("leakage", component=7, magnitude=0.25, t_f_s=3071.6)
    assert f == plain and hash(f) == hash(plain)
    assert type(f.kind) is str and type(f.component) is int
    assert type(f.magnitude) is float and type(f.t_f_s) is float
    assert repr(f) == repr(plain)  # no np.int64(7) in reports
    assert f.kernel_values(0.1, 90_000) == plain.kernel_values(0.1, 90_000)
    w = Fault(
        "rw_friction",
        component=np.uint8(3),
        coulomb_magnitude=np.float32(2.0),
        viscous_magnitude=np.int64(14),
        t_f_s=np.int32(2091),
    )
    w.validate(case)
    assert (w.component, w.coulomb_magnitude, w.viscous_magnitude, w.t_f_s) == (
        3,
        2.0,
        14.0,
        2091.0,
    )


def test_numpy_scalars_out_of_range_are_shown_plainly(case):
    with pytest.raises(ValueError) as err:
        Fault("leakage", component=np.int64(13), magnitude=0.1, t_f_s=10.0).validate(case)
    assert "got 13" in str(err.value) and "np." not in str(err.value)
    with pytest.raises(ValueError) as err:
        Fault("rw_tachometer", component=1, magnitude=np.float32(3.5), t_f_s=10.0).validate(case)
    assert str(err.value).endswith("in (1, 3], got 3.5")


def test_a_stored_campaign_row_resimulates_its_fault(case):
    """The row's own numpy values go straight into Fault (issue 9.3)."""
    from aocs.montecarlo.sampling import sample_runs

    row = sample_runs("rw_tachometer", 1, 2019, case).iloc[0]
    assert isinstance(row["component"], np.integer)  # what the user had in hand
    f = Fault(
        row["kind"], component=row["component"], magnitude=row["magnitude"], t_f_s=row["t_f_s"]
    )
    f.validate(case)
    assert f.component == int(row["component"]) and f.t_f_s == float(row["t_f_s"])


def test_t_f_upper_bound_follows_the_case(case):
    """Accepted t_f: the fault acts from a step of the run, 0 < t_f <= t_end - dt."""
    short = case.with_values({"simulation.t_end_s": 100.0})
    n = short.simulation.n_steps
    last = Fault("rw_friction", component=1, coulomb_magnitude=2, viscous_magnitude=5, t_f_s=99.9)
    last.validate(short)
    assert last.kernel_values(0.1, n)[4] == n - 1  # acts on the last step, and only there
    for t_f in (99.95, 100.0, 150.0):
        late = dataclasses.replace(last, t_f_s=t_f)
        assert late.kernel_values(0.1, n)[4] == n  # never acts: why it is refused
        with pytest.raises(ValueError, match=r"\(0, 99\.9\] s .*t_end = 100 s"):
            late.validate(short)
    early = dataclasses.replace(last, t_f_s=150.0)
    early.validate(case)  # within the shipped 9000-s run


def test_simulate_refuses_bad_input_before_any_computation(monkeypatch):
    """The checks run before the scenario or the kernel is touched."""
    import aocs.simulation as sim

    def boom(*args, **kwargs):
        raise AssertionError("computation started before validation")

    monkeypatch.setattr(sim, "scenario_for", boom)
    monkeypatch.setattr(sim, "run_closed_loop", boom)
    bad_calls = [
        dict(fault=Fault("leakage", component=99, magnitude=0.1, t_f_s=10.0)),
        dict(fault=Fault("loe", magnitude=0.9, t_f_s=10.0)),
        dict(fault=Fault("stuck_open", component=1, t_f_s=-1.0)),
        dict(fault="leakage"),
        dict(fault=Fault("leakage", component=2, magnitude=0.1, t_f_s=9000.0)),
        dict(seed=-1),
        dict(seed=1.5),
        dict(seed=True),
        dict(seed=np.float64(3.0)),
        dict(uncertain="yes"),
        dict(uncertain=1),
        dict(record_every=-2),
        dict(record_every=1.0),
        dict(record_every=np.int64(-1)),
        dict(record_covariance="no"),
        dict(fdi=0),
        dict(case="study_case.toml"),
        dict(calibration="default"),
    ]
    for kwargs in bad_calls:
        (name,) = kwargs
        with pytest.raises(ValueError, match=name if name != "fault" else None) as err:
            sim.simulate(**kwargs)
        assert "np." not in str(err.value)


def test_simulate_accepts_numpy_arguments(case):
    """Numpy ints and bools (a stored campaign row) give the same run as plain values."""
    fault = Fault(
        "rw_tachometer", component=np.int64(1), magnitude=np.float32(2.75), t_f_s=np.float64(100.0)
    )
    plain = aocs.simulate(
        Fault("rw_tachometer", component=1, magnitude=2.75, t_f_s=100.0),
        seed=7,
        case=case,
        record_every=0,
    )
    run = aocs.simulate(
        fault,
        seed=np.int64(7),
        uncertain=np.bool_(False),
        case=case,
        record_every=np.int64(0),
        fdi=np.bool_(True),
        record_covariance=np.bool_(False),
    )
    np.testing.assert_array_equal(run.x_final, plain.x_final)
    np.testing.assert_array_equal(run.fdi.first_cross, plain.fdi.first_cross)
    assert run.record_every == 0 and type(run.record_every) is int
    assert run.outcome() == plain.outcome()


def test_kernel_values_first_step(case):
    f = Fault("leakage", component=6, magnitude=0.216, t_f_s=3071.6)
    code, index, m1, m2, step = f.kernel_values(0.1, 90_000)
    assert (index, m1, step) == (5, 0.216, 30716)
    f = Fault(
        "rw_friction", component=3, coulomb_magnitude=2.95, viscous_magnitude=14.6, t_f_s=2091.05
    )
    code, index, m1, m2, step = f.kernel_values(0.1, 90_000)
    assert (index, m1, m2, step) == (2, 2.95, 14.6, 20911)
    assert Fault().kernel_values(0.1, 90_000)[4] == 90_000
