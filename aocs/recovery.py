"""Recovery, the R of FDIR (issue 14): the RCS stops relying on the diagnosed thruster.

Once the hypothesis bank has named a thruster fault (:mod:`aocs.fdi.thruster_faults`, on
the window after the first alarm that every run keeps), the RCS allocates the rest of the
scenario around it (:func:`recovered_schedule`), with the minimum-on-time programme of
5.1.3 (:func:`aocs.model.rcs.allocate_on_times`) on a thruster set that says what is left:

* **stuck closed** -- the thruster is dropped (its thrust 0 in the allocation);
* **loss of effectiveness m** of every thruster -- each thrust is ``(1 - m) F_i``;
* **leak of opening m, or stuck open (m = 1)** -- the thruster is dropped from the
  allocation and its estimated force and torque ``m F_i [f_i ; r_i × f_i]`` become a known
  input: every RCS cycle the others realise the feed-forward torque minus that torque,
  and the opposite of its force, so that net force and torque are what the guidance
  wants. Where force and torque together are outside the remaining envelope, the torque
  alone is balanced (translation is not simulated); where even that is not possible in a
  cycle (a slew's feed-forward on top), the nearest torque in the least-squares sense,
  the wheels taking the rest. A fault whose own torque the remaining thrusters cannot
  balance is refused, naming it.

The momentum the fault added before the switch is unloaded by the RCS
(:func:`simulate_with_recovery`). :func:`simulate_with_recovery` runs a scenario four
times from the same seed: the run as it is (which alarms and is diagnosed), the same seed
without the fault (the momentum the planner expects), the faulty run scored from the
recovery on, and the run whose commanded openings switch to the recovered schedule at
the first RCS cycle after the part of the diagnosis window it reads. The noise is drawn
before the run, so the faulty runs are identical up to the switch: the recovery acts only
on what was measured before it, as it would in flight. The pointing is scored over the
observation phases from the switch plus the controller's settling time on (the settling
the thesis' scoring leaves after every slew).

This module is a first version beside :func:`aocs.simulation.simulate` (whose code makes
the shipped reference study and was not changed while it ran); ``simulate(...,
recovery=True)`` is to wrap it. The FDI filter still predicts with the commanded
openings, not the diagnosed ones, so after a leak or an LOE its friction states take up
the torque it does not know and the wheels drift back towards their speed limit
(``environment-notes.md`` item 89).
"""

from __future__ import annotations

import dataclasses
import math
import time
from dataclasses import dataclass

import numpy as np
from scipy.optimize import linprog, lsq_linear

from aocs._validate import Boolean, InstanceOf, Real, check_parameters
from aocs.core.closed_loop import empty_summary, empty_traces, run_closed_loop
from aocs.fdi.calibration import Calibration
from aocs.fdi.designs import FDI_CHOICES, fdi_design
from aocs.fdi.estimator import estimator_model
from aocs.fdi.outcome import CROSSING_SCALES
from aocs.fdi.thruster_faults import (
    DIAGNOSIS_SEGMENT_S,
    DIAGNOSIS_WINDOW_S,
    ThrusterDiagnosis,
    diagnose_segments,
)
from aocs.model.case import StudyCase, Thrusters, load_case
from aocs.model.faults import Fault
from aocs.model.rcs import allocate_on_times, cycle_openings, thrust_matrix
from aocs.model.scenario import Scenario
from aocs.model.uncertainty import UNCERTAINTY_SOURCES, draw_uncertainty, nominal_uncertainty
from aocs.simulation import (
    RunResult,
    _draw_noise,
    _kernel_arrays,
    _loop_params,
    run_seeds,
    simulate,
)

__all__ = ["recovered_schedule", "RecoveryResult", "simulate_with_recovery", "delivered_impulse"]

_ARCSEC = math.pi / 180.0 / 3600.0


def _remaining_thrusters(thrusters: Thrusters, diagnosis: ThrusterDiagnosis) -> Thrusters:
    """The thruster set the allocation may rely on after the diagnosis."""
    thrust = np.array(thrusters.max_thrust_N, dtype=float)
    if diagnosis.kind == "loe":
        thrust = thrust * (1.0 - float(np.clip(diagnosis.magnitude, 0.0, 0.99)))
    else:
        thrust[diagnosis.thruster - 1] = 0.0
    return dataclasses.replace(thrusters, max_thrust_N=thrust)


def _fault_wrench(thrusters: Thrusters, diagnosis: ThrusterDiagnosis) -> np.ndarray:
    """Force and torque (6,) a leaking or stuck-open thruster adds, as estimated."""
    if diagnosis.kind not in ("leakage", "stuck_open"):
        return np.zeros(6)
    m = 1.0 if diagnosis.kind == "stuck_open" else float(np.clip(diagnosis.magnitude, 0.0, 1.0))
    return m * thrust_matrix(thrusters)[:, diagnosis.thruster - 1]


def _quantised(on_times: np.ndarray, thrusters: Thrusters) -> np.ndarray:
    """On-times rounded to the valve's quantum, within the cycle."""
    q = thrusters.on_time_quantum_s
    return np.clip(np.round(on_times / q) * q, 0.0, thrusters.cycle_s)


def _torque_on_times(torque: np.ndarray, thrusters: Thrusters) -> np.ndarray | None:
    """Minimum total on-time realising a cycle-mean torque, the force left free; None if none."""
    a, used = _usable(thrusters)
    cycle = thrusters.cycle_s
    res = linprog(
        np.ones(a.shape[1]), A_eq=a[3:], b_eq=torque * cycle, bounds=(0.0, cycle), method="highs"
    )
    if res.status != 0:
        return None
    out = np.zeros(thrusters.count)
    out[used] = np.clip(res.x, 0.0, cycle)
    return out


def _usable(thrusters: Thrusters) -> tuple[np.ndarray, np.ndarray]:
    """The thrust matrix's columns of the thrusters with thrust left, and their indices."""
    used = np.flatnonzero(np.asarray(thrusters.max_thrust_N, dtype=float) > 0.0)
    return thrust_matrix(thrusters)[:, used], used


def _cycle_on_times(cmd: np.ndarray, cycle: Thrusters, balance_ok: bool) -> np.ndarray | None:
    """On-times of one recovery cycle for a force-and-torque command, by falling priority.

    1. force and torque, the minimum-on-time programme of 5.1.3 with its quantiser;
    2. the torque alone (translation is not simulated: the net force of the balance is
       then what the remaining thrusters leave), rounded to the valve quantum;
    3. the nearest torque in the least-squares sense, the wheels taking the rest -- only
       when the fault's own torque is balanced (``balance_ok``); else None (refused).
    """
    try:
        return allocate_on_times(cmd[:3], cmd[3:], cycle)
    except ValueError:
        pass
    on = _torque_on_times(cmd[3:], cycle)
    if on is not None:
        return _quantised(on, cycle)
    if not balance_ok:
        return None
    a, used = _usable(cycle)
    fit = lsq_linear(a[3:], cmd[3:] * cycle.cycle_s, (0.0, cycle.cycle_s))
    on = np.zeros(cycle.count)
    on[used] = fit.x
    return _quantised(on, cycle)


def recovered_schedule(
    torque_ff_Nm: np.ndarray,
    thrusters: Thrusters,
    diagnosis: ThrusterDiagnosis,
    dt_s: float,
) -> np.ndarray:
    """Commanded openings that realise the feed-forward torque around a diagnosed fault.

    Cycle by cycle of ``thrusters.cycle_s`` from the first step of ``torque_ff_Nm``, as
    :func:`aocs.model.rcs.rcs_schedule` does, on the remaining thrusters and with the
    faulty thruster's estimated force and torque taken off the command (module
    docstring). Identical cycle commands are solved once.

    Parameters
    ----------
    torque_ff_Nm : ndarray, shape (n, 3)
        Feed-forward torque of the steps to allocate, N m (a whole number of cycles, or
        a last partial one).
    thrusters : Thrusters
        The nominal thruster set.
    diagnosis : ThrusterDiagnosis
        What the bank found.
    dt_s : float
        Step, s.

    Returns
    -------
    ndarray, shape (n, N)
        Commanded openings in [0, 1]; the dropped thruster's column is zero.

    Raises
    ------
    ValueError
        When a cycle's command is outside the remaining thrusters' envelope, naming the
        diagnosis and the cycle.
    """
    torque = np.asarray(torque_ff_Nm, dtype=float)
    if torque.ndim != 2 or torque.shape[1] != 3:
        raise ValueError(f"torque_ff_Nm must have shape (n, 3), got {torque.shape}")
    left = _remaining_thrusters(thrusters, diagnosis)
    wrench = _fault_wrench(thrusters, diagnosis)
    # the fault's torque alone must be within the remaining thrusters' envelope
    balance_ok = not np.any(wrench) or _torque_on_times(-wrench[3:], left) is not None
    per_cycle = int(round(thrusters.cycle_s / dt_s))
    out = np.zeros((torque.shape[0], thrusters.count))
    cache: dict[tuple[int, bytes], np.ndarray] = {}
    for start in range(0, torque.shape[0], per_cycle):
        stop = min(start + per_cycle, torque.shape[0])
        m = stop - start
        cmd = np.concatenate([np.zeros(3), torque[start:stop].mean(axis=0)]) - wrench
        if not np.any(cmd):
            continue
        key = (m, cmd.tobytes())
        block = cache.get(key)
        if block is None:
            cycle = dataclasses.replace(left, cycle_s=m * dt_s)
            on = _cycle_on_times(cmd, cycle, balance_ok)
            if on is None:
                raise ValueError(
                    f"no recovery for {diagnosis.label} {diagnosis.kind} (magnitude "
                    f"{diagnosis.magnitude:.3g}): the remaining thrusters cannot balance "
                    f"its torque {(-wrench[3:]).tolist()} N m"
                )
            block = cycle_openings(on, dt_s, m * dt_s)
            cache[key] = block
        out[start:stop] = block
    return out


def delivered_impulse(
    openings: np.ndarray, fault: Fault, case: StudyCase, from_step: int
) -> float:
    """Total valve-open impulse ``Σ_k Σ_i u_i F_i Δt`` the thrusters deliver from a step, N s.

    The fuel measure: the commanded openings through the fault (3.21): a leaking thruster
    opens at least m, a stuck-open one fully, a stuck-closed one not at all; a loss of
    effectiveness burns the commanded time at the full propellant flow.

    Parameters
    ----------
    openings : ndarray, shape (n_steps, N)
        Commanded openings of the run.
    fault : Fault
        The injected fault.
    case : StudyCase
        The study case.
    from_step : int
        First step counted.

    Returns
    -------
    float
        Impulse of the valve-open times, N s.
    """
    dt = case.simulation.dt_s
    u = np.array(openings[from_step:], dtype=float)
    k_f = fault.kernel_values(dt, case.simulation.n_steps)[4] if fault.kind != "none" else None
    if k_f is not None and fault.component is not None:
        active = np.arange(from_step, from_step + u.shape[0]) >= k_f
        i = fault.component - 1
        if fault.kind == "leakage":
            u[active, i] = np.maximum(u[active, i], fault.magnitude)
        elif fault.kind == "stuck_open":
            u[active, i] = 1.0
        elif fault.kind == "stuck_closed":
            u[active, i] = 0.0
    return float(np.sum(u @ np.asarray(case.thrusters.max_thrust_N, dtype=float)) * dt)


@dataclass(frozen=True)
class RecoveryResult:
    """A run with and without recovery, scored from the recovery on.

    Attributes
    ----------
    diagnosis : ThrusterDiagnosis or None
        What the bank found (None: no thruster isolation, or a window too short).
    recovery_step : int or None
        First step of the recovered schedule (None: no recovery).
    without : RunResult
        The run as it is, its pointing scored from ``recovery_step`` plus the
        controller's settling time on.
    recovered : RunResult or None
        The run with the recovered schedule from ``recovery_step``, scored likewise.
    impulse_without_Ns, impulse_with_Ns : float
        Valve-open impulse from ``recovery_step`` on (:func:`delivered_impulse`), N s.
    unloaded_step : int or None
        First step after the unloading of the fault's momentum.

    Both runs are traced every RCS cycle (3 s).
    """

    diagnosis: ThrusterDiagnosis | None
    recovery_step: int | None
    without: RunResult
    recovered: RunResult | None
    impulse_without_Ns: float
    impulse_with_Ns: float
    unloaded_step: int | None = None

    @property
    def pointing_rms_without_arcsec(self) -> float:
        """RMS of the three axes' pointing RMS without recovery, after the switch, arcsec."""
        return float(np.sqrt(np.mean(self.without.pointing_rms_rad**2)) / _ARCSEC)

    def _wheel_speed_after(self, run: RunResult) -> float:
        rows = run.t_s >= (self.unloaded_step or 0) * run.case.simulation.dt_s - 1e-9
        return float(np.abs(run.traces.wheel_speed[rows]).max()) if rows.any() else math.nan

    @property
    def wheel_speed_without_rad_s(self) -> float:
        """Largest true wheel speed after the unloading, without recovery (3-s rows), rad/s."""
        return self._wheel_speed_after(self.without)

    @property
    def wheel_speed_with_rad_s(self) -> float:
        """The same with recovery, rad/s (NaN without a recovery)."""
        return math.nan if self.recovered is None else self._wheel_speed_after(self.recovered)

    @property
    def pointing_rms_with_arcsec(self) -> float:
        """The same with recovery, arcsec (NaN without a recovery)."""
        if self.recovered is None:
            return math.nan
        return float(np.sqrt(np.mean(self.recovered.pointing_rms_rad**2)) / _ARCSEC)


def _run(
    case: StudyCase,
    scenario: Scenario,
    fault: Fault,
    seed: int | np.random.SeedSequence,
    uncertain: bool,
    calibration: Calibration,
    design: object,
    record_every: int = 0,
) -> RunResult:
    """One kernel run of ``scenario`` (schedule, scoring) from the run seed."""
    noise_seed, unc_seed = run_seeds(seed)
    unc = (
        draw_uncertainty(case, np.random.default_rng(unc_seed)).restricted_to(UNCERTAINTY_SOURCES)
        if uncertain
        else nominal_uncertainty(case)
    )
    noise = _draw_noise(case, np.random.default_rng(noise_seed))
    params = _kernel_arrays(_loop_params(case, scenario, fault, unc, calibration, False, design))
    summary = empty_summary(
        params.fdi.log_steps, len(CROSSING_SCALES), params.fdi.diagnosis_segments
    )
    rows = 0 if record_every == 0 else -(-case.simulation.n_steps // record_every)
    traces = empty_traces(rows, 0, params.fdi_model.p0_diag.shape[0])
    t0 = time.perf_counter()
    x_final = run_closed_loop(params, noise, record_every, summary, traces)
    wall = time.perf_counter() - t0
    count = max(summary.pointing_sq[3], 1.0)
    return RunResult(
        case=case,
        fault=fault,
        seed=seed,
        uncertain=uncertain,
        uncertainty=unc,
        record_every=record_every,
        pointing_rms_rad=np.sqrt(summary.pointing_sq[:3] / count),
        max_wheel_speed_rad_s=float(summary.extremes[0]),
        max_wheel_command_Nm=float(summary.extremes[1]),
        x_final=x_final,
        wall_s=wall,
        calibration=calibration,
        design=design,
        fdi=summary,
        traces=traces,
        _scenario=scenario,
    )


def _momentum_rows(run: RunResult, model: object) -> np.ndarray:
    """Measured total angular momentum ``J ω + J_w M ω_w`` of a traced run's rows (3.17)."""
    tr = run.traces
    return tr.rate_meas @ model.inertia.T + model.wheel_inertia * tr.wheel_speed_meas @ (
        model.wheel_axes.T
    )


def simulate_with_recovery(
    fault: Fault,
    seed: int | np.random.SeedSequence = 0,
    uncertain: bool = False,
    case: StudyCase | None = None,
    fdi: bool | str = True,
    diagnosis_s: float = 30.0,
    unload_s: float = 120.0,
) -> RecoveryResult:
    """Run a scenario with a thruster fault, and again with the RCS recovering from it.

    The diagnosis reads the first ``diagnosis_s`` of the window every run keeps after
    its first alarm; at the next RCS cycle the schedule switches to
    :func:`recovered_schedule` of the feed-forward torque plus an unloading torque that
    removes, over ``unload_s``, the angular momentum the fault added: the measured total
    momentum at the switch minus that of the same run without the fault (the planner's
    expectation; both from the rate unit and tachometers).

    Parameters
    ----------
    fault : Fault
        The injected fault.
    seed : int or numpy.random.SeedSequence, default 0
        The run seed (as :func:`aocs.simulation.simulate`).
    uncertain : bool, default False
        Draw the second campaign's uncertainties.
    case : StudyCase, optional
        The study case; the shipped one when omitted.
    fdi : bool or str, default True
        The FDI design (an FDI system must run: it is what finds the fault).
    diagnosis_s : float, default 30
        Part of the kept window the diagnosis reads, s (at most
        :data:`aocs.fdi.thruster_faults.DIAGNOSIS_WINDOW_S`).
    unload_s : float, default 120
        Time over which the fault's momentum is unloaded, s.

    Returns
    -------
    RecoveryResult

    Raises
    ------
    ValueError
        Before any run for a bad argument; after the diagnosis when the balance is
        outside the remaining thrusters' envelope.
    """
    case = load_case() if case is None else case
    checked = check_parameters(
        {
            "fault": fault,
            "uncertain": uncertain,
            "fdi": fdi,
            "case": case,
            "diagnosis_s": diagnosis_s,
            "unload_s": unload_s,
        },
        {
            "fault": InstanceOf(Fault, "an aocs.Fault"),
            "uncertain": Boolean(),
            "fdi": FDI_CHOICES,
            "case": InstanceOf(StudyCase, "an aocs.StudyCase"),
            "diagnosis_s": Real(2.0 * DIAGNOSIS_SEGMENT_S, DIAGNOSIS_WINDOW_S),
            "unload_s": Real(0.0, low_open=True),
        },
    )
    if fdi_design(checked["fdi"]) is None:
        raise ValueError("fdi must name an FDI system (True or a design name), got False")
    fault, uncertain = checked["fault"], checked["uncertain"]
    dt = case.simulation.dt_s
    n = case.simulation.n_steps
    per_cycle = int(round(case.thrusters.cycle_s / dt))
    seg = max(1, round(DIAGNOSIS_SEGMENT_S / dt))
    first = simulate(
        fault, seed=seed, uncertain=uncertain, case=case, record_every=per_cycle,
        fdi=checked["fdi"],
    )  # fmt: skip
    scenario = first._scenario
    start, count = (int(v) for v in first.fdi.diagnosis_window)
    used = int(round(checked["diagnosis_s"] / DIAGNOSIS_SEGMENT_S))
    diagnosis, step = None, None
    if first.outcome()["isolated_as"] == "thrusters" and count >= used:
        model = estimator_model(case, first.design)
        diagnosis = diagnose_segments(
            first.fdi.diagnosis_segments[:used],
            scenario.schedule[start : start + used * seg],
            model.thrust_torque,
            dt,
            seg,
        )
        step = -(-(start + used * seg) // per_cycle) * per_cycle  # the next RCS cycle
        if step >= n:
            diagnosis, step = None, None
    settle = int(round(case.controller.settling_s / dt))
    after = np.arange(n) >= (n if step is None else step + settle)
    scored = dataclasses.replace(scenario, score_mask=scenario.score_mask & after)
    args = (fault, seed, uncertain, first.calibration, first.design)
    without = _run(case, scored, *args, per_cycle)
    if step is None:
        return RecoveryResult(None, None, without, None, math.nan, math.nan)
    # the momentum the fault added: measured, against the same run without it
    expected = simulate(
        Fault(), seed=seed, uncertain=uncertain, case=case, record_every=per_cycle,
        fdi=checked["fdi"],
    )  # fmt: skip
    row = step // per_cycle
    excess = _momentum_rows(first, model)[row] - _momentum_rows(expected, model)[row]
    torque = np.array(scenario.guidance.torque_ff[step:n])
    k_unload = min(int(round(checked["unload_s"] / dt)), n - step)
    torque[:k_unload] -= excess / (k_unload * dt)
    schedule = np.array(scenario.schedule)
    schedule[step:] = recovered_schedule(torque, case.thrusters, diagnosis, dt)
    recovered = _run(case, dataclasses.replace(scored, schedule=schedule), *args, per_cycle)
    return RecoveryResult(
        diagnosis,
        step,
        without,
        recovered,
        delivered_impulse(scenario.schedule, fault, case, step),
        delivered_impulse(schedule, fault, case, step),
        step + k_unload,
    )
