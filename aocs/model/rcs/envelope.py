"""The RCS torque envelope (5.2, Figs. 5.4-5.5).

The envelope of the cycle-mean torques the command algorithm of
:mod:`aocs.model.rcs.allocation` can deliver: :func:`torque_envelope` (pure torque per
axis) and :func:`torque_polygons` (exact polygons per body plane).
"""

from __future__ import annotations

import itertools

import numpy as np
import pandas as pd
from scipy.optimize import linprog
from scipy.spatial import ConvexHull

from aocs.model.case import Thrusters
from aocs.model.rcs.allocation import thrust_matrix

__all__ = ["torque_envelope", "TORQUE_PLANES", "torque_polygons"]

_AXES = ("X", "Y", "Z")

#: The body planes of Fig. 5.5 as (name, horizontal axis, vertical axis, third axis).
TORQUE_PLANES = (("x-y", 0, 1, 2), ("x-z", 0, 2, 1), ("z-y", 2, 1, 0))


def torque_envelope(thrusters: Thrusters) -> pd.DataFrame:
    """Largest pure torque per body axis the RCS can deliver as a cycle mean (5.1.3).

    For each axis and sign, the LP ``max ±T_j`` subject to zero net force, zero torque on
    the other two axes and ``0 <= t_i <= cycle_s`` (HiGHS); the value is the cycle mean.

    Parameters
    ----------
    thrusters : Thrusters
        Thruster set.

    Returns
    -------
    pandas.DataFrame
        Index ``X, Y, Z`` (name ``axis``); columns ``positive_Nm`` (largest positive
        torque, > 0) and ``negative_Nm`` (most negative torque, < 0), N m.

    Examples
    --------
    >>> import aocs
    >>> from aocs.model.rcs import torque_envelope
    >>> env = torque_envelope(aocs.load_case().thrusters)
    >>> env.round(2).to_dict("index")  # doctest: +NORMALIZE_WHITESPACE
    {'X': {'positive_Nm': 2.28, 'negative_Nm': -2.52},
     'Y': {'positive_Nm': 2.32, 'negative_Nm': -2.3},
     'Z': {'positive_Nm': 1.62, 'negative_Nm': -1.9}}
    """
    a = thrust_matrix(thrusters)
    cycle = float(thrusters.cycle_s)
    rows = {}
    for j, name in enumerate(_AXES):
        row = 3 + j
        others = [k for k in range(6) if k != row]
        values = []
        for sign in (1.0, -1.0):
            res = linprog(
                -sign * a[row],
                A_eq=a[others],
                b_eq=np.zeros(5),
                bounds=(0.0, cycle),
                method="highs",
            )
            if res.status != 0:
                raise RuntimeError(f"envelope LP failed on axis {name}: {res.message}")
            values.append(float(a[row] @ res.x) / cycle)
        rows[name] = values
    frame = pd.DataFrame.from_dict(rows, orient="index", columns=["positive_Nm", "negative_Nm"])
    frame.index.name = "axis"
    return frame


# ----------------------------------------------------------------------------------------
# The torque envelope per body plane (5.2, Fig. 5.5)
# ----------------------------------------------------------------------------------------


def _zero_force_vertices(a: np.ndarray, tol: float = 1e-12) -> np.ndarray:
    """Vertices (superset) of ``{s in [0,1]^N : A_F s = 0}``, in cycle-mean torque.

    ``a`` is the (6, N) thrust matrix. A vertex of the polytope is a basic feasible
    solution: three basic fractions ``s_B`` (``A_F[:, B]`` non-singular) and every other
    fraction at a bound, 0 or 1, with ``s_B = -A_F[:, B]^-1 A_F[:, N] s_N`` in [0, 1]. All
    ``C(N, 3) 2^(N-3)`` candidates are enumerated (112 640 for N = 12, vectorised).
    """
    a_f, a_t = a[:3], a[3:]
    n = a.shape[1]
    bits = ((np.arange(2 ** (n - 3))[:, None] >> np.arange(n - 3)) & 1).astype(float)
    points = []
    for basis in itertools.combinations(range(n), 3):
        sub = a_f[:, basis]
        if abs(np.linalg.det(sub)) < 1e-12:
            continue
        rest = [i for i in range(n) if i not in basis]
        m = -np.linalg.solve(sub, a_f[:, rest])  # (3, N-3)
        s_b = bits @ m.T  # (2^(N-3), 3)
        ok = np.all((s_b >= -tol) & (s_b <= 1.0 + tol), axis=1)
        s = np.zeros((int(ok.sum()), n))
        s[:, rest] = bits[ok]
        s[:, list(basis)] = np.clip(s_b[ok], 0.0, 1.0)
        points.append(s @ a_t.T)
    return np.unique(np.round(np.vstack(points), 12), axis=0)


def _hull_2d(points: np.ndarray) -> np.ndarray:
    """Counter-clockwise vertices of the convex hull of 2-D points."""
    hull = ConvexHull(points)
    return points[hull.vertices]


def _section(hull: ConvexHull, axis: int) -> np.ndarray:
    """Points where the edges of a 3-D hull cross the plane ``T[axis] = 0``."""
    pts = hull.points
    out = [pts[hull.vertices][np.abs(pts[hull.vertices, axis]) < 1e-12]]
    edges = set()
    for simplex in hull.simplices:
        for i, j in ((0, 1), (1, 2), (0, 2)):
            edges.add((min(simplex[i], simplex[j]), max(simplex[i], simplex[j])))
    e = np.array(sorted(edges))
    p, q = pts[e[:, 0]], pts[e[:, 1]]
    cross = p[:, axis] * q[:, axis] < 0.0
    w = p[cross, axis] / (p[cross, axis] - q[cross, axis])
    out.append(p[cross] + w[:, None] * (q[cross] - p[cross]))
    return np.vstack(out)


def torque_polygons(thrusters: Thrusters) -> dict[str, dict[str, np.ndarray]]:
    """RCS torque envelope per body plane, exact polygons (5.2, Fig. 5.5).

    The cycle-mean torque of the thrusters with on-time fractions ``s_i = t_i / cycle``
    in [0, 1] is ``T = sum_i s_i F_i (r_i x f_i)`` (3.7), (3.9) (the torque rows of
    :func:`thrust_matrix`). Three sets per plane (a, b) with third axis c:

    - ``"zonotope"``: the thrusters alone, any net force, any ``T_c``: the projection of
      the zonotope of the 12 torque columns, the convex hull of the 2^12 corner sums
      projected on the plane;
    - ``"projection"``: as the RCS operates them (the guidance feeds it torque only,
      5.2), with zero net force ``sum_i s_i F_i f_i = 0``, any ``T_c`` ("all axes");
    - ``"section"``: zero net force and ``T_c = 0`` ("isolated" plane); its intersections
      with the axes are the per-axis limits of :func:`torque_envelope` (Fig. 5.4).

    The zero-force polytope is built from its vertices (every basic feasible solution of
    ``A_F s = 0``, ``0 <= s <= 1``), then hulled in 3-D with ``scipy.spatial.ConvexHull``;
    the section is the hull's edges cut by the plane.

    Parameters
    ----------
    thrusters : Thrusters
        Thruster set (:attr:`aocs.StudyCase.thrusters`).

    Returns
    -------
    dict
        ``{plane: {"zonotope" | "projection" | "section": ndarray (k, 2)}}`` with plane
        names of :data:`TORQUE_PLANES` (``"x-y"``, ``"x-z"``, ``"z-y"``), each array the
        counter-clockwise vertices (in the plane's (horizontal, vertical) axes, N m), not
        closed.

    Examples
    --------
    >>> import aocs
    >>> from aocs.model.rcs import torque_polygons
    >>> poly = torque_polygons(aocs.load_case().thrusters)
    >>> sorted(poly["x-y"])
    ['projection', 'section', 'zonotope']
    >>> bool(poly["x-y"]["zonotope"][:, 0].max() > poly["x-y"]["projection"][:, 0].max())
    True
    """
    a = thrust_matrix(thrusters)
    a_t = a[3:]
    n = a.shape[1]
    corners = ((np.arange(2**n)[:, None] >> np.arange(n)) & 1).astype(float) @ a_t.T
    zero_force = _zero_force_vertices(a)
    hull3 = ConvexHull(zero_force)
    out: dict[str, dict[str, np.ndarray]] = {}
    for name, h, v, c in TORQUE_PLANES:
        section = _section(hull3, c)
        out[name] = {
            "zonotope": _hull_2d(corners[:, [h, v]]),
            "projection": _hull_2d(zero_force[:, [h, v]]),
            "section": _hull_2d(section[:, [h, v]]),
        }
    return out
