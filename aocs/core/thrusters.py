"""Thruster equipment model and thruster faults (3.7-3.9, 3.21).

Fault codes shared by the whole core (see :mod:`aocs.model.faults` for the friendly API):
``FAULT_NONE, FAULT_LEAKAGE, FAULT_STUCK_OPEN, FAULT_STUCK_CLOSED, FAULT_LOE,
FAULT_RW_FRICTION, FAULT_RW_TACHOMETER``.
"""

from __future__ import annotations

import numpy as np
from numba import njit

__all__ = [
    "FAULT_NONE",
    "FAULT_LEAKAGE",
    "FAULT_STUCK_OPEN",
    "FAULT_STUCK_CLOSED",
    "FAULT_LOE",
    "FAULT_RW_FRICTION",
    "FAULT_RW_TACHOMETER",
    "faulty_openings",
    "faulty_openings_into",
    "delivered_force_torque",
    "delivered_force_torque_into",
]

FAULT_NONE = 0
FAULT_LEAKAGE = 1
FAULT_STUCK_OPEN = 2
FAULT_STUCK_CLOSED = 3
FAULT_LOE = 4
FAULT_RW_FRICTION = 5
FAULT_RW_TACHOMETER = 6


@njit(cache=True, error_model="numpy")
def faulty_openings(
    u: np.ndarray, kind: int, component: int, magnitude: float, active: bool
) -> np.ndarray:
    """Valve openings after the thruster faults, ``u_f = (I - Φ) u`` (3.21).

    With ``φ_i = 1 - χ_i / u_i`` the faulty opening of thruster i is ``χ_i``: 1 when stuck
    open, 0 when stuck closed, ``max(m, u_i)`` when leaking; a loss of effectiveness
    (``φ_i = m`` for all i) gives ``(1 - m) u_i``.

    Parameters
    ----------
    u : ndarray, shape (N,)
        Commanded openings in [0, 1].
    kind : int
        Fault code (``FAULT_*`` of this module); wheel faults leave ``u`` unchanged.
    component : int
        0-based index of the faulty thruster (ignored for LOE and wheel faults).
    magnitude : float
        Leak opening ``m`` or LOE fraction ``m``.
    active : bool
        Whether the fault has occurred (t >= t_f).

    Returns
    -------
    ndarray, shape (N,)
        Delivered openings.
    """
    out = np.empty(u.shape[0])
    faulty_openings_into(u, kind, component, magnitude, active, out)
    return out


@njit(cache=True, error_model="numpy")
def faulty_openings_into(
    u: np.ndarray, kind: int, component: int, magnitude: float, active: bool, out: np.ndarray
) -> None:
    """:func:`faulty_openings` into ``out`` (not ``u`` itself), allocating nothing, (3.21).

    Parameters
    ----------
    u, kind, component, magnitude, active
        As for :func:`faulty_openings`.
    out : ndarray, shape (N,)
        Delivered openings.
    """
    for i in range(u.shape[0]):
        out[i] = u[i]
    if not active:
        return
    if kind == FAULT_LEAKAGE:
        out[component] = max(magnitude, u[component])
    elif kind == FAULT_STUCK_OPEN:
        out[component] = 1.0
    elif kind == FAULT_STUCK_CLOSED:
        out[component] = 0.0
    elif kind == FAULT_LOE:
        for i in range(out.shape[0]):
            out[i] = (1.0 - magnitude) * u[i]


@njit(cache=True, error_model="numpy")
def delivered_force_torque(
    openings: np.ndarray,
    max_thrust: np.ndarray,
    noise: np.ndarray,
    directions: np.ndarray,
    positions: np.ndarray,
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Delivered force and torque of the thrusters over one step (3.7-3.9).

    Each thruster delivers ``b_F,i = θ(f_i, ε_i) (F_i + η_i) ū_i`` along its (possibly
    misaligned) force direction and the torque ``r_i × b_F,i`` about the CoM; the totals
    are the sums over the thrusters (3.9).

    Parameters
    ----------
    openings : ndarray, shape (N,)
        Valve openings ū_i in [0, 1] over the step.
    max_thrust : ndarray, shape (N,)
        Maximum thrusts F_i, N.
    noise : ndarray, shape (N,)
        Thrust noise η_i of this step, N.
    directions : ndarray, shape (N, 3)
        Unit force directions θ(f_i, ε_i) in body axes (misalignment applied).
    positions : ndarray, shape (N, 3)
        Thruster positions r_i from the CoM, m.

    Returns
    -------
    force : ndarray, shape (3,)
        Total force in body axes, N.
    torque : ndarray, shape (3,)
        Total torque about the CoM in body axes, N m.
    magnitudes : ndarray, shape (N,)
        Force magnitude ``(F_i + η_i) ū_i`` of each thruster, N.
    """
    force = np.empty(3)
    torque = np.empty(3)
    mags = np.empty(openings.shape[0])
    delivered_force_torque_into(
        openings, max_thrust, noise, directions, positions, force, torque, mags
    )
    return force, torque, mags


@njit(cache=True, error_model="numpy")
def delivered_force_torque_into(
    openings: np.ndarray,
    max_thrust: np.ndarray,
    noise: np.ndarray,
    directions: np.ndarray,
    positions: np.ndarray,
    force: np.ndarray,
    torque: np.ndarray,
    magnitudes: np.ndarray,
) -> None:
    """:func:`delivered_force_torque` into its outputs, allocating nothing (3.7-3.9).

    Parameters
    ----------
    openings, max_thrust, noise, directions, positions
        As for :func:`delivered_force_torque`.
    force, torque : ndarray, shape (3,)
        Total force (N) and torque (N m) in body axes.
    magnitudes : ndarray, shape (N,)
        Force magnitude of each thruster, N.
    """
    n = openings.shape[0]
    force[:] = 0.0
    torque[:] = 0.0
    magnitudes[:] = 0.0
    mags = magnitudes
    for i in range(n):
        if openings[i] == 0.0:
            continue
        f = (max_thrust[i] + noise[i]) * openings[i]
        mags[i] = f
        bx = directions[i, 0] * f
        by = directions[i, 1] * f
        bz = directions[i, 2] * f
        force[0] += bx
        force[1] += by
        force[2] += bz
        torque[0] += positions[i, 1] * bz - positions[i, 2] * by
        torque[1] += positions[i, 2] * bx - positions[i, 0] * bz
        torque[2] += positions[i, 0] * by - positions[i, 1] * bx
