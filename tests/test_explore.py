"""Threshold callbacks of the explorers: new thresholds change the outcomes as defined."""

import asyncio
import dataclasses

import numpy as np
import pandas as pd
import pytest
from scipy import stats

import aocs
from aocs.explore import CampaignThresholdExplorer, SampleRunExplorer, explorer_fault
from aocs.fdi.isolation import RESIDUAL_GROUPS, RESIDUAL_NAMES
from aocs.fdi.redecide import group_thresholds, rethreshold
from aocs.montecarlo.campaign import run_one
from aocs.montecarlo.sampling import sample_runs
from aocs.montecarlo.thresholds import (
    rethreshold_rows,
    roc_auc,
    roc_curve,
    scale_for_false_alarm_rate,
    threshold_rates,
)
from aocs.thesis import SAMPLE_FAULTS, SAMPLE_SEED


@pytest.fixture(scope="module")
def case():
    return aocs.load_case()


@pytest.fixture(scope="module")
def traced(case):
    kinds = ("none", "leakage", "rw_tachometer")
    return {
        k: aocs.simulate(SAMPLE_FAULTS[k], seed=SAMPLE_SEED, case=case, record_every=1)
        for k in kinds
    }


@pytest.mark.parametrize("kind", ["none", "leakage", "rw_tachometer"])
def test_rethreshold_at_the_calibrated_thresholds_is_the_kernels_outcome(traced, kind):
    """Re-deciding in numpy from the recorded g(k) reproduces the jitted kernel's decisions."""
    run = traced[kind]
    ours = rethreshold(run, run.calibration.thresholds)
    kernel = run.outcome()
    for key, value in kernel.items():
        if isinstance(value, float) and np.isnan(value):
            assert np.isnan(ours[key]), key
        else:
            assert ours[key] == value, key
    np.testing.assert_array_equal(ours["first_cross_s"], run.first_cross_s)


def test_higher_thresholds_detect_later_and_at_last_miss(traced):
    run = traced["leakage"]
    base = run.calibration.thresholds
    times = []
    for scale in (1.0, 2.0, 10.0, 100.0):
        o = rethreshold(run, group_thresholds(base, dict.fromkeys(RESIDUAL_GROUPS, scale)))
        assert o["detected"] and not o["false_alarm"]
        times.append(o["detection_time_s"])
    assert times == sorted(times) and times[-1] > times[0]
    never = rethreshold(run, base * 1e12)
    assert never["missed"] and not never["detected"] and np.isnan(never["first_alarm_s"])


def test_a_threshold_just_below_the_fault_free_maximum_makes_a_false_alarm(traced, case):
    """(4.37): λ = [g >= Υ]; a fault-free run alarms iff some armed g reaches its Υ."""
    run = traced["none"]
    base = run.calibration.thresholds
    arm = int(round(case.fdi.arm_after_s / case.simulation.dt_s))
    ratio = (run.traces.glr[arm:] / base).max(axis=0)  # largest g/Υ of each residual
    worst = int(np.argmax(ratio))
    group = next(g for g, idx in RESIDUAL_GROUPS.items() if worst in idx)
    peak = float(ratio[list(RESIDUAL_GROUPS[group])].max())
    below = rethreshold(run, group_thresholds(base, {group: 0.999 * peak}))
    above = rethreshold(run, group_thresholds(base, {group: 1.001 * peak}))
    assert below["false_alarm"] and RESIDUAL_NAMES[worst] in below["fired"].split(",")
    assert not above["false_alarm"] and np.isnan(above["first_alarm_s"])


def test_rethreshold_needs_a_run_traced_at_every_step(case, traced):
    run = aocs.simulate(seed=1, case=case, record_every=10)
    with pytest.raises(ValueError, match="record_every=1"):
        rethreshold(run, run.calibration.thresholds)
    with pytest.raises(ValueError, match="17 finite numbers"):
        rethreshold(traced["none"], np.ones(3))


def test_group_thresholds_scales_one_group_and_rejects_bad_input():
    base = np.arange(1.0, 18.0)
    out = group_thresholds(base, {"wheel_speed": 2.0})
    np.testing.assert_array_equal(out[9:13], 2 * base[9:13])
    np.testing.assert_array_equal(np.delete(out, range(9, 13)), np.delete(base, range(9, 13)))
    with pytest.raises(ValueError, match="allowed: attitude, rate, wheel_speed"):
        group_thresholds(base, {"rates": 1.0})
    with pytest.raises(ValueError, match="finite number > 0"):
        group_thresholds(base, {"rate": 0.0})


def _rows(specs):
    """Campaign-like rows from (kind, component, detectable, {col: value}) with unit Υ."""
    rows = []
    for kind, component, detectable, maxima in specs:
        row = {"kind": kind, "status": "ok", "component": component, "detectable": detectable}
        for name in RESIDUAL_NAMES:
            row[f"glr_max_before_{name}"] = 0.1
            row[f"glr_max_after_{name}"] = 0.1
        row.update(maxima)
        for c in ("false_alarm", "detected", "missed", "equipment_isolated"):
            row[c] = None
        row.update(detection_time_s=np.nan, isolated_as="", fault_type_isolated=None, fired="")
        rows.append(row)
    return pd.DataFrame(rows)


def test_rethreshold_rows_follows_the_definitions_on_hand_made_maxima():
    rows = _rows(
        [
            ("none", None, False, {"glr_max_before_rate_x": 0.5}),
            ("leakage", 3, True, {"glr_max_after_rate_y": 3.0}),
            ("leakage", 5, True, {"glr_max_before_att1_x": 2.0, "glr_max_after_rate_y": 3.0}),
            ("rw_friction", 2, True, {"glr_max_after_wheel2_friction": 2.0}),
            ("rw_tachometer", 4, True, {
                "glr_max_after_wheel4_speed": 5.0, "glr_max_after_wheel4_friction": 5.0,
            }),
        ]
    )  # fmt: skip
    unit = np.ones(17)
    out = rethreshold_rows(rows, unit)
    assert list(out["false_alarm"]) == [False, False, True, False, False]
    assert list(out["detected"]) == [False, True, False, True, True]
    assert list(out["isolated_as"]) == [
        "unknown",
        "thrusters",
        "thrusters",
        "rw2_friction",
        "rw4_tachometer",
    ]
    assert list(out["fault_type_isolated"][3:]) == [True, True]
    # the rate scale above 3 hides the leakage; friction above 2 hides the friction fault
    hidden = rethreshold_rows(rows, group_thresholds(unit, {"rate": 4, "wheel_friction": 3}))
    assert list(hidden["missed"]) == [False, True, False, True, False]
    # a low rate threshold turns the fault-free run's 0.5 into a false alarm
    low = rethreshold_rows(rows, group_thresholds(unit, {"rate": 0.4}))
    assert bool(low["false_alarm"].iloc[0])
    rates = threshold_rates(rows, unit)
    assert rates.loc["none", "false_alarm_pct"] == 0.0
    assert rates.loc["leakage", "detection_pct"] == 50.0
    assert rates.loc["leakage", "false_alarm_pct"] == 50.0
    assert rates.loc["rw_friction", "fault_isolation_pct"] == 100.0
    assert np.isnan(rates.loc["leakage", "detection_time_mean_s"])


def test_threshold_rates_at_scale_one_agree_with_the_stored_campaign_rows(case):
    """For faults whose first effect is t_f the maxima give the runs' own outcomes."""
    rows = []
    for kind, n in (("none", 1), ("leakage", 2), ("rw_tachometer", 1)):
        for i, row in sample_runs(kind, n, 2019, case).iterrows():
            rows.append(run_one(kind, int(i), 2019, False, row.to_dict(), case))
    rows = pd.DataFrame(rows)
    again = rethreshold_rows(rows, aocs.fdi.calibration.default_calibration(case).thresholds)
    for col in ("false_alarm", "detected", "missed", "equipment_isolated"):
        assert list(again[col].astype(bool)) == list(rows[col].astype(bool)), col


def _gaussian_rows(rng, n_free=300, n_fault=300, shift=1.0):
    """Rows whose rate-group statistic is |N(0,1)|-like before and shifted after."""
    specs = []
    for _ in range(n_free):
        specs.append(("none", None, False, {"glr_max_before_rate_x": np.exp(rng.normal())}))
    for _ in range(n_fault):
        specs.append(
            (
                "leakage",
                1,
                True,
                {
                    "glr_max_before_rate_x": np.exp(rng.normal()),
                    "glr_max_after_rate_x": np.exp(rng.normal(shift)),
                },
            )
        )
    rows = _rows(specs)
    for name in RESIDUAL_NAMES:  # the other residuals of the group stay far below
        if name.startswith("rate") and name != "rate_x":
            rows[f"glr_max_before_{name}"] = rows[f"glr_max_after_{name}"] = 1e-9
    return rows


def test_roc_curve_area_is_the_mann_whitney_probability():
    rng = np.random.default_rng(7)
    rows = _gaussian_rows(rng)
    curve = roc_curve(rows, "rate", np.ones(17))
    assert curve["false_alarm_rate"].is_monotonic_increasing
    assert curve["detection_rate"].is_monotonic_increasing
    assert curve.iloc[0][["false_alarm_rate", "detection_rate"]].tolist() == [0.0, 0.0]
    assert curve.iloc[-1][["false_alarm_rate", "detection_rate"]].tolist() == [1.0, 1.0]
    free = rows["kind"].eq("none").to_numpy()
    neg = np.concatenate(
        [rows.loc[free, "glr_max_before_rate_x"], rows.loc[~free, "glr_max_before_rate_x"]]
    )
    pos = rows.loc[~free, "glr_max_after_rate_x"].to_numpy()
    u = stats.mannwhitneyu(pos, neg).statistic
    assert roc_auc(curve) == pytest.approx(u / (pos.size * neg.size), abs=1e-12)
    # and the binormal closed form Φ(d/√2) within sampling error
    assert roc_auc(curve) == pytest.approx(stats.norm.cdf(1 / np.sqrt(2)), abs=0.04)


def test_roc_curve_rejects_unknown_groups_and_kinds():
    rows = _gaussian_rows(np.random.default_rng(1), 5, 5)
    with pytest.raises(ValueError, match="allowed: attitude"):
        roc_curve(rows, "speed", np.ones(17))
    with pytest.raises(ValueError, match="allowed: leakage"):
        roc_curve(rows, "rate", np.ones(17), kinds=("leak",))


def test_explorer_fault_defaults_and_errors(case):
    assert explorer_fault("leakage") == SAMPLE_FAULTS["leakage"]
    f = explorer_fault("rw_friction", component=2, magnitude=5.0, t_f_s=100.0)
    assert (f.component, f.coulomb_magnitude, f.t_f_s) == (2, 5.0, 100.0)
    assert f.viscous_magnitude == SAMPLE_FAULTS["rw_friction"].viscous_magnitude
    explorer_fault("loe", component=7).validate(case)  # LOE has no component
    with pytest.raises(ValueError, match="allowed: none, leakage"):
        explorer_fault("leak")


def test_explorer_widget_callbacks_rethreshold_without_rerunning(case):
    ipywidgets = pytest.importorskip("ipywidgets")
    ex = SampleRunExplorer(case=case)
    box = ex.widget(kind="leakage")
    assert isinstance(box, ipywidgets.VBox) and "aocs-explorer" in box._dom_classes
    run = ex.result
    assert ex.status.value.startswith("detected 0.5 s after the fault")
    ex.controls["rate"].value = 4.0  # the rate residuals now fire later
    assert ex.result is run  # no new simulation
    slower = ex.status.value
    assert slower.startswith("detected") and slower != "detected 0.5 s"
    expected = rethreshold(run, group_thresholds(run.calibration.thresholds, {"rate": 4.0}))
    assert f"{expected['detection_time_s']:.1f} s" in slower
    ex.controls["kind"].value = "none"  # a simulation control reruns
    assert ex.result is not run and ex.result.fault.kind == "none"
    fig, status = ex.redraw({"rate": 4.0})
    assert status == "no alarm" and len(fig.axes) == 8


def _png_pixels(fig) -> np.ndarray:
    import io

    import matplotlib.image

    png = io.BytesIO()
    fig.savefig(png, format="png", dpi=100)  # the widget's resolution
    png.seek(0)
    return matplotlib.image.imread(png, format="png")


def test_a_threshold_slider_moves_the_lines_on_the_figure_it_showed(case):
    pytest.importorskip("ipywidgets")
    import base64
    import io

    import matplotlib.image

    ex = SampleRunExplorer(case=case)
    ex.widget(kind="leakage")
    first = ex._overview.figure
    ex.controls["rate"].value = 0.3
    assert ex._overview.figure is first  # moved in place, not drawn anew
    shown = ex.output.outputs[0]["data"]["image/png"]
    if isinstance(shown, str):  # the widget's output keeps PNGs base64-encoded
        shown = base64.b64decode(shown)
    pixels = matplotlib.image.imread(io.BytesIO(shown), format="png")
    fresh, status = ex.redraw({"rate": 0.3})  # what a new figure shows
    np.testing.assert_array_equal(pixels, _png_pixels(fresh))
    assert ex.status.value == status
    ex.controls["seed"].value = 7  # a new run: a new figure
    assert ex._overview.figure is not first and ex._overview.result is ex.result


def test_scale_for_false_alarm_rate_gives_that_many_fault_free_alarms():
    rng = np.random.default_rng(3)
    rows = _gaussian_rows(rng, n_free=40, n_fault=5)
    unit = np.ones(17)
    for rate in (0.0, 0.1, 0.25, 0.5):
        scale = scale_for_false_alarm_rate(rows, unit, rate)
        free = rethreshold_rows(rows, unit * scale)["kind"].eq("none")
        alarms = rethreshold_rows(rows, unit * scale)["false_alarm"][free]
        assert int(alarms.sum()) == int(np.floor(rate * 40))
        # a hair lower and one more fault-free run alarms
        lower = rethreshold_rows(rows, unit * scale * (1 - 1e-9))["false_alarm"][free]
        assert int(lower.sum()) == int(np.floor(rate * 40)) + 1
    with pytest.raises(ValueError, match=r"rate must be in \[0, 1\)"):
        scale_for_false_alarm_rate(rows, unit, 1.0)
    with pytest.raises(ValueError, match="no finished fault-free run"):
        scale_for_false_alarm_rate(rows[rows["kind"] != "none"], unit, 0.25)


# --------------------------------------------------------------------------- widget behaviour


def _counting(explorer, method, during=None):
    """Wrap an explorer's drawing method: record each call's scales, and run
    ``during[i]()`` inside the i-th call (0-based)."""
    calls = []
    real = getattr(explorer, method)
    during = dict(during or {})

    def wrapper(scales=None):
        calls.append(dict(scales or {}))
        during.pop(len(calls) - 1, lambda: None)()
        return real(scales)

    setattr(explorer, method, wrapper)
    return calls


def test_explorer_error_stays_in_the_status_until_a_redraw_succeeds(case):
    pytest.importorskip("ipywidgets")
    ex = SampleRunExplorer(case=case)
    ex.widget(kind="none")
    run, plot = ex.result, ex.output.outputs
    ex.controls["seed"].value = -5  # numpy seeds must be >= 0
    status = ex.status.value
    assert status.startswith("error:") and "seed" in status and "-5" in status
    assert "stale" in status and "aocs-error" in ex.status._dom_classes
    assert ex.result is run and ex.output.outputs == plot  # the last good plot stays
    ex.controls["rate"].value = 2.0  # the seed is still bad: the error stays
    assert "-5" in ex.status.value and "aocs-error" in ex.status._dom_classes
    ex.controls["seed"].value = 7
    assert ex.result is not run and ex.result.seed == 7
    expected = rethreshold(ex.result, group_thresholds(ex.calibration.thresholds, {"rate": 2.0}))
    assert not expected["false_alarm"] and np.isnan(expected["first_alarm_s"])
    assert ex.status.value == "no alarm" and "aocs-error" not in ex.status._dom_classes
    assert ex.output.outputs != plot


def test_explorer_says_when_a_typed_value_is_clamped(case):
    pytest.importorskip("ipywidgets")
    ex = SampleRunExplorer(case=case)
    ex.widget(kind="leakage")
    lo, hi = case.faults.leakage_magnitude
    low = lo + (hi - lo) / 100  # the slider's minimum (the explorer's ranges)
    ex.entries["magnitude"].value = 7.0
    assert ex.status.value.startswith(f"magnitude 7 is outside {low:g}..{hi:g}; using {hi:g}")
    assert "aocs-warning" in ex.status._dom_classes
    assert ex.controls["magnitude"].value == hi and ex.entries["magnitude"].value == hi
    assert ex.result.fault.magnitude == hi  # the run is the clamped value's
    at_bound = ex.result
    ex.entries["magnitude"].value = 9.0  # the slider is already at the bound: still said
    assert ex.status.value.startswith(f"magnitude 9 is outside {low:g}..{hi:g}; using {hi:g}")
    assert ex.result is at_bound  # same simulation controls: no rerun
    ex.entries["rate"].value = 0.01
    assert ex.status.value.startswith("Υ × rate 0.01 is outside 0.1..4; using 0.1")
    assert ex.controls["rate"].value == 0.1
    ex.entries["rate"].value = 2.0  # in range: taken as typed, no note
    assert ex.controls["rate"].value == 2.0
    assert ex.status.value.startswith("detected") and "aocs-warning" not in ex.status._dom_classes
    ex.controls["component"].value = 3  # the text boxes follow the sliders
    assert ex.entries["component"].value == 3


def test_explorer_draws_a_burst_of_slider_moves_once_with_the_last_value(case):
    pytest.importorskip("ipywidgets")
    queue = []  # the injected scheduler: the test decides when deferred redraws run
    ex = SampleRunExplorer(case=case)
    ex.widget(kind="none", schedule=queue.append)
    # the second redraw sees a change arrive while it draws
    later_change = {1: lambda: setattr(ex.controls["attitude"], "value", 2.0)}
    drawn = _counting(ex, "move_thresholds", during=later_change)
    values = [1.0 + 0.05 * i for i in range(1, 11)]  # ten arrow-key presses
    for v in values:
        ex.controls["rate"].value = v
    assert drawn == [] and len(queue) == 1 and ex.pending
    queue.pop()()
    assert [d["rate"] for d in drawn] == [values[-1]] and not ex.pending
    # a change while drawing is drawn once more afterwards, with its value
    ex.controls["rate"].value = 3.0
    queue.pop()()
    assert len(queue) == 1 and ex.pending
    queue.pop()()
    assert [(d["rate"], d["attitude"]) for d in drawn[1:]] == [(3.0, 1.0), (3.0, 2.0)]
    # flush() is the synchronous path; the redraw it ran is not repeated
    ex.controls["rate"].value = 0.5
    ex.flush()
    assert drawn[-1]["rate"] == 0.5 and not ex.pending
    queue.pop()()
    assert len(drawn) == 4


def test_campaign_explorer_coalesces_slider_moves_on_the_asyncio_loop(case):
    """In a kernel, changes arrive as separate callbacks of the running asyncio loop."""
    pytest.importorskip("ipywidgets")
    rows = _gaussian_rows(np.random.default_rng(5), 30, 30)
    unit = dataclasses.replace(
        aocs.fdi.calibration.default_calibration(case), thresholds=np.ones(17)
    )
    ex = CampaignThresholdExplorer(rows, case=case, calibration=unit)
    ex.widget()  # no loop runs here: drawn at once
    assert ex.table.equals(ex.rates({}))
    drawn = _counting(ex, "update")
    values = [1.0 + 0.1 * i for i in range(1, 11)]

    async def burst():
        loop = asyncio.get_running_loop()
        for v in values:  # one comm message each, all queued before the redraw is due
            loop.call_soon(setattr, ex.sliders["rate"], "value", v)
        for _ in range(200):  # until the deferred redraw has run (bounded)
            await asyncio.sleep(0.01)
            if drawn and not ex.pending:
                break

    asyncio.run(burst())
    assert [d["rate"] for d in drawn] == [values[-1]]
    assert ex.table.equals(ex.rates({g: s.value for g, s in ex.sliders.items()}))
    (shown,) = ex.table_output.outputs
    leak = ex.table.loc["leakage", ("detection_pct", "current")]
    assert f"{leak:.2f}" in shown["data"]["text/html"]
    # and the campaign explorer reports clamped typed thresholds too
    ex.entries["attitude"].value = 9.0
    assert ex.status.value == "Υ × attitude 9 is outside 0.1..4; using 4"
    assert drawn[-1]["attitude"] == 4.0


@pytest.mark.parametrize(
    "fault",
    [
        aocs.Fault("stuck_open", component=3, t_f_s=30.0),
        aocs.Fault("rw_tachometer", component=1, magnitude=1.5, t_f_s=20.0),
    ],
    ids=["stuck_open", "rw_tachometer"],
)
def test_rethreshold_equals_the_kernel_for_a_fault_before_arming(fault):
    # the kernel's isolation log opens before arming for a fault acting by then
    run = aocs.simulate(fault, seed=90210, record_every=1)
    assert fault.t_f_s < run.case.fdi.arm_after_s
    again = rethreshold(run, run.calibration.thresholds)
    stored = run.outcome()
    for key in ("detected", "false_alarm", "isolated_as", "fired", "equipment_isolated"):
        assert again[key] == stored[key], key
    assert again["isolated_as"] != "unknown"
