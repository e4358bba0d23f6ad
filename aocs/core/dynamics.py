"""Rigid-body dynamics with reaction wheels, and the fixed-step RK4 integrator (3.10-3.20).

Truth state ``x = [q (4), ω (3), ω_w (4)]``: attitude quaternion (scalar last), body
rate and wheel speeds. Over one step the inputs are held: thruster torque, disturbance
torque, wheel motor commands and wheel torque noise; the friction torque follows the
wheel speed inside the step.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from aocs.core.dimensions import N_TRUTH_STATES
from aocs.core.quaternion import attitude_matrix
from aocs.core.wheels import friction_torque

__all__ = ["state_derivative", "rk4_step", "rk4_step_into", "inertial_momentum"]


# inlined into its caller: rk4_step_into then calls no jitted function, and numba's
# reference-count pruning removes the atomic count up and down of each of its 13 array
# arguments, 26 pairs a step for the truth's and the filter's steps (issue 13)
@njit(cache=True, error_model="numpy", inline="always")
def state_derivative(
    x: np.ndarray,
    external_torque: np.ndarray,
    wheel_command: np.ndarray,
    wheel_noise: np.ndarray,
    inertia: np.ndarray,
    inertia_inv: np.ndarray,
    wheel_axes: np.ndarray,
    wheel_inertia: float,
    friction: np.ndarray,
    friction_factors: np.ndarray,
    dx: np.ndarray,
) -> None:
    """Time derivative of the truth state (3.10)-(3.13), (3.17)-(3.19), into ``dx``.

    - wheel torque ``c_i = u_i + T_f,i(ω_i) + η_i`` (3.10), friction (3.11)/(3.23);
    - wheel speed ``ω̇_i = c_i / J_w`` (3.12);
    - torque of the wheels ``T_rw = Σ θ(m_i, ε_i) c_i`` (3.13) and their momentum
      ``h = Σ θ(m_i, ε_i) J_w ω_i`` (3.18);
    - body ``J ω̇ = T_ext - T_rw - ω × (J ω + h)`` (3.17 with the physically consistent
      sign of h: total inertial momentum is conserved when ``T_ext = 0``);
    - attitude ``q̇ = ½ W(ω) q`` (3.19).

    Parameters
    ----------
    x : ndarray, shape (11,)
        State ``[q, ω, ω_w]``.
    external_torque : ndarray, shape (3,)
        Thruster plus disturbance torque ``T_thr + T_D`` in body axes, N m.
    wheel_command : ndarray, shape (4,)
        Motor torque commands u_i, N m.
    wheel_noise : ndarray, shape (4,)
        Wheel torque noise η_i of the step, N m.
    inertia, inertia_inv : ndarray, shape (3, 3)
        Spacecraft inertia J (true) and its inverse.
    wheel_axes : ndarray, shape (3, 4)
        Spin axes θ(m_i, ε_i) in body axes (misalignment applied), columns.
    wheel_inertia : float
        J_w, kg m^2.
    friction : ndarray, shape (3,)
        ``[ζ_c, ζ_v, p]`` of (3.11).
    friction_factors : ndarray, shape (4, 2)
        ``[ξ_c, ξ_v]`` of (3.23) for each wheel.
    dx : ndarray, shape (11,)
        Output: ``ẋ`` (written in place; the hot loop allocates nothing here).
    """
    w0 = x[4]
    w1 = x[5]
    w2 = x[6]
    # the filter's model (4.17) holds the friction in the state: no friction law to evaluate
    has_friction = friction[0] != 0.0 or friction[1] != 0.0
    h0 = 0.0
    h1 = 0.0
    h2 = 0.0
    t0 = 0.0
    t1 = 0.0
    t2 = 0.0
    for i in range(4):
        speed = x[7 + i]
        c = wheel_command[i] + wheel_noise[i]
        if has_friction:
            c += friction_torque(
                speed,
                friction[0],
                friction[1],
                friction[2],
                friction_factors[i, 0],
                friction_factors[i, 1],
            )
        dx[7 + i] = c / wheel_inertia
        t0 += wheel_axes[0, i] * c
        t1 += wheel_axes[1, i] * c
        t2 += wheel_axes[2, i] * c
        hw = wheel_inertia * speed
        h0 += wheel_axes[0, i] * hw
        h1 += wheel_axes[1, i] * hw
        h2 += wheel_axes[2, i] * hw
    # total body-frame momentum H = J ω + h
    H0 = inertia[0, 0] * w0 + inertia[0, 1] * w1 + inertia[0, 2] * w2 + h0
    H1 = inertia[1, 0] * w0 + inertia[1, 1] * w1 + inertia[1, 2] * w2 + h1
    H2 = inertia[2, 0] * w0 + inertia[2, 1] * w1 + inertia[2, 2] * w2 + h2
    r0 = external_torque[0] - t0 - (w1 * H2 - w2 * H1)
    r1 = external_torque[1] - t1 - (w2 * H0 - w0 * H2)
    r2 = external_torque[2] - t2 - (w0 * H1 - w1 * H0)
    for j in range(3):
        dx[4 + j] = inertia_inv[j, 0] * r0 + inertia_inv[j, 1] * r1 + inertia_inv[j, 2] * r2
    # q̇ = ½ W(ω) q (3.19), as quat_derivative, written into dx
    q0, q1, q2, q3 = x[0], x[1], x[2], x[3]
    dx[0] = 0.5 * (w2 * q1 - w1 * q2 + w0 * q3)
    dx[1] = 0.5 * (-w2 * q0 + w0 * q2 + w1 * q3)
    dx[2] = 0.5 * (w1 * q0 - w0 * q1 + w2 * q3)
    dx[3] = 0.5 * (-w0 * q0 - w1 * q1 - w2 * q2)


@njit(cache=True, error_model="numpy")
def rk4_step_into(
    x: np.ndarray,
    dt: float,
    external_torque: np.ndarray,
    wheel_command: np.ndarray,
    wheel_noise: np.ndarray,
    inertia: np.ndarray,
    inertia_inv: np.ndarray,
    wheel_axes: np.ndarray,
    wheel_inertia: float,
    friction: np.ndarray,
    friction_factors: np.ndarray,
    work: np.ndarray,
    out: np.ndarray,
) -> None:
    """One classical fixed-step RK4 step of :func:`state_derivative` (ODE4, 5.1), into ``out``.

    The inputs are held over the step; the quaternion is renormalised afterwards (the
    RK4 map is not norm preserving; the correction is at round-off level at 0.1 s).
    Nothing is allocated: the loops call it every step (issue 13).

    Parameters
    ----------
    x : ndarray, shape (11,)
        State at the start of the step.
    dt : float
        Step, s.
    external_torque, wheel_command, wheel_noise, inertia, inertia_inv, wheel_axes, \
wheel_inertia, friction, friction_factors
        As in :func:`state_derivative`.
    work : ndarray, shape (5, 11)
        Work array: the four slopes and the stage state.
    out : ndarray, shape (11,)
        State at the end of the step; may be ``x`` itself (each element of ``x`` is read
        last just before the same element of ``out`` is written).
    """
    # the four stages at one call site, so that the inlined derivative is there once; stage
    # s evaluates at x + c_s Δt k_{s-1}, c = (0, ½, ½, 1), the state copied for the first
    for i in range(N_TRUTH_STATES):
        work[4, i] = x[i]
    for s in range(4):
        if s > 0:
            h = dt if s == 3 else 0.5 * dt
            for i in range(N_TRUTH_STATES):
                work[4, i] = x[i] + h * work[s - 1, i]
        state_derivative(
            work[4],
            external_torque,
            wheel_command,
            wheel_noise,
            inertia,
            inertia_inv,
            wheel_axes,
            wheel_inertia,
            friction,
            friction_factors,
            work[s],
        )
    k = work
    for i in range(N_TRUTH_STATES):
        out[i] = x[i] + (dt / 6.0) * (k[0, i] + 2.0 * k[1, i] + 2.0 * k[2, i] + k[3, i])
    n = math.sqrt(out[0] ** 2 + out[1] ** 2 + out[2] ** 2 + out[3] ** 2)
    for j in range(4):
        out[j] /= n


@njit(cache=True, error_model="numpy")
def rk4_step(
    x: np.ndarray,
    dt: float,
    external_torque: np.ndarray,
    wheel_command: np.ndarray,
    wheel_noise: np.ndarray,
    inertia: np.ndarray,
    inertia_inv: np.ndarray,
    wheel_axes: np.ndarray,
    wheel_inertia: float,
    friction: np.ndarray,
    friction_factors: np.ndarray,
) -> np.ndarray:
    """One classical fixed-step RK4 step of :func:`state_derivative` (ODE4, 5.1).

    :func:`rk4_step_into` with its arrays allocated.

    Parameters
    ----------
    x : ndarray, shape (11,)
        State at the start of the step.
    dt : float
        Step, s.
    external_torque, wheel_command, wheel_noise, inertia, inertia_inv, wheel_axes, \
wheel_inertia, friction, friction_factors
        As in :func:`state_derivative`.

    Returns
    -------
    ndarray, shape (11,)
        State at the end of the step.
    """
    out = np.empty(N_TRUTH_STATES)
    rk4_step_into(
        x,
        dt,
        external_torque,
        wheel_command,
        wheel_noise,
        inertia,
        inertia_inv,
        wheel_axes,
        wheel_inertia,
        friction,
        friction_factors,
        np.empty((5, N_TRUTH_STATES)),
        out,
    )
    return out


@njit(cache=True, error_model="numpy")
def inertial_momentum(
    x: np.ndarray, inertia: np.ndarray, wheel_axes: np.ndarray, wheel_inertia: float
) -> np.ndarray:
    """Total angular momentum of body and wheels in inertial axes, ``Aᵀ (J ω + h)`` (3.18).

    Parameters
    ----------
    x : ndarray, shape (11,)
        State ``[q, ω, ω_w]``.
    inertia : ndarray, shape (3, 3)
        Spacecraft inertia J.
    wheel_axes : ndarray, shape (3, 4)
        Spin axes in body axes, columns.
    wheel_inertia : float
        J_w, kg m^2.

    Returns
    -------
    ndarray, shape (3,)
        Inertial angular momentum, N m s.
    """
    hb = inertia @ x[4:7] + wheel_axes @ (wheel_inertia * x[7:11])
    return attitude_matrix(x[0:4]).T @ hb
