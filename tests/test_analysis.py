"""Tests of aocs.montecarlo.analysis against independent truth (scipy, numpy, hand examples)."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
from notebook_runner import run_validation_cell
from scipy import stats

import aocs
from aocs import thesis
from aocs.montecarlo import analysis
from aocs.montecarlo.analysis import (
    GROUP_COLUMNS,
    INDEX_COLUMNS,
    UNCERTAINTY_COLUMNS,
    alarm_free_ranges,
    geometric_mean_groups,
    point_biserial,
    uncertainty_correlations,
)

CORRELATION_NOTEBOOK = Path(__file__).resolve().parents[1] / "campaigns" / "correlation.ipynb"

# ----------------------------------------------------------------------- point-biserial


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_point_biserial_matches_scipy_and_pearson_random(seed: int) -> None:
    rng = np.random.default_rng(seed)
    n = 200
    b = rng.integers(0, 2, n)
    x = rng.normal(size=n) + 0.5 * b
    r, p = point_biserial(b, x)
    ref = stats.pointbiserialr(b, x)
    assert r == pytest.approx(ref.statistic, rel=1e-12, abs=1e-14)
    assert p == pytest.approx(ref.pvalue, rel=1e-9)
    assert r == pytest.approx(np.corrcoef(b, x)[0, 1], rel=1e-12)
    pr = stats.pearsonr(b.astype(float), x)
    assert r == pytest.approx(pr.statistic, rel=1e-12)
    assert p == pytest.approx(pr.pvalue, rel=1e-9)


def test_point_biserial_hand_example() -> None:
    # M1 = 3.5, M0 = 1.5, s_n = sqrt(1.25), n1 = n0 = 2 -> r = 2 / sqrt(1.25) * 0.5
    r, p = point_biserial([0, 0, 1, 1], [1.0, 2.0, 3.0, 4.0])
    assert r == pytest.approx(1.0 / math.sqrt(1.25))
    t = r * math.sqrt(2 / (1 - r**2))
    assert p == pytest.approx(2 * stats.t.sf(t, 2))
    ref = stats.pointbiserialr([0, 0, 1, 1], [1.0, 2.0, 3.0, 4.0])
    assert (r, p) == pytest.approx((ref.statistic, ref.pvalue))


def test_point_biserial_booleans_and_missing_pairs_dropped() -> None:
    b = pd.Series([True, False, pd.NA, True, False, True], dtype="boolean")
    x = np.array([3.0, 1.0, 100.0, 2.5, 0.5, np.nan])
    r, p = point_biserial(b, x)
    ref = stats.pointbiserialr([1, 0, 1, 0], [3.0, 1.0, 2.5, 0.5])
    assert (r, p) == pytest.approx((ref.statistic, ref.pvalue))


def test_point_biserial_constant_inputs_nan() -> None:
    for b, x in (([1, 1, 1, 1], [1.0, 2.0, 3.0, 4.0]), ([0, 1, 0, 1], [2.0] * 4)):
        r, p = point_biserial(b, x)
        assert math.isnan(r) and math.isnan(p)


def test_point_biserial_perfect_and_errors() -> None:
    r, p = point_biserial([0, 0, 0, 1, 1, 1], [0.0, 0.0, 0.0, 1.0, 1.0, 1.0])
    assert r == pytest.approx(1.0) and p == 0.0
    with pytest.raises(ValueError):
        point_biserial([0, 1, 2], [1.0, 2.0, 3.0])
    with pytest.raises(ValueError):
        point_biserial([0, 1], [1.0, 2.0, 3.0])


# ----------------------------------------------------------------------- geometric means


def _zero_uncertainties(n: int) -> dict[str, np.ndarray]:
    return {c: np.full(n, 1e-3) for c in UNCERTAINTY_COLUMNS}


def test_geometric_mean_groups_hand_example() -> None:
    cols = _zero_uncertainties(2)
    cols["inertia_x_rel_error"] = np.array([1.0, 0.1])
    cols["inertia_y_rel_error"] = np.array([-2.0, 0.1])  # sign ignored: |e|
    cols["inertia_z_rel_error"] = np.array([4.0, -0.1])
    cols["wheel1_misalignment_rad"] = np.array([1.0, 0.0])  # a zero member -> 0
    cols["wheel2_misalignment_rad"] = np.array([1.0, 1.0])
    cols["wheel3_misalignment_rad"] = np.array([16.0, 1.0])
    cols["wheel4_misalignment_rad"] = np.array([-1.0, 1.0])
    cols["str1_misalignment_rad"] = np.array([3.0, 2.0])
    cols["str2_misalignment_rad"] = np.array([-12.0, 8.0])
    df = pd.DataFrame(cols, index=[10, 11])
    gm = geometric_mean_groups(df)
    assert list(gm.columns) == ["inertia_gm", "wheel_gm", "thruster_gm", "str_gm"]
    assert list(gm.index) == [10, 11]
    np.testing.assert_allclose(gm["inertia_gm"], [2.0, 0.1])
    np.testing.assert_allclose(gm["wheel_gm"], [2.0, 0.0])
    np.testing.assert_allclose(gm["str_gm"], [6.0, 4.0])
    np.testing.assert_allclose(gm["thruster_gm"], [1e-3, 1e-3])
    # independent: scipy's geometric mean of the magnitudes
    np.testing.assert_allclose(gm.loc[10, "inertia_gm"], stats.gmean([1.0, 2.0, 4.0]))


def test_column_lists() -> None:
    assert len(UNCERTAINTY_COLUMNS) == 3 + 2 + 1 + 4 + 12 == len(set(UNCERTAINTY_COLUMNS))
    assert UNCERTAINTY_COLUMNS[:3] == [f"inertia_{a}_rel_error" for a in "xyz"]
    assert UNCERTAINTY_COLUMNS[5] == "rmu_misalignment_rad"
    assert UNCERTAINTY_COLUMNS[-1] == "thruster12_misalignment_rad"
    assert INDEX_COLUMNS[-1] == "detection_time_s"
    assert set(analysis.BINARY_INDEX_COLUMNS) == {
        "detected",
        "false_alarm",
        "missed",
        "equipment_isolated",
        "fault_type_isolated",
    }


# ----------------------------------------------------------------------- correlations


def _synthetic_rows(n: int = 600, seed: int = 7) -> pd.DataFrame:
    rng = np.random.default_rng(seed)
    cols = {
        c: rng.normal(0.0, 0.05 if c.startswith("inertia") else 1e-3, n)
        for c in UNCERTAINTY_COLUMNS
    }
    df = pd.DataFrame(cols)
    iy = df["inertia_y_rel_error"].to_numpy()
    false_alarm = iy + rng.normal(0.0, 0.02, n) > 0.03  # depends on inertia y
    detected = ~false_alarm & (rng.random(n) < 0.7)
    # detection time grows with |wheel2 misalignment|, only over detected runs
    t = np.where(detected, 10.0 + 5e3 * np.abs(df["wheel2_misalignment_rad"]), np.nan)
    df["kind"] = "loe"
    df["status"] = "ok"
    df["false_alarm"] = pd.array(false_alarm, dtype="boolean")
    df["detected"] = pd.array(detected, dtype="boolean")
    df["missed"] = pd.array(~false_alarm & ~detected, dtype="boolean")
    df["equipment_isolated"] = pd.array(detected & (rng.random(n) < 0.5), dtype="boolean")
    df["fault_type_isolated"] = pd.array([pd.NA] * n, dtype="boolean")  # thruster fault
    df["detection_time_s"] = t
    return df


def test_uncertainty_correlations_synthetic() -> None:
    rows = _synthetic_rows()
    corr = uncertainty_correlations(rows)
    assert list(corr.index) == UNCERTAINTY_COLUMNS + GROUP_COLUMNS
    assert list(corr.columns) == INDEX_COLUMNS
    r_iy = corr.loc["inertia_y_rel_error", "false_alarm"]
    assert r_iy > 0.6
    assert abs(corr.loc["inertia_x_rel_error", "false_alarm"]) < 0.15
    assert abs(corr.loc["thruster3_misalignment_rad", "false_alarm"]) < 0.15
    full = uncertainty_correlations(rows, with_p=True)
    assert full.loc["inertia_y_rel_error", ("false_alarm", "p")] < 1e-10
    assert full.loc["inertia_y_rel_error", ("false_alarm", "r")] == r_iy
    # misalignments enter as magnitudes; independently recomputed with scipy
    ref = stats.pointbiserialr(
        rows["false_alarm"].astype(int), np.abs(rows["wheel1_misalignment_rad"])
    )
    assert corr.loc["wheel1_misalignment_rad", "false_alarm"] == pytest.approx(ref.statistic)
    gm = stats.gmean(np.abs(rows[[f"inertia_{a}_rel_error" for a in "xyz"]]), axis=1)
    ref = stats.pointbiserialr(rows["detected"].astype(int), gm)
    assert corr.loc["inertia_gm", "detected"] == pytest.approx(ref.statistic)
    # detection time: Pearson over the detected rows only
    det = rows["detected"].to_numpy(dtype=bool)
    ref = stats.pearsonr(
        np.abs(rows.loc[det, "wheel2_misalignment_rad"]), rows.loc[det, "detection_time_s"]
    )
    assert corr.loc["wheel2_misalignment_rad", "detection_time_s"] == pytest.approx(ref.statistic)
    assert corr.loc["wheel2_misalignment_rad", "detection_time_s"] > 0.99
    # an index that is all NA (fault_type_isolated for thruster faults) or constant -> nan
    assert corr["fault_type_isolated"].isna().all()
    rows2 = rows.assign(missed=pd.array([False] * len(rows), dtype="boolean"))
    assert uncertainty_correlations(rows2)["missed"].isna().all()


def test_uncertainty_correlations_ignores_failed_rows() -> None:
    rows = _synthetic_rows(n=300, seed=3)
    bad = rows.iloc[:40].copy()
    bad["status"] = "failed"
    bad["false_alarm"] = pd.array(~bad["false_alarm"].to_numpy(dtype=bool), dtype="boolean")
    bad["detection_time_s"] = 1e6
    bad["inertia_y_rel_error"] = 5.0
    mixed = pd.concat([rows, bad], ignore_index=True)
    pd.testing.assert_frame_equal(uncertainty_correlations(mixed), uncertainty_correlations(rows))


# ----------------------------------------------------------------------- alarm-free ranges


def test_alarm_free_ranges_hand_table() -> None:
    df = pd.DataFrame(
        {
            "kind": ["none", "none", "none", "none", "none", "loe", "none"],
            "status": ["ok", "ok", "ok", "ok", "ok", "ok", "failed"],
            "false_alarm": pd.array([False, False, True, True, pd.NA, False, False], "boolean"),
            "inertia_x_rel_error": [-0.05, 0.06, 0.12, -0.01, 0.5, 0.9, 0.9],
            "inertia_y_rel_error": [-0.09, 0.02, 0.00, -0.11, 0.5, 0.9, 0.9],
            "inertia_z_rel_error": [0.01, 0.08, 0.03, 0.04, 0.5, 0.9, 0.9],
        }
    )
    out = alarm_free_ranges(df)
    assert list(out.index) == ["x", "y", "z"]
    assert out.loc["x", "no_alarm_min"] == -0.05 and out.loc["x", "no_alarm_max"] == 0.06
    assert out.loc["y", "no_alarm_min"] == -0.09 and out.loc["y", "no_alarm_max"] == 0.02
    assert out.loc["z", "alarm_min"] == 0.03 and out.loc["z", "alarm_max"] == 0.04
    assert out.loc["x", "alarm_min"] == -0.01 and out.loc["x", "alarm_max"] == 0.12
    assert (out["no_alarm_count"] == 2).all() and (out["alarm_count"] == 2).all()


def test_alarm_free_ranges_empty_group_nan() -> None:
    df = pd.DataFrame(
        {
            "kind": ["none"] * 2,
            "false_alarm": [True, True],
            "inertia_x_rel_error": [0.1, 0.2],
            "inertia_y_rel_error": [0.1, 0.2],
            "inertia_z_rel_error": [0.1, 0.2],
        }
    )
    out = alarm_free_ranges(df)
    assert out["no_alarm_min"].isna().all() and (out["no_alarm_count"] == 0).all()
    assert (out["alarm_count"] == 2).all()


# ----------------------------------------------------------------------- thesis ranges


def test_alarm_free_ranges_vs_thesis_columns_and_inside_flags() -> None:
    df = pd.DataFrame(
        {
            "kind": ["none"] * 4,
            "false_alarm": [False, False, True, True],
            "inertia_x_rel_error": [-0.05, 0.06, 0.2, 0.0],
            "inertia_y_rel_error": [-0.11, 0.02, 0.0, 0.0],  # -11 % < thesis' -10 %
            "inertia_z_rel_error": [0.09, -0.07, 0.0, 0.0],  # on the thesis' edges
        }
    )
    out = analysis.alarm_free_ranges_vs_thesis(df)
    assert out.loc["y", "thesis_min"] == -0.10 and out.loc["z", "thesis_max"] == 0.10
    assert out["within_thesis"].tolist() == [True, False, True]
    assert thesis.ALARM_FREE_RANGES == {
        "x": (-0.07, 0.07),
        "y": (-0.10, 0.07),
        "z": (-0.07, 0.10),
    }
    everything_alarms = df.assign(false_alarm=True)
    assert analysis.alarm_free_ranges_vs_thesis(everything_alarms)["within_thesis"].isna().all()


# ----------------------------------------------------------------------- per kind, reasons


def test_per_kind_tables_equal_the_tables_of_each_subset() -> None:
    a = _synthetic_rows(n=120, seed=5)
    b = _synthetic_rows(n=80, seed=6).assign(kind="none")
    rows = pd.concat([a, b], ignore_index=True)
    per_kind = analysis.uncertainty_correlations_per_kind(rows)
    assert list(per_kind) == ["none", "loe"]  # aocs.FAULT_KINDS order
    pd.testing.assert_frame_equal(per_kind["loe"], uncertainty_correlations(a))
    pd.testing.assert_frame_equal(per_kind["none"], uncertainty_correlations(b))
    assert list(analysis.uncertainty_correlations_per_kind(rows, ["loe"])) == ["loe"]


def test_undefined_reasons_match_the_nan_columns() -> None:
    rows = _synthetic_rows(n=200, seed=8)
    rows["missed"] = pd.array([False] * len(rows), dtype="boolean")
    reasons = analysis.undefined_correlation_reasons(rows)
    assert reasons == {
        "missed": "constant (all 0, 200 runs)",
        "fault_type_isolated": "not applicable",
    }
    corr = uncertainty_correlations(rows)
    all_nan = [c for c in INDEX_COLUMNS if corr[c].isna().all()]
    assert sorted(all_nan) == sorted(reasons)
    few = rows.iloc[:2]
    assert analysis.undefined_correlation_reasons(few)["false_alarm"].startswith("only 2 runs")
    none_detected = rows.assign(detected=pd.array([False] * len(rows), dtype="boolean"))
    assert (
        analysis.undefined_correlation_reasons(none_detected)["detection_time_s"]
        == "no detected run"
    )


# ----------------------------------------------------------------------- notebook helpers


@pytest.mark.parametrize(
    ("kwargs", "message"),
    [
        ({"results_folder": ""}, "results_folder must be a non-empty path"),
        ({"results_folder": 3}, "results_folder must be a non-empty path"),
        ({"seed": -1}, "seed must be a non-negative integer"),
        ({"seed": 1.5}, "seed must be a non-negative integer"),
        ({"n_runs": 0}, "n_runs must be an integer >= 1"),
        ({"n_runs": True}, "n_runs must be an integer >= 1"),
        ({"workers": 0}, "workers must be None or an integer >= 1"),
        ({"figures_folder": 1}, "figures_folder must be None or a non-empty path"),
        ({"correlations_csv": ""}, "correlations_csv must be None or a non-empty path"),
    ],
)
def test_campaign_notebook_parameters_are_refused(
    kwargs: dict, message: str, tmp_path, monkeypatch
) -> None:
    # the declared constraints of campaigns/correlation.ipynb's validation cell, which has
    # all six parameters (it replaced analysis.check_notebook_parameters)
    monkeypatch.chdir(tmp_path)
    good = dict(results_folder="results", seed=2019, n_runs=150, workers=None)
    with pytest.raises(ValueError, match=message):
        run_validation_cell(CORRELATION_NOTEBOOK, **{**good, **kwargs})


def test_campaign_notebook_parameters_accept_defaults(tmp_path, monkeypatch) -> None:
    monkeypatch.chdir(tmp_path)  # "figures" is then not the repository's report figures
    run_validation_cell(
        CORRELATION_NOTEBOOK, results_folder="results", seed=2019, n_runs=150, workers=None
    )
    run_validation_cell(
        CORRELATION_NOTEBOOK,
        results_folder="r",
        seed=0,
        n_runs=1,
        workers=2,
        figures_folder="figures",
        correlations_csv="c.csv",
    )


def _stored(n: int) -> pd.DataFrame:
    from aocs.model.faults import FAULT_KINDS

    return pd.DataFrame(
        [
            {"kind": k, "run_index": i, "run_id": f"{k}-{i:05d}", "status": "ok"}
            for k in FAULT_KINDS
            for i in range(n)
        ]
    )


def test_load_or_run_runs_only_when_runs_are_missing(monkeypatch, tmp_path) -> None:
    from aocs.montecarlo import campaign, study

    calls = []

    def fake_run(kind, **kw):
        calls.append((kind, kw))
        return _stored(kw["n_runs"])

    stored: dict[str, pd.DataFrame | None] = {"rows": None}

    def fake_load(out_dir, seed, uncertain, fdi="thesis"):
        assert uncertain is True and seed == 7 and fdi == "thesis"
        if stored["rows"] is None:
            raise FileNotFoundError(out_dir)
        return stored["rows"]

    monkeypatch.setattr(campaign, "run", fake_run)
    monkeypatch.setattr(campaign, "load", fake_load)
    monkeypatch.chdir(tmp_path)
    # nothing stored: the campaign is run, into the given (cwd-relative) folder
    rows = study.load_or_run("res", seed=7, n_runs=2, uncertain=True, workers=1)
    assert len(rows) == 14 and len(calls) == 1
    kind, kw = calls[0]
    assert kind == "all" and kw["uncertain"] is True and kw["n_runs"] == 2
    assert kw["seed"] == 7 and kw["workers"] == 1 and Path(kw["out_dir"]) == Path("res")
    # 3 runs stored: asking for 2 reads them, no run, and keeps run_index < 2
    stored["rows"] = _stored(3)
    (tmp_path / "res").mkdir()
    rows = study.load_or_run("res", uncertain=True, seed=7, n_runs=2)
    assert len(calls) == 1 and len(rows) == 14 and rows["run_index"].max() == 1
    # asking for more than stored resumes the campaign
    study.load_or_run("res", uncertain=True, seed=7, n_runs=4)
    assert len(calls) == 2 and calls[1][1]["n_runs"] == 4
    with pytest.raises(ValueError, match="n_runs"):
        study.load_or_run("res", uncertain=True, seed=7, n_runs=0)
    assert len(calls) == 2


def test_load_or_run_keeps_uncertain_thresholds_apart(monkeypatch, tmp_path) -> None:
    from aocs.fdi.calibration import default_calibration
    from aocs.montecarlo import campaign, study

    calls = []
    monkeypatch.setattr(campaign, "run", lambda kind, **kw: calls.append(kw) or _stored(1))

    def no_rows(out_dir, seed, uncertain, fdi="thesis"):
        raise FileNotFoundError(out_dir)

    monkeypatch.setattr(campaign, "load", no_rows)
    study.load_or_run(tmp_path, seed=7, n_runs=1, uncertain=True, thresholds="uncertain")
    kw = calls[0]
    assert Path(kw["out_dir"]) == tmp_path / "uncertain_thresholds"
    expected = default_calibration(aocs.load_case(), uncertain=True)
    np.testing.assert_array_equal(kw["calibration"].thresholds, expected.thresholds)
    study.load_or_run(tmp_path, seed=7, n_runs=1, uncertain=True)
    assert calls[1]["calibration"] is None and Path(calls[1]["out_dir"]) == tmp_path
    with pytest.raises(ValueError, match="allowed: nominal, uncertain"):
        study.load_or_run(tmp_path, thresholds="loose")
    assert len(calls) == 2
