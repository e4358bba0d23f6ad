import math
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
from scipy import stats

from aocs.montecarlo.metrics import (
    PCT_COLUMNS,
    campaign_difference,
    case_summary,
    side_by_side,
    wilson_interval,
)
from aocs.thesis import INDEX_COLUMNS
from aocs.thesis import result_tables as thesis_reference

Z95 = 1.959963984540054  # the 97.5 % normal quantile
SHARED_CSV = Path(__file__).resolve().parents[2] / "shared" / "reference" / "thesis_results.csv"
NAN = math.nan


def wilson_closed_form(k, n, z=Z95):
    """Wilson (1927): (k + z^2/2 -+ z sqrt(k (n-k)/n + z^2/4)) / (n + z^2)."""
    root = z * math.sqrt(k * (n - k) / n + z * z / 4.0)
    return (k + z * z / 2.0 - root) / (n + z * z), (k + z * z / 2.0 + root) / (n + z * z)


def run(kind, status="ok", **outcome):
    """One outcome row with the defaults of a run without any alarm."""
    wheel = kind in ("rw_friction", "rw_tachometer")
    row = {
        "kind": kind,
        "status": status,
        "detectable": kind != "none",
        "false_alarm": False,
        "detected": False,
        "missed": False,
        "detection_time_s": NAN,
        "isolated_as": "unknown",
        "equipment_isolated": False,
        "fault_type_isolated": False if wheel else None,
    }
    row.update(outcome)
    return row


def detected(kind, t, equipment=True, fault_type=None, label="thrusters"):
    extra = {} if fault_type is None else {"fault_type_isolated": fault_type}
    return run(
        kind,
        detected=True,
        detection_time_s=t,
        equipment_isolated=equipment,
        isolated_as=label,
        **extra,
    )


def failed(kind):
    # a failed run has no outcome at all
    return {
        "kind": kind,
        "status": "failed",
        "detectable": None,
        "false_alarm": None,
        "detected": None,
        "missed": None,
        "detection_time_s": NAN,
        "equipment_isolated": None,
        "fault_type_isolated": None,
    }


LEAK_TIMES = [1.0, 2.0, 3.0, 4.0, 5.0, 6.0, 10.0, 20.0]
LOE_TIMES = [0.4, 12.3, 7.7]


def hand_table():
    rows = []
    # leakage: 6 detected and isolated, 2 detected on the wrong equipment, 1 alarm before
    # t_f (a false alarm, not a detection, although residuals cross again later), 1 missed,
    # 2 failed runs
    rows += [detected("leakage", t) for t in LEAK_TIMES[:6]]
    rows += [detected("leakage", t, equipment=False, label="rw1_friction") for t in LEAK_TIMES[6:]]
    rows.append(run("leakage", false_alarm=True, isolated_as="thrusters"))
    rows.append(run("leakage", missed=True))
    rows += [failed("leakage"), failed("leakage")]
    # loe: times counted from the first faulty opening, as given by the outcome rows
    rows += [detected("loe", t) for t in LOE_TIMES]
    rows.append(run("loe", missed=True))
    # stuck closed: 4 detected, 1 undetectable (never commanded open, no alarm)
    rows += [detected("stuck_closed", t) for t in (0.1, 0.2, 0.3, 0.4)]
    rows.append(run("stuck_closed", detectable=False))
    # rw_tachometer: 7 right wheel and type, 1 right wheel wrong type, 1 wrong wheel, 1 miss
    rows += [
        detected("rw_tachometer", 0.1 * (i + 1), True, True, "rw2_tachometer") for i in range(7)
    ]
    rows.append(detected("rw_tachometer", 0.8, True, False, "rw2_friction"))
    rows.append(detected("rw_tachometer", 0.9, False, False, "rw3_tachometer"))
    rows.append(run("rw_tachometer", missed=True))
    # rw_friction: 2 right, 1 failed
    rows += [detected("rw_friction", t, True, True, "rw1_friction") for t in (3.0, 5.0)]
    rows.append(failed("rw_friction"))
    # fault-free: 1 false alarm out of 4 (and one failed run)
    rows += [run("none") for _ in range(3)]
    rows.append(run("none", false_alarm=True, isolated_as="thrusters"))
    rows.append(failed("none"))
    return pd.DataFrame(rows)


@pytest.fixture(scope="module")
def summary():
    return case_summary(hand_table())


# --- Wilson -----------------------------------------------------------------------------


@pytest.mark.parametrize(("k", "n"), [(0, 10), (10, 10), (81, 263), (1, 1), (3, 7), (149, 150)])
def test_wilson_closed_form(k, n):
    lo, hi = wilson_interval(k, n)
    elo, ehi = wilson_closed_form(k, n)
    assert lo == pytest.approx(elo, abs=1e-12)
    assert hi == pytest.approx(ehi, abs=1e-12)
    # and against scipy's independent implementation
    ci = stats.binomtest(k, n).proportion_ci(confidence_level=0.95, method="wilson")
    assert lo == pytest.approx(ci.low, abs=1e-12)
    assert hi == pytest.approx(ci.high, abs=1e-12)


def test_wilson_edges_and_values():
    assert wilson_interval(0, 10)[0] == 0.0
    assert wilson_interval(10, 10)[1] == 1.0
    # (0, n): upper bound z^2 / (n + z^2); (n, n): lower bound n / (n + z^2)
    assert wilson_interval(0, 10)[1] == pytest.approx(Z95**2 / (10 + Z95**2), rel=1e-12)
    assert wilson_interval(10, 10)[0] == pytest.approx(10 / (10 + Z95**2), rel=1e-12)
    lo, hi = wilson_interval(81, 263)
    assert lo < 81 / 263 < hi
    z99 = stats.norm.ppf(0.995)
    lo99, hi99 = wilson_interval(81, 263, confidence=0.99)
    assert (lo99, hi99) == pytest.approx(wilson_closed_form(81, 263, z99), abs=1e-12)
    assert lo99 < lo and hi99 > hi
    assert all(math.isnan(v) for v in wilson_interval(0, 0))


@pytest.mark.parametrize(
    ("k", "n", "c"), [(-1, 5, 0.95), (6, 5, 0.95), (1, 5, 1.0), (1, 5, 0.0), (1.5, 5, 0.95)]
)
def test_wilson_bad_input(k, n, c):
    with pytest.raises(ValueError):
        wilson_interval(k, n, c)


def test_statsmodels_if_installed():
    try:
        from statsmodels.stats.proportion import proportion_confint
    except ImportError:
        # not installed: the scipy comparison above stands in for it
        ci = stats.binomtest(81, 263).proportion_ci(method="wilson")
        assert wilson_interval(81, 263) == pytest.approx((ci.low, ci.high), abs=1e-12)
        return
    for k, n in [(0, 10), (10, 10), (81, 263)]:
        assert wilson_interval(k, n) == pytest.approx(
            proportion_confint(k, n, alpha=0.05, method="wilson"), abs=1e-12
        )


# --- case summary -----------------------------------------------------------------------


def test_layout(summary):
    assert list(summary.index) == [
        "none",
        "leakage",
        "loe",
        "stuck_closed",
        "rw_friction",
        "rw_tachometer",
        "average",
    ]
    assert summary.index.name == "kind"
    for c in INDEX_COLUMNS:
        assert c in summary.columns
    for c in PCT_COLUMNS:
        assert f"{c}_lo" in summary.columns and f"{c}_hi" in summary.columns
    for c in ("n_runs", "n_failed", "n_ok", "n_undetectable"):
        assert summary[c].dtype == np.int64


def test_counts_and_failed_runs(summary):
    s = summary
    assert (s.loc["leakage", "n_runs"], s.loc["leakage", "n_failed"]) == (12, 2)
    assert s.loc["leakage", "n_ok"] == 10
    assert (s.loc["rw_friction", "n_runs"], s.loc["rw_friction", "n_failed"]) == (3, 1)
    assert (s.loc["none", "n_runs"], s.loc["none", "n_failed"]) == (5, 1)
    assert (s.loc["loe", "n_failed"], s.loc["stuck_closed", "n_undetectable"]) == (0, 1)


def test_leakage_definitions(summary):
    r = summary.loc["leakage"]  # 10 finished runs
    assert r["detection_pct"] == pytest.approx(80.0)  # the early alarm is not a detection
    assert r["false_alarm_pct"] == pytest.approx(10.0)
    assert r["miss_detection_pct"] == pytest.approx(10.0)
    assert r["equipment_isolation_pct"] == pytest.approx(60.0)
    assert r["equipment_miss_isolation_pct"] == pytest.approx(20.0)
    assert r["equipment_isolation_pct"] + r["equipment_miss_isolation_pct"] == pytest.approx(
        r["detection_pct"]
    )
    assert math.isnan(r["fault_isolation_pct"]) and math.isnan(r["fault_miss_isolation_pct"])
    assert r["detection_time_mean_s"] == pytest.approx(np.mean(LEAK_TIMES))
    assert r["detection_time_std_s"] == pytest.approx(np.std(LEAK_TIMES, ddof=1))
    lo, hi = wilson_closed_form(8, 10)
    assert (r["detection_pct_lo"], r["detection_pct_hi"]) == pytest.approx((100 * lo, 100 * hi))
    lo, hi = wilson_closed_form(2, 10)
    assert r["equipment_miss_isolation_pct_lo"] == pytest.approx(100 * lo)
    assert r["equipment_miss_isolation_pct_hi"] == pytest.approx(100 * hi)
    assert math.isnan(r["fault_isolation_pct_lo"])


def test_loe_detection_time_as_given(summary):
    r = summary.loc["loe"]
    assert r["detection_pct"] == pytest.approx(75.0)
    assert r["miss_detection_pct"] == pytest.approx(25.0)
    assert r["detection_time_mean_s"] == pytest.approx(np.mean(LOE_TIMES))
    assert r["detection_time_std_s"] == pytest.approx(np.std(LOE_TIMES, ddof=1))


def test_undetectable_is_neither_missed_nor_detected(summary):
    r = summary.loc["stuck_closed"]  # 4 detected of 5 finished, 1 undetectable
    assert r["detection_pct"] == pytest.approx(80.0)
    assert r["miss_detection_pct"] == 0.0 and r["false_alarm_pct"] == 0.0
    excluded = case_summary(hand_table(), exclude_undetectable=True).loc["stuck_closed"]
    assert excluded["detection_pct"] == pytest.approx(100.0)
    assert (excluded["n_ok"], excluded["n_undetectable"]) == (4, 1)


def test_wheel_isolation_levels(summary):
    r = summary.loc["rw_tachometer"]  # 10 runs
    assert r["detection_pct"] == pytest.approx(90.0)
    assert r["equipment_isolation_pct"] == pytest.approx(80.0)
    assert r["equipment_miss_isolation_pct"] == pytest.approx(10.0)
    assert r["fault_isolation_pct"] == pytest.approx(70.0)
    assert r["fault_miss_isolation_pct"] == pytest.approx(10.0)  # right wheel, wrong type
    assert r["miss_detection_pct"] == pytest.approx(10.0)
    # the table identities of 5.4: isolation + miss-isolation = detection (equipment) and
    # = equipment isolation (fault type)
    assert r["fault_isolation_pct"] + r["fault_miss_isolation_pct"] == pytest.approx(
        r["equipment_isolation_pct"]
    )
    times = [0.1 * (i + 1) for i in range(7)] + [0.8, 0.9]
    assert r["detection_time_mean_s"] == pytest.approx(np.mean(times))
    f = summary.loc["rw_friction"]  # 2 finished runs, both right
    assert f["detection_pct"] == 100.0 and f["fault_isolation_pct"] == 100.0
    assert f["fault_miss_isolation_pct"] == 0.0


def test_fault_free_case_only_false_alarms(summary):
    r = summary.loc["none"]
    assert r["false_alarm_pct"] == pytest.approx(25.0)
    lo, hi = wilson_closed_form(1, 4)
    assert (r["false_alarm_pct_lo"], r["false_alarm_pct_hi"]) == pytest.approx(
        (100 * lo, 100 * hi)
    )
    for c in INDEX_COLUMNS:
        if c != "false_alarm_pct":
            assert math.isnan(r[c]), c


def test_average_row(summary):
    faults = ["leakage", "loe", "stuck_closed", "rw_friction", "rw_tachometer"]
    avg = summary.loc["average"]
    assert avg["detection_pct"] == pytest.approx(np.mean([80.0, 75.0, 80.0, 100.0, 90.0]))
    assert avg["false_alarm_pct"] == pytest.approx(np.mean([10.0, 0, 0, 0, 0]))  # not 'none'
    assert avg["fault_isolation_pct"] == pytest.approx(np.mean([100.0, 70.0]))  # wheels only
    assert avg["detection_time_mean_s"] == pytest.approx(
        np.mean([summary.loc[k, "detection_time_mean_s"] for k in faults])
    )
    assert math.isnan(avg["detection_pct_lo"]) and math.isnan(avg["detection_pct_hi"])
    assert avg["n_runs"] == 12 + 4 + 5 + 3 + 10 and avg["n_failed"] == 3


def test_average_matches_thesis_convention():
    ref = thesis_reference()
    t54 = ref[ref["campaign"] == "no_uncertainty"].set_index("case")
    cases = ["leakage", "loe", "stuck_closed", "stuck_open", "rw_friction", "rw_tachometer"]
    assert t54.loc[cases, "detection_pct"].mean() == pytest.approx(97.78, abs=0.01)
    assert t54.loc[cases, "miss_detection_pct"].mean() == pytest.approx(2.22, abs=0.01)
    assert t54.loc[cases, "detection_time_mean_s"].mean() == pytest.approx(80.1, abs=0.05)
    # (the thesis' equipment-isolation average, 90.89, is not the mean 93.11 of its row)


def test_all_failed_case_and_bad_input():
    table = pd.DataFrame([failed("loe"), failed("loe")])
    s = case_summary(table)
    assert (s.loc["loe", "n_runs"], s.loc["loe", "n_failed"], s.loc["loe", "n_ok"]) == (2, 2, 0)
    assert math.isnan(s.loc["loe", "detection_pct"])
    good = hand_table()
    with pytest.raises(ValueError, match="status"):
        case_summary(good.assign(status="crashed"))
    with pytest.raises(ValueError, match="unknown kind"):
        case_summary(good.assign(kind="explosion"))
    with pytest.raises(ValueError, match="missed"):
        case_summary(good.drop(columns="missed"))
    with pytest.raises(ValueError, match="exclusive"):
        case_summary(
            pd.DataFrame([run("loe", detected=True, false_alarm=True, detection_time_s=1.0)])
        )
    with pytest.raises(ValueError, match="detection_time_s"):
        case_summary(pd.DataFrame([run("loe", detected=True)]))


# --- campaign difference, thesis reference, side by side --------------------------------


def test_campaign_difference_points_and_relative():
    cols = {
        "detection_pct": [80.0, 100.0, 50.0],
        "false_alarm_pct": [0.0, 0.0, 10.0],
        "miss_detection_pct": [20.0, 0.0, 0.0],
        "detection_time_mean_s": [2.0, 4.0, 1.0],
    }
    no_unc = pd.DataFrame(cols, index=["leakage", "rw_friction", "average"])
    unc = pd.DataFrame(
        {
            "detection_pct": [60.0, 75.0, 40.0, 0.0],
            "false_alarm_pct": [20.0, 0.0, 15.0, 5.0],
            "miss_detection_pct": [20.0, 5.0, 0.0, 0.0],
            "detection_time_mean_s": [2.0, 3.0, 1.5, NAN],
        },
        index=["rw_friction", "leakage", "average", "none"],
    )
    d = campaign_difference(no_unc, unc)
    assert list(d.index) == ["leakage", "rw_friction", "average"]  # cases in both, in order
    assert list(d.columns) == ["detection_pct", "miss_detection_pct", "false_alarm_pct"]
    assert d.loc["leakage", "detection_pct"] == pytest.approx(75.0 - 80.0)
    assert d.loc["rw_friction", "detection_pct"] == pytest.approx(60.0 - 100.0)
    assert d.loc["rw_friction", "false_alarm_pct"] == pytest.approx(20.0)
    assert d.loc["leakage", "miss_detection_pct"] == pytest.approx(-15.0)
    assert d.loc["average", "false_alarm_pct"] == pytest.approx(5.0)
    r = campaign_difference(no_unc, unc, relative=True)
    assert r.loc["leakage", "detection_pct"] == pytest.approx(100 * (75 - 80) / 80)
    assert r.loc["leakage", "detection_time_mean_s"] == pytest.approx(100 * (3 - 2) / 2)
    assert r.loc["leakage", "false_alarm_pct"] == 0.0  # 0 -> 0
    assert math.isnan(r.loc["rw_friction", "false_alarm_pct"])  # 0 -> 20: thesis' "-"


def test_campaign_difference_reproduces_table_5_6_leakage():
    ref = thesis_reference()
    t54 = ref[ref["campaign"] == "no_uncertainty"].set_index("case")
    t55 = ref[ref["campaign"] == "uncertainty"].set_index("case")
    r = campaign_difference(t54, t55, relative=True)
    assert r.loc["leakage", "detection_pct"] == pytest.approx(-33.55, abs=0.01)
    assert r.loc["leakage", "miss_detection_pct"] == pytest.approx(695.52, abs=0.01)
    assert r.loc["rw_tachometer", "detection_pct"] == pytest.approx(-10.74, abs=0.01)
    d = campaign_difference(t54, t55)
    assert d.loc["loe", "detection_pct"] == pytest.approx(67.33 - 87.33)
    assert "none" not in d.index


def test_thesis_reference():
    ref = thesis_reference()
    assert len(ref) == 15
    assert list(ref.columns) == ["campaign", "case", *INDEX_COLUMNS]
    assert (ref["campaign"] == "no_uncertainty").sum() == 7
    assert (ref["campaign"] == "uncertainty").sum() == 8
    row = ref[(ref["campaign"] == "uncertainty") & (ref["case"] == "none")].iloc[0]
    assert row["false_alarm_pct"] == pytest.approx(25.3) and math.isnan(row["detection_pct"])
    if SHARED_CSV.exists():  # the shipped copy is the shared reference
        pd.testing.assert_frame_equal(ref, thesis_reference(SHARED_CSV))


def test_side_by_side(summary):
    sbs = side_by_side(summary, "no_uncertainty")
    assert sbs.columns.names == ["index", "source"]
    assert set(sbs.columns.get_level_values("source")) == {"ours", "thesis"}
    assert list(sbs.columns.get_level_values("index").unique()) == list(INDEX_COLUMNS)
    # cases of either table, in table order ('stuck_open' only in the thesis')
    assert list(sbs.index) == [
        "none",
        "leakage",
        "loe",
        "stuck_closed",
        "stuck_open",
        "rw_friction",
        "rw_tachometer",
        "average",
    ]
    assert sbs.loc["leakage", ("detection_pct", "ours")] == pytest.approx(80.0)
    assert sbs.loc["leakage", ("detection_pct", "thesis")] == pytest.approx(99.33)
    assert math.isnan(sbs.loc["stuck_open", ("detection_pct", "ours")])
    assert math.isnan(sbs.loc["none", ("false_alarm_pct", "thesis")])  # no row in 5.4
    unc = side_by_side(summary, "uncertainty")
    assert unc.loc["none", ("false_alarm_pct", "thesis")] == pytest.approx(25.3)
    with pytest.raises(ValueError, match="no_uncertainty"):
        side_by_side(summary, "both")


def test_designs_side_by_side_puts_the_printed_values_beside_each_source():
    from aocs.montecarlo.metrics import designs_side_by_side

    ref = pd.DataFrame(
        {
            "campaign": ["uncertainty", "uncertainty"],
            "case": ["none", "leakage"],
            "detection_pct": [np.nan, 66.0],
            "equipment_isolation_pct": [np.nan, 44.67],
            "false_alarm_pct": [25.3, 28.67],
        }
    )
    ours = pd.DataFrame(
        {
            "detection_pct": [np.nan, 90.0],
            "detection_pct_lo": [np.nan, 80.0],
            "detection_pct_hi": [np.nan, 95.0],
            "equipment_isolation_pct": [np.nan, 85.0],
            "false_alarm_pct": [1.0, 0.0],
            "n_runs": [150, 150],
        },
        index=pd.Index(["none", "leakage"], name="kind"),
    )
    table = designs_side_by_side({"robust": {"uncertainty": ours}}, reference=ref)
    got = table.set_index(["campaign", "kind", "index", "source"])
    assert got.loc[("uncertainty", "leakage", "detection_pct", "thesis"), "value"] == 66.0
    row = got.loc[("uncertainty", "leakage", "detection_pct", "robust")]
    assert (row["value"], row["lo"], row["hi"], row["n_runs"]) == (90.0, 80.0, 95.0, 150.0)
    assert got.loc[("uncertainty", "none", "false_alarm_pct", "robust"), "value"] == 1.0
    assert set(table["campaign"]) == {"uncertainty"}  # no printed rows of the other
    with pytest.raises(ValueError, match="campaign"):
        designs_side_by_side({"robust": {"nominal": ours}}, reference=ref)


# ------------------------------------------------ the campaign's isolation (issue 15)


def test_isolation_confusion_counts_detected_finished_fault_runs_by_hand(isolation_rows):
    from aocs.fdi.isolation import LABELS
    from aocs.montecarlo.metrics import isolation_confusion

    c = isolation_confusion(isolation_rows.copy())
    assert list(c.columns) == list(LABELS)
    assert list(c.index) == ["thrusters", "rw1_tachometer", "rw2_friction", "rw4_friction"]
    expected = {
        ("thrusters", "thrusters"): 2,
        ("thrusters", "rw2_friction"): 1,
        ("rw2_friction", "thrusters"): 1,
        ("rw2_friction", "rw2_friction"): 2,
        ("rw4_friction", "unknown"): 1,
        ("rw1_tachometer", "rw1_tachometer"): 1,
        ("rw1_tachometer", "rw1_friction"): 1,
    }
    for (a, b), k in expected.items():
        assert c.loc[a, b] == k
    assert int(c.to_numpy().sum()) == sum(expected.values()) == 9


def test_isolation_confusion_reads_a_kept_scale_column(isolation_rows):
    from aocs.montecarlo.metrics import isolation_confusion

    rows = isolation_rows.copy()
    rows["isolated_as_at_0.5"] = "unknown"
    c = isolation_confusion(rows, "isolated_as_at_0.5")
    assert c["unknown"].sum() == 9 and c.drop(columns="unknown").to_numpy().sum() == 0


@pytest.mark.parametrize(
    "rows, column, message",
    [
        ("rows", "isolated_as", "rows must be a pandas DataFrame"),
        (None, "isolated_as_at_3", r"need the columns \['isolated_as_at_3'\]"),
        (None, 3, "column must be"),
    ],
)
def test_isolation_confusion_refuses_bad_input(isolation_rows, rows, column, message):
    from aocs.montecarlo.metrics import isolation_confusion

    with pytest.raises(ValueError, match=message):
        isolation_confusion(isolation_rows.copy() if rows is None else rows, column)


def test_isolation_confusion_refuses_unknown_labels(isolation_rows):
    from aocs.montecarlo.metrics import isolation_confusion

    rows = isolation_rows.copy()
    rows.loc[0, "isolated_as"] = "rw9_friction"
    with pytest.raises(ValueError, match=r"must be one of .*got \['rw9_friction'\]"):
        isolation_confusion(rows)
