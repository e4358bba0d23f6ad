"""The study case's values are checked against their physical domains on the way in."""

import re
from importlib import resources

import numpy as np
import pytest

import aocs
from aocs.model.case import load_case


@pytest.fixture(scope="module")
def case():
    return load_case()


def test_shipped_case_loads_with_the_spec_values(case):
    # values of shared/study-case.md and Table 5.1, written out independently
    assert case.simulation.n_steps == 90_000
    assert case.wheels.torque_noise_Nm == 3e-3 and case.wheels.inertia_kg_m2 == 0.108
    assert case.spacecraft.mass_kg == 6752.0 and case.thrusters.count == 12
    assert case.sensors.star_tracker_count == 2 and case.fdi.arm_after_s == 60.0
    assert np.all(np.linalg.eigvalsh(case.spacecraft.inertia_kg_m2) > 0)
    # the shipped case passes through with_values unchanged
    assert case.with_values({}).fingerprint() == case.fingerprint()


J = [[190854.0, -86.0, -357.0], [-86.0, 173312.0, -5.0], [-357.0, -5.0, 28603.0]]

# (key, bad value, message: key, domain and value must all appear)
BAD = [
    ("wheels.torque_noise_Nm", float("nan"), r"non-negative \(a finite number >= 0\), got nan"),
    ("wheels.torque_noise_Nm", -1e-3, r"non-negative \(a finite number >= 0\), got -0\.001"),
    ("wheels.torque_noise_Nm", np.float32("inf"), r"got inf"),
    ("wheels.torque_noise_Nm", True, r"got True"),
    ("wheels.torque_noise_Nm", "3e-3", r"got '3e-3'"),
    ("wheels.coulomb_friction_Nm", -5e-3, r"non-negative"),
    ("wheels.inertia_kg_m2", 0.0, r"positive \(a finite number > 0\), got 0\.0"),
    ("wheels.torque_limit_Nm", -0.2, r"positive"),
    ("wheels.speed_limit_rad_s", 0.0, r"positive"),
    ("wheels.tilt_deg", 90.0, r"in \(0, 90\), got 90\.0"),
    ("wheels.viscous_exponent", 0.0, r"positive"),
    ("wheels.initial_speed_rad_s", [50.0, -50.0, 700.0, -50.0], r"within \+-wheels\.speed_limit"),
    ("wheels.initial_speed_rad_s", [50.0, -50.0, 50.0], r"shape \(4,\)"),
    ("spacecraft.mass_kg", -6752.0, r"positive \(a finite number > 0\), got -6752\.0"),
    ("spacecraft.mass_kg", np.nan, r"got nan"),
    ("spacecraft.inertia_kg_m2", [[1.0, 0, 0], [0, -1.0, 0], [0, 0, 1.0]], r"positive definite"),
    ("spacecraft.inertia_kg_m2", [[1.0, 0.5, 0], [0, 1.0, 0], [0, 0, 1.0]], r"symmetric"),
    ("spacecraft.inertia_kg_m2", [J[0], J[1], [-357.0, -5.0, np.nan]], r"inertia_kg_m2\[2\]\[2\]"),
    ("spacecraft.inertia_kg_m2", J[:2], r"shape \(3, 3\)"),
    ("spacecraft.initial_quaternion", [0.0, 0.0, 0.0, 2.0], r"unit norm"),
    ("spacecraft.disturbance_torque_Nm", [0.0, np.inf, 0.0], r"disturbance_torque_Nm\[1\]"),
    ("simulation.dt_s", 0.0, r"simulation\.dt_s must be positive"),
    ("simulation.t_end_s", -9000.0, r"positive"),
    ("simulation.t_end_s", 9000.05, r"multiple of simulation\.dt_s \(0\.1 s\), got 9000\.05"),
    ("thrusters.max_thrust_N", [1.2] * 11 + [-1.1], r"max_thrust_N\[11\] must be positive"),
    ("thrusters.max_thrust_N", [1.2] * 11, r"one entry per thruster, got 11, 12 and 12"),
    ("thrusters.max_thrust_N", [], r"non-empty list"),
    ("thrusters.force_noise_N", -5e-3, r"non-negative"),
    ("thrusters.cycle_s", 0.0, r"positive"),
    ("thrusters.on_time_quantum_s", 5.0, r"at most thrusters\.cycle_s \(3\.0 s\), got 5\.0"),
    ("thrusters.cant_deg", np.inf, r"a finite number, got inf"),
    ("thrusters.force_directions", [["t", 0, 1]] + [["s", 0, 1]] * 11, r"'s' or '-s', got 't'"),
    ("thrusters.force_directions", [[0, 0, 0]] + [["s", 0, 1]] * 11, r"\[0\] must be a non-zero"),
    ("sensors.star_tracker_count", 3, r"must be 2 .*got 3"),
    ("sensors.star_tracker_count", 2.0, r"must be an int >= 1, got 2\.0"),
    ("sensors.star_tracker_count", 0, r"must be an int >= 1, got 0"),
    ("sensors.star_tracker_noise_rad", [3.4e-6, -3.4e-6, 9.2e-6], r"noise_rad\[1\]"),
    ("sensors.rmu_noise_rad_s", np.nan, r"non-negative"),
    ("sensors.tachometer_noise_rad_s", -0.21, r"non-negative"),
    ("guidance.torque_budget_Nm", 0.0, r"positive"),
    ("guidance.sun_exclusion_deg", 180.0, r"in \[0, 180\)"),
    ("guidance.sun_direction_inertial", [-2.0, 0.0, 0.0], r"unit norm"),
    ("guidance.slews", [{"start_s": -1.0, "axes": "Y", "angles_deg": [3.0]}], r"\[0\]\.start_s"),
    ("guidance.slews", [{"start_s": 600.0, "axes": "YQ", "angles_deg": [1, 2]}], r"X, Y, Z"),
    ("guidance.slews", [{"start_s": 600.0, "axes": "YX", "angles_deg": [1.0]}], r"one angle"),
    (
        "guidance.slews",
        [{"start_s": 6.0, "axes": "Y", "angles_deg": [np.nan]}],
        r"angles_deg\[0\]",
    ),
    ("guidance.slews", [{"start_s": 6.0, "axes": "Y"}], r"a table with keys"),
    ("controller.crossover_rad_s", 0.0, r"positive"),
    ("controller.settling_s", -1.0, r"non-negative"),
    ("faults.loe_magnitude", [0.5, 0.2], r"low < high, got \[0\.5, 0\.2\]"),
    ("faults.leakage_magnitude", [0.0, 1.5], r"leakage_magnitude\[1\] .*in \[0, 1\]"),
    ("faults.t_f_s", [-10.0, 7000.0], r"t_f_s\[0\]"),
    ("faults.rw_tachometer_magnitude", [1.0], r"shape \(2,\)"),
    ("uncertainty.inertia_rel_sigma", -0.05, r"non-negative"),
    ("uncertainty.thruster_misalignment_deg", np.nan, r"non-negative"),
    ("fdi.glr_window_s", 0.0, r"positive"),
    ("fdi.arm_after_s", -60.0, r"non-negative"),
    ("fdi.initial_friction_sigma_Nm", 0.0, r"positive"),
    ("fdi.attitude_process_psd", -1e-12, r"non-negative"),
    ("fdi.threshold_rate", [40.0, 30.0, 0.0], r"threshold_rate\[2\] must be positive"),
    ("fdi.threshold_rate", [40.0, 30.0], r"shape \(3,\)"),
    ("fdi.threshold_attitude", -50.0, r"positive"),
]


@pytest.mark.parametrize(("key", "value", "message"), BAD, ids=[f"{k}={v!r}" for k, v, _ in BAD])
def test_with_values_refuses_values_outside_their_domain(case, key, value, message):
    with pytest.raises(ValueError, match=message) as err:
        case.with_values({key: value})
    text = str(err.value)
    assert text.startswith(key), text  # the key is named first
    assert "np." not in text  # values in plain Python form


def _shipped_text() -> str:
    return resources.files("aocs").joinpath("data/study_case.toml").read_text()


def _edited(tmp_path, old: str, new: str):
    text = _shipped_text()
    assert text.count(old) == 1, old
    path = tmp_path / "case.toml"
    path.write_text(text.replace(old, new))
    return path


@pytest.mark.parametrize(
    ("old", "new", "message"),
    [
        ("torque_noise_Nm = 3.0e-3", "torque_noise_Nm = nan", r"^wheels\.torque_noise_Nm .*nan"),
        ("torque_noise_Nm = 3.0e-3", "torque_noise_Nm = -3.0e-3", r"^wheels\.torque_noise_Nm"),
        ("mass_kg = 6752.0", "mass_kg = -6752.0", r"^spacecraft\.mass_kg must be positive"),
        ("mass_kg = 6752.0", "mass_kg = true", r"^spacecraft\.mass_kg .*got True"),
        ("t_end_s = 9000.0", "t_end_s = 9000.05", r"^simulation\.t_end_s must be a positive mul"),
        ("star_tracker_count = 2", "star_tracker_count = 2.5", r"must be an int >= 1, got 2\.5"),
        (
            "mass_kg = 6752.0",
            "mass_kg = 6752.0\nmass_g = 1.0",
            r"unknown parameter 'spacecraft\.m",
        ),
        ("mass_kg = 6752.0\n", "", r"lacks 'spacecraft\.mass_kg'"),
        ("[controller]", "[controler]", r"unknown study case section 'controler'"),
        (
            '"wheels.torque_noise_Nm" = ',
            '"wheels.torque_noise" = ',
            r"\[reconstructed\] entries .*'wheels\.torque_noise'",
        ),
    ],
)
def test_load_case_refuses_a_file_with_bad_values(tmp_path, old, new, message):
    with pytest.raises(ValueError, match=message):
        load_case(_edited(tmp_path, old, new))


def test_an_edited_file_with_good_values_loads(tmp_path):
    path = _edited(tmp_path, "torque_noise_Nm = 3.0e-3", "torque_noise_Nm = 0")
    assert load_case(path).wheels.torque_noise_Nm == 0.0  # an int is a number


def test_with_values_accepts_numpy_values_and_stores_plain_ones(case):
    changed = case.with_values(
        {
            "wheels.torque_noise_Nm": np.float32(0.5),
            "sensors.star_tracker_count": np.int64(2),
            "fdi.threshold_rate": np.array([40.0, 30.0, 25.0]),
            "spacecraft.mass_kg": np.int64(7000),
            "faults.t_f_s": (np.float64(0.0), np.float32(6000.0)),
        }
    )
    assert changed.wheels.torque_noise_Nm == 0.5 and type(changed.wheels.torque_noise_Nm) is float
    assert changed.sensors.star_tracker_count == 2
    assert type(changed.sensors.star_tracker_count) is int
    assert changed.fdi.threshold_rate == (40.0, 30.0, 25.0)
    assert changed.spacecraft.mass_kg == 7000.0 and changed.faults.t_f_s == (0.0, 6000.0)
    # the boundary values of the domains are accepted
    edge = case.with_values(
        {
            "wheels.torque_noise_Nm": 0.0,
            "uncertainty.inertia_rel_sigma": 0.0,
            "fdi.arm_after_s": 0.0,
            "simulation.t_end_s": 0.1,
            "faults.leakage_magnitude": [0.0, 1.0],
        }
    )
    assert edge.simulation.n_steps == 1


def test_a_bad_value_is_refused_before_any_simulation(case):
    """The issue's NaN torque noise never reaches simulate: it cannot be put in a case."""
    with pytest.raises(ValueError, match=re.escape("wheels.torque_noise_Nm must be")):
        aocs.simulate(seed=1, case=case.with_values({"wheels.torque_noise_Nm": float("nan")}))
