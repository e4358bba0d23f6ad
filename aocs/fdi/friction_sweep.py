"""Sizing a wheel's friction fault by driving the wheel between two speeds (issue 14).

A friction fault (3.23) scales the two terms of (3.11), ``T_f = -m_c ζ_c tanh ω -
m_v ζ_v sign(ω) |ω|^p``. At the wheels' working speeds (40-70 rad/s in the study case)
the viscous term is 1-2 % of the Coulomb one and nearly constant, so a passive window sees
``m_c ζ_c + m_v ζ_v |ω̄|^p`` and little else: ``m_v``'s standard error stays at the size
of ``m_v`` itself however long the run (environment-notes, item 99). No estimator does
better than that information.

The sweep makes the information. Once an alarm is isolated to ``rw<i>_friction`` (Table
4.1), the four wheels move along the null space of the nominal axes (``M n = 0``: no
torque on the body, :func:`aocs.core.wheels.null_motion_torque`) so that the faulty wheel
holds a low speed for the first half of the rest of the run and a high one for the second
half, in its own direction of rotation (no zero crossing: the Coulomb term's sign stays),
the two as far apart as the other wheels' room below the speed limit allows
(:func:`speed_room`, :func:`plan_sweep`). The wheels' own motion (the attitude control's
momentum) changes that room while the sweep runs, so the high speed is set again at the
switch from the speeds measured there, and a wheel that nears its limit brings the
targets back into the room left (:func:`replanned_targets`). The torque difference per
unit ``m_v`` between the two speeds is ``ζ_v (ω₂^p − ω₁^p)``, measured against the
motor's white torque noise: two levels held equally long minimise ``m_v``'s variance for
a given time, as the two ends of the range do for a line's slope.

The wheel's own balance (3.11), ``J_w ω(k) = J_w ω(a) + Σ (u + T_f) Δt + noise``, is
then fitted over the whole sweep by :func:`aocs.fdi.wheel_faults.friction_factors` (the
same generalised least squares as the passive window's, on
:data:`SEGMENT_S` segments built from the traces by :func:`balance_segments`).

Examples
--------
>>> import numpy as np
>>> from aocs.fdi.friction_sweep import null_vector
>>> n = null_vector(np.array([[1.0, 0, 0, 1], [0, 1, 0, 1], [0, 0, 1, 1]]))
>>> np.round(n * 2, 6).tolist()
[-1.0, -1.0, -1.0, 1.0]
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass

import numpy as np
import scipy.linalg

from aocs.fdi.wheel_faults import friction_factors
from aocs.model.case import StudyCase

__all__ = [
    "LOW_SPEED_RAD_S",
    "SPEED_MARGIN",
    "GUARD",
    "TIME_CONSTANT_S",
    "TORQUE_LIMIT_NM",
    "SEGMENT_S",
    "FrictionSweep",
    "null_vector",
    "speed_room",
    "plan_sweep",
    "replanned_targets",
    "balance_segments",
    "size_friction",
]

#: The faulty wheel's lowest sweep speed, rad/s: clear of the Coulomb term's tanh
#: (|ω| > 3) and of the friction tests' γ band, near the study case's working speeds.
LOW_SPEED_RAD_S = 50.0
#: The share of the speed limit no wheel is planned to pass at the sweep's two speeds: the
#: rest is left to the attitude control's own wheel motion over the rest of the run.
SPEED_MARGIN = 0.7
#: The share of the speed limit at which a wheel's crossing re-plans the sweep
#: (:func:`replanned_targets`): well before the limit, where the wheel commanding would stop
#: driving the wheel and the attitude control lose that wheel's torque.
GUARD = 0.9
#: Time constant of the speed hold, s.
TIME_CONSTANT_S = 10.0
#: The largest null-space torque on the faulty wheel, N m: half the motor's 0.2 N m, the
#: other half left to the attitude control (whose commands stay far below it).
TORQUE_LIMIT_NM = 0.1
#: Segment of the balance fit, s.
SEGMENT_S = 10.0


@dataclass(frozen=True)
class FrictionSweep:
    """A friction sweep and what it found.

    Attributes
    ----------
    wheel : int
        1-based faulty wheel.
    start_step, switch_step : int
        First step of the low-speed hold and of the drive to the high speed.
    low_speed_rad_s, high_speed_rad_s : float
        The signed target speeds as planned at the start and (the high one) at the
        switch.
    replans : int
        Times a wheel near its limit changed the targets (:func:`replanned_targets`).
    coulomb, coulomb_sigma : float
        m̂_c and its standard error.
    viscous, viscous_sigma : float
        m̂_v and its standard error.
    n_segments : int
        Segments of the fit.
    """

    wheel: int
    start_step: int
    switch_step: int
    low_speed_rad_s: float
    high_speed_rad_s: float
    replans: int = 0
    coulomb: float = np.nan
    coulomb_sigma: float = np.nan
    viscous: float = np.nan
    viscous_sigma: float = np.nan
    n_segments: int = 0


def null_vector(axes: np.ndarray) -> np.ndarray:
    """The unit null vector ``n`` of the wheels' axes, ``M n = 0`` (5.2).

    Parameters
    ----------
    axes : ndarray, shape (3, 4)
        Spin axes M, one column a wheel.

    Returns
    -------
    ndarray, shape (4,)
        Unit vector, signed so that its last component is positive.

    Raises
    ------
    ValueError
        When the axes do not span the body (the null space is not one-dimensional).
    """
    m = np.asarray(axes, dtype=float)
    if m.shape != (3, 4):
        raise ValueError(f"axes must have shape (3, 4), got {m.shape}")
    space = scipy.linalg.null_space(m)
    if space.shape[1] != 1:
        raise ValueError(
            f"the four wheel axes must span the body: a null space of dimension 1, got "
            f"{space.shape[1]}"
        )
    n = space[:, 0]
    return n if n[-1] > 0 else -n


def speed_room(
    wheel: int, speeds_rad_s: np.ndarray, null: np.ndarray, speed_limit_rad_s: float
) -> tuple[float, float]:
    """The faulty wheel's speeds the null space can give it with every wheel in its room.

    Along the null space every wheel moves with the faulty one, ``ω(s) = ω₀ + s n``; the
    interval of ``s`` in which every wheel stays within :data:`SPEED_MARGIN` of the speed
    limit and the faulty wheel keeps its direction of rotation at
    :data:`LOW_SPEED_RAD_S` or more gives the faulty wheel's lowest and highest speed.

    Parameters
    ----------
    wheel : int
        1-based faulty wheel.
    speeds_rad_s : ndarray, shape (4,)
        The wheels' measured speeds.
    null : ndarray, shape (4,)
        The null vector (:func:`null_vector`).
    speed_limit_rad_s : float
        The wheels' speed limit.

    Returns
    -------
    tuple of float
        The signed low and high speed (``|low| <= |high|``); both the faulty wheel's
        present speed when no such interval exists (the wheels already beyond the margin
        in opposite directions of the null space): hold it where it is.

    Raises
    ------
    ValueError
        For a wheel outside 1-4, arrays of the wrong shape, or a null vector that does
        not move the wheel.
    """
    if not 1 <= wheel <= 4:
        raise ValueError(f"wheel must be 1-4, got {wheel}")
    w0 = np.asarray(speeds_rad_s, dtype=float)
    n = np.asarray(null, dtype=float)
    if w0.shape != (4,) or n.shape != (4,):
        raise ValueError(f"speeds_rad_s and null must have shape (4,), got {w0.shape}, {n.shape}")
    i = wheel - 1
    if abs(n[i]) < 1e-6:
        raise ValueError(f"wheel {wheel} does not move along the null space")
    sign = -1.0 if w0[i] < 0.0 else 1.0
    room = SPEED_MARGIN * speed_limit_rad_s
    low, high = -np.inf, np.inf  # the interval of s
    for j in range(4):
        if abs(n[j]) > 1e-12:  # |ω₀_j + s n_j| <= room
            ends = sorted(((-room - w0[j]) / n[j], (room - w0[j]) / n[j]))
            low, high = max(low, ends[0]), min(high, ends[1])
    # the faulty wheel: sign (ω₀_i + s n_i) >= LOW_SPEED_RAD_S
    bound = (LOW_SPEED_RAD_S - sign * w0[i]) / (sign * n[i])
    if sign * n[i] > 0.0:
        low = max(low, bound)
    else:
        high = min(high, bound)
    if low > high:
        low = high = 0.0  # no room: hold the wheel where it is
    ends = sorted((w0[i] + low * n[i], w0[i] + high * n[i]), key=abs)
    return float(ends[0]), float(ends[1])


def plan_sweep(
    wheel: int,
    start_step: int,
    speeds_rad_s: np.ndarray,
    n_steps: int,
    null: np.ndarray,
    speed_limit_rad_s: float,
) -> FrictionSweep:
    """The two speed holds over the rest of the run, as planned at its start.

    The low speed of :func:`speed_room` at the start is held for the first half of the
    rest of the run, its high speed for the second. The wheels' own motion changes their
    room meanwhile: :func:`replanned_targets` sets the high speed again at the switch
    from the speeds measured there, and steps in when a wheel nears its limit.

    Parameters
    ----------
    wheel : int
        1-based faulty wheel.
    start_step : int
        The step from which the sweep may act (the isolation is known).
    speeds_rad_s : ndarray, shape (4,)
        The wheels' measured speeds there.
    n_steps : int
        Steps of the run.
    null : ndarray, shape (4,)
        The null vector (:func:`null_vector`); the faulty wheel must move along it.
    speed_limit_rad_s : float
        The wheels' speed limit.

    Returns
    -------
    FrictionSweep
        The plan, magnitudes not yet known.

    Raises
    ------
    ValueError
        For a start outside the run, and as :func:`speed_room`.
    """
    if not 0 <= start_step < n_steps:
        raise ValueError(f"start_step must be in [0, {n_steps}), got {start_step}")
    low, high = speed_room(wheel, speeds_rad_s, null, speed_limit_rad_s)
    switch = start_step + (n_steps - start_step) // 2
    return FrictionSweep(wheel, int(start_step), int(switch), low, high)


def replanned_targets(
    plan: FrictionSweep,
    targets: np.ndarray,
    measured_rad_s: np.ndarray,
    null: np.ndarray,
    speed_limit_rad_s: float,
    after_step: int,
) -> tuple[np.ndarray, int] | None:
    """The first change the wheels' own motion asks of a sweep's targets, or None.

    Read on the run the targets made, from ``after_step`` on, the first of:

    - the switch, if its high speed is not yet the one :func:`speed_room` gives for the
      speeds measured there: the targets from the switch on become it;
    - a step at which a wheel's measured speed crosses :data:`GUARD` of the limit upward:
      from there every target is brought into the room the speeds measured there leave
      (its magnitude clipped to :func:`speed_room`'s low and high speeds).

    Causal: a change at step k reads only the measurements up to k, and the run up to k is
    the same whatever the targets after it.

    Parameters
    ----------
    plan : FrictionSweep
        The sweep.
    targets : ndarray, shape (n_steps,)
        The targets of the run.
    measured_rad_s : ndarray, shape (n_steps, 4)
        The wheels' measured speeds of every step of that run.
    null : ndarray, shape (4,)
        The null vector.
    speed_limit_rad_s : float
        The wheels' speed limit.
    after_step : int
        Changes before this step are taken as made.

    Returns
    -------
    tuple of (ndarray, int) or None
        The new targets and the step of the change; None when the run needs none.
    """
    speed = np.abs(np.asarray(measured_rad_s, dtype=float))
    guard = GUARD * speed_limit_rad_s
    over = (
        np.flatnonzero((speed[1:] >= guard).any(axis=1) & ~(speed[:-1] >= guard).any(axis=1)) + 1
    )
    over = over[over >= max(after_step, plan.start_step)]
    switch = plan.switch_step
    if switch >= after_step and (not over.size or switch <= over[0]):
        high = speed_room(plan.wheel, measured_rad_s[switch], null, speed_limit_rad_s)[1]
        if high != targets[switch]:
            new = targets.copy()
            new[switch:] = high
            return new, switch
    if not over.size:
        return None
    k = int(over[0])
    low, high = speed_room(plan.wheel, measured_rad_s[k], null, speed_limit_rad_s)
    new = targets.copy()
    sign = np.sign(high) if high != 0.0 else 1.0
    # no room (low == high, the present speed): the clip holds the wheel where it is
    new[k:] = sign * np.clip(np.abs(targets[k:]), abs(low), abs(high))
    return new, k


def sweep_targets(plan: FrictionSweep, n_steps: int) -> np.ndarray:
    """The faulty wheel's target speed at every step: NaN before the sweep.

    Parameters
    ----------
    plan : FrictionSweep
        From :func:`plan_sweep`.
    n_steps : int
        Steps of the run.

    Returns
    -------
    ndarray, shape (n_steps,)
        Target speed, rad/s.
    """
    target = np.full(n_steps, np.nan)
    target[plan.start_step : plan.switch_step] = plan.low_speed_rad_s
    target[plan.switch_step :] = plan.high_speed_rad_s
    return target


def balance_segments(
    speed: np.ndarray,
    command: np.ndarray,
    start_step: int,
    segment_steps: int,
    case: StudyCase,
) -> np.ndarray:
    """One wheel's balance (3.11) in segments from a start, as the kernel's window keeps it.

    Per segment the means over its steps ``k`` of ``L = J_w ω_m(k) − Σ_{a≤j<k} u_j Δt``,
    ``X_c = −ζ_c Σ_{a≤j<k} tanh(ω_m,j) Δt`` and ``X_v = −ζ_v Σ_{a≤j<k} sign(ω_m,j)
    |ω_m,j|^p Δt`` (``a`` the start), the form :func:`aocs.fdi.wheel_faults.
    friction_factors` fits; the last incomplete segment is left out.

    Parameters
    ----------
    speed : ndarray, shape (n,)
        The wheel's tachometer readings of every step, rad/s.
    command : ndarray, shape (n,)
        Its motor commands u of every step, N m.
    start_step : int
        The first step ``a``.
    segment_steps : int
        Steps per segment.
    case : StudyCase
        J_w, ζ_c, ζ_v, p and the step.

    Returns
    -------
    ndarray, shape (m, 3)
        The segments.
    """
    w, dt = case.wheels, case.simulation.dt_s
    omega = np.asarray(speed, dtype=float)[start_step:]
    u = np.asarray(command, dtype=float)[start_step:]
    m = omega.shape[0] // segment_steps
    omega, u = omega[: m * segment_steps], u[: m * segment_steps]

    def before(x: np.ndarray) -> np.ndarray:  # Σ over the steps before each step
        return np.concatenate([[0.0], np.cumsum(x)[:-1]]) * dt

    level = w.inertia_kg_m2 * omega - before(u)
    coulomb = -w.coulomb_friction_Nm * before(np.tanh(omega))
    viscous = -w.viscous_friction_Nm * before(np.sign(omega) * np.abs(omega) ** w.viscous_exponent)
    return np.stack([level, coulomb, viscous], axis=1).reshape(m, segment_steps, 3).mean(axis=1)


def size_friction(
    plan: FrictionSweep, speed: np.ndarray, command: np.ndarray, case: StudyCase
) -> FrictionSweep:
    """m_c and m_v from the sweep's balance, with their standard errors.

    Parameters
    ----------
    plan : FrictionSweep
        The sweep that ran.
    speed, command : ndarray, shape (n_steps,)
        The faulty wheel's readings and motor commands of every step of the swept run.
    case : StudyCase
        The noises (the tachometer's and the motor's), the friction model and Table
        5.1's range of m_v (the prior of :func:`~aocs.fdi.wheel_faults.friction_factors`,
        weak against the sweep's data).

    Returns
    -------
    FrictionSweep
        ``plan`` with the magnitudes.
    """
    w, dt = case.wheels, case.simulation.dt_s
    steps = max(1, round(SEGMENT_S / dt))
    segments = balance_segments(speed, command, plan.start_step, steps, case)
    lo, hi = case.faults.rw_friction_viscous_magnitude
    m_c, s_c, m_v, s_v = friction_factors(
        segments,
        (0.5 * (lo + hi), (hi - lo) / np.sqrt(12.0)),
        w.inertia_kg_m2 * case.sensors.tachometer_noise_rad_s,
        w.torque_noise_Nm * dt,
        steps,
    )
    return dataclasses.replace(
        plan,
        coulomb=m_c,
        coulomb_sigma=s_c,
        viscous=m_v,
        viscous_sigma=s_v,
        n_segments=segments.shape[0],
    )
