"""Outcome of one run by the thesis' performance indices (3.2.2, 5.2).

The indices are computed after the run from the commanded thruster openings and the first
threshold crossing of each residual's GLR (4.36)-(4.37). Definitions followed (5.2, where
the thesis restates 3.2.2 with the decision vector λ and the correct decision vector λ_f
of the fault; λ_f = 0 for a fault-free case, before the fault acts, and for a fault that
never acts):

* **detectable**: the fault has an actual effect (footnote of 3.2.2), i.e. the faulty
  equipment output differs from the fault-free one at some step of the run
  (:func:`first_effect_step`).
* **false alarm**: any λ_i = 1 while λ_f = 0: any alarm in a fault-free run or in a run
  whose fault never acts, and any alarm before the fault's first effect (before t_f for
  every kind but ``loe`` and ``stuck_closed``, whose effect waits for the first opening
  command of a faulty thruster; also ``leakage``/``stuck_open`` when the faulty thruster
  is commanded at or above the leak/fully open at t_f, a matter of a few steps at most).
  ``alarm_before_t_f`` gives the literal "alarm before t_f" reading as well.
* **detected** (correct detection): a detectable fault, an alarm at or after its first
  effect, and no false alarm. A run with a false alarm is not also counted as detected,
  even if residuals cross again after the fault: in the thesis' Table 5.5 the detection,
  false-alarm and miss-detection percentages of each fault add up to 100 %, so the three
  are exclusive.
* **missed** (miss-detection): a detectable fault and no alarm *during the entire
  simulation* (5.2). A run whose only alarms precede the fault is a false alarm, not a
  miss. For a detectable fault exactly one of false alarm, detected, missed holds.
* **time to detection** (detected runs only): from the first step of the fault (k_f, the
  first step with ``k dt >= t_f``) for leakage, stuck open and the wheel faults; from the
  first opening command of a faulty thruster at or after k_f for ``loe`` and
  ``stuck_closed``; both in steps times dt.
* **isolation** (detected runs only; in Tables 5.4-5.5 equipment isolation plus equipment
  miss-isolation equals detection, and fault-type isolation plus fault-type
  miss-isolation equals equipment isolation): the decision vectors λ(k) the closed loop
  logs from the first alarm after the fault's first effect (the run's first alarm when it
  has none) are read by the one rule of :mod:`aocs.core.isolation`: the first λ(k) that
  matches a column of Table 4.1, else the first symptoms
  (:func:`aocs.fdi.isolation.isolate_sequence`). Equipment level: thrusters or the
  faulty wheel; fault-type level (wheel faults only): the exact label, wheel and type. A
  run with no alarm at or after the fault's first effect has no log: ``unknown``.
* **faults before arming** (``t_f`` before ``fdi.arm_after_s``; Table 5.3 draws t_f on
  (0, 7000] s, so about 1 % of a campaign's runs): decisions are held at 0 until arming,
  so such a fault is detected at the arming step at the earliest and its time to
  detection includes the wait. Its isolation reads the kernel's decision log, which opens
  at the fault's own first rate or wheel crossing after its effect, before arming if it
  comes earlier (:mod:`aocs.core.closed_loop`); the decisions at the arming step itself,
  where the fault has spread to nearly every residual, match no signature.
"""

from __future__ import annotations

import math

import numpy as np

from aocs.fdi.isolation import (
    N_RESIDUALS,
    RESIDUAL_NAMES,
    equipment_of,
    isolate_sequence,
)
from aocs.model.faults import THRUSTER_FAULTS, WHEEL_FAULTS, Fault

__all__ = [
    "CROSSING_SCALES",
    "isolation_column",
    "crossing_column",
    "DETECTORS",
    "detector_crossing_column",
    "expected_label",
    "first_effect_step",
    "run_outcome",
]

#: Threshold scales at which every run keeps each residual's first crossing (issue 12):
#: ``2^(j/3)``, j = -6..6, from a quarter to four times the calibrated Υ_i, 1 included
#: exactly. The first armed step with ``g_i >= s Υ_i`` at each of them makes a stored
#: row's detection, false alarm and detection time exact at these scales, without a
#: rerun (:func:`aocs.fdi.redecide.rethreshold_row`): the thresholds do not act back
#: on the loop.
CROSSING_SCALES = tuple(float(2.0 ** (j / 3.0)) for j in range(-6, 7))


def crossing_column(residual: str, scale: float) -> str:
    """Name of a row's column: first crossing time of ``residual`` at ``scale`` × Υ, s.

    Examples
    --------
    >>> crossing_column("rate_x", 1.0)
    'first_cross_s_rate_x_at_1.000'
    """
    return f"first_cross_s_{residual}_at_{scale:.3f}"


#: The detectors every run keeps (issue 15): the thesis' windowed GLR of each residual
#: (4.36), the two-sided CUSUM of each residual (:mod:`aocs.core.cusum`) and the
#: multivariate windowed GLR of each residual group (:func:`aocs.core.glr.group_glr_update`).
DETECTORS = ("glr", "cusum", "group_glr")


def detector_crossing_column(detector: str, group: str, scale: float) -> str:
    """Name of a row's column: a residual group's first alarm time by a detector, s.

    The group alarms at ``scale`` when one of its statistics reaches ``scale`` times its
    calibrated threshold (for the group GLR, its one statistic).

    Examples
    --------
    >>> detector_crossing_column("cusum", "rate", 1.0)
    'first_cross_s_cusum_rate_at_1.000'
    """
    return f"first_cross_s_{detector}_{group}_at_{scale:.3f}"


def isolation_column(scale: float) -> str:
    """Name of a row's column: the isolation label with every threshold at ``scale`` × Υ.

    Examples
    --------
    >>> isolation_column(0.5)
    'isolated_as_at_0.500'
    """
    return f"isolated_as_at_{scale:.3f}"


def expected_label(fault: Fault) -> str | None:
    """Isolation label a correct FDI system gives the fault (Table 4.1).

    Parameters
    ----------
    fault : Fault
        The injected fault.

    Returns
    -------
    str or None
        ``thrusters`` for thruster faults, ``rw<i>_friction`` or ``rw<i>_tachometer`` for
        wheel faults, None for ``none``.
    """
    if fault.kind in THRUSTER_FAULTS:
        return "thrusters"
    if fault.kind == "rw_friction":
        return f"rw{fault.component}_friction"
    if fault.kind == "rw_tachometer":
        return f"rw{fault.component}_tachometer"
    return None


def first_effect_step(fault: Fault, schedule: np.ndarray, dt_s: float) -> int | None:
    """First step at or after the fault where the faulty output differs from the fault-free one.

    With k_f the first step with ``k dt >= t_f`` (:meth:`aocs.model.faults.Fault.kernel_values`)
    and ``u`` the commanded openings, the faulty openings of (3.21) first differ at the
    first ``k >= k_f`` where

    * ``leakage``: ``u_c(k) < m`` (the leak ``max(m, u)`` shows only below m);
    * ``stuck_open``: ``u_c(k) < 1``;
    * ``stuck_closed``: ``u_c(k) > 0`` (the faulty thruster is commanded open);
    * ``loe``: any ``u_i(k) > 0``;
    * ``rw_friction``, ``rw_tachometer``: k_f itself (the friction and the measurement
      change at once).

    Parameters
    ----------
    fault : Fault
        The injected fault.
    schedule : ndarray, shape (n_steps, 12)
        Commanded thruster openings, row k applied over step k.
    dt_s : float
        Step, s.

    Returns
    -------
    int or None
        The step, or None if the fault never acts within the run (fault-free, fault after
        the run, or never an affected command): the fault is then undetectable.
    """
    schedule = np.asarray(schedule, dtype=float)
    n_steps = schedule.shape[0]
    if fault.kind == "none":
        return None
    _, index, m1, _, k_f = fault.kernel_values(dt_s, n_steps)
    if k_f >= n_steps:
        return None
    if fault.kind in WHEEL_FAULTS:
        return int(k_f)
    after = schedule[k_f:]
    if fault.kind == "leakage":
        hit = after[:, index] < m1
    elif fault.kind == "stuck_open":
        hit = after[:, index] < 1.0
    elif fault.kind == "stuck_closed":
        hit = after[:, index] > 0.0
    elif fault.kind == "loe":
        hit = (after > 0.0).any(axis=1)
    else:  # pragma: no cover - FAULT_KINDS is closed
        raise ValueError(f"unknown fault kind {fault.kind!r}")
    idx = np.flatnonzero(hit)
    return int(k_f + idx[0]) if idx.size else None


def run_outcome(
    fault: Fault,
    schedule: np.ndarray,
    dt_s: float,
    first_cross_step: np.ndarray,
    decision_log: np.ndarray | None,
    isolated_as: str | None = None,
    friction_shown: np.ndarray | None = None,
) -> dict:
    """Performance indices of one run (3.2.2, 5.2); see the module docstring.

    Parameters
    ----------
    fault : Fault
        The injected fault (``Fault()`` for a fault-free run).
    schedule : ndarray, shape (n_steps, 12)
        Commanded thruster openings of the run (before the faults).
    dt_s : float
        Step, s.
    first_cross_step : ndarray of int, shape (17,)
        First step at which each residual's decision was 1 over the whole run, -1 if never.
    decision_log : ndarray of bool, shape (m, 17), or None
        The decision vectors λ(k) of the m steps from the first alarm after the fault's
        first effect (or the run's first alarm when it has none), as the closed-loop
        kernel logs them; for a fault acting before arming, the unheld decisions
        ``g >= Υ`` from its first rate or wheel crossing, which may precede the first
        alarm (module docstring). None when the log never opened. The isolation is
        :func:`aocs.fdi.isolation.isolate_sequence` of it.
    isolated_as : str, optional
        The label the log gave, when it was read already (a stored row's
        ``isolated_as_at_<scale>``, :func:`isolation_column`); then ``decision_log`` is
        not read and ``fired`` is ``""``.
    friction_shown : ndarray of bool, shape (4,), optional
        For a design that reads the momentum balances, the wheels whose balance over the
        log's window shows a friction fault (:func:`aocs.fdi.isolation.friction_shown`).

    Returns
    -------
    dict
        Flat record:

        ``detectable`` (bool), ``first_effect_s`` (float, nan if none): time of the first
        effect step; ``first_alarm_s`` (float, nan if no alarm): first alarm of the run;
        ``alarm_before_t_f`` (bool): an alarm before k_f (any alarm in a fault-free run);
        ``false_alarm``, ``detected``, ``missed`` (bool); ``detection_time_s`` (float, nan
        unless detected); ``isolated_as`` (str, see below); ``equipment_isolated``
        (bool, False unless detected); ``fault_type_isolated`` (bool for wheel faults,
        False unless detected; None for thruster faults and fault-free runs);
        ``fired`` (str): comma-joined names of the residuals of the deciding decision
        vector (the union of the log when none decided).

        ``isolated_as`` and ``fired`` come from the log of the first alarm at or after the
        fault's first effect; for a fault-free or undetectable run, of its first alarm,
        so that false alarms are characterised too; ``unknown`` and ``""`` without a log.
    """
    fcs = np.asarray(first_cross_step)
    if fcs.shape != (N_RESIDUALS,):
        raise ValueError(f"first_cross_step must have shape ({N_RESIDUALS},), got {fcs.shape}")
    fcs = fcs.astype(np.int64)
    schedule = np.asarray(schedule, dtype=float)
    n_steps = schedule.shape[0]
    crossed = fcs >= 0
    first_alarm = int(fcs[crossed].min()) if crossed.any() else None

    if fault.kind == "none":
        k_f = None
        effect = None
    else:
        k_f = int(fault.kernel_values(dt_s, n_steps)[4])
        effect = first_effect_step(fault, schedule, dt_s)
    detectable = effect is not None

    if detectable:
        false_alarm = bool((crossed & (fcs < effect)).any())
    else:
        false_alarm = first_alarm is not None
    alarm_before_t_f = (
        first_alarm is not None if k_f is None else bool((crossed & (fcs < k_f)).any())
    )
    detected = detectable and not false_alarm and first_alarm is not None
    missed = detectable and first_alarm is None

    if detected:
        reference = effect if fault.kind in ("loe", "stuck_closed") else k_f
        detection_time_s = (first_alarm - reference) * dt_s
    else:
        detection_time_s = math.nan

    if isolated_as is not None:
        fired = np.zeros(N_RESIDUALS, dtype=bool)
    elif decision_log is None:
        fired = np.zeros(N_RESIDUALS, dtype=bool)
        isolated_as = "unknown"
    else:
        # the first λ(k) after the alarm that matches a signature, else the first symptoms
        isolated_as, fired = isolate_sequence(decision_log, friction_shown)

    truth = expected_label(fault)
    equipment_isolated = bool(
        detected and truth is not None and equipment_of(isolated_as) == equipment_of(truth)
    )
    if fault.kind in WHEEL_FAULTS:
        fault_type_isolated = bool(detected and isolated_as == truth)
    else:
        fault_type_isolated = None

    return {
        "detectable": detectable,
        "first_effect_s": effect * dt_s if detectable else math.nan,
        "first_alarm_s": first_alarm * dt_s if first_alarm is not None else math.nan,
        "alarm_before_t_f": alarm_before_t_f,
        "false_alarm": false_alarm,
        "detected": detected,
        "missed": missed,
        "detection_time_s": detection_time_s,
        "isolated_as": isolated_as,
        "equipment_isolated": equipment_isolated,
        "fault_type_isolated": fault_type_isolated,
        "fired": ",".join(name for name, f in zip(RESIDUAL_NAMES, fired, strict=True) if f),
    }
