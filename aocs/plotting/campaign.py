"""Monte Carlo campaign figures (5.4.1): sampled parameters, influences on detection, ROC.

Every function returns a :class:`matplotlib.figure.Figure` with labelled, unit-carrying
axes; ``campaigns/mc.ipynb``, ``notebooks/monte_carlo.ipynb`` and ``python -m aocs.figures``
save them under ``figures/``. The ROC and threshold-sweep figures have no thesis
counterpart: they show what other thresholds Υ_i (4.37) would have given on the stored
campaign, from the per-residual GLR maxima of every run (:mod:`aocs.explore`).
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence

import matplotlib.pyplot as plt
import numpy as np
import pandas as pd
from matplotlib.axes import Axes
from matplotlib.ticker import FixedLocator, MaxNLocator

from aocs.fdi.calibration import Calibration, default_calibration
from aocs.fdi.redecide import GROUPS, group_thresholds
from aocs.model.case import StudyCase, load_case
from aocs.montecarlo.detectors import (
    DETECTOR_LABELS,
    all_operating_points,
    detector_comparison,
    detector_roc,
)
from aocs.montecarlo.thresholds import roc_auc, roc_curve, threshold_rates

__all__ = [
    "FIGURE_NUMBERS",
    "kind_figures",
    "sampled_parameters",
    "detection_influence",
    "roc_figure",
    "detector_roc_figure",
    "detector_delay_figure",
    "thruster_confusion_figure",
    "threshold_rates_figure",
    "report_figures",
]

#: Thesis figure numbers of the per-fault campaign figures: (parameters, influences).
FIGURE_NUMBERS = {
    "leakage": ("5_20", "5_21"),
    "loe": ("5_23", "5_24"),
    "stuck_closed": ("5_26", "5_27"),
    "stuck_open": ("5_28", "5_29"),
    "rw_friction": ("5_30", "5_31"),
    "rw_tachometer": ("5_32", "5_33"),
}

_MAGNITUDES = {
    "leakage": [("magnitude", "leak opening m [-]")],
    "loe": [("magnitude", "lost fraction m [-]")],
    "stuck_closed": [],
    "stuck_open": [],
    "rw_friction": [
        ("coulomb_magnitude", "Coulomb factor m_c [-]"),
        ("viscous_magnitude", "viscous factor m_v [-]"),
    ],
    "rw_tachometer": [("magnitude", "tachometer scale m [-]")],
}


def _component_label(kind: str) -> str:
    return "faulty wheel [-]" if kind.startswith("rw_") else "faulty thruster [-]"


def _component_axis(ax: Axes, kind: str, case: StudyCase | None) -> None:
    """Integer ticks at every thruster (1..12) or wheel (1..4) number on the x axis.

    The default locator puts ticks such as 2.5 and 7.5 on this discrete axis; the count is
    the study case's, so that a component never drawn in a small campaign still has its
    tick.
    """
    case = load_case() if case is None else case
    count = case.wheels.count if kind.startswith("rw_") else case.thrusters.count
    ax.xaxis.set_major_locator(FixedLocator(np.arange(1, count + 1)))
    ax.set_xlim(0.5, count + 0.5)


def sampled_parameters(
    rows: pd.DataFrame, kind: str, *, case: StudyCase | None = None
) -> plt.Figure:
    """Histograms of a campaign's sampled fault parameters (Figs. 5.20, 5.23, ... 5.32).

    Parameters
    ----------
    rows : pandas.DataFrame
        Campaign rows (``aocs.montecarlo.campaign.run``) of one fault kind.
    kind : str
        The fault kind.
    case : StudyCase, optional
        Gives the thruster and wheel counts of the component axis (:func:`aocs.load_case`
        when omitted).

    Returns
    -------
    matplotlib.figure.Figure
        One panel each for t_f, the faulty component (if any; one bar and one integer tick
        per component number) and each magnitude.
    """
    panels = [("t_f_s", "fault time t_f [s]")]
    if kind not in ("loe", "none"):
        panels.append(("component", _component_label(kind)))
    panels += _MAGNITUDES.get(kind, [])
    fig, axes = plt.subplots(1, len(panels), figsize=(4 * len(panels), 3.2), squeeze=False)
    for ax, (col, label) in zip(axes[0], panels, strict=True):
        values = pd.to_numeric(rows[col], errors="coerce").dropna().to_numpy(dtype=float)
        if col == "component":
            edges = np.arange(0.5, values.max() + 1.5) if values.size else 10
            ax.hist(values, bins=edges, rwidth=0.8, color="C0")
            _component_axis(ax, kind, case)
        else:
            ax.hist(values, bins=20, color="C0")
        ax.set_xlabel(label)
        ax.set_ylabel("runs [-]")
        ax.yaxis.set_major_locator(MaxNLocator(integer=True))  # counts: no 2.5 runs
    fig.suptitle(f"{kind}: sampled parameters ({len(rows)} runs)")
    fig.tight_layout()
    return fig


def detection_influence(
    rows: pd.DataFrame, kind: str, *, case: StudyCase | None = None
) -> plt.Figure:
    """Detection time against t_f and each magnitude, misses apart (Figs. 5.21 ... 5.33).

    Each panel is a pair of axes sharing x: on top the time to detection of the detected
    runs on a log scale, below it a separate strip with one row of missed runs and one of
    runs with a false alarm. A run without a detection time has no place on a time axis;
    drawn at its floor it would read as a fast detection.

    Parameters
    ----------
    rows : pandas.DataFrame
        Campaign rows of one fault kind, with the outcome columns.
    kind : str
        The fault kind.
    case : StudyCase, optional
        Gives the thruster and wheel counts of the component axis (:func:`aocs.load_case`
        when omitted).

    Returns
    -------
    matplotlib.figure.Figure
        Per sampled parameter (t_f, each magnitude, the faulty component if any) a column
        of two axes, ``fig.axes[2 k]`` the detection time [s] (log scale) of the detected
        runs, correctly and wrongly isolated in two colours, and ``fig.axes[2 k + 1]`` the
        strip of missed (y = 0) and falsely alarmed (y = 1) runs. One figure legend, with
        the count of each group, below the panels (outside every data area).
    """
    panels = [("t_f_s", "fault time t_f [s]")] + _MAGNITUDES.get(kind, [])
    if kind not in ("loe", "none"):
        panels.append(("component", _component_label(kind)))
    fig = plt.figure(figsize=(4 * len(panels), 4.4), layout="constrained")
    grid = fig.add_gridspec(2, len(panels), height_ratios=(4, 1))
    ok = rows["status"].eq("ok")
    detected = rows["detected"].fillna(False).astype(bool) & ok
    isolated = rows["equipment_isolated"].fillna(False).astype(bool)
    missed = rows["missed"].fillna(False).astype(bool) & ok
    false_alarm = rows["false_alarm"].fillna(False).astype(bool) & ok
    t_det = pd.to_numeric(rows["detection_time_s"], errors="coerce")
    # a detection at the fault instant (0 s) still needs a place on the log axis
    floor = max(float(t_det[detected].min()) if detected.any() else 0.1, 1e-2) / 2
    on_time_axis = (
        (detected & isolated, dict(color="C0", marker="o"), "detected, isolated"),
        (detected & ~isolated, dict(color="C1", marker="s"), "detected, miss-isolated"),
    )
    in_strip = (
        (missed, 0, dict(color="C3", marker="x"), "missed"),
        (false_alarm, 1, dict(color="k", marker="+"), "false alarm"),
    )
    for k, (col, label) in enumerate(panels):
        ax = fig.add_subplot(grid[0, k])
        strip = fig.add_subplot(grid[1, k], sharex=ax)
        x = pd.to_numeric(rows[col], errors="coerce")
        for mask, style, name in on_time_axis:
            ax.scatter(x[mask], np.maximum(t_det[mask], floor), s=14,
                       label=f"{name} ({int(mask.sum())})", **style)  # fmt: skip
        for mask, row, style, name in in_strip:
            strip.scatter(x[mask], np.full(int(mask.sum()), row), s=30,
                          label=f"{name} ({int(mask.sum())})", **style)  # fmt: skip
        ax.set_yscale("log")
        ax.set_ylabel("time to detection [s]")
        ax.tick_params(labelbottom=False)
        strip.set_ylim(-0.6, 1.6)
        strip.set_yticks([0, 1], ["missed", "false alarm"])
        strip.set_ylabel("no detection")
        strip.set_xlabel(label)
        if col == "component":
            _component_axis(strip, kind, case)
    handles, labels = [], []
    for a in fig.axes[:2]:
        h, lab = a.get_legend_handles_labels()
        handles += h
        labels += lab
    fig.legend(handles, labels, loc="outside lower center", ncol=4, fontsize=8)
    fig.suptitle(f"{kind}: influences on detection ({len(rows)} runs)")
    return fig


# --------------------------------------------------------------------------- thresholds

#: Line style and marker of each residual group in the ROC and sweep figures, so that the
#: groups stay apart in grey-scale print.
_GROUP_STYLE = {
    "attitude": dict(color="C0", linestyle="-", marker="o"),
    "rate": dict(color="C1", linestyle="--", marker="s"),
    "wheel_speed": dict(color="C2", linestyle="-.", marker="^"),
    "wheel_friction": dict(color="C3", linestyle=":", marker="D"),
}
_KIND_MARKERS = ("o", "s", "^", "v", "D", "P", "X")


def _operating_point(curve: pd.DataFrame, scale: float) -> tuple[float, float]:
    """(false-alarm rate, detection rate) of an ROC curve at the threshold scale ``scale``.

    The curve's rates count the statistics ``s >= c``; they are constant between the
    distinct values of ``s``, so the point at ``scale`` is the curve's row of the smallest
    listed scale that is still >= ``scale``.
    """
    at = curve[curve["scale"] >= scale].iloc[-1]
    return float(at["false_alarm_rate"]), float(at["detection_rate"])


def roc_figure(
    rows: pd.DataFrame,
    thresholds: np.ndarray,
    kinds: Sequence[str] | None = None,
    *,
    scales: Mapping[str, float] | None = None,
    title: str | None = None,
) -> plt.Figure:
    """ROC curve of each residual group over a campaign (no thesis figure; 5.2, 5.4.1).

    For each group of :data:`aocs.fdi.isolation.RESIDUAL_GROUPS` the curve of
    :func:`aocs.montecarlo.thresholds.roc_curve`: the group alone alarms when some of its GLR
    maxima
    reaches ``c Υ_i`` (4.37); false-alarm rate over the fault-free stretches against
    detection rate over the detectable faulty runs as the scale ``c`` falls. The legend
    gives the area under each curve (:func:`aocs.montecarlo.thresholds.roc_auc`, the Mann-Whitney
    probability that a faulty run's statistic exceeds a fault-free one's). Filled marks:
    the operating point of ``thresholds`` themselves (scale 1, the calibration of
    Table 5.2); open marks: the points of ``scales`` if given.

    Parameters
    ----------
    rows : pandas.DataFrame
        Campaign rows with the GLR maxima columns (:func:`aocs.montecarlo.campaign.load`).
    thresholds : ndarray, shape (17,)
        The reference thresholds Υ_i, e.g. ``default_calibration(case).thresholds``.
    kinds : sequence of str, optional
        Fault kinds whose runs count for the detection rate (all faulty kinds if omitted).
    scales : Mapping of str to float, optional
        A current scale per group (groups left out: 1) to mark as well, e.g. the
        threshold explorer's sliders.
    title : str, optional
        Figure title.

    Returns
    -------
    matplotlib.figure.Figure
        One axes: "false-alarm rate [-]" against "detection rate [-]", one line per group
        (label ``"<group> (AUC 0.9821)"``), the chance diagonal.
    """
    kinds = None if kinds is None else tuple(kinds)
    fig, ax = plt.subplots(figsize=(5.6, 5.0))
    ax.plot([0, 1], [0, 1], color="0.6", linewidth=0.8, linestyle="-", label="chance")
    for group in GROUPS:
        curve = roc_curve(rows, group, thresholds, kinds)
        style = _GROUP_STYLE[group]
        auc = roc_auc(curve)
        ax.plot(
            curve["false_alarm_rate"],
            curve["detection_rate"],
            color=style["color"],
            linestyle=style["linestyle"],
            linewidth=1.4,
            label=f"{group} (AUC {auc:.4f})",
            gid=f"roc_{group}",
        )
        fa, det = _operating_point(curve, 1.0)
        ax.plot(fa, det, linestyle="none", marker=style["marker"], markersize=7,
                color=style["color"], markeredgecolor="k", gid=f"calibrated_{group}")  # fmt: skip
        if scales is not None:
            fa, det = _operating_point(curve, float(scales.get(group, 1.0)))
            ax.plot(fa, det, linestyle="none", marker=style["marker"], markersize=10,
                    markerfacecolor="none", markeredgecolor=style["color"],
                    markeredgewidth=1.8, gid=f"current_{group}")  # fmt: skip
    # legend proxies for the two kinds of marks
    ax.plot([], [], linestyle="none", marker="o", color="0.4", markeredgecolor="k",
            label="calibrated Υ (scale 1)")  # fmt: skip
    if scales is not None:
        ax.plot([], [], linestyle="none", marker="o", markerfacecolor="none",
                markeredgecolor="0.2", markeredgewidth=1.8, label="current scales")  # fmt: skip
    ax.set_xlim(-0.02, 1.02)
    ax.set_ylim(-0.02, 1.02)
    ax.set_aspect("equal")
    ax.set_xlabel("false-alarm rate [-]")
    ax.set_ylabel("detection rate [-]")
    ax.grid(True, linewidth=0.4, alpha=0.5)
    ax.legend(fontsize=8, loc="lower right")
    ax.set_title(title or "ROC of each residual group", fontsize=10)
    fig.tight_layout()
    return fig


_RATE_PANELS = (
    ("detection_pct", "detection rate [%]"),
    ("false_alarm_pct", "false-alarm rate [%]"),
    ("equipment_isolation_pct", "equipment isolation rate [%]"),
)


def threshold_rates_figure(
    rows: pd.DataFrame,
    base_thresholds: np.ndarray,
    group: str,
    scales: Sequence[float],
) -> plt.Figure:
    """Detection, false-alarm and isolation rates against one group's threshold scale.

    No thesis figure: the indices of Tables 5.4/5.5 (3.2.2) that the stored campaign would
    have given with the thresholds of ``group`` scaled by each of ``scales`` and the others
    at ``base_thresholds`` (:func:`aocs.montecarlo.thresholds.threshold_rates`, with its caveats:
    the
    isolation is approximated, see :func:`aocs.montecarlo.thresholds.rethreshold_rows`). One
    line per fault kind and a thick line for the ``average`` row; the false-alarm panel
    also shows the fault-free case ``none``.

    Parameters
    ----------
    rows : pandas.DataFrame
        Campaign rows with the GLR maxima columns.
    base_thresholds : ndarray, shape (17,)
        The thresholds Υ_i at scale 1 (Table 5.2).
    group : str
        One of :data:`aocs.fdi.redecide.GROUPS`.
    scales : sequence of float
        Scale factors (> 0) of the group's thresholds, the x axis.

    Returns
    -------
    matplotlib.figure.Figure
        Three panels (detection, false alarm, equipment isolation, in %) against
        "threshold scale of <group> [-]"; lines labelled by kind and ``average``.

    Raises
    ------
    ValueError
        For an unknown group, an empty ``scales`` or a scale that is not > 0.
    """
    x = np.asarray(scales, dtype=float).ravel()
    if x.size == 0:
        raise ValueError("scales must hold at least one scale factor")
    tables = [threshold_rates(rows, group_thresholds(base_thresholds, {group: s})) for s in x]
    cases = list(tables[0].index)
    fig, axes = plt.subplots(1, 3, figsize=(13, 3.8), sharex=True)
    for ax, (column, label) in zip(axes, _RATE_PANELS, strict=True):
        for i, case in enumerate(cases):
            if case == "none" and column != "false_alarm_pct":
                continue
            y = np.array([float(t.loc[case, column]) for t in tables])
            if case == "average":
                ax.plot(x, y, color="k", linewidth=2.4, label="average", gid="average")
            else:
                ax.plot(x, y, linewidth=1.0, marker=_KIND_MARKERS[i % len(_KIND_MARKERS)],
                        markersize=4, color=f"C{i}", label=case, gid=case)  # fmt: skip
        ax.axvline(1.0, color="0.5", linewidth=0.8, linestyle="--")
        ax.set_xlabel(f"threshold scale of {group} [-]")
        ax.set_ylabel(label)
        ax.set_ylim(-3, 103)
        ax.grid(True, linewidth=0.4, alpha=0.5)
    axes[1].legend(fontsize=8, loc="best")
    fig.suptitle(f"rates of the stored campaign against the {group} thresholds (Υ × scale)")
    fig.tight_layout()
    return fig


def kind_figures(
    rows: pd.DataFrame, *, suffix: str = "", case: StudyCase | None = None
) -> dict[str, plt.Figure]:
    """Figs. 5.20-5.33 of every fault kind in a campaign: sampled parameters, detection.

    Parameters
    ----------
    rows : pandas.DataFrame
        Campaign rows (:func:`aocs.montecarlo.campaign.load`), one or more kinds.
    suffix : str, default ""
        Appended to each stem, e.g. ``"_uncertain"``.
    case : StudyCase, optional
        The study case (its fault ranges label the axes); the shipped one when omitted.

    Returns
    -------
    dict of str to matplotlib.figure.Figure
        ``fig5_20_leakage_parameters``, ``fig5_21_leakage_detection``, ... for the kinds
        present, in :data:`FIGURE_NUMBERS` order.
    """
    case = load_case() if case is None else case
    kinds = set(rows["kind"].astype(str))
    figures: dict[str, plt.Figure] = {}
    for kind, (n_params, n_influence) in FIGURE_NUMBERS.items():
        if kind not in kinds:
            continue
        of_kind = rows[rows["kind"] == kind]
        figures[f"fig{n_params}_{kind}_parameters{suffix}"] = sampled_parameters(
            of_kind, kind, case=case
        )
        figures[f"fig{n_influence}_{kind}_detection{suffix}"] = detection_influence(
            of_kind, kind, case=case
        )
    return figures


_DETECTOR_STYLE = {
    "glr": dict(color="C0", linestyle="-", marker="o"),
    "cusum": dict(color="C1", linestyle="--", marker="s"),
    "group_glr": dict(color="C2", linestyle="-.", marker="^"),
}


def detector_roc_figure(
    campaigns: Mapping[str, tuple[pd.DataFrame, Calibration]],
    false_alarm_rate: float = 0.02,
    kinds: Sequence[str] | None = None,
) -> plt.Figure:
    """ROC of each residual group for each detector, one row of panels per campaign.

    For every campaign (rows and the calibration that made them) and residual group, the
    exact ROC curve of each detector of :data:`aocs.fdi.outcome.DETECTORS`
    (:func:`aocs.montecarlo.detectors.detector_roc`), the legend giving its area, and a
    mark at its operating point of :func:`aocs.montecarlo.detectors.detector_comparison`
    (the lowest kept threshold scale with at most ``false_alarm_rate`` false alarms). No
    thesis counterpart (issue 15).

    Parameters
    ----------
    campaigns : Mapping of str to (pandas.DataFrame, Calibration)
        Title -> (campaign rows, their calibration with calibrated detectors).
    false_alarm_rate : float, default 0.02
        The false-alarm rate of the marked operating points.
    kinds : sequence of str, optional
        Fault kinds whose runs count for detection (all faulty kinds if omitted).

    Returns
    -------
    matplotlib.figure.Figure
        ``len(campaigns)`` × 4 axes, "false-alarm rate [-]" against "detection rate [-]";
        line gids ``roc_<detector>_<group>``.
    """
    kinds = None if kinds is None else tuple(kinds)
    n = len(campaigns)
    fig, axes = plt.subplots(
        n, len(GROUPS), figsize=(3.1 * len(GROUPS), 3.0 * n), squeeze=False, sharex=True,
        sharey=True,
    )  # fmt: skip
    for r, (title, (rows, cal)) in enumerate(campaigns.items()):
        table = detector_comparison(rows, cal, false_alarm_rate, kinds)
        for c, group in enumerate(GROUPS):
            ax = axes[r, c]
            ax.plot([0, 1], [0, 1], color="0.7", linewidth=0.7)
            for detector, style in _DETECTOR_STYLE.items():
                curve = detector_roc(rows, detector, group, cal, kinds)
                ax.plot(curve["false_alarm_rate"], curve["detection_rate"], color=style["color"],
                        linestyle=style["linestyle"], linewidth=1.3,
                        label=f"{DETECTOR_LABELS[detector]} ({roc_auc(curve):.3f})",
                        gid=f"roc_{detector}_{group}")  # fmt: skip
                point = table[table["group"].eq(group) & table["detector"].eq(detector)].iloc[0]
                if np.isfinite(point["detection_rate"]):
                    ax.plot(point["false_alarm_rate"], point["detection_rate"], linestyle="none",
                            marker=style["marker"], color=style["color"],
                            markeredgecolor="k", markersize=6)  # fmt: skip
            ax.set_title(f"{group}\n{title}", fontsize=8)
            ax.grid(True, linewidth=0.4, alpha=0.5)
            ax.legend(fontsize=6, loc="lower right", title="detector (AUC)", title_fontsize=6)
            if r == n - 1:
                ax.set_xlabel("false-alarm rate [-]")
            if c == 0:
                ax.set_ylabel("detection rate [-]")
    ax.set_xlim(-0.02, 1.02)
    ax.set_ylim(-0.02, 1.02)
    fig.suptitle(
        f"Detectors on the same runs; marks: at most {false_alarm_rate:.0%} false alarms",
        fontsize=10,
    )
    fig.tight_layout()
    return fig


def detector_delay_figure(campaigns: Mapping[str, pd.DataFrame]) -> plt.Figure:
    """Mean detection delay against false alarms, per group and detector (issue 15).

    The delay side of the detectors' comparison: for every campaign and residual group,
    each detector's operating points at the kept threshold scales
    (:func:`aocs.montecarlo.detectors.all_operating_points`: false alarms over the fault-free
    stretches, mean delay of the detected runs, both exact at those scales), joined in
    the order of the scales. No thesis counterpart.

    Parameters
    ----------
    campaigns : Mapping of str to pandas.DataFrame
        Title -> campaign rows.

    Returns
    -------
    matplotlib.figure.Figure
        ``len(campaigns)`` × 4 axes, "false-alarm rate [-]" against "mean detection delay
        [s]" (log); line gids ``delay_<detector>_<group>``.
    """
    n = len(campaigns)
    fig, axes = plt.subplots(
        n, len(GROUPS), figsize=(3.1 * len(GROUPS), 2.8 * n), squeeze=False, sharex=True,
    )  # fmt: skip
    for r, (title, rows) in enumerate(campaigns.items()):
        table = all_operating_points(rows)
        for c, group in enumerate(GROUPS):
            ax = axes[r, c]
            for detector, style in _DETECTOR_STYLE.items():
                points = table[table["group"].eq(group) & table["detector"].eq(detector)]
                ok = points[np.isfinite(points["mean_delay_s"]) & (points["mean_delay_s"] > 0)]
                ax.plot(ok["false_alarm_rate"], ok["mean_delay_s"], color=style["color"],
                        linestyle=style["linestyle"], marker=style["marker"], markersize=3,
                        linewidth=1.2, label=DETECTOR_LABELS[detector],
                        gid=f"delay_{detector}_{group}")  # fmt: skip
            ax.set_yscale("log")
            ax.set_title(f"{group}\n{title}", fontsize=8)
            ax.grid(True, linewidth=0.4, alpha=0.5)
            if r == 0 and c == 0:
                ax.legend(fontsize=6)
            if r == n - 1:
                ax.set_xlabel("false-alarm rate [-]")
            if c == 0:
                ax.set_ylabel("mean detection delay [s]")
    fig.suptitle("Detection delay against false alarms at the kept threshold scales", fontsize=10)
    fig.tight_layout()
    return fig


def thruster_confusion_figure(panels: Mapping[str, pd.DataFrame]) -> plt.Figure:
    """Which thruster the diagnosis named, against the faulty one (issue 14; no thesis figure).

    One panel per campaign: the share of each true label's detected, thruster-isolated
    runs (rows: ``thruster<i>``, ``thrusters`` for a loss of effectiveness of all) that the
    hypothesis bank named as each label (columns), in %, with the row's run count; the
    diagonal is a correct diagnosis.

    Parameters
    ----------
    panels : Mapping of str to pandas.DataFrame
        Panel title -> :func:`aocs.montecarlo.thruster_diagnosis.thruster_confusion`.

    Returns
    -------
    matplotlib.figure.Figure
        One axes per panel, each with one image (``ax.images[0]``, shares in %).

    Raises
    ------
    ValueError
        For an empty mapping or a panel that is not a DataFrame.
    """
    if not isinstance(panels, Mapping) or not panels:
        raise ValueError("panels must be a non-empty mapping of title to confusion counts")
    for title, conf in panels.items():
        if not isinstance(conf, pd.DataFrame):
            raise ValueError(f"panels[{title!r}] must be a pandas DataFrame, got {type(conf)}")
    fig, axes = plt.subplots(1, len(panels), figsize=(6.2 * len(panels), 5.6), squeeze=False)
    for ax, (title, conf) in zip(axes[0], panels.items(), strict=True):
        if conf.empty:
            ax.text(0.5, 0.5, "no diagnosed run", ha="center", va="center")
            ax.set_title(title, fontsize=9)
            ax.set_axis_off()
            continue
        counts = conf.to_numpy(dtype=float)
        n = counts.sum(axis=1)
        share = np.divide(
            100.0 * counts, n[:, None], out=np.zeros_like(counts), where=n[:, None] > 0
        )
        ax.imshow(share, cmap="Blues", vmin=0.0, vmax=100.0, aspect="auto")
        for i in range(share.shape[0]):
            for j in range(share.shape[1]):
                if counts[i, j] > 0:
                    ax.text(j, i, f"{share[i, j]:.0f}", ha="center", va="center", fontsize=6,
                            color="white" if share[i, j] > 60 else "black")  # fmt: skip
        ax.set_xticks(range(share.shape[1]))
        ax.set_xticklabels([str(c).replace("thruster", "T") for c in conf.columns],
                           rotation=90, fontsize=7)  # fmt: skip
        ax.set_yticks(range(share.shape[0]))
        ax.set_yticklabels(
            [
                f"{str(r).replace('thruster', 'T')} (n={int(k)})"
                for r, k in zip(conf.index, n, strict=True)
            ],
            fontsize=7,
        )
        ax.set_xlabel("diagnosed as [-]")
        ax.set_ylabel("faulty thruster [-]")
        correct = sum(conf.loc[r, r] for r in conf.index if r in conf.columns)
        ax.set_title(f"{title}: {correct}/{int(n.sum())} named right, % of row", fontsize=9)
    fig.tight_layout()
    return fig


def report_figures(
    rows_nominal: pd.DataFrame,
    rows_uncertain: pd.DataFrame | None = None,
    thresholds: np.ndarray | None = None,
    design: str = "thesis",
) -> dict[str, plt.Figure]:
    """The report figures of 5.4.1 from the stored campaign(s).

    Figs. 5.20-5.33 (sampled parameters, influences on detection) of every fault kind
    present in ``rows_nominal``, under the stems ``campaigns/mc.ipynb`` saves them with,
    and the ROC figure of the residual groups (:func:`roc_figure`) of each campaign given.

    Parameters
    ----------
    rows_nominal : pandas.DataFrame
        Rows of the campaign without uncertainties (:func:`aocs.montecarlo.campaign.load`).
    rows_uncertain : pandas.DataFrame, optional
        Rows of the campaign with uncertainties; adds its ROC figure.
    thresholds : ndarray, shape (17,), optional
        Reference thresholds of the ROC figures; the study case's calibrated ones
        (``aocs.fdi.calibration.default_calibration``) when omitted.
    design : str, default "thesis"
        The FDI design that made the rows, named in the ROC titles.

    Returns
    -------
    dict of str to matplotlib.figure.Figure
        ``fig5_20_leakage_parameters``, ``fig5_21_leakage_detection``, ... (per kind, in
        :data:`FIGURE_NUMBERS` order), ``roc_residual_groups`` and, with
        ``rows_uncertain``, ``roc_residual_groups_uncertainty``.
    """
    case = load_case()
    if thresholds is None:
        thresholds = default_calibration(case).thresholds
    figures = kind_figures(rows_nominal, case=case)
    figures["roc_residual_groups"] = roc_figure(
        rows_nominal,
        thresholds,
        title=f"ROC of each residual group, without uncertainties ({design} FDI design)",
    )
    if rows_uncertain is not None:
        figures["roc_residual_groups_uncertainty"] = roc_figure(
            rows_uncertain,
            thresholds,
            title=f"ROC of each residual group, with uncertainties ({design} FDI design)",
        )
    return figures
