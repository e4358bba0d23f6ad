"""The closed-loop run kernel: one jitted loop over the whole scenario (5.1, Fig. 5.1).

Each 0.1-s step k, at ``t_k = k dt``:

1. sensors measure the truth state (3.14)-(3.16), faulty tachometer scale (3.22);
2. the attitude controller turns the star-tracker-1 error w.r.t. the reference into a
   body torque command (5.1.3), which the wheel commanding allocates with friction
   compensation (5.2, 4.1.7);
3. the RCS schedule's commanded openings pass through the thruster faults (3.21) and the
   equipment model (3.7)-(3.9);
4. the truth state is propagated by RK4 with the inputs held (3.10)-(3.19).

Parameters and pre-drawn noise come in as :class:`LoopParams` and :class:`LoopNoise`
named tuples of plain arrays and scalars, built by :mod:`aocs.simulation`.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np
from numba import njit

from aocs.core.dynamics import rk4_step
from aocs.core.quaternion import attitude_error_angles
from aocs.core.sensors import rate_unit, star_tracker, tachometers
from aocs.core.thrusters import (
    FAULT_RW_FRICTION,
    FAULT_RW_TACHOMETER,
    delivered_force_torque,
    faulty_openings,
)
from aocs.core.wheels import command_wheels, friction_torque

__all__ = ["LoopParams", "LoopNoise", "LoopTraces", "run_closed_loop"]


class LoopParams(NamedTuple):
    """Everything a run needs, as plain arrays and scalars (true values where uncertain)."""

    dt: float
    n_steps: int
    x0: np.ndarray  # (11,) [q, ω, ω_w]
    inertia: np.ndarray  # (3, 3) true J
    inertia_inv: np.ndarray  # (3, 3)
    disturbance: np.ndarray  # (3,) T_D, N m
    wheel_axes: np.ndarray  # (3, 4) true spin axes
    wheel_inertia: float
    friction: np.ndarray  # (3,) ζ_c, ζ_v, p
    wheel_allocation: np.ndarray  # (4, 3) pseudo-inverse of the nominal axes
    torque_limit: float
    speed_limit: float
    thrust: np.ndarray  # (12,) F_i
    thrust_directions: np.ndarray  # (12, 3) true unit force directions
    thrust_positions: np.ndarray  # (12, 3)
    schedule: np.ndarray  # (n_steps, 12) commanded openings
    str_misalignment: np.ndarray  # (2, 4) χ(ε) per tracker
    rmu_axis: np.ndarray  # (3,)
    rmu_angle: float
    q_ref: np.ndarray  # (n_steps + 1, 4)
    ctrl_a: np.ndarray  # (3, n, n) per-axis discrete controller, state 0 the integrator
    ctrl_b: np.ndarray  # (3, n)
    ctrl_c: np.ndarray  # (3, n)
    ctrl_d: np.ndarray  # (3,)
    fault_kind: int
    fault_index: int  # 0-based thruster or wheel
    fault_m1: float  # leak / LOE / tachometer magnitude, or m_c of a friction fault
    fault_m2: float  # m_v of a friction fault
    fault_step: int  # first step at which the fault acts
    score_mask: np.ndarray  # (n_steps,) bool: steps counted in the pointing statistics


class LoopNoise(NamedTuple):
    """Pre-drawn, already scaled noise of one run, one row per step."""

    thrust: np.ndarray  # (n_steps, 12) N
    wheel_torque: np.ndarray  # (n_steps, 4) N m
    star_tracker: np.ndarray  # (n_steps, 2, 3) rad
    rate: np.ndarray  # (n_steps, 3) rad/s
    tachometer: np.ndarray  # (n_steps, 4) rad/s


class LoopTraces(NamedTuple):
    """Recorded signals, one row per recorded step (every ``record_every`` steps)."""

    q: np.ndarray  # (m, 4) true attitude at t_k
    rate: np.ndarray  # (m, 3)
    wheel_speed: np.ndarray  # (m, 4)
    friction: np.ndarray  # (m, 4) true friction torque at t_k
    thrust_force: np.ndarray  # (m, 12) delivered force magnitude over step k
    thrust_opening: np.ndarray  # (m, 12) delivered (faulty) opening over step k
    q_str: np.ndarray  # (m, 2, 4) star-tracker measurements
    rate_meas: np.ndarray  # (m, 3) RMU measurement
    wheel_speed_meas: np.ndarray  # (m, 4) tachometer measurements
    error_meas: np.ndarray  # (m, 3) controller input: STR1 error angles, rad
    torque_cmd: np.ndarray  # (m, 3) body torque command, N m
    wheel_cmd: np.ndarray  # (m, 4) motor torque commands, N m
    rcs_torque: np.ndarray  # (m, 3) delivered thruster torque over step k, N m


@njit(cache=True)
def _empty_traces(m: int) -> LoopTraces:
    return LoopTraces(
        np.empty((m, 4)),
        np.empty((m, 3)),
        np.empty((m, 4)),
        np.empty((m, 4)),
        np.empty((m, 12)),
        np.empty((m, 12)),
        np.empty((m, 2, 4)),
        np.empty((m, 3)),
        np.empty((m, 4)),
        np.empty((m, 3)),
        np.empty((m, 3)),
        np.empty((m, 4)),
        np.empty((m, 3)),
    )


@njit(cache=True)
def run_closed_loop(
    p: LoopParams, noise: LoopNoise, record_every: int
) -> tuple[np.ndarray, np.ndarray, np.ndarray, LoopTraces]:
    """Run the closed loop over the whole scenario.

    Parameters
    ----------
    p : LoopParams
        Parameters, schedule, reference and fault of the run.
    noise : LoopNoise
        Pre-drawn noise of the run.
    record_every : int
        Record traces every this many steps; 0 records nothing.

    Returns
    -------
    x_final : ndarray, shape (11,)
        Truth state at ``t_end``.
    pointing_sq : ndarray, shape (4,)
        Sum of squared true pointing error per axis (rad²) over the scored steps, and
        the number of scored steps.
    extremes : ndarray, shape (2,)
        Largest true wheel speed magnitude (rad/s) and largest motor command (N m).
    traces : LoopTraces
        Recorded signals (zero rows when ``record_every`` is 0).
    """
    n = p.n_steps
    m = 0 if record_every <= 0 else (n + record_every - 1) // record_every
    tr = _empty_traces(m)
    order = p.ctrl_a.shape[1]
    xc = np.zeros((3, order))
    xc_new = np.empty(order)
    x = p.x0.copy()
    friction_factors = np.ones((4, 2))
    tacho_scale = np.ones(4)
    fault_wheel = p.fault_kind == FAULT_RW_FRICTION or p.fault_kind == FAULT_RW_TACHOMETER
    pointing_sq = np.zeros(4)
    extremes = np.zeros(2)
    error = np.empty(3)
    torque_cmd = np.empty(3)
    friction_est = np.empty(4)
    ext_torque = np.empty(3)
    q_str = np.empty((2, 4))
    true_friction = np.empty(4)
    for k in range(n):
        active = k >= p.fault_step
        if active and fault_wheel:
            if p.fault_kind == FAULT_RW_FRICTION:
                friction_factors[p.fault_index, 0] = p.fault_m1
                friction_factors[p.fault_index, 1] = p.fault_m2
            else:
                tacho_scale[p.fault_index] = p.fault_m1
        q = x[0:4]
        # 1. sensors (3.14)-(3.16)
        for s in range(2):
            q_str[s] = star_tracker(q, p.str_misalignment[s], noise.star_tracker[k, s])
        rate_m = rate_unit(x[4:7], p.rmu_axis, p.rmu_angle, noise.rate[k])
        speed_m = tachometers(x[7:11], tacho_scale, noise.tachometer[k])
        # 2. controller on the STR1 error angles, T = -K(z) e (5.1.3)
        e = attitude_error_angles(q_str[0], p.q_ref[k])
        for a in range(3):
            error[a] = e[a]
            y = p.ctrl_d[a] * e[a]
            for i in range(order):
                y += p.ctrl_c[a, i] * xc[a, i]
            torque_cmd[a] = -y
        # friction compensation from the friction model at the measured speed (4.1.7)
        for i in range(4):
            friction_est[i] = friction_torque(
                speed_m[i], p.friction[0], p.friction[1], p.friction[2], 1.0, 1.0
            )
        u_rw = command_wheels(
            torque_cmd,
            p.wheel_allocation,
            friction_est,
            speed_m,
            p.torque_limit,
            p.speed_limit,
        )
        saturated = False
        for i in range(4):
            if abs(u_rw[i]) >= p.torque_limit:
                saturated = True
        for a in range(3):
            # x <- A x + B e, written out: BLAS calls on 4x4 blocks cost more than the math
            for i in range(order):
                acc = p.ctrl_b[a, i] * e[a]
                for j in range(order):
                    acc += p.ctrl_a[a, i, j] * xc[a, j]
                xc_new[i] = acc
            # anti-windup: state 0 is the integrator; hold it while a wheel saturates
            first = 1 if saturated else 0
            for i in range(first, order):
                xc[a, i] = xc_new[i]
        # 3. thrusters: faults (3.21) and equipment (3.7)-(3.9)
        openings = faulty_openings(p.schedule[k], p.fault_kind, p.fault_index, p.fault_m1, active)
        _, t_thr, mags = delivered_force_torque(
            openings, p.thrust, noise.thrust[k], p.thrust_directions, p.thrust_positions
        )
        for j in range(3):
            ext_torque[j] = t_thr[j] + p.disturbance[j]
        # statistics of the truth before the step
        if p.score_mask[k]:
            e_true = attitude_error_angles(q, p.q_ref[k])
            for j in range(3):
                pointing_sq[j] += e_true[j] * e_true[j]
            pointing_sq[3] += 1.0
        for i in range(4):
            extremes[0] = max(extremes[0], abs(x[7 + i]))
            extremes[1] = max(extremes[1], abs(u_rw[i]))
        if m > 0 and k % record_every == 0:
            r = k // record_every
            for i in range(4):
                true_friction[i] = friction_torque(
                    x[7 + i],
                    p.friction[0],
                    p.friction[1],
                    p.friction[2],
                    friction_factors[i, 0],
                    friction_factors[i, 1],
                )
            tr.q[r] = q
            tr.rate[r] = x[4:7]
            tr.wheel_speed[r] = x[7:11]
            tr.friction[r] = true_friction
            tr.thrust_force[r] = mags
            tr.thrust_opening[r] = openings
            tr.q_str[r] = q_str
            tr.rate_meas[r] = rate_m
            tr.wheel_speed_meas[r] = speed_m
            tr.error_meas[r] = error
            tr.torque_cmd[r] = torque_cmd
            tr.wheel_cmd[r] = u_rw
            tr.rcs_torque[r] = t_thr
        # 4. truth propagation (3.10)-(3.19)
        x = rk4_step(
            x,
            p.dt,
            ext_torque,
            u_rw,
            noise.wheel_torque[k],
            p.inertia,
            p.inertia_inv,
            p.wheel_axes,
            p.wheel_inertia,
            p.friction,
            friction_factors,
        )
    for i in range(4):
        extremes[0] = max(extremes[0], abs(x[7 + i]))
    return x, pointing_sq, extremes, tr
