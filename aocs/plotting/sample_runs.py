"""Sample-run figures (5.3, Figs. 5.7-5.19): residuals, GLR, forces and states of one run.

The functions take a traced :class:`aocs.simulation.RunResult` (``record_every=1`` for
the zoom windows to show every 0.1-s step). GLR statistics are drawn normalised by the
calibrated thresholds, g_i(k) / Υ_i (4.36, 4.37), so that every residual of a group
shares one axis and the decision threshold is the line at 1 (or at the scale factor the
explorer's sliders set).
"""

from __future__ import annotations

import matplotlib.pyplot as plt
import numpy as np

from aocs._validate import Options, check_parameters
from aocs.fdi.isolation import RESIDUAL_GROUPS, RESIDUAL_NAMES
from aocs.simulation import simulate
from aocs.thesis import SAMPLE_FAULTS, SAMPLE_SEED

__all__ = [
    "SAMPLE_FIGURES",
    "residuals_and_glr",
    "glr_overview",
    "GlrOverview",
    "thruster_forces",
    "faulty_thruster_force",
    "state_signals",
    "report_figures",
]

#: Unit of each residual group's residual (4.31-4.35).
_GROUP_UNITS = {
    "attitude": "rad",
    "rate": "rad/s",
    "wheel_speed": "rad/s",
    "wheel_friction": "N m",
}
_GROUP_TITLES = {
    "attitude": "attitude (STR 1, 2)",
    "rate": "angular rate",
    "wheel_speed": "wheel speed",
    "wheel_friction": "wheel friction",
}

#: Thesis figure stems of the sample runs: kind -> (residual/GLR figure, force figure or
#: None, state figure or None).
SAMPLE_FIGURES = {
    "none": ("fig5_7_fault_free", "fig5_8_thruster_forces_fault_free", None),
    "leakage": ("fig5_10_leakage", "fig5_9_leakage_thruster_force", "fig5_11_leakage_rates"),
    "loe": ("fig5_13_loe", "fig5_12_loe_thruster_forces", None),
    "stuck_closed": ("fig5_15_stuck_closed", "fig5_14_stuck_closed_thruster_force", None),
    "stuck_open": ("fig5_17_stuck_open", "fig5_16_stuck_open_thruster_force", None),
    "rw_friction": ("fig5_18_rw_friction", None, "fig5_18_rw_friction_states"),
    "rw_tachometer": ("fig5_19_rw_tachometer", None, "fig5_19_rw_tachometer_states"),
}


def _window(result, zoom_s: tuple[float, float] | None, outcome: dict | None = None) -> slice:
    """Index slice of the traces within the zoom window (all of the run when None).

    The window is ``t_f + zoom_s``; a fault-free run has no t_f, so it is ``zoom_s``
    around the first alarm of ``outcome`` (the run's own when None) if there is one,
    else as wide as ``zoom_s`` from the arming of the FDI system, where the decisions
    start.
    """
    t = result.t_s
    if zoom_s is None:
        return slice(0, t.size)
    before, after = zoom_s
    if result.fault.kind != "none":
        t0 = result.fault.t_f_s
    else:
        alarm = (result.outcome() if outcome is None else outcome).get("first_alarm_s")
        if alarm is not None and np.isfinite(alarm):
            t0 = float(alarm)
        else:
            t0 = float(result.case.fdi.arm_after_s) - before
    lo, hi = np.searchsorted(t, [t0 + before, t0 + after])
    return slice(int(lo), int(max(hi, lo + 2)))


def _fit_x(ax, t: np.ndarray) -> None:
    """Limit the x axis to the plotted times (a mark outside would widen it)."""
    ax.set_xlim(float(t[0]), float(t[-1]))


def _block_max(t: np.ndarray, y: np.ndarray, n: int = 3000) -> tuple[np.ndarray, np.ndarray]:
    """Decimate to about ``n`` points keeping each block's maximum (no peak is lost)."""
    step = max(1, t.size // n)
    m = (t.size // step) * step
    if step == 1:
        return t, y
    return t[:m:step], y[:m].reshape(-1, step, *y.shape[1:]).max(axis=1)


def _mark_times(ax, result, outcome: dict | None):
    """Mark t_f (dotted) and the outcome's first alarm (black); return the alarm's line."""
    if result.fault.kind != "none":
        ax.axvline(result.fault.t_f_s, color="0.3", ls=":", lw=1.0)
    return _alarm_mark(ax, outcome)


def _alarm_mark(ax, outcome: dict | None):
    if outcome is not None and np.isfinite(outcome.get("first_alarm_s", np.nan)):
        return ax.axvline(outcome["first_alarm_s"], color="k", ls="-", lw=0.7)
    return None


def _glr_panel(ax, result, thresholds, group, sl, outcome, decimate):
    """g_i/Υ_i of one group with its thresholds (Υ'_i/Υ_i) on a log axis.

    Returns the threshold lines with their residual indices, and the first alarm's line
    (None without one).
    """
    base = result.calibration.thresholds
    idx = list(RESIDUAL_GROUPS[group])
    t = result.t_s[sl]
    g = result.traces.glr[sl][:, idx] / base[idx]
    if decimate:
        t, g = _block_max(t, g)
    g = np.maximum(g, 1e-3)
    lines = []
    for j, i in enumerate(idx):
        ax.plot(t, g[:, j], lw=0.8, color=f"C{j}", label=RESIDUAL_NAMES[i])
        lines.append((ax.axhline(thresholds[i] / base[i], color=f"C{j}", ls="--", lw=0.9), i))
    ax.set_yscale("log")
    ax.set_ylim(1e-3, max(10.0, float(g.max()) * 2))
    ax.set_ylabel("g / Υ [-]")
    return lines, _mark_times(ax, result, outcome)


def _residual_panel(ax, result, group, sl, decimate: bool = False) -> None:
    """Residuals of one group; decimated to their block minima and maxima when asked."""
    idx = list(RESIDUAL_GROUPS[group])
    t = result.t_s[sl]
    r = result.traces.residual[sl][:, idx]
    for j, i in enumerate(idx):
        if decimate:
            tt, hi = _block_max(t, r[:, j])
            _, lo = _block_max(t, -r[:, j])
            ax.fill_between(tt, -lo, hi, color=f"C{j}", alpha=0.5, lw=0, label=RESIDUAL_NAMES[i])
        else:
            ax.plot(t, r[:, j], lw=0.6, color=f"C{j}", label=RESIDUAL_NAMES[i])
    ax.set_ylabel(f"r [{_GROUP_UNITS[group]}]")
    _mark_times(ax, result, None)


def residuals_and_glr(
    result,
    thresholds: np.ndarray | None = None,
    zoom_s: tuple[float, float] | None = None,
    outcome: dict | None = None,
) -> plt.Figure:
    """Residuals r(t) and GLR g(t)/Υ of every residual group (Figs. 5.7, 5.10, 5.13-5.19).

    Parameters
    ----------
    result : aocs.simulation.RunResult
        A traced run.
    thresholds : ndarray, shape (17,), optional
        Thresholds drawn (dashed, normalised by the calibrated ones); the run's own when
        omitted.
    zoom_s : tuple of float, optional
        Window relative to t_f, s (e.g. ``(-30, 120)``); fault free, relative to the
        first alarm, or as wide from arming if there is none; the whole run when
        omitted.
    outcome : dict, optional
        The run's outcome (:meth:`RunResult.outcome` or :func:`aocs.fdi.redecide.rethreshold`)
        to mark the first alarm.

    Returns
    -------
    matplotlib.figure.Figure
        Four rows (attitude, rate, wheel speed, wheel friction), residuals on the left,
        g/Υ (log) on the right; t_f dotted.
    """
    thr = result.calibration.thresholds if thresholds is None else np.asarray(thresholds)
    outcome = result.outcome() if outcome is None else outcome
    sl = _window(result, zoom_s, outcome)
    fig, axes = plt.subplots(4, 2, figsize=(11, 9), sharex=True)
    for row, group in enumerate(RESIDUAL_GROUPS):
        _residual_panel(axes[row, 0], result, group, sl, decimate=zoom_s is None)
        _glr_panel(axes[row, 1], result, thr, group, sl, outcome, decimate=zoom_s is None)
        axes[row, 0].set_title(f"residuals: {_GROUP_TITLES[group]}", fontsize=9)
        axes[row, 1].set_title(f"GLR: {_GROUP_TITLES[group]}", fontsize=9)
        axes[row, 1].legend(fontsize=7, loc="upper left", ncol=3)
    for ax in axes[-1]:
        ax.set_xlabel("time [s]")
    if zoom_s is not None:
        _fit_x(axes[0, 0], result.t_s[sl])
    fig.suptitle(_run_title(result))
    fig.tight_layout()
    return fig


def glr_overview(
    result,
    thresholds: np.ndarray,
    outcome: dict | None = None,
    zoom_s: tuple[float, float] = (-30.0, 120.0),
) -> plt.Figure:
    """The explorer's figure: g(t)/Υ of each group over the run and around t_f.

    Parameters
    ----------
    result : aocs.simulation.RunResult
        A traced run.
    thresholds : ndarray, shape (17,)
        The thresholds of the sliders (drawn dashed, normalised by the calibrated ones).
    outcome : dict, optional
        Outcome for these thresholds (:func:`aocs.fdi.redecide.rethreshold`), to mark the
        first alarm and title the figure.
    zoom_s : tuple of float, default (-30, 120)
        Zoom window relative to t_f, s. Fault free: relative to the first alarm of
        ``outcome``, or as wide from arming if there is none.

    Returns
    -------
    matplotlib.figure.Figure
        Four rows (residual groups); left the whole run (block maxima), right the zoom.
    """
    return GlrOverview(result, thresholds, outcome, zoom_s).figure


class GlrOverview:
    """:func:`glr_overview`'s figure, kept to follow threshold changes in place.

    The curves are g/Υ with the calibrated Υ, so a change of the thresholds moves only
    the dashed threshold lines and the first alarm's mark, as long as the zoom window
    stays where it was (a fault-free run's window follows its first alarm).
    :meth:`follow` makes that change on the figure drawn before; drawing the figure anew
    (mostly matplotlib's ``tight_layout`` of eight log axes) is most of what a threshold
    slider of the sample-run explorer costs.

    Parameters
    ----------
    result, thresholds, outcome, zoom_s
        As for :func:`glr_overview`.

    Attributes
    ----------
    figure : matplotlib.figure.Figure
        The figure of :func:`glr_overview`.
    result : aocs.simulation.RunResult
        The run drawn.
    """

    def __init__(
        self,
        result,
        thresholds: np.ndarray,
        outcome: dict | None = None,
        zoom_s: tuple[float, float] = (-30.0, 120.0),
    ) -> None:
        thr = np.asarray(thresholds, dtype=float)
        fig, axes = plt.subplots(4, 2, figsize=(11, 8.5), sharex="col")
        whole = slice(0, result.t_s.size)
        zoom = _window(result, zoom_s, {} if outcome is None else outcome)  # the marked alarm
        self._lines: list = []
        self._alarms: list = []
        for row, group in enumerate(RESIDUAL_GROUPS):
            for col, (sl, decimate) in enumerate(((whole, True), (zoom, False))):
                ax = axes[row, col]
                lines, alarm = _glr_panel(ax, result, thr, group, sl, outcome, decimate)
                self._lines += lines
                self._alarms.append([ax, alarm])
            axes[row, 0].set_title(f"GLR: {_GROUP_TITLES[group]}", fontsize=9)
            axes[row, 1].set_title(f"GLR: {_GROUP_TITLES[group]} (zoom)", fontsize=9)
            axes[row, 0].legend(fontsize=7, loc="upper left", ncol=3)
        for ax in axes[-1]:
            ax.set_xlabel("time [s]")
        _fit_x(axes[0, 1], result.t_s[zoom])  # the zoom column shares its x axis
        fig.suptitle(_run_title(result))
        fig.tight_layout()
        self.figure, self.result = fig, result
        self._zoom_s, self._zoom = zoom_s, zoom

    def follow(self, thresholds: np.ndarray, outcome: dict | None = None) -> bool:
        """Move the threshold lines and the alarm mark to new thresholds, in place.

        Parameters
        ----------
        thresholds : ndarray, shape (17,)
            The new thresholds.
        outcome : dict, optional
            The run's outcome for them (:func:`aocs.fdi.redecide.rethreshold`).

        Returns
        -------
        bool
            True if the figure now shows what :func:`glr_overview` would draw for them;
            False, leaving the figure as it was, if the zoom window would move: draw a
            new one.
        """
        if _window(self.result, self._zoom_s, {} if outcome is None else outcome) != self._zoom:
            return False
        thr = np.asarray(thresholds, dtype=float)
        base = self.result.calibration.thresholds
        for line, i in self._lines:
            y = thr[i] / base[i]
            line.set_ydata([y, y])
        for mark in self._alarms:
            if mark[1] is not None:
                mark[1].remove()
            mark[1] = _alarm_mark(mark[0], outcome)
        return True


def _run_title(result) -> str:
    f = result.fault
    if f.kind == "none":
        return f"fault free, seed {result.seed}; dashed: thresholds, solid black: first alarm"
    parts = [f.kind]
    if f.component is not None:
        parts.append(f"component {f.component}")
    if f.kind == "rw_friction":
        parts.append(f"m_c = {f.coulomb_magnitude:g}, m_v = {f.viscous_magnitude:g}")
    elif f.magnitude is not None:
        parts.append(f"m = {f.magnitude:g}")
    parts.append(f"t_f = {f.t_f_s:g} s (dotted), seed {result.seed}")
    return ", ".join(parts)


def thruster_forces(result, zoom_s: tuple[float, float] | None = None) -> plt.Figure:
    """Delivered force of each of the 12 thrusters over time (Figs. 5.8, 5.12).

    Parameters
    ----------
    result : aocs.simulation.RunResult
        A traced run.
    zoom_s : tuple of float, optional
        Window relative to t_f, s; the whole run when omitted (block maxima).

    Returns
    -------
    matplotlib.figure.Figure
        A 4 x 3 grid, one panel per thruster, force [N] against time [s].
    """
    sl = _window(result, zoom_s)
    n = result.case.thrusters.count
    fig, axes = plt.subplots(4, 3, figsize=(11, 8), sharex=True, sharey=True)
    t = result.t_s[sl]
    force = result.traces.thrust_force[sl]
    if zoom_s is None:
        t, force = _block_max(t, force)
    for i, ax in enumerate(axes.flat[:n]):
        ax.plot(t, force[:, i], lw=0.6, color="C0")
        ax.set_title(f"thruster {i + 1}", fontsize=9)
        _mark_times(ax, result, None)
    for ax in axes[:, 0]:
        ax.set_ylabel("force [N]")
    for ax in axes[-1]:
        ax.set_xlabel("time [s]")
    fig.suptitle(_run_title(result))
    fig.tight_layout()
    return fig


def faulty_thruster_force(
    result, zoom_s: tuple[float, float] = (-5.0, 20.0), thruster: int | None = None
) -> plt.Figure:
    """Commanded and delivered force of the faulty thruster around t_f (Figs. 5.9, 5.14, 5.16).

    Parameters
    ----------
    result : aocs.simulation.RunResult
        A traced run of a thruster fault (for LOE give ``thruster``).
    zoom_s : tuple of float, default (-5, 20)
        Window relative to t_f, s.
    thruster : int, optional
        Thruster number (1-based); the fault's component when omitted.

    Returns
    -------
    matplotlib.figure.Figure
        Commanded force (the schedule times the maximum thrust) and delivered force [N].
    """
    k = thruster if thruster is not None else result.fault.component
    if k is None:
        raise ValueError("give the thruster number: this fault has no component")
    sl = _window(result, zoom_s)
    t = result.t_s[sl]
    f_max = float(result.case.thrusters.max_thrust_N[k - 1])
    commanded = result._scenario.schedule[sl, k - 1] * f_max
    fig, ax = plt.subplots(figsize=(8, 3.4))
    ax.step(t, commanded, where="post", color="0.5", lw=1.2, label="commanded")
    ax.step(t, result.traces.thrust_force[sl, k - 1], where="post", color="C3", lw=0.9,
            label="delivered")  # fmt: skip
    _mark_times(ax, result, None)
    ax.set_xlabel("time [s]")
    ax.set_ylabel("force [N]")
    ax.set_title(f"thruster {k}: {_run_title(result)}", fontsize=9)
    ax.legend(fontsize=8)
    fig.tight_layout()
    return fig


def state_signals(
    result, states: str = "rate", zoom_s: tuple[float, float] | None = (-30.0, 120.0)
) -> plt.Figure:
    """True, measured and estimated signals of one state group (Fig. 5.11).

    Parameters
    ----------
    result : aocs.simulation.RunResult
        A traced run.
    states : {"rate", "wheel_speed", "wheel_friction"}
        Spacecraft rates (true, RMU, filter), wheel speeds (true, tachometer, filter) or
        wheel friction torques (true, filter).
    zoom_s : tuple of float, optional
        Window relative to t_f, s; the whole run when None.

    Returns
    -------
    matplotlib.figure.Figure
        One panel per axis or wheel.
    """
    tr = result.traces
    signals = {
        "rate": (tr.rate, tr.rate_meas, tr.estimate[:, 3:6], "rad/s", "axis", "xyz", "RMU"),
        "wheel_speed": (
            tr.wheel_speed, tr.wheel_speed_meas, tr.estimate[:, 6:10], "rad/s", "wheel",
            "1234", "tachometer",
        ),
        "wheel_friction": (
            tr.friction, None, tr.estimate[:, 10:14], "N m", "wheel", "1234", None,
        ),
    }  # fmt: skip
    check_parameters({"states": states}, {"states": Options(signals)})
    true, meas, est, unit, what, names, meas_name = signals[states]
    sl = _window(result, zoom_s)
    t = result.t_s[sl]
    fig, axes = plt.subplots(len(names), 1, figsize=(9, 2.2 * len(names)), sharex=True)
    for j, (ax, name) in enumerate(zip(axes, names, strict=True)):
        if meas is not None:
            ax.plot(t, meas[sl, j], lw=0.5, color="0.6", label=f"measured ({meas_name})")
        ax.plot(t, true[sl, j], lw=1.0, color="k", label="true")
        ax.plot(t, est[sl, j], lw=0.9, color="C1", ls="--", label="estimated")
        ax.set_ylabel(f"{what} {name} [{unit}]")
        _mark_times(ax, result, None)
    axes[0].legend(fontsize=7, loc="upper right", ncol=3)
    axes[-1].set_xlabel("time [s]")
    fig.suptitle(f"{states.replace('_', ' ')}: {_run_title(result)}", fontsize=10)
    fig.tight_layout()
    return fig


def report_figures(case=None, seed: int | None = None) -> dict[str, plt.Figure]:
    """The sample-run figures of 5.3 (Figs. 5.7-5.19), one traced run per fault kind.

    Parameters
    ----------
    case : StudyCase, optional
        The study case; the shipped one when omitted.
    seed : int, optional
        Run seed; the thesis sample runs' (:data:`aocs.thesis.SAMPLE_SEED`) when omitted.

    Returns
    -------
    dict of str to matplotlib.figure.Figure
        Keyed by the stems of :data:`SAMPLE_FIGURES`; the residual/GLR figures are zoomed
        on t_f for the fault cases.
    """
    seed = SAMPLE_SEED if seed is None else seed
    figures: dict[str, plt.Figure] = {}
    for kind, (main, forces, states) in SAMPLE_FIGURES.items():
        run = simulate(SAMPLE_FAULTS[kind], seed=seed, case=case, record_every=1)
        zoom = None if kind == "none" else (-30.0, 120.0)
        figures[main] = residuals_and_glr(run, zoom_s=zoom)
        if forces is not None:
            if kind in ("none", "loe"):
                figures[forces] = thruster_forces(run, zoom_s=None if kind == "none" else zoom)
            else:
                figures[forces] = faulty_thruster_force(run)
        if states is not None:
            group = {"leakage": "rate", "rw_friction": "wheel_friction"}.get(kind, "wheel_speed")
            figures[states] = state_signals(run, group, zoom_s=zoom)
        del run
    return figures
