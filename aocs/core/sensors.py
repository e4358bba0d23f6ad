"""Sensor models: star trackers, rate unit and wheel tachometers (3.14-3.16, 3.22).

The thesis writes the star-tracker model as ``q_m = (q ⊗ χ(ε)) ⊗ φ(η)`` (3.14) with a
product in which the right factor rotates about body axes. In this package's
natural-order product (``A(q ⊗ p) = A(q) A(p)``, error on the left as in (4.8)) the same
body-frame misalignment and noise are written on the left: ``q_m = φ(η) ⊗ χ(ε) ⊗ q``.
The noise is then a rotation by small Euler angles about the body (tracker) axes, which
is what the filter's measurement model (4.21)-(4.24) assumes.
"""

from __future__ import annotations

import numpy as np
from numba import njit

from aocs.core.quaternion import euler_xyz_to_quat, quat_multiply, rotate_about_axis

__all__ = ["star_tracker", "rate_unit", "tachometers"]


@njit(cache=True)
def star_tracker(q: np.ndarray, misalignment: np.ndarray, noise_angles: np.ndarray) -> np.ndarray:
    """Measured attitude of one star tracker, (3.14).

    Parameters
    ----------
    q : ndarray, shape (4,)
        True attitude, scalar last.
    misalignment : ndarray, shape (4,)
        Misalignment quaternion χ(ε) of the tracker (identity when aligned).
    noise_angles : ndarray, shape (3,)
        Noise η as small X-Y-Z Euler angles about the tracker axes, rad.

    Returns
    -------
    ndarray, shape (4,)
        Measured attitude ``φ(η) ⊗ χ(ε) ⊗ q``, unit norm.
    """
    return quat_multiply(euler_xyz_to_quat(noise_angles), quat_multiply(misalignment, q))


@njit(cache=True)
def rate_unit(
    rate: np.ndarray, misalignment_axis: np.ndarray, misalignment_angle: float, noise: np.ndarray
) -> np.ndarray:
    """Measured body rate of the rate measurement unit, ``ω_m = θ(ω, ε) + η`` (3.15).

    Parameters
    ----------
    rate : ndarray, shape (3,)
        True body rate, rad/s.
    misalignment_axis : ndarray, shape (3,)
        Unit axis of the RMU misalignment rotation.
    misalignment_angle : float
        Misalignment angle ε, rad.
    noise : ndarray, shape (3,)
        Rate noise η of the step, rad/s.

    Returns
    -------
    ndarray, shape (3,)
        Measured rate, rad/s.
    """
    if misalignment_angle == 0.0:
        return rate + noise
    return rotate_about_axis(rate, misalignment_axis, misalignment_angle) + noise


@njit(cache=True)
def tachometers(speeds: np.ndarray, scale: np.ndarray, noise: np.ndarray) -> np.ndarray:
    """Measured wheel speeds, ``ω_m,i = ψ_i ω_i + η_i`` (3.16) with the fault scale (3.22).

    Parameters
    ----------
    speeds : ndarray, shape (4,)
        True wheel speeds, rad/s.
    scale : ndarray, shape (4,)
        Tachometer scale ψ_i: 1 fault free, m after a tachometer fault.
    noise : ndarray, shape (4,)
        Speed noise η of the step, rad/s.

    Returns
    -------
    ndarray, shape (4,)
        Measured wheel speeds, rad/s.
    """
    return scale * speeds + noise
