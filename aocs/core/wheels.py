"""Reaction-wheel models: friction, torque and commanding (3.10-3.13, 3.23, 5.2).

The wheels form a classical pyramid with nominal spin axes M (5.2). The friction model
(3.11) and its faulty form (3.23) are used by the truth dynamics; the commanding
(pseudo-inverse allocation, friction compensation, limits) by the on-board software.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

__all__ = ["friction_torque", "viscous_power", "command_wheels", "null_motion_torque"]


@njit(cache=True, error_model="numpy")
def viscous_power(magnitude: float, exponent: float) -> float:
    """The viscous term's ``|ω|^p`` of (3.11), for ``magnitude = |ω| >= 0``.

    ``sqrt`` for the study case's p = 0.5: ``x ** 0.5`` calls libm's ``pow``, about 17 ns
    here against 2.5 for ``sqrt`` (one instruction, correctly rounded), and a step takes
    24 of them (issue 13). The two agree to within a unit in the last place.

    Parameters
    ----------
    magnitude : float
        ``|ω|``, rad/s.
    exponent : float
        Viscous exponent p.

    Returns
    -------
    float
        ``|ω|^p``.

    Examples
    --------
    >>> viscous_power(4.0, 0.5), viscous_power(8.0, 1.0 / 3.0) == 8.0 ** (1.0 / 3.0)
    (2.0, True)
    """
    if exponent == 0.5:
        return math.sqrt(magnitude)
    return magnitude**exponent


@njit(cache=True, error_model="numpy")
def friction_torque(
    speed: float,
    coulomb: float,
    viscous: float,
    exponent: float,
    coulomb_factor: float,
    viscous_factor: float,
) -> float:
    """Bearing friction torque of one wheel, (3.11) with the fault factors of (3.23).

    ``T_f = -ξ_c ζ_c tanh(ω) - ξ_v ζ_v sign(ω) |ω|^p``; fault free ``ξ_c = ξ_v = 1``.

    Parameters
    ----------
    speed : float
        Wheel speed ω_i, rad/s.
    coulomb : float
        Coulomb coefficient ζ_c, N m.
    viscous : float
        Viscous coefficient ζ_v, N m (rad/s)^-p.
    exponent : float
        Viscous exponent p.
    coulomb_factor, viscous_factor : float
        Fault factors ξ_c = m_c and ξ_v = m_v of (3.23); 1 when fault free.

    Returns
    -------
    float
        Friction torque on the wheel, N m (opposes the rotation).
    """
    f_c = -coulomb * math.tanh(speed)
    if speed > 0.0:
        f_v = -viscous * viscous_power(speed, exponent)
    elif speed < 0.0:
        f_v = viscous * viscous_power(-speed, exponent)
    else:
        f_v = 0.0
    return coulomb_factor * f_c + viscous_factor * f_v


@njit(cache=True, error_model="numpy")
def command_wheels(
    body_torque: np.ndarray,
    allocation: np.ndarray,
    friction_estimate: np.ndarray,
    measured_speed: np.ndarray,
    torque_limit: float,
    speed_limit: float,
    compensation_limit: np.ndarray,
    viscous_exponent: float,
    null_torque: np.ndarray,
) -> np.ndarray:
    """Motor torque commands that realise a body torque (5.2, 4.1.7).

    The wheels' reaction on the body is ``-Σ m_i c_i`` (3.13, 3.17), so the wanted wheel
    torques are ``c_des = -M⁺ T_cmd`` with the minimum-norm pseudo-inverse of the nominal
    M. Each command adds the friction compensation, ``u_i = c_des,i - T̂_f,i``, so that
    ``u_i + T_f,i ≈ c_des,i`` (3.10). A null-space torque (``M n = 0``: no torque on the
    body with the nominal axes; :func:`null_motion_torque`) adds to ``c_des``.

    The limits hold for the whole command, compensation included:

    - the compensation is bounded by the largest friction (3.23) can be at the measured
      speed, ``|T̂_f,i| ≤ b_c + b_v |ω_i|^p`` with ``b_c = m_c,max ζ_c`` and
      ``b_v = m_v,max ζ_v`` (the worst friction fault of Table 5.3): an estimate beyond it
      is not friction (e.g. a body torque the filter has taken into the friction state),
      and compensating it would drive the wheel;
    - ``u_i`` is saturated at the motor torque limit;
    - a wheel whose measured speed is at or above the speed limit gets no torque in its
      direction of rotation (only friction and noise act on it until it is back below).

    Parameters
    ----------
    body_torque : ndarray, shape (3,)
        Commanded torque on the body, N m.
    allocation : ndarray, shape (4, 3)
        Pseudo-inverse M⁺ of the nominal axes.
    friction_estimate : ndarray, shape (4,)
        Estimated friction torque T̂_f of each wheel, N m.
    measured_speed : ndarray, shape (4,)
        Measured wheel speeds, rad/s.
    torque_limit : float
        Motor torque limit, N m.
    speed_limit : float
        Wheel speed limit, rad/s.
    compensation_limit : ndarray, shape (2,)
        ``[b_c, b_v]``: Coulomb bound, N m, and viscous bound, N m (rad/s)^-p, of the
        friction compensation.
    viscous_exponent : float
        Viscous exponent p of (3.11).
    null_torque : ndarray, shape (4,)
        Wanted wheel torques in the null space of the nominal axes, N m (zeros: none).

    Returns
    -------
    ndarray, shape (4,)
        Motor torque commands u_i, N m.
    """
    u = np.empty(4)
    command_wheels_into(
        body_torque, allocation, friction_estimate, measured_speed, torque_limit,
        speed_limit, compensation_limit, viscous_exponent, null_torque, u,
    )  # fmt: skip
    return u


@njit(cache=True, error_model="numpy")
def command_wheels_into(
    body_torque: np.ndarray,
    allocation: np.ndarray,
    friction_estimate: np.ndarray,
    measured_speed: np.ndarray,
    torque_limit: float,
    speed_limit: float,
    compensation_limit: np.ndarray,
    viscous_exponent: float,
    null_torque: np.ndarray,
    out: np.ndarray,
) -> None:
    """:func:`command_wheels` (5.2, 4.1.7) into ``out``: the step loop allocates nothing.

    Parameters
    ----------
    body_torque, allocation, friction_estimate, measured_speed, torque_limit, speed_limit,
    compensation_limit, viscous_exponent, null_torque
        As for :func:`command_wheels`.
    out : ndarray, shape (4,)
        Receives the motor torque commands u_i, N m; no input may be it.
    """
    for i in range(4):
        c_des = -(
            allocation[i, 0] * body_torque[0]
            + allocation[i, 1] * body_torque[1]
            + allocation[i, 2] * body_torque[2]
        )
        speed = measured_speed[i]
        bound = compensation_limit[0] + compensation_limit[1] * viscous_power(
            abs(speed), viscous_exponent
        )
        t_f = min(max(friction_estimate[i], -bound), bound)
        ui = min(max(c_des + null_torque[i] - t_f, -torque_limit), torque_limit)
        if abs(speed) >= speed_limit and ui * speed > 0.0:
            ui = 0.0
        out[i] = ui


@njit(cache=True, error_model="numpy")
def null_motion_torque(
    wheel: int,
    target_speed: float,
    measured_speed: float,
    null_vector: np.ndarray,
    wheel_inertia: float,
    time_constant: float,
    torque_limit: float,
    out: np.ndarray,
) -> None:
    """Wheel torques along the null space that drive one wheel to a speed (issue 14).

    The four wheels' torques ``s n`` with ``M n = 0`` (the nominal axes, 5.2) change no
    body torque, so they move the wheels' speeds without touching the attitude. ``s`` is
    chosen so that the driven wheel's speed follows the target with a first-order lag,
    ``s n_w = J_w (ω* - ω_m,w) / τ`` (3.12), bounded to ``|s n_w| ≤ τ_max``. Not in
    the thesis: the friction sweep of :mod:`aocs.fdi.friction_sweep` needs it.

    Parameters
    ----------
    wheel : int
        0-based driven wheel.
    target_speed : float
        Its target speed ω*, rad/s.
    measured_speed : float
        Its measured speed ω_m, rad/s.
    null_vector : ndarray, shape (4,)
        Unit null vector n of the nominal axes.
    wheel_inertia : float
        J_w, kg m².
    time_constant : float
        τ, s.
    torque_limit : float
        τ_max: the largest null-space torque on the driven wheel, N m.
    out : ndarray, shape (4,)
        Filled with ``s n``, N m.
    """
    drive = wheel_inertia * (target_speed - measured_speed) / time_constant
    drive = min(max(drive, -torque_limit), torque_limit)
    s = drive / null_vector[wheel]
    for i in range(out.shape[0]):
        out[i] = s * null_vector[i]
