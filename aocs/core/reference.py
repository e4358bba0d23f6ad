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
    # element by element, the same sums as the array expressions they replace: those and
    # an array assigned to a row made numba compile its broadcasting and shape-mismatch
    # machinery, seconds of the first run's wait (issue 13)
    q_start = quat_normalize(q0)
    for i in range(4):
        q[0, i] = q_start[i]
    half = 0.5 * dt
    sixth = dt / 6.0
    w_mid = np.empty(3)
    w_end = np.empty(3)
    stage = np.empty(4)
    for k in range(n):
        qk = q[k]
        wk = w[k]
        for a in range(3):
            w_mid[a] = wk[a] + half * alpha_steps[k, a]
            w_end[a] = wk[a] + dt * alpha_steps[k, a]
        k1 = quat_derivative(qk, wk)
        for i in range(4):
            stage[i] = qk[i] + half * k1[i]
        k2 = quat_derivative(stage, w_mid)
        for i in range(4):
            stage[i] = qk[i] + half * k2[i]
        k3 = quat_derivative(stage, w_mid)
        for i in range(4):
            stage[i] = qk[i] + dt * k3[i]
        k4 = quat_derivative(stage, w_end)
        for i in range(4):
            stage[i] = qk[i] + sixth * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i])
        q_next = quat_normalize(stage)
        for i in range(4):
            q[k + 1, i] = q_next[i]
        for a in range(3):
            w[k + 1, a] = w_end[a]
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
