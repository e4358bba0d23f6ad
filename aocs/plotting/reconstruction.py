"""Figures of the reconstruction study: each value's effect on the distance to the thesis.

No thesis counterpart: :mod:`aocs.montecarlo.reconstruction` measures how far the study
case's results lie from the thesis' printed ones (Tables 5.4-5.5, the LOE miss boundary,
the alarm-free inertia ranges, App. B.1-B.2) when one reconstructed value moves to an
alternative the thesis' text allows.
"""

from __future__ import annotations

import matplotlib.pyplot as plt
import numpy as np
import pandas as pd
from matplotlib.colors import LogNorm
from matplotlib.figure import Figure

from aocs.montecarlo.reconstruction import (
    BASELINE,
    DECISIVE_CHI2,
    TERM_GROUPS,
    against_today,
    distances,
)

__all__ = ["distance_figure", "report_figures"]

_GROUP_LABELS = {
    "table_5_4": "Table 5.4",
    "table_5_5": "Table 5.5\n+ 5.4.2 ranges",
    "detection_time": "detection\ntimes",
    "loe_boundary": "LOE miss\nboundary",
    "validation": "App. B.1,\nB.2",
}


def distance_figure(terms: pd.DataFrame) -> Figure:
    """Each alternative's change of the distance to the thesis, and its distance per group.

    Parameters
    ----------
    terms : pandas.DataFrame
        :func:`aocs.montecarlo.reconstruction.study` output (every term of every
        alternative, today's included).

    Returns
    -------
    matplotlib.figure.Figure
        (a) Δχ² = today's sum of z² minus the alternative's, on their shared terms
        (right of 0: closer to the thesis; the dashed line is the decisive
        :data:`~aocs.montecarlo.reconstruction.DECISIVE_CHI2`), one row per alternative
        grouped by the reconstruction it varies; (b) the RMS z of each group of terms.
    """
    table = against_today(terms)
    dist = distances(terms)
    order = list(table.index)
    labels = [name for name in order]
    fig, (ax, bx) = plt.subplots(
        1,
        2,
        figsize=(12.5, 0.26 * len(order) + 2.2),
        gridspec_kw={"width_ratios": [1.4, 1.0]},
        sharey=True,
        layout="constrained",
    )
    y = np.arange(len(order))
    delta = table["delta_chi2"].to_numpy()
    params = table["parameter"].to_numpy()
    colours = {p: f"C{i % 10}" for i, p in enumerate(dict.fromkeys(params))}
    ax.barh(y, delta, color=[colours[p] for p in params], height=0.7)
    ax.axvline(0.0, color="k", lw=0.8)
    ax.axvline(DECISIVE_CHI2, color="k", ls="--", lw=0.8, label=f"decisive ({DECISIVE_CHI2})")
    ax.set_xscale("symlog", linthresh=10.0)
    ax.set_yticks(y, labels, fontsize=7)
    ax.invert_yaxis()
    ax.set_xlabel("Δχ² against the case the study varies (today; > 0: closer to the thesis)")
    ax.set_title("(a) change of the distance to the thesis", fontsize=10)
    ax.legend(loc="lower right", fontsize=8)
    cols = [f"distance_{g}" for g in TERM_GROUPS]
    values = dist.loc[order, cols].to_numpy(dtype=float)
    finite = values[np.isfinite(values) & (values > 0)]
    # one diverging alternative (RMS z in the hundreds) must not wash out the others
    norm = LogNorm(vmin=max(float(finite.min()), 0.1), vmax=float(finite.max()))
    image = bx.imshow(values, aspect="auto", cmap="viridis", norm=norm)
    bx.set_xticks(range(len(TERM_GROUPS)), [_GROUP_LABELS[g] for g in TERM_GROUPS], fontsize=7)
    today = dist.loc[BASELINE, cols].to_numpy(dtype=float)
    for i in range(values.shape[0]):
        for j in range(values.shape[1]):
            v = values[i, j]
            if np.isfinite(v):
                mark = "*" if v < today[j] - 0.05 else ""  # lower at the printed digits
                bx.text(j, i, f"{v:.1f}{mark}", ha="center", va="center", fontsize=6, color="w")
    bx.set_title(
        "(b) RMS z per group (today: "
        + ", ".join(f"{v:.1f}" for v in today)
        + "; *: lower by 0.05 or more)",
        fontsize=9,
    )
    fig.colorbar(image, ax=bx, label="RMS z (log scale)")
    return fig


def report_figures(terms: pd.DataFrame) -> dict[str, Figure]:
    """The reconstruction study's report figure, keyed by file stem.

    Parameters
    ----------
    terms : pandas.DataFrame
        :func:`aocs.montecarlo.reconstruction.study` output.

    Returns
    -------
    dict of str to Figure
        ``reconstruction_distance``.
    """
    return {"reconstruction_distance": distance_figure(terms)}
