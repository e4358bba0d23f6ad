"""Guidance reference kernels: Algorithm 1 (5.1.3) and the feed-forward torque.

The reference attitude and rate come from fixed-step RK4 integration of the body
angular-acceleration profile ``ω̇ = α_ref(t)`` together with the kinematics
``q̇ = ½ W(ω) q`` (3.19), starting at rest. ``α_ref`` is constant over each step, so the
rate is integrated exactly and the RK4 stages see the exact mid-step and end-step rates.
The friendly API is :mod:`aocs.model.guidance`.
"""

from __future__ import annotations

import numpy as np
from numba import njit

from aocs.core.quaternion import quat_derivative, quat_normalize

__all__ = ["integrate_reference", "feedforward_torque"]


@njit(cache=True, error_model="numpy")
def integrate_reference(
    q0: np.ndarray, alpha_steps: np.ndarray, dt: float
) -> tuple[np.ndarray, np.ndarray]:
    """Integrate the reference attitude and rate with RK4: Algorithm 1 of the thesis (5.1.3).

    Integrates the coupled state ``(q, ω)`` with ``ω̇ = α_k`` on ``[t_k, t_k + dt)`` and
    ``q̇ = ½ W(ω) q`` (3.19), one classical fixed-step RK4 step per simulation step,
    normalising ``q`` after each step. The integration starts at rest, ``ω(0) = 0``.

    Parameters
    ----------
    q0 : ndarray, shape (4,)
        Initial attitude quaternion, scalar last (body w.r.t. inertial).
    alpha_steps : ndarray, shape (n, 3)
        Body angular acceleration over each step ``k``, rad/s^2.
    dt : float
        Step, s.

    Returns
    -------
    q : ndarray, shape (n + 1, 4)
        Reference quaternions at ``t_k = k dt``, unit norm with ``q4 >= 0``.
    omega : ndarray, shape (n + 1, 3)
        Reference body rates at ``t_k``, rad/s.
    """
    n = alpha_steps.shape[0]
    q = np.empty((n + 1, 4))
    w = np.zeros((n + 1, 3))
    q[0] = quat_normalize(q0)
    half = 0.5 * dt
    for k in range(n):
        qk = q[k]
        a = alpha_steps[k]
        wk = w[k]
        w_mid = wk + half * a
        w_end = wk + dt * a
        k1 = quat_derivative(qk, wk)
        k2 = quat_derivative(qk + half * k1, w_mid)
        k3 = quat_derivative(qk + half * k2, w_mid)
        k4 = quat_derivative(qk + dt * k3, w_end)
        q[k + 1] = quat_normalize(qk + (dt / 6.0) * (k1 + 2.0 * k2 + 2.0 * k3 + k4))
        w[k + 1] = w_end
    return q, w


@njit(cache=True, error_model="numpy")
def feedforward_torque(
    omega: np.ndarray, alpha_steps: np.ndarray, inertia: np.ndarray
) -> np.ndarray:
    """Feed-forward torque of each step, ``T_ff = J α_ref + ω × (J ω)`` (5.1.3).

    ``ω`` is the step-midpoint rate ``(ω_k + ω_{k+1}) / 2`` (exact, since ``α`` is constant
    within the step), so that ``T_ff[k]`` is the mean torque the RCS must deliver over
    ``[t_k, t_k + dt)``.

    Parameters
    ----------
    omega : ndarray, shape (n + 1, 3)
        Reference body rates at the step boundaries, rad/s.
    alpha_steps : ndarray, shape (n, 3)
        Body angular acceleration over each step, rad/s^2.
    inertia : ndarray, shape (3, 3)
        Nominal inertia J in body axes (with its products of inertia), kg m^2.

    Returns
    -------
    ndarray, shape (n, 3)
        Torque over each step in body axes, N m.
    """
    n = alpha_steps.shape[0]
    out = np.empty((n, 3))
    for k in range(n):
        wm = 0.5 * (omega[k] + omega[k + 1])
        h = inertia @ wm
        ja = inertia @ alpha_steps[k]
        out[k, 0] = ja[0] + wm[1] * h[2] - wm[2] * h[1]
        out[k, 1] = ja[1] + wm[2] * h[0] - wm[0] * h[2]
        out[k, 2] = ja[2] + wm[0] * h[1] - wm[1] * h[0]
    return out
