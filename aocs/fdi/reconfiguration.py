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
schedule after it: the diagnosis of the first :data:`RECOVERY_DIAGNOSIS_S` of the window
after the first alarm, the switch at the next RCS cycle, the unloading over
:data:`RECOVERY_UNLOAD_S` of the momentum the fault added, and the openings the filter
assumes. :func:`aocs.simulate` with ``recovery=True`` runs it; no campaign row does, so a
change of the rule leaves the shipped reference study valid.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass

import numpy as np
from scipy.optimize import linprog, lsq_linear

from aocs.fdi.thruster_faults import DIAGNOSIS_SEGMENT_S, ThrusterDiagnosis, diagnose_segments
from aocs.model.case import Thrusters
from aocs.model.rcs import allocate_on_times, rcs_schedule, thrust_matrix

__all__ = [
    "RECOVERY_DIAGNOSIS_S",
    "RECOVERY_UNLOAD_S",
    "RecoveryAction",
    "plan_recovery",
    "recovered_schedule",
    "assumed_openings",
    "remaining_thrusters",
    "fault_wrench",
]

#: Part of the window after the first alarm that a recovery's diagnosis reads, s: a
#: stuck-open thruster's torque (~1 N m against the wheels' 0.2 N m) saturates the wheels
#: within seconds, so the recovery cannot wait for the whole window.
RECOVERY_DIAGNOSIS_S = 30.0
#: Time over which the RCS unloads the momentum the fault added before the switch, s.
RECOVERY_UNLOAD_S = 120.0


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
    """

    diagnosis: ThrusterDiagnosis
    switch_step: int
    unloaded_step: int
    excess_momentum_Nms: np.ndarray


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


def plan_recovery(
    isolated_as: str | None,
    window_start: int,
    diagnosis_segments: np.ndarray,
    schedule: np.ndarray,
    torque_ff_Nm: np.ndarray,
    thrust_torque: np.ndarray,
    thrusters: Thrusters,
    excess_momentum_Nms: np.ndarray,
    dt_s: float,
    diagnosis_s: float = RECOVERY_DIAGNOSIS_S,
    unload_s: float = RECOVERY_UNLOAD_S,
) -> tuple[RecoveryAction, np.ndarray, np.ndarray] | None:
    """The recovered schedule of a run, from what it measured before the switch.

    After an alarm isolated to the thrusters, the hypothesis bank
    (:func:`aocs.fdi.thruster_faults.diagnose_segments`) reads the first ``diagnosis_s``
    of the window after the first alarm; from the next RCS cycle the RCS realises the
    feed-forward torque around the diagnosed fault (:func:`recovered_schedule`), plus
    over the first ``unload_s`` the torque that removes the momentum the fault added,
    and the filter predicts with :func:`assumed_openings` of the new schedule.

    Parameters
    ----------
    isolated_as : str or None
        The run's equipment isolation; only ``"thrusters"`` is recovered.
    window_start : int
        First step of the window after the first alarm (-1: no alarm).
    diagnosis_segments : ndarray, shape (count, 3)
        The window's kept momentum-balance segments (``LoopSummary.diagnosis_segments``).
    schedule : ndarray, shape (n_steps, N)
        The scenario's commanded openings.
    torque_ff_Nm : ndarray, shape (n_steps, 3)
        The guidance feed-forward torque, N m.
    thrust_torque : ndarray, shape (3, N)
        The flight software's torque per thruster at full opening, N m.
    thrusters : Thrusters
        The nominal thruster set.
    excess_momentum_Nms : ndarray, shape (n_cycles, 3)
        Measured minus planned total angular momentum at each RCS cycle's start, N m s.
    dt_s : float
        Step, s.
    diagnosis_s : float, default :data:`RECOVERY_DIAGNOSIS_S`
        Part of the window the diagnosis reads, s.
    unload_s : float, default :data:`RECOVERY_UNLOAD_S`
        Time over which the fault's momentum is unloaded, s.

    Returns
    -------
    tuple of (RecoveryAction, ndarray, ndarray) or None
        What was done, the whole run's new commanded openings and the openings the
        filter assumes; None when there is nothing to recover (no thruster isolation, a
        window shorter than ``diagnosis_s``, or no RCS cycle left after it).

    Raises
    ------
    ValueError
        When the remaining thrusters cannot balance the diagnosed fault
        (:func:`recovered_schedule`).
    """
    seg = max(1, round(DIAGNOSIS_SEGMENT_S / dt_s))
    per_cycle = int(round(thrusters.cycle_s / dt_s))
    used = int(round(diagnosis_s / DIAGNOSIS_SEGMENT_S))
    n = schedule.shape[0]
    if isolated_as != "thrusters" or window_start < 0 or diagnosis_segments.shape[0] < used:
        return None
    start = int(window_start)
    diagnosis = diagnose_segments(
        diagnosis_segments[:used], schedule[start : start + used * seg], thrust_torque, dt_s, seg
    )
    step = -(-(start + used * seg) // per_cycle) * per_cycle  # the next RCS cycle
    if step >= n:
        return None
    excess = np.array(excess_momentum_Nms[step // per_cycle], dtype=float)
    torque = np.array(torque_ff_Nm[step:n], dtype=float)
    k_unload = min(int(round(unload_s / dt_s)), n - step)
    torque[:k_unload] -= excess / (k_unload * dt_s)
    recovered = np.array(schedule, dtype=float)
    recovered[step:] = recovered_schedule(torque, thrusters, diagnosis, dt_s)
    assumed = recovered.copy()
    assumed[step:] = assumed_openings(recovered[step:], diagnosis)
    return RecoveryAction(diagnosis, step, step + k_unload, excess), recovered, assumed
