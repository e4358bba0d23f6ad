"""Structural-analysis figures: the structural isolability beside Table 4.1's.

- :func:`isolability_comparison_figure` -- the equipment-level isolability matrix of the
  structural model (:func:`aocs.fdi.structural.equipment_isolability`) beside the one
  the fault signatures of Table 4.1 allow, the cells where they differ framed.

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

import matplotlib.pyplot as plt
import numpy as np
from matplotlib.axes import Axes
from matplotlib.colors import ListedColormap
from matplotlib.patches import Rectangle

from aocs._validate import InstanceOf, check_parameters
from aocs.fdi.structural import IsolabilityComparison, compare_with_table_4_1

__all__ = ["isolability_comparison_figure"]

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
