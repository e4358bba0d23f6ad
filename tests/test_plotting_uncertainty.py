"""Figures of 5.4.2 / App. C.3 against scipy/numpy on synthetic rows; the two notebooks."""

from __future__ import annotations

import math
from pathlib import Path

import matplotlib

matplotlib.use("Agg")

import matplotlib.pyplot as plt
import nbformat
import numpy as np
import pandas as pd
import papermill as pm
import pytest
from figure_checks import assert_legends_hide_no_point, legends
from matplotlib.collections import PathCollection
from matplotlib.patches import Rectangle, StepPatch
from notebook_runner import execute
from scipy import stats

import aocs
from aocs.figures import save_figures
from aocs.model.faults import FAULT_KINDS
from aocs.montecarlo import analysis
from aocs.montecarlo.analysis import GROUP_COLUMNS, INDEX_COLUMNS, UNCERTAINTY_COLUMNS
from aocs.plotting import uncertainty as fig_unc

ROOT = Path(__file__).resolve().parents[1]
DEG = 180.0 / math.pi
N_PER_KIND = 40
STEMS = [
    "fig5_34_uncertainty_histograms",
    "fig5_35_uncertainty_correlation",
    "figC_4_uncertainty_correlation_per_fault",
    "fig5_36_inertia_uncertainty_fault_free",
    "fig5_37_inertia_pairs_false_alarm",
    "fig5_38_inertia_false_alarm_distributions",
]


@pytest.fixture(autouse=True)
def _close_figures():
    yield
    plt.close("all")


def synthetic_rows(seed: int = 11, n: int = N_PER_KIND) -> pd.DataFrame:
    """Rows of every kind with a planted correlation: false alarm when |δJ_x| is large."""
    rng = np.random.default_rng(seed)
    frames = []
    for kind in FAULT_KINDS:
        cols = {
            c: rng.normal(0.0, 0.05 if c.startswith("inertia") else 2e-3, n)
            for c in UNCERTAINTY_COLUMNS
        }
        df = pd.DataFrame(cols)
        ix = df["inertia_x_rel_error"].to_numpy()
        fa = np.abs(ix) + rng.normal(0.0, 0.01, n) > 0.05
        det = ~fa & (rng.random(n) < 0.8) if kind != "none" else np.zeros(n, bool)
        missed = ~fa & ~det if kind != "none" else np.zeros(n, bool)
        wheel = kind.startswith("rw_")
        df["kind"] = kind
        df["run_index"] = np.arange(n)
        df["status"] = "ok"
        df["false_alarm"] = pd.array(fa, dtype="boolean")
        df["detected"] = pd.array(det, dtype="boolean")
        df["missed"] = pd.array(missed, dtype="boolean")
        df["equipment_isolated"] = pd.array(det & (rng.random(n) < 0.7), dtype="boolean")
        fti = det & (rng.random(n) < 0.6) if wheel else [pd.NA] * n
        df["fault_type_isolated"] = pd.array(fti, dtype="boolean")
        # detection time grows with |wheel 2 misalignment| over the detected runs
        t = 1.0 + 1e3 * np.abs(df["wheel2_misalignment_rad"]) + rng.normal(0, 0.1, n)
        df["detection_time_s"] = np.where(det, t, np.nan)
        frames.append(df)
    return pd.concat(frames, ignore_index=True)


def expected_table(rows: pd.DataFrame, min_runs: int = 0) -> np.ndarray:
    """Fig. 5.35's coefficients computed directly with scipy (independent of aocs).

    With ``min_runs``, a coefficient from fewer runs is nan (the cells the heat maps do
    not colour).
    """
    rows = rows[rows["status"] == "ok"]
    unc = {}
    for c in UNCERTAINTY_COLUMNS:
        v = rows[c].to_numpy(float)
        unc[c] = v if c.startswith("inertia") else np.abs(v)
    for g, prefix in zip(GROUP_COLUMNS, ("inertia_", "wheel", "thruster", "str"), strict=True):
        members = [c for c in UNCERTAINTY_COLUMNS if c.startswith(prefix)]
        unc[g] = stats.gmean(np.abs(rows[members].to_numpy(float)), axis=1)
    out = np.full((len(unc), len(INDEX_COLUMNS)), np.nan)
    det = rows["detected"].fillna(False).to_numpy(bool)
    for i, x in enumerate(unc.values()):
        for j, idx in enumerate(INDEX_COLUMNS):
            if idx == "detection_time_s":
                t = rows["detection_time_s"].to_numpy(float)[det]
                if t.size >= max(3, min_runs):
                    out[i, j] = stats.pearsonr(x[det], t).statistic
                continue
            b = rows[idx]
            keep = b.notna().to_numpy()
            bb = b[keep].astype(int).to_numpy()
            if bb.size >= max(3, min_runs) and 0 < bb.sum() < bb.size:
                out[i, j] = stats.pointbiserialr(bb, x[keep]).statistic
    return out


def heatmap_values(ax) -> np.ndarray:
    mesh = ax.collections[0]
    arr = np.ma.masked_invalid(mesh.get_array())
    return arr.filled(np.nan).reshape(len(UNCERTAINTY_COLUMNS) + len(GROUP_COLUMNS), -1)


# --------------------------------------------------------------------------- Fig. 5.34


def test_histograms_bars_equal_numpy_histograms():
    rows = synthetic_rows()
    fig = fig_unc.uncertainty_histograms(rows, bins=12)
    assert len(fig.axes) == 8
    ax_x, ax_thr = fig.axes[0], fig.axes[7]
    assert ax_x.get_xlabel().endswith("[%]") and ax_x.get_ylabel() == "draws [-]"
    assert ax_thr.get_xlabel() == "thruster misalignment ε [deg]"
    counts, _ = np.histogram(rows["inertia_x_rel_error"] * 100, bins=12)
    np.testing.assert_array_equal([p.get_height() for p in ax_x.patches], counts)
    thr = rows[[f"thruster{i}_misalignment_rad" for i in range(1, 13)]].to_numpy().ravel()
    counts, _ = np.histogram(thr * DEG, bins=12)
    np.testing.assert_array_equal([p.get_height() for p in ax_thr.patches], counts)
    # the expected curve: N(0, 5 %) scaled to the draws and the bin width
    line = ax_x.lines[0]
    width = np.diff(np.histogram_bin_edges(rows["inertia_x_rel_error"] * 100, 12)).mean()
    x, y = line.get_data()
    np.testing.assert_allclose(y, len(rows) * width * stats.norm.pdf(x, 0, 5.0), rtol=1e-12)


# --------------------------------------------------------------------------- Figs. 5.35, C.4


def test_global_heatmap_values_equal_scipy():
    rows = synthetic_rows()
    fig = fig_unc.uncertainty_correlation(rows)
    assert len(fig.axes) == 2  # heat map + colour bar
    ax, cbar = fig.axes
    assert ax.get_xlabel() == "performance index [-]" and ax.get_ylabel() == "uncertainty [-]"
    assert cbar.get_ylabel() == "correlation coefficient r [-]"
    ticks = [t.get_text() for t in ax.get_yticklabels()]
    assert ticks[0] == fig_unc.UNCERTAINTY_LABELS["inertia_x_rel_error"]
    assert len(ticks) == 26
    assert ax.get_xticklabels()[1].get_text().startswith("false alarm\nn=280")
    values = heatmap_values(ax)
    expected = expected_table(rows, analysis.MIN_CORRELATION_RUNS)
    np.testing.assert_allclose(values, expected, rtol=1e-9, atol=1e-12, equal_nan=True)
    # the planted correlation: false alarm goes with |δJ_x| (its geometric-mean group)
    r_gm = values[len(UNCERTAINTY_COLUMNS), INDEX_COLUMNS.index("false_alarm")]
    assert r_gm > 0.3


def test_per_fault_heatmaps_equal_scipy_per_kind():
    rows = synthetic_rows()
    fig = fig_unc.uncertainty_correlation_per_fault(rows)
    assert len(fig.axes) == len(FAULT_KINDS) + 1  # 7 maps + the note panel (colour bar inset)
    for ax, kind in zip(fig.axes, FAULT_KINDS, strict=False):
        assert ax.get_title().startswith(f"{kind} ({N_PER_KIND} runs)")
        assert ax.get_xlabel() == "performance index [-]"
        expected = expected_table(rows[rows["kind"] == kind], analysis.MIN_CORRELATION_RUNS)
        np.testing.assert_allclose(
            heatmap_values(ax), expected, rtol=1e-9, atol=1e-12, equal_nan=True
        )
    # fault-free runs: only the false-alarm column can be defined; the note says why
    none = heatmap_values(fig.axes[0])
    assert np.isnan(np.delete(none, INDEX_COLUMNS.index("false_alarm"), axis=1)).all()
    note = fig.axes[len(FAULT_KINDS)].texts[0].get_text()
    assert "none -- detected: constant (all 0" in note


def _noise_exceedance(n: int, r: float) -> float:
    """P(|r_n| >= r) for uncorrelated normal data: (r_n + 1) / 2 ~ Beta(n/2 - 1, n/2 - 1)."""
    a = n / 2 - 1
    return 2 * stats.beta.sf((r + 1) / 2, a, a)


@pytest.mark.parametrize(("r", "alpha"), [(0.5, 0.05), (0.3, 0.01)])
def test_min_correlation_runs_is_where_noise_rarely_reaches_r(r, alpha):
    n = analysis.min_correlation_runs(r, alpha)
    assert _noise_exceedance(n, r) <= alpha < _noise_exceedance(n - 1, r)
    # the same on pure noise point-biserial r's, seeded (the 0/1 index of the heat maps)
    rng = np.random.default_rng(5)
    rs = [stats.pointbiserialr(np.arange(n) % 2, rng.normal(size=n)).statistic
          for _ in range(4000)]  # fmt: skip
    assert np.mean(np.abs(rs) >= r) == pytest.approx(_noise_exceedance(n, r), abs=0.012)
    with pytest.raises(ValueError, match="must be in"):
        analysis.min_correlation_runs(1.0, alpha)


def test_default_minimum_is_16_runs():
    assert analysis.MIN_CORRELATION_RUNS == 16
    assert _noise_exceedance(15, 0.5) > 0.05 >= _noise_exceedance(16, 0.5)


@pytest.mark.parametrize("n_detected", [3, 15, 16])
def test_cells_from_too_few_runs_are_grey_not_coloured(n_detected):
    rows = synthetic_rows(n=40)
    rows = rows[rows["kind"] == "leakage"].reset_index(drop=True)
    det = np.arange(len(rows)) < n_detected
    rows["detected"] = pd.array(det, dtype="boolean")
    rng = np.random.default_rng(2)
    rows["detection_time_s"] = np.where(det, rng.uniform(1, 50, len(rows)), np.nan)
    fig = fig_unc.uncertainty_correlation(rows)
    ax = fig.axes[0]
    j = INDEX_COLUMNS.index("detection_time_s")
    values = heatmap_values(ax)
    few = n_detected < 16
    # r is defined (>= 3 runs), but only coloured from 16 runs on
    assert np.isfinite(expected_table(rows)[:, j]).all()
    assert np.isnan(values[:, j]).all() == few
    np.testing.assert_allclose(
        values, expected_table(rows, 16), rtol=1e-9, atol=1e-12, equal_nan=True
    )
    greys = [c for c in ax.collections if c.get_gid() == "few_runs"]
    cell_texts = {(t.get_position(), t.get_text()) for t in ax.texts}
    if few:
        (grey,) = greys
        shown = ~np.ma.getmaskarray(grey.get_array()).reshape(values.shape)
        expected = np.zeros(values.shape, bool)
        expected[:, j] = True  # exactly the detection-time column (40 runs elsewhere)
        np.testing.assert_array_equal(shown, expected)
        colours = grey.to_rgba(grey.get_array()).reshape(*values.shape, 4)[shown]
        np.testing.assert_allclose(colours, np.tile(matplotlib.colors.to_rgba("0.72"), (26, 1)))
        assert ((j + 0.5, 0.5), f"n={n_detected}") in cell_texts
    else:
        assert greys == []
        assert not any(text.startswith("n=") for _, text in cell_texts)
    # the minimum is stated in the figure
    assert "fewer than n = 16 runs" in fig._supxlabel.get_text()


def test_constant_index_is_blank_with_a_note_not_a_crash():
    rows = synthetic_rows(n=20)
    rows["false_alarm"] = pd.array([True] * len(rows), dtype="boolean")
    rows["detected"] = pd.array([False] * len(rows), dtype="boolean")
    rows["detection_time_s"] = np.nan
    figs = fig_unc.report_figures(rows)
    ax = figs["fig5_35_uncertainty_correlation"].axes[0]
    values = heatmap_values(ax)
    assert np.isnan(values[:, INDEX_COLUMNS.index("false_alarm")]).all()
    assert np.isnan(values[:, INDEX_COLUMNS.index("detection_time_s")]).all()
    assert np.ma.count_masked(ax.collections[0].get_array()) >= 2 * values.shape[0]
    note = figs["fig5_35_uncertainty_correlation"]._supxlabel.get_text()
    assert "false alarm: constant (all 1, 140 runs)" in note
    assert "detection time: no detected run" in note
    # an empty alarm-free set is said in the inertia figures
    pairs = figs["fig5_37_inertia_pairs_false_alarm"]
    assert all("alarm-free range empty" in t.get_text() for a in pairs.axes for t in a.texts)
    dist = figs["fig5_38_inertia_false_alarm_distributions"]
    assert all("without a false alarm" in a.get_title() for a in dist.axes)
    free = figs["fig5_36_inertia_uncertainty_fault_free"]
    assert "no fault-free run without a false alarm" in free.axes[0].texts[0].get_text()


def test_degenerate_tiny_and_empty_inputs_do_not_crash():
    rows = synthetic_rows(n=2)  # 2 runs per kind: every per-kind coefficient undefined
    figs = fig_unc.report_figures(rows)
    per_kind = figs["figC_4_uncertainty_correlation_per_fault"]
    assert all(np.isnan(heatmap_values(a)).all() for a in per_kind.axes[: len(FAULT_KINDS)])
    no_free = rows[rows["kind"] != "none"]
    for make in (
        fig_unc.inertia_uncertainty_fault_free,
        fig_unc.inertia_pairs_false_alarm,
        fig_unc.inertia_false_alarm_distributions,
    ):
        assert isinstance(make(no_free), matplotlib.figure.Figure)


# --------------------------------------------------------------------------- Figs. 5.36-5.38


def fault_free(rows):
    ff = rows[rows["kind"] == "none"]
    return ff, ff["false_alarm"].to_numpy(bool)


def test_fault_free_inertia_scatter_is_the_data():
    rows = synthetic_rows()
    ff, fa = fault_free(rows)
    fig = fig_unc.inertia_uncertainty_fault_free(rows)
    assert len(fig.axes) == 2
    assert fig.axes[0].get_ylabel() == "inertia error δJ/J [%]"
    assert fig.axes[1].get_xlabel() == "fault-free run index [-]"
    for ax, mask in zip(fig.axes, (~fa, fa), strict=True):
        scatters = [c for c in ax.collections if isinstance(c, PathCollection)]
        assert len(scatters) == 3
        for sc, a in zip(scatters, "xyz", strict=True):
            xy = sc.get_offsets()
            np.testing.assert_array_equal(xy[:, 0], ff["run_index"][mask])
            np.testing.assert_allclose(xy[:, 1], ff[f"inertia_{a}_rel_error"][mask] * 100)


def test_pairs_with_alarm_free_box_equal_extent_of_alarm_free_runs():
    rows = synthetic_rows()
    ff, fa = fault_free(rows)
    assert 0 < fa.sum() < fa.size
    fig = fig_unc.inertia_pairs_false_alarm(rows)
    assert len(fig.axes) == 3
    e = ff[[f"inertia_{a}_rel_error" for a in "xyz"]].to_numpy() * 100
    for ax, (i, j) in zip(fig.axes, ((0, 1), (0, 2), (1, 2)), strict=True):
        assert ax.get_xlabel().endswith("[%]") and ax.get_ylabel().endswith("[%]")
        no, yes = ax.collections[:2]
        np.testing.assert_allclose(no.get_offsets(), e[~fa][:, [i, j]])
        np.testing.assert_allclose(yes.get_offsets(), e[fa][:, [i, j]])
        boxes = {p.get_label(): p for p in ax.patches if isinstance(p, Rectangle)}
        here = boxes["alarm-free range (here)"]
        lo, hi = e[~fa].min(axis=0), e[~fa].max(axis=0)
        assert here.get_xy() == pytest.approx((lo[i], lo[j]))
        assert here.get_width() == pytest.approx(hi[i] - lo[i])
        assert here.get_height() == pytest.approx(hi[j] - lo[j])
        thesis = boxes["thesis' alarm-free range"]
        ranges = {0: (-7, 7), 1: (-10, 7), 2: (-7, 10)}
        assert thesis.get_xy() == pytest.approx((ranges[i][0], ranges[j][0]))
        assert thesis.get_width() == pytest.approx(ranges[i][1] - ranges[i][0])


def test_pairs_legend_hides_no_point():
    fig = fig_unc.inertia_pairs_false_alarm(synthetic_rows())
    fig.canvas.draw()
    points = np.vstack(
        [c.get_offset_transform().transform(c.get_offsets()) for a in fig.axes
         for c in a.collections[:2]]
    )  # fmt: skip
    assert len(points) == 3 * N_PER_KIND  # every fault-free run in each of the 3 panels
    assert len(legends(fig)) == 1
    assert_legends_hide_no_point(fig, points)


def test_distributions_are_density_histograms_of_each_group():
    rows = synthetic_rows()
    ff, fa = fault_free(rows)
    fig = fig_unc.inertia_false_alarm_distributions(rows, bins=8)
    assert len(fig.axes) == 3
    for ax, a in zip(fig.axes, "xyz", strict=True):
        assert ax.get_ylabel() == "probability density [1/%]"
        col = ff[f"inertia_{a}_rel_error"].to_numpy() * 100
        edges = np.histogram_bin_edges(col, 8)
        steps = [p for p in ax.patches if isinstance(p, StepPatch)]
        assert len(steps) == 2
        for step, mask in zip(steps, (~fa, fa), strict=True):
            values, got_edges = step.get_data()[:2]
            np.testing.assert_allclose(got_edges, edges)
            np.testing.assert_allclose(values, np.histogram(col[mask], edges, density=True)[0])
            assert np.sum(values * np.diff(edges)) == pytest.approx(1.0)
        std = np.std(col[fa], ddof=1)
        assert f"std {std:.1f} %" in ax.get_legend().get_texts()[1].get_text()


def test_report_figures_stems_and_saving(tmp_path):
    figs = fig_unc.report_figures(synthetic_rows(n=10))
    assert list(figs) == STEMS
    assert all(isinstance(f, matplotlib.figure.Figure) for f in figs.values())
    stem = "fig5_36_inertia_uncertainty_fault_free"
    written = save_figures({stem: figs[stem]}, tmp_path / "f", formats=("png", "pdf"))
    assert [p.name for p in written] == [f"{stem}.png", f"{stem}.pdf"]
    assert all(p.stat().st_size > 0 for p in written)


# --------------------------------------------------------------------------- notebooks

N_NB = 2


@pytest.fixture(scope="module")
def small_campaign(tmp_path_factory):
    """One tiny uncertain campaign (2 runs x 7 kinds) shared by both notebook tests."""
    from aocs.montecarlo import campaign

    out = tmp_path_factory.mktemp("unc_campaign")
    rows = campaign.run(
        "all", n_runs=N_NB, uncertain=True, seed=2019, out_dir=out, workers=1, progress=False
    )
    assert len(rows) == N_NB * len(FAULT_KINDS)
    return out


def run_notebook(path: Path, tmp_path: Path, **parameters):
    return execute(path, tmp_path, **parameters)


def _stored_files(folder: Path) -> dict[str, float]:
    return {str(p): p.stat().st_mtime_ns for p in folder.rglob("*") if p.is_file()}


def test_correlation_notebook_tables_figures_and_csv(small_campaign, tmp_path):
    from aocs.montecarlo import campaign

    before = _stored_files(small_campaign)
    csv = tmp_path / "tables" / "corr.csv"
    run_notebook(
        ROOT / "campaigns" / "correlation.ipynb",
        tmp_path,
        results_folder=str(small_campaign),
        n_runs=N_NB,
        workers=1,
        figures_folder=str(tmp_path / "figs"),
        correlations_csv=str(csv),
    )
    assert _stored_files(small_campaign) == before  # read, nothing recomputed
    saved = sorted(p.stem for p in (tmp_path / "figs").glob("*.png"))
    assert saved == sorted(STEMS)
    table = pd.read_csv(csv, index_col=0)
    rows = campaign.load(small_campaign, seed=2019, uncertain=True)
    assert list(table.columns) == INDEX_COLUMNS
    assert list(table.index) == UNCERTAINTY_COLUMNS + GROUP_COLUMNS
    np.testing.assert_allclose(table.to_numpy(), expected_table(rows), rtol=1e-9, equal_nan=True)


def test_correlation_notebook_at_a_matched_false_alarm_rate(small_campaign, tmp_path):
    """-p false_alarm_rate: the tables are those of the runs re-decided at that rate."""
    from aocs.fdi.calibration import default_calibration
    from aocs.montecarlo import campaign
    from aocs.montecarlo.thresholds import rethreshold_at_false_alarm_rate

    csv = tmp_path / "corr.csv"
    run_notebook(
        ROOT / "campaigns" / "correlation.ipynb",
        tmp_path,
        results_folder=str(small_campaign),
        n_runs=N_NB,
        workers=1,
        correlations_csv=str(csv),
        false_alarm_rate=0.5,
    )
    rows = campaign.load(small_campaign, seed=2019, uncertain=True)
    base = default_calibration(aocs.load_case()).thresholds
    redecided, _ = rethreshold_at_false_alarm_rate(rows, base, 0.5)
    free = redecided["kind"].eq("none")
    assert int(redecided.loc[free, "false_alarm"].sum()) == N_NB // 2
    table = pd.read_csv(csv, index_col=0)
    np.testing.assert_allclose(
        table.to_numpy(), expected_table(redecided), rtol=1e-9, equal_nan=True
    )


def test_uncertainty_analysis_notebook_runs(small_campaign, tmp_path):
    nb = run_notebook(
        ROOT / "notebooks" / "uncertainty_analysis.ipynb",
        tmp_path,
        results_folder=str(small_campaign),
        n_runs=N_NB,
        workers=1,
    )
    outputs = [o for c in nb.cells if c.cell_type == "code" for o in c.get("outputs", [])]
    texts = "".join(o.get("text", "") + o.get("data", {}).get("text/plain", "") for o in outputs)
    assert f"{N_NB * len(FAULT_KINDS)} runs, 0 failed" in texts
    # the hand example of the point-biserial cell, against scipy
    ref = stats.pointbiserialr([0, 0, 1, 1], [1.0, 2.0, 3.0, 4.0])
    assert f"({ref.statistic:.6f}"[:8] in texts
    n_png = sum("image/png" in o.get("data", {}) for o in outputs)
    assert n_png == 7  # Figs. 5.34-5.38 and C.4, and 5.37 at the thesis' false-alarm rate


@pytest.mark.parametrize(
    ("name", "bad", "message"),
    [
        ("campaigns/correlation.ipynb", {"n_runs": 0}, "n_runs must be an integer >= 1"),
        ("campaigns/correlation.ipynb", {"false_alarm_rate": 1.5}, "false_alarm_rate must be"),
        ("campaigns/correlation.ipynb", {"thresholds": "loose"}, "valid values: nominal"),
        ("notebooks/uncertainty_analysis.ipynb", {"seed": -1}, "seed must be a non-negative"),
    ],
)
def test_bad_parameter_stops_in_the_validation_cell(tmp_path, name, bad, message):
    results = tmp_path / "results"
    with pytest.raises(pm.PapermillExecutionError, match=message):
        run_notebook(ROOT / name, tmp_path, results_folder=str(results), **bad)
    assert not results.exists()  # nothing was run


def test_notebooks_are_committed_clean():
    for name in ("campaigns/correlation.ipynb", "notebooks/uncertainty_analysis.ipynb"):
        nb = nbformat.read(ROOT / name, as_version=4)
        code = [c for c in nb.cells if c.cell_type == "code"]
        assert code[0].metadata.get("tags") == ["parameters"]
        assert "check_parameters(" in code[1].source
        assert all(not c.outputs and c.execution_count is None for c in code)
