"""Reaction-wheel models: friction, torque and commanding (3.10-3.13, 3.23, 5.2).

The wheels form a classical pyramid with nominal spin axes M (5.2). The friction model
(3.11) and its faulty form (3.23) are used by the truth dynamics; the commanding
(pseudo-inverse allocation, friction compensation, limits) by the on-board software.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

__all__ = ["friction_torque", "command_wheels"]


@njit(cache=True)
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
        f_v = -viscous * speed**exponent
    elif speed < 0.0:
        f_v = viscous * (-speed) ** exponent
    else:
        f_v = 0.0
    return coulomb_factor * f_c + viscous_factor * f_v


@njit(cache=True)
def command_wheels(
    body_torque: np.ndarray,
    allocation: np.ndarray,
    friction_estimate: np.ndarray,
    measured_speed: np.ndarray,
    torque_limit: float,
    speed_limit: float,
) -> np.ndarray:
    """Motor torque commands that realise a body torque (5.2, 4.1.7).

    The wheels' reaction on the body is ``-Σ m_i c_i`` (3.13, 3.17), so the wanted wheel
    torques are ``c_des = -M⁺ T_cmd`` with the minimum-norm pseudo-inverse of the nominal
    M. Each command adds the friction compensation, ``u_i = c_des,i - T̂_f,i``, so that
    ``u_i + T_f,i ≈ c_des,i`` (3.10); it is saturated at the torque limit, and a wheel at
    its speed limit is not driven further.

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

    Returns
    -------
    ndarray, shape (4,)
        Motor torque commands u_i, N m.
    """
    u = np.empty(4)
    for i in range(4):
        c_des = -(
            allocation[i, 0] * body_torque[0]
            + allocation[i, 1] * body_torque[1]
            + allocation[i, 2] * body_torque[2]
        )
        if abs(measured_speed[i]) >= speed_limit and c_des * measured_speed[i] > 0.0:
            c_des = 0.0
        ui = c_des - friction_estimate[i]
        if ui > torque_limit:
            ui = torque_limit
        elif ui < -torque_limit:
            ui = -torque_limit
        u[i] = ui
    return u
