"""Quaternion, Gibbs-vector and Euler-angle algebra (2.3, 3.1.3, 4.1.3).

Conventions (shared/study-case.md, "Frames, conventions"):

- quaternions are scalar last, ``q = [q1, q2, q3, q4]`` with ``q4`` the scalar part;
- ``q`` describes the body frame with respect to the inertial frame; its attitude matrix
  ``A(q)`` maps inertial components to body components, ``v_B = A(q) v_I``;
- the product ``q ⊗ p`` composes attitude matrices in natural order,
  ``A(q ⊗ p) = A(q) A(p)``, so that the kinematics are ``q̇ = ½ W(ω) q`` with W of (3.20)
  and the attitude error sits on the left, ``q = δq ⊗ q̂`` (4.8);
- Euler angles are the intrinsic X-Y-Z sequence of the body w.r.t. the inertial frame.

In terms of ``scipy.spatial.transform.Rotation`` (which is tested in
``tests/test_quaternion.py``): ``Rotation.from_quat(q)`` is the active rotation that turns
the inertial axes into the body axes, ``A(q) = Rotation.from_quat(q).as_matrix().T``,
``q ⊗ p`` equals ``Rotation.from_quat(p) * Rotation.from_quat(q)``, and the Euler angles
equal ``Rotation.from_quat(q).as_euler("XYZ")``.

All functions are numba-jitted and take plain float arrays.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

__all__ = [
    "quat_multiply",
    "quat_multiply_into",
    "quat_conjugate",
    "quat_normalize",
    "quat_normalize_into",
    "attitude_matrix",
    "omega_matrix",
    "quat_derivative",
    "gibbs_to_quat",
    "gibbs_to_quat_into",
    "quat_to_gibbs",
    "quat_to_euler_xyz",
    "quat_to_euler_xyz_into",
    "euler_xyz_to_quat",
    "euler_xyz_to_quat_into",
    "axis_angle_quat",
    "rotate_about_axis",
    "rotate_about_axis_into",
    "wrap_angle",
    "quats_to_euler_xyz",
    "error_angles_xyz",
    "attitude_error_angles",
    "attitude_error_angles_into",
]


@njit(cache=True, error_model="numpy")
def quat_multiply(q: np.ndarray, p: np.ndarray) -> np.ndarray:
    """Quaternion product ``q ⊗ p`` with ``A(q ⊗ p) = A(q) A(p)`` (3.14, 4.8).

    Parameters
    ----------
    q, p : ndarray, shape (4,)
        Quaternions, scalar last.

    Returns
    -------
    ndarray, shape (4,)
        ``[q4 p_v + p4 q_v - q_v × p_v, q4 p4 - q_v · p_v]``.
    """
    out = np.empty(4)
    quat_multiply_into(q, p, out)
    return out


@njit(cache=True, error_model="numpy")
def quat_multiply_into(q: np.ndarray, p: np.ndarray, out: np.ndarray) -> None:
    """:func:`quat_multiply` into ``out`` (not ``q`` or ``p`` itself), allocating nothing.

    Parameters
    ----------
    q, p : ndarray, shape (4,)
        Quaternions, scalar last.
    out : ndarray, shape (4,)
        ``q ⊗ p``.
    """
    out[0] = q[3] * p[0] + p[3] * q[0] - (q[1] * p[2] - q[2] * p[1])
    out[1] = q[3] * p[1] + p[3] * q[1] - (q[2] * p[0] - q[0] * p[2])
    out[2] = q[3] * p[2] + p[3] * q[2] - (q[0] * p[1] - q[1] * p[0])
    out[3] = q[3] * p[3] - (q[0] * p[0] + q[1] * p[1] + q[2] * p[2])


@njit(cache=True, error_model="numpy")
def quat_conjugate(q: np.ndarray) -> np.ndarray:
    """Conjugate ``q*``, the inverse of a unit quaternion (4.12).

    Parameters
    ----------
    q : ndarray, shape (4,)
        Quaternion, scalar last.

    Returns
    -------
    ndarray, shape (4,)
        ``[-q_v, q4]``.
    """
    out = np.empty(4)
    out[0] = -q[0]
    out[1] = -q[1]
    out[2] = -q[2]
    out[3] = q[3]
    return out


@njit(cache=True, error_model="numpy")
def quat_normalize(q: np.ndarray) -> np.ndarray:
    """Return ``q / ‖q‖`` with a non-negative scalar part (2.1: ``‖q‖ = 1``).

    Parameters
    ----------
    q : ndarray, shape (4,)
        Quaternion, scalar last, non-zero.

    Returns
    -------
    ndarray, shape (4,)
        Unit quaternion representing the same attitude.
    """
    out = np.empty(4)
    quat_normalize_into(q, out)
    return out


@njit(cache=True, error_model="numpy")
def quat_normalize_into(q: np.ndarray, out: np.ndarray) -> None:
    """:func:`quat_normalize` (2.1) into ``out``, which may be ``q``.

    Parameters
    ----------
    q : ndarray, shape (4,)
        Quaternion, scalar last, non-zero.
    out : ndarray, shape (4,)
        Receives the unit quaternion with a non-negative scalar part.
    """
    n = math.sqrt(q[0] * q[0] + q[1] * q[1] + q[2] * q[2] + q[3] * q[3])
    if q[3] < 0.0:
        n = -n
    for i in range(4):
        out[i] = q[i] / n


@njit(cache=True, error_model="numpy")
def attitude_matrix(q: np.ndarray) -> np.ndarray:
    """Attitude matrix ``A(q)``: body components of an inertial vector, ``v_B = A v_I``.

    Parameters
    ----------
    q : ndarray, shape (4,)
        Unit quaternion, scalar last.

    Returns
    -------
    ndarray, shape (3, 3)
        ``(q4² - ‖q_v‖²) I + 2 q_v q_vᵀ - 2 q4 [q_v ×]``.
    """
    x, y, z, w = q[0], q[1], q[2], q[3]
    a = np.empty((3, 3))
    a[0, 0] = w * w + x * x - y * y - z * z
    a[0, 1] = 2.0 * (x * y + w * z)
    a[0, 2] = 2.0 * (x * z - w * y)
    a[1, 0] = 2.0 * (x * y - w * z)
    a[1, 1] = w * w - x * x + y * y - z * z
    a[1, 2] = 2.0 * (y * z + w * x)
    a[2, 0] = 2.0 * (x * z + w * y)
    a[2, 1] = 2.0 * (y * z - w * x)
    a[2, 2] = w * w - x * x - y * y + z * z
    return a


@njit(cache=True, error_model="numpy")
def omega_matrix(w: np.ndarray) -> np.ndarray:
    """Kinematics matrix ``W(ω)`` of (3.20).

    Parameters
    ----------
    w : ndarray, shape (3,)
        Body angular rate, rad/s.

    Returns
    -------
    ndarray, shape (4, 4)
        ``[[-[ω×], ω], [-ωᵀ, 0]]``.
    """
    m = np.zeros((4, 4))
    m[0, 1] = w[2]
    m[0, 2] = -w[1]
    m[0, 3] = w[0]
    m[1, 0] = -w[2]
    m[1, 2] = w[0]
    m[1, 3] = w[1]
    m[2, 0] = w[1]
    m[2, 1] = -w[0]
    m[2, 3] = w[2]
    m[3, 0] = -w[0]
    m[3, 1] = -w[1]
    m[3, 2] = -w[2]
    return m


@njit(cache=True, error_model="numpy")
def quat_derivative(q: np.ndarray, w: np.ndarray) -> np.ndarray:
    """Attitude kinematics ``q̇ = ½ W(ω) q`` (3.19, 4.10).

    Parameters
    ----------
    q : ndarray, shape (4,)
        Quaternion, scalar last.
    w : ndarray, shape (3,)
        Body angular rate, rad/s.

    Returns
    -------
    ndarray, shape (4,)
        Time derivative of ``q``, 1/s.
    """
    out = np.empty(4)
    out[0] = 0.5 * (w[2] * q[1] - w[1] * q[2] + w[0] * q[3])
    out[1] = 0.5 * (-w[2] * q[0] + w[0] * q[2] + w[1] * q[3])
    out[2] = 0.5 * (w[1] * q[0] - w[0] * q[1] + w[2] * q[3])
    out[3] = 0.5 * (-w[0] * q[0] - w[1] * q[1] - w[2] * q[2])
    return out


@njit(cache=True, error_model="numpy")
def gibbs_to_quat(g: np.ndarray) -> np.ndarray:
    """Unit quaternion of a Gibbs vector, ``δq(g) = [g, 1] / sqrt(1 + ‖g‖²)`` (2.3, 4.13).

    Parameters
    ----------
    g : ndarray, shape (3,)
        Gibbs vector (``tan(θ/2)`` times the rotation axis).

    Returns
    -------
    ndarray, shape (4,)
        Quaternion, scalar last.
    """
    out = np.empty(4)
    gibbs_to_quat_into(g, out)
    return out


@njit(cache=True, error_model="numpy")
def gibbs_to_quat_into(g: np.ndarray, out: np.ndarray) -> None:
    """:func:`gibbs_to_quat` into ``out``, allocating nothing (issue 13).

    Parameters
    ----------
    g : ndarray, shape (3,)
        Gibbs vector.
    out : ndarray, shape (4,)
        Unit quaternion, scalar last.
    """
    n = 1.0 / math.sqrt(1.0 + g[0] * g[0] + g[1] * g[1] + g[2] * g[2])
    out[0] = g[0] * n
    out[1] = g[1] * n
    out[2] = g[2] * n
    out[3] = n


@njit(cache=True, error_model="numpy")
def quat_to_gibbs(q: np.ndarray) -> np.ndarray:
    """Gibbs vector of a quaternion, ``g = q_v / q4`` (2.2, 4.12).

    Parameters
    ----------
    q : ndarray, shape (4,)
        Quaternion, scalar last, with ``q4 ≠ 0``.

    Returns
    -------
    ndarray, shape (3,)
        Gibbs vector.
    """
    out = np.empty(3)
    out[0] = q[0] / q[3]
    out[1] = q[1] / q[3]
    out[2] = q[2] / q[3]
    return out


@njit(cache=True, error_model="numpy")
def quat_to_euler_xyz(q: np.ndarray) -> np.ndarray:
    """Intrinsic X-Y-Z Euler angles of the body w.r.t. the inertial frame (3.1.3).

    The body axes are reached from the inertial axes by a rotation ``φ`` about X, then
    ``θ`` about the new Y, then ``ψ`` about the new Z.

    Parameters
    ----------
    q : ndarray, shape (4,)
        Unit quaternion, scalar last.

    Returns
    -------
    ndarray, shape (3,)
        ``[φ, θ, ψ]`` in rad, ``φ, ψ ∈ (-π, π]``, ``θ ∈ [-π/2, π/2]``.
    """
    out = np.empty(3)
    quat_to_euler_xyz_into(q, out)
    return out


@njit(cache=True, error_model="numpy")
def quat_to_euler_xyz_into(q: np.ndarray, out: np.ndarray) -> None:
    """:func:`quat_to_euler_xyz` into ``out``, allocating nothing (issue 13).

    Only the five elements of :func:`attitude_matrix` the angles need are formed, by the
    same expressions.

    Parameters
    ----------
    q : ndarray, shape (4,)
        Unit quaternion, scalar last.
    out : ndarray, shape (3,)
        ``[φ, θ, ψ]``, rad.
    """
    x, y, z, w = q[0], q[1], q[2], q[3]
    a00 = w * w + x * x - y * y - z * z
    a10 = 2.0 * (x * y - w * z)
    a20 = 2.0 * (x * z + w * y)
    a21 = 2.0 * (y * z - w * x)
    a22 = w * w - x * x - y * y + z * z
    # R = A^T = Rx(φ) Ry(θ) Rz(ψ); R[0,2] = sin θ, R[1,2] = -sin φ cos θ, ...
    s = a20
    if s > 1.0:
        s = 1.0
    elif s < -1.0:
        s = -1.0
    out[0] = math.atan2(-a21, a22)
    out[1] = math.asin(s)
    out[2] = math.atan2(-a10, a00)


@njit(cache=True, error_model="numpy")
def euler_xyz_to_quat(e: np.ndarray) -> np.ndarray:
    """Quaternion of intrinsic X-Y-Z Euler angles (inverse of :func:`quat_to_euler_xyz`).

    Parameters
    ----------
    e : ndarray, shape (3,)
        ``[φ, θ, ψ]``, rad.

    Returns
    -------
    ndarray, shape (4,)
        Unit quaternion, scalar last.
    """
    # q = qz ⊗ qy ⊗ qx (A = Rzᵀ Ryᵀ Rxᵀ: the first rotation is the rightmost factor),
    out = np.empty(4)
    euler_xyz_to_quat_into(e, out)
    return out


@njit(cache=True, error_model="numpy")
def euler_xyz_to_quat_into(e: np.ndarray, out: np.ndarray) -> None:
    """:func:`euler_xyz_to_quat` into ``out``, allocating nothing (issue 13).

    Parameters
    ----------
    e : ndarray, shape (3,)
        ``[φ, θ, ψ]``, rad.
    out : ndarray, shape (4,)
        The quaternion, scalar last.
    """
    # multiplied out
    cx, sx = math.cos(0.5 * e[0]), math.sin(0.5 * e[0])
    cy, sy = math.cos(0.5 * e[1]), math.sin(0.5 * e[1])
    cz, sz = math.cos(0.5 * e[2]), math.sin(0.5 * e[2])
    out[0] = sx * cy * cz + cx * sy * sz
    out[1] = cx * sy * cz - sx * cy * sz
    out[2] = cx * cy * sz + sx * sy * cz
    out[3] = cx * cy * cz - sx * sy * sz


@njit(cache=True, error_model="numpy")
def axis_angle_quat(axis: np.ndarray, angle: float) -> np.ndarray:
    """Quaternion of a right-hand rotation of the frame by ``angle`` about unit ``axis``.

    Parameters
    ----------
    axis : ndarray, shape (3,)
        Unit rotation axis.
    angle : float
        Rotation angle, rad.

    Returns
    -------
    ndarray, shape (4,)
        ``[sin(angle/2) axis, cos(angle/2)]``.
    """
    s = math.sin(0.5 * angle)
    out = np.empty(4)
    out[0] = axis[0] * s
    out[1] = axis[1] * s
    out[2] = axis[2] * s
    out[3] = math.cos(0.5 * angle)
    return out


@njit(cache=True, error_model="numpy")
def rotate_about_axis(v: np.ndarray, axis: np.ndarray, angle: float) -> np.ndarray:
    """Rotate vector ``v`` by ``angle`` about unit ``axis`` (Rodrigues): θ(·, ε) of (3.8).

    The misalignment function θ(v, ε) of (3.8), (3.13) and (3.15) is this rotation with
    a fixed axis normal to the unit's nominal direction.

    Parameters
    ----------
    v : ndarray, shape (3,)
        Vector to rotate.
    axis : ndarray, shape (3,)
        Unit rotation axis.
    angle : float
        Rotation angle, rad.

    Returns
    -------
    ndarray, shape (3,)
        ``v cos ε + (k × v) sin ε + k (k · v)(1 - cos ε)``.
    """
    out = np.empty(3)
    rotate_about_axis_into(v, axis, angle, out)
    return out


@njit(cache=True, error_model="numpy")
def rotate_about_axis_into(v: np.ndarray, axis: np.ndarray, angle: float, out: np.ndarray) -> None:
    """:func:`rotate_about_axis` into ``out`` (not ``v`` itself), allocating nothing.

    Parameters
    ----------
    v, axis : ndarray, shape (3,)
        Vector and unit axis.
    angle : float
        Rotation angle, rad.
    out : ndarray, shape (3,)
        The rotated vector.
    """
    c = math.cos(angle)
    s = math.sin(angle)
    kv = axis[0] * v[0] + axis[1] * v[1] + axis[2] * v[2]
    out[0] = v[0] * c + (axis[1] * v[2] - axis[2] * v[1]) * s + axis[0] * kv * (1.0 - c)
    out[1] = v[1] * c + (axis[2] * v[0] - axis[0] * v[2]) * s + axis[1] * kv * (1.0 - c)
    out[2] = v[2] * c + (axis[0] * v[1] - axis[1] * v[0]) * s + axis[2] * kv * (1.0 - c)


@njit(cache=True, error_model="numpy")
def wrap_angle(x: float) -> float:
    """Wrap an angle difference to ``(-π, π]`` (Euler residuals, 4.35).

    Parameters
    ----------
    x : float
        Angle, rad.

    Returns
    -------
    float
        The equivalent angle in ``(-π, π]``.
    """
    return x - 2.0 * math.pi * math.ceil((x - math.pi) / (2.0 * math.pi))


@njit(cache=True, error_model="numpy")
def quats_to_euler_xyz(qs: np.ndarray) -> np.ndarray:
    """Row-wise :func:`quat_to_euler_xyz` of an array of quaternions.

    Parameters
    ----------
    qs : ndarray, shape (m, 4)
        Unit quaternions, scalar last.

    Returns
    -------
    ndarray, shape (m, 3)
        Intrinsic X-Y-Z Euler angles, rad.
    """
    out = np.empty((qs.shape[0], 3))
    for i in range(qs.shape[0]):
        out[i] = quat_to_euler_xyz(qs[i])
    return out


@njit(cache=True, error_model="numpy")
def error_angles_xyz(qs: np.ndarray, q_refs: np.ndarray) -> np.ndarray:
    """Row-wise :func:`attitude_error_angles` (the pointing error of a run's trace).

    Parameters
    ----------
    qs, q_refs : ndarray, shape (m, 4)
        Attitudes and references, scalar last.

    Returns
    -------
    ndarray, shape (m, 3)
        Error angles about body X, Y, Z, rad.
    """
    out = np.empty((qs.shape[0], 3))
    for i in range(qs.shape[0]):
        out[i] = attitude_error_angles(qs[i], q_refs[i])
    return out


@njit(cache=True, error_model="numpy")
def attitude_error_angles(q: np.ndarray, q_ref: np.ndarray) -> np.ndarray:
    """Body-frame error angles of ``q`` w.r.t. ``q_ref``: X-Y-Z Euler of ``q ⊗ q_ref*``.

    The controller's input (5.1.3): with ``q = δq ⊗ q_ref`` (error on the left, 4.8)
    this is the rotation from the reference to the actual body frame, about body axes.

    Parameters
    ----------
    q, q_ref : ndarray, shape (4,)
        Attitude and reference, scalar last.

    Returns
    -------
    ndarray, shape (3,)
        Error angles about body X, Y, Z, rad.
    """
    out = np.empty(3)
    attitude_error_angles_into(q, q_ref, np.empty((2, 4)), out)
    return out


@njit(cache=True, error_model="numpy")
def attitude_error_angles_into(
    q: np.ndarray, q_ref: np.ndarray, work: np.ndarray, out: np.ndarray
) -> None:
    """:func:`attitude_error_angles` into ``out``, allocating nothing (issue 13).

    Parameters
    ----------
    q, q_ref : ndarray, shape (4,)
        Attitude and reference, scalar last.
    work : ndarray, shape (2, 4)
        Work array.
    out : ndarray, shape (3,)
        Error angles about body X, Y, Z, rad.
    """
    conj = work[0]
    conj[0] = -q_ref[0]
    conj[1] = -q_ref[1]
    conj[2] = -q_ref[2]
    conj[3] = q_ref[3]
    quat_multiply_into(q, conj, work[1])
    quat_to_euler_xyz_into(work[1], out)
