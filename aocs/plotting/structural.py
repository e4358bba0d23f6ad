"""Structural-analysis figures: the structural isolability beside Table 4.1's.

- :func:`isolability_comparison_figure` -- the equipment-level isolability matrix of the
  structural model (:func:`aocs.fdi.structural.equipment_isolability`) beside the one
  the fault signatures of Table 4.1 allow, the cells where they differ framed.
- :func:`measured_isolation_figure` -- the structural matrix beside what campaigns
  measured (:func:`aocs.montecarlo.metrics.isolation_confusion`), the confusions the
  structure would have allowed to avoid framed.

The analysis itself is :mod:`aocs.fdi.structural`; this module only draws it.

Examples
--------
>>> from aocs.fdi.structural import compare_with_table_4_1
>>> from aocs.plotting.structural import isolability_comparison_figure
>>> comparison = compare_with_table_4_1()
>>> len(comparison.differences)  # a friction fault from its wheel's tachometer fault
4
>>> fig = isolability_comparison_figure(comparison)
>>> len(fig.axes)
2
"""

from __future__ import annotations

from collections.abc import Mapping

import matplotlib.pyplot as plt
import numpy as np
import pandas as pd
from matplotlib.axes import Axes
from matplotlib.colors import ListedColormap
from matplotlib.patches import Rectangle

from aocs._validate import InstanceOf, check_parameters
from aocs.fdi.isolation import LABELS
from aocs.fdi.structural import (
    IsolabilityComparison,
    compare_with_table_4_1,
    equipment_isolability,
)

__all__ = ["isolability_comparison_figure", "measured_isolation_figure"]

_CAUSALITY_WORDS = {"mixed": "mixed", "int": "integral", "der": "derivative"}


def _draw_matrix(ax: Axes, values: np.ndarray, labels: list[str], title: str) -> None:
    """One isolability matrix: grey X where the row fault is isolable from the column's."""
    n = len(labels)
    ax.imshow(
        values.astype(int),
        cmap=ListedColormap(["white", "0.7"]),
        vmin=0,
        vmax=1,
        interpolation="nearest",
    )
    for r in range(n):
        for c in range(n):
            ax.text(c, r, "X" if values[r, c] else "–", ha="center", va="center", fontsize=8)
    ax.set_xticks(range(n), labels, rotation=45, ha="right")
    ax.set_yticks(range(n), labels)
    ax.tick_params(labelsize=8)
    ax.set_xticks(np.arange(n + 1) - 0.5, minor=True)
    ax.set_yticks(np.arange(n + 1) - 0.5, minor=True)
    ax.grid(which="minor", color="0.85", lw=0.5)
    ax.tick_params(which="minor", length=0)
    ax.set_xlabel("isolable from this fault (column) [-]")
    ax.set_title(title, fontsize=9)


def isolability_comparison_figure(comparison: IsolabilityComparison | None = None) -> plt.Figure:
    """The structural isolability matrix beside Table 4.1's, at the equipment level.

    Left the structural model's (:func:`aocs.fdi.structural.equipment_isolability`),
    right the one Table 4.1's signatures allow
    (:func:`aocs.fdi.structural.table_4_1_isolability`), both over the nine faults of
    Table 4.1. An ``X`` on a grey cell: the row fault is isolable from the column fault
    (single fault; the diagonal is never). The cells where the two differ are framed in
    red on both.

    Parameters
    ----------
    comparison : IsolabilityComparison, optional
        :func:`aocs.fdi.structural.compare_with_table_4_1`; its defaults (grouped
        thrusters, mixed causality, no exoneration) when omitted.

    Returns
    -------
    matplotlib.figure.Figure
        Two axes, each with the image of its matrix (``ax.images[0]``), one text per cell
        and one red :class:`~matplotlib.patches.Rectangle` per differing cell.
    """
    comp = check_parameters(
        {"comparison": comparison},
        {"comparison": [None, InstanceOf(IsolabilityComparison, "an IsolabilityComparison")]},
    )["comparison"]
    comp = compare_with_table_4_1() if comp is None else comp
    labels = [str(c) for c in comp.structural.columns]
    s = comp.structural.loc[labels, labels].to_numpy(dtype=bool)
    t = comp.table_4_1.loc[labels, labels].to_numpy(dtype=bool)
    n = len(labels)
    fig, axes = plt.subplots(1, 2, figsize=(2.4 + 0.95 * n, 1.6 + 0.42 * n), sharey=True)
    causality = _CAUSALITY_WORDS.get(comp.causality, comp.causality)
    _draw_matrix(
        axes[0],
        s,
        labels,
        f"structural model ({comp.thrusters} thrusters, {causality} causality)",
    )
    rule = "with exoneration (4.38)" if comp.exoneration else "no exoneration"
    _draw_matrix(axes[1], t, labels, f"Table 4.1 signatures ({rule})")
    axes[0].set_ylabel("fault (row) [-]")
    for r, c in zip(*np.nonzero(s != t), strict=True):
        for ax in axes:
            ax.add_patch(
                Rectangle((c - 0.5, r - 0.5), 1, 1, fill=False, edgecolor="tab:red", lw=1.6)
            )
    n_diff = int((s != t).sum())
    fig.suptitle(
        f"Single-fault isolability: X = row fault isolable from column fault "
        f"({n_diff} cells differ, framed)",
        fontsize=10,
    )
    fig.tight_layout()
    return fig


def measured_isolation_figure(
    measured: Mapping[str, pd.DataFrame], structural: pd.DataFrame | None = None
) -> plt.Figure:
    """The structural isolability beside what campaigns measured, at the equipment level.

    Left the structural matrix (:func:`aocs.fdi.structural.equipment_isolability`, grey
    X: the row fault isolable from the column fault); then one panel per campaign: the
    share of the row fault's detected runs isolated as the column label
    (:func:`aocs.montecarlo.metrics.isolation_confusion`), in %, with the row's run count.
    A red frame marks a confusion (row fault isolated as another fault) that the
    structure would allow to avoid; a confusion the structure cannot avoid would be
    framed in black (there is none in the study case's structure with mixed causality).

    Parameters
    ----------
    measured : mapping of str to pandas.DataFrame
        Panel title -> confusion counts (index true labels, columns
        :data:`aocs.fdi.isolation.LABELS`), at least one.
    structural : pandas.DataFrame, optional
        The structural matrix; ``equipment_isolability()`` (grouped thrusters, mixed
        causality) when omitted.

    Returns
    -------
    matplotlib.figure.Figure
        ``1 + len(measured)`` axes; the measured ones carry one image each
        (``ax.images[0]``, shares in %) and one Rectangle per framed cell.

    Raises
    ------
    ValueError
        For an empty ``measured``, a panel that is not a DataFrame, or labels outside
        :data:`aocs.fdi.isolation.LABELS`.
    """
    if not isinstance(measured, Mapping) or not measured:
        raise ValueError("measured must be a non-empty mapping of panel title to confusion counts")
    for title, conf in measured.items():
        if not isinstance(conf, pd.DataFrame):
            raise ValueError(f"measured[{title!r}] must be a pandas DataFrame, got {type(conf)}")
        bad = sorted(set(map(str, conf.index)) - set(LABELS)) + sorted(
            set(map(str, conf.columns)) - set(LABELS)
        )
        if bad:
            raise ValueError(f"measured[{title!r}]: labels must be of {list(LABELS)}, got {bad}")
    struct = equipment_isolability() if structural is None else structural
    rows = [str(c) for c in struct.index]
    cols = list(LABELS)
    n_panels = 1 + len(measured)
    fig, axes = plt.subplots(
        1, n_panels, figsize=(3.2 + 4.6 * n_panels, 5.6), sharey=False, squeeze=False
    )
    axes = axes[0]
    s = struct.loc[rows, rows].to_numpy(dtype=bool)
    _draw_matrix(axes[0], s, rows, "structural model (grouped thrusters, mixed causality)")
    axes[0].set_ylabel("fault (row) [-]")
    for ax, (title, conf) in zip(axes[1:], measured.items(), strict=True):
        counts = conf.reindex(index=rows, columns=cols, fill_value=0).to_numpy(dtype=float)
        n = counts.sum(axis=1)
        share = np.divide(
            100.0 * counts, n[:, None], out=np.zeros_like(counts), where=n[:, None] > 0
        )
        ax.imshow(share, cmap="Greys", vmin=0, vmax=100, interpolation="nearest", aspect="auto")
        for r in range(len(rows)):
            for c in range(len(cols)):
                if counts[r, c] > 0:
                    colour = "white" if share[r, c] > 60 else "black"
                    # under 1 %: one decimal, so that a rare confusion does not read as 0
                    text = f"{share[r, c]:.0f}" if share[r, c] >= 1.0 else f"{share[r, c]:.1f}"
                    ax.text(c, r, text, ha="center", va="center", fontsize=7, color=colour)
                wrong = cols[c] != rows[r] and counts[r, c] > 0
                if wrong:
                    avoidable = cols[c] == "unknown" or bool(struct.loc[rows[r], cols[c]])
                    ax.add_patch(
                        Rectangle(
                            (c - 0.5, r - 0.5), 1, 1, fill=False,
                            edgecolor="tab:red" if avoidable else "black", lw=1.4,
                        )
                    )  # fmt: skip
        ax.set_xticks(range(len(cols)), cols, rotation=45, ha="right")
        ax.set_yticks(
            range(len(rows)), [f"{lab} ({int(k)})" for lab, k in zip(rows, n, strict=True)]
        )
        ax.tick_params(labelsize=8)
        ax.set_xlabel("isolated as [-]")
        ax.set_title(title, fontsize=9)
    fig.suptitle(
        "Structural isolability (X) beside the campaigns' isolation: % of the row fault's "
        "detected runs (run count) isolated as the column; red frame: a confusion the "
        "structure allows to avoid",
        fontsize=9,
    )
    fig.tight_layout()
    return fig
