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

from aocs.core.quaternion import (
    euler_xyz_to_quat_into,
    quat_multiply_into,
    rotate_about_axis_into,
)

__all__ = [
    "star_tracker",
    "star_tracker_into",
    "rate_unit",
    "rate_unit_into",
    "tachometers",
    "tachometers_into",
]


@njit(cache=True, error_model="numpy")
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
    out = np.empty(4)
    star_tracker_into(q, misalignment, noise_angles, np.empty((2, 4)), out)
    return out


@njit(cache=True, error_model="numpy")
def star_tracker_into(
    q: np.ndarray,
    misalignment: np.ndarray,
    noise_angles: np.ndarray,
    work: np.ndarray,
    out: np.ndarray,
) -> None:
    """:func:`star_tracker` into ``out``, allocating nothing (issue 13), (3.14).

    Parameters
    ----------
    q, misalignment, noise_angles
        As for :func:`star_tracker`.
    work : ndarray, shape (2, 4)
        Work array.
    out : ndarray, shape (4,)
        Measured attitude ``φ(η) ⊗ χ(ε) ⊗ q``.
    """
    euler_xyz_to_quat_into(noise_angles, work[0])
    quat_multiply_into(misalignment, q, work[1])
    quat_multiply_into(work[0], work[1], out)


@njit(cache=True, error_model="numpy")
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
    out = np.empty(3)
    rate_unit_into(rate, misalignment_axis, misalignment_angle, noise, out)
    return out


@njit(cache=True, error_model="numpy")
def rate_unit_into(
    rate: np.ndarray,
    misalignment_axis: np.ndarray,
    misalignment_angle: float,
    noise: np.ndarray,
    out: np.ndarray,
) -> None:
    """:func:`rate_unit` into ``out`` (not ``rate`` itself), allocating nothing, (3.15).

    Parameters
    ----------
    rate, misalignment_axis, misalignment_angle, noise
        As for :func:`rate_unit`.
    out : ndarray, shape (3,)
        Measured rate, rad/s.
    """
    if misalignment_angle == 0.0:
        for a in range(3):
            out[a] = rate[a] + noise[a]
        return
    rotate_about_axis_into(rate, misalignment_axis, misalignment_angle, out)
    for a in range(3):
        out[a] += noise[a]


@njit(cache=True, error_model="numpy")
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
    out = np.empty(speeds.shape[0])
    tachometers_into(speeds, scale, noise, out)
    return out


@njit(cache=True, error_model="numpy")
def tachometers_into(
    speeds: np.ndarray, scale: np.ndarray, noise: np.ndarray, out: np.ndarray
) -> None:
    """:func:`tachometers` into ``out``, allocating nothing (issue 13), (3.16).

    Parameters
    ----------
    speeds, scale, noise
        As for :func:`tachometers`.
    out : ndarray, shape (4,)
        Measured wheel speeds, rad/s.
    """
    for i in range(speeds.shape[0]):
        out[i] = scale[i] * speeds[i] + noise[i]
