import numpy as np
import pandas as pd
import pytest
from scipy import stats

import aocs
from aocs.core import isolation as rule
from aocs.core.wheels import friction_torque
from aocs.fdi.estimator import estimator_model
from aocs.fdi.isolation import (
    ISOLATION_LOG_S,
    LABELS,
    MOMENTUM_TEST_QUANTILE,
    RESIDUAL_GROUPS,
    RESIDUAL_NAMES,
    equipment_of,
    fault_type_of,
    friction_shown,
    isolate,
    isolate_sequence,
    isolation_log_steps,
    momentum_balance_noise,
    signature_matrix,
)
from aocs.thesis import SAMPLE_FAULTS, SAMPLE_SEED


def fired_of(*names):
    v = np.zeros(17, dtype=bool)
    for n in names:
        v[RESIDUAL_NAMES.index(n)] = True
    return v


def test_names_and_groups():
    assert len(RESIDUAL_NAMES) == 17
    assert RESIDUAL_NAMES[:9] == (
        "att1_x", "att1_y", "att1_z", "att2_x", "att2_y", "att2_z", "rate_x", "rate_y", "rate_z"
    )  # fmt: skip
    assert RESIDUAL_NAMES[9] == "wheel1_speed" and RESIDUAL_NAMES[12] == "wheel4_speed"
    assert RESIDUAL_NAMES[13] == "wheel1_friction" and RESIDUAL_NAMES[16] == "wheel4_friction"
    assert RESIDUAL_GROUPS == {
        "attitude": (0, 1, 2, 3, 4, 5),
        "rate": (6, 7, 8),
        "wheel_speed": (9, 10, 11, 12),
        "wheel_friction": (13, 14, 15, 16),
    }


def test_signature_matrix_table_4_1():
    m = signature_matrix()
    assert list(m.index) == list(RESIDUAL_NAMES)
    assert list(m.columns) == [
        "thrusters",
        "rw1_tachometer", "rw2_tachometer", "rw3_tachometer", "rw4_tachometer",
        "rw1_friction", "rw2_friction", "rw3_friction", "rw4_friction",
    ]  # fmt: skip
    assert set(np.unique(m.to_numpy())) == {0, 1}
    assert m.to_numpy().dtype.kind == "i"
    # written out independently of the module
    expected = {"thrusters": ["rate_x", "rate_y", "rate_z"]}
    for i in range(1, 5):
        expected[f"rw{i}_tachometer"] = [f"wheel{i}_speed", f"wheel{i}_friction"]
        expected[f"rw{i}_friction"] = [f"wheel{i}_friction"]
    for col, rows in expected.items():
        assert sorted(m.index[m[col] == 1]) == sorted(rows), col
    assert (m.iloc[:6] == 0).all().all()  # attitude not used


def test_each_column_isolates_to_itself():
    m = signature_matrix()
    for col in m.columns:
        assert isolate(m[col].to_numpy().astype(bool)) == col


@pytest.mark.parametrize(
    ("names", "label"),
    [
        (("rate_x",), "thrusters"),
        (("rate_y", "rate_z"), "thrusters"),
        (("rate_x", "att1_x", "att2_y"), "thrusters"),
        (("wheel3_friction",), "rw3_friction"),
        (("wheel1_speed", "wheel1_friction"), "rw1_tachometer"),
        (("wheel4_speed", "wheel4_friction", "rate_z"), "rw4_tachometer"),
        (("wheel2_friction", "rate_x"), "rw2_friction"),  # rate: don't care for wheels
        (("att1_x", "att2_z"), "unknown"),
        ((), "unknown"),
        (("wheel1_friction", "wheel2_friction"), "unknown"),
        (("wheel1_speed", "wheel2_friction"), "unknown"),
        (("wheel2_speed",), "unknown"),  # speed without friction matches nothing
        (("wheel1_speed", "wheel1_friction", "wheel3_friction"), "unknown"),
        (("rate_x", "wheel1_friction", "wheel3_friction"), "unknown"),
    ],
)
def test_thesis_cases(names, label):
    assert isolate(fired_of(*names)) == label


def test_isolate_rejects_bad_shape():
    with pytest.raises(ValueError):
        isolate(np.zeros(16, dtype=bool))


def held_log(first: np.ndarray, start: int, steps: int) -> np.ndarray:
    """The isolation log of decisions that stay 1 from each residual's first crossing on."""
    k = start + np.arange(steps)[:, None]
    return (first >= 0) & (k >= first)


def test_the_first_matching_decision_vector_decides():
    first = np.full(17, -1)
    first[RESIDUAL_NAMES.index("rate_x")] = 1000  # first alarm
    first[RESIDUAL_NAMES.index("rate_y")] = 1010
    first[RESIDUAL_NAMES.index("wheel2_friction")] = 1011  # the rates' signature came first
    first[RESIDUAL_NAMES.index("att1_x")] = 999  # attitude: not used for isolation
    label, fired = isolate_sequence(held_log(first, 1000, 100))
    np.testing.assert_array_equal(fired, fired_of("att1_x", "rate_x"))
    assert isolate(fired) == "thrusters" and label == "thrusters"
    # a wheel residual crossing with the first alarm decides for the wheel
    first[RESIDUAL_NAMES.index("wheel2_friction")] = 1000
    assert isolate_sequence(held_log(first, 1000, 100))[0] == "rw2_friction"
    # nothing logged: unknown, no residual
    label, fired = isolate_sequence(np.zeros((100, 17), dtype=bool))
    assert label == "unknown" and not fired.any()


def test_log_reaches_past_the_stuck_open_lag():
    # the thesis' stuck-open friction GLRs crossed 1.5 s after the rate GLRs (5.3.5): the
    # rate-only vector decides before them, and the log is much longer than the lag
    assert ISOLATION_LOG_S > 1.5
    assert isolation_log_steps(0.1) == 100
    first = np.full(17, -1)
    first[RESIDUAL_NAMES.index("rate_z")] = 500
    first[RESIDUAL_NAMES.index("wheel1_friction")] = 515
    first[RESIDUAL_NAMES.index("wheel3_friction")] = 515
    assert isolate_sequence(held_log(first, 500, isolation_log_steps(0.1)))[0] == "thrusters"


def test_label_codes_of_the_kernel_rule():
    assert LABELS[rule.THRUSTERS] == "thrusters" and LABELS[rule.UNKNOWN] == "unknown"
    assert len(LABELS) == rule.UNKNOWN + 1
    for w in range(1, 5):
        assert LABELS[rule.TACHOMETER + w - 1] == f"rw{w}_tachometer"
        assert LABELS[rule.FRICTION + w - 1] == f"rw{w}_friction"


def _reference_isolate(fired: np.ndarray) -> str:
    """Table 4.1 read independently: signature columns compared with the wheel part."""
    m = signature_matrix()
    wheel_rows = [n for n in RESIDUAL_NAMES if n.startswith("wheel")]
    f = pd.Series(fired, index=list(RESIDUAL_NAMES))
    if not f[wheel_rows].any():
        return "thrusters" if f[["rate_x", "rate_y", "rate_z"]].any() else "unknown"
    for col in m.columns[1:]:
        if (f[wheel_rows].to_numpy() == m.loc[wheel_rows, col].astype(bool).to_numpy()).all():
            return col
    return "unknown"


def test_kernel_signature_matching_equals_table_4_1_on_random_vectors():
    rng = np.random.default_rng(11)
    # sparse random vectors: every pattern class (none, rates, one wheel, several) occurs
    vectors = rng.random((4000, 17)) < rng.choice([0.02, 0.08, 0.2], size=(4000, 1))
    for v in vectors:
        assert isolate(v) == _reference_isolate(v)


def test_equipment_and_type():
    assert equipment_of("thrusters") == "thrusters"
    assert equipment_of("rw3_friction") == "rw3"
    assert equipment_of("rw4_tachometer") == "rw4"
    assert equipment_of("unknown") == "unknown"
    assert fault_type_of("thrusters") == "thruster"
    assert fault_type_of("rw2_friction") == "friction"
    assert fault_type_of("rw1_tachometer") == "tachometer"
    assert fault_type_of("unknown") == "unknown"
    assert set(LABELS) == set(signature_matrix().columns) | {"unknown"}
    with pytest.raises(ValueError):
        equipment_of("rw5_friction")
    with pytest.raises(ValueError):
        fault_type_of("thruster")


def _log(*rows):
    out = np.zeros((len(rows), 17), dtype=bool)
    for k, names in enumerate(rows):
        for n in names:
            out[k, RESIDUAL_NAMES.index(n)] = True
    return out


def test_isolate_sequence_takes_the_first_matching_decision_vector():
    log = _log(["rate_x"], ["rate_x", "wheel1_speed", "wheel3_friction"])
    assert isolate_sequence(log)[0] == "thrusters"
    log = _log(["wheel2_speed"], ["wheel2_speed", "wheel2_friction", "rate_y"])
    assert isolate_sequence(log)[0] == "rw2_tachometer"


def test_isolate_sequence_falls_back_to_the_first_symptoms():
    # a tachometer fault whose coupling reaches wheel 4 before wheel 2's friction residual
    log = _log(["wheel2_speed"], ["wheel2_speed", "rate_y"], ["wheel2_speed", "wheel4_speed"])
    assert isolate_sequence(log)[0] == "rw2_tachometer"
    log = _log(["att1_x"], ["wheel3_friction", "wheel1_friction"])
    assert isolate_sequence(log)[0] == "unknown"  # two wheels at once: no single wheel
    assert isolate_sequence(_log(["att1_x"], ["att2_y"]))[0] == "unknown"


def test_a_thrusters_match_gives_way_to_a_friction_the_balances_show():
    """Issue 12: rate first, then wheel 2's friction; the balances decide which answers."""
    log = _log(["rate_y"], ["rate_y", "wheel2_friction"], ["rate_y", "wheel2_friction"])
    none = np.zeros(4, dtype=bool)
    wheel2 = np.array([False, True, False, False])
    assert isolate_sequence(log)[0] == "thrusters"  # Table 4.1 alone: the first match
    assert isolate_sequence(log, none)[0] == "thrusters"
    label, fired = isolate_sequence(log, wheel2)
    assert label == "rw2_friction" and fired[RESIDUAL_NAMES.index("wheel2_friction")]
    # a balance that shows another wheel, or a later match of a tachometer, changes nothing
    assert isolate_sequence(log, np.array([True, False, False, False]))[0] == "thrusters"
    tacho = _log(["rate_y"], ["wheel2_speed", "wheel2_friction"])
    assert isolate_sequence(tacho, wheel2)[0] == "thrusters"
    # and a log whose first match is a wheel's is read as before
    first = _log(["wheel2_friction"], ["rate_y"])
    assert isolate_sequence(first, wheel2)[0] == "rw2_friction"


def test_friction_shown_reads_each_balance_against_its_noise(case):
    """The wheel's own change must be significant, the body's not (χ² of the noise model)."""
    body, wheels = momentum_balance_noise(case, 100)
    chi1 = stats.chi2.ppf(MOMENTUM_TEST_QUANTILE, 1)
    chi3 = stats.chi2.ppf(MOMENTUM_TEST_QUANTILE, 3)
    balance = np.zeros((2, 7))
    just_below = 0.99 * np.sqrt(chi1 * wheels[2])
    balance[1, 5] = just_below
    assert not friction_shown(balance, case, 100).any()
    balance[1, 5] = just_below / 0.98
    assert friction_shown(balance, case, 100).tolist() == [False, False, True, False]
    # an external torque error of the body's own χ²₃ threshold vetoes it
    direction = np.array([1.0, -2.0, 0.5])
    scale = np.sqrt(chi3 / (direction @ np.linalg.solve(body, direction)))
    balance[1, :3] = 1.01 * scale * direction
    assert not friction_shown(balance, case, 100).any()
    balance[1, :3] = 0.99 * scale * direction
    assert friction_shown(balance, case, 100)[2]
    balance[1, 0] = np.nan
    assert not friction_shown(balance, case, 100).any()


# ------------------------------------------------------------- faults before arming (9.3)
# These run the closed loop: the decision log is kept by the kernel (aocs.core.closed_loop).

ARM_FAULTS = [
    (aocs.Fault("stuck_open", component=3, t_f_s=30.0), "thrusters"),
    (aocs.Fault("leakage", component=6, magnitude=0.216, t_f_s=30.0), "thrusters"),
    (aocs.Fault("rw_tachometer", component=1, magnitude=2.743, t_f_s=30.0), "rw1_tachometer"),
]


@pytest.fixture(scope="module")
def case():
    return aocs.load_case()


@pytest.mark.parametrize(("fault", "label"), ARM_FAULTS, ids=[f.kind for f, _ in ARM_FAULTS])
def test_fault_before_arming_is_isolated_from_its_own_first_crossing(case, fault, label):
    """A fault at 30 s, before the 60-s arming: alarm held until arming, isolation from the
    fault's first rate/wheel crossing, not from the arming step (where it matches nothing)."""
    run = aocs.simulate(fault, seed=SAMPLE_SEED, case=case, record_every=1)
    out = run.outcome()
    dt = case.simulation.dt_s
    arm = round(case.fdi.arm_after_s / dt)
    effect = round(out["first_effect_s"] / dt)
    assert effect == 300 < arm
    # detection is unchanged: the alarm is raised at arming, no decision before it
    assert out["detected"] and out["first_alarm_s"] == pytest.approx(case.fdi.arm_after_s)
    assert not run.traces.decision[:arm].any()
    # the reason for the change: at arming the fault has spread to several wheels' residuals
    at_arm = run.traces.decision[arm] > 0.5
    assert isolate(at_arm) == "unknown"
    assert at_arm[list(RESIDUAL_GROUPS["wheel_speed"])].sum() >= 2
    # the log, rebuilt from the recorded GLRs: unheld decisions g >= Υ, opened by the first
    # rate or wheel crossing at or after the fault's effect
    raw = run.traces.glr >= run.calibration.thresholds
    start = effect + int(np.flatnonzero(raw[effect:arm, 6:].any(axis=1))[0])
    assert int(run.fdi.log_start[0]) == start < arm
    n = run.fdi.decision_log.shape[0]
    np.testing.assert_array_equal(run.fdi.decision_log > 0.5, raw[start : start + n])
    print(f"\n{fault.kind} at 30 s: log from {start * dt:.1f} s, isolated as {out['isolated_as']}")
    assert out["isolated_as"] == label and out["equipment_isolated"]


def test_fault_after_arming_log_opens_at_its_first_alarm(case):
    """Unchanged for a fault after arming: the log is the armed decisions from its first alarm."""
    run = aocs.simulate(SAMPLE_FAULTS["stuck_open"], seed=SAMPLE_SEED, case=case, record_every=1)
    out = run.outcome()
    dt = case.simulation.dt_s
    effect = round(out["first_effect_s"] / dt)
    assert effect > round(case.fdi.arm_after_s / dt)
    lam = run.traces.decision > 0.5
    start = effect + int(np.flatnonzero(lam[effect:].any(axis=1))[0])
    assert int(run.fdi.log_start[0]) == start == round(out["first_alarm_s"] / dt)
    n = run.fdi.decision_log.shape[0]
    np.testing.assert_array_equal(run.fdi.decision_log > 0.5, lam[start : start + n])
    assert out["isolated_as"] == "thrusters"


def test_fault_in_the_first_seconds_may_be_taken_up_by_the_friction_estimates(case):
    """Stated property (aocs.model.faults.Fault): while the friction estimates converge from zero
    (4.30), a thruster leak in the first seconds is taken up by a wheel's friction state, and
    its friction residual crosses first; from a few seconds on it is isolated right."""
    early = aocs.Fault("leakage", component=2, magnitude=0.05, t_f_s=0.1)
    run = aocs.simulate(early, seed=SAMPLE_SEED, case=case, record_every=1)
    free = aocs.simulate(seed=SAMPLE_SEED, case=case, record_every=1)
    out = run.outcome()
    assert out["detected"] and out["isolated_as"] == "rw1_friction"
    assert out["fired"] == "wheel1_friction" and not out["equipment_isolated"]
    start = int(run.fdi.log_start[0])
    shift = run.traces.estimate[start, 10:14] - free.traces.estimate[start, 10:14]
    # wheel 1's friction estimate moved by several times the Coulomb friction (5 mN m)
    assert abs(shift[0]) > 2 * case.wheels.coulomb_friction_Nm
    assert np.argmax(np.abs(shift)) == 0
    later = aocs.Fault("leakage", component=2, magnitude=0.05, t_f_s=10.0)
    assert (
        aocs.simulate(later, seed=SAMPLE_SEED, case=case, record_every=0).outcome()["isolated_as"]
        == "thrusters"
    )


REDECIDED = [
    (aocs.Fault(), False),
    (aocs.Fault(), True),  # uncertain: false alarms, so a log to compare
    (SAMPLE_FAULTS["leakage"], False),
    (SAMPLE_FAULTS["rw_tachometer"], True),
    (aocs.Fault("stuck_open", component=3, t_f_s=30.0), False),  # before arming
]


@pytest.mark.parametrize(("fault", "uncertain"), REDECIDED, ids=lambda v: getattr(v, "kind", v))
def test_recorded_redecision_equals_the_kernel(case, fault, uncertain):
    """The rule on the recorded g(k) gives the kernel's own first crossings and log."""
    from aocs.fdi.outcome import first_effect_step

    run = aocs.simulate(fault, seed=SAMPLE_SEED, case=case, record_every=1, uncertain=uncertain)
    dt = case.simulation.dt_s
    effect = first_effect_step(fault, run._scenario.schedule, dt)
    first, log, start = rule.redecide_recorded(
        run.traces.glr,
        run.calibration.thresholds,
        round(case.fdi.arm_after_s / dt),
        fault.kernel_values(dt, case.simulation.n_steps)[4],
        0 if effect is None else effect,
        isolation_log_steps(dt),
    )
    np.testing.assert_array_equal(first, run.fdi.first_cross)
    assert int(start[0]) == int(run.fdi.log_start[0])
    np.testing.assert_array_equal(log, run.fdi.decision_log)
    if fault.kind != "none" or uncertain:
        assert int(start[0]) >= 0  # the comparison covered a log


# ------------------------------------------------------- the momentum balances (issue 12)
# Independent truth: the truth dynamics conserve the total angular momentum but for the
# external torques (3.17)-(3.18), and the wheel obeys (3.11) with its true friction; the
# noise is the sensors' specification (momentum_balance_noise).

WINDOW = 100  # the decision log's 10 s


def _window_changes(run, starts):
    b = run.traces.momentum_balance
    return b[starts + WINDOW] - b[starts]


def test_fault_free_balances_move_by_their_noise_alone(case):
    """Non-overlapping 10-s windows of a fault-free run: χ² means of 3 (body), 1 (wheels)."""
    run = aocs.simulate(seed=4, record_every=1)
    starts = np.arange(600, 89_000, WINDOW)
    y = _window_changes(run, starts)
    body, wheels = momentum_balance_noise(case, WINDOW)
    chi_body = np.einsum("ka,ka->k", y[:, :3], np.linalg.solve(body, y[:, :3].T).T)
    chi_wheels = y[:, 3:] ** 2 / wheels
    print(
        f"\n[balances] χ² means: body {chi_body.mean():.2f}, wheels {chi_wheels.mean(0).round(2)}"
    )
    assert 2.5 < chi_body.mean() < 3.6
    assert np.all((0.8 < chi_wheels.mean(0)) & (chi_wheels.mean(0) < 1.25))
    # the test's quantile: about one window in 1000 beyond it
    assert (chi_body > stats.chi2.ppf(MOMENTUM_TEST_QUANTILE, 3)).mean() < 0.01


def test_a_leak_shows_in_the_body_balance_a_friction_fault_in_its_wheels(case):
    """The balances' changes equal the truth's missing torques, integrated, within noise."""
    dt = case.simulation.dt_s
    body, wheels = momentum_balance_noise(case, WINDOW)
    leak = aocs.simulate(aocs.Fault("leakage", 5, 0.1, t_f_s=3000.0), seed=2, record_every=1)
    tr = leak.traces
    model = estimator_model(case)
    commanded = leak._scenario.schedule[: tr.rcs_torque.shape[0]] @ model.thrust_torque
    starts = np.arange(30_000, 31_000, WINDOW)
    y = _window_changes(leak, starts)
    for s, change in zip(starts, y, strict=True):
        missing = (tr.rcs_torque[s : s + WINDOW] - commanded[s : s + WINDOW]).sum(0) * dt
        assert np.abs(missing).max() > 10 * np.sqrt(body.diagonal().max())  # a real signal
        np.testing.assert_allclose(change[:3], missing, atol=5 * np.sqrt(body.diagonal()).max())
        assert np.all(np.abs(change[3:]) < 5 * np.sqrt(wheels))  # the wheels keep to (3.11)
    fault = aocs.Fault(
        "rw_friction", 3, coulomb_magnitude=6.0, viscous_magnitude=2.0, t_f_s=3000.0
    )
    wheel = aocs.simulate(fault, seed=2, record_every=1)
    tr = wheel.traces
    w = case.wheels
    nominal = np.vectorize(friction_torque)(  # the model's friction at the true speed
        tr.wheel_speed, w.coulomb_friction_Nm, w.viscous_friction_Nm, w.viscous_exponent, 1.0, 1.0
    )
    y = _window_changes(wheel, starts)
    for s, change in zip(starts, y, strict=True):
        missing = (tr.friction[s : s + WINDOW, 2] - nominal[s : s + WINDOW, 2]).sum() * dt
        assert abs(missing) > 5 * np.sqrt(wheels[2])
        assert abs(change[5] - missing) < 5 * np.sqrt(wheels[2])
        assert np.all(np.abs(np.delete(change[3:], 2)) < 5 * np.sqrt(wheels[0]))
        chi_body = change[:3] @ np.linalg.solve(body, change[:3])
        assert chi_body < stats.chi2.ppf(MOMENTUM_TEST_QUANTILE, 3)  # internal: H kept


def _reference_log(g, thresholds, armed, log_steps):
    """The log rule (4.38) of one threshold vector, step by step in plain Python."""
    start, log = -1, np.zeros((log_steps, g.shape[1]))
    for k in range(g.shape[0]):
        fired = g[k] >= thresholds
        if start < 0:
            openers = range(0 if armed[k] else 6, 17)  # before arming: rate and wheel only
            if any(fired[i] for i in openers):
                start = k
        if start >= 0 and k - start < log_steps:
            log[k - start] = fired
    return start, log


def test_the_stacked_logs_each_follow_the_rule_of_their_own_thresholds():
    # one stack for the calibrated Υ and every kept scale (issue 13): each log must be the
    # one its own thresholds make, whatever the others do, including logs that fill up,
    # logs opened before arming by a rate or wheel residual only, and logs never opened
    rng = np.random.default_rng(20261224)
    n_steps, log_steps = 400, 30
    g = rng.exponential(1.0, (n_steps, 17))
    g[150:, 4] += 6.0  # an attitude residual that would open every log, were it armed
    g[260:, 7] += 3.0  # a rate residual after arming
    armed = np.arange(n_steps) >= 200
    scales = np.array([0.8, 1.0, 1.5, 2.5, 40.0])
    thresholds = np.ascontiguousarray(scales[:, None] * np.full(17, 5.0))
    logs = np.zeros((scales.size, log_steps, 17))
    starts = np.full(scales.size, -1, dtype=np.int64)
    for k in range(n_steps):
        rule.log_decisions(k, g[k], thresholds, bool(armed[k]), logs, starts)
    opened = 0
    for j in range(scales.size):
        start, log = _reference_log(g, thresholds[j], armed, log_steps)
        assert starts[j] == start
        np.testing.assert_array_equal(logs[j], log)
        opened += start >= 0
    assert 0 < opened < scales.size  # the largest scale's log never opens
