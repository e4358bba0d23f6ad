"""The closed-loop run kernel: one jitted loop over the whole scenario (5.1, Fig. 5.1).

Each 0.1-s step k, at ``t_k = k dt``:

1. sensors measure the truth state (3.14)-(3.16), faulty tachometer scale (3.22);
2. the FDI system updates its EKF/MEKF with the measurements (4.21)-(4.29), forms the 17
   residuals (4.31)-(4.35) and runs the windowed GLR test and decisions (4.36)-(4.37);
3. the attitude controller turns the star-tracker-1 error w.r.t. the reference into a
   body torque command (5.1.3), which the wheel commanding allocates with the estimated
   friction compensation (5.2, 4.1.7);
4. the RCS schedule's commanded openings pass through the thruster faults (3.21) and the
   equipment model (3.7)-(3.9);
5. the filter predicts the next step from the commanded inputs (4.17)-(4.20), and the
   truth state is propagated by RK4 with the inputs held (3.10)-(3.19).

Parameters and pre-drawn noise come in as :class:`LoopParams` and :class:`LoopNoise`
named tuples of plain arrays and scalars, built by :mod:`aocs.simulation`.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np
from numba import njit

from aocs.core.dynamics import rk4_step
from aocs.core.estimator import (
    attitude_measurement,
    discrete_process_noise,
    filter_jacobian,
    measurement_update,
    propagate_covariance,
    propagate_state,
    transition_matrix,
)
from aocs.core.glr import decisions, glr_update, record_first_crossings
from aocs.core.quaternion import attitude_error_angles, quat_to_euler_xyz, wrap_angle
from aocs.core.sensors import rate_unit, star_tracker, tachometers
from aocs.core.thrusters import (
    FAULT_RW_FRICTION,
    FAULT_RW_TACHOMETER,
    delivered_force_torque,
    faulty_openings,
)
from aocs.core.wheels import command_wheels, friction_torque

__all__ = ["LoopParams", "LoopNoise", "LoopTraces", "LoopSummary", "run_closed_loop"]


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
    compensation_limit: np.ndarray  # (2,) bound of the friction compensation (b_c, b_v)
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
    # FDI system: nominal filter model (4.17)-(4.30) and GLR test (4.36)-(4.37)
    est_inertia: np.ndarray  # (3, 3) nominal J
    est_inertia_inv: np.ndarray  # (3, 3)
    est_wheel_axes: np.ndarray  # (3, 4) nominal M
    thrust_torque: np.ndarray  # (12, 3) nominal F_i (r_i x f_i)
    q_psd: np.ndarray  # (14, 14) process noise PSD Q
    r_diag: np.ndarray  # (13,) measurement noise variances
    p0_diag: np.ndarray  # (14,) initial covariance
    gamma: float  # friction sign threshold, N m s
    glr_length: int  # L in steps
    glr_mu: np.ndarray  # (17,) fault-free residual means
    glr_sigma: np.ndarray  # (17,) fault-free residual standard deviations
    thresholds: np.ndarray  # (17,) decision thresholds
    arm_step: int  # decisions, GLR maxima and residual moments count from this step on
    # the decision log starts at the first crossing g >= Υ from this step on; before
    # arm_step only once the fault acts (the alarm is held, the crossing kept for isolation)
    isolation_from_step: int
    log_steps: int  # length of the decision log (4.38), steps
    record_covariance: bool  # also record the full P with the traces (NEES checks)
    fdi_enabled: bool  # False: no FDI system; friction compensation from the model (3.11)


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
    estimate: np.ndarray  # (m, 14) filter state after the update (δg reset to 0)
    sigma: np.ndarray  # (m, 14) sqrt(diag P) after the update
    q_hat: np.ndarray  # (m, 4) estimated attitude after the update
    innovation: np.ndarray  # (m, 13) z - H x̂⁻
    innovation_sigma: np.ndarray  # (m, 13) sqrt(diag(H P⁻ Hᵀ + R))
    residual: np.ndarray  # (m, 17) residuals (4.35)
    glr: np.ndarray  # (m, 17) GLR statistics (4.36)
    decision: np.ndarray  # (m, 17) decisions (4.37), 0/1
    covariance: np.ndarray  # (m or 0, 14, 14) P after the update, if asked for


@njit(cache=True)
def _empty_traces(m: int, m_cov: int) -> LoopTraces:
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
        np.empty((m, 14)),
        np.empty((m, 14)),
        np.empty((m, 4)),
        np.empty((m, 13)),
        np.empty((m, 13)),
        np.empty((m, 17)),
        np.empty((m, 17)),
        np.empty((m, 17)),
        np.empty((m_cov, 14, 14)),
    )


class LoopSummary(NamedTuple):
    """Per-run figures the kernel keeps whatever it records (campaign path)."""

    pointing_sq: np.ndarray  # (4,) Σ squared true pointing error per axis, count
    extremes: np.ndarray  # (2,) largest |ω_w|, largest |u|
    glr_max_before: np.ndarray  # (17,) largest GLR before the fault step
    glr_max_after: np.ndarray  # (17,) largest GLR from the fault step on
    first_cross: np.ndarray  # (17,) int, first step with decision 1, -1 if none
    residual_moments: np.ndarray  # (3, 17) count, Σ r, Σ r² from arm_step on
    est_error_sq: np.ndarray  # (4,) Σ squared attitude estimation error per axis, count
    decision_log: np.ndarray  # (log_steps, 17) decision vectors λ(k) from the log start
    log_start: np.ndarray  # (1,) int, step of the first logged λ, -1 if none


@njit(cache=True)
def _residuals(
    q_hat: np.ndarray,
    q_str: np.ndarray,
    x_hat: np.ndarray,
    rate_m: np.ndarray,
    speed_m: np.ndarray,
    friction: np.ndarray,
    out: np.ndarray,
) -> None:
    """The 17 residuals ``r = x̂ - z`` (4.31)-(4.35), into ``out``.

    Euler angles of the estimate minus those of each tracker (wrapped), estimated minus
    measured body rate and wheel speeds, and the friction estimate minus the
    pseudo-measured friction (3.11) at the estimated wheel speed (4.32).
    """
    e_hat = quat_to_euler_xyz(q_hat)
    for s in range(2):
        e_m = quat_to_euler_xyz(q_str[s])
        for a in range(3):
            out[3 * s + a] = wrap_angle(e_hat[a] - e_m[a])
    for a in range(3):
        out[6 + a] = x_hat[3 + a] - rate_m[a]
    for i in range(4):
        out[9 + i] = x_hat[6 + i] - speed_m[i]
        out[13 + i] = x_hat[10 + i] - friction_torque(
            x_hat[6 + i], friction[0], friction[1], friction[2], 1.0, 1.0
        )


@njit(cache=True)
def run_closed_loop(
    p: LoopParams, noise: LoopNoise, record_every: int
) -> tuple[np.ndarray, LoopSummary, LoopTraces]:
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
    summary : LoopSummary
        Pointing and wheel statistics, GLR maxima and first crossings, residual moments.
    traces : LoopTraces
        Recorded signals (zero rows when ``record_every`` is 0).
    """
    n = p.n_steps
    m = 0 if record_every <= 0 else (n + record_every - 1) // record_every
    tr = _empty_traces(m, m if p.record_covariance else 0)
    order = p.ctrl_a.shape[1]
    xc = np.zeros((3, order))
    xc_new = np.empty(order)
    x = p.x0.copy()
    friction_factors = np.ones((4, 2))
    tacho_scale = np.ones(4)
    fault_wheel = p.fault_kind == FAULT_RW_FRICTION or p.fault_kind == FAULT_RW_TACHOMETER
    summary = LoopSummary(
        np.zeros(4),
        np.zeros(2),
        np.zeros(17),
        np.zeros(17),
        np.full(17, -1, dtype=np.int64),
        np.zeros((3, 17)),
        np.zeros(4),
        np.zeros((p.log_steps, 17)),
        np.full(1, -1, dtype=np.int64),
    )
    error = np.empty(3)
    torque_cmd = np.empty(3)
    ext_torque = np.empty(3)
    q_str = np.empty((2, 4))
    true_friction = np.empty(4)
    # FDI system state
    xh = np.zeros(14)
    ph = np.zeros((14, 14))
    qh = np.zeros(4)
    z = np.empty(13)
    innov = np.zeros(13)
    innov_var = np.zeros(13)
    res = np.empty(17)
    g = np.empty(17)
    lam = np.zeros(17)
    lam_log = np.zeros(17)  # unheld decisions for the isolation log
    glr_buffer = np.zeros((17, p.glr_length))
    glr_sums = np.zeros(17)
    u_rw = np.zeros(4)
    thr_torque_cmd = np.empty(3)
    wheel_inertia = p.wheel_inertia
    # the largest friction (3.23) at any reachable speed: the sign logic's limit (4.28)
    friction_sign_limit = (
        p.compensation_limit[0] + p.compensation_limit[1] * p.speed_limit ** p.friction[2]
    )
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
        # 2. FDI: initialisation (4.30) or update (4.21)-(4.29) ...
        if not p.fdi_enabled:
            # no estimator: compensate the friction model at the measured speed (3.11)
            for i in range(4):
                xh[10 + i] = friction_torque(
                    speed_m[i], p.friction[0], p.friction[1], p.friction[2], 1.0, 1.0
                )
        elif k == 0:
            qh[:] = q_str[0]
            xh[:] = 0.0
            xh[3:6] = rate_m
            xh[6:10] = speed_m
            for i in range(14):
                ph[i, i] = p.p0_diag[i]
        else:
            for s in range(2):
                z[3 * s : 3 * s + 3] = attitude_measurement(q_str[s], qh)
            z[6:9] = rate_m
            z[9:13] = speed_m
            qh = measurement_update(
                xh,
                ph,
                qh,
                z,
                p.r_diag,
                u_rw,
                wheel_inertia,
                p.gamma,
                innov,
                innov_var,
                friction_sign_limit,
            )
        # ... residuals (4.31)-(4.35) and the GLR test (4.36)-(4.37) ...
        if p.fdi_enabled:
            _residuals(qh, q_str, xh, rate_m, speed_m, p.friction, res)
            glr_update(glr_buffer, glr_sums, k, res, p.glr_mu, p.glr_sigma, g)
        else:
            res[:] = 0.0
            g[:] = 0.0
        # ... decisions and their statistics once the FDI system is armed
        armed = p.fdi_enabled and k >= p.arm_step
        if armed:
            decisions(g, p.thresholds, lam)
            record_first_crossings(lam, k, summary.first_cross)
        # the decision vectors from the first crossing after the fault's effect, for
        # isolation (4.38). A fault acting before arming is logged from its own first
        # crossing, not from the arming step: by then its effect has spread to nearly every
        # residual at once and matches no signature. Before arming no alarm is raised, so
        # only the residuals Table 4.1 isolates with (rate, wheel: 6..16) open the log; a
        # misalignment bias of the attitude residuals would only use it up. Once armed,
        # lam_log is lam and any alarm opens the log, as before.
        if p.fdi_enabled and k >= p.isolation_from_step and (armed or active):
            decisions(g, p.thresholds, lam_log)
            start = summary.log_start[0]
            if start < 0:
                for i in range(0 if armed else 6, 17):
                    if lam_log[i] > 0.0:
                        summary.log_start[0] = k
                        start = k
                        break
            if start >= 0 and k - start < p.log_steps:
                summary.decision_log[k - start] = lam_log
        if armed:
            for i in range(17):
                if active:
                    summary.glr_max_after[i] = max(summary.glr_max_after[i], g[i])
                else:
                    summary.glr_max_before[i] = max(summary.glr_max_before[i], g[i])
            for i in range(17):
                summary.residual_moments[0, i] += 1.0
                summary.residual_moments[1, i] += res[i]
                summary.residual_moments[2, i] += res[i] * res[i]
            e_est = attitude_error_angles(q, qh)
            for a in range(3):
                summary.est_error_sq[a] += e_est[a] * e_est[a]
            summary.est_error_sq[3] += 1.0
        # 3. controller on the STR1 error angles, T = -K(z) e (5.1.3)
        e = attitude_error_angles(q_str[0], p.q_ref[k])
        for a in range(3):
            error[a] = e[a]
            y = p.ctrl_d[a] * e[a]
            for i in range(order):
                y += p.ctrl_c[a, i] * xc[a, i]
            torque_cmd[a] = -y
        # wheel commanding with the estimated friction compensation (4.1.7)
        u_rw = command_wheels(
            torque_cmd,
            p.wheel_allocation,
            xh[10:14],
            speed_m,
            p.torque_limit,
            p.speed_limit,
            p.compensation_limit,
            p.friction[2],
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
        # 4. thrusters: faults (3.21) and equipment (3.7)-(3.9)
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
                summary.pointing_sq[j] += e_true[j] * e_true[j]
            summary.pointing_sq[3] += 1.0
        for i in range(4):
            summary.extremes[0] = max(summary.extremes[0], abs(x[7 + i]))
            summary.extremes[1] = max(summary.extremes[1], abs(u_rw[i]))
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
            tr.estimate[r] = xh
            for i in range(14):
                tr.sigma[r, i] = math.sqrt(ph[i, i])
            tr.q_hat[r] = qh
            tr.innovation[r] = innov
            tr.innovation_sigma[r] = np.sqrt(innov_var)
            tr.residual[r] = res
            tr.glr[r] = g
            tr.decision[r] = lam
            if p.record_covariance:
                tr.covariance[r] = ph
        # 5. filter prediction from the commanded inputs (4.17)-(4.20) ...
        if p.fdi_enabled:
            for j in range(3):
                acc = 0.0
                for i in range(p.thrust_torque.shape[0]):
                    acc += p.schedule[k, i] * p.thrust_torque[i, j]
                thr_torque_cmd[j] = acc
            f = filter_jacobian(
                xh[3:6],
                xh[6:10],
                p.est_inertia,
                p.est_inertia_inv,
                p.est_wheel_axes,
                wheel_inertia,
            )
            ph = propagate_covariance(
                ph, transition_matrix(f, p.dt), discrete_process_noise(f, p.q_psd, p.dt)
            )
            qh, w_new, v_new = propagate_state(
                qh,
                xh[3:6],
                xh[6:10],
                xh[10:14],
                thr_torque_cmd,
                u_rw,
                p.dt,
                p.est_inertia,
                p.est_inertia_inv,
                p.disturbance,
                p.est_wheel_axes,
                wheel_inertia,
            )
            xh[3:6] = w_new
            xh[6:10] = v_new
        # ... and the truth propagation (3.10)-(3.19)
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
        summary.extremes[0] = max(summary.extremes[0], abs(x[7 + i]))
    return x, summary, tr
