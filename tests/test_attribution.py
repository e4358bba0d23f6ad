"""The attribution of the uncertain false alarms to each uncertainty source (issue 12).

The source switches are checked field by field against the full draw, and through the
plant truth the kernel is given; the per-run summaries against the kernel's own GLR maxima
and first crossings and against the slew windows read directly; the table against its
definition (rate = count / runs, a Wilson interval around it).
"""

from __future__ import annotations

import dataclasses
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

import aocs
from aocs._cache import code_fingerprint
from aocs.fdi.calibration import default_calibration
from aocs.fdi.isolation import RESIDUAL_GROUPS, RESIDUAL_NAMES
from aocs.model.scenario import scenario_for
from aocs.model.uncertainty import UNCERTAINTY_SOURCES, draw_uncertainty, nominal_uncertainty
from aocs.montecarlo import attribution as att
from aocs.montecarlo.sampling import run_seed
from aocs.simulation import _loop_params

#: Which field(s) of an Uncertainty each source owns (written out here, independently of
#: Uncertainty.restricted_to): the field, and the index into it (None: the whole field).
OWNED = {
    "inertia": [("inertia_rel_error", None)],
    "star_tracker_1": [("star_tracker_angles_rad", 0)],
    "star_tracker_2": [("star_tracker_angles_rad", 1)],
    "rate_unit": [("rmu_angle_rad", None)],
    "wheels": [("wheel_angles_rad", None)],
    "thrusters": [("thruster_angles_rad", None)],
}
#: The misalignment axes: drawn, kept whatever the sources (an angle of 0 turns nothing).
AXES = (
    "star_tracker_axes",
    "rmu_axis",
    "wheel_rotation_axes",
    "thruster_rotation_axes",
)
SEED = run_seed(2019, "none", 0)


@pytest.fixture(scope="module")
def case():
    return aocs.load_case()


def _parts(u, field):
    """(index, value) of every element of a field; a scalar field is one element."""
    value = np.atleast_1d(np.asarray(getattr(u, field), dtype=float))
    return list(enumerate(value))


def assert_only(restricted, full, sources):
    """Every field of ``restricted``: the full draw's where a source in ``sources`` owns
    it (or an axis), zero elsewhere."""
    fields = {f.name for f in dataclasses.fields(full)}
    owned = {(name, i) for s in OWNED for name, i in OWNED[s]}
    assert fields == {name for name, _ in owned} | set(AXES)  # every field is accounted for
    for name in AXES:
        np.testing.assert_array_equal(getattr(restricted, name), getattr(full, name))
    kept = {(name, i) for s in sources for name, i in OWNED[s]}
    for name in {n for n, _ in owned}:
        for i, value in _parts(restricted, name):
            whole = (name, None) in kept or (name, i) in kept
            expected = _parts(full, name)[i][1] if whole else 0.0
            assert value == expected, (sources, name, i, value, expected)


def test_each_switch_keeps_exactly_its_source_and_zeroes_every_other(case):
    full = draw_uncertainty(case, np.random.default_rng(11))
    assert set(OWNED) == set(UNCERTAINTY_SOURCES)
    for source in UNCERTAINTY_SOURCES:
        assert_only(full.restricted_to((source,)), full, (source,))
        # the drawn values are non-zero, so "kept" and "zeroed" are told apart
        for name, i in OWNED[source]:
            assert np.all(np.atleast_1d(getattr(full, name))[slice(None) if i is None else i])
    assert_only(full.restricted_to(()), full, ())
    assert_only(full.restricted_to(UNCERTAINTY_SOURCES), full, UNCERTAINTY_SOURCES)


def test_simulate_applies_only_the_named_source_to_the_same_draw(case):
    full = aocs.simulate(seed=SEED, uncertain=True, record_every=0).uncertainty
    only = aocs.simulate(seed=SEED, uncertain=("inertia",), record_every=0).uncertainty
    assert_only(only, full, ("inertia",))
    again = aocs.simulate(seed=SEED, uncertain="inertia", record_every=0).uncertainty
    assert again.as_dict() == only.as_dict()


def test_the_plant_truth_of_one_source_is_nominal_in_every_other(case):
    cal = default_calibration(case)
    scenario = scenario_for(case)
    j0 = np.asarray(case.spacecraft.inertia_kg_m2, dtype=float)
    aligned = nominal_uncertainty(case).star_tracker_quaternions()  # no misalignment

    def truth(sources):
        run = aocs.simulate(seed=SEED, uncertain=sources, record_every=0)
        return _loop_params(case, scenario, run.fault, run.uncertainty, cal).truth

    thr = truth(("thrusters",))
    np.testing.assert_array_equal(thr.inertia, j0)  # the true inertia is the nominal one
    np.testing.assert_array_equal(thr.wheel_axes, case.wheels.axes)
    assert thr.rmu_angle == 0.0
    np.testing.assert_array_equal(thr.str_misalignment, aligned)
    turned = np.linalg.norm(thr.thrust_directions - case.thrusters.force_directions, axis=1)
    assert np.all(turned > 0)  # every thruster is turned

    inertia = truth(("inertia",))
    assert not np.array_equal(inertia.inertia, j0)
    np.testing.assert_array_equal(
        inertia.inertia - np.diag(np.diag(inertia.inertia)), j0 - np.diag(np.diag(j0))
    )
    np.testing.assert_array_equal(inertia.thrust_directions, case.thrusters.force_directions)
    np.testing.assert_array_equal(inertia.wheel_axes, case.wheels.axes)
    assert inertia.rmu_angle == 0.0


def test_the_configurations_are_none_each_source_alone_and_all():
    assert att.SOURCE_SETS == {
        "none": (),
        "inertia": ("inertia",),
        "star_tracker_1": ("star_tracker_1",),
        "star_tracker_2": ("star_tracker_2",),
        "rate_unit": ("rate_unit",),
        "wheels": ("wheels",),
        "thrusters": ("thrusters",),
        "all": UNCERTAINTY_SOURCES,
    }


def test_the_none_configuration_has_no_uncertainty_at_all(case):
    row = att.attribution_run("none", 0)
    drawn = {k: v for k, v in row.items() if k not in att.RUN_COLUMNS}
    assert drawn == nominal_uncertainty(case).as_dict()
    assert drawn and all(v == 0.0 for v in drawn.values())
    assert row["sources"] == "" and row["false_alarm"] is False
    assert row["max_ratio"] < 1.0  # the shipped calibration: alarm free at 2x its margin


@pytest.fixture(scope="module")
def inertia_only():
    """The inertia configuration's run 0: the row, and the same run recorded."""
    row = att.attribution_run("inertia", 0)
    run = aocs.simulate(seed=SEED, uncertain=("inertia",), record_every=1)
    return row, run


def test_a_row_agrees_with_the_kernels_own_maxima_and_crossings(inertia_only):
    row, run = inertia_only
    assert row["false_alarm"] is bool(run.outcome()["false_alarm"]) is True
    peak = run.fdi.glr_max_before / run.calibration.thresholds  # fault free: all "before"
    assert row["max_ratio"] == pytest.approx(peak.max(), rel=1e-12)
    assert row["max_ratio_residual"] == RESIDUAL_NAMES[int(np.argmax(peak))]
    for group, idx in RESIDUAL_GROUPS.items():
        both = max(row[f"max_ratio_{group}_observation"], row[f"max_ratio_{group}_slew"])
        assert both == pytest.approx(peak[list(idx)].max(), rel=1e-12), group
    first = run.first_cross_s
    assert row["first_alarm_s"] == pytest.approx(np.nanmin(first))
    tied = [RESIDUAL_NAMES[i] for i in np.flatnonzero(first == np.nanmin(first))]
    assert row["first_alarm_residuals"].split(",") == tied
    assert row["first_alarm_residual"] in tied
    assert row["first_alarm_group"] in {
        g
        for g, idx in RESIDUAL_GROUPS.items()
        if RESIDUAL_NAMES.index(row["first_alarm_residual"]) in idx
    }


def test_the_slew_maxima_are_those_inside_the_slew_windows(inertia_only, case):
    row, run = inertia_only
    t = run.t_s
    slews = scenario_for(case).guidance.slew_windows()
    in_slew = np.zeros(t.shape, dtype=bool)
    for start, end in slews:
        in_slew |= (t >= start - 1e-9) & (t < end - 1e-9)
    armed = t >= case.fdi.arm_after_s - 1e-9
    ratio = run.traces.glr / run.calibration.thresholds
    rate = list(RESIDUAL_GROUPS["rate"])
    expected_slew = ratio[armed & in_slew][:, rate].max()
    expected_obs = ratio[armed & ~in_slew][:, rate].max()
    assert row["max_ratio_rate_slew"] == pytest.approx(expected_slew, rel=1e-12)
    assert row["max_ratio_rate_observation"] == pytest.approx(expected_obs, rel=1e-12)


def test_phase_labels_of_hand_picked_times(case):
    slews = scenario_for(case).guidance.slew_windows()
    assert slews[0][0] == 600.0
    assert att.phase_of(0.0, case) == ("observation 1", "observation")
    assert att.phase_of(60.0, case) == ("observation 1", "observation")
    assert att.phase_of(599.9, case) == ("observation 1", "observation")
    for k, (start, end) in enumerate(slews, start=1):
        assert att.phase_of(start, case) == (f"slew {k}", "slew")
        assert att.phase_of((start + end) / 2, case) == (f"slew {k}", "slew")
        assert att.phase_of(end - 0.1, case) == (f"slew {k}", "slew")
        assert att.phase_of(end, case) == (f"observation {k + 1}", "observation")
        assert att.phase_of(end + 1.0, case) == (f"observation {k + 1}", "observation")
    assert att.phase_of(9000.0, case) == (f"observation {len(slews) + 1}", "observation")
    for bad in (-0.1, 9000.1, float("nan")):
        with pytest.raises(ValueError, match=r"t_s must be in \[0, 9000\]"):
            att.phase_of(bad, case)


@pytest.fixture
def no_simulation(monkeypatch):
    """Fail if anything is simulated: bad arguments are refused before any run."""

    def refuse(*args, **kwargs):
        raise AssertionError("simulated before the arguments were checked")

    monkeypatch.setattr(att, "simulate", refuse)


ALLOWED = "none, inertia, star_tracker_1, star_tracker_2, rate_unit, wheels, thrusters, all"


@pytest.mark.parametrize(
    ("kwargs", "message"),
    [
        ({"n_runs": 0}, "n_runs must be an integer >= 1, got 0"),
        ({"n_runs": 2.5}, "n_runs must be an integer >= 1, got 2.5"),
        ({"campaign_seed": -1}, "campaign_seed must be a non-negative integer, got -1"),
        ({"workers": 0}, "workers must be None or an integer >= 1, got 0"),
        ({"configurations": "inertial"}, f"valid values: {ALLOWED}"),
        ({"configurations": ("none", "gyro")}, f"valid values: {ALLOWED}"),
        ({"configurations": ()}, "configurations must be None or one or more"),
        ({"case": "study"}, "case must be None or an aocs.StudyCase"),
        ({"progress": "yes"}, "progress must be"),
        ({"fdi": "robst"}, "fdi must be one of the valid values: thesis, inertia"),
    ],
)
def test_bad_arguments_are_refused_naming_the_allowed(kwargs, message, no_simulation):
    with pytest.raises(ValueError) as err:
        att.attribution_runs(**{"n_runs": 1, **kwargs})
    assert message in str(err.value)


def test_a_bad_run_or_table_argument_is_refused(no_simulation):
    with pytest.raises(
        ValueError, match=f"configuration must be one of the valid values: {ALLOWED}"
    ):
        att.attribution_run("gyro", 0)
    with pytest.raises(ValueError, match="run_index must be a non-negative integer, got -1"):
        att.attribution_run("none", -1)
    with pytest.raises(ValueError, match="non-empty DataFrame"):
        att.attribution_table(pd.DataFrame())
    with pytest.raises(ValueError, match="lack the column"):
        att.attribution_table(pd.DataFrame({"configuration": ["none"]}))
    rows = pd.DataFrame([dict.fromkeys(att.RUN_COLUMNS) | {"configuration": "gyro"}])
    with pytest.raises(ValueError, match=f"unknown configuration.*gyro; allowed: {ALLOWED}"):
        att.attribution_table(rows)


def test_the_cli_refuses_to_write_over_a_file_and_bad_counts(tmp_path, capsys, no_simulation):
    out = tmp_path / "table.csv"
    out.write_text("keep me\n")
    with pytest.raises(SystemExit):
        att.main(["--runs", "1", "--out", str(out)])
    assert "pass --force" in capsys.readouterr().err
    assert out.read_text() == "keep me\n"
    beside = tmp_path / "other_runs.csv"  # only the runs file beside the table exists
    beside.write_text("keep me too\n")
    with pytest.raises(SystemExit):
        att.main(["--runs", "1", "--out", str(tmp_path / "other.csv")])
    assert f"{beside} exist(s); pass --force" in capsys.readouterr().err
    assert beside.read_text() == "keep me too\n"
    with pytest.raises(SystemExit):
        att.main(["--runs", "0", "--out", str(tmp_path / "fresh.csv")])
    assert "n_runs must be an integer >= 1, got 0" in capsys.readouterr().err
    with pytest.raises(SystemExit):
        att.main(["--configurations", "gyro", "--out", str(tmp_path / "fresh.csv")])
    assert ALLOWED in capsys.readouterr().err
    assert not (tmp_path / "fresh.csv").exists()


def test_end_to_end_table_is_consistent_with_its_runs_whatever_the_workers(tmp_path):
    att.main(
        [
            "--runs",
            "1",
            "--configurations",
            "inertia,none",
            "--workers",
            "1",
            "--out",
            str(tmp_path / "t.csv"),
        ]
    )
    table = pd.read_csv(tmp_path / "t.csv", index_col="configuration")
    runs = pd.read_csv(tmp_path / "t_runs.csv")
    assert list(table.index) == ["none", "inertia"]  # in the order of SOURCE_SETS
    assert list(runs["configuration"]) == ["none", "inertia"]
    for name, row in table.iterrows():
        sub = runs[runs["configuration"] == name]
        assert row["runs"] == len(sub) == 1
        assert row["false_alarms"] == int(sub["false_alarm"].sum())
        assert row["false_alarm_pct"] == pytest.approx(100 * row["false_alarms"] / row["runs"])
        assert row["false_alarm_pct_lo"] <= row["false_alarm_pct"] <= row["false_alarm_pct_hi"]
        assert 0 <= row["false_alarm_pct_lo"] and row["false_alarm_pct_hi"] <= 100
        for group in RESIDUAL_GROUPS:
            for phase in att.PHASE_TYPES:
                value = sub[f"max_ratio_{group}_{phase}"].iloc[0]
                assert row[f"ratio_{group}_{phase}_median"] == pytest.approx(value)
                assert row[f"ratio_{group}_{phase}_max"] == pytest.approx(value)
        # a false alarm is exactly some g/Υ reaching 1
        assert bool(sub["false_alarm"].iloc[0]) == (sub["max_ratio"].iloc[0] >= 1.0)
    assert table.loc["none", "false_alarms"] == 0
    # the same rows from a pool of two workers
    pooled = att.attribution_runs(1, configurations=("none", "inertia"), workers=2)
    fresh = att.attribution_runs(1, configurations=("inertia", "none"), workers=1)
    drop = ["wall_s"]
    pd.testing.assert_frame_equal(pooled.drop(columns=drop), fresh.drop(columns=drop))


def test_the_design_reaches_the_simulation(monkeypatch):
    """``fdi=`` of the attribution is the run's FDI design (issue 12)."""
    seen = {}

    def fake(**kwargs):
        seen.update(kwargs)
        raise RuntimeError("stop after the call")

    monkeypatch.setattr(att, "simulate", fake)
    with pytest.raises(RuntimeError, match="stop after the call"):
        att.attribution_run("inertia", 0, fdi="robust")
    assert seen["fdi"] == "robust" and seen["uncertain"] == ("inertia",)


@pytest.mark.parametrize(
    "csv", ["attribution_uncertain_runs.csv", "attribution_uncertain_robust_runs.csv"]
)
def test_committed_attribution_runs_were_made_by_the_installed_code(csv):
    """The committed attribution tables come from the code as it is.

    Like the shipped study rows (``test_shipped_rows_were_made_by_the_installed_code``):
    a change of any module a run depends on changes the code fingerprint, and the tables
    of the FDI chapter's notebook and ``environment-notes.md`` must then be rerun
    (``python -m aocs attribution --runs 30 --workers 2 [--fdi robust] --out
    campaigns/attribution_uncertain[_robust].csv --force``). The thesis design's table
    once went nine days stale without any check noticing.
    """
    runs = pd.read_csv(Path(__file__).resolve().parents[1] / "campaigns" / csv)
    assert len(runs) > 0
    made_by = set(runs["code_fingerprint"].astype(str))
    assert made_by == {code_fingerprint()}, (
        f"campaigns/{csv} was made by code {sorted(made_by)}, the installed code is "
        f"{code_fingerprint()}: rerun `python -m aocs attribution` for it"
    )
