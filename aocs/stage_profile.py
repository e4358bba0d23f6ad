"""Where a closed-loop step's time goes: µs per step of each stage of the kernel (issue 13).

:func:`stage_profile` replays every stage of :func:`aocs.core.closed_loop.run_closed_loop`
on the inputs a recorded run gave it, one stage at a time, each in its own compiled loop
over the same steps:

``truth``
    the RK4 step of the rigid body with wheels (3.10)-(3.19);
``sensors``
    both star trackers, the rate unit and the tachometers (3.14)-(3.16);
``rcs``
    the thruster faults and the delivered force and torque (3.7)-(3.9), (3.21);
``wheel_command``
    the wheel commanding with friction compensation (4.1.7);
``filter_propagation``
    Jacobian, Φ, Q_d, ``Φ P Φᵀ + Q_d`` and the state prediction (4.17)-(4.20), with the
    inertia columns for a design with inertia states;
``measurement_update``
    the tracker attitude measurements and the sequential scalar updates (4.21)-(4.29);
``residuals_glr``
    the 17 residuals, the windowed GLR, the decisions and the isolation logs
    (4.31)-(4.38), the logs at every kept threshold scale included;
``detectors``
    the detectors beside the GLR (issue 15): the two-sided CUSUM of each residual, the
    group GLRs from the window sums, and their first crossings at every kept scale.

Two figures come from whole kernel runs (:attr:`aocs.simulation.RunResult.wall_s`, the
kernel alone, median of three): ``kernel``, an untraced run's time per step, and
``recording``, what recording every step adds. ``other`` is ``kernel`` minus the
replayed stages: the controller's state update, the thruster term of the robust design's
process noise, the run's statistics and the loop's own bookkeeping, all written inline
in the kernel. A replayed stage runs in a tight loop with its inputs in cache, so the
sum of the stages may differ from the kernel's time by the kernel's memory traffic
either way. The two covariance stages carry their own P from step to step, as the kernel
does, from the filter's initial P0 (the propagation's is never updated, the update's
never propagated: the work does not depend on P's values): a recorded P copied in at
every step read 15 kB a step from memory at 44 states and made the robust design's
``other`` about -8 µs (issue 13).

``python -m aocs.bench`` reports them as ``stage_<name>_us_per_step``.
"""

from __future__ import annotations

import statistics
import time
from collections.abc import Callable
from typing import Any

import numpy as np
from numba import njit

from aocs._validate import Integer, check_parameters
from aocs.core.closed_loop import _residuals
from aocs.core.cusum import cusum_update
from aocs.core.dynamics import rk4_step_into
from aocs.core.estimator import (
    UPDATE_WORK_ROWS,
    active_columns_into,
    add_alignment_torque,
    alignment_jacobian_into,
    attitude_measurement_into,
    discrete_process_noise_into,
    estimated_inertia_into,
    filter_jacobian_into,
    inertia_jacobian_into,
    measurement_update_into,
    propagate_covariance_into,
    propagate_state_into,
    rate_unit_prediction,
    transition_matrix_into,
)
from aocs.core.glr import (
    decisions,
    glr_update,
    group_glr_update,
    record_first_crossings,
    record_scale_crossings,
)
from aocs.core.isolation import log_decisions
from aocs.core.sensors import rate_unit_into, star_tracker_into, tachometers_into
from aocs.core.thrusters import delivered_force_torque_into, faulty_openings_into
from aocs.core.wheels import command_wheels_into
from aocs.fdi.designs import FDI_CHOICES
from aocs.model.case import load_case
from aocs.model.faults import Fault
from aocs.model.scenario import scenario_for
from aocs.model.uncertainty import nominal_uncertainty
from aocs.simulation import _draw_noise, _loop_params, run_seeds, simulate

__all__ = ["STAGES", "stage_profile"]

#: The replayed stages, in the kernel's order.
STAGES = (
    "truth",
    "sensors",
    "rcs",
    "wheel_command",
    "filter_propagation",
    "measurement_update",
    "residuals_glr",
    "detectors",
)


@njit(cache=True, error_model="numpy")
def _truth(n, x, dt, ext, u, wn, j, j_inv, axes, jw, friction):
    factors = np.ones((4, 2))
    work = np.empty((5, 11))
    out = np.empty(11)
    acc = 0.0
    for k in range(n):
        rk4_step_into(
            x[k], dt, ext[k], u[k], wn[k], j, j_inv, axes, jw, friction, factors, work, out
        )
        acc += out[0]
    return acc


@njit(cache=True, error_model="numpy")
def _sensors(n, x, str_mis, str_noise, rmu_axis, rmu_angle, rate_noise, tacho_noise):
    scale = np.ones(4)
    work = np.empty((2, 4))
    q_str = np.empty((2, 4))
    rate_m = np.empty(3)
    speed_m = np.empty(4)
    acc = 0.0
    for k in range(n):
        for s in range(2):
            star_tracker_into(x[k, 0:4], str_mis[s], str_noise[k, s], work, q_str[s])
        rate_unit_into(x[k, 4:7], rmu_axis, rmu_angle, rate_noise[k], rate_m)
        tachometers_into(x[k, 7:11], scale, tacho_noise[k], speed_m)
        acc += q_str[0, 0] + q_str[1, 0] + rate_m[0] + speed_m[0]
    return acc


@njit(cache=True, error_model="numpy")
def _rcs(n, schedule, thrust, thrust_noise, directions, positions):
    m = schedule.shape[1]
    openings = np.empty(m)
    force = np.empty(3)
    t_thr = np.empty(3)
    mags = np.empty(m)
    acc = 0.0
    for k in range(n):
        faulty_openings_into(schedule[k], 0, 0, 0.0, False, openings)
        delivered_force_torque_into(
            openings, thrust, thrust_noise[k], directions, positions, force, t_thr, mags
        )
        acc += t_thr[0]
    return acc


@njit(cache=True, error_model="numpy")
def _wheel_command(n, torque, allocation, friction_hat, speed, t_lim, w_lim, c_lim, p):
    acc = 0.0
    no_null = np.zeros(4)
    u = np.empty(4)  # the kernel's commands array, made once as there
    for k in range(n):
        command_wheels_into(
            torque[k], allocation, friction_hat[k], speed[k], t_lim, w_lim, c_lim, p, no_null, u
        )
        acc += u[0]
    return acc


@njit(cache=True, error_model="numpy")
def _propagation(
    n,
    xh,
    p0,
    qh,
    schedule,
    thrust_torque,
    u,
    dt,
    j0,
    j0_inv,
    disturbance,
    axes,
    jw,
    q_psd,
    i0,
    r0,
    alignment_torque,
    a0,
):
    n_states = xh.shape[1]
    n_constant = 3 if r0 >= 0 else 0
    diag = np.empty(3)
    for a in range(3):
        diag[a] = j0[a, a]
    torque = np.empty(3)
    ext = np.empty(3)
    inertia, inertia_inv = j0.copy(), j0_inv.copy()
    n_dynamic = n_states - n_constant
    active_buffer = np.empty(n_dynamic, dtype=np.int64)
    p = np.empty((n_states, n_states))
    # Φ's rows from N_EVOLVING_STATES on stay the identity's, Q_d's block there off its
    # diagonal zero: set here once, never written in the loop
    phi = np.eye(n_states)
    qd = np.zeros((n_states, n_states))
    work = np.empty((n_states, n_states))
    f = np.zeros((n_states, n_states))
    scratch = np.empty((2, 3, 3))
    x = np.empty(11)
    rk4_work = np.empty((5, 11))
    no_friction = np.array([0.0, 0.0, 1.0])
    no_fault = np.ones((4, 2))
    p[:, :] = p0  # then carried from step to step, as the kernel carries its P
    acc = 0.0
    for k in range(n):
        for c in range(3):
            s = 0.0
            for i in range(thrust_torque.shape[0]):
                s += schedule[k, i] * thrust_torque[i, c]
            torque[c] = s
        if a0 >= 0:
            add_alignment_torque(schedule[k], alignment_torque, xh[k], a0, torque)
        for c in range(3):
            ext[c] = torque[c] + disturbance[c]
        if i0 >= 0:
            estimated_inertia_into(j0, xh[k, i0 : i0 + 3], inertia, inertia_inv)
        filter_jacobian_into(xh[k, 3:6], xh[k, 6:10], inertia, inertia_inv, axes, jw, f, scratch)
        if i0 >= 0:
            inertia_jacobian_into(
                f, xh[k, 3:6], xh[k, 6:10], xh[k, 10:14], ext, u[k], inertia, inertia_inv,
                diag, axes, jw,
            )  # fmt: skip
        if a0 >= 0:
            alignment_jacobian_into(f, schedule[k], alignment_torque, inertia_inv, a0)
        active = active_buffer[: active_columns_into(schedule[k], a0, n_dynamic, active_buffer)]
        transition_matrix_into(f, dt, active, phi)
        discrete_process_noise_into(f, q_psd, dt, active, work, qd)
        propagate_covariance_into(p, phi, active, qd, work)
        x[0:4] = qh[k]
        x[4:7] = xh[k, 3:6]
        x[7:11] = xh[k, 6:10]
        propagate_state_into(
            x, xh[k, 10:14], ext, u[k], dt, inertia, inertia_inv, axes, jw, no_friction,
            no_fault, rk4_work,
        )  # fmt: skip
        acc += p[0, 0] + x[0] + x[4]
    return acc


@njit(cache=True, error_model="numpy")
def _update(n, xh, p0, qh, q_str, rate_m, speed_m, r_diag, u, jw, gamma, limit, r0):
    n_states = xh.shape[1]
    x = np.empty(n_states)
    p = np.empty((n_states, n_states))
    z = np.empty(13)
    innov = np.empty(13)
    innov_var = np.empty(13)
    work = np.empty((UPDATE_WORK_ROWS, n_states))
    work_index = np.empty(6, dtype=np.int64)
    quat_work = np.empty((2, 4))
    q_new = np.empty(4)
    p[:, :] = p0  # then carried from update to update, as the kernel carries its P
    acc = 0.0
    for k in range(1, n):
        # the previous step's posterior state as this step's prior: the kernel's branches
        x[:] = xh[k - 1]
        for s in range(2):
            attitude_measurement_into(q_str[k, s], qh[k - 1], quat_work, z[3 * s : 3 * s + 3])
        z[6:9] = rate_m[k]
        z[9:13] = speed_m[k]
        measurement_update_into(
            x, p, qh[k - 1], z, r_diag, u[k - 1], jw, gamma, innov, innov_var, limit, r0, work,
            work_index, q_new,
        )  # fmt: skip
        acc += q_new[0] + x[0]
    return acc


@njit(cache=True, error_model="numpy")
def _residuals_glr(
    n, qh, q_str, xh, rate_m, speed_m, friction, length, mu, sigma, thresholds, scales, log_steps,
    r0,
):  # fmt: skip
    res = np.empty(17)
    angles = np.empty((2, 3))
    g = np.empty(17)
    lam = np.zeros(17)
    buffer = np.zeros((17, length))
    sums = np.zeros(17)
    first = np.full(17, -1, dtype=np.int64)
    stacked_log = np.zeros((1, log_steps, 17))
    stacked_thresholds = thresholds.reshape((1, 17))
    start = np.full(1, -1, dtype=np.int64)
    n_scales = scales.shape[0]
    scaled = np.empty((n_scales, 17))
    for j in range(n_scales):
        for i in range(17):
            scaled[j, i] = scales[j] * thresholds[i]
    logs = np.zeros((n_scales, log_steps, 17))
    starts = np.full(n_scales, -1, dtype=np.int64)
    acc = 0.0
    for k in range(n):
        if r0 >= 0:
            rate_hat = rate_unit_prediction(xh[k, 3:6], xh[k, r0 : r0 + 3])
        else:
            rate_hat = xh[k, 3:6]
        _residuals(qh[k], q_str[k], xh[k], rate_hat, rate_m[k], speed_m[k], friction, res, angles)
        glr_update(buffer, sums, k, res, mu, sigma, g)
        decisions(g, thresholds, lam)
        record_first_crossings(lam, k, first)
        log_decisions(k, g, stacked_thresholds, True, stacked_log, start)
        log_decisions(k, g, scaled, True, logs, starts)
        acc += g[0]
    return acc


@njit(cache=True, error_model="numpy")
def _detectors(
    n, res, mu, sigma, drift, cusum_thr, information, starts, group_thr, length, scales
):  # fmt: skip
    n_res = res.shape[1]
    n_groups = starts.shape[0]
    upper = np.zeros(n_res)
    lower = np.zeros(n_res)
    c = np.zeros(n_res)
    gg = np.zeros(n_groups)
    buffer = np.zeros((n_res, length))
    sums = np.zeros(n_res)
    g = np.empty(n_res)
    included = np.ones(n_res, dtype=np.bool_)
    next_c = np.zeros(n_res, dtype=np.int64)
    next_g = np.zeros(n_groups, dtype=np.int64)
    cross_c = np.full((scales.shape[0], n_res), -1, dtype=np.int64)
    cross_g = np.full((scales.shape[0], n_groups), -1, dtype=np.int64)
    acc = 0.0
    for k in range(n):
        # the window sums are the GLR's (timed there); kept here to feed the group GLR
        glr_update(buffer, sums, k, res[k], mu, sigma, g)
        cusum_update(upper, lower, res[k], mu, sigma, drift, c)
        group_glr_update(sums, information, starts, included, length, gg)
        record_scale_crossings(c, cusum_thr, scales, k, next_c, cross_c)
        record_scale_crossings(gg, group_thr, scales, k, next_g, cross_g)
        acc += c[0] + gg[0]
    return acc


@njit(cache=True, error_model="numpy")
def _window_sums(n, res, mu, sigma, length):
    """The window sums alone, subtracted from the detectors' stage (the GLR's own work)."""
    n_res = res.shape[1]
    buffer = np.zeros((n_res, length))
    sums = np.zeros(n_res)
    g = np.empty(n_res)
    acc = 0.0
    for k in range(n):
        glr_update(buffer, sums, k, res[k], mu, sigma, g)
        acc += g[0]
    return acc


def _per_step_us(fn: Callable[..., float], *args: Any) -> float:
    fn(*args)  # compile or load, then warm the caches
    t0 = time.perf_counter()
    fn(*args)
    return (time.perf_counter() - t0) / args[0] * 1e6


def stage_profile(fdi: bool | str = True, steps: int = 20_000, seed: int = 0) -> dict[str, float]:
    """µs per step of each stage of the kernel, of the kernel and of its recording.

    Parameters
    ----------
    fdi : bool or str, default True
        The FDI design (:data:`aocs.fdi.designs.FDI_DESIGNS`; ``True`` the thesis').
    steps : int, default 20000
        Steps replayed per stage, from the run's start (the first slew starts at 600 s).
    seed : int, default 0
        Seed of the recorded fault-free nominal run.

    Returns
    -------
    dict of str to float
        ``{stage: µs per step}`` for :data:`STAGES`, ``kernel``, ``recording`` and
        ``other`` (see the module docstring).

    Raises
    ------
    ValueError
        For a bad ``fdi`` or a ``steps`` outside 2..n_steps.
    """
    case = load_case()
    n_all = case.simulation.n_steps
    check_parameters(
        {"fdi": fdi, "steps": steps},
        {"fdi": FDI_CHOICES, "steps": Integer(2, n_all)},
    )
    if fdi is False:
        raise ValueError("fdi must name an FDI system (True or a design name), got False")
    simulate(Fault(), seed=seed, record_every=0, fdi=fdi)  # compile or load, warm
    # whole runs vary by tens of per cent on a shared machine: the median of three
    bare = statistics.median(
        simulate(Fault(), seed=seed, record_every=0, fdi=fdi).wall_s for _ in range(3)
    )
    traced = statistics.median(
        simulate(Fault(), seed=seed, record_every=1, fdi=fdi).wall_s for _ in range(3)
    )
    run = simulate(Fault(), seed=seed, record_every=1, fdi=fdi)
    noise = _draw_noise(case, np.random.default_rng(run_seeds(seed)[0]))
    p = _loop_params(
        case, scenario_for(case), Fault(), nominal_uncertainty(case), run.calibration, True,
        run.design,
    )  # fmt: skip
    tr = run.traces
    n = int(steps)
    x = np.ascontiguousarray(np.concatenate([tr.q, tr.rate, tr.wheel_speed], axis=1)[:n])
    ext = tr.rcs_torque[:n] + p.truth.disturbance
    u = np.ascontiguousarray(tr.wheel_cmd[:n])
    xh = np.ascontiguousarray(tr.estimate[:n])
    qh = np.ascontiguousarray(tr.q_hat[:n])
    q_str = np.ascontiguousarray(tr.q_str[:n])
    rate_m = np.ascontiguousarray(tr.rate_meas[:n])
    speed_m = np.ascontiguousarray(tr.wheel_speed_meas[:n])
    t, c, m, f = p.truth, p.control, p.fdi_model, p.fdi
    sign_limit = c.compensation_limit[0] + c.compensation_limit[1] * c.speed_limit ** c.friction[2]
    out = {
        "truth": _per_step_us(
            _truth, n, x, p.reference.dt, ext, u, noise.wheel_torque, t.inertia,
            t.inertia_inv, t.wheel_axes, t.wheel_inertia, t.friction,
        ),
        "sensors": _per_step_us(
            _sensors, n, x, t.str_misalignment, noise.star_tracker, t.rmu_axis, t.rmu_angle,
            noise.rate, noise.tachometer,
        ),
        "rcs": _per_step_us(
            _rcs, n, p.reference.schedule, t.thrust, noise.thrust, t.thrust_directions,
            t.thrust_positions,
        ),
        "wheel_command": _per_step_us(
            _wheel_command, n, np.ascontiguousarray(tr.torque_cmd[:n]), c.wheel_allocation,
            np.ascontiguousarray(xh[:, 10:14]), speed_m, c.torque_limit, c.speed_limit,
            c.compensation_limit, c.friction[2],
        ),
        "filter_propagation": _per_step_us(
            _propagation, n, xh, np.diag(m.p0_diag), qh, p.reference.schedule, m.thrust_torque, u,
            p.reference.dt, m.inertia, m.inertia_inv, m.disturbance, m.wheel_axes,
            m.wheel_inertia, m.q_psd, m.inertia_states, m.rate_unit_states, m.alignment_torque,
            m.alignment_states,
        ),
        "measurement_update": _per_step_us(
            _update, n, xh, np.diag(m.p0_diag), qh, q_str, rate_m, speed_m, m.r_diag, u,
            m.wheel_inertia, m.gamma, sign_limit, m.rate_unit_states,
        ),
        "residuals_glr": _per_step_us(
            _residuals_glr, n, qh, q_str, xh, rate_m, speed_m, m.friction, f.glr_length,
            f.mu, f.sigma, f.thresholds, f.crossing_scales, f.log_steps, m.rate_unit_states,
        ),
        "detectors": _per_step_us(
            _detectors, n, np.ascontiguousarray(tr.residual[:n]), f.mu, f.sigma, f.cusum_drift,
            f.cusum_thresholds, f.group_information, f.group_starts, f.group_thresholds,
            f.glr_length, f.crossing_scales,
        ) - _per_step_us(_window_sums, n, np.ascontiguousarray(tr.residual[:n]), f.mu, f.sigma,
                         f.glr_length),
    }  # fmt: skip
    out["kernel"] = bare / n_all * 1e6
    out["recording"] = (traced - bare) / n_all * 1e6
    out["other"] = out["kernel"] - sum(out[s] for s in STAGES)
    return out
