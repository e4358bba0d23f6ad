"""The FDI system's filter model: process and measurement noise, initialisation (4.19-4.30).

The jitted filter itself is :mod:`aocs.core.estimator`; this module derives, from the
study case, the constant matrices it needs, always from the *nominal* parameters (the
FDI system never knows the uncertainties, 3.1.5).

Examples
--------
>>> import aocs
>>> from aocs.fdi.estimator import estimator_model
>>> model = estimator_model(aocs.load_case())
>>> model.q_psd.shape, model.r_diag.shape
((14, 14), (13,))
"""

from __future__ import annotations

import itertools
from dataclasses import dataclass

import numpy as np

from aocs._cache import per_case
from aocs.model.case import StudyCase

__all__ = ["EstimatorModel", "estimator_model", "worst_case_thrusters", "STATE_NAMES"]

#: Names of the 14 filter states (4.16).
STATE_NAMES = (
    "dg_x",
    "dg_y",
    "dg_z",
    "rate_x",
    "rate_y",
    "rate_z",
    *(f"wheel{i}_speed" for i in range(1, 5)),
    *(f"wheel{i}_friction" for i in range(1, 5)),
)


@dataclass(frozen=True, eq=False)
class EstimatorModel:
    """Constant matrices of the hybrid EKF/MEKF (4.17)-(4.30), nominal parameters.

    Attributes
    ----------
    inertia, inertia_inv : ndarray, shape (3, 3)
        Nominal J and J⁻¹.
    disturbance : ndarray, shape (3,)
        Known solar-pressure torque T_D used by the model, N m.
    wheel_axes : ndarray, shape (3, 4)
        Nominal spin axes M.
    wheel_inertia : float
        J_w, kg m^2.
    thrust_torque : ndarray, shape (12, 3)
        ``F_i (r_i × f_i)``: torque of each fully open thruster, nominal (4.17's T̂_thr).
    q_psd : ndarray, shape (14, 14)
        Process noise PSD Q (4.19)/(A.18).
    r_diag : ndarray, shape (13,)
        Diagonal of R (4.24): tracker variances / 4, RMU and tachometer variances.
    p0_diag : ndarray, shape (14,)
        Diagonal of the initial covariance (4.30).
    gamma : float
        Friction sign threshold γ (4.28), N m s.
    worst_case : tuple of int
        The thrusters (1-based) of the worst-case combination used in Q (A.1).
    """

    inertia: np.ndarray
    inertia_inv: np.ndarray
    disturbance: np.ndarray
    wheel_axes: np.ndarray
    wheel_inertia: float
    thrust_torque: np.ndarray
    q_psd: np.ndarray
    r_diag: np.ndarray
    p0_diag: np.ndarray
    gamma: float
    worst_case: tuple[int, ...]


def worst_case_thrusters(case: StudyCase) -> tuple[int, ...]:
    """The open/closed thruster combination of highest angular acceleration (A.1).

    All 4095 non-empty combinations are searched for the largest
    ``‖J⁻¹ Σ_{i∈S} F_i (r_i × f_i)‖``.

    Parameters
    ----------
    case : StudyCase
        The study case (nominal inertia and thruster geometry).

    Returns
    -------
    tuple of int
        1-based thruster numbers of the combination.
    """
    thr = case.thrusters
    arms = thr.torque_directions * thr.max_thrust_N[:, None]
    j_inv = np.linalg.inv(case.spacecraft.inertia_kg_m2)
    combos = np.array(list(itertools.product((0.0, 1.0), repeat=thr.count)))
    acc = np.linalg.norm(combos @ arms @ j_inv.T, axis=1)
    best = combos[int(np.argmax(acc))]
    return tuple(int(i) + 1 for i in np.flatnonzero(best))


def _model(case: StudyCase) -> EstimatorModel:
    dt = case.simulation.dt_s
    fdi = case.fdi
    j = np.array(case.spacecraft.inertia_kg_m2)
    j_inv = np.linalg.inv(j)
    m = np.array(case.wheels.axes)
    jw = case.wheels.inertia_kg_m2
    thr = case.thrusters
    worst = worst_case_thrusters(case)
    # PSD of a per-step discrete noise of variance σ² is S = σ² Δt (3.5, A.21)
    s_thr = thr.force_noise_N**2 * dt
    s_rw = case.wheels.torque_noise_Nm**2 * dt
    # the friction random walk is specified by its per-step increment: Q_d = σ², S = σ²/Δt
    s_tf = fdi.friction_random_walk_Nm**2 / dt
    b = thr.torque_directions[[i - 1 for i in worst]]  # rows u_i (r_i × f_i), u_i = 1
    q = np.zeros((14, 14))
    q[0:3, 0:3] = fdi.attitude_process_psd * np.eye(3)
    # the two actuator contributions add: independent noises (A.18, sign corrected)
    q[3:6, 3:6] = j_inv @ (s_thr * b.T @ b + s_rw * m @ m.T) @ j_inv
    q[6:10, 6:10] = s_rw / jw**2 * np.eye(4)
    q[10:14, 10:14] = s_tf * np.eye(4)
    sig_str = np.array(case.sensors.star_tracker_noise_rad)
    r_str = sig_str**2 / fdi.star_tracker_variance_divisor
    r = np.concatenate(
        [
            r_str,
            r_str,
            [case.sensors.rmu_noise_rad_s**2] * 3,
            [case.sensors.tachometer_noise_rad_s**2] * 4,
        ]
    )
    p0 = np.concatenate(
        [
            r_str,
            [case.sensors.rmu_noise_rad_s**2] * 3,
            [case.sensors.tachometer_noise_rad_s**2] * 4,
            [fdi.initial_friction_sigma_Nm**2] * 4,
        ]
    )
    for a in (j, j_inv, m, q, r, p0):
        a.flags.writeable = False
    arms = thr.torque_directions * thr.max_thrust_N[:, None]
    arms.flags.writeable = False
    return EstimatorModel(
        inertia=j,
        inertia_inv=j_inv,
        disturbance=np.array(case.spacecraft.disturbance_torque_Nm),
        wheel_axes=m,
        wheel_inertia=jw,
        thrust_torque=arms,
        q_psd=q,
        r_diag=r,
        p0_diag=p0,
        gamma=fdi.friction_sign_threshold_Nms,
        worst_case=worst,
    )


@per_case(("simulation", "spacecraft", "wheels", "thrusters", "sensors", "fdi"))
def estimator_model(case: StudyCase) -> EstimatorModel:
    """Return the filter matrices of a study case (cached per parameter set).

    Parameters
    ----------
    case : StudyCase
        The study case; only nominal values are used.

    Returns
    -------
    EstimatorModel
        Q (4.19), R (4.24), P0 (4.30) and the nominal model terms of (4.17).
    """
    return _model(case)
