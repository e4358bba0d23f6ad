"""FDI-strategy figures (chapter 4, App. B.2): signature matrix, consistency, GLR, notebook."""

from pathlib import Path

import matplotlib.figure
import matplotlib.pyplot as plt
import numpy as np
import pandas as pd
import papermill as pm
import pytest
from matplotlib.colors import to_rgba
from notebook_runner import execute
from numpy.lib.stride_tricks import sliding_window_view
from scipy import stats

import aocs
from aocs import thesis
from aocs.fdi.consistency import consistency_table
from aocs.fdi.estimator import STATE_NAMES
from aocs.fdi.isolation import ISOLATION_LOG_S, RESIDUAL_NAMES, isolate, signature_matrix
from aocs.montecarlo import reference_study
from aocs.plotting import fdi
from aocs.thesis import SAMPLE_FAULTS

ROOT = Path(__file__).resolve().parents[1]
SEED = 4242
ARM_S = 60.0
TRUE_ERRORS = (
    *(f"rate_{a}" for a in "xyz"),
    *(f"wheel{i}_speed" for i in range(1, 5)),
    *(f"wheel{i}_friction" for i in range(1, 5)),
)
INNOVATIONS = (*(f"rmu_{a}" for a in "xyz"), *(f"tacho{i}" for i in range(1, 5)))
# truth column of each true-error variable (aocs.COLUMNS)
TRUTH = {
    **{f"rate_{a}": f"rate_{a}_rad_s" for a in "xyz"},
    **{f"wheel{i}_speed": f"wheel{i}_speed_rad_s" for i in range(1, 5)},
    **{f"wheel{i}_friction": f"wheel{i}_friction_Nm" for i in range(1, 5)},
}
STEMS = {
    "table4_1_signature_matrix",
    "figB_7_rate_error_consistency",
    "figB_8_wheel_rate_error_consistency",
    "figB_9_friction_error_consistency",
    "figB_10_rate_innovation_consistency",
    "figB_11_wheel_rate_innovation_consistency",
    "fdi_glr_explained",
    "structural_isolability",
    "fdi_recovery",
    "fdi_friction_sweep",
}
#: ... and what the notebook adds when the shipped reference study is the installed code's
NOTEBOOK_STEMS = STEMS | {"isolability_measured"}


@pytest.fixture(autouse=True)
def close_figures():
    yield
    plt.close("all")


@pytest.fixture(scope="module")
def recorded():
    """Fault-free run, every 10th step kept, with the full covariance P."""
    return aocs.simulate(seed=SEED, record_every=10, record_covariance=True)


@pytest.fixture(scope="module")
def leak():
    return aocs.simulate(SAMPLE_FAULTS["leakage"], seed=SEED)


def line(ax, label):
    (found,) = [ln for ln in ax.get_lines() if ln.get_label() == label]
    return found


# ---------------------------------------------------------------- Table 4.1


def test_signature_figure_shows_exactly_the_matrix_of_table_4_1():
    fig = fdi.signature_matrix_figure()
    m = signature_matrix()
    assert len(fig.axes) == 1
    ax = fig.axes[0]
    # Table 4.1 written out from the thesis' text (4.1.7), independently of aocs.fdi.isolation
    expected = pd.DataFrame(0, index=list(RESIDUAL_NAMES), columns=list(m.columns))
    expected.loc[["rate_x", "rate_y", "rate_z"], "thrusters"] = 1
    for i in range(1, 5):
        expected.loc[[f"wheel{i}_speed", f"wheel{i}_friction"], f"rw{i}_tachometer"] = 1
        expected.loc[f"wheel{i}_friction", f"rw{i}_friction"] = 1
    pd.testing.assert_frame_equal(m.astype(int), expected.astype(int))
    image = np.asarray(ax.images[0].get_array())
    np.testing.assert_array_equal(image, m.to_numpy())
    # one text per cell, "X" exactly on the ones, at the cell's centre
    marks = np.full(m.shape, "", dtype=object)
    for text in ax.texts:
        x, y = text.get_position()
        marks[int(round(y)), int(round(x))] = text.get_text()
    assert set(marks.ravel()) == {"X", "–"}
    np.testing.assert_array_equal(marks == "X", m.to_numpy() == 1)
    assert [t.get_text() for t in ax.get_yticklabels()] == list(RESIDUAL_NAMES)
    assert [t.get_text() for t in ax.get_xticklabels()] == list(m.columns)
    assert ax.get_xlabel().endswith("[-]") and ax.get_ylabel().endswith("[-]")
    # the ones are distinguished by the grey cell and the "X", not by colour alone
    cmap = ax.images[0].get_cmap()
    assert cmap(1.0) != cmap(0.0) and to_rgba("white") == cmap(0.0)


# ---------------------------------------------------------------- Tables B.2-B.3


def synthetic_frame(n=200_000, seed=1):
    """A frame with the columns consistency_table reads and known fractions inside ±3σ.

    - Gaussian variables: e = σ(t)·N(0, 1) with a time-varying σ(t), so the share inside
      is 2Φ(3) - 1 = 99.73 % up to binomial scatter;
    - exact variables: a known number of samples at 4σ (outside), some exactly at 3σ
      (inside, the bound is closed; their estimate is 0 so that x - x̂ is exactly 3σ in
      floating point), the rest at 0.5σ;
    - before ARM_S every error is at 10σ: those rows must not count.
    """
    rng = np.random.default_rng(seed)
    t = np.arange(n) * 0.1
    armed = t >= ARM_S
    n_armed = int(armed.sum())
    cols, expected = {}, {}
    for j, name in enumerate(TRUE_ERRORS + INNOVATIONS):
        edge = np.zeros(n, dtype=bool)
        sigma = 10.0 ** (-3 - j % 5) * (1.5 + np.sin(2 * np.pi * t / (300.0 + 17 * j)))
        if j % 2 == 0:
            e = sigma * rng.standard_normal(n)
            expected[name] = None
        else:
            k_out, k_edge = 37 * (j + 1), 11 * (j + 1)
            u = np.full(n, 0.5)
            idx = rng.permutation(np.flatnonzero(armed))
            u[idx[:k_out]] = 4.0 * rng.choice([-1.0, 1.0], k_out)
            edge[idx[k_out : k_out + k_edge]] = True
            u[edge] = 3.0
            e = u * sigma
            expected[name] = 100.0 * (n_armed - k_out) / n_armed
        e[~armed] = 10.0 * sigma[~armed]
        if name in TRUE_ERRORS:
            est = np.where(edge, 0.0, rng.normal(size=n))
            cols[TRUTH[name]] = est + e
            cols[f"est_{name}"] = est
            cols[f"est_{name}_sigma"] = sigma
        else:
            cols[f"innovation_{name}"] = e
            cols[f"innovation_{name}_sigma"] = sigma
    frame = pd.DataFrame(cols, index=pd.Index(t, name="t_s"))
    return frame, expected, n_armed


def test_consistency_table_against_known_fractions_and_numpy():
    frame, expected, n_armed = synthetic_frame()
    table = consistency_table(frame, arm_after_s=ARM_S)
    assert list(table.index) == list(TRUE_ERRORS + INNOVATIONS)
    assert set(table.loc[list(TRUE_ERRORS), "table"]) == {"B.2"}
    assert set(table.loc[list(INNOVATIONS), "table"]) == {"B.3"}
    assert (table.n_samples == n_armed).all()
    p = 2 * stats.norm.cdf(3.0) - 1  # 0.9973
    tol = 5 * np.sqrt(p * (1 - p) / n_armed)  # 5 binomial standard deviations
    armed = frame.index >= ARM_S
    for name, want in expected.items():
        got = table.loc[name, "within_pct"]
        if name in TRUE_ERRORS:
            e = frame[TRUTH[name]].to_numpy() - frame[f"est_{name}"].to_numpy()
            s = frame[f"est_{name}_sigma"].to_numpy()
        else:
            e = frame[f"innovation_{name}"].to_numpy()
            s = frame[f"innovation_{name}_sigma"].to_numpy()
        direct = 100.0 * np.count_nonzero(np.abs(e[armed]) <= 3 * s[armed]) / n_armed
        assert got == pytest.approx(direct, abs=1e-12), name
        if want is None:
            assert abs(got / 100.0 - p) <= tol, name
        else:
            assert got == pytest.approx(want, abs=1e-12), name


def test_consistency_table_counts_the_armed_samples_only():
    frame, _, n_armed = synthetic_frame(n=20_000)
    early = consistency_table(frame, arm_after_s=0.0)
    late = consistency_table(frame, arm_after_s=ARM_S)
    assert (early.n_samples == len(frame)).all() and (late.n_samples == n_armed).all()
    # the 600 rows before ARM_S are all outside (10σ)
    share_early = late.within_pct * n_armed / len(frame)
    np.testing.assert_allclose(early.within_pct, share_early, rtol=1e-12)


def test_thesis_values_are_the_printed_ones():
    """App. B.2: 99.79-99.94 % (Table B.2) and 99.76-99.93 % (Table B.3), as printed."""
    b2 = [thesis.CONSISTENCY_PCT[n] for n in TRUE_ERRORS]
    b3 = [thesis.CONSISTENCY_PCT[n] for n in INNOVATIONS]
    assert (min(b2), max(b2), len(b2)) == (99.79, 99.94, 11)
    assert (min(b3), max(b3), len(b3)) == (99.76, 99.93, 7)
    assert sorted(b2) == sorted(
        [99.79, 99.82, 99.92, 99.79, 99.83, 99.91, 99.79, 99.92, 99.94, 99.91, 99.90]
    )
    assert sorted(b3) == sorted([99.76, 99.77, 99.93, 99.82, 99.80, 99.82, 99.83])


def test_consistency_bad_input_raises():
    frame, _, _ = synthetic_frame(n=20_000)
    with pytest.raises(ValueError, match="allowed: rate, wheel_speed, wheel_friction"):
        fdi.consistency_figure(frame, "attitude")
    with pytest.raises(ValueError, match="lacks column.*est_rate_x_sigma"):
        consistency_table(frame.drop(columns="est_rate_x_sigma"), ARM_S)
    with pytest.raises(ValueError, match="no sample at or after"):
        consistency_table(frame, arm_after_s=1e6)
    with pytest.raises(ValueError, match="DataFrame"):
        consistency_table(frame.to_numpy())


# ---------------------------------------------------------------- Figs. B.7-B.11


def test_recorded_sigma_is_the_square_root_of_the_covariance_diagonal(recorded):
    """The σ columns the bounds are drawn from are sqrt(P_ii) of the recorded P (App. B.2)."""
    frame = recorded.to_frame()
    p_diag = np.einsum("kii->ki", recorded.traces.covariance)
    for j, name in enumerate(STATE_NAMES):
        np.testing.assert_allclose(
            frame[f"est_{name}_sigma"].to_numpy(), np.sqrt(p_diag[:, j]), rtol=1e-12
        )


@pytest.mark.parametrize("group", list(fdi.CONSISTENCY_FIGURES))
def test_consistency_figure_draws_the_error_and_3_sigma_of_the_frame(recorded, group):
    frame = recorded.to_frame()
    stem, number, variables, _ = fdi.CONSISTENCY_FIGURES[group]
    assert stem.startswith(f"figB_{number.split('.')[1]}_")
    fig = fdi.consistency_figure(frame, group, arm_after_s=ARM_S)
    assert len(fig.axes) == len(variables) == (3 if group.startswith("rate") else 4)
    assert fig.axes[-1].get_xlabel() == "time [s]"
    table = consistency_table(frame, ARM_S)
    t = frame.index.to_numpy()
    p_diag = np.einsum("kii->ki", recorded.traces.covariance)
    for ax, name in zip(fig.axes, variables, strict=True):
        unit = "[N m]" if "friction" in name else "[rad/s]"
        assert ax.get_ylabel().endswith(unit)
        err, plus, minus = line(ax, "error"), line(ax, "+3σ"), line(ax, "-3σ")
        for ln in (err, plus, minus):
            np.testing.assert_array_equal(ln.get_xdata(), t)
        if name in TRUE_ERRORS:
            sigma = frame[f"est_{name}_sigma"].to_numpy()
            e = frame[TRUTH[name]].to_numpy() - frame[f"est_{name}"].to_numpy()
            j = STATE_NAMES.index(name)
            np.testing.assert_allclose(plus.get_ydata(), 3 * np.sqrt(p_diag[:, j]), rtol=1e-12)
        else:
            sigma = frame[f"innovation_{name}_sigma"].to_numpy()
            e = frame[f"innovation_{name}"].to_numpy()
        np.testing.assert_array_equal(plus.get_ydata(), 3 * sigma)
        np.testing.assert_array_equal(minus.get_ydata(), -3 * sigma)
        np.testing.assert_array_equal(err.get_ydata(), e)
        # the share printed in the panel is the table's
        (text,) = ax.texts
        assert text.get_text().startswith(f"{table.loc[name, 'within_pct']:.2f} % inside ±3σ")
        assert f"thesis {thesis.CONSISTENCY_PCT[name]:.2f} %" in text.get_text()


# ---------------------------------------------------------------- GLR explained


def test_glr_figure_is_the_windowed_glr_of_the_plotted_residual(leak):
    """(4.36) recomputed from the residual trace; (4.37) from the GLR traces and Υ."""
    fig = fdi.glr_explained(leak)
    assert len(fig.axes) == 3
    ax_r, ax_g, ax_d = fig.axes
    assert ax_d.get_xlabel() == "time [s]"
    # default residual: the first to cross its threshold (rate_y for this run)
    i = int(np.argmin(np.where(leak.fdi.first_cross >= 0, leak.fdi.first_cross, 10**9)))
    name = RESIDUAL_NAMES[i]
    assert ax_r.get_ylabel() == f"r({name}) [rad/s]" and ax_g.get_ylabel() == f"g({name}) [-]"
    dt = leak.case.simulation.dt_s
    length = round(leak.case.fdi.glr_window_s / dt)
    mu, sigma = leak.calibration.mu[i], leak.calibration.sigma[i]
    r_line = line(ax_r, "residual")
    t = np.asarray(r_line.get_xdata())
    k = np.rint(t / dt).astype(int)
    assert k[0] >= length and np.all(np.diff(k) == 1)
    np.testing.assert_array_equal(r_line.get_ydata(), leak.traces.residual[k, i])
    # (4.36): window sums of the centred residual over L samples, by brute force
    r = leak.traces.residual[:, i] - mu
    windows = sliding_window_view(r[k[0] - length + 1 : k[-1] + 1], length)
    sums = windows.sum(axis=1)
    g = np.asarray(line(ax_g, "GLR").get_ydata())
    np.testing.assert_allclose(
        np.sqrt(g), np.abs(sums) / (sigma * np.sqrt(2.0 * length)), rtol=1e-9, atol=1e-9
    )
    np.testing.assert_array_equal(
        line(ax_g, "threshold").get_ydata(), leak.calibration.thresholds[i]
    )
    # the shaded window is L samples wide and ends at the residual's first crossing
    (span,) = [p for p in ax_r.patches if p.get_label().startswith("GLR window")]
    x0, x1 = span.get_x(), span.get_x() + span.get_width()
    assert x1 - x0 == pytest.approx(length * dt)
    assert x1 == pytest.approx(leak.fdi.first_cross[i] * dt + dt / 2)
    # (4.37): λ_j = 1 exactly where g_j >= Υ_j (after arming), for all 17 residuals
    kk = np.rint(t / dt).astype(int)
    marks = {
        int(ln.get_ydata()[0]): np.asarray(ln.get_xdata())
        for ln in ax_d.get_lines()
        if ln.get_marker() == "|"
    }
    for j in range(len(RESIDUAL_NAMES)):
        on = (leak.traces.glr[kk, j] >= leak.calibration.thresholds[j]) & (t >= ARM_S)
        np.testing.assert_array_equal(marks.get(j, np.array([])), t[on])
    assert ax_d.get_title() == f"isolated as: {leak.outcome()['isolated_as']}"
    assert leak.outcome()["isolated_as"] == "thrusters"


def test_glr_figure_marks_the_vector_that_decided(leak):
    # the rule's reading, done independently: the first logged λ(k) matching Table 4.1
    log = leak.fdi.decision_log > 0.5
    row = next(r for r in range(len(log)) if isolate(log[r]) != "unknown")
    dt = leak.case.simulation.dt_s
    start = int(leak.fdi.log_start[0])
    fig = fdi.glr_explained(leak)
    ax_d = fig.axes[2]
    decided = [ln for ln in ax_d.get_lines() if ln.get_label().startswith("deciding λ(k)")]
    assert len(decided) == 1
    assert decided[0].get_xdata()[0] == pytest.approx((start + row) * dt)
    spans = [p for p in ax_d.patches if p.get_label().startswith("isolation log")]
    assert len(spans) == 1
    x0, x1 = spans[0].get_x(), spans[0].get_x() + spans[0].get_width()
    assert (x0, x1) == pytest.approx((start * dt, start * dt + ISOLATION_LOG_S))


def test_glr_figure_bad_input_raises(leak, recorded):
    with pytest.raises(ValueError, match="allowed: att1_x, att1_y"):
        fdi.glr_explained(leak, residual="rate_w")
    with pytest.raises(ValueError, match="record_every=1"):
        fdi.glr_explained(recorded)
    with pytest.raises(ValueError, match="before_s and after_s"):
        fdi.glr_explained(leak, before_s=0.0)


# ---------------------------------------------------------------- report figures, notebook


def test_report_figures_returns_every_stem():
    figs = fdi.report_figures(seed=SEED)
    assert set(figs) == STEMS
    assert all(isinstance(f, matplotlib.figure.Figure) for f in figs.values())
    with pytest.raises(ValueError, match="non-negative int"):
        fdi.report_figures(seed=-1)


def run_notebook(tmp_path, **parameters):
    return execute(ROOT / "notebooks" / "fdi_strategy.ipynb", tmp_path, **parameters)


def notebook_text(nb):
    out = []
    for cell in nb.cells:
        for o in cell.get("outputs", []):
            out.append(o.get("text", "") or o.get("data", {}).get("text/plain", ""))
    return "\n".join(out)


def test_notebook_runs_and_saves_the_figures(tmp_path):
    nb = run_notebook(tmp_path, figures_folder=str(tmp_path / "figures"))
    saved = {p.stem for p in (tmp_path / "figures").glob("*.png")}
    matches = reference_study.status().matches
    assert saved == (NOTEBOOK_STEMS if matches else STEMS)
    text = notebook_text(nb)
    assert "isolated as thrusters" in text
    assert "diagnosed thruster6 leakage" in text and "with recovery: pointing RMS" in text
    assert "Table B.2 (true error): ours" in text and "Table B.3 (innovation): ours" in text


def test_notebook_stops_on_a_bad_parameter(tmp_path):
    with pytest.raises(pm.PapermillExecutionError, match="allowed: None, att1_x"):
        run_notebook(tmp_path, glr_residual="rate_w")
    with pytest.raises(pm.PapermillExecutionError, match="leak_thruster must be one of 1..12"):
        run_notebook(tmp_path, leak_thruster=13)


def test_the_recovery_figure_shows_both_runs_and_the_switch(leak):
    recovered = aocs.simulate(SAMPLE_FAULTS["leakage"], seed=SEED, recovery=True, record_every=10)
    fig = fdi.recovery_figure(leak, recovered)
    ax_p, ax_w = fig.axes
    for ax in (ax_p, ax_w):
        assert {"without recovery", "with recovery"} <= {ln.get_label() for ln in ax.get_lines()}
    switch_s = recovered.recovery.switch_step * recovered.case.simulation.dt_s
    vertical = [ln.get_xdata()[0] for ln in ax_p.get_lines() if len(set(ln.get_xdata())) == 1]
    assert switch_s in vertical
    # the largest wheel speed drawn is the run's own
    drawn = line(ax_w, "with recovery").get_ydata()
    assert np.max(drawn) == pytest.approx(np.abs(recovered.traces.wheel_speed).max(), rel=1e-12)
    assert line(ax_w, "speed limit").get_ydata()[0] == aocs.load_case().wheels.speed_limit_rad_s
    with pytest.raises(ValueError, match="has no traces"):
        fdi.recovery_figure(leak, aocs.simulate(seed=1, record_every=0))
