"""Sample-run figures (5.3) show the run's signals, and the notebook runs headless."""

from pathlib import Path

import matplotlib
import numpy as np
import papermill as pm
import pytest
from notebook_runner import execute

import aocs
from aocs.fdi.isolation import RESIDUAL_GROUPS
from aocs.fdi.redecide import group_thresholds, rethreshold
from aocs.plotting import sample_runs as sp
from aocs.thesis import SAMPLE_FAULTS, SAMPLE_SEED

matplotlib.use("Agg")
ROOT = Path(__file__).resolve().parents[1]


@pytest.fixture(scope="module")
def leakage():
    return aocs.simulate(SAMPLE_FAULTS["leakage"], seed=SAMPLE_SEED, record_every=1)


@pytest.fixture(scope="module")
def fault_free():
    return aocs.simulate(SAMPLE_FAULTS["none"], seed=SAMPLE_SEED, record_every=1)


def _lines(ax):
    return [ln for ln in ax.get_lines() if ln.get_linestyle() == "-" and len(ln.get_xdata()) > 2]


def test_residuals_and_glr_plot_the_normalised_glr_and_thresholds(leakage):
    fig = sp.residuals_and_glr(leakage, zoom_s=(-10.0, 20.0))
    assert isinstance(fig, matplotlib.figure.Figure) and len(fig.axes) == 8
    left, right = fig.axes[0::2], fig.axes[1::2]
    assert [ax.get_ylabel() for ax in left] == ["r [rad]", "r [rad/s]", "r [rad/s]", "r [N m]"]
    assert {ax.get_ylabel() for ax in right} == {"g / Υ [-]"}
    assert {ax.get_xlabel() for ax in fig.axes[-2:]} == {"time [s]"}
    rate_ax = right[1]
    t = leakage.t_s
    window = (t >= leakage.fault.t_f_s - 10) & (t <= leakage.fault.t_f_s + 20)
    thr = leakage.calibration.thresholds
    rate_y = next(ln for ln in rate_ax.get_lines() if ln.get_label() == "rate_y")
    expected = np.maximum(leakage.traces.glr[window, 7] / thr[7], 1e-3)
    np.testing.assert_allclose(
        rate_y.get_ydata()[: expected.size], expected[: rate_y.get_ydata().size]
    )
    dashed = [ln for ln in rate_ax.get_lines() if ln.get_linestyle() == "--"]
    assert {float(ln.get_ydata()[0]) for ln in dashed} == {1.0}  # Υ/Υ


def test_glr_overview_moves_the_threshold_lines_with_the_scale(leakage):
    thr = group_thresholds(leakage.calibration.thresholds, {"rate": 2.5})
    fig = sp.glr_overview(leakage, thr)
    assert len(fig.axes) == 8
    for row, group in enumerate(RESIDUAL_GROUPS):
        dashed = [ln for ln in fig.axes[2 * row].get_lines() if ln.get_linestyle() == "--"]
        assert {float(ln.get_ydata()[0]) for ln in dashed} == {2.5 if group == "rate" else 1.0}
    # the whole-run panels keep every peak (block maxima): the largest g/Υ is on the plot
    rate_all = fig.axes[2]
    top = max(float(np.max(ln.get_ydata())) for ln in _lines(rate_all))
    assert top == pytest.approx(float((leakage.traces.glr[:, 6:9] / thr[6:9] * 2.5).max()))


def _pixels(fig) -> np.ndarray:
    fig.canvas.draw()
    return np.asarray(fig.canvas.buffer_rgba()).copy()


def test_following_new_thresholds_draws_what_a_new_figure_draws(leakage):
    base = leakage.calibration.thresholds
    before = group_thresholds(base, {"rate": 2.0})
    view = sp.GlrOverview(leakage, before, rethreshold(leakage, before))
    # lower rate and attitude thresholds: the lines move and the first alarm comes earlier
    after = group_thresholds(base, {"rate": 0.3, "attitude": 0.5})
    outcome = rethreshold(leakage, after)
    assert outcome["first_alarm_s"] < rethreshold(leakage, before)["first_alarm_s"]
    assert view.follow(after, outcome)
    fresh = sp.glr_overview(leakage, after, outcome=outcome)
    np.testing.assert_array_equal(_pixels(view.figure), _pixels(fresh))
    # and back: a followed figure follows again
    assert view.follow(before, rethreshold(leakage, before))
    again = sp.glr_overview(leakage, before, outcome=rethreshold(leakage, before))
    np.testing.assert_array_equal(_pixels(view.figure), _pixels(again))


def test_a_fault_free_figure_does_not_follow_an_alarm_that_moves_its_zoom(fault_free):
    base = fault_free.calibration.thresholds
    view = sp.GlrOverview(fault_free, base, fault_free.outcome())  # no alarm: after arming
    drawn = _pixels(view.figure)
    arm = int(round(fault_free.case.fdi.arm_after_s / fault_free.case.simulation.dt_s))
    thr = base * 0.999 * float((fault_free.traces.glr[arm:] / base).max())
    outcome = rethreshold(fault_free, thr)
    assert outcome["false_alarm"]  # the zoom window would move to the alarm
    assert not view.follow(thr, outcome)
    np.testing.assert_array_equal(_pixels(view.figure), drawn)  # left as it was


def _zoom_extent(ax):
    """The x range of an axis' data lines (not of the vertical marks)."""
    xs = np.concatenate([ln.get_xdata() for ln in ax.get_lines() if len(ln.get_xdata()) > 2])
    return float(xs.min()), float(xs.max())


def test_fault_free_zoom_is_the_window_after_arming_without_an_alarm(fault_free):
    outcome = fault_free.outcome()
    assert np.isnan(outcome["first_alarm_s"])  # the sample run has no false alarm
    arm, dt = fault_free.case.fdi.arm_after_s, fault_free.case.simulation.dt_s
    figures = {
        "glr_overview": sp.glr_overview(
            fault_free, fault_free.calibration.thresholds, outcome=outcome
        ).axes[1::2],
        "residuals_and_glr": sp.residuals_and_glr(fault_free, zoom_s=(-30.0, 120.0)).axes,
    }
    for name, axes in figures.items():
        for ax in axes:
            lo, hi = ax.get_xlim()
            data_lo, data_hi = _zoom_extent(ax)
            assert lo <= data_lo and data_hi <= hi, name  # the data is on the panel
            assert lo == pytest.approx(arm, abs=2 * dt)  # the window starts at arming
            assert hi == pytest.approx(arm + 150, abs=2 * dt)  # and is as wide as zoom_s


def test_fault_free_zoom_follows_a_false_alarm(fault_free):
    base = fault_free.calibration.thresholds
    arm = int(round(fault_free.case.fdi.arm_after_s / fault_free.case.simulation.dt_s))
    peak = float((fault_free.traces.glr[arm:] / base).max())  # largest armed g/Υ
    thr = base * 0.999 * peak  # every residual 0.1 % below it: one false alarm at least
    outcome = rethreshold(fault_free, thr)
    alarm = outcome["first_alarm_s"]
    assert outcome["false_alarm"] and alarm > fault_free.case.fdi.arm_after_s + 150
    fig = sp.glr_overview(fault_free, thr, outcome=outcome, zoom_s=(-30.0, 120.0))
    dt = fault_free.case.simulation.dt_s
    for ax in fig.axes[1::2]:
        lo, hi = ax.get_xlim()
        data_lo, data_hi = _zoom_extent(ax)
        assert lo <= data_lo and data_hi <= hi
        assert lo == pytest.approx(alarm - 30, abs=2 * dt)
        assert hi == pytest.approx(alarm + 120, abs=2 * dt)
        marks = [ln for ln in ax.get_lines() if ln.get_color() == "k"]
        assert [float(ln.get_xdata()[0]) for ln in marks] == [alarm]  # the alarm is shown


def test_leaking_thruster_delivers_its_leak_fraction_of_full_thrust(leakage):
    """Leakage (3.x): a closed valve leaks m of the maximum thrust after t_f (Fig. 5.9)."""
    fig = sp.faulty_thruster_force(leakage, zoom_s=(-5.0, 20.0))
    ax = fig.axes[0]
    assert ax.get_xlabel() == "time [s]" and ax.get_ylabel() == "force [N]"
    commanded, delivered = ax.get_lines()[:2]
    t = np.asarray(delivered.get_xdata())
    f = np.asarray(delivered.get_ydata())
    cmd = np.asarray(commanded.get_ydata())
    k = SAMPLE_FAULTS["leakage"].component - 1
    f_max = leakage.case.thrusters.max_thrust_N[k]
    after = (t > leakage.fault.t_f_s + 0.2) & (cmd == 0)
    noise = leakage.case.thrusters.force_noise_N
    assert after.sum() > 100
    assert np.mean(f[after]) == pytest.approx(0.216 * f_max, abs=4 * noise / np.sqrt(after.sum()))
    before = t < leakage.fault.t_f_s
    np.testing.assert_allclose(f[before & (cmd == 0)], 0.0)


def test_thruster_forces_has_a_panel_per_thruster(leakage):
    fig = sp.thruster_forces(leakage)
    axes = [ax for ax in fig.axes if ax.get_lines()]
    assert len(axes) == 12 and axes[0].get_ylabel() == "force [N]"
    peak = max(float(np.max(ln.get_ydata())) for ln in axes[5].get_lines()[:1])
    assert peak == pytest.approx(float(leakage.traces.thrust_force[:, 5].max()))


def test_state_signals_show_true_measured_and_estimated_rates(leakage):
    fig = sp.state_signals(leakage, "rate")
    assert len(fig.axes) == 3 and fig.axes[0].get_ylabel() == "axis x [rad/s]"
    labels = [ln.get_label() for ln in fig.axes[0].get_lines()[:3]]
    assert labels == ["measured (RMU)", "true", "estimated"]
    with pytest.raises(ValueError, match="allowed: rate, wheel_speed, wheel_friction"):
        sp.state_signals(leakage, "speed")


def _run(tmp_path, **parameters):
    return execute(ROOT / "notebooks" / "sample_runs.ipynb", tmp_path, "out.ipynb", **parameters)


def test_sample_runs_notebook_runs_and_saves_the_thesis_figures(tmp_path):
    _run(tmp_path, kinds="none,leakage", figures_folder=str(tmp_path / "fig"))
    saved = sorted(p.stem for p in (tmp_path / "fig").glob("*.png"))
    assert saved == sorted(
        s for k in ("none", "leakage") for s in sp.SAMPLE_FIGURES[k] if s is not None
    )


def test_sample_runs_notebook_stops_on_a_bad_kind(tmp_path):
    with pytest.raises(pm.PapermillExecutionError, match="valid values: all, none, leakage"):
        _run(tmp_path, kinds="leak")
