"""The reconstruction study (issue 11): its alternatives, its distance, its decision rule.

The alternatives are checked against Table 5.1/5.3 as printed (read here by hand), the
distance's z-scores against scipy's Wilson interval and the plain formula for a mean's
standard error, and the structural shortcuts (what a misalignment cannot change) against
fresh runs.
"""

from __future__ import annotations

import itertools
import math
from pathlib import Path

import nbformat
import numpy as np
import pandas as pd
import pytest
from notebook_runner import execute
from scipy import stats

from aocs import Fault, load_case, simulate
from aocs.fdi.calibration import calibration_key, default_calibration
from aocs.figures import regenerate
from aocs.model.case import case_variants
from aocs.model.faults import FAULT_KINDS
from aocs.model.rcs.verification import monte_carlo_cycles, verification_summary
from aocs.montecarlo import reconstruction as rec
from aocs.plotting.reconstruction import distance_figure
from aocs.thesis import result_tables

ROOT = Path(__file__).resolve().parents[1]
#: Table 5.3's four misalignment σ as printed (degrees), labels lost.
TABLE_5_3_MISALIGNMENTS = (0.1, 0.001, 0.01, 0.5)
Z95 = stats.norm.ppf(0.975)


def _wilson_se(k: int, n: int) -> float:
    ci = stats.binomtest(k, n).proportion_ci(confidence_level=0.95, method="wilson")
    return 100.0 * (ci.high - ci.low) / (2 * Z95)


# ------------------------------------------------------------------ the alternatives


def test_lost_exponents_get_the_powers_of_ten_either_side():
    case = load_case()
    today = {
        "sensors.rmu_noise_rad_s": case.sensors.rmu_noise_rad_s,
        "sensors.star_tracker_noise_rad": np.asarray(case.sensors.star_tracker_noise_rad),
        "thrusters.force_noise_N": case.thrusters.force_noise_N,
        "wheels.torque_noise_Nm": case.wheels.torque_noise_Nm,
        "wheels.viscous_friction_Nm": case.wheels.viscous_friction_Nm,
    }
    by_key: dict[str, list[np.ndarray]] = {}
    for alt in rec.alternatives():
        for key, value in alt.changes.items():
            by_key.setdefault(key, []).append(np.asarray(value, dtype=float))
    for key, value in today.items():
        ratios = sorted(float(np.mean(v / value)) for v in by_key[key])
        assert any(math.isclose(r, 0.1, rel_tol=1e-5) for r in ratios), key
        assert any(math.isclose(r, 10.0, rel_tol=1e-5) for r in ratios), key
    # the rate unit also read as a density per root hertz at 10 Hz
    rmu = sorted(float(v) for v in by_key["sensors.rmu_noise_rad_s"])
    assert any(math.isclose(v, 5.7e-8 * math.sqrt(10.0), rel_tol=1e-5) for v in rmu)
    # Table 5.1 prints the friction random walk as 4 x 10^? N m
    walks = sorted(float(v) for v in by_key["fdi.friction_random_walk_Nm"])
    assert walks == [4e-5, 4e-4, 4e-3]


def test_misalignment_alternatives_are_every_other_assignment_of_table_5_3():
    case = load_case()
    keys = rec._MISALIGNMENT_KEYS
    today = tuple(float(getattr(case.uncertainty, k.partition(".")[2])) for k in keys)
    assert sorted(today) == sorted(TABLE_5_3_MISALIGNMENTS)
    seen = {today}
    for alt in rec.alternatives():
        if alt.parameter == "uncertainty.misalignment_assignment":
            assert alt.uncertainty_only
            seen.add(tuple(alt.changes[k] for k in keys))
    assert seen == set(itertools.permutations(TABLE_5_3_MISALIGNMENTS))  # all 24


def test_every_alternative_is_a_valid_case_and_names_are_unique():
    case = load_case()
    names = [a.name for a in rec.alternatives()]
    assert len(names) == len(set(names)) and names[0] == rec.BASELINE
    for alt in rec.alternatives():
        changed = case.with_values(alt.changes)
        assert (changed.fingerprint() == case.fingerprint()) == (not alt.changes)


# ------------------------------------------------------------------ what cannot change


def test_a_misalignment_changes_neither_calibration_nor_a_nominal_run():
    case = load_case()
    alt = next(a for a in rec.alternatives() if a.uncertainty_only)
    other = case.with_values(alt.changes)
    assert calibration_key(other) == calibration_key(case)
    a = simulate(Fault("none"), seed=7, case=case, record_every=0)
    b = simulate(Fault("none"), seed=7, case=other, record_every=0)
    np.testing.assert_array_equal(a.fdi.glr_max_before, b.fdi.glr_max_before)
    np.testing.assert_array_equal(a.x_final, b.x_final)


def test_app_b1_depends_on_the_thrusters_only():
    case = load_case()

    def pass_fraction(c):
        cycles = monte_carlo_cycles(300, c, seed=5, noise=True)
        return verification_summary(cycles).attrs["pass_fraction"]

    base = pass_fraction(case)
    assert pass_fraction(case.with_values({"sensors.rmu_noise_rad_s": 5.7e-7})) == base
    assert pass_fraction(case.with_values({"thrusters.force_noise_N": 5e-2})) < base


# ------------------------------------------------------------------ the distance


def _rows(kind_counts: dict[str, dict[str, int]], uncertain: bool, n: int = 40) -> pd.DataFrame:
    """Synthetic campaign rows: per kind, the first runs false alarms, then detected ones."""
    rng = np.random.default_rng(1)
    rows = []
    for kind in FAULT_KINDS:
        c = kind_counts.get(kind, {})
        fa, det, iso = c.get("fa", 0), c.get("det", n), c.get("iso", n)
        for i in range(n):
            detected = kind != "none" and fa <= i < fa + det
            rows.append(
                {
                    "kind": kind,
                    "run_index": i,
                    "status": "ok",
                    "detectable": kind != "none",
                    "false_alarm": i < fa,
                    "detected": detected,
                    "missed": kind != "none" and i >= fa + det,
                    "detection_time_s": float(1.0 + i) if detected else math.nan,
                    "equipment_isolated": detected and i < fa + iso,
                    "fault_type_isolated": detected,
                    "magnitude": 0.05 if i % 4 == 0 else 0.3,
                    "inertia_x_rel_error": rng.normal(0, 0.03) if uncertain else 0.0,
                    "inertia_y_rel_error": 0.0,
                    "inertia_z_rel_error": 0.0,
                }
            )
    return pd.DataFrame(rows)


def test_percentage_terms_are_differences_in_wilson_standard_errors():
    nominal = _rows({"leakage": {"det": 30, "iso": 25}}, uncertain=False)
    uncertain = _rows({"none": {"fa": 10}, "loe": {"fa": 12, "det": 20, "iso": 20}}, True)
    validation = {"b1_pass_pct": 99.5, "b2_true_error_pct": 99.9, "b3_innovation_pct": 99.8}
    terms = rec.distance_terms(nominal, uncertain, validation).set_index("term")
    thesis = result_tables().set_index(["campaign", "case"])
    for term, campaign, case, index, k, n in [
        ("no_uncertainty.leakage.detection_pct", "no_uncertainty", "leakage",
         "detection_pct", 30, 40),
        ("no_uncertainty.leakage.equipment_isolation_pct", "no_uncertainty", "leakage",
         "equipment_isolation_pct", 25, 40),
        ("uncertainty.none.false_alarm_pct", "uncertainty", "none", "false_alarm_pct", 10, 40),
        ("uncertainty.loe.false_alarm_pct", "uncertainty", "loe", "false_alarm_pct", 12, 40),
        ("uncertainty.loe.detection_pct", "uncertainty", "loe", "detection_pct", 20, 40),
    ]:  # fmt: skip
        t = thesis.loc[(campaign, case), index]
        k_t = round(t * 1.5)
        expected = (100 * k / n - t) / math.hypot(_wilson_se(k, n), _wilson_se(k_t, 150))
        assert terms.loc[term, "z"] == pytest.approx(expected, rel=1e-9), term
    # B.1 against the thesis' 99.97 % of 10 000
    expected = (99.5 - 99.97) / math.hypot(_wilson_se(9950, 10_000), _wilson_se(9997, 10_000))
    assert terms.loc["b1.pass_pct", "z"] == pytest.approx(expected, rel=1e-9)


def test_detection_time_term_is_the_difference_of_means_in_standard_errors():
    nominal = _rows({"loe": {"det": 40}}, uncertain=False)
    uncertain = _rows({}, True)
    validation = {"b1_pass_pct": 99.97, "b2_true_error_pct": 99.865, "b3_innovation_pct": 99.82}
    terms = rec.distance_terms(nominal, uncertain, validation).set_index("term")
    times = np.arange(1.0, 41.0)  # the synthetic detection times
    step = 0.1**2 / 12
    n_t = round(87.33 * 1.5)
    se = math.sqrt((times.var(ddof=1) + step) / 40 + (47.43**2 + step) / n_t)
    z = (times.mean() - 16.38) / se
    assert terms.loc["no_uncertainty.loe.detection_time_mean_s", "z"] == pytest.approx(z)
    # the LOE boundary: 10 runs below m = 0.085, none missed; 30 above, all detected
    assert terms.loc["loe.missed_below_0.085_pct", "ours"] == 0.0
    assert terms.loc["loe.missed_below_0.085_pct", "n"] == 10
    assert terms.loc["loe.detected_from_0.085_pct", "z"] == pytest.approx(0.0)


def test_alarm_free_range_term_counts_only_runs_inside_the_thesis_ranges():
    uncertain = _rows({"none": {"fa": 0}}, True)
    uncertain.loc[uncertain.index[:3], "inertia_x_rel_error"] = 0.2  # outside [-7, 7] %
    uncertain.loc[uncertain.index[:3], "false_alarm"] = True
    terms = rec.distance_terms(
        _rows({}, False),
        uncertain,
        {"b1_pass_pct": 99.97, "b2_true_error_pct": 99.9, "b3_innovation_pct": 99.8},
    ).set_index("term")
    inside = (uncertain["kind"] == "none") & (uncertain["inertia_x_rel_error"].abs() <= 0.07)
    row = terms.loc["uncertainty.none.alarm_free_inside_ranges_pct"]
    assert row["n"] == int(inside.sum()) and row["ours"] == 100.0


# ------------------------------------------------------------------ the decision rule


def _terms(name: str, parameter: str, z: list[float], groups: list[str]) -> pd.DataFrame:
    return pd.DataFrame(
        {
            "alternative": name,
            "parameter": parameter,
            "group": groups,
            "term": [f"t{i}" for i in range(len(z))],
            "z": z,
        }
    )


def test_decision_needs_the_decisive_chi2_and_no_worse_validation():
    groups = ["table_5_4", "table_5_5", "validation"]
    terms = pd.concat(
        [
            _terms(rec.BASELINE, "", [3.0, 1.0, 1.0], groups),
            _terms("a_small", "a", [2.5, 1.0, 1.0], groups),  # Δχ² = 2.75
            _terms("a_big", "a", [1.0, 1.0, 1.0], groups),  # Δχ² = 8
            _terms("b_big_but_worse_b1", "b", [0.0, 1.0, 1.5], groups),  # Δχ² = 7.75
            _terms("c_farther", "c", [4.0, 1.0, 1.0], groups),
            _terms("d_undefined", "d", [math.nan, 0.0, 1.0], groups),  # Δχ² over shared: 1
        ]
    )
    decided = rec.decisions(terms)
    assert decided.loc["a", "best"] == "a_big" and decided.loc["a", "decisive"]
    assert decided.loc["a", "delta_chi2"] == pytest.approx(8.0)
    assert decided.loc["b", "best"] == "b_big_but_worse_b1" and not decided.loc["b", "decisive"]
    assert decided.loc["c", "best"] == rec.BASELINE and not decided.loc["c", "decisive"]
    assert decided.loc["d", "delta_chi2"] == pytest.approx(1.0)
    dist = rec.distances(terms)
    assert dist.loc[rec.BASELINE, "distance"] == pytest.approx(math.sqrt(11 / 3))
    assert dist.loc["d_undefined", "n_terms"] == 2


# ------------------------------------------------------------------ input checks, notebook


@pytest.mark.parametrize(
    ("kwargs", "message"),
    [
        ({"names": ["rmu_noise_x100"]}, "unknown alternative.*allowed: today, rmu_noise_div10"),
        ({"plan": {False: {"leak": 1}, True: {}}}, "plan must map False and True"),
        ({"plan": {False: {"loe": -1}, True: {}}}, "plan must map False and True"),
        ({"workers": 0}, "workers"),
    ],
)
def test_study_refuses_bad_input_before_any_run(tmp_path, kwargs, message):
    out = tmp_path / "study"
    with pytest.raises(ValueError, match=message):
        rec.study(out, **kwargs)
    assert not out.exists()


def test_uniform_plan_refuses_zero_runs():
    with pytest.raises(ValueError, match="runs_per_case must be an integer >= 1"):
        rec.uniform_plan(0)
    assert rec.uniform_plan(2)[True]["none"] == 2


def test_shipped_terms_cover_every_alternative():
    terms = rec.load_terms()
    names = {a.name for a in rec.alternatives(load_case(variant="spec"))}
    assert set(terms["alternative"]) == names | set(rec.COMBINATIONS)
    per = terms.groupby("alternative").size()
    assert per.nunique() == 1  # the same terms for every case


def test_reconstruction_notebook_runs_a_small_study(tmp_path):
    alt = "misalignment_0.1_0.01_0.001_0.5"
    nb = execute(
        ROOT / "notebooks" / "reconstruction.ipynb",
        tmp_path,
        results_folder=str(tmp_path / "study"),
        run=True,
        alternatives=alt,
        runs_per_case=1,
        workers=1,
    )
    outputs = [o for c in nb.cells if c.cell_type == "code" for o in c.get("outputs", [])]
    texts = "".join(o.get("text", "") + o.get("data", {}).get("text/plain", "") for o in outputs)
    assert "2 cases (today's and its alternatives)" in texts
    assert alt in texts and "decisive" in texts
    assert sum("image/png" in o.get("data", {}) for o in outputs) == 1
    written = rec.load_terms(tmp_path / "study")
    assert set(written["alternative"]) == {rec.BASELINE, alt}


def test_reconstruction_notebook_is_committed_clean():
    nb = nbformat.read(ROOT / "notebooks" / "reconstruction.ipynb", as_version=4)
    code = [c for c in nb.cells if c.cell_type == "code"]
    assert code[0].metadata.get("tags") == ["parameters"]
    assert all(not c.outputs and c.execution_count is None for c in code)


# ------------------------------------------------------------------ case variants


def test_unknown_variant_is_refused_naming_the_shipped_ones():
    with pytest.raises(ValueError, match="unknown study-case variant 'nope'; allowed: "):
        load_case(variant="nope")
    with pytest.raises(ValueError, match="a path or a variant, not both"):
        load_case("x.toml", variant=next(iter(case_variants()), "x"))


def test_every_shipped_variant_loads_with_its_own_calibration():
    for name in case_variants():
        case = load_case(variant=name)  # raises if the default moved under it
        for uncertain in (False, True):
            cal = default_calibration(case, uncertain=uncertain)
            assert cal.provenance.get("case_fingerprint") == calibration_key(case), name


def test_a_combination_applies_both_changes_and_refuses_one_value_twice():
    both = rec.combination(["star_tracker_noise_x10", "rmu_noise_x10"])
    case = load_case()
    changed = case.with_values(both.changes)
    np.testing.assert_allclose(
        changed.sensors.star_tracker_noise_rad,
        10 * np.asarray(case.sensors.star_tracker_noise_rad),
    )
    assert changed.sensors.rmu_noise_rad_s == pytest.approx(10 * case.sensors.rmu_noise_rad_s)
    assert both.parameter == "sensors.star_tracker_noise_rad+sensors.rmu_noise_rad_s"
    with pytest.raises(ValueError, match="varies one reconstruction twice"):
        rec.combination(["rmu_noise_x10", "rmu_noise_div10"])
    with pytest.raises(ValueError, match="a combination needs two or more of rmu_noise_div10"):
        rec.combination(["rmu_noise_x10", "nope"])
    for name in rec.COMBINATIONS:  # the second stage's combinations are well formed
        assert rec.combination(name.split("+")).name == name


def test_study_refuses_a_bad_combination_before_any_run(tmp_path):
    out = tmp_path / "study"
    with pytest.raises(ValueError, match="a combination needs two or more"):
        rec.study(out, names=["rmu_noise_x10+nope"])
    assert not out.exists()


def test_alternatives_can_be_judged_against_another_reference():
    groups = ["table_5_4", "validation"]
    terms = pd.concat(
        [
            _terms(rec.BASELINE, "", [5.0, 1.0], groups),
            _terms("first", "a", [3.0, 1.0], groups),
            _terms("first+second", "a+b", [1.0, 1.0], groups),
        ]
    )
    table = rec.against_today(terms, reference="first")
    assert table.loc["first+second", "delta_chi2"] == pytest.approx(8.0)
    assert table.loc[rec.BASELINE, "delta_chi2"] == pytest.approx(-16.0)
    with pytest.raises(ValueError, match="reference 'other' is not among"):
        rec.against_today(terms, reference="other")


# ------------------------------------------------------------------ the confirmation


def test_the_default_case_is_at_least_as_close_to_the_thesis_on_the_full_study():
    full = pd.read_csv(rec.SHIPPED_CONFIRMATION)
    full["parameter"] = ""
    assert set(full["alternative"]) == {"spec", "default"}
    dist = rec.distances(full)
    assert dist.loc["default", "distance"] <= dist.loc["spec", "distance"]
    # the default's terms are those of the shipped 150-run study of the installed code
    recorded = full[full["alternative"] == "default"].set_index("term")
    now = rec.reference_study_terms().set_index("term")
    assert list(now.index) == list(recorded.index)
    np.testing.assert_allclose(now["ours"], recorded["ours"], rtol=1e-9, equal_nan=True)
    np.testing.assert_allclose(now["z"], recorded["z"], rtol=1e-9, equal_nan=True)


# ------------------------------------------------------------------ the figure


def test_distance_figure_draws_each_alternatives_delta_chi2(tmp_path):
    terms = rec.load_terms()
    fig = distance_figure(terms)
    bars = fig.axes[0].patches
    table = rec.against_today(terms)
    np.testing.assert_allclose([b.get_width() for b in bars], table["delta_chi2"], rtol=1e-12)
    assert [t.get_text() for t in fig.axes[0].get_yticklabels()] == list(table.index)
    done = regenerate(tmp_path / "f", groups=("reconstruction",), pdf=False)
    assert (tmp_path / "f" / "reconstruction_distance.png").is_file(), done
    skipped = regenerate(tmp_path / "g", groups=("reconstruction",), results=tmp_path, pdf=False)
    assert not (tmp_path / "g" / "reconstruction_distance.png").exists(), skipped
