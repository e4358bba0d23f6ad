"""Reconfiguration after a thruster diagnosis, the R of FDIR (issue 14).

Once the hypothesis bank has named a thruster fault (:mod:`aocs.fdi.thruster_faults`), the
RCS allocates the rest of the scenario around it (:func:`recovered_schedule`), with the
minimum-on-time programme of 5.1.3 (:func:`aocs.model.rcs.rcs_schedule`) on a thruster set
that says what is left:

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

The FDI filter is told as much (:func:`assumed_openings`): from the switch on it predicts
with the openings the diagnosed fault makes of the commanded ones (3.21), so its friction
states no longer take up a torque it does not know.

:func:`plan_recovery` is the whole rule, from what a run measured up to the switch to the
schedule after it: the diagnosis of the window after the first alarm as soon as it is
decisive (:func:`decisive_diagnosis`), the switch at the next RCS cycle, the unloading over
:data:`RECOVERY_UNLOAD_S` of the momentum the fault added, and the openings the filter
assumes. :func:`aocs.simulate` with ``recovery=True`` runs it; no campaign row does, so a
change of the rule leaves the shipped reference study valid.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
import pandas as pd
from scipy.optimize import linprog, lsq_linear

from aocs.fdi.thruster_faults import DIAGNOSIS_SEGMENT_S, ThrusterDiagnosis, diagnose_segments
from aocs.model.case import StudyCase, Thrusters
from aocs.model.rcs import allocate_on_times, rcs_schedule, thrust_matrix

__all__ = [
    "RECOVERY_DIAGNOSIS_S",
    "RECOVERY_UNLOAD_S",
    "RECOVERY_MIN_DIAGNOSIS_S",
    "RECOVERY_RATE_DAMPING_S",
    "RECOVERY_EVIDENCE",
    "RecoveryAction",
    "RecoveryMeasurements",
    "decisive_diagnosis",
    "plan_recovery",
    "recovered_schedule",
    "assumed_openings",
    "remaining_thrusters",
    "fault_wrench",
]

#: The longest part of the window after the first alarm that a recovery's diagnosis
#: reads, s: the whole kept window. The recovery switches as soon as the diagnosis is
#: decisive (:func:`decisive_diagnosis`): within seconds for a stuck-open thruster, whose
#: torque (~1 N m against the wheels' 0.2 N m) saturates the wheels, later for a small
#: leak, which the wheels hold meanwhile and a few seconds of data would misname.
RECOVERY_DIAGNOSIS_S = 300.0
#: The shortest part it reads, s.
RECOVERY_MIN_DIAGNOSIS_S = 3.0
#: Evidence the diagnosis needs before the RCS acts on it: the log-likelihood ratio of
#: the best hypothesis against the best one that would recover differently, and against
#: no fault at all (ln 1000: odds of a thousand to one).
RECOVERY_EVIDENCE = float(np.log(1000.0))
#: Time over which the RCS unloads the momentum the fault added to the wheels before the
#: switch, s: slowly, so that the wheels (0.2 N m) reject the unloading torque meanwhile.
RECOVERY_UNLOAD_S = 120.0
#: Time over which the RCS removes the body's rate error at the switch, s: two RCS
#: cycles, so that the remaining thrusters take it at about 1 N m, five times what the
#: wheels could. An error the wheels' torque limit removes as fast is left to the
#: controller.
RECOVERY_RATE_DAMPING_S = 6.0


@dataclass(frozen=True)
class RecoveryAction:
    """What a recovery did: the diagnosis it acted on, when, and the momentum it unloaded.

    Attributes
    ----------
    diagnosis : ThrusterDiagnosis
        The hypothesis bank's answer on the first ``diagnosis_s`` of the window after
        the first alarm.
    switch_step : int
        First step of the recovered schedule: the first RCS cycle after that part.
    unloaded_step : int
        First step after the unloading.
    excess_momentum_Nms : ndarray, shape (3,)
        Measured total angular momentum ``J ω + J_w M ω_w`` (3.17) at the switch minus
        the planned one, N m s.
    correction : tuple of (int, ThrusterDiagnosis) or None
        The step of the magnitude's correction at the window's end, and the diagnosis
        it acted on (None: no correction).
    """

    diagnosis: ThrusterDiagnosis
    switch_step: int
    unloaded_step: int
    excess_momentum_Nms: np.ndarray
    correction: tuple[int, ThrusterDiagnosis] | None = None


@dataclass(frozen=True)
class RecoveryMeasurements:
    """What a run measured that a recovery may act on: the flight software's view.

    Attributes
    ----------
    isolated_as : str or None
        The equipment isolation of the first alarm.
    window_start : int
        First step of the window after the first alarm (-1: no alarm).
    diagnosis_segments : ndarray, shape (count, 3)
        The window's kept momentum-balance segments (``LoopSummary.diagnosis_segments``).
    momentum_excess_Nms : ndarray, shape (n_cycles, 3)
        Measured minus planned total angular momentum at each RCS cycle's start, N m s.
    body_momentum_error_Nms : ndarray, shape (n_cycles, 3)
        The body's part of it, ``J (ω̂ - ω_ref)`` with the filter's rate and the
        guidance's, N m s.
    attitude_error_rad : ndarray, shape (n_cycles, 3)
        The controller's measured attitude error (star tracker 1) at each cycle's start,
        rad.
    wheel_speed_rad_s : ndarray, shape (n_cycles, 4)
        The tachometers' readings at each cycle's start, rad/s.
    """

    isolated_as: str | None
    window_start: int
    diagnosis_segments: np.ndarray
    momentum_excess_Nms: np.ndarray
    body_momentum_error_Nms: np.ndarray
    attitude_error_rad: np.ndarray
    wheel_speed_rad_s: np.ndarray


def remaining_thrusters(thrusters: Thrusters, diagnosis: ThrusterDiagnosis) -> Thrusters:
    """The thruster set the allocation may rely on after the diagnosis.

    Parameters
    ----------
    thrusters : Thrusters
        The nominal thruster set.
    diagnosis : ThrusterDiagnosis
        What the bank found.

    Returns
    -------
    Thrusters
        A stuck-closed, leaking or stuck-open thruster at thrust 0; after a loss of
        effectiveness m̂ every thrust ``(1 - m̂) F_i`` (m̂ clipped to [0, 0.99]).
    """
    thrust = np.array(thrusters.max_thrust_N, dtype=float)
    if diagnosis.kind == "loe":
        thrust = thrust * (1.0 - float(np.clip(diagnosis.magnitude, 0.0, 0.99)))
    else:
        thrust[diagnosis.thruster - 1] = 0.0
    return dataclasses.replace(thrusters, max_thrust_N=thrust)


def fault_wrench(thrusters: Thrusters, diagnosis: ThrusterDiagnosis) -> np.ndarray:
    """Force and torque a leaking or stuck-open thruster adds, as estimated (3.7)-(3.9).

    Parameters
    ----------
    thrusters : Thrusters
        The nominal thruster set.
    diagnosis : ThrusterDiagnosis
        What the bank found.

    Returns
    -------
    ndarray, shape (6,)
        ``m̂ F_i [f_i ; r_i × f_i]`` (m̂ = 1 when stuck open, clipped to [0, 1] for a
        leak); zero for the other kinds.
    """
    if diagnosis.kind not in ("leakage", "stuck_open"):
        return np.zeros(6)
    m = 1.0 if diagnosis.kind == "stuck_open" else float(np.clip(diagnosis.magnitude, 0.0, 1.0))
    return m * thrust_matrix(thrusters)[:, diagnosis.thruster - 1]


def _quantised(on_times: np.ndarray, thrusters: Thrusters) -> np.ndarray:
    """On-times rounded to the valve's quantum, within the cycle."""
    q = thrusters.on_time_quantum_s
    return np.clip(np.round(on_times / q) * q, 0.0, thrusters.cycle_s)


def _usable(thrusters: Thrusters) -> tuple[np.ndarray, np.ndarray]:
    """The thrust matrix's columns of the thrusters with thrust left, and their indices."""
    used = np.flatnonzero(np.asarray(thrusters.max_thrust_N, dtype=float) > 0.0)
    return thrust_matrix(thrusters)[:, used], used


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

    Cycle by cycle of ``thrusters.cycle_s`` from the first step of ``torque_ff_Nm``, by
    :func:`aocs.model.rcs.rcs_schedule` on the remaining thrusters, with the faulty
    thruster's estimated force and torque as a known input and the fallbacks of the
    module docstring beyond the envelope.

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
        diagnosis and the fault's torque.
    """
    torque = np.asarray(torque_ff_Nm, dtype=float)
    if torque.ndim != 2 or torque.shape[1] != 3:
        raise ValueError(f"torque_ff_Nm must have shape (n, 3), got {torque.shape}")
    left = remaining_thrusters(thrusters, diagnosis)
    wrench = fault_wrench(thrusters, diagnosis)
    # the fault's torque alone must be within the remaining thrusters' envelope
    balance_ok = not np.any(wrench) or _torque_on_times(-wrench[3:], left) is not None

    def solve(cmd: np.ndarray, cycle: Thrusters) -> np.ndarray:
        on = _cycle_on_times(cmd, cycle, balance_ok)
        if on is None:
            raise ValueError(
                f"no recovery for {diagnosis.label} {diagnosis.kind} (magnitude "
                f"{diagnosis.magnitude:.3g}): the remaining thrusters cannot balance "
                f"its torque {(-wrench[3:]).tolist()} N m"
            )
        return on

    return rcs_schedule(torque, left, dt_s, known_wrench=wrench, cycle_on_times=solve)


def assumed_openings(openings: np.ndarray, diagnosis: ThrusterDiagnosis) -> np.ndarray:
    """The openings the diagnosed fault makes of the commanded ones (3.21), as estimated.

    What the FDI filter predicts with after a recovery: a leaking thruster opens at
    least m̂, a stuck-open one fully, a stuck-closed one not at all, and a loss of
    effectiveness m̂ scales every opening by ``1 - m̂``.

    Parameters
    ----------
    openings : ndarray, shape (n, N)
        Commanded openings.
    diagnosis : ThrusterDiagnosis
        What the bank found.

    Returns
    -------
    ndarray, shape (n, N)
        The openings as the diagnosed fault delivers them (a new array).
    """
    out = np.array(openings, dtype=float)
    m = float(diagnosis.magnitude)
    if diagnosis.kind == "loe":
        return out * (1.0 - float(np.clip(m, 0.0, 1.0)))
    i = diagnosis.thruster - 1
    if diagnosis.kind == "leakage":
        out[:, i] = np.maximum(out[:, i], float(np.clip(m, 0.0, 1.0)))
    elif diagnosis.kind == "stuck_open":
        out[:, i] = 1.0
    else:
        out[:, i] = 0.0
    return out


def _evidence(diagnosis: ThrusterDiagnosis, n_segments: int) -> float:
    """Log-likelihood ratio of the bank's best hypothesis against its nearest rivals.

    The rivals are the best hypothesis that would recover differently (another thruster,
    or another kind; a leak and a stuck-open thruster are one model) and no fault at all.
    With white Gaussian segment errors of unknown variance, each hypothesis at its own
    maximum-likelihood variance ``RSS / n`` over the ``n = 3 m`` components, the
    generalised likelihood ratio against a rival is ``(n / 2) ln(RSS_r / RSS_1)``: with
    few segments it asks for a larger ratio than a variance taken as known would.
    """
    table = diagnosis.hypotheses
    best = table.iloc[0]
    if pd.isna(best["thruster"]):
        same_thruster = table["thruster"].isna()
    else:
        same_thruster = table["thruster"] == best["thruster"]
    same = (table["kind"] == best["kind"]) & same_thruster
    rival = min(float(table.loc[~same, "rss"].min()), diagnosis.rss_no_fault)
    rss = max(float(best["rss"]), np.finfo(float).tiny)
    return 1.5 * n_segments * float(np.log(max(rival, rss) / rss))


def decisive_diagnosis(
    segments: np.ndarray,
    openings: np.ndarray,
    thrust_torque: np.ndarray,
    dt_s: float,
    segment_steps: int,
    longest_s: float = RECOVERY_DIAGNOSIS_S,
    shortest_s: float = RECOVERY_MIN_DIAGNOSIS_S,
    evidence: float = RECOVERY_EVIDENCE,
) -> tuple[ThrusterDiagnosis, int] | None:
    """The first diagnosis of the window after the alarm that is decisive enough to act on.

    A sequential test: the hypothesis bank (:func:`aocs.fdi.thruster_faults.diagnose_segments`)
    on the first m segments, m growing from ``shortest_s``, until the log-likelihood
    ratio of its best hypothesis against the best one that would recover differently and
    against no fault reaches ``evidence``; at ``longest_s`` (or the window's end) its
    answer is taken as it is. The bank is rerun every segment for the first 30 s, then
    every 5 s (a computing shortcut: a flight system would test every segment).

    Parameters
    ----------
    segments : ndarray, shape (count, 3)
        The window's kept momentum-balance segments, N m s.
    openings : ndarray, shape (count × segment_steps, N)
        Commanded openings of the window's steps.
    thrust_torque : ndarray, shape (N, 3)
        Full-opening torque of each thruster on the nominal geometry, N m.
    dt_s : float
        Step, s.
    segment_steps : int
        Steps per segment.
    longest_s, shortest_s : float
        The longest and shortest part of the window read, s.
    evidence : float, default :data:`RECOVERY_EVIDENCE`
        Log-likelihood ratio needed.

    Returns
    -------
    tuple of (ThrusterDiagnosis, int) or None
        The diagnosis and the segments it read; None for a window shorter than
        ``shortest_s``.
    """
    seg_s = segment_steps * dt_s
    count = min(segments.shape[0], int(round(longest_s / seg_s)))
    first = max(2, int(round(shortest_s / seg_s)))
    if count < first:
        return None
    fine = int(round(30.0 / seg_s))
    coarse = max(1, int(round(5.0 / seg_s)))
    checks = [*range(first, min(fine, count) + 1), *range(fine + coarse, count + 1, coarse)]
    if checks[-1] != count:
        checks.append(count)
    for m in checks:
        diagnosis = diagnose_segments(
            segments[:m], openings[: m * segment_steps], thrust_torque, dt_s, segment_steps
        )
        if m == count or _evidence(diagnosis, m) >= evidence:
            return diagnosis, m
    raise AssertionError("unreachable: the last check returns")  # pragma: no cover


def _refined(
    diagnosis: ThrusterDiagnosis,
    residual: np.ndarray,
    commanded: np.ndarray,
    thrust_torque: np.ndarray,
    dt_s: float,
    segment_steps: int,
) -> ThrusterDiagnosis:
    """The diagnosis with its magnitude corrected from the segments after the switch.

    After the switch the kept segments are the torque error left against the assumed
    openings (:func:`assumed_openings` of the ``commanded`` ones): ``δ A_i 1[u_i ≤ m̂]``
    for a leak of opening ``m̂ + δ``, ``-δ Σ u A`` for a loss of effectiveness ``m̂ + δ``
    (3.21, to first order), linear in δ.
    """
    edges = np.arange(residual.shape[0] + 1) * segment_steps
    cum = np.zeros((commanded.shape[0] + 1, 3))
    if diagnosis.kind == "loe":
        per_step = -(commanded @ thrust_torque)
    else:
        i = diagnosis.thruster - 1
        opened = commanded[:, i] <= diagnosis.magnitude  # the leak holds the valve at m̂
        per_step = opened[:, None] * thrust_torque[i]
    cum[1:] = np.cumsum(per_step, axis=0) * dt_s
    x = (cum[edges[1:]] - cum[edges[:-1]]).ravel()
    xx = float(x @ x)
    if xx <= 0.0:
        return diagnosis
    y = residual.ravel()
    delta = float(x @ y) / xx
    rss = float(np.sum((y - delta * x) ** 2))
    sigma = float(np.sqrt(rss / max(y.size - 1, 1) / xx))
    return dataclasses.replace(
        diagnosis,
        magnitude=float(np.clip(diagnosis.magnitude + delta, 0.0, 1.0)),
        magnitude_sigma=sigma,
    )


def _switched(
    schedule: np.ndarray,
    assumed_before: np.ndarray,
    torque_ff: np.ndarray,
    step: int,
    diagnosis: ThrusterDiagnosis,
    excess: np.ndarray,
    body: np.ndarray,
    thrusters: Thrusters,
    wheel_torque_Nm: float,
    dt_s: float,
    unload_s: float,
) -> tuple[np.ndarray, np.ndarray, int]:
    """The schedule and assumed openings, new from ``step`` on; the step after unloading."""
    n = schedule.shape[0]
    torque = np.array(torque_ff[step:n], dtype=float)
    k_unload = min(int(round(unload_s / dt_s)), n - step)
    k_damp = min(int(round(RECOVERY_RATE_DAMPING_S / dt_s)), k_unload)
    if np.linalg.norm(body) <= wheel_torque_Nm * k_damp * dt_s:
        body = np.zeros(3)  # the wheels remove it as fast: left to the controller
    # the body's rate error at once, while the wheels hold the attitude; the momentum
    # the wheels took up slowly, within what they can reject meanwhile
    torque[:k_damp] -= body / (k_damp * dt_s)
    torque[:k_unload] -= (excess - body) / (k_unload * dt_s)
    recovered = np.array(schedule, dtype=float)
    recovered[step:] = recovered_schedule(torque, thrusters, diagnosis, dt_s)
    assumed = np.array(assumed_before, dtype=float)
    assumed[step:] = assumed_openings(recovered[step:], diagnosis)
    return recovered, assumed, step + k_unload


def plan_recovery(
    measured: RecoveryMeasurements,
    schedule: np.ndarray,
    torque_ff_Nm: np.ndarray,
    thrust_torque: np.ndarray,
    case: StudyCase,
    rerun: Callable[[np.ndarray, np.ndarray], RecoveryMeasurements] | None = None,
    diagnosis_s: float = RECOVERY_DIAGNOSIS_S,
    unload_s: float = RECOVERY_UNLOAD_S,
) -> tuple[RecoveryAction, np.ndarray, np.ndarray] | None:
    """The recovered schedule of a run, from what it measured before each switch.

    After an alarm isolated to the thrusters, the hypothesis bank
    (:func:`aocs.fdi.thruster_faults.diagnose_segments`) reads the window after the first
    alarm until its answer is decisive (:func:`decisive_diagnosis`, at most
    ``diagnosis_s``); from the next RCS cycle the RCS realises the feed-forward torque
    around the diagnosed fault (:func:`recovered_schedule`), removes the body's rate
    error over :data:`RECOVERY_RATE_DAMPING_S` and the momentum the fault gave the
    wheels over ``unload_s``, and the filter predicts with :func:`assumed_openings` of
    the new schedule. A leak's or a loss of effectiveness' magnitude, read early, is
    then corrected once: ``rerun`` gives what the recovered run measures, whose window
    after the switch holds the torque error left against the assumed openings; at the
    window's end the magnitude is refitted from it (:func:`_refined`), without a second
    unloading. Every decision reads only what was measured before it.

    Parameters
    ----------
    measured : RecoveryMeasurements
        What the run measured.
    schedule : ndarray, shape (n_steps, N)
        The scenario's commanded openings.
    torque_ff_Nm : ndarray, shape (n_steps, 3)
        The guidance feed-forward torque, N m.
    thrust_torque : ndarray, shape (N, 3)
        The flight software's torque per thruster at full opening, N m.
    case : StudyCase
        The study case (the thrusters, the step).
    rerun : callable, optional
        ``rerun(schedule, assumed) -> RecoveryMeasurements``: the same run with another
        schedule and assumed openings. Without it there is no correction.
    diagnosis_s : float, default :data:`RECOVERY_DIAGNOSIS_S`
        The longest part of the window the diagnosis reads, s.
    unload_s : float, default :data:`RECOVERY_UNLOAD_S`
        Time over which the wheels' momentum is unloaded, s.

    Returns
    -------
    tuple of (RecoveryAction, ndarray, ndarray) or None
        What was done, the whole run's new commanded openings and the openings the
        filter assumes; None when there is nothing to recover (no thruster isolation, a
        window shorter than :data:`RECOVERY_MIN_DIAGNOSIS_S`, or no RCS cycle left after
        the diagnosis).

    Raises
    ------
    ValueError
        When the remaining thrusters cannot balance the diagnosed fault
        (:func:`recovered_schedule`).
    """
    dt_s, thrusters = case.simulation.dt_s, case.thrusters
    wheel_torque = float(case.wheels.torque_limit_Nm)
    seg = max(1, round(DIAGNOSIS_SEGMENT_S / dt_s))
    per_cycle = int(round(thrusters.cycle_s / dt_s))
    n = schedule.shape[0]
    if measured.isolated_as != "thrusters" or measured.window_start < 0:
        return None
    start = int(measured.window_start)
    segments = measured.diagnosis_segments
    found = decisive_diagnosis(
        segments,
        schedule[start : start + segments.shape[0] * seg],
        thrust_torque,
        dt_s,
        seg,
        diagnosis_s,
    )
    if found is None:
        return None
    diagnosis, used = found
    step = -(-(start + used * seg) // per_cycle) * per_cycle  # the next RCS cycle
    if step >= n:
        return None
    row = step // per_cycle
    excess = np.array(measured.momentum_excess_Nms[row], dtype=float)
    body = np.array(measured.body_momentum_error_Nms[row], dtype=float)
    recovered, assumed, unloaded = _switched(
        schedule, schedule, torque_ff_Nm, step, diagnosis, excess, body, thrusters, wheel_torque,
        dt_s, unload_s,
    )  # fmt: skip
    action = RecoveryAction(diagnosis, step, unloaded, excess)
    window_end = start + segments.shape[0] * seg
    first_after = -(-(step - start) // seg)  # first segment wholly after the switch
    if rerun is None or diagnosis.kind not in ("leakage", "loe"):
        return action, recovered, assumed
    shortest = int(round(RECOVERY_MIN_DIAGNOSIS_S / DIAGNOSIS_SEGMENT_S))
    if segments.shape[0] - first_after < shortest:
        return action, recovered, assumed
    again = rerun(recovered, assumed)
    residual = again.diagnosis_segments[first_after:]
    lo, hi = start + first_after * seg, start + again.diagnosis_segments.shape[0] * seg
    refined = _refined(diagnosis, residual, recovered[lo:hi], thrust_torque, dt_s, seg)
    step2 = -(-max(hi, window_end) // per_cycle) * per_cycle
    if step2 >= n:
        return action, recovered, assumed
    recovered, assumed, _ = _switched(
        recovered,
        assumed,
        torque_ff_Nm,
        step2,
        refined,
        # no unloading: the little the error left gave the wheels stays there, as an
        # unloading torque is a disturbance the controller holds only with an error
        np.zeros(3),
        np.zeros(3),
        thrusters,
        wheel_torque,
        dt_s,
        unload_s,
    )
    action = dataclasses.replace(action, correction=(step2, refined))
    return action, recovered, assumed
