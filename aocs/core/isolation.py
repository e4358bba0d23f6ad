"""The isolation rule (4.38, Table 4.1): the decision log and its reading, jitted.

One rule, used by the closed loop as it runs (:func:`aocs.core.closed_loop.run_closed_loop`)
and by the re-decision of a recorded run for other thresholds
(:func:`redecide_recorded`), so the two cannot drift apart:

1. **The log** (:func:`log_decisions`): from the first step at which some decision
   ``λ_i(k) = [g_i(k) >= Υ_i]`` (4.37) is 1 at or after ``isolation_from_step`` (the
   fault's first effect; step 0 for a fault-free run), the decision vectors λ(k) of
   ``log_steps`` steps are kept. Before the FDI system is armed alarms are held, but once
   the fault acts its crossings are logged (unheld), opened only by the rate and wheel
   residuals (6..16) that Table 4.1 isolates with.
2. **The reading** (:func:`isolate_log`): the first logged λ(k) that matches a column of
   Table 4.1 (:func:`match_signature`) decides (for a design that reads the momentum
   balances, a thrusters' match gives way to a later friction match of a wheel whose own
   balance shows its friction off the model while the body's shows no external torque
   error, issue 12); if none does, the first symptoms: the
   first λ(k) with a wheel residual names the wheel when they all belong to one wheel,
   tachometer if its speed residual is among them, friction if only its friction residual
   is. A run whose log never opened (no alarm at or after the fault's first effect) is
   isolated as unknown.

Label codes index :data:`aocs.fdi.isolation.LABELS`: 0 thrusters, 1-4 the tachometers of
wheels 1-4, 5-8 their friction, 9 unknown.
"""

from __future__ import annotations

import numpy as np
from numba import njit

from aocs.core.dimensions import N_RESIDUALS, N_WHEELS
from aocs.core.glr import decisions, record_first_crossings

__all__ = [
    "THRUSTERS",
    "TACHOMETER",
    "FRICTION",
    "UNKNOWN",
    "match_signature",
    "isolate_log",
    "log_decisions",
    "redecide_recorded",
]

#: Label codes (:data:`aocs.fdi.isolation.LABELS`): thrusters, then wheel w (0-based) at
#: ``TACHOMETER + w`` and ``FRICTION + w``, then unknown.
THRUSTERS = 0
TACHOMETER = 1
FRICTION = 1 + N_WHEELS
UNKNOWN = 1 + 2 * N_WHEELS
# residual layout (4.35): attitude 0..5, rate 6..8, wheel speed 9..12, wheel friction 13..16
_RATE = 6
_SPEED = 9
_FRICTION = _SPEED + N_WHEELS


@njit(cache=True, error_model="numpy")
def match_signature(fired: np.ndarray) -> int:
    """The column of Table 4.1 a decision vector matches, or :data:`UNKNOWN`.

    * thrusters: some rate residual fired and no wheel residual (speed or friction); any
      of the three rates suffices, a thruster fault's torque error need not excite every
      axis;
    * wheel w's tachometer: exactly ``wheel<w>_speed`` and ``wheel<w>_friction`` of the
      wheel residuals; wheel w's friction: exactly ``wheel<w>_friction``. The rate
      residuals are *don't care* for the wheel columns: a wheel fault disturbs the
      delivered torque until the friction estimate and its compensation catch up;
    * unknown otherwise (nothing, attitude only, several wheels, a speed residual alone).

    Parameters
    ----------
    fired : ndarray, shape (17,)
        Decision vector λ(k) (4.38), 0/1 or bool.

    Returns
    -------
    int
        Label code.
    """
    wheels = 0
    wheel = -1
    for w in range(N_WHEELS):
        if fired[_SPEED + w] or fired[_FRICTION + w]:
            wheels += 1
            wheel = w
    if wheels == 0:
        for a in range(3):
            if fired[_RATE + a]:
                return THRUSTERS
        return UNKNOWN
    if wheels > 1:
        return UNKNOWN
    if fired[_FRICTION + wheel]:
        return TACHOMETER + wheel if fired[_SPEED + wheel] else FRICTION + wheel
    return UNKNOWN


@njit(cache=True, error_model="numpy")
def isolate_log(log: np.ndarray, friction_shown: np.ndarray) -> tuple[int, int]:
    """Read a decision log (4.38): the first matching λ(k), else the first symptoms.

    Where ``friction_shown`` marks a wheel (the momentum balances over the log's window
    show that wheel's friction off its model and no external torque error,
    :func:`aocs.fdi.isolation.friction_shown`; issue 12), a thrusters' match gives way to
    a later λ(k) of the log that matches that wheel's friction: a thruster fault changes
    the body's total angular momentum, a wheel's friction only moves momentum between the
    wheel and the body (3.17)-(3.18), and its torque step moves the rate residuals first,
    before the friction estimate follows.

    Parameters
    ----------
    log : ndarray, shape (m, 17)
        λ(k) of the m logged steps, 0/1 or bool (rows after the run's end are zeros).
    friction_shown : ndarray of bool, shape (4,)
        The wheels whose balance shows a friction fault; all False for Table 4.1 alone.

    Returns
    -------
    code : int
        Label code (:data:`UNKNOWN` when neither reading names a column).
    row : int
        The row that decided, -1 for unknown.
    """
    for r in range(log.shape[0]):
        code = match_signature(log[r])
        if code != UNKNOWN:
            if code == THRUSTERS:
                for later in range(r + 1, log.shape[0]):
                    wheel_code = match_signature(log[later])
                    if FRICTION <= wheel_code < UNKNOWN and friction_shown[wheel_code - FRICTION]:
                        return wheel_code, later
            return code, r
    # no λ(k) matches: the filter's coupling spread a wheel fault to the other wheels'
    # residuals before the faulty wheel's signature was complete; the first symptoms decide
    for r in range(log.shape[0]):
        wheels = 0
        wheel = -1
        for w in range(N_WHEELS):
            if log[r, _SPEED + w] or log[r, _FRICTION + w]:
                wheels += 1
                wheel = w
        if wheels == 0:
            continue
        if wheels == 1:
            # a tachometer fault moves the speed residual at once; friction never does
            return (TACHOMETER if log[r, _SPEED + wheel] else FRICTION) + wheel, r
        break
    return UNKNOWN, -1


@njit(cache=True, error_model="numpy")
def log_decisions(
    k: int,
    g: np.ndarray,
    thresholds: np.ndarray,
    armed: bool,
    decision_log: np.ndarray,
    log_start: np.ndarray,
) -> None:
    """Log the unheld decisions of step ``k`` for isolation (4.38), opening a log if due.

    For a stack of logs, one per row of ``thresholds`` (the calibrated Υ, or Υ at each
    kept scale): log j holds ``λ_i(k) = [g_i(k) >= Υ_ji]`` (4.37) from its first step on,
    for ``log_steps`` steps. Call only at steps ``k >= isolation_from_step`` with the FDI
    system armed or the fault acting. Before arming only the rate and wheel residuals
    (6..16) open a log: a misalignment bias of the attitude residuals would only use it
    up. The stack is walked by index, with no view of a row: in the closed loop's step
    each view and call costs atomic reference counts, which cost more than the rule
    (issue 13).

    For a run decided with several calibrations (:class:`aocs.core.closed_loop.FdiTuning`),
    ``g`` holds the 17 statistics of each calibration in turn and the logs come in as many
    equal blocks, the first block's on the first calibration's statistics, and so on.

    Parameters
    ----------
    k : int
        Step.
    g : ndarray, shape (17 n_cal,)
        GLR statistics of step k (4.36), of each of ``n_cal`` calibrations in turn.
    thresholds : ndarray, shape (n_logs, 17)
        Υ of each log (4.37); ``n_logs`` a multiple of ``n_cal``.
    armed : bool
        The FDI system is armed at step k.
    decision_log : ndarray, shape (n_logs, log_steps, 17)
        The logs, each filled in place from its start.
    log_start : ndarray of int, shape (n_logs,)
        Step of each log's first λ, -1 while it is closed; updated in place.
    """
    log_steps = decision_log.shape[1]
    per_calibration = thresholds.shape[0] // (g.shape[0] // N_RESIDUALS)
    for j in range(thresholds.shape[0]):
        start = log_start[j]
        if start >= 0 and k - start >= log_steps:
            continue  # full
        first = (j // per_calibration) * N_RESIDUALS  # this log's calibration's statistics
        if start < 0:
            for i in range(0 if armed else _RATE, N_RESIDUALS):
                if g[first + i] >= thresholds[j, i]:
                    log_start[j] = k
                    start = k
                    break
        if start >= 0:
            for i in range(N_RESIDUALS):
                decision_log[j, k - start, i] = 1.0 if g[first + i] >= thresholds[j, i] else 0.0


@njit(cache=True, error_model="numpy")
def redecide_recorded(
    glr: np.ndarray,
    thresholds: np.ndarray,
    arm_step: int,
    fault_step: int,
    isolation_from_step: int,
    log_steps: int,
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Decisions, first crossings and the isolation log of a recorded run (4.37, 4.38).

    The closed loop's own steps on the GLR statistics it recorded at every step: the
    thresholds do not act back on the loop (the FDI system only observes), so for the
    run's calibrated thresholds this gives the kernel's numbers exactly, and for others
    what the kernel would have decided.

    Parameters
    ----------
    glr : ndarray, shape (n_steps, 17)
        g(k) of every step (``RunResult.traces.glr`` of a run with ``record_every=1``).
    thresholds : ndarray, shape (17,)
        Υ_i.
    arm_step : int
        First step of the armed FDI system.
    fault_step : int
        First step at which the fault acts (beyond the run for none).
    isolation_from_step : int
        The fault's first effect step (0 without one).
    log_steps : int
        Length of the log.

    Returns
    -------
    first_cross : ndarray of int, shape (17,)
        First armed step with λ_i = 1, -1 if none.
    decision_log : ndarray, shape (log_steps, 17)
        The log, zeros where not reached.
    log_start : ndarray of int, shape (1,)
        Step of its first row, -1 if it never opened.
    """
    first_cross = np.full(N_RESIDUALS, -1, dtype=np.int64)
    decision_log = np.zeros((log_steps, N_RESIDUALS))
    log_start = np.full(1, -1, dtype=np.int64)
    lam = np.zeros(N_RESIDUALS)
    # the one log as a stack of one (views made once, not per step)
    stacked_thresholds = thresholds.reshape((1, N_RESIDUALS))
    stacked_log = decision_log.reshape((1, log_steps, N_RESIDUALS))
    for k in range(glr.shape[0]):
        armed = k >= arm_step
        if armed:
            decisions(glr[k], thresholds, lam)
            record_first_crossings(lam, k, first_cross)
        if k >= isolation_from_step and (armed or k >= fault_step):
            log_decisions(k, glr[k], stacked_thresholds, armed, stacked_log, log_start)
    return first_cross, decision_log, log_start
