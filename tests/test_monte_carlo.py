"""Monte Carlo notebook (5.4.1): ROC and threshold-sweep figures, campaign threshold explorer.

The figures and the explorer are checked on synthetic campaign rows whose GLR maxima are
drawn from known Gaussian laws, against independent counts in numpy and against scipy's
Mann-Whitney U; the notebook runs under papermill with a 2-run study.
"""

import re
from pathlib import Path

import numpy as np
import pandas as pd
import papermill as pm
import pytest
from figure_checks import assert_legends_hide_no_point, display_points, legends
from notebook_runner import execute
from scipy import stats

from aocs.explore import CampaignThresholdExplorer
from aocs.fdi.calibration import default_calibration
from aocs.fdi.isolation import N_RESIDUALS, RESIDUAL_GROUPS, RESIDUAL_NAMES
from aocs.fdi.redecide import GROUPS, group_thresholds
from aocs.model.case import load_case
from aocs.montecarlo.thresholds import rethreshold_rows, roc_curve, threshold_rates
from aocs.plotting.campaign import (
    detection_influence,
    report_figures,
    roc_figure,
    sampled_parameters,
    threshold_rates_figure,
)

ROOT = Path(__file__).resolve().parents[1]
NOTEBOOK = ROOT / "notebooks" / "monte_carlo.ipynb"

#: Mean shift of the normalised post-fault statistics g/Υ of each faulty kind, per group.
SHIFTS = {
    "leakage": {"rate": 1.0},
    "rw_friction": {"wheel_friction": 1.0, "rate": 0.5},
}
N_PER_KIND = 120


@pytest.fixture(scope="module")
def thresholds():
    return default_calibration(load_case()).thresholds


def _synthetic_rows(thresholds, seed=11):
    """Campaign rows with Gaussian normalised GLR maxima z = g/Υ in all 34 columns.

    Fault-free stretches: z ~ N(0.4, 0.2) (clipped at 0.05, so that every stretch has a
    positive maximum); after the fault of a faulty run the groups of :data:`SHIFTS` are
    shifted up. The stored outcome columns are those of the thresholds themselves.
    """
    rng = np.random.default_rng(seed)
    records = []
    for kind in ("none", *SHIFTS):
        for i in range(N_PER_KIND):
            before = np.clip(rng.normal(0.4, 0.2, N_RESIDUALS), 0.05, None)
            after = np.clip(rng.normal(0.4, 0.2, N_RESIDUALS), 0.05, None)
            for group, shift in SHIFTS.get(kind, {}).items():
                idx = list(RESIDUAL_GROUPS[group])
                after[idx] += rng.normal(shift, 0.5, len(idx))
            rec = {
                "run_id": f"{kind}-{i:05d}",
                "kind": kind,
                "run_index": i,
                "status": "ok",
                "detectable": kind != "none",
                "component": None
                if kind == "none"
                else int(rng.integers(1, 13 if kind == "leakage" else 5)),
                "t_f_s": np.nan if kind == "none" else float(rng.uniform(0, 7000)),
                "magnitude": float(rng.uniform(0, 0.5)) if kind == "leakage" else np.nan,
                "coulomb_magnitude": float(rng.uniform(1, 10))
                if kind == "rw_friction"
                else np.nan,
                "viscous_magnitude": float(rng.uniform(1, 20))
                if kind == "rw_friction"
                else np.nan,
                "fired": "",
                "isolated_as": "unknown",
            }
            for j, name in enumerate(RESIDUAL_NAMES):
                rec[f"glr_max_before_{name}"] = before[j] * thresholds[j]
                rec[f"glr_max_after_{name}"] = after[j] * thresholds[j]
            records.append(rec)
    rows = pd.DataFrame(records)
    rows["component"] = rows["component"].astype("Int64")
    for c in ("false_alarm", "detected", "missed", "equipment_isolated", "fault_type_isolated"):
        rows[c] = pd.array([None] * len(rows), dtype="boolean")
    rows["detection_time_s"] = np.nan
    # stored outcomes: those of the thresholds themselves, with some detection times
    stored = rethreshold_rows(rows, thresholds)
    stored["detection_time_s"] = np.where(
        stored["detected"].fillna(False).astype(bool), rng.uniform(0.1, 50, len(rows)), np.nan
    )
    return stored


@pytest.fixture(scope="module")
def rows(thresholds):
    return _synthetic_rows(thresholds)


def _z(rows, thresholds, which):
    """Normalised maxima g/Υ, shape (runs, 17)."""
    cols = [f"glr_max_{which}_{n}" for n in RESIDUAL_NAMES]
    return rows[cols].to_numpy(dtype=float) / thresholds


def _group_statistics(rows, thresholds, group):
    """Independent negatives / positives of one group's ROC (the definitions of 5.4.1)."""
    idx = list(RESIDUAL_GROUPS[group])
    zb = _z(rows, thresholds, "before")[:, idx].max(axis=1)
    za = _z(rows, thresholds, "after")[:, idx].max(axis=1)
    free = rows["kind"].eq("none").to_numpy()
    negatives = np.concatenate([np.maximum(zb[free], za[free]), zb[~free]])
    positives = za[~free]
    return negatives, positives


def _legend_auc(ax):
    out = {}
    for text in ax.get_legend().get_texts():
        m = re.fullmatch(r"(\w+) \(AUC ([0-9.]+)\)", text.get_text())
        if m:
            out[m.group(1)] = float(m.group(2))
    return out


# --------------------------------------------------------------------------- ROC figure


def test_roc_figure_draws_roc_curve_with_the_mann_whitney_auc(rows, thresholds):
    fig = roc_figure(rows, thresholds)
    assert len(fig.axes) == 1
    ax = fig.axes[0]
    assert ax.get_xlabel() == "false-alarm rate [-]"
    assert ax.get_ylabel() == "detection rate [-]"
    lines = {line.get_gid(): line for line in ax.get_lines() if line.get_gid()}
    aucs = _legend_auc(ax)
    assert set(aucs) == set(GROUPS)
    for group in GROUPS:
        curve = roc_curve(rows, group, thresholds)
        line = lines[f"roc_{group}"]
        np.testing.assert_array_equal(line.get_xdata(), curve["false_alarm_rate"])
        np.testing.assert_array_equal(line.get_ydata(), curve["detection_rate"])
        neg, pos = _group_statistics(rows, thresholds, group)
        u = stats.mannwhitneyu(pos, neg).statistic
        assert aucs[group] == pytest.approx(u / (pos.size * neg.size), abs=5e-5)
        # the calibrated operating point: rates of the statistics reaching scale 1
        mark = lines[f"calibrated_{group}"]
        assert mark.get_xdata()[0] == pytest.approx(np.mean(neg >= 1.0), abs=1e-12)
        assert mark.get_ydata()[0] == pytest.approx(np.mean(pos >= 1.0), abs=1e-12)
    # the shifted groups separate (friction only in half the faulty runs), the unshifted
    # ones are at chance level (the same law on both sides)
    assert aucs["rate"] > 0.75 and aucs["wheel_friction"] > 0.6
    assert abs(aucs["attitude"] - 0.5) < 0.06
    diagonal = next(line for line in ax.get_lines() if line.get_label() == "chance")
    assert list(diagonal.get_xdata()) == [0, 1] and list(diagonal.get_ydata()) == [0, 1]


def test_roc_figure_marks_the_current_scales(rows, thresholds):
    fig = roc_figure(rows, thresholds, kinds=("leakage",), scales={"rate": 1.7})
    lines = {line.get_gid(): line for line in fig.axes[0].get_lines() if line.get_gid()}
    neg, _ = _group_statistics(rows, thresholds, "rate")  # all fault-free stretches
    pos = _z(rows[rows.kind == "leakage"], thresholds, "after")[:, 6:9].max(axis=1)
    mark = lines["current_rate"]
    assert mark.get_xdata()[0] == pytest.approx(np.mean(neg >= 1.7), abs=1e-12)
    assert mark.get_ydata()[0] == pytest.approx(np.mean(pos >= 1.7), abs=1e-12)


# --------------------------------------------------------------------------- sweep figure


def test_threshold_rates_figure_plots_threshold_rates(rows, thresholds):
    scales = [0.5, 1.0, 2.0, 3.5]
    fig = threshold_rates_figure(rows, thresholds, "rate", scales)
    assert len(fig.axes) == 3
    columns = ("detection_pct", "false_alarm_pct", "equipment_isolation_pct")
    assert [ax.get_ylabel() for ax in fig.axes] == [
        "detection rate [%]",
        "false-alarm rate [%]",
        "equipment isolation rate [%]",
    ]
    assert all(ax.get_xlabel() == "threshold scale of rate [-]" for ax in fig.axes)
    tables = [threshold_rates(rows, group_thresholds(thresholds, {"rate": s})) for s in scales]
    for ax, column in zip(fig.axes, columns, strict=True):
        lines = {line.get_gid(): line for line in ax.get_lines() if line.get_gid()}
        expected = {"average", *SHIFTS} | ({"none"} if column == "false_alarm_pct" else set())
        assert set(lines) == expected
        for case, line in lines.items():
            np.testing.assert_array_equal(line.get_xdata(), scales)
            np.testing.assert_allclose(
                line.get_ydata(), [t.loc[case, column] for t in tables], rtol=0, atol=1e-12
            )
    with pytest.raises(ValueError, match="allowed: attitude"):
        threshold_rates_figure(rows, thresholds, "rates", scales)
    with pytest.raises(ValueError, match="at least one"):
        threshold_rates_figure(rows, thresholds, "rate", [])


def test_report_figures_have_the_stems_of_mc_notebook(rows, thresholds):
    figures = report_figures(rows, rows, thresholds)
    assert list(figures) == [
        "fig5_20_leakage_parameters",
        "fig5_21_leakage_detection",
        "fig5_30_rw_friction_parameters",
        "fig5_31_rw_friction_detection",
        "roc_residual_groups",
        "roc_residual_groups_uncertainty",
    ]
    assert "without" in figures["roc_residual_groups"].axes[0].get_title()
    assert "with uncertainties" in figures["roc_residual_groups_uncertainty"].axes[0].get_title()


# --------------------------------------------------------------------------- influence figures


def _outcome_rows(kind, n=200, seed=3, components=None):
    """Hand-made campaign rows of one kind: 70 % detected (times log-uniform in
    [0.1, 1000] s), 15 % missed, 15 % false alarm; components drawn from ``components``."""
    rng = np.random.default_rng(seed)
    if components is None:
        components = range(1, 5 if kind.startswith("rw_") else 13)
    u = rng.random(n)
    detected = u < 0.7
    return pd.DataFrame(
        {
            "kind": kind,
            "status": "ok",
            "t_f_s": rng.uniform(0, 7000, n),
            "component": pd.array(rng.choice(list(components), n), dtype="Int64"),
            "magnitude": rng.uniform(0, 0.5, n),
            "coulomb_magnitude": rng.uniform(1, 10, n),
            "viscous_magnitude": rng.uniform(1, 20, n),
            "detected": pd.array(detected, dtype="boolean"),
            "missed": pd.array((u >= 0.7) & (u < 0.85), dtype="boolean"),
            "false_alarm": pd.array(u >= 0.85, dtype="boolean"),
            "equipment_isolated": pd.array(detected & (rng.random(n) < 0.8), dtype="boolean"),
            "detection_time_s": np.where(detected, 10 ** rng.uniform(-1, 3, n), np.nan),
        }
    )


def test_detection_influence_draws_misses_and_false_alarms_apart_from_detections():
    rows = _outcome_rows("leakage")
    fig = detection_influence(rows, "leakage")
    columns = ("t_f_s", "magnitude", "component")
    assert len(fig.axes) == 2 * len(columns)
    det = rows["detected"].to_numpy(bool)
    iso = rows["equipment_isolated"].to_numpy(bool)
    t = rows["detection_time_s"].to_numpy()
    for k, col in enumerate(columns):
        ax, strip = fig.axes[2 * k], fig.axes[2 * k + 1]
        x = rows[col].to_numpy(float)
        assert ax.get_yscale() == "log" and strip.get_yscale() == "linear"
        # the time axis holds the detected runs only, at their own detection times
        good, bad = ax.collections
        np.testing.assert_allclose(good.get_offsets(), np.column_stack([x, t])[det & iso])
        np.testing.assert_allclose(bad.get_offsets(), np.column_stack([x, t])[det & ~iso])
        # misses and false alarms: their own labelled rows in a strip below the time axis
        ticks = zip(strip.get_yticklabels(), strip.get_yticks(), strict=True)
        labels = {tick.get_text(): y for tick, y in ticks}
        assert set(labels) == {"missed", "false alarm"}
        missed, alarm = strip.collections
        for coll, flag in ((missed, "missed"), (alarm, "false_alarm")):
            mask = rows[flag].to_numpy(bool)
            name = flag.replace("_", " ")
            np.testing.assert_allclose(coll.get_offsets()[:, 0], x[mask])
            assert np.all(coll.get_offsets()[:, 1] == labels[name])
        fig.canvas.draw()
        assert strip.get_window_extent().y1 < ax.get_window_extent().y0
        assert strip.get_shared_x_axes().joined(ax, strip)
    assert fig.axes[-1].get_xlabel() == "faulty thruster [-]"


def test_detection_influence_legend_hides_no_point():
    fig = detection_influence(_outcome_rows("leakage"), "leakage")  # Fig. 5.21
    fig.canvas.draw()
    assert len(display_points(fig)) == 3 * 200
    (legend,) = legends(fig)
    assert_legends_hide_no_point(fig)
    texts = [t.get_text() for t in legend.get_texts()]
    assert texts[2] == "missed (32)" and texts[3] == "false alarm (24)"


@pytest.mark.parametrize(("kind", "count"), [("leakage", 12), ("rw_friction", 4)])
def test_component_axes_have_integer_ticks_at_every_component(kind, count):
    # a small campaign that never drew the first and last components
    rows = _outcome_rows(kind, n=30, components=range(2, count))
    params = sampled_parameters(rows, kind)
    influence = detection_influence(rows, kind)
    label = "faulty wheel [-]" if kind == "rw_friction" else "faulty thruster [-]"
    for fig in (params, influence):
        fig.canvas.draw()
        (ax,) = [a for a in fig.axes if a.get_xlabel() == label]
        np.testing.assert_array_equal(ax.get_xticks(), np.arange(1, count + 1))
        assert ax.get_xlim() == (0.5, count + 0.5)
    # the histograms count runs: integer ticks on their y axes
    for ax in params.axes:
        ticks = ax.get_yticks()
        np.testing.assert_array_equal(ticks, np.round(ticks))


# --------------------------------------------------------------------------- explorer


@pytest.fixture(autouse=True)
def _close_figures():
    # the explorer and the figure functions hand back figures the tests only read
    yield
    import matplotlib.pyplot as plt

    plt.close("all")


@pytest.fixture(scope="module")
def explorer(rows):
    case = load_case()
    return CampaignThresholdExplorer(rows, case=case, calibration=default_calibration(case))


def test_explorer_rate_scale_above_every_maximum_leaves_the_other_groups(
    explorer, rows, thresholds
):
    zb, za = _z(rows, thresholds, "before"), _z(rows, thresholds, "after")
    rate = list(RESIDUAL_GROUPS["rate"])
    big = 1.01 * max(zb[:, rate].max(), za[:, rate].max())
    table, fig = explorer.update({"rate": big})
    assert len(fig.axes) == 1
    others = np.setdiff1d(np.arange(N_RESIDUALS), rate)
    false_alarm = (zb[:, others] >= 1).any(axis=1)
    detected = ~false_alarm & (za[:, others] >= 1).any(axis=1)
    kinds = rows["kind"].to_numpy()
    for kind in SHIFTS:
        expected = 100.0 * detected[kinds == kind].mean()
        assert table.loc[kind, ("detection_pct", "current")] == pytest.approx(expected)
    # the leakage runs were detected by the rate residuals: most detections are gone
    assert table.loc["leakage", ("detection_pct", "calibrated")] > 80
    assert table.loc["leakage", ("detection_pct", "current")] < 20
    # the calibrated column is the scale-1 recomputation
    at_one = threshold_rates(rows, thresholds)
    assert table[("detection_pct", "calibrated")].equals(at_one["detection_pct"])


def test_explorer_scale_below_the_fault_free_maxima_alarms_every_run(explorer, rows, thresholds):
    zb, za = _z(rows, thresholds, "before"), _z(rows, thresholds, "after")
    att = list(RESIDUAL_GROUPS["attitude"])
    free = rows["kind"].eq("none").to_numpy()
    stretch_max = np.where(free, np.maximum(zb[:, att], za[:, att]).max(axis=1), zb[:, att].max(1))
    low = 0.99 * stretch_max.min()
    table, _ = explorer.update({"attitude": low})
    scaled = np.ones(N_RESIDUALS)
    scaled[att] = low
    alarm = (zb >= scaled).any(axis=1) | (free & (za >= scaled).any(axis=1))
    kinds = rows["kind"].to_numpy()
    for kind in ("none", *SHIFTS):
        direct = 100.0 * alarm[kinds == kind].mean()
        assert direct == 100.0
        assert table.loc[kind, ("false_alarm_pct", "current")] == direct
        if kind != "none":  # a run with a false alarm is not detected
            assert table.loc[kind, ("detection_pct", "current")] == 0.0


def test_explorer_widget_builds_and_a_slider_updates_the_table(explorer):
    ipywidgets = pytest.importorskip("ipywidgets")
    box = explorer.widget()
    assert isinstance(box, ipywidgets.VBox) and "aocs-campaign-explorer" in box._dom_classes
    sliders = explorer.sliders
    assert set(sliders) == set(GROUPS)
    for s in sliders.values():
        assert "aocs-threshold" in s._dom_classes
        assert (s.min, s.max, s.value, s.continuous_update) == (0.1, 4.0, 1.0, False)

    def shown():
        (out,) = explorer.table_output.outputs
        return out["data"]["text/html"]

    assert len(explorer.plot_output.outputs) == 1
    assert "image/png" in explorer.plot_output.outputs[0]["data"]
    before = shown()
    sliders["rate"].value = 4.0
    after = shown()
    assert after != before
    expected = explorer.rates({g: s.value for g, s in sliders.items()})
    assert explorer.table.equals(expected)
    leak = expected.loc["leakage", ("detection_pct", "current")]
    assert f"{leak:.2f}" in after


# --------------------------------------------------------------------------- notebook


def _run_notebook(tmp_path, **parameters):
    return execute(NOTEBOOK, tmp_path, **parameters)


def _stream_text(nb):
    return "".join(
        o.get("text", "")
        for c in nb.cells
        if c.cell_type == "code"
        for o in c.outputs
        if o.output_type == "stream"
    )


def test_monte_carlo_notebook_runs_a_two_run_study(tmp_path):
    results = tmp_path / "results"
    figures = tmp_path / "figures"
    # seed 7: the shipped reference study (seed 2019) would stand in for seed 2019's runs
    nb = _run_notebook(
        tmp_path,
        results_folder=str(results),
        seed=7,
        n_runs=2,
        workers=1,
        figures_folder=str(figures),
    )
    from aocs.montecarlo import campaign

    for uncertain in (False, True):
        stored = campaign.load(results, seed=7, uncertain=uncertain)
        assert stored.groupby("kind").size().to_dict() == dict.fromkeys(
            ["leakage", "loe", "none", "rw_friction", "rw_tachometer", "stuck_closed",
             "stuck_open"], 2
        )  # fmt: skip
    text = _stream_text(nb)
    assert "seed7_nominal: computing 14 runs" in text
    nominal = text.split("seed7_nominal\n")[1].split("seed7_uncertain")[0]
    # at scale 1 the recomputed detection / false alarm equal the stored ones (exact cases)
    for kind in ("none", "leakage", "stuck_open", "rw_friction", "rw_tachometer"):
        assert f"{kind}: agree in false alarm 2/2, detected 2/2, missed 2/2" in nominal
    saved = sorted(p.stem for p in figures.glob("*.png"))
    assert saved == sorted(
        [
            "fig5_20_leakage_parameters", "fig5_21_leakage_detection",
            "fig5_23_loe_parameters", "fig5_24_loe_detection",
            "fig5_26_stuck_closed_parameters", "fig5_27_stuck_closed_detection",
            "fig5_28_stuck_open_parameters", "fig5_29_stuck_open_detection",
            "fig5_30_rw_friction_parameters", "fig5_31_rw_friction_detection",
            "fig5_32_rw_tachometer_parameters", "fig5_33_rw_tachometer_detection",
            "roc_residual_groups", "roc_residual_groups_uncertainty",
        ]
    )  # fmt: skip


def test_monte_carlo_notebook_stops_on_a_bad_parameter(tmp_path):
    results = tmp_path / "results"
    with pytest.raises(pm.PapermillExecutionError, match="n_runs must be an integer >= 1"):
        _run_notebook(tmp_path, results_folder=str(results), n_runs=0, workers=1)
    assert not results.exists()
