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
from aocs.fdi.designs import DEFAULT_DESIGN, FDI_DESIGNS, FdiDesign
from aocs.model.case import StudyCase

__all__ = [
    "EstimatorModel",
    "estimator_model",
    "worst_case_thrusters",
    "STATE_NAMES",
    "INERTIA_STATE_NAMES",
    "RATE_UNIT_STATE_NAMES",
    "THRUSTER_ALIGNMENT_STATE_NAMES",
    "thruster_error_psd",
    "thruster_alignment_axes",
    "thruster_alignment_torque",
]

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

#: Names of the inertia states of the designs that estimate them (issue 12): the relative
#: errors θ of the diagonal inertias, ``J(a,a) = (1 + θ_a) J_0(a,a)``.
INERTIA_STATE_NAMES = ("inertia_x_rel_error", "inertia_y_rel_error", "inertia_z_rel_error")

#: Names of the rate-unit states of the designs that estimate them (issue 12): the rate
#: unit's misalignment rotation vector ε, ``ω_m = ω + ε × ω`` (3.15, first order), rad.
RATE_UNIT_STATE_NAMES = (
    "rate_unit_misalignment_x",
    "rate_unit_misalignment_y",
    "rate_unit_misalignment_z",
)

#: Names of the thruster misalignment states (issue 12): per thruster, the small rotation
#: δ_i = a_i e_a + b_i e_b normal to its nominal direction (:func:`thruster_alignment_axes`), rad.
THRUSTER_ALIGNMENT_STATE_NAMES = tuple(
    f"thruster{i}_misalignment_{c}" for i in range(1, 13) for c in "ab"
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
    q_psd : ndarray, shape (n, n)
        Process noise PSD Q (4.19)/(A.18); n = 14, 3 more for the inertia states (the
        design's random walk) and 3 more for the rate-unit states (constants, zero).
    r_diag : ndarray, shape (13,)
        Diagonal of R (4.24): tracker variances / 4, RMU and tachometer variances.
    p0_diag : ndarray, shape (n,)
        Diagonal of the initial covariance (4.30); the inertia and rate-unit states start
        at 0 with the uncertainty table's variance (Table 5.3).
    gamma : float
        Friction sign threshold γ (4.28), N m s.
    worst_case : tuple of int
        The thrusters (1-based) of the worst-case combination used in Q (A.1).
    design : FdiDesign
        The FDI design the matrices are for.
    thruster_error_psd : ndarray, shape (12, 3, 3)
        Per thruster, the body-torque PSD its misalignment adds per unit opening squared
        (:func:`thruster_error_psd`); zeros for a design without it.
    alignment_torque : ndarray, shape (12, 3, 2)
        Per thruster, the body torque per unit opening of a unit rotation about each of its
        two misalignment axes (:func:`thruster_alignment_torque`).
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
    design: FdiDesign
    thruster_error_psd: np.ndarray
    alignment_torque: np.ndarray

    @property
    def state_names(self) -> tuple[str, ...]:
        """Names of the filter states: the thesis', any inertia, thruster, rate-unit states."""
        return (
            STATE_NAMES
            + (INERTIA_STATE_NAMES if self.design.estimate_inertia else ())
            + (THRUSTER_ALIGNMENT_STATE_NAMES if self.design.estimate_thruster_alignment else ())
            + (RATE_UNIT_STATE_NAMES if self.design.estimate_rate_unit_alignment else ())
        )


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


def thruster_error_psd(case: StudyCase, correlation_s: float) -> np.ndarray:
    """Body-torque PSD of each thruster's misalignment per unit opening² (issue 12).

    A thruster misaligned by a small rotation δ normal to its direction (3.8, Table 5.3:
    angle σ_ε about a random normal axis, so ``E[δ δᵀ] = σ_ε²/2 (I - f fᵀ)``) delivers
    the torque error ``F u r × (δ × f) = -F u [r×][f×] δ`` at opening u. The error is a
    bias while the same thrusters fire; the filter takes it as white noise of
    correlation time τ: PSD ``τ F² A E[δ δᵀ] Aᵀ`` per u², ``A = -[r×][f×]``.

    Parameters
    ----------
    case : StudyCase
        Nominal geometry and the uncertainty table's thruster σ.
    correlation_s : float
        τ, s.

    Returns
    -------
    ndarray, shape (12, 3, 3)
        N² m² s per unit opening squared.
    """
    thr = case.thrusters
    sigma = np.deg2rad(case.uncertainty.thruster_misalignment_deg)
    out = np.zeros((thr.count, 3, 3))
    for i in range(thr.count):
        f = thr.force_directions[i]
        a = -_cross_matrix(thr.positions_m[i]) @ _cross_matrix(f)
        cov = 0.5 * sigma**2 * (np.eye(3) - np.outer(f, f))
        out[i] = correlation_s * thr.max_thrust_N[i] ** 2 * a @ cov @ a.T
    return out


def thruster_alignment_axes(case: StudyCase) -> np.ndarray:
    """Two orthonormal axes normal to each thruster's nominal direction (issue 12).

    A misalignment (3.8) is a small rotation δ_i normal to f_i; the filter estimates its
    two components ``δ_i = a_i e_a + b_i e_b`` on these axes: ``e_a`` is f_i crossed with
    the body axis least aligned with it, normalised, and ``e_b = f_i × e_a``.

    Parameters
    ----------
    case : StudyCase
        Nominal thruster directions.

    Returns
    -------
    ndarray, shape (12, 3, 2)
        Columns e_a, e_b of each thruster.
    """
    dirs = case.thrusters.force_directions
    out = np.zeros((dirs.shape[0], 3, 2))
    for i, f in enumerate(dirs):
        e_a = np.cross(f, np.eye(3)[int(np.argmin(np.abs(f)))])
        e_a /= np.linalg.norm(e_a)
        out[i, :, 0] = e_a
        out[i, :, 1] = np.cross(f, e_a)
    return out


def thruster_alignment_torque(case: StudyCase) -> np.ndarray:
    """Body torque of each thruster per unit opening and unit misalignment angle (issue 12).

    To first order a thruster rotated by δ normal to f delivers ``F (f + δ × f)`` (3.8),
    so the torque error at opening u is ``F u r × (δ × f) = F u A δ`` with
    ``A = -[r×][f×]`` (as in :func:`thruster_error_psd`); on the axes of
    :func:`thruster_alignment_axes`, ``F A [e_a e_b]``.

    Parameters
    ----------
    case : StudyCase
        Nominal thruster geometry.

    Returns
    -------
    ndarray, shape (12, 3, 2)
        N m per unit opening per rad.
    """
    thr = case.thrusters
    axes = thruster_alignment_axes(case)
    out = np.zeros_like(axes)
    for i in range(thr.count):
        a = -_cross_matrix(thr.positions_m[i]) @ _cross_matrix(thr.force_directions[i])
        out[i] = thr.max_thrust_N[i] * a @ axes[i]
    return out


def _cross_matrix(v: np.ndarray) -> np.ndarray:
    return np.array([[0.0, -v[2], v[1]], [v[2], 0.0, -v[0]], [-v[1], v[0], 0.0]])


def _model(case: StudyCase, design: FdiDesign) -> EstimatorModel:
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
    if design.estimate_inertia:
        # θ: a random walk from 0 with the prior of Table 5.3 (issue 12)
        q = np.pad(q, (0, 3))
        q[14:17, 14:17] = design.inertia_random_walk_per_sqrt_s**2 * np.eye(3)
        p0 = np.concatenate([p0, [case.uncertainty.inertia_rel_sigma**2] * 3])
    if design.estimate_thruster_alignment:
        # δ_i: constants from 0; Table 5.3 draws an angle of σ about an axis uniform in
        # the plane normal to f_i, so each of the two components has the variance σ²/2
        q = np.pad(q, (0, 2 * thr.count))
        sigma_thr = np.deg2rad(case.uncertainty.thruster_misalignment_deg)
        p0 = np.concatenate([p0, [sigma_thr**2 / 2.0] * (2 * thr.count)])
    if design.estimate_rate_unit_alignment:
        # ε: a constant from 0; the table draws an angle of σ about an axis uniform on the
        # sphere (aocs.model.uncertainty), so each component has the variance σ²/3
        q = np.pad(q, (0, 3))
        sigma_rmu = np.deg2rad(case.uncertainty.rmu_misalignment_deg)
        p0 = np.concatenate([p0, [sigma_rmu**2 / 3.0] * 3])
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
        design=design,
        thruster_error_psd=thruster_error_psd(case, design.thruster_error_correlation_s),
        alignment_torque=thruster_alignment_torque(case),
    )


@per_case(("simulation", "spacecraft", "wheels", "thrusters", "sensors", "fdi", "uncertainty"))
def estimator_model(
    case: StudyCase, design: FdiDesign = FDI_DESIGNS[DEFAULT_DESIGN]
) -> EstimatorModel:
    """Return the filter matrices of a study case (cached per parameter set).

    Parameters
    ----------
    case : StudyCase
        The study case; only nominal values are used (and, for a design that estimates
        the inertia, the uncertainty table's inertia σ as the prior).
    design : FdiDesign, default the thesis' design
        The FDI design (:data:`aocs.fdi.designs.FDI_DESIGNS`).

    Returns
    -------
    EstimatorModel
        Q (4.19), R (4.24), P0 (4.30) and the nominal model terms of (4.17).
    """
    return _model(case, design)
