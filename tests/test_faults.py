"""Fault definitions and the validation of bad input (3.1.4, Table 5.3)."""

import math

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
        Fault("leakage", component=12, magnitude=0.5, t_f_s=9000.0),  # closed upper ends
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
        (Fault("leakage", component=1, magnitude=0.0, t_f_s=10.0), r"\(0, 0\.5\]"),
        (Fault("leakage", component=1, magnitude=0.51, t_f_s=10.0), r"\(0, 0\.5\]"),
        (Fault("loe", magnitude=0.6, t_f_s=10.0), r"\(0, 0\.5\]"),
        (Fault("rw_tachometer", component=1, magnitude=1.0, t_f_s=10.0), r"\(1, 3\]"),
        (
            Fault(
                "rw_friction",
                component=1,
                coulomb_magnitude=9.5,
                viscous_magnitude=2.0,
                t_f_s=10.0,
            ),
            r"coulomb_magnitude must be in \(1, 9\]",
        ),
        (
            Fault(
                "rw_friction",
                component=1,
                coulomb_magnitude=2.0,
                viscous_magnitude=21.0,
                t_f_s=10.0,
            ),
            r"viscous_magnitude must be in \(1, 20\]",
        ),
        (
            Fault("rw_friction", component=1, magnitude=2.0, t_f_s=10.0),
            "takes coulomb_magnitude, viscous_magnitude",
        ),
        (Fault("stuck_closed", component=1, magnitude=0.2, t_f_s=10.0), "takes no magnitude"),
        (Fault("leakage", component=1, magnitude=0.1, t_f_s=0.0), r"\(0, 9000\] s"),
        (Fault("leakage", component=1, magnitude=0.1, t_f_s=9000.1), r"\(0, 9000\] s"),
        (Fault("leakage", component=1, magnitude=0.1), r"\(0, 9000\] s"),
        (Fault("none", t_f_s=5.0), "takes no t_f_s"),
    ],
)
def test_bad_faults_raise_value_error_naming_allowed_values(case, fault, message):
    with pytest.raises(ValueError, match=message):
        fault.validate(case)


@pytest.mark.parametrize("bad", [math.nan, math.inf, -math.inf, "0.2"])
def test_non_finite_numbers_are_refused(bad):
    with pytest.raises(ValueError, match="finite number"):
        Fault("leakage", component=1, magnitude=bad, t_f_s=10.0)
    with pytest.raises(ValueError, match="finite number"):
        Fault("leakage", component=1, magnitude=0.1, t_f_s=bad)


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
        dict(seed=-1),
        dict(seed=1.5),
        dict(uncertain="yes"),
        dict(record_every=-2),
    ]
    for kwargs in bad_calls:
        with pytest.raises(ValueError):
            sim.simulate(**kwargs)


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
