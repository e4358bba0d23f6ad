"""Figures of the campaign with uncertainties (thesis 5.4.2 and Appendix C.3).

- :func:`uncertainty_histograms` -- Fig. 5.34, the drawn uncertainties;
- :func:`uncertainty_correlation` -- Fig. 5.35, correlation of every uncertainty (and
  geometric-mean group) with every performance index, all runs;
- :func:`uncertainty_correlation_per_fault` -- Fig. C.4, the same per fault kind;
- :func:`inertia_uncertainty_fault_free` -- Fig. 5.36, fault-free runs' inertia errors;
- :func:`inertia_pairs_false_alarm` -- Fig. 5.37, inertia errors of pairs of axes against
  false alarm, with the alarm-free ranges beside the thesis';
- :func:`inertia_false_alarm_distributions` -- Fig. 5.38, inertia-error densities of runs
  with and without a false alarm.

Each of them takes campaign rows (:func:`aocs.montecarlo.campaign.load` with ``uncertain=True``)
and returns a :class:`matplotlib.figure.Figure`; :func:`report_figures` returns all six by
file stem, :func:`correlation_heatmap` draws one table on given axes and
:func:`aocs.figures.save_figures` writes figures to a folder. Degenerate data are drawn,
not refused: an undefined correlation (a constant index, e.g. ``false_alarm`` when every run raised
one) is a grey hatched blank cell listed in a note, a coefficient from fewer than
:data:`aocs.montecarlo.analysis.MIN_CORRELATION_RUNS` runs is a plain grey cell (not
coloured: from so few runs even uncorrelated data give a large |r|), an empty group is
said in the panel.
Inertia errors are drawn in percent of the nominal J(i,i), misalignments in degrees
(the units of the thesis' Table 5.3).
"""

from __future__ import annotations

import math
import textwrap
from collections.abc import Sequence

import matplotlib.pyplot as plt
import numpy as np
import pandas as pd
from matplotlib.axes import Axes
from matplotlib.colors import ListedColormap
from matplotlib.figure import Figure
from matplotlib.patches import Rectangle
from scipy import stats

from aocs.model.case import load_case
from aocs.montecarlo import analysis
from aocs.montecarlo.analysis import (
    BINARY_INDEX_COLUMNS,
    INDEX_COLUMNS,
    INERTIA_COLUMNS,
    MIN_CORRELATION_RUNS,
    THRUSTER_COLUMNS,
    WHEEL_COLUMNS,
)
from aocs.thesis import ALARM_FREE_RANGES as THESIS_ALARM_FREE_RANGES

__all__ = [
    "INDEX_LABELS",
    "UNCERTAINTY_LABELS",
    "correlation_heatmap",
    "inertia_false_alarm_distributions",
    "inertia_pairs_false_alarm",
    "inertia_uncertainty_fault_free",
    "report_figures",
    "uncertainty_correlation",
    "uncertainty_correlation_per_fault",
    "uncertainty_histograms",
]

_DEG = 180.0 / math.pi
_PCT = 100.0
_AXES = "xyz"
_FONT = 8  # smallest font of the figures (print)

#: Row labels of the correlation heat maps (Figs. 5.35, C.4), by table row.
UNCERTAINTY_LABELS: dict[str, str] = {
    **{f"inertia_{a}_rel_error": rf"$\delta J_{{{a}{a}}}$" for a in _AXES},
    **{f"str{i}_misalignment_rad": f"STR{i} ε" for i in (1, 2)},
    "rmu_misalignment_rad": "RMU ε",
    **{f"wheel{i}_misalignment_rad": f"RW{i} ε" for i in range(1, 5)},
    **{f"thruster{i}_misalignment_rad": f"THR{i} ε" for i in range(1, 13)},
    "inertia_gm": r"$\mu_g\,|\delta J|$",
    "wheel_gm": r"$\mu_g\,|\varepsilon_{RW}|$",
    "thruster_gm": r"$\mu_g\,|\varepsilon_{THR}|$",
    "str_gm": r"$\mu_g\,|\varepsilon_{STR}|$",
}

#: Column labels of the correlation heat maps, by performance index.
INDEX_LABELS: dict[str, str] = {
    "detected": "detected",
    "false_alarm": "false alarm",
    "missed": "missed",
    "equipment_isolated": "equip. isolated",
    "fault_type_isolated": "fault-type isol.",
    "detection_time_s": "detection time",
}

_NO_ALARM = dict(color="tab:green", marker="o", linestyle="-", label="no false alarm")
_ALARM = dict(color="tab:red", marker="x", linestyle="--", label="false alarm")


def _ok(rows: pd.DataFrame) -> pd.DataFrame:
    return rows[rows["status"] == "ok"] if "status" in rows.columns else rows


def _flags(series: pd.Series) -> np.ndarray:
    """0/1/nan float array of a nullable boolean column."""
    return series.astype("Float64").to_numpy(dtype=float, na_value=np.nan)


def _values(rows: pd.DataFrame, columns: Sequence[str], scale: float) -> np.ndarray:
    """Finite values of the columns, pooled, times ``scale``."""
    present = [c for c in columns if c in rows.columns]
    if not present or rows.empty:
        return np.array([])
    v = rows[present].apply(pd.to_numeric, errors="coerce").to_numpy(dtype=float).ravel()
    return v[np.isfinite(v)] * scale


def _say(ax: Axes, text: str) -> None:
    """Write a notice (empty or degenerate data) in the middle of a panel."""
    ax.text(
        0.5,
        0.5,
        text,
        transform=ax.transAxes,
        ha="center",
        va="center",
        fontsize=_FONT + 1,
        wrap=True,
        bbox=dict(boxstyle="round", facecolor="white", edgecolor="0.6"),
    )


# --------------------------------------------------------------------------- Fig. 5.34


def _histogram_panels(case) -> list[tuple[str, list[str], float, str, float]]:
    """(title, columns, scale, x label, expected sigma in plotted units) per panel."""
    spec = case.uncertainty
    panels = [
        (
            f"inertia {a}",
            [f"inertia_{a}_rel_error"],
            _PCT,
            rf"$\delta J_{{{a}{a}}} / J_{{{a}{a}}}$ [%]",
            spec.inertia_rel_sigma * _PCT,
        )
        for a in _AXES
    ]
    panels += [
        (
            f"star tracker {i}",
            [f"str{i}_misalignment_rad"],
            _DEG,
            f"STR{i} misalignment ε [deg]",
            spec.star_tracker_misalignment_deg,
        )
        for i in (1, 2)
    ]
    panels += [
        ("rate unit", ["rmu_misalignment_rad"], _DEG, "RMU misalignment ε [deg]",
         spec.rmu_misalignment_deg),
        ("reaction wheels 1-4 (pooled)", WHEEL_COLUMNS, _DEG, "RW misalignment ε [deg]",
         spec.wheel_misalignment_deg),
        ("thrusters 1-12 (pooled)", THRUSTER_COLUMNS, _DEG, "thruster misalignment ε [deg]",
         spec.thruster_misalignment_deg),
    ]  # fmt: skip
    return panels


def uncertainty_histograms(rows: pd.DataFrame, *, bins: int = 20, case=None) -> Figure:
    """Histograms of the drawn uncertainties, with the normal law they are drawn from.

    Thesis Fig. 5.34 (3.1.5, Table 5.3): the relative errors of the three principal
    inertias J(i,i) and the misalignment angles of the star trackers, the rate unit, the
    wheels (4 pooled) and the thrusters (12 pooled), each over the finished runs; the
    dashed curve is the expected count ``N bin_width pdf(x; 0, σ)`` of the study case's σ,
    to check that the draws "follow a normal distribution around the nominal values".

    Parameters
    ----------
    rows : pandas.DataFrame
        Campaign rows with the columns of :data:`aocs.montecarlo.analysis.UNCERTAINTY_COLUMNS`.
    bins : int, default 20
        Bins per histogram.
    case : aocs.StudyCase, optional
        Source of the σ of the expected curves; the shipped study case when omitted.

    Returns
    -------
    matplotlib.figure.Figure
        2 x 4 panels; x in [%] (inertia) or [deg] (misalignments), y "draws [-]".
    """
    if case is None:
        case = load_case()
    ok = _ok(rows)
    panels = _histogram_panels(case)
    fig, axes = plt.subplots(2, 4, figsize=(13, 6), layout="constrained")
    for ax, (title, cols, scale, xlabel, sigma) in zip(axes.flat, panels, strict=True):
        v = _values(ok, cols, scale)
        ax.set_xlabel(xlabel)
        ax.set_ylabel("draws [-]")
        if v.size == 0:
            ax.set_title(title, fontsize=_FONT + 1)
            _say(ax, "no draws")
            continue
        counts, edges, _ = ax.hist(v, bins=bins, color="C0", alpha=0.75, label="drawn")
        width = float(np.mean(np.diff(edges)))
        x = np.linspace(min(edges[0], -3 * sigma), max(edges[-1], 3 * sigma), 200)
        ax.plot(x, v.size * width * stats.norm.pdf(x, 0.0, sigma), "k--", label="N(0, σ)")
        ax.set_title(
            f"{title}: {v.size} draws\nstd {np.std(v, ddof=1) if v.size > 1 else np.nan:.3g}"
            f" (σ = {sigma:.3g})",
            fontsize=_FONT + 1,
        )
    axes.flat[0].legend(fontsize=_FONT)
    fig.suptitle(f"Drawn uncertainties ({len(ok)} runs)")
    return fig


# --------------------------------------------------------------------------- Figs. 5.35, C.4


_FEW_RUNS_GREY = "0.72"


def _correlation_counts(rows: pd.DataFrame) -> pd.DataFrame:
    """Runs behind each coefficient of :func:`aocs.montecarlo.analysis.uncertainty_correlations`.

    The pairs it correlates: finished runs with the index defined and the uncertainty
    finite; for the detection time only the detected runs. Same layout as the table.
    """
    ok = _ok(rows)
    unc = analysis._uncertainty_table(ok)
    finite = np.isfinite(unc.to_numpy(dtype=float))
    out = pd.DataFrame(0, index=unc.columns, columns=INDEX_COLUMNS, dtype=int)
    for index in INDEX_COLUMNS:
        if index not in ok.columns:
            continue
        used = np.isfinite(_flags(ok[index]))
        if index == "detection_time_s":
            used &= _flags(ok["detected"]) == 1.0 if "detected" in ok.columns else False
        out[index] = (finite & used[:, None]).sum(axis=0)
    return out


def _index_tick(rows: pd.DataFrame, index: str) -> str:
    """Column label with the runs behind it: n, and how many are 1 for a 0/1 index."""
    n, v = analysis._index_support(rows, index)
    label = INDEX_LABELS[index]
    if index in BINARY_INDEX_COLUMNS:
        return f"{label}\nn={n}, {int(v.sum())} yes" if n else f"{label}\nn/a"
    return f"{label} [s]\nn={n} det."


def _symmetric_limit(tables: Sequence[pd.DataFrame]) -> float:
    """Colour limit: the largest |r| rounded up to 0.05 (at least 0.05, at most 1).

    Pass the tables with the cells that are not coloured (too few runs) set to nan, so that
    their noise does not stretch the scale.
    """
    m = max((float(np.nanmax(np.abs(t.to_numpy()))) for t in tables if t.notna().any().any()),
            default=0.0)  # fmt: skip
    return float(min(1.0, max(0.05, math.ceil(m / 0.05 - 1e-9) * 0.05)))


def correlation_heatmap(
    table: pd.DataFrame,
    ax: Axes,
    *,
    vmax: float = 1.0,
    column_labels: Sequence[str] | None = None,
    row_labels: bool = True,
    annotate: bool = True,
    counts: pd.DataFrame | None = None,
    min_runs: int = MIN_CORRELATION_RUNS,
) -> Axes:
    """Draw one correlation table as an annotated heat map (Figs. 5.35, C.4).

    Parameters
    ----------
    table : pandas.DataFrame
        Rows: uncertainties; columns: performance indices (the layout of
        :func:`aocs.montecarlo.analysis.uncertainty_correlations`); nan cells are undefined.
    ax : matplotlib.axes.Axes
        Where to draw. The QuadMesh (``ax.collections[0]``) holds the table's values,
        row-major, nan cells and cells from fewer than ``min_runs`` runs masked; those
        are drawn plain grey by a second QuadMesh (gid ``"few_runs"``, unmasked at
        exactly them), with their n written in them.
    vmax : float, default 1.0
        Colour limits ``[-vmax, vmax]`` (diverging map centred at 0).
    column_labels : sequence of str, optional
        Tick labels of the columns; default :data:`INDEX_LABELS`.
    row_labels : bool, default True
        Show the row tick labels (:data:`UNCERTAINTY_LABELS`).
    annotate : bool, default True
        Write each coefficient in its cell (so that the figure reads without colour).
    counts : pandas.DataFrame, optional
        Runs behind each coefficient, the table's layout; none masked when omitted.
    min_runs : int, default :data:`MIN_CORRELATION_RUNS`
        Fewest runs behind a coloured coefficient.

    Returns
    -------
    matplotlib.axes.Axes
        ``ax``.
    """
    data = table.to_numpy(dtype=float)
    n = None if counts is None else counts.reindex_like(table).to_numpy(dtype=float)
    few = np.zeros(data.shape, bool) if n is None else np.isfinite(data) & (n < min_runs)
    if column_labels is None:
        column_labels = [INDEX_LABELS.get(c, c) for c in table.columns]
    n_rows, n_cols = data.shape
    # a plain pcolormesh (seaborn's heatmap redraws the whole figure per call, which makes
    # the grid of Fig. C.4 quadratic in its panels)
    mesh = ax.pcolormesh(
        np.ma.masked_where(few | ~np.isfinite(data), data),
        cmap="RdBu_r",
        vmin=-vmax,
        vmax=vmax,
        edgecolors="0.85",
        linewidth=0.3,
    )
    if few.any():
        ax.pcolormesh(
            np.ma.masked_where(~few, np.zeros(data.shape)),
            cmap=ListedColormap([_FEW_RUNS_GREY]),
            edgecolors="0.85",
            linewidth=0.3,
            gid="few_runs",
        )
    ax.set_xlim(0, n_cols)
    ax.set_ylim(n_rows, 0)  # matrix order: first row on top
    ax.set_xticks(np.arange(n_cols) + 0.5, list(column_labels), rotation=90)
    if row_labels:
        labels = [UNCERTAINTY_LABELS.get(r, r) for r in table.index]
        ax.set_yticks(np.arange(n_rows) + 0.5, labels)
    else:
        ax.set_yticks([])
    for spine in ax.spines.values():
        spine.set_visible(False)
    if annotate:
        for (i, j), v in np.ndenumerate(data):
            if few[i, j]:
                ax.text(j + 0.5, i + 0.5, f"n={n[i, j]:.0f}", ha="center", va="center",
                        fontsize=_FONT - 1, color="0.25")  # fmt: skip
                continue
            if not np.isfinite(v):
                continue
            r, g, b, _ = mesh.cmap(mesh.norm(v))
            dark = 0.2126 * r + 0.7152 * g + 0.0722 * b < 0.408  # light text on dark cells
            ax.text(j + 0.5, i + 0.5, f"{v:.2f}", ha="center", va="center",
                    fontsize=_FONT, color="w" if dark else "k")  # fmt: skip
    # undefined cells: grey hatched, distinct from a white r = 0 cell
    ax.patch.set_facecolor("0.92")
    ax.patch.set_hatch("///")
    ax.patch.set_edgecolor("0.6")
    ax.tick_params(axis="both", labelsize=_FONT, length=0)
    ax.set_xlabel("performance index [-]")
    ax.set_ylabel("uncertainty [-]" if row_labels else "")
    return ax


_BLANK_NOTE = (
    "Point-biserial r for the 0/1 indices, Pearson r for the detection time (correctly "
    "detected runs). Grey hatched cell: r undefined (fewer than 3 runs, or the index or "
    "the uncertainty constant over the runs). Plain grey cell: r from fewer than "
    f"n = {MIN_CORRELATION_RUNS} runs (n written in the cell), not coloured: below "
    f"{MIN_CORRELATION_RUNS} runs uncorrelated data give |r| > 0.5 with more than 5 % "
    "probability."
)


def _reasons_text(rows: pd.DataFrame) -> str:
    reasons = analysis.undefined_correlation_reasons(rows)
    return "; ".join(f"{INDEX_LABELS[k]}: {v}" for k, v in reasons.items())


def uncertainty_correlation(rows: pd.DataFrame) -> Figure:
    """Correlation of every uncertainty with every performance index, all runs (Fig. 5.35).

    Thesis 5.4.2, Fig. 5.35 (global results, every fault kind and the fault-free runs):
    :func:`aocs.montecarlo.analysis.uncertainty_correlations` -- point-biserial r for the 0/1
    indices,
    Pearson r (Matlab ``corrcoef``) for the time to detection over correctly detected runs;
    rows are the signed inertia errors, the misalignment magnitudes and the geometric
    means of the groups. Each column label gives the runs behind it; indices without any
    defined coefficient are listed below the map with the reason.

    Parameters
    ----------
    rows : pandas.DataFrame
        Campaign rows of the campaign with uncertainties.

    Returns
    -------
    matplotlib.figure.Figure
        One heat map (26 x 6, values in ``axes[0].collections[0]``) and its colour bar.
    """
    table = analysis.uncertainty_correlations(rows)
    counts = _correlation_counts(rows)
    vmax = _symmetric_limit([table.where(counts >= MIN_CORRELATION_RUNS)])
    ok = _ok(rows)
    fig, ax = plt.subplots(figsize=(7.5, 11), layout="constrained")
    correlation_heatmap(
        table,
        ax,
        vmax=vmax,
        column_labels=[_index_tick(ok, c) for c in table.columns],
        counts=counts,
    )
    fig.colorbar(ax.collections[0], ax=ax, shrink=0.5, label="correlation coefficient r [-]")
    ax.set_title(f"Uncertainty correlations, all kinds ({len(ok)} runs)")
    reasons = _reasons_text(ok)
    note = _BLANK_NOTE + (f"\nUndefined -- {reasons}." if reasons else "")
    fig.supxlabel(note, fontsize=_FONT, wrap=True, ha="center")
    return fig


def uncertainty_correlation_per_fault(
    rows: pd.DataFrame, kinds: Sequence[str] | None = None, *, ncols: int = 4
) -> Figure:
    """The correlation heat map of Fig. 5.35 for each fault kind (Fig. C.4).

    Thesis Appendix C.3, Fig. C.4 (150 runs per kind): one
    :func:`aocs.montecarlo.analysis.uncertainty_correlations` table per kind, on a shared colour
    scale; the last panel lists, per kind, the indices without any defined coefficient.

    Parameters
    ----------
    rows : pandas.DataFrame
        Campaign rows with a ``kind`` column.
    kinds : sequence of str, optional
        Kinds to draw, in order; default those present, in :data:`aocs.FAULT_KINDS` order
        (the fault-free case included: only its false-alarm column can be defined).
    ncols : int, default 4
        Heat maps per row of the grid.

    Returns
    -------
    matplotlib.figure.Figure
        One heat map per kind (``fig.axes[:len(kinds)]``), then the note panel, which
        holds the shared colour bar as an inset.
    """
    tables = analysis.uncertainty_correlations_per_kind(rows, kinds)
    kinds = list(tables)
    n_panels = len(kinds) + 1  # + the note
    nrows = max(1, math.ceil(n_panels / ncols))
    fig, axes = plt.subplots(
        nrows, ncols, figsize=(4.2 * ncols, 8.8 * nrows), layout="constrained", squeeze=False
    )
    flat = list(axes.flat)
    counts = {k: _correlation_counts(rows[rows["kind"] == k]) for k in kinds}
    vmax = _symmetric_limit([tables[k].where(counts[k] >= MIN_CORRELATION_RUNS) for k in kinds])
    notes = []
    for i, kind in enumerate(kinds):
        ax = flat[i]
        of_kind = _ok(rows[rows["kind"] == kind])
        correlation_heatmap(
            tables[kind],
            ax,
            vmax=vmax,
            column_labels=[_index_tick(of_kind, c) for c in INDEX_COLUMNS],
            row_labels=i % ncols == 0,
            counts=counts[kind],
        )
        ax.set_title(f"{kind} ({len(of_kind)} runs)", fontsize=_FONT + 2)
        reasons = _reasons_text(of_kind)
        if reasons:
            notes.append(f"{kind} -- {reasons}")
    note_ax = flat[len(kinds)]
    note_ax.axis("off")
    paragraphs = [_BLANK_NOTE, "Undefined columns:", *(notes or ["none"])]
    # wrapped by hand: matplotlib's wrap= wraps at the figure's edge, not the panel's
    text = "\n".join(textwrap.fill(p, 62, subsequent_indent="  ") for p in paragraphs)
    note_ax.text(0.0, 1.0, text, va="top", ha="left", fontsize=_FONT)
    for ax in flat[n_panels:]:
        fig.delaxes(ax)
    if kinds:
        # the shared colour bar sits in the note panel, under the note
        cax = note_ax.inset_axes((0.05, 0.06, 0.9, 0.025))
        cbar = fig.colorbar(
            flat[0].collections[0],
            cax=cax,
            orientation="horizontal",
            label="correlation coefficient r [-]",
        )
        cbar.set_ticks(np.linspace(-vmax, vmax, 5))
    fig.suptitle("Uncertainty correlations per fault kind", fontsize=_FONT + 4)
    return fig


# --------------------------------------------------------------------------- Figs. 5.36-5.38


def _fault_free(rows: pd.DataFrame) -> tuple[pd.DataFrame, np.ndarray]:
    """Fault-free finished runs with a defined false-alarm flag, and the flags (0/1)."""
    sub = _ok(rows[rows["kind"] == "none"])
    fa = _flags(sub["false_alarm"])
    keep = np.isfinite(fa)
    return sub[keep], fa[keep]


def _inertia_pct(rows: pd.DataFrame) -> np.ndarray:
    """Inertia errors in percent, shape (n, 3)."""
    return rows[INERTIA_COLUMNS].to_numpy(dtype=float) * _PCT


_AXIS_STYLE = {
    "x": dict(marker="o", color="C0"),
    "y": dict(marker="s", color="C1"),
    "z": dict(marker="^", color="C2"),
}


def inertia_uncertainty_fault_free(rows: pd.DataFrame, *, limit_pct: float = 9.0) -> Figure:
    """Inertia errors of the fault-free runs without and with a false alarm (Fig. 5.36).

    Thesis 5.4.2, Fig. 5.36 (a) fault-free runs without a false alarm, (b) with one: the
    three relative errors of J(i,i) of each run ("in groups of 3"), with the thesis' +-9 %
    lines (no alarm-free run beyond them; most alarmed runs have one axis beyond).

    Parameters
    ----------
    rows : pandas.DataFrame
        Campaign rows (only ``kind == "none"``, ``status == "ok"`` are drawn).
    limit_pct : float, default 9.0
        The dotted reference lines, +- this many percent.

    Returns
    -------
    matplotlib.figure.Figure
        Two panels, x "fault-free run index [-]", y "inertia error δJ/J [%]"; one
        scatter per axis (x, y, z) per panel.
    """
    sub, fa = _fault_free(rows)
    fig, axes = plt.subplots(1, 2, figsize=(11, 4), sharex=True, sharey=True, layout="constrained")
    run_index = sub["run_index"].to_numpy() if "run_index" in sub.columns else np.arange(len(sub))
    e = _inertia_pct(sub)
    for ax, flag, title in (
        (axes[0], 0.0, "(a) no false alarm"),
        (axes[1], 1.0, "(b) false alarm"),
    ):
        mask = fa == flag
        for j, a in enumerate(_AXES):
            ax.scatter(run_index[mask], e[mask, j], s=16, label=f"{a} axis", **_AXIS_STYLE[a])
        for sign in (-1, 1):
            ax.axhline(sign * limit_pct, color="k", linestyle=":", linewidth=1)
        ax.set_title(f"{title}: {int(mask.sum())} of {len(sub)} fault-free runs")
        ax.set_xlabel("fault-free run index [-]")
        if not mask.any():
            _say(ax, f"no fault-free run {'without' if flag == 0 else 'with'} a false alarm")
    axes[0].set_ylabel("inertia error δJ/J [%]")
    if len(sub) == 0:
        axes[0].set_ylim(-15, 15)
    # one legend for both panels (the scatters exist, if empty, in each panel)
    handles, labels = axes[0].get_legend_handles_labels()
    fig.legend(handles, labels, loc="outside right center", fontsize=_FONT)
    fig.suptitle(f"Fault-free runs' inertia errors (dotted: ±{limit_pct:g} %)")
    return fig


def inertia_pairs_false_alarm(rows: pd.DataFrame) -> Figure:
    """Inertia errors of pairs of axes against false alarm, alarm-free ranges (Fig. 5.37).

    Thesis 5.4.2, Fig. 5.37 (a) x-y, (b) x-z, (c) y-z: the fault-free runs' relative
    inertia errors of two axes against each other, without (circles) and with (crosses)
    a false alarm. The solid box is the alarm-free range found here
    (:func:`aocs.montecarlo.analysis.alarm_free_ranges`: the extent of the alarm-free runs), the
    dashed box the thesis' [-7 %, 7 %] (x), [-10 %, 7 %] (y), [-7 %, 10 %] (z).

    Parameters
    ----------
    rows : pandas.DataFrame
        Campaign rows (fault-free runs are used).

    Returns
    -------
    matplotlib.figure.Figure
        Three panels with axes "δJ_ii/J_ii [%]"; per panel the no-alarm scatter
        (``collections[0]``) and the alarm scatter (``collections[1]``); one figure
        legend below the panels.
    """
    sub, fa = _fault_free(rows)
    e = _inertia_pct(sub)
    ranges = analysis.alarm_free_ranges(rows)
    fig, axes = plt.subplots(1, 3, figsize=(13, 4.6), layout="constrained")
    empty = int(ranges["no_alarm_count"].iloc[0]) == 0
    lim = max(15.0, float(np.nanmax(np.abs(e))) * 1.05 if e.size else 0.0)
    for ax, (i, j), tag in zip(axes, ((0, 1), (0, 2), (1, 2)), "abc", strict=True):
        ai, aj = _AXES[i], _AXES[j]
        for flag, style in ((0.0, _NO_ALARM), (1.0, _ALARM)):
            m = fa == flag
            ax.scatter(
                e[m, i],
                e[m, j],
                s=18,
                marker=style["marker"],
                color=style["color"],
                label=f"{style['label']} ({int(m.sum())})",
            )
        tlo_i, thi_i = THESIS_ALARM_FREE_RANGES[ai]
        tlo_j, thi_j = THESIS_ALARM_FREE_RANGES[aj]
        ax.add_patch(
            Rectangle(
                (tlo_i * _PCT, tlo_j * _PCT),
                (thi_i - tlo_i) * _PCT,
                (thi_j - tlo_j) * _PCT,
                fill=False,
                edgecolor="k",
                linestyle="--",
                label="thesis' alarm-free range",
            )
        )
        if not empty:
            lo_i, hi_i = ranges.loc[ai, ["no_alarm_min", "no_alarm_max"]] * _PCT
            lo_j, hi_j = ranges.loc[aj, ["no_alarm_min", "no_alarm_max"]] * _PCT
            ax.add_patch(
                Rectangle(
                    (lo_i, lo_j),
                    hi_i - lo_i,
                    hi_j - lo_j,
                    fill=False,
                    edgecolor="tab:green",
                    linewidth=1.5,
                    label="alarm-free range (here)",
                )
            )
        else:
            ax.text(
                0.02,
                0.02,
                "no fault-free run without a false alarm:\nalarm-free range empty",
                transform=ax.transAxes,
                fontsize=_FONT,
                va="bottom",
                bbox=dict(boxstyle="round", facecolor="white", edgecolor="0.6"),
            )
        ax.set_xlim(-lim, lim)
        ax.set_ylim(-lim, lim)
        ax.set_aspect("equal")
        ax.axhline(0, color="0.8", linewidth=0.5, zorder=0)
        ax.axvline(0, color="0.8", linewidth=0.5, zorder=0)
        ax.set_xlabel(rf"$\delta J_{{{ai}{ai}}} / J_{{{ai}{ai}}}$ [%]")
        ax.set_ylabel(rf"$\delta J_{{{aj}{aj}}} / J_{{{aj}{aj}}}$ [%]")
        ax.set_title(f"({tag}) {ai} vs {aj}")
    # below the panels: inside, the legend hid the runs of large δJ in panel (a)
    handles, labels = axes[0].get_legend_handles_labels()
    fig.legend(handles, labels, fontsize=_FONT, loc="outside lower center", ncol=len(labels))
    fig.suptitle(f"Inertia errors and false alarm, fault-free runs ({len(sub)})")
    return fig


def inertia_false_alarm_distributions(rows: pd.DataFrame, *, bins: int = 15) -> Figure:
    """Inertia-error densities of fault-free runs without / with a false alarm (Fig. 5.38).

    Thesis 5.4.2, Fig. 5.38 (a-c, one per axis): the probability density of the relative
    error of J(i,i) over the fault-free runs without a false alarm (green, solid) and with
    one (red, dashed). Each group is drawn as a density histogram on shared bins
    (``density=True``: it integrates to 1) and, with at least 3 distinct values, a
    Gaussian KDE (:class:`scipy.stats.gaussian_kde`, Scott's bandwidth); the legend gives
    each group's size, mean and standard deviation (thesis: about 0 and 4 % without, a
    larger spread, about 7 %, with false alarm).

    Parameters
    ----------
    rows : pandas.DataFrame
        Campaign rows (fault-free runs are used).
    bins : int, default 15
        Bins of the histograms (shared by both groups of an axis).

    Returns
    -------
    matplotlib.figure.Figure
        Three panels, x "δJ_ii/J_ii [%]", y "probability density [1/%]"; per panel one
        StepPatch per non-empty group (no alarm first) and its KDE line.
    """
    sub, fa = _fault_free(rows)
    e = _inertia_pct(sub)
    fig, axes = plt.subplots(1, 3, figsize=(13, 4), layout="constrained")
    for j, (ax, a) in enumerate(zip(axes, _AXES, strict=True)):
        col = e[:, j]
        finite = np.isfinite(col)
        edges = np.histogram_bin_edges(col[finite], bins=bins) if finite.any() else None
        missing = []
        for flag, style in ((0.0, _NO_ALARM), (1.0, _ALARM)):
            v = col[(fa == flag) & finite]
            if v.size == 0:
                missing.append("without" if flag == 0.0 else "with")
                continue
            density, _ = np.histogram(v, bins=edges, density=True)
            std = float(np.std(v, ddof=1)) if v.size > 1 else math.nan
            label = f"{style['label']}: n={v.size}, mean {v.mean():.1f} %, std {std:.1f} %"
            ax.stairs(
                density,
                edges,
                color=style["color"],
                linestyle=style["linestyle"],
                linewidth=1.5,
                label=label,
            )
            if np.unique(v).size >= 3:
                x = np.linspace(edges[0] - 2, edges[-1] + 2, 300)
                ax.plot(x, stats.gaussian_kde(v)(x), color=style["color"],
                        linestyle=style["linestyle"], linewidth=1, alpha=0.8)  # fmt: skip
        ax.set_xlabel(rf"$\delta J_{{{a}{a}}} / J_{{{a}{a}}}$ [%]")
        ax.set_ylabel("probability density [1/%]")
        title = f"({'abc'[j]}) {a} axis"
        if missing:  # in the title, where it hides no curve
            title += f"\nno fault-free run {' or '.join(missing)} a false alarm"
        ax.set_title(title, fontsize=_FONT + 2)
        if ax.get_legend_handles_labels()[0]:
            ax.legend(fontsize=_FONT, loc="upper left")
    fig.suptitle(f"Inertia-error distributions and false alarm, fault-free runs ({len(sub)})")
    return fig


# --------------------------------------------------------------------------- report


def report_figures(rows: pd.DataFrame) -> dict[str, Figure]:
    """The report figures of 5.4.2 and App. C.3 from the campaign with uncertainties.

    Parameters
    ----------
    rows : pandas.DataFrame
        Rows of the campaign with uncertainties (``aocs.montecarlo.campaign.load(out_dir,
        seed=2019,
        uncertain=True)``).

    Returns
    -------
    dict of matplotlib.figure.Figure
        Keyed by file stem: ``fig5_34_uncertainty_histograms``,
        ``fig5_35_uncertainty_correlation``, ``figC_4_uncertainty_correlation_per_fault``,
        ``fig5_36_inertia_uncertainty_fault_free``, ``fig5_37_inertia_pairs_false_alarm``,
        ``fig5_38_inertia_false_alarm_distributions``.
    """
    return {
        "fig5_34_uncertainty_histograms": uncertainty_histograms(rows),
        "fig5_35_uncertainty_correlation": uncertainty_correlation(rows),
        "figC_4_uncertainty_correlation_per_fault": uncertainty_correlation_per_fault(rows),
        "fig5_36_inertia_uncertainty_fault_free": inertia_uncertainty_fault_free(rows),
        "fig5_37_inertia_pairs_false_alarm": inertia_pairs_false_alarm(rows),
        "fig5_38_inertia_false_alarm_distributions": inertia_false_alarm_distributions(rows),
    }
