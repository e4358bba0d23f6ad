"""Hybrid EKF/MEKF of the FDI system (4.1.2-4.1.4), as jitted kernels.

State (4.16): ``x̂ = [δg (3), ω (3), ω_w (4), T_f (4)]`` with the global attitude ``q̂``
kept beside it (4.8): δg is estimated by the MEKF and reset to zero after every update
(4.25)-(4.26); ω, ω_w and T_f by the EKF. The filter is continuous-discrete: the state
is propagated with the model (4.17) by RK4, the covariance with ``Φ = e^{F Δt}`` and the
discrete process noise ``Q_d`` of the PSD ``Q`` (4.18)-(4.19); the measurements (4.21)
update it. Because R is diagonal the 13 scalar measurements are processed one after the
other (the two trackers' readings of the same angle as one scalar of their information
sum), which equals the batch update (4.23)-(4.24) in exact arithmetic and costs O(n²)
instead of a 13×13 inverse. A filter of :data:`BATCH_UPDATE_STATES` states or more (the
robust designs' misalignment states, issue 12) takes the ten scalars as one batch through
the Cholesky factor of their 10×10 S instead, which reads and writes its large P once.

The names follow the textbook: ``F`` Jacobian, ``Phi`` transition, ``P`` covariance,
``Q`` process noise PSD, ``Qd`` its discrete form, ``R`` measurement noise (diagonal),
``K`` gain, ``S`` innovation variance.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from aocs.core.dimensions import N_MEASUREMENTS, N_STATES, N_TRUTH_STATES
from aocs.core.dynamics import rk4_step_into
from aocs.core.quaternion import (
    gibbs_to_quat_into,
    quat_multiply_into,
    quat_normalize_into,
)

__all__ = [
    "MEASURED_STATE",
    "UPDATE_WORK_ROWS",
    "filter_jacobian",
    "filter_jacobian_into",
    "estimated_inertia",
    "estimated_inertia_into",
    "inertia_jacobian",
    "inertia_jacobian_into",
    "jacobian_structure",
    "process_noise_structure",
    "transition_pattern",
    "transition_matrix",
    "transition_matrix_into",
    "discrete_process_noise",
    "discrete_process_noise_into",
    "propagate_state",
    "propagate_state_into",
    "propagate_covariance",
    "propagate_covariance_into",
    "attitude_measurement",
    "attitude_measurement_into",
    "rate_unit_prediction",
    "rate_unit_prediction_into",
    "padded_jacobian",
    "measurement_update",
    "measurement_update_into",
]

#: The states with a non-zero row of F (δg, ω, ω_w; 4.17): from T_f on every state is a
#: random walk or a constant, so Φ's rows from here on are the identity's (issue 13).
N_EVOLVING_STATES = 10

#: From this many filter states on, :func:`measurement_update` takes its ten scalars as one
#: batch (:func:`_batch_update`), below it one after the other: the batch reads and
#: writes P once instead of ten times but has a fixed cost of its own (S's Cholesky
#: factor, the triangular solves). Timed here on random P (best of three, 20 000 calls):
#: 14 states 1.5 µs against 2.0, 20 states 2.6 against 2.7, 24 states 3.8 against 3.1,
#: 44 states 8.2 against 6.1 with row views, 4.7 indexed as now (environment-notes item
#: 137).
BATCH_UPDATE_STATES = 21

#: Rows of :func:`measurement_update`'s work array: six for the rate unit's rows and the
#: reset, then the batch's W (10 rows; the scalar updates keep P hᵀ in the first), S's
#: Cholesky factor (10) and its e and R (1 each).
UPDATE_WORK_ROWS = 6 + 2 * (N_MEASUREMENTS - 3) + 2

#: State index each scalar measurement observes (H is a selection matrix, 4.24):
#: δg of tracker 1 and 2, the RMU rate, the four tachometers.
MEASURED_STATE = np.array([0, 1, 2, 0, 1, 2, 3, 4, 5, 6, 7, 8, 9])


@njit(cache=True, error_model="numpy")
def _mv3(a: np.ndarray, v: np.ndarray) -> np.ndarray:
    """``a @ v`` for a (3, n) matrix, written out (BLAS calls cost more at this size)."""
    out = np.zeros(3)
    for i in range(3):
        acc = 0.0
        for j in range(v.shape[0]):
            acc += a[i, j] * v[j]
        out[i] = acc
    return out


# inlined by numba: a call left in the caller keeps its arguments' reference counts
@njit(cache=True, error_model="numpy", inline="always")
def _row_dot(a: np.ndarray, i: int, v: np.ndarray) -> float:
    """``(a @ v)[i]``, summed as :func:`_mv3` sums it."""
    acc = 0.0
    for j in range(v.shape[0]):
        acc += a[i, j] * v[j]
    return acc


# inlined by numba: a call left in the caller keeps its arguments' reference counts
@njit(cache=True, error_model="numpy", inline="always")
def _row_dot_sum(a: np.ndarray, i: int, u: np.ndarray, v: np.ndarray) -> float:
    """``(a @ (u + v))[i]``, summed as :func:`_mv3` sums it."""
    acc = 0.0
    for j in range(u.shape[0]):
        acc += a[i, j] * (u[j] + v[j])
    return acc


# inlined by numba: a call left in the caller keeps its arguments' reference counts
@njit(cache=True, error_model="numpy", inline="always")
def _row_dot3(a: np.ndarray, i: int, v0: float, v1: float, v2: float) -> float:
    """``(a @ [v0, v1, v2])[i]``, summed as :func:`_mv3` sums it."""
    acc = 0.0
    acc += a[i, 0] * v0
    acc += a[i, 1] * v1
    acc += a[i, 2] * v2
    return acc


@njit(cache=True, error_model="numpy")
def filter_jacobian_into(
    w: np.ndarray,
    wheel_speed: np.ndarray,
    inertia: np.ndarray,
    inertia_inv: np.ndarray,
    wheel_axes: np.ndarray,
    wheel_inertia: float,
    f: np.ndarray,
    scratch: np.ndarray,
) -> None:
    """:func:`filter_jacobian` into ``f``, allocating nothing (issue 13).

    Only the non-zeros of :func:`jacobian_structure` in the first 14 rows and columns
    are written; every other element of ``f`` keeps what it held (zeros, or the inertia
    columns of :func:`inertia_jacobian_into`).

    Parameters
    ----------
    w, wheel_speed, inertia, inertia_inv, wheel_axes, wheel_inertia
        As for :func:`filter_jacobian`.
    f : ndarray, shape (n, n), n >= 14
        Output F.
    scratch : ndarray, shape (2, 3, 3)
        Work array.
    """
    # attitude error: -[ω×] δg + ½ δω
    f[0, 1] = w[2]
    f[0, 2] = -w[1]
    f[1, 0] = -w[2]
    f[1, 2] = w[0]
    f[2, 0] = w[1]
    f[2, 1] = -w[0]
    for i in range(3):
        f[i, 3 + i] = 0.5
    # H = J ω + J_w M ω_w, as _mv3 sums it
    h0 = 0.0
    h1 = 0.0
    h2 = 0.0
    for j in range(3):
        h0 += inertia[0, j] * w[j]
        h1 += inertia[1, j] * w[j]
        h2 += inertia[2, j] * w[j]
    m0 = 0.0
    m1 = 0.0
    m2 = 0.0
    for j in range(4):
        m0 += wheel_axes[0, j] * wheel_speed[j]
        m1 += wheel_axes[1, j] * wheel_speed[j]
        m2 += wheel_axes[2, j] * wheel_speed[j]
    h0 += wheel_inertia * m0
    h1 += wheel_inertia * m1
    h2 += wheel_inertia * m2
    # [H×] - [ω×] J
    g = scratch[0]
    g[0, 0] = 0.0
    g[0, 1] = -h2
    g[0, 2] = h1
    g[1, 0] = h2
    g[1, 1] = 0.0
    g[1, 2] = -h0
    g[2, 0] = -h1
    g[2, 1] = h0
    g[2, 2] = 0.0
    wx = scratch[1]  # [ω×]
    wx[0, 0] = 0.0
    wx[0, 1] = -w[2]
    wx[0, 2] = w[1]
    wx[1, 0] = w[2]
    wx[1, 1] = 0.0
    wx[1, 2] = -w[0]
    wx[2, 0] = -w[1]
    wx[2, 1] = w[0]
    wx[2, 2] = 0.0
    for i in range(3):
        for j in range(3):
            for k in range(3):
                g[i, j] -= wx[i, k] * inertia[k, j]
    for i in range(3):
        for j in range(3):
            a = 0.0
            for k in range(3):
                a += inertia_inv[i, k] * g[k, j]
            f[3 + i, 3 + j] = a
    for i in range(3):
        for j in range(4):
            a = 0.0  # (J⁻¹ [ω×] M)_ij, with J⁻¹ [ω×] summed first as before
            b = 0.0
            for k in range(3):
                jwx = 0.0
                for c in range(3):
                    jwx += inertia_inv[i, c] * wx[c, k]
                a += jwx * wheel_axes[k, j]
                b += inertia_inv[i, k] * wheel_axes[k, j]
            f[3 + i, 6 + j] = -a * wheel_inertia
            f[3 + i, 10 + j] = -b
    for i in range(4):
        f[6 + i, 10 + i] = 1.0 / wheel_inertia


@njit(cache=True, error_model="numpy")
def filter_jacobian(
    w: np.ndarray,
    wheel_speed: np.ndarray,
    inertia: np.ndarray,
    inertia_inv: np.ndarray,
    wheel_axes: np.ndarray,
    wheel_inertia: float,
) -> np.ndarray:
    """Jacobian ``F = ∂f/∂x`` of the filter model (4.17)-(4.18) at ``δg = 0``.

    Blocks: ``∂δġ/∂δg = -[ω×]``, ``∂δġ/∂ω = ½ I`` (the full linearisation of the attitude
    error; the thesis' f omits the ½ δω coupling), ``∂ω̇/∂ω = J⁻¹([H×] - [ω×] J)`` with
    ``H = J ω + M J_w ω_w``, ``∂ω̇/∂ω_w = -J⁻¹ [ω×] M J_w``, ``∂ω̇/∂T_f = -J⁻¹ M``,
    ``∂ω̇_w/∂T_f = I / J_w``; T_f is a random walk.

    Parameters
    ----------
    w : ndarray, shape (3,)
        Estimated body rate ω̂, rad/s.
    wheel_speed : ndarray, shape (4,)
        Estimated wheel speeds ω̂_w, rad/s.
    inertia, inertia_inv : ndarray, shape (3, 3)
        Nominal J and its inverse.
    wheel_axes : ndarray, shape (3, 4)
        Nominal spin axes M.
    wheel_inertia : float
        J_w, kg m^2.

    Returns
    -------
    ndarray, shape (14, 14)
        F.
    """
    f = np.zeros((N_STATES, N_STATES))
    filter_jacobian_into(
        w, wheel_speed, inertia, inertia_inv, wheel_axes, wheel_inertia, f, np.empty((2, 3, 3))
    )
    return f


@njit(cache=True, error_model="numpy")
def estimated_inertia(inertia: np.ndarray, theta: np.ndarray) -> np.ndarray:
    """The filter's inertia ``Ĵ = J_0 + diag(θ̂ ∘ diag J_0)`` of the inertia states (issue 12).

    The second campaign scales the diagonal inertias, ``J(i,i) = (1 + δ_i) J_0(i,i)``
    (3.1.5); the robust filter estimates δ as θ̂.

    Parameters
    ----------
    inertia : ndarray, shape (3, 3)
        Nominal J_0.
    theta : ndarray, shape (3,)
        Estimated relative errors θ̂ of the diagonal.

    Returns
    -------
    ndarray, shape (3, 3)
        Ĵ.
    """
    j = inertia.copy()
    for a in range(3):
        j[a, a] = inertia[a, a] * (1.0 + theta[a])
    return j


@njit(cache=True, error_model="numpy")
def estimated_inertia_into(
    inertia: np.ndarray, theta: np.ndarray, out: np.ndarray, out_inv: np.ndarray
) -> None:
    """:func:`estimated_inertia` and its inverse into ``out``, ``out_inv`` (issue 13).

    The inverse is the adjugate over the determinant, written out: numba's
    ``np.linalg.inv`` (LAPACK, with its copies and work arrays) cost more than the
    rest of a robust step's bookkeeping. Ĵ is positive definite and, with θ̂ bounded
    (``FdiDesign.inertia_bound``), as well conditioned as J_0.

    Parameters
    ----------
    inertia : ndarray, shape (3, 3)
        Nominal J_0.
    theta : ndarray, shape (3,)
        θ̂.
    out, out_inv : ndarray, shape (3, 3)
        Ĵ and Ĵ⁻¹.
    """
    for a in range(3):
        for b in range(3):
            out[a, b] = inertia[a, b]
        out[a, a] = inertia[a, a] * (1.0 + theta[a])
    j = out
    c00 = j[1, 1] * j[2, 2] - j[1, 2] * j[2, 1]
    c01 = j[1, 2] * j[2, 0] - j[1, 0] * j[2, 2]
    c02 = j[1, 0] * j[2, 1] - j[1, 1] * j[2, 0]
    det = j[0, 0] * c00 + j[0, 1] * c01 + j[0, 2] * c02
    out_inv[0, 0] = c00 / det
    out_inv[1, 0] = c01 / det
    out_inv[2, 0] = c02 / det
    out_inv[0, 1] = (j[0, 2] * j[2, 1] - j[0, 1] * j[2, 2]) / det
    out_inv[1, 1] = (j[0, 0] * j[2, 2] - j[0, 2] * j[2, 0]) / det
    out_inv[2, 1] = (j[0, 1] * j[2, 0] - j[0, 0] * j[2, 1]) / det
    out_inv[0, 2] = (j[0, 1] * j[1, 2] - j[0, 2] * j[1, 1]) / det
    out_inv[1, 2] = (j[0, 2] * j[1, 0] - j[0, 0] * j[1, 2]) / det
    out_inv[2, 2] = (j[0, 0] * j[1, 1] - j[0, 1] * j[1, 0]) / det


@njit(cache=True, error_model="numpy")
def inertia_jacobian(
    f: np.ndarray,
    w: np.ndarray,
    wheel_speed: np.ndarray,
    friction: np.ndarray,
    external_torque: np.ndarray,
    wheel_command: np.ndarray,
    inertia: np.ndarray,
    inertia_inv: np.ndarray,
    nominal_diagonal: np.ndarray,
    wheel_axes: np.ndarray,
    wheel_inertia: float,
) -> np.ndarray:
    """The Jacobian with the three inertia states appended: ``F`` of 17 states (issue 12).

    A design with the rate-unit states pads it further (:func:`padded_jacobian`).

    From ``J ω̇ = τ - ω × (J ω + h)`` with ``∂J/∂θ_a = J_0(a,a) e_a e_aᵀ``:
    ``∂ω̇/∂θ_a = -J_0(a,a) J⁻¹ (ω̇_a e_a + ω_a ω × e_a)``, ω̇ of the model (4.17) at the
    estimate; θ is a random walk, so its rows are zero.

    Parameters
    ----------
    f : ndarray, shape (14, 14)
        :func:`filter_jacobian` at the estimate, with Ĵ.
    w, wheel_speed, friction : ndarray
        ω̂ (3), ω̂_w (4), T̂_f (4).
    external_torque : ndarray, shape (3,)
        Commanded thruster torque plus T_D, N m.
    wheel_command : ndarray, shape (4,)
        u, N m.
    inertia, inertia_inv : ndarray, shape (3, 3)
        Ĵ (:func:`estimated_inertia`) and its inverse.
    nominal_diagonal : ndarray, shape (3,)
        diag J_0.
    wheel_axes : ndarray, shape (3, 4)
        Nominal M.
    wheel_inertia : float
        J_w.

    Returns
    -------
    ndarray, shape (17, 17)
        F of the 17-state filter.
    """
    n0 = f.shape[0]
    out = np.zeros((n0 + 3, n0 + 3))
    out[:n0, :n0] = f
    inertia_jacobian_into(
        out,
        w,
        wheel_speed,
        friction,
        external_torque,
        wheel_command,
        inertia,
        inertia_inv,
        nominal_diagonal,
        wheel_axes,
        wheel_inertia,
    )
    return out


@njit(cache=True, error_model="numpy")
def inertia_jacobian_into(
    f: np.ndarray,
    w: np.ndarray,
    wheel_speed: np.ndarray,
    friction: np.ndarray,
    external_torque: np.ndarray,
    wheel_command: np.ndarray,
    inertia: np.ndarray,
    inertia_inv: np.ndarray,
    nominal_diagonal: np.ndarray,
    wheel_axes: np.ndarray,
    wheel_inertia: float,
) -> None:
    """The inertia columns of :func:`inertia_jacobian` into ``f``, allocating nothing.

    Writes ``F[3:6, 14:17]``, ``∂ω̇/∂θ``; nothing else of ``f`` changes (issue 13).

    Parameters
    ----------
    f : ndarray, shape (n, n), n >= 17
        F of the 14 states already in place (:func:`filter_jacobian_into`).
    w, wheel_speed, friction, external_torque, wheel_command, inertia, inertia_inv, \
nominal_diagonal, wheel_axes, wheel_inertia
        As for :func:`inertia_jacobian`.
    """
    n0 = N_STATES
    # h = Ĵ ω + J_w M ω_w, T_rw = M (u + T̂_f) and ω̇, summed as _mv3 sums them
    h0 = _row_dot(inertia, 0, w) + wheel_inertia * _row_dot(wheel_axes, 0, wheel_speed)
    h1 = _row_dot(inertia, 1, w) + wheel_inertia * _row_dot(wheel_axes, 1, wheel_speed)
    h2 = _row_dot(inertia, 2, w) + wheel_inertia * _row_dot(wheel_axes, 2, wheel_speed)
    tau0 = external_torque[0] - _row_dot_sum(wheel_axes, 0, wheel_command, friction)
    tau1 = external_torque[1] - _row_dot_sum(wheel_axes, 1, wheel_command, friction)
    tau2 = external_torque[2] - _row_dot_sum(wheel_axes, 2, wheel_command, friction)
    tau0 -= w[1] * h2 - w[2] * h1
    tau1 -= w[2] * h0 - w[0] * h2
    tau2 -= w[0] * h1 - w[1] * h0
    wd0 = _row_dot3(inertia_inv, 0, tau0, tau1, tau2)
    wd1 = _row_dot3(inertia_inv, 1, tau0, tau1, tau2)
    wd2 = _row_dot3(inertia_inv, 2, tau0, tau1, tau2)
    for a in range(3):
        # v = ω̇_a e_a + ω_a (ω × e_a)
        e0 = 1.0 if a == 0 else 0.0
        e1 = 1.0 if a == 1 else 0.0
        e2 = 1.0 if a == 2 else 0.0
        v0 = wd0 if a == 0 else 0.0
        v1 = wd1 if a == 1 else 0.0
        v2 = wd2 if a == 2 else 0.0
        v0 += w[a] * (w[1] * e2 - w[2] * e1)
        v1 += w[a] * (w[2] * e0 - w[0] * e2)
        v2 += w[a] * (w[0] * e1 - w[1] * e0)
        for i in range(3):
            f[3 + i, n0 + a] = -nominal_diagonal[a] * _row_dot3(inertia_inv, i, v0, v1, v2)


@njit(cache=True, error_model="numpy")
def add_alignment_torque(
    openings: np.ndarray, alignment_torque: np.ndarray, x: np.ndarray, a0: int, out: np.ndarray
) -> None:
    """Add the estimated thruster misalignments' torque to ``out`` (3.8, issue 12).

    ``Σ_i u_i F_i A_i [e_a e_b] δ̂_i`` (:func:`aocs.fdi.estimator.thruster_alignment_torque`),
    the first-order torque error of the estimated misalignments at the openings: (4.17)'s
    thruster torque on the estimated geometry.

    Parameters
    ----------
    openings : ndarray, shape (12,)
        Openings of the step.
    alignment_torque : ndarray, shape (12, 3, 2)
        Torque per unit opening and unit angle about each misalignment axis, N m.
    x : ndarray, shape (n,)
        Filter state; the misalignment angles of thruster i at ``a0 + 2 i``, ``a0 + 2 i + 1``.
    a0 : int
        Index of the first misalignment state.
    out : ndarray, shape (3,)
        The nominal thruster torque, to which the error is added, N m.
    """
    for i in range(alignment_torque.shape[0]):
        u = openings[i]
        if u > 0.0:
            for j in range(3):
                out[j] += u * (
                    alignment_torque[i, j, 0] * x[a0 + 2 * i]
                    + alignment_torque[i, j, 1] * x[a0 + 2 * i + 1]
                )


@njit(cache=True, error_model="numpy")
def alignment_jacobian_into(
    f: np.ndarray,
    openings: np.ndarray,
    alignment_torque: np.ndarray,
    inertia_inv: np.ndarray,
    a0: int,
) -> None:
    """The misalignment columns of F, ``∂ω̇/∂δ_i = Ĵ⁻¹ u_i F_i A_i [e_a e_b]`` (issue 12).

    Zero while thruster i is closed: a misalignment is seen only when its thruster fires.

    Parameters
    ----------
    f : ndarray, shape (n, n)
        Jacobian F; its ω rows in the misalignment columns are written.
    openings : ndarray, shape (12,)
        Openings of the step.
    alignment_torque : ndarray, shape (12, 3, 2)
        As for :func:`add_alignment_torque`.
    inertia_inv : ndarray, shape (3, 3)
        The filter's Ĵ⁻¹.
    a0 : int
        Index of the first misalignment state.
    """
    for i in range(alignment_torque.shape[0]):
        u = openings[i]
        for c in range(2):
            for a in range(3):
                if u == 0.0:  # most steps most thrusters are closed: no product
                    f[3 + a, a0 + 2 * i + c] = 0.0
                    continue
                acc = 0.0
                for b in range(3):
                    acc += inertia_inv[a, b] * alignment_torque[i, b, c]
                f[3 + a, a0 + 2 * i + c] = u * acc


@njit(cache=True, error_model="numpy")
def active_columns_into(openings: np.ndarray, a0: int, n_dynamic: int, out: np.ndarray) -> int:
    """The columns the dynamic rows of F may hold this step, into ``out`` (issue 12).

    Every state the dynamics see, ascending, less the misalignment states of the thrusters
    closed this step (their columns of F are zero, :func:`alignment_jacobian_into`):
    :func:`transition_matrix_into` and the products after it then skip those zeros.

    Parameters
    ----------
    openings : ndarray, shape (12,)
        Openings of the step.
    a0 : int
        Index of the first misalignment state, -1 for a design without them.
    n_dynamic : int
        How many of the first states the dynamics see.
    out : ndarray of int64, shape (n_dynamic,)
        Receives the columns.

    Returns
    -------
    int
        How many of ``out`` are set.
    """
    count = 0
    for c in range(n_dynamic):
        if a0 >= 0 and a0 <= c < a0 + 2 * openings.shape[0] and openings[(c - a0) // 2] <= 0.0:
            continue
        out[count] = c
        count += 1
    return count


@njit(cache=True, error_model="numpy")
def jacobian_structure(n_states: int, constant_states: int = 0) -> np.ndarray:
    """Where F (4.18) can be non-zero: its blocks, from :func:`filter_jacobian` (issue 13).

    With the blocks g (δg, 0:3), w (ω, 3:6), s (ω_w, 6:10), t (T_f, 10:14) and i (θ,
    14:17, the inertia states of :func:`inertia_jacobian`): ``F_gg = -[ω×]``,
    ``F_gw = ½ I``, ``F_ww``, ``F_ws``, ``F_wt``, ``F_wi`` dense, ``F_st = I / J_w``;
    every other block is zero (T_f and θ are random walks, ω_w sees only T_f). The
    thrusters' misalignment states after θ (issue 12) are constants the body rate sees
    (:func:`alignment_jacobian_into`): ω rows only, like θ's. The last
    ``constant_states`` states (the rate unit's misalignment, issue 12) are constants
    the dynamics do not see: their rows and columns are zero.

    Parameters
    ----------
    n_states : int
        14 (4.16), more for a robust design: the blocks beyond 14 are θ's and the
        thrusters' misalignments, then the constants.
    constant_states : int, default 0
        How many of the last states are constants.

    Returns
    -------
    ndarray of bool, shape (n_states, n_states)
        True where F may be non-zero.

    Examples
    --------
    >>> int(jacobian_structure(14).sum()), int(jacobian_structure(17).sum())
    (46, 55)
    >>> int(jacobian_structure(20, constant_states=3).sum())
    55
    """
    s = np.zeros((n_states, n_states), dtype=np.bool_)
    for a in range(3):
        for b in range(3):
            s[a, b] = a != b  # -[ω×]
        s[a, 3 + a] = True  # ½ I
        for b in range(3, n_states - constant_states):
            s[3 + a, b] = True  # ω̇ on ω, ω_w, T_f (and θ)
    for w in range(4):
        s[6 + w, 10 + w] = True  # I / J_w
    return s


@njit(cache=True, error_model="numpy")
def process_noise_structure(n_states: int) -> np.ndarray:
    """Where Q (4.19) can be non-zero: block-diagonal over δg, ω, ω_w, T_f (and θ).

    The ω block is dense (the thruster term of the robust design, issue 12); the others
    are diagonal.

    Parameters
    ----------
    n_states : int
        14, 17 or 20.

    Returns
    -------
    ndarray of bool, shape (n_states, n_states)

    Examples
    --------
    >>> int(process_noise_structure(14).sum())
    20
    """
    s = np.zeros((n_states, n_states), dtype=np.bool_)
    for i in range(n_states):
        s[i, i] = True
    for a in range(3):
        for b in range(3):
            s[3 + a, 3 + b] = True
    return s


@njit(cache=True, error_model="numpy")
def transition_pattern(n_states: int, constant_states: int = 0) -> np.ndarray:
    """Where ``Φ = I + F Δt + (F Δt)²/2`` can be non-zero, from :func:`jacobian_structure`.

    Parameters
    ----------
    n_states : int
        14, 17 or 20.
    constant_states : int, default 0
        As for :func:`jacobian_structure`.

    Returns
    -------
    ndarray of bool, shape (n_states, n_states)

    Examples
    --------
    >>> int(transition_pattern(14).sum())  # of 196
    87
    """
    f = jacobian_structure(n_states, constant_states)
    s = np.zeros((n_states, n_states), dtype=np.bool_)
    for i in range(n_states):
        s[i, i] = True
        for k in range(n_states):
            if f[i, k]:
                s[i, k] = True
                for j in range(n_states):
                    if f[k, j]:
                        s[i, j] = True
    return s


@njit(cache=True, error_model="numpy")
def transition_matrix_into(f: np.ndarray, dt: float, active: np.ndarray, phi: np.ndarray) -> None:
    """Φ ≈ I + F Δt + (F Δt)²/2 of (4.18) into ``phi``, from F's blocks (issue 13).

    With the blocks of :func:`jacobian_structure` (g 0:3, w 3:6, s 6:10, t 10:14, θ
    14:17): a g row of F has entries in g and w only, a w row in w..θ, an s row one in t;
    the t, θ and constant rows are zero. So ``(F²)_g = Σ_{k<6} F_gk F_k``,
    ``(F²)_w = Σ_{k∈w} F_wk F_k`` plus ``F_{w,s} F_{s,t}`` in the t columns, and the
    rows from s on are those of ``I + F Δt``: about 150 products instead of a dense
    14×14×14 one. Only the first :data:`N_EVOLVING_STATES` rows are written: the later
    ones are the identity's whatever the step, so the caller sets them once.

    Parameters
    ----------
    f : ndarray, shape (n, n)
        Jacobian F on :func:`jacobian_structure`.
    dt : float
        Step, s.
    active : ndarray of int64
        The columns the dynamic rows of F may hold this step, ascending from 0, 1, 2:
        every state the dynamics see (14, 17 with θ, ...), less any thruster misalignment
        state whose thruster is closed (its column of F is zero, :func:`alignment_jacobian_into`);
        the rest are constants.
    phi : ndarray, shape (m, n), m >= 10
        Output: of Φ's first :data:`N_EVOLVING_STATES` rows, the entries that can be
        non-zero this step (g rows: the active columns; w rows: the active columns from
        the fourth on; s rows: their own column and their t column); every other entry
        is left as it is. Zero it once (or start from the identity) for the whole of Φ.
    """
    n_active = active.shape[0]
    h = 0.5 * dt * dt
    # each entry is written as (I)_ac + (F Δt + (F Δt)²/2)_ac, the identity's term first, so
    # that none of the ~440 entries the products never read (44 states, closed thrusters)
    # has to be cleared each step
    for a in range(3):  # g rows
        for t in range(n_active):
            c = active[t]
            acc = 0.0
            for k in range(6):
                acc += f[a, k] * f[k, c]
            phi[a, c] = (1.0 if c == a else 0.0) + (f[a, c] * dt + h * acc)
    for a in range(3, 6):  # w rows
        for t in range(3, n_active):
            c = active[t]
            acc = 0.0
            for k in range(3, 6):
                acc += f[a, k] * f[k, c]
            if 10 <= c < 14:
                acc += f[a, c - 4] * f[c - 4, c]
            phi[a, c] = (1.0 if c == a else 0.0) + (f[a, c] * dt + h * acc)
    for i in range(6, 10):  # s rows: (F²)_s = 0
        phi[i, i] = 1.0
        phi[i, i + 4] = f[i, i + 4] * dt


@njit(cache=True, error_model="numpy")
def discrete_process_noise_into(
    f: np.ndarray,
    q: np.ndarray,
    dt: float,
    active: np.ndarray,
    fq: np.ndarray,
    qd: np.ndarray,
) -> None:
    """Q_d of :func:`discrete_process_noise` into ``qd``, from the blocks (issue 13).

    ``Q_d ≈ Q Δt + (F Q + Q Fᵀ) Δt²/2 + F Q Fᵀ Δt³/3``. Q is block diagonal, dense in
    the ω block (:func:`process_noise_structure`), so ``G = F Q`` has rows g, w and s
    only (g: columns g, w; w: w..θ; s: t), and ``G Fᵀ`` is non-zero only where both
    states are in g, w or s: its g, w and s columns take 6, ``n_dynamic - 3`` and one
    product. Between two states from T_f on (F's zero rows) Q_d is ``Q Δt``, diagonal:
    only its diagonal is written there, the zeros off it never (the caller sets them
    once). The rows before are computed as their upper triangle and mirrored within their
    first :data:`N_EVOLVING_STATES` columns. Written is only what
    :func:`propagate_covariance_into` reads: those rows and the diagonal. Their columns
    for states without process noise (the misalignment constants) are zero whatever the
    step, and the block below them (``Q_d[i, j]`` for ``i`` from T_f on, ``j`` before
    it) is ``Q_d[j, i]`` by symmetry; neither is written (issue 12: at 44 states the two
    are about 600 stores a step that nothing reads).

    Parameters
    ----------
    f : ndarray, shape (n, n)
        Jacobian F on :func:`jacobian_structure`.
    q : ndarray, shape (n, n)
        Process noise PSD Q (4.19) on :func:`process_noise_structure`, symmetric.
    dt : float
        Step, s.
    active : ndarray of int64
        As for :func:`transition_matrix_into`.
    fq : ndarray, shape (m, n), m >= 10
        Work array: its first :data:`N_EVOLVING_STATES` rows receive those of G = F Q.
    qd : ndarray, shape (n, n)
        Output: Q_d's first :data:`N_EVOLVING_STATES` rows up to the last state with
        process noise, and its diagonal; every other entry is left as it is. Zero it once
        and it holds Q_d but for the block below those rows (zero instead of Q_d's
        transpose there).
    """
    n = f.shape[0]
    n_active = active.shape[0]
    # the states from the last with process noise on (the misalignment constants) have
    # none: Q_d is zero in their rows and columns (Q diagonal there, F's rows zero)
    n_noisy = n
    while n_noisy > N_EVOLVING_STATES and q[n_noisy - 1, n_noisy - 1] == 0.0:
        n_noisy -= 1
    for i in range(N_EVOLVING_STATES):
        for j in range(n_noisy):
            fq[i, j] = 0.0
    for a in range(3):  # g rows: F_gg Q_gg and ½ Q_ww
        for c in range(6):
            acc = 0.0
            for k in range(6):
                acc += f[a, k] * q[k, c]
            fq[a, c] = acc
    for a in range(3, 6):  # w rows: F_ww Q_ww, then F_w· Q_·· on the diagonal blocks
        for c in range(3, 6):
            acc = 0.0
            for k in range(3, 6):
                acc += f[a, k] * q[k, c]
            fq[a, c] = acc
        for t in range(6, n_active):
            c = active[t]
            if c >= n_noisy:
                break
            fq[a, c] = f[a, c] * q[c, c]
    for i in range(6, 10):  # s rows: F_st Q_tt
        fq[i, i + 4] = f[i, i + 4] * q[i + 4, i + 4]
    h2 = 0.5 * dt * dt
    h3 = dt**3 / 3.0
    # (F Q Fᵀ)_ij = Σ_k (F Q)_ik F_jk over row j's entries; in the g and w columns the
    # sums for all i are taken at once, term by term, so that they do not wait on each
    # other (one at a time waits out the add's latency at every term). They are summed in
    # Q_d's upper g-w block, which the loop after reads each of before it writes it: an
    # array made here would be one allocation a step (issue 13)
    for j in range(6):
        for i in range(j + 1):
            qd[i, j] = 0.0
    for j in range(3):
        for k in range(6):
            b = f[j, k]
            for i in range(j + 1):
                qd[i, j] += fq[i, k] * b
    for j in range(3, 6):
        for t in range(3, n_active):
            k = active[t]
            if k >= n_noisy:
                break
            b = f[j, k]
            for i in range(j + 1):
                qd[i, j] += fq[i, k] * b
    for i in range(N_EVOLVING_STATES):
        for j in range(i, N_EVOLVING_STATES):
            acc = qd[i, j] if j < 6 else fq[i, j + 4] * f[j, j + 4]
            v = q[i, j] * dt + (fq[i, j] + fq[j, i]) * h2 + acc * h3
            qd[i, j] = v
            qd[j, i] = v
        # from T_f on, G's rows and F's are zero: the same sum with those terms 0, a row
        # at a time, on views that start there (a loop from a start other than 0 indexes
        # through numba's negative-index check, which LLVM vectorises with gathers and
        # scatters: four times slower at 44 states, issue 12)
        qi, gi, di = q[i, N_EVOLVING_STATES:], fq[i, N_EVOLVING_STATES:], qd[i, N_EVOLVING_STATES:]
        for j in range(n_noisy - N_EVOLVING_STATES):
            di[j] = qi[j] * dt + (gi[j] + 0.0) * h2 + 0.0 * h3
    for i in range(N_EVOLVING_STATES, n):
        qd[i, i] = q[i, i] * dt


@njit(cache=True, error_model="numpy")
def propagate_covariance_into(
    p: np.ndarray,
    phi: np.ndarray,
    active: np.ndarray,
    qd: np.ndarray,
    m: np.ndarray,
) -> None:
    """``P ← Φ P Φᵀ + Q_d`` (4.18) in place, on Φ's blocks (issue 13).

    Φ from :func:`transition_matrix_into`: its g rows have entries in the active
    columns, its w rows from column 3 on, an s row two (its own and its t column), and
    every row from :data:`N_EVOLVING_STATES` on is the identity's. So ``M = Φ P`` is
    needed in the first rows only, the rows and columns of those states take
    ``M Φᵀ + Q_d`` (upper triangle, mirrored: symmetric by construction), and the block
    between the later states (frictions, θ, misalignments: random walks and constants)
    only adds Q_d's diagonal, without a product.

    Parameters
    ----------
    p : ndarray, shape (n, n)
        Covariance after the update; replaced by the predicted one.
    phi : ndarray, shape (m, n), m >= 10
        Transition Φ, or its first :data:`N_EVOLVING_STATES` rows (the only ones read).
    active : ndarray of int64
        As for :func:`transition_matrix_into`.
    qd : ndarray, shape (n, n)
        Discrete process noise, symmetric; between two states from T_f on only its
        diagonal is read (:func:`discrete_process_noise_into`).
    m : ndarray, shape (m, n), m >= 10
        Work array: its first :data:`N_EVOLVING_STATES` rows receive those of ``Φ P``.
    """
    n = p.shape[0]
    n_active = active.shape[0]
    for i in range(6):
        lo = 0 if i < 3 else 3
        mi = m[i]
        for j in range(n):
            mi[j] = 0.0
        # four rows of P per pass over M's row (the same sums, term by term, with a
        # quarter of the stores: the pass is bound by them)
        t = lo
        while t + 4 <= n_active:
            k0, k1, k2, k3 = active[t], active[t + 1], active[t + 2], active[t + 3]
            a0, a1, a2, a3 = phi[i, k0], phi[i, k1], phi[i, k2], phi[i, k3]
            p0, p1, p2, p3 = p[k0], p[k1], p[k2], p[k3]
            for j in range(n):
                mi[j] = (((mi[j] + a0 * p0[j]) + a1 * p1[j]) + a2 * p2[j]) + a3 * p3[j]
            t += 4
        while t < n_active:
            k = active[t]
            a = phi[i, k]
            pk = p[k]
            for j in range(n):
                mi[j] += a * pk[j]
            t += 1
    for i in range(6, 10):
        a = phi[i, i]
        b = phi[i, i + 4]
        for j in range(n):
            m[i, j] = a * p[i, j] + b * p[i + 4, j]
    # the g and w columns, (M Φᵀ)_ij = Σ_t M_ik Φ_jk over Φ's active columns: summed for
    # all i at once, term by term, so that the sums do not wait on each other (one sum at
    # a time waits out the add's latency at every term); summed in P's upper g-w block,
    # which nothing reads once M is made (an array made here: an allocation a step)
    for j in range(6):
        for i in range(j + 1):
            p[i, j] = qd[i, j]
        lo = 0 if j < 3 else 3
        for t in range(lo, n_active):
            k = active[t]
            b = phi[j, k]
            for i in range(j + 1):
                p[i, j] += m[i, k] * b
    for i in range(1, 6):
        for j in range(i):
            p[i, j] = p[j, i]
    for i in range(N_EVOLVING_STATES):
        for j in range(max(i, 6), N_EVOLVING_STATES):
            acc = qd[i, j] + (m[i, j] * phi[j, j] + m[i, j + 4] * phi[j, j + 4])
            p[i, j] = acc
            p[j, i] = acc
        # on views that start at T_f: a loop from 10 would index through numba's
        # negative-index check, vectorised with gathers and scatters (discrete_process_noise_into)
        pi, qi, mi = p[i, N_EVOLVING_STATES:], qd[i, N_EVOLVING_STATES:], m[i, N_EVOLVING_STATES:]
        for j in range(n - N_EVOLVING_STATES):
            pi[j] = qi[j] + mi[j]
    # the later rows' first columns by symmetry, a row at a time
    for j in range(N_EVOLVING_STATES, n):
        for i in range(N_EVOLVING_STATES):
            p[j, i] = p[i, j]
        p[j, j] += qd[j, j]


@njit(cache=True, error_model="numpy")
def transition_matrix(f: np.ndarray, dt: float) -> np.ndarray:
    """Transition ``Φ = e^{F Δt} ≈ I + F Δt + (F Δt)² / 2`` (fast path of (4.18)).

    The truncation error against ``scipy.linalg.expm`` is bounded in
    ``tests/test_estimator.py`` for the run's largest rates.

    Parameters
    ----------
    f : ndarray, shape (n, n)
        Jacobian F.
    dt : float
        Step, s.

    Returns
    -------
    ndarray, shape (n, n)
        Φ.
    """
    a = f * dt
    phi = 0.5 * (a @ a)
    for i in range(f.shape[0]):
        phi[i, i] += 1.0
        for j in range(f.shape[0]):
            phi[i, j] += a[i, j]
    return phi


@njit(cache=True, error_model="numpy")
def discrete_process_noise(f: np.ndarray, q: np.ndarray, dt: float) -> np.ndarray:
    """Discrete process noise ``Q_d = ∫₀^Δt Φ(s) Q Φ(s)ᵀ ds`` to third order.

    ``Q_d ≈ Q Δt + (F Q + Q Fᵀ) Δt²/2 + F Q Fᵀ Δt³/3``: the expansion of van Loan's
    integral with ``Φ(s) ≈ I + F s`` (3.6 is its first term). The Δt³ term carries the
    friction random walk into the wheel speeds (``Δt/J_w`` is not small); the error is
    bounded in ``tests/test_estimator.py``.

    Parameters
    ----------
    f : ndarray, shape (n, n)
        Jacobian F.
    q : ndarray, shape (n, n)
        Process noise PSD Q (4.19).
    dt : float
        Step, s.

    Returns
    -------
    ndarray, shape (n, n)
        Q_d, symmetric.
    """
    fq = f @ q
    return q * dt + (fq + fq.T) * (0.5 * dt * dt) + (fq @ f.T) * (dt**3 / 3.0)


@njit(cache=True, error_model="numpy")
def propagate_state(
    q: np.ndarray,
    w: np.ndarray,
    wheel_speed: np.ndarray,
    friction: np.ndarray,
    thruster_torque: np.ndarray,
    wheel_command: np.ndarray,
    dt: float,
    inertia: np.ndarray,
    inertia_inv: np.ndarray,
    disturbance: np.ndarray,
    wheel_axes: np.ndarray,
    wheel_inertia: float,
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Propagate q̂, ω̂, ω̂_w over one step by RK4 with the inputs held (4.17), (4.20).

    ``ω̇ = J⁻¹ (T̂_thr + T_D - T̂_rw - ω × (J ω + ĥ))``, ``ω̇_w = (u + T̂_f) / J_w``,
    ``q̇ = ½ W(ω) q``; T̂_f is constant (random walk) and δg stays zero. These are the
    truth equations (3.10)-(3.19) with the friction held at T̂_f, so the truth model's
    :func:`aocs.core.dynamics.rk4_step` integrates them: no friction law, T̂_f in the
    place of the wheel torque noise.

    Parameters
    ----------
    q, w, wheel_speed, friction : ndarray
        q̂ (4), ω̂ (3), ω̂_w (4), T̂_f (4) after the update.
    thruster_torque : ndarray, shape (3,)
        T̂_thr of the commanded openings with nominal thrust and geometry, N m.
    wheel_command : ndarray, shape (4,)
        Commanded motor torques u, N m.
    dt : float
        Step, s.
    inertia, inertia_inv, disturbance, wheel_axes, wheel_inertia
        Nominal model: J, J⁻¹, T_D, M, J_w.

    Returns
    -------
    tuple of ndarray
        q̂, ω̂, ω̂_w at the end of the step.
    """
    x = np.empty(N_TRUTH_STATES)
    x[0:4] = q
    x[4:7] = w
    x[7:11] = wheel_speed
    external = thruster_torque + disturbance
    propagate_state_into(
        x,
        friction,
        external,
        wheel_command,
        dt,
        inertia,
        inertia_inv,
        wheel_axes,
        wheel_inertia,
        np.array([0.0, 0.0, 1.0]),
        np.ones((4, 2)),
        np.empty((5, N_TRUTH_STATES)),
    )
    return x[0:4].copy(), x[4:7].copy(), x[7:11].copy()


# inlined: a thin wrapper of rk4_step_into, whose call would cost an atomic reference
# count up and down for each of its array arguments every step (issue 13)
@njit(cache=True, error_model="numpy", inline="always")
def propagate_state_into(
    x: np.ndarray,
    friction: np.ndarray,
    external_torque: np.ndarray,
    wheel_command: np.ndarray,
    dt: float,
    inertia: np.ndarray,
    inertia_inv: np.ndarray,
    wheel_axes: np.ndarray,
    wheel_inertia: float,
    no_friction: np.ndarray,
    no_fault: np.ndarray,
    work: np.ndarray,
) -> None:
    """:func:`propagate_state` in place, allocating nothing (issue 13).

    Parameters
    ----------
    x : ndarray, shape (11,)
        ``[q̂, ω̂, ω̂_w]`` after the update; replaced by their values at the end of the
        step, q̂ with a non-negative scalar part.
    friction : ndarray, shape (4,)
        T̂_f, held.
    external_torque : ndarray, shape (3,)
        ``T̂_thr + T_D``, N m.
    wheel_command : ndarray, shape (4,)
        u, N m.
    dt, inertia, inertia_inv, wheel_axes, wheel_inertia
        As for :func:`propagate_state`.
    no_friction : ndarray, shape (3,)
        ``[0, 0, 1]``: ζ_c = ζ_v = 0, the friction law adds nothing.
    no_fault : ndarray, shape (4, 2)
        Ones: no friction fault factors.
    work : ndarray, shape (5, 11)
        Work array of :func:`aocs.core.dynamics.rk4_step_into`.
    """
    rk4_step_into(
        x,
        dt,
        external_torque,
        wheel_command,
        friction,
        inertia,
        inertia_inv,
        wheel_axes,
        wheel_inertia,
        no_friction,
        no_fault,
        work,
        x,
    )
    if x[3] < 0.0:
        for i in range(4):
            x[i] = -x[i]


@njit(cache=True, error_model="numpy")
def propagate_covariance(p: np.ndarray, phi: np.ndarray, qd: np.ndarray) -> np.ndarray:
    """Covariance propagation ``P ← Φ P Φᵀ + Q_d`` (4.18), symmetrised.

    Parameters
    ----------
    p : ndarray, shape (n, n)
        Covariance after the update.
    phi : ndarray, shape (n, n)
        Transition Φ.
    qd : ndarray, shape (n, n)
        Discrete process noise.

    Returns
    -------
    ndarray, shape (n, n)
        Predicted covariance.
    """
    u = phi @ p @ phi.T  # 14×14 products: BLAS beats written-out loops here
    n = p.shape[0]
    out = np.empty((n, n))
    for i in range(n):
        for j in range(i, n):
            v = 0.5 * (u[i, j] + u[j, i]) + 0.5 * (qd[i, j] + qd[j, i])
            out[i, j] = v
            out[j, i] = v
    return out


@njit(cache=True, error_model="numpy")
def attitude_measurement(q_meas: np.ndarray, q_hat: np.ndarray) -> np.ndarray:
    """Attitude-error measurement ``δg_m = ⟨q_m ⊗ q̂⁻¹⟩_v / ⟨q_m ⊗ q̂⁻¹⟩_s`` (4.22).

    Parameters
    ----------
    q_meas : ndarray, shape (4,)
        Star-tracker attitude.
    q_hat : ndarray, shape (4,)
        Predicted global attitude q̂⁻.

    Returns
    -------
    ndarray, shape (3,)
        Gibbs vector of the measured attitude error.
    """
    out = np.empty(3)
    attitude_measurement_into(q_meas, q_hat, np.empty((2, 4)), out)
    return out


@njit(cache=True, error_model="numpy")
def attitude_measurement_into(
    q_meas: np.ndarray, q_hat: np.ndarray, work: np.ndarray, out: np.ndarray
) -> None:
    """:func:`attitude_measurement` into ``out``, allocating nothing (issue 13), (4.22).

    Parameters
    ----------
    q_meas, q_hat : ndarray, shape (4,)
        As for :func:`attitude_measurement`.
    work : ndarray, shape (2, 4)
        Work array.
    out : ndarray, shape (3,)
        δg_m.
    """
    conj = work[0]
    conj[0] = -q_hat[0]
    conj[1] = -q_hat[1]
    conj[2] = -q_hat[2]
    conj[3] = q_hat[3]
    quat_multiply_into(q_meas, conj, work[1])
    for a in range(3):
        out[a] = work[1, a] / work[1, 3]


@njit(cache=True, error_model="numpy")
def rate_unit_prediction(w: np.ndarray, misalignment: np.ndarray) -> np.ndarray:
    """The rate unit's predicted measurement ``ω + ε × ω``: (3.15) to first order in ε.

    Parameters
    ----------
    w : ndarray, shape (3,)
        Estimated body rate ω̂, rad/s.
    misalignment : ndarray, shape (3,)
        Estimated misalignment rotation vector ε̂ (angle times axis), rad.

    Returns
    -------
    ndarray, shape (3,)
        Predicted rate-unit reading, rad/s.
    """
    out = np.empty(3)
    rate_unit_prediction_into(w, misalignment, out)
    return out


@njit(cache=True, error_model="numpy")
def rate_unit_prediction_into(w: np.ndarray, misalignment: np.ndarray, out: np.ndarray) -> None:
    """:func:`rate_unit_prediction` into ``out``, shape (3,), allocating nothing (issue 13)."""
    out[0] = w[0] + misalignment[1] * w[2] - misalignment[2] * w[1]
    out[1] = w[1] + misalignment[2] * w[0] - misalignment[0] * w[2]
    out[2] = w[2] + misalignment[0] * w[1] - misalignment[1] * w[0]


@njit(cache=True, error_model="numpy")
def padded_jacobian(f: np.ndarray, n_states: int) -> np.ndarray:
    """F with zero rows and columns appended up to ``n_states``: constant states.

    The rate-unit states ε (issue 12) are constants the dynamics (4.17) do not see.

    Parameters
    ----------
    f : ndarray, shape (m, m)
        Jacobian of the first m states.
    n_states : int
        The filter's state count, ``>= m``.

    Returns
    -------
    ndarray, shape (n_states, n_states)
    """
    m = f.shape[0]
    if m == n_states:
        return f
    out = np.zeros((n_states, n_states))
    out[:m, :m] = f
    return out


@njit(cache=True, error_model="numpy")
def _rate_unit_row(
    x: np.ndarray, a: int, r0: int, rows: np.ndarray, row: int, idx: np.ndarray
) -> float:
    """H row of rate-unit axis a with the misalignment states at r0, and the prediction.

    ``h_a = ω_a + (ε × ω)_a``: ``∂h_a/∂ω = e_a + [ε×]_a``, ``∂h_a/∂ε = -[ω×]_a``. The
    row's six entries go to ``rows[row, 0:6]``, their states to ``idx``.
    """
    w0, w1, w2 = x[3], x[4], x[5]
    e0, e1, e2 = x[r0], x[r0 + 1], x[r0 + 2]
    for b in range(3):
        idx[b] = 3 + b
        idx[3 + b] = r0 + b
    if a == 0:
        rows[row, 0], rows[row, 1], rows[row, 2] = 1.0, -e2, e1
        rows[row, 3], rows[row, 4], rows[row, 5] = 0.0, w2, -w1
        return w0 + e1 * w2 - e2 * w1
    if a == 1:
        rows[row, 0], rows[row, 1], rows[row, 2] = e2, 1.0, -e0
        rows[row, 3], rows[row, 4], rows[row, 5] = -w2, 0.0, w0
        return w1 + e2 * w0 - e0 * w2
    rows[row, 0], rows[row, 1], rows[row, 2] = -e1, e0, 1.0
    rows[row, 3], rows[row, 4], rows[row, 5] = w1, -w0, 0.0
    return w2 + e0 * w1 - e1 * w0


@njit(cache=True, error_model="numpy")
def _batch_update(
    x: np.ndarray,
    p: np.ndarray,
    z: np.ndarray,
    r_diag: np.ndarray,
    rate_unit_states: int,
    idx: np.ndarray,
    work: np.ndarray,
) -> None:
    """The update (4.23)-(4.24) of the ten scalars as one batch, through S's Cholesky factor.

    With ``S = H P Hᵀ + R = L Lᵀ``, ``W = L⁻¹ H P`` and ``e = L⁻¹ ν``:
    ``x ← x + Wᵀ e`` (= K ν) and ``P ← P - Wᵀ W`` (= P - K S Kᵀ), the sequential scalars'
    result in exact arithmetic. For a large filter it is cheaper: each element of P is
    read and written once for all ten rows instead of once per scalar (issue 12). The rows
    are those of :func:`measurement_update`: the trackers' information-weighted mean on
    δg, the rate unit (six entries with its misalignment states: :func:`measurement_update`
    leaves their H rows in ``work`` rows 3-5, their states in ``idx`` and their predictions
    in row 1, from :func:`_rate_unit_row` at the prior), the four tachometers. Arrays are indexed
    element by element, never by row views: each view costs an atomic reference count up
    and down, which here cost more than the arithmetic. ``work`` (:data:`UPDATE_WORK_ROWS`
    rows) holds W from its row 6 on, then L, e and the rows' R: with nothing allocated
    and nothing called, numba's reference-count pruning removes the pairs of every
    argument too (issue 12).
    """
    n = x.shape[0]
    m = N_MEASUREMENTS - 3
    rate_rows = rate_unit_states >= 0
    w0 = 6  # W's first row in work; then L (m rows), e and R's diagonal
    l0 = w0 + m
    e_row = l0 + m
    r_row = e_row + 1
    for j in range(3):
        r1 = r_diag[j]
        r2 = r_diag[3 + j]
        work[r_row, j] = r1 * r2 / (r1 + r2)
        work[e_row, j] = (z[j] * r2 + z[3 + j] * r1) / (r1 + r2) - x[j]
        work[r_row, 3 + j] = r_diag[6 + j]
        work[e_row, 3 + j] = z[6 + j] - (work[1, j] if rate_rows else x[3 + j])
    for j in range(4):
        work[r_row, 6 + j] = r_diag[9 + j]
        work[e_row, 6 + j] = z[9 + j] - x[6 + j]
    # H P (4.24), row by row of the symmetric P
    for i in range(m):
        if rate_rows and 3 <= i < 6:
            k0, k1, k2, k3, k4, k5 = idx[0], idx[1], idx[2], idx[3], idx[4], idx[5]
            r = i - 3
            h0, h1, h2 = work[3 + r, 0], work[3 + r, 1], work[3 + r, 2]
            h3, h4, h5 = work[3 + r, 3], work[3 + r, 4], work[3 + r, 5]
            for a in range(n):
                work[w0 + i, a] = (
                    (h0 * p[k0, a] + h1 * p[k1, a]) + (h2 * p[k2, a] + h3 * p[k3, a])
                ) + (h4 * p[k4, a] + h5 * p[k5, a])
        else:
            s = MEASURED_STATE[i + 3]
            for a in range(n):
                work[w0 + i, a] = p[s, a]
    # S = H P Hᵀ + R, its lower triangle, and its Cholesky factor L in place (10 × 10 by
    # hand: nothing allocated, no LAPACK call in the step loop)
    for i in range(m):
        for j in range(i + 1):
            if rate_rows and 3 <= j < 6:
                acc = 0.0
                for c in range(6):
                    acc += work[j, c] * work[w0 + i, idx[c]]
            else:
                acc = work[w0 + i, MEASURED_STATE[j + 3]]
            work[l0 + i, j] = acc
        work[l0 + i, i] += work[r_row, i]
    for j in range(m):
        d = work[l0 + j, j]
        for k in range(j):
            d -= work[l0 + j, k] * work[l0 + j, k]
        d = math.sqrt(d)
        work[l0 + j, j] = d
        for i in range(j + 1, m):
            v = work[l0 + i, j]
            for k in range(j):
                v -= work[l0 + i, k] * work[l0 + j, k]
            work[l0 + i, j] = v / d
    # W = L⁻¹ H P and e = L⁻¹ ν by forward substitution (W over H P, e over ν)
    for i in range(m):
        v = work[e_row, i]
        for k in range(i):
            lik = work[l0 + i, k]
            for a in range(n):
                work[w0 + i, a] -= lik * work[w0 + k, a]
            v -= lik * work[e_row, k]
        inv = 1.0 / work[l0 + i, i]
        for a in range(n):
            work[w0 + i, a] *= inv
        work[e_row, i] = v * inv
    # x + Wᵀ e and P - Wᵀ W in one pass over W's columns (two passes kept the reference
    # counts of x, P and work, issue 13), the ten rows' terms summed pairwise so that the
    # sums do not wait on each other, and each element of P read and written once
    e0, e1, e2, e3, e4 = (
        work[e_row, 0],
        work[e_row, 1],
        work[e_row, 2],
        work[e_row, 3],
        work[e_row, 4],
    )
    e5, e6, e7, e8, e9 = (
        work[e_row, 5],
        work[e_row, 6],
        work[e_row, 7],
        work[e_row, 8],
        work[e_row, 9],
    )
    for a in range(n):
        c0, c1, c2, c3, c4 = (
            work[w0, a],
            work[w0 + 1, a],
            work[w0 + 2, a],
            work[w0 + 3, a],
            work[w0 + 4, a],
        )
        c5, c6, c7, c8, c9 = (
            work[w0 + 5, a],
            work[w0 + 6, a],
            work[w0 + 7, a],
            work[w0 + 8, a],
            work[w0 + 9, a],
        )
        x[a] += (
            ((e0 * c0 + e1 * c1) + (e2 * c2 + e3 * c3))
            + ((e4 * c4 + e5 * c5) + (e6 * c6 + e7 * c7))
        ) + (e8 * c8 + e9 * c9)
        for b in range(n):
            p[a, b] -= (
                (
                    (c0 * work[w0, b] + c1 * work[w0 + 1, b])
                    + (c2 * work[w0 + 2, b] + c3 * work[w0 + 3, b])
                )
                + (
                    (c4 * work[w0 + 4, b] + c5 * work[w0 + 5, b])
                    + (c6 * work[w0 + 6, b] + c7 * work[w0 + 7, b])
                )
            ) + (c8 * work[w0 + 8, b] + c9 * work[w0 + 9, b])


@njit(cache=True, error_model="numpy")
def measurement_update(
    x: np.ndarray,
    p: np.ndarray,
    q_hat: np.ndarray,
    z: np.ndarray,
    r_diag: np.ndarray,
    wheel_command: np.ndarray,
    wheel_inertia: float,
    gamma: float,
    innovation: np.ndarray,
    innovation_var: np.ndarray,
    friction_sign_limit: float = math.inf,
    rate_unit_states: int = -1,
    work: np.ndarray | None = None,
    work_index: np.ndarray | None = None,
    q_out: np.ndarray | None = None,
) -> np.ndarray:
    """Measurement update (4.23)-(4.24), MEKF reset (4.25)-(4.26) and friction sign (4.27)-(4.29).

    ``x`` and ``p`` are updated in place. The 13 measurements are processed as scalar
    updates (R diagonal): for measurement j of state s, ``S = P_ss + R_j``,
    ``K = P[:, s] / S``, ``x ← x + K (z_j - x_s)``, ``P ← P - K Kᵀ S``. The two trackers'
    readings of the same δg_s (H = e_s for both) are one scalar, their information-
    weighted mean ``(z_1/R_1 + z_2/R_2) R`` with ``1/R = 1/R_1 + 1/R_2``: exactly the two
    sequential scalars, with one pass over P instead of two (issue 13). A filter of
    :data:`BATCH_UPDATE_STATES` states or more takes the ten scalars as one batch
    (:func:`_batch_update`), equal in exact arithmetic and cheaper there. Afterwards
    ``q̂ ← δq(δg) ⊗ q̂`` and ``δg ← 0``; each friction estimate takes the sign of (4.28),
    ``-sign(ĉ_i)`` with ``ĉ_i = u_i + T̂_f,i`` when the wheel momentum ``|J_w ω̂_w,i|`` is
    below γ, else ``-sign(ω̂_w,i)``, and the magnitude ``|T̂_f,i⁻| + sign · ΔT̂_f,i`` (4.29),
    as long as ``|T̂_f,i⁻|`` is within ``friction_sign_limit``, the largest friction can
    be: beyond it the estimate is not friction but a body torque the state has taken up,
    and flipping its sign (a jump of twice its size that P does not know of) makes the
    filter diverge; such an estimate keeps its plain update ``T̂_f,i⁻ + ΔT̂_f,i``.

    Parameters
    ----------
    x : ndarray, shape (14,)
        Predicted state (δg = 0); updated in place.
    p : ndarray, shape (14, 14)
        Predicted covariance; updated in place.
    q_hat : ndarray, shape (4,)
        Predicted global attitude.
    z : ndarray, shape (13,)
        Measurements (4.21): δg of both trackers (4.22), RMU rate, tachometer speeds.
    r_diag : ndarray, shape (13,)
        Diagonal of R (star-tracker variances divided by 4).
    wheel_command : ndarray, shape (4,)
        Last commanded motor torques u, N m (for ĉ of 4.28).
    wheel_inertia : float
        J_w, kg m^2.
    gamma : float
        Momentum threshold γ of (4.28), N m s.
    innovation, innovation_var : ndarray, shape (13,)
        Output: innovations ``z - H x̂⁻`` and their variances ``diag(H P⁻ Hᵀ + R)``.
    friction_sign_limit : float, default inf
        Largest friction estimate magnitude the sign logic (4.28) acts on, N m.
    rate_unit_states : int, default -1
        Index of the rate-unit misalignment states ε (issue 12), or -1 for none. With
        them the three rate-unit scalars predict ``ω̂ + ε̂ × ω̂`` (:func:`rate_unit_prediction`)
        and their H rows have six entries, all linearised at the prior, so that the
        sequence equals the batch EKF update.
    work : ndarray, shape (UPDATE_WORK_ROWS, n), optional
        Work array (:data:`UPDATE_WORK_ROWS`), so that a loop calling this every step
        allocates nothing for it (issue 13); allocated here if not given.
    work_index : ndarray of int64, shape (6,), optional
        Integer work array, likewise.
    q_out : ndarray, shape (4,), optional
        Receives q̂⁺ and is returned (it may be ``q_hat``); a new array when not given.

    Returns
    -------
    ndarray, shape (4,)
        Updated global attitude q̂⁺.
    """
    n = x.shape[0]
    if work is None:
        work = np.empty((UPDATE_WORK_ROWS, n))
    elif work.shape[0] < UPDATE_WORK_ROWS or work.shape[1] < n:
        raise ValueError("measurement_update: work must have UPDATE_WORK_ROWS rows of n states")
    if work_index is None:
        work_index = np.empty(6, dtype=np.int64)
    if q_out is None:
        q_out = np.empty(4)
    measurement_update_into(
        x, p, q_hat, z, r_diag, wheel_command, wheel_inertia, gamma, innovation,
        innovation_var, friction_sign_limit, rate_unit_states, work, work_index, q_out,
    )  # fmt: skip
    return q_out


@njit(cache=True, error_model="numpy")
def measurement_update_into(
    x: np.ndarray,
    p: np.ndarray,
    q_hat: np.ndarray,
    z: np.ndarray,
    r_diag: np.ndarray,
    wheel_command: np.ndarray,
    wheel_inertia: float,
    gamma: float,
    innovation: np.ndarray,
    innovation_var: np.ndarray,
    friction_sign_limit: float,
    rate_unit_states: int,
    work: np.ndarray,
    work_index: np.ndarray,
    q_out: np.ndarray,
) -> None:
    """:func:`measurement_update` (4.23)-(4.29) with its work arrays and q̂⁺'s given.

    What the step loop calls: every array given, nothing allocated, one exit and no
    raise, and the work rows indexed in place rather than through views but for ``P hᵀ``
    (work row 6). Each view and each argument's reference count that numba's pruning
    keeps costs an atomic count up and one down a step. With the optional arguments'
    checks in this function and the row views, 16 were kept. Now 9 are: the arguments',
    which stay as long as a call (:func:`_batch_update`) stands between entry and exit
    (issue 13, environment-notes 168).

    Parameters
    ----------
    x, p, q_hat, z, r_diag, wheel_command, wheel_inertia, gamma, innovation, innovation_var
        As for :func:`measurement_update`.
    friction_sign_limit : float
        As for :func:`measurement_update` (``math.inf``: the thesis' logic).
    rate_unit_states : int
        As for :func:`measurement_update` (-1: none).
    work : ndarray, shape (UPDATE_WORK_ROWS, n)
        Work array (:data:`UPDATE_WORK_ROWS` rows of at least n).
    work_index : ndarray of int64, shape (6,)
        Integer work array.
    q_out : ndarray, shape (4,)
        Receives q̂⁺; it may be ``q_hat``.
    """
    n = x.shape[0]
    # the work rows, indexed in place rather than through views (each view made costs an
    # atomic reference count up and one down, issue 13): row 0 the friction estimates
    # before the update, row 1 the rate unit's predictions, row 2 the states they are
    # linearised at, rows 3-5 their H rows; rows 1 and 2 then hold δq and δq ⊗ q̂⁻
    idx = work_index
    # the rate unit's rows with the misalignment states, linearised once at the prior:
    # the scalars then equal the batch EKF update (4.23)-(4.24) exactly
    if rate_unit_states >= 0:
        for a in range(3):
            work[1, a] = _rate_unit_row(x, a, rate_unit_states, work, 3 + a, idx)
        for c in range(6):
            work[2, c] = x[idx[c]]
    for j in range(N_MEASUREMENTS):
        s = MEASURED_STATE[j]
        if rate_unit_states >= 0 and 6 <= j < 9:
            var = 0.0
            for c in range(6):
                for d in range(6):
                    var += work[j - 3, c] * p[idx[c], idx[d]] * work[j - 3, d]
            innovation[j] = z[j] - work[1, j - 6]
            innovation_var[j] = var + r_diag[j]
        else:
            innovation[j] = z[j] - x[s]
            innovation_var[j] = p[s, s] + r_diag[j]
    for i in range(4):
        work[0, i] = x[10 + i]
    if n >= BATCH_UPDATE_STATES:
        _batch_update(x, p, z, r_diag, rate_unit_states, idx, work)
    else:
        # P hᵀ in work row 6, the batch's first W row, free here: nothing is allocated in
        # the step (issue 13). The compiler must assume the row may alias P; up to
        # BATCH_UPDATE_STATES the rank-one update is no slower for it (environment-notes 189)
        col = work[6]
        # both trackers measure δg_s with H = e_s and independent noise: their two scalars are
        # exactly one of the information-weighted mean, with 1/R = 1/R_1 + 1/R_2 (one
        # rank-one update of P instead of two)
        for j in range(3, N_MEASUREMENTS):
            s = MEASURED_STATE[j]
            if j < 6:
                r1 = r_diag[j - 3]
                r2 = r_diag[j]
                zj = (z[j - 3] * r2 + z[j] * r1) / (r1 + r2)
                rj = r1 * r2 / (r1 + r2)
            else:
                zj = z[j]
                rj = r_diag[j]
            if rate_unit_states >= 0 and 6 <= j < 9:
                r = j - 3  # its H row in work
                # against the state updated by the previous scalars; col = P hᵀ, by rows of
                # the symmetric P
                nu = zj - work[1, j - 6]
                for c in range(6):
                    nu -= work[r, c] * (x[idx[c]] - work[2, c])
                for a in range(n):
                    col[a] = 0.0
                for c in range(6):
                    hc = work[r, c]
                    k = idx[c]
                    for a in range(n):
                        col[a] += hc * p[k, a]
                ss = rj
                for c in range(6):
                    ss += work[r, c] * col[idx[c]]
            else:
                nu = zj - x[s]  # against the state updated by the previous scalars
                ss = p[s, s] + rj
                for a in range(n):
                    col[a] = p[s, a]
            for a in range(n):
                ka = col[a] / ss  # gain K_a
                x[a] += ka * nu
                for b in range(n):
                    p[a, b] -= ka * col[b]  # P - K Kᵀ S = P - P hᵀ h P / S, symmetric

    # MEKF reset (4.25)-(4.26)
    # into the work rows, the normalised result into q_out
    dq = work[1, 0:4]
    product = work[2, 0:4]
    gibbs_to_quat_into(x[0:3], dq)
    quat_multiply_into(dq, q_hat, product)
    quat_normalize_into(product, q_out)
    x[0] = 0.0
    x[1] = 0.0
    x[2] = 0.0
    # friction sign logic (4.27)-(4.29)
    for i in range(4):
        delta = x[10 + i] - work[0, i]
        if abs(wheel_inertia * x[6 + i]) < gamma:
            c_hat = wheel_command[i] + work[0, i]
            sgn = -math.copysign(1.0, c_hat)
        else:
            sgn = -math.copysign(1.0, x[6 + i])
        if abs(work[0, i]) <= friction_sign_limit:
            x[10 + i] = sgn * abs(work[0, i]) + delta
