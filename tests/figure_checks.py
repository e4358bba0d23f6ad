"""Checks on drawn matplotlib figures shared by the figure tests."""

from __future__ import annotations

import numpy as np


def display_points(fig) -> np.ndarray:
    """Display coordinates (n, 2) of every scatter point and line marker of the figure."""
    pts = [np.empty((0, 2))]
    for ax in fig.axes:
        for c in ax.collections:
            if len(c.get_offsets()):
                pts.append(c.get_offset_transform().transform(np.asarray(c.get_offsets())))
        for line in ax.get_lines():
            if line.get_marker() not in (None, "None", "", " "):
                pts.append(line.get_transform().transform(np.asarray(line.get_xydata())))
    return np.vstack(pts)


def legends(fig) -> list:
    """The figure's legends and its axes' legends."""
    return [*fig.legends, *(ax.get_legend() for ax in fig.axes if ax.get_legend())]


def assert_legends_hide_no_point(fig, points: np.ndarray | None = None) -> None:
    """No point lies inside a legend's box and no legend box overlaps an axes (drawn fig)."""
    fig.canvas.draw()
    points = display_points(fig) if points is None else points
    for legend in legends(fig):
        box = legend.get_window_extent()
        inside = (points[:, 0] >= box.x0) & (points[:, 0] <= box.x1)
        inside &= (points[:, 1] >= box.y0) & (points[:, 1] <= box.y1)
        assert not inside.any(), f"{int(inside.sum())} points under the legend"
        assert not any(box.overlaps(ax.get_window_extent()) for ax in fig.axes)
