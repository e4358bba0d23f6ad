"""Monte Carlo campaign figures (5.4.1): sampled parameters and influences on detection.

Every function returns a :class:`matplotlib.figure.Figure` with labelled, unit-carrying
axes; ``campaigns/mc.ipynb`` and ``python -m aocs.figures`` save them under ``figures/``.
"""

from __future__ import annotations

import matplotlib.pyplot as plt
import numpy as np
import pandas as pd

__all__ = ["FIGURE_NUMBERS", "sampled_parameters", "detection_influence"]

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


def sampled_parameters(rows: pd.DataFrame, kind: str) -> plt.Figure:
    """Histograms of a campaign's sampled fault parameters (Figs. 5.20, 5.23, ... 5.32).

    Parameters
    ----------
    rows : pandas.DataFrame
        Campaign rows (``aocs.campaign.run``) of one fault kind.
    kind : str
        The fault kind.

    Returns
    -------
    matplotlib.figure.Figure
        One panel each for t_f, the faulty component (if any) and each magnitude.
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
        else:
            ax.hist(values, bins=20, color="C0")
        ax.set_xlabel(label)
        ax.set_ylabel("runs [-]")
    fig.suptitle(f"{kind}: sampled parameters ({len(rows)} runs)")
    fig.tight_layout()
    return fig


def detection_influence(rows: pd.DataFrame, kind: str) -> plt.Figure:
    """Detection time against t_f and each magnitude, misses marked (Figs. 5.21 ... 5.33).

    Parameters
    ----------
    rows : pandas.DataFrame
        Campaign rows of one fault kind, with the outcome columns.
    kind : str
        The fault kind.

    Returns
    -------
    matplotlib.figure.Figure
        Detection time [s] (log scale) of detected runs, correctly and wrongly isolated
        in two colours; missed and falsely alarmed runs marked along the bottom.
    """
    panels = [("t_f_s", "fault time t_f [s]")] + _MAGNITUDES.get(kind, [])
    if kind not in ("loe", "none"):
        panels.append(("component", _component_label(kind)))
    fig, axes = plt.subplots(1, len(panels), figsize=(4 * len(panels), 3.4), squeeze=False)
    ok = rows["status"].eq("ok")
    detected = rows["detected"].fillna(False).astype(bool) & ok
    isolated = rows["equipment_isolated"].fillna(False).astype(bool)
    missed = rows["missed"].fillna(False).astype(bool) & ok
    false_alarm = rows["false_alarm"].fillna(False).astype(bool) & ok
    t_det = pd.to_numeric(rows["detection_time_s"], errors="coerce")
    floor = max(float(t_det[detected].min()) if detected.any() else 0.1, 1e-2) / 2
    for ax, (col, label) in zip(axes[0], panels, strict=True):
        x = pd.to_numeric(rows[col], errors="coerce")
        for mask, style, name in (
            (detected & isolated, dict(color="C0", marker="o"), "detected, isolated"),
            (detected & ~isolated, dict(color="C1", marker="s"), "detected, miss-isolated"),
        ):
            ax.scatter(x[mask], np.maximum(t_det[mask], floor), s=14, label=name, **style)
        for mask, style, name in (
            (missed, dict(color="C3", marker="x"), "missed"),
            (false_alarm, dict(color="k", marker="+"), "false alarm"),
        ):
            ax.scatter(x[mask], np.full(int(mask.sum()), floor), s=30, label=name, **style)
        ax.set_yscale("log")
        ax.set_xlabel(label)
        ax.set_ylabel("time to detection [s]")
    axes[0][0].legend(fontsize=7, loc="upper right")
    fig.suptitle(f"{kind}: influences on detection ({len(rows)} runs)")
    fig.tight_layout()
    return fig
