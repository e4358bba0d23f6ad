"""FDI-strategy figures (chapter 4, App. A, App. B.2): signatures, filter consistency, GLR.

- :func:`signature_matrix_figure` -- the fault signature matrix of Table 4.1;
- :func:`consistency_figure` -- Figs. B.7-B.11: true errors and innovations with their
  ±3σ bounds;
- :func:`glr_explained` -- a residual (4.35), its windowed GLR (4.36) with the threshold
  (4.37), the isolation log and the decision vector that decided it (4.38), on a run's own
  signals;
- :func:`fdi_figures`, :func:`report_figures` -- all of them, keyed by file stem.

Every figure function returns a :class:`matplotlib.figure.Figure`; ``python -m
aocs.figures`` and ``notebooks/fdi_strategy.ipynb`` save them under ``figures/``.

Examples
--------
>>> import aocs
>>> from aocs.fdi.consistency import consistency_table
>>> from aocs.plotting.fdi import consistency_figure
>>> frame = aocs.simulate(seed=4242).to_frame()                      # doctest: +SKIP
>>> consistency_table(frame)                                         # doctest: +SKIP
>>> fig = consistency_figure(frame, "rate")  # Fig. B.7              # doctest: +SKIP
"""

from __future__ import annotations

import matplotlib.pyplot as plt
import numpy as np
import pandas as pd
from matplotlib.colors import ListedColormap

from aocs._validate import InstanceOf, Integer, Options, check_parameters
from aocs.core.glr import window_length
from aocs.core.isolation import isolate_log
from aocs.fdi.consistency import (
    CONSISTENCY_VARIABLES,
    arm_after,
    consistency_table,
    error_and_bound,
)
from aocs.fdi.isolation import (
    ISOLATION_LOG_S,
    N_WHEELS,
    RESIDUAL_GROUPS,
    RESIDUAL_NAMES,
    friction_shown,
    signature_matrix,
)
from aocs.model.case import StudyCase, load_case
from aocs.plotting.structural import isolability_comparison_figure
from aocs.recovery import FrictionSweepResult, simulate_friction_sweep
from aocs.simulation import RunResult, simulate
from aocs.thesis import SAMPLE_FAULTS

__all__ = [
    "recovery_figure",
    "CONSISTENCY_FIGURES",
    "signature_matrix_figure",
    "consistency_figure",
    "glr_explained",
    "fdi_figures",
    "report_figures",
]

_AXES = "xyz"
_WHEELS = (1, 2, 3, 4)

#: Consistency figures: group -> (file stem, thesis figure, variables, title).
CONSISTENCY_FIGURES: dict[str, tuple[str, str, tuple[str, ...], str]] = {
    "rate": (
        "figB_7_rate_error_consistency",
        "B.7",
        tuple(f"rate_{a}" for a in _AXES),
        "spacecraft angular rate: true error",
    ),
    "wheel_speed": (
        "figB_8_wheel_rate_error_consistency",
        "B.8",
        tuple(f"wheel{i}_speed" for i in _WHEELS),
        "wheel angular rates: true error",
    ),
    "wheel_friction": (
        "figB_9_friction_error_consistency",
        "B.9",
        tuple(f"wheel{i}_friction" for i in _WHEELS),
        "wheel friction torques: true error",
    ),
    "rate_innovation": (
        "figB_10_rate_innovation_consistency",
        "B.10",
        tuple(f"rmu_{a}" for a in _AXES),
        "spacecraft angular rate: measurement error (innovation)",
    ),
    "wheel_speed_innovation": (
        "figB_11_wheel_rate_innovation_consistency",
        "B.11",
        tuple(f"tacho{i}" for i in _WHEELS),
        "wheel angular rates: measurement error (innovation)",
    ),
}

_RESIDUAL_UNITS = {
    "attitude": "rad",
    "rate": "rad/s",
    "wheel_speed": "rad/s",
    "wheel_friction": "N m",
}


def consistency_figure(
    frame: pd.DataFrame, group: str, arm_after_s: float | None = None
) -> plt.Figure:
    """True errors or innovations with their ±3σ bounds over the run (Figs. B.7-B.11).

    ``group`` selects the thesis figure (:data:`CONSISTENCY_FIGURES`):

    - ``rate`` -- Fig. B.7, spacecraft angular-rate true error ``ω - ω̂``, ±3 sqrt(P_ii);
    - ``wheel_speed`` -- Fig. B.8, wheel angular-rate true error;
    - ``wheel_friction`` -- Fig. B.9, wheel friction-torque true error;
    - ``rate_innovation`` -- Fig. B.10, rate-unit innovation, ±3 sqrt(S_jj);
    - ``wheel_speed_innovation`` -- Fig. B.11, tachometer innovation.

    The whole run is drawn; the vertical scale is set by the bounds after ``arm_after_s``
    (the initial covariance (4.30) is far wider), and each panel states the share inside
    the bounds from :func:`consistency_table`, with the thesis' value.

    Parameters
    ----------
    frame : pandas.DataFrame
        :meth:`aocs.RunResult.to_frame` of a run with the FDI system.
    group : str
        One of ``rate``, ``wheel_speed``, ``wheel_friction``, ``rate_innovation``,
        ``wheel_speed_innovation``.
    arm_after_s : float, optional
        Start of the counted samples, s (see :func:`consistency_table`).

    Returns
    -------
    matplotlib.figure.Figure
        One panel per variable (3 or 4), sharing the time axis; in each, the error (line
        ``error``) and the bounds ``+3σ``, ``-3σ`` (dashed).

    Raises
    ------
    ValueError
        For an unknown group or a frame without the needed columns.
    """
    check_parameters({"group": group}, {"group": Options(CONSISTENCY_FIGURES)})
    stem, number, variables, title = CONSISTENCY_FIGURES[group]
    arm = arm_after(arm_after_s)
    table = consistency_table(frame, arm)
    t = np.asarray(frame.index, dtype=float)
    armed = t >= arm
    fig, axes = plt.subplots(
        len(variables), 1, figsize=(7.5, 1.9 * len(variables) + 0.6), sharex=True, squeeze=False
    )
    for ax, name in zip(axes[:, 0], variables, strict=True):
        err, sig = error_and_bound(frame, name)
        _, what, *_, symbol, unit = CONSISTENCY_VARIABLES[name]
        # the error is dense noise: rasterised in a PDF so the file stays small
        ax.plot(t, err, color="C0", lw=0.4, label="error", rasterized=True)
        ax.plot(t, 3.0 * sig, color="k", lw=0.9, ls="--", label="+3σ")
        ax.plot(t, -3.0 * sig, color="k", lw=0.9, ls=":", label="-3σ")
        top = 1.6 * float(np.max(3.0 * sig[armed]))
        ax.set_ylim(-top, top)
        ax.axvspan(t[0], arm, color="0.85", lw=0, label="not armed")
        short = "e" if what == "true error" else r"\nu"
        ax.set_ylabel(rf"${short}({symbol})$ [{unit}]")
        row = table.loc[name]
        ax.text(
            0.01,
            0.96,
            f"{row.within_pct:.2f} % inside ±3σ (thesis {row.thesis_pct:.2f} %)",
            transform=ax.transAxes,
            va="top",
            fontsize=8,
            bbox=dict(facecolor="white", edgecolor="none", alpha=0.8, pad=1.5),
        )
        ax.tick_params(labelsize=8)
    axes[-1, 0].set_xlabel("time [s]")
    handles, labels = axes[0, 0].get_legend_handles_labels()
    fig.legend(handles, labels, loc="lower center", ncol=4, fontsize=8, frameon=False)
    fig.suptitle(f"Fig. {number}: {title}", fontsize=10)
    fig.tight_layout(rect=(0.0, 0.05, 1.0, 1.0))
    return fig


def signature_matrix_figure(matrix: pd.DataFrame | None = None) -> plt.Figure:
    """The fault signature matrix of Table 4.1 as a figure (Table 4.1, (4.38)).

    Rows are the 17 residuals of (4.35), columns the fault signatures (thrusters, the
    tachometer and the friction of each wheel). An ``X`` on a grey cell is a 1 (the
    residual is part of the signature), ``–`` a 0, as printed in the thesis.

    Parameters
    ----------
    matrix : pandas.DataFrame, optional
        The 0/1 matrix; :func:`aocs.fdi.isolation.signature_matrix` when omitted.

    Returns
    -------
    matplotlib.figure.Figure
        One axes holding the image of the matrix (``ax.images[0]``) and one text per cell.
    """
    m = signature_matrix() if matrix is None else matrix
    values = np.asarray(m.to_numpy(), dtype=int)
    if not np.isin(values, (0, 1)).all():
        raise ValueError("the signature matrix must hold only 0 and 1")
    n_rows, n_cols = values.shape
    fig, ax = plt.subplots(figsize=(1.0 + 0.62 * n_cols, 1.2 + 0.32 * n_rows))
    ax.imshow(
        values,
        cmap=ListedColormap(["white", "0.7"]),
        vmin=0,
        vmax=1,
        aspect="auto",
        interpolation="nearest",
    )
    for r in range(n_rows):
        for c in range(n_cols):
            ax.text(c, r, "X" if values[r, c] else "–", ha="center", va="center", fontsize=9)
    ax.set_xticks(range(n_cols), [str(c) for c in m.columns], rotation=45, ha="right")
    ax.set_yticks(range(n_rows), [str(i) for i in m.index])
    ax.tick_params(labelsize=8)
    # the residual groups of (4.35): attitude (2 trackers), rate, wheel speed, friction
    if list(m.index) == list(RESIDUAL_NAMES):
        for idx in list(RESIDUAL_GROUPS.values())[1:]:
            ax.axhline(idx[0] - 0.5, color="k", lw=0.8)
    ax.set_xticks(np.arange(n_cols + 1) - 0.5, minor=True)
    ax.set_yticks(np.arange(n_rows + 1) - 0.5, minor=True)
    ax.grid(which="minor", color="0.85", lw=0.5)
    ax.tick_params(which="minor", length=0)
    ax.set_xlabel("fault signature (column of M) [-]")
    ax.set_ylabel("residual r_i of (4.35) [-]")
    ax.set_title("Table 4.1: fault signatures (X = 1)", fontsize=10)
    fig.tight_layout()
    return fig


def _pick_residual(run: RunResult) -> int:
    """The residual that crossed first; without a crossing the one closest to its threshold."""
    first = np.asarray(run.fdi.first_cross)
    if np.any(first >= 0):
        crossed = np.where(first >= 0, first, np.iinfo(np.int64).max)
        return int(np.argmin(crossed))
    g_max = np.asarray(run.traces.glr).max(axis=0)
    return int(np.argmax(g_max / run.calibration.thresholds))


def glr_explained(
    run: RunResult,
    residual: str | None = None,
    before_s: float = 30.0,
    after_s: float = 20.0,
) -> plt.Figure:
    """A residual, its windowed GLR and the decisions, on a run's own signals (4.35)-(4.38).

    Three panels around the first alarm (around t_f, or the largest GLR, without one):

    (a) the residual r_i(t) (4.35) with its fault-free mean μ_i and μ_i ± 3σ_i
        (Table 5.2);
    (b) its GLR ``g_i(k) = [Σ_{j=k-L+1}^{k} (r_i(j) - μ_i)]² / (2 σ_i² L)`` (4.36), log
        scale, with the threshold Υ_i (4.37); the L samples summed at the first alarm are
        shaded in (a) and (b);
    (c) the decisions λ_j(k) = 1 of all 17 residuals (4.37) as markers, the span of the
        isolation log (:data:`aocs.fdi.isolation.ISOLATION_LOG_S` from its first row) and
        the decision vector λ(k) (4.38) that decided the isolation: the first logged one
        that matches a column of Table 4.1, else the first symptoms
        (:mod:`aocs.core.isolation`), with the isolation result.

    No thesis number: the thesis explains the GLR in words (4.1.6).

    Parameters
    ----------
    run : RunResult
        A run with traces at every step (``simulate(..., record_every=1)``).
    residual : str, optional
        One of :data:`aocs.fdi.isolation.RESIDUAL_NAMES`; the first to cross its threshold
        (or the one nearest to it) when omitted.
    before_s, after_s : float, optional
        Time shown before and after the first alarm, s.

    Returns
    -------
    matplotlib.figure.Figure
        Three axes sharing the time axis; in (a) the line ``residual``, in (b) the lines
        ``GLR`` and ``threshold``, in (c) one marker series per residual that fired.

    Raises
    ------
    ValueError
        For an unknown residual name, a run without full-rate traces or bad spans.
    """
    check_parameters({"run": run}, {"run": InstanceOf(RunResult, "an aocs.RunResult")})
    if run.record_every != 1:
        raise ValueError(
            f"glr_explained needs traces at every step (record_every=1), got {run.record_every}"
        )
    if residual is not None:  # None picks one: the message lists the names only
        check_parameters({"residual": residual}, {"residual": Options(RESIDUAL_NAMES)})
    # one message for the pair (the window around the alarm), kept as it was
    if not (before_s > 0 and after_s > 0):
        raise ValueError(f"before_s and after_s must be > 0, got {before_s!r}, {after_s!r}")
    case = run.case
    dt = case.simulation.dt_s
    length = window_length(case.fdi.glr_window_s, dt)
    i = RESIDUAL_NAMES.index(residual) if residual is not None else _pick_residual(run)
    name = RESIDUAL_NAMES[i]
    t = run.t_s
    tr = run.traces
    cal = run.calibration
    mu, sigma, upsilon = float(cal.mu[i]), float(cal.sigma[i]), float(cal.thresholds[i])
    outcome = run.outcome()
    alarm_s = outcome["first_alarm_s"]
    alarm = alarm_s is not None and np.isfinite(alarm_s)
    if alarm:
        center = float(alarm_s)
    elif run.fault.kind != "none":
        center = float(run.fault.t_f_s)
    else:
        center = float(t[int(np.argmax(tr.glr[:, i]))])
    sel = (t >= center - before_s) & (t <= center + after_s)
    ts = t[sel]
    group = next(g for g, idx in RESIDUAL_GROUPS.items() if i in idx)
    unit = _RESIDUAL_UNITS[group]

    fig, (ax_r, ax_g, ax_d) = plt.subplots(
        3, 1, figsize=(7.5, 9.0), sharex=True, gridspec_kw={"height_ratios": [1, 1, 1.5]}
    )
    ax_r.plot(ts, tr.residual[sel, i], color="C0", lw=0.8, marker=".", ms=2, label="residual")
    ax_r.axhline(mu, color="k", lw=0.8, label="μ (fault free)")
    for s in (-3.0, 3.0):
        ax_r.axhline(mu + s * sigma, color="k", lw=0.8, ls=":")
    ax_r.plot([], [], color="k", lw=0.8, ls=":", label="μ ± 3σ")
    ax_r.set_ylabel(f"r({name}) [{unit}]")

    ax_g.plot(ts, tr.glr[sel, i], color="C0", lw=1.0, label="GLR")
    ax_g.plot(ts, np.full(ts.size, upsilon), color="C3", lw=1.2, ls="--", label="threshold")
    ax_g.set_yscale("log")
    ax_g.set_ylabel(f"g({name}) [-]")

    # the window summed by (4.36) at the first alarm of this residual (or at the centre)
    first_i = int(run.fdi.first_cross[i])
    k_end = first_i if first_i >= 0 else int(round(center / dt))
    # each sample drawn as the cell of its step, so the span is exactly L Δt wide
    w0, w1 = (k_end - length + 0.5) * dt, (k_end + 0.5) * dt
    ax_r.axvspan(w0, w1, color="C2", alpha=0.15, lw=0, label=f"GLR window, L = {length}")
    ax_g.axvspan(w0, w1, color="C2", alpha=0.15, lw=0)
    ax_r.annotate(
        "",
        xy=(w0, 0.06),
        xytext=(w1, 0.06),
        xycoords=("data", "axes fraction"),
        arrowprops=dict(arrowstyle="<->", color="C2", lw=1.2),
    )
    ax_r.text(
        0.5 * (w0 + w1),
        0.09,
        f"L Δt = {length * dt:g} s",
        transform=ax_r.get_xaxis_transform(),
        ha="center",
        fontsize=8,
        color="C2",
    )

    fired_any = False
    for j in range(len(RESIDUAL_NAMES)):
        on = tr.decision[sel, j] > 0.5
        if on.any():
            fired_any = True
            ax_d.plot(ts[on], np.full(int(on.sum()), j), ls="none", marker="|", ms=7, color="k")
    ax_d.set_yticks(range(len(RESIDUAL_NAMES)), RESIDUAL_NAMES)
    ax_d.set_ylim(len(RESIDUAL_NAMES) - 0.5, -0.5)
    ax_d.tick_params(axis="y", labelsize=8)
    ax_d.set_ylabel("decision λ_i = 1 [-]")
    ax_d.set_xlabel("time [s]")
    # the isolation log of the kernel and the decision vector that decided (4.38)
    start = int(run.fdi.log_start[0])
    decided_s = None
    if start >= 0:
        log_s = start * dt
        ax_d.axvspan(
            log_s,
            log_s + ISOLATION_LOG_S,
            color="C1",
            alpha=0.12,
            lw=0,
            label=f"isolation log ({ISOLATION_LOG_S:g} s)",
        )
        log = np.ascontiguousarray(run.fdi.decision_log)
        shown = np.zeros(N_WHEELS, dtype=np.bool_)  # Table 4.1 alone, or the balances too
        if run.design is not None and run.design.momentum_isolation:
            steps = min(log.shape[0], run.case.simulation.n_steps - start) - 1
            shown = friction_shown(run.fdi.log_balance, run.case, steps)
        _, row = isolate_log(log, shown)
        if row >= 0:
            decided_s = (start + row) * dt
            ax_d.axvline(
                decided_s, color="C1", lw=2.0, alpha=0.8, label=f"deciding λ(k), {decided_s:.1f} s"
            )
    label = outcome["isolated_as"] if alarm else "no alarm"
    ax_d.set_title(f"isolated as: {label}", fontsize=9)
    if not fired_any:
        ax_d.text(0.5, 0.5, "no decision = 1", transform=ax_d.transAxes, ha="center")

    for ax in (ax_r, ax_g, ax_d):
        if run.fault.kind != "none":
            ax.axvline(run.fault.t_f_s, color="C3", lw=1.0, ls="-.")
        if alarm:
            ax.axvline(center, color="C1", lw=1.0)
        ax.tick_params(labelsize=8)
    # legend entries for the vertical markers, only for those drawn
    if run.fault.kind != "none":
        ax_g.plot([], [], color="C3", lw=1.0, ls="-.", label="fault t_f")
    if alarm:
        ax_g.plot([], [], color="C1", lw=1.0, label="first alarm")
    ax_r.legend(fontsize=8, loc="lower left", framealpha=0.9)
    ax_g.legend(fontsize=8, loc="upper left", framealpha=0.9)
    if start >= 0:
        ax_d.legend(fontsize=8, loc="upper left", framealpha=0.9)
    fault = run.fault
    what = "fault free" if fault.kind == "none" else f"{fault.kind}, t_f = {fault.t_f_s:g} s"
    fig.suptitle(f"GLR test (4.36)-(4.38) on residual {name}: {what}", fontsize=10)
    fig.tight_layout()
    return fig


def recovery_figure(plain: RunResult, recovered: RunResult) -> plt.Figure:
    """Pointing error and wheel speeds of a faulty run without and with recovery (issue 14).

    Parameters
    ----------
    plain : RunResult
        The run as it is, with traces.
    recovered : RunResult
        The same fault and seed with ``recovery=True``, with traces.

    Returns
    -------
    matplotlib.figure.Figure
        Top: the true pointing error's magnitude, arcsec (log scale). Bottom: the
        largest true wheel speed against the limit. The switch of the recovery (and the
        end of its unloading) marked, and its magnitude's refit (dotted).

    Raises
    ------
    ValueError
        For runs without traces.
    """
    runs = {"without recovery": plain, "with recovery": recovered}
    for name, run in runs.items():
        check_parameters({name: run}, {name: InstanceOf(RunResult, "an aocs RunResult")})
        if run.record_every <= 0:
            raise ValueError(f"the run {name} has no traces: simulate with record_every >= 1")
    fig, (ax_p, ax_w) = plt.subplots(2, 1, figsize=(9, 5.5), sharex=True)
    arcsec = np.pi / 180.0 / 3600.0
    for (name, run), color in zip(runs.items(), ("tab:red", "tab:blue"), strict=True):
        frame = run.to_frame()
        error = frame[[f"pointing_error_{a}_rad" for a in "xyz"]].to_numpy()
        ax_p.semilogy(frame.index, np.linalg.norm(error, axis=1) / arcsec, color=color, lw=0.8,
                      label=name)  # fmt: skip
        speeds = frame[[f"wheel{i}_speed_rad_s" for i in range(1, 5)]].abs().max(axis=1)
        ax_w.plot(frame.index, speeds, color=color, lw=0.8, label=name)
    limit = plain.case.wheels.speed_limit_rad_s
    ax_w.axhline(limit, color="k", ls="--", lw=0.8, label="speed limit")
    action = recovered.recovery
    if action is not None:
        dt = recovered.case.simulation.dt_s
        for ax in (ax_p, ax_w):
            ax.axvline(action.switch_step * dt, color="tab:green", lw=0.8)
            ax.axvspan(action.switch_step * dt, action.unloaded_step * dt, color="tab:green",
                       alpha=0.1)  # fmt: skip
        d = action.diagnosis
        title = f"recovery from {d.label} {d.kind.replace('_', ' ')} (m̂ = {d.magnitude:.3g}"
        if action.correction is not None:
            step, refined = action.correction
            for ax in (ax_p, ax_w):
                ax.axvline(step * dt, color="tab:green", ls=":", lw=0.8)
            title += f", refitted {refined.magnitude:.3g}"
        title += ")"
    else:
        title = "no thruster diagnosis: nothing recovered"
    ax_p.set_ylabel("pointing error, arcsec")
    ax_p.set_title(title)
    ax_p.legend(loc="upper left", fontsize=8)
    ax_w.set_ylabel("largest |ω_w|, rad/s")
    ax_w.set_xlabel("t, s")
    ax_w.legend(loc="upper left", fontsize=8)
    fig.tight_layout()
    return fig


def friction_sweep_figure(result: FrictionSweepResult) -> plt.Figure:
    """The friction sweep of one run and what it sized (issue 14).

    Parameters
    ----------
    result : FrictionSweepResult
        From :func:`aocs.recovery.simulate_friction_sweep`, with a sweep.

    Returns
    -------
    matplotlib.figure.Figure
        Left: the four true wheel speeds of the swept run, the sweep's start and switch
        marked. Right: m̂_c and m̂_v over their truth with ±2σ, from the window after the
        first alarm (passive) and from the sweep.

    Raises
    ------
    ValueError
        For a result without a sweep.
    """
    check_parameters(
        {"result": result},
        {"result": InstanceOf(FrictionSweepResult, "an aocs.recovery.FrictionSweepResult")},
    )
    if result.sweep is None or result.diagnosis is None:
        raise ValueError("the run was not isolated to a wheel's friction: nothing was swept")
    s, d, run = result.sweep, result.diagnosis, result.swept
    dt = run.case.simulation.dt_s
    fig, (ax_w, ax_m) = plt.subplots(
        1, 2, figsize=(10, 4), gridspec_kw={"width_ratios": [2.2, 1.0]}
    )
    t = run.t_s
    for i in range(4):
        ax_w.plot(t, run.traces.wheel_speed[:, i], lw=0.8, label=f"wheel {i + 1}")
    for step, name in ((s.start_step, "sweep starts"), (s.switch_step, "high speed")):
        ax_w.axvline(step * dt, color="k", ls=":", lw=0.8)
        ax_w.annotate(name, (step * dt, 0.97), xycoords=("data", "axes fraction"),
                      fontsize=8, ha="left", va="top")  # fmt: skip
    ax_w.axvline(run.fault.t_f_s, color="C3", ls="-.", lw=0.8)
    limit = run.case.wheels.speed_limit_rad_s
    for sign in (-1.0, 1.0):
        ax_w.axhline(sign * limit, color="k", ls="--", lw=0.8)
    ax_w.set_xlabel("t, s")
    ax_w.set_ylabel("ω_w, rad/s")
    ax_w.set_title(f"wheel {s.wheel} swept along the null space (t_f dash-dotted)", fontsize=9)
    ax_w.legend(fontsize=7, loc="center left")
    truth = {"m_c": run.fault.coulomb_magnitude, "m_v": run.fault.viscous_magnitude}
    found = {
        "passive": {"m_c": (d.magnitude, d.magnitude_sigma), "m_v": (d.viscous, d.viscous_sigma)},
        "sweep": {"m_c": (s.coulomb, s.coulomb_sigma), "m_v": (s.viscous, s.viscous_sigma)},
    }
    for j, (name, color) in enumerate((("passive", "tab:gray"), ("sweep", "tab:blue"))):
        for i, factor in enumerate(truth):
            value, sigma = found[name][factor]
            ax_m.errorbar(i + 0.15 * (2 * j - 1), value / truth[factor],
                          yerr=2.0 * sigma / truth[factor], fmt="o", color=color, capsize=3,
                          label=name if i == 0 else None)  # fmt: skip
    ax_m.axhline(1.0, color="k", lw=0.8)
    ax_m.set_xticks([0, 1], ["m̂_c / m_c", "m̂_v / m_v"])
    ax_m.set_ylabel("estimate / truth (±2σ)")
    ax_m.set_title(f"m_c = {truth['m_c']:.3g}, m_v = {truth['m_v']:.3g}", fontsize=9)
    ax_m.legend(fontsize=8)
    fig.tight_layout()
    return fig


def fdi_figures(fault_free: RunResult, faulty: RunResult) -> dict[str, plt.Figure]:
    """The module's report figures from two runs (Table 4.1, Figs. B.7-B.11, GLR).

    Parameters
    ----------
    fault_free : RunResult
        A fault-free run with traces (``record_every >= 1``), for Figs. B.7-B.11.
    faulty : RunResult
        A faulty run with traces at every step, for ``fdi_glr_explained``.

    Returns
    -------
    dict of str to matplotlib.figure.Figure
        ``table4_1_signature_matrix``, the five ``figB_*`` stems of
        :data:`CONSISTENCY_FIGURES` and ``fdi_glr_explained``.
    """
    frame = fault_free.to_frame()
    arm = fault_free.case.fdi.arm_after_s
    figs = {"table4_1_signature_matrix": signature_matrix_figure()}
    for group, (stem, *_rest) in CONSISTENCY_FIGURES.items():
        figs[stem] = consistency_figure(frame, group, arm)
    figs["fdi_glr_explained"] = glr_explained(faulty)
    return figs


def report_figures(case: StudyCase | None = None, seed: int = 4242) -> dict[str, plt.Figure]:
    """Report figures of chapter 4 and App. B.2, keyed by file stem.

    One fault-free run and one run of the thesis' leakage sample fault
    (``aocs.thesis.SAMPLE_FAULTS["leakage"]``, 5.3.2), both with the same seed, and the
    leak's run with recovery, the friction sample fault's run with the friction sweep
    (about 12 s in all).

    Parameters
    ----------
    case : StudyCase, optional
        The study case; the shipped one when omitted.
    seed : int, default 4242
        Seed of both runs.

    Returns
    -------
    dict of str to matplotlib.figure.Figure
        See :func:`fdi_figures`, ``structural_isolability``
        (:func:`aocs.plotting.structural.isolability_comparison_figure`) and
        ``fdi_recovery`` (:func:`recovery_figure`, issue 14) and
        ``fdi_friction_sweep`` (:func:`friction_sweep_figure`, the thesis' friction
        sample fault swept).
    """
    seed = check_parameters({"seed": seed}, {"seed": Integer(0)})["seed"]
    case = load_case() if case is None else case
    fault_free = simulate(seed=seed, case=case)
    faulty = simulate(SAMPLE_FAULTS["leakage"], seed=seed, case=case)
    figures = fdi_figures(fault_free, faulty)
    # what the model's structure allows beside what Table 4.1 isolates (issue 15)
    figures["structural_isolability"] = isolability_comparison_figure()
    recovered = simulate(SAMPLE_FAULTS["leakage"], seed=seed, case=case, recovery=True)
    figures["fdi_recovery"] = recovery_figure(faulty, recovered)
    swept = simulate_friction_sweep(SAMPLE_FAULTS["rw_friction"], seed=seed, case=case)
    figures["fdi_friction_sweep"] = friction_sweep_figure(swept)
    return figures
