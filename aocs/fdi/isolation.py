"""Fault isolation by fault signatures (4.38, Table 4.1).

The decision vector λ (4.38) of the 17 residuals (4.35) is compared with the columns of
the fault signature matrix of Table 4.1. Thruster faults are isolated at the level of the
whole RCS (the thesis does not isolate the faulty thruster); reaction-wheel faults are
isolated to the wheel and to the fault type (tachometer or friction). The attitude
residuals are not used for isolation.

Examples
--------
>>> import numpy as np
>>> from aocs.fdi.isolation import RESIDUAL_NAMES, isolate
>>> fired = np.zeros(17, dtype=bool)
>>> fired[RESIDUAL_NAMES.index("wheel3_friction")] = True
>>> isolate(fired)
'rw3_friction'
"""

from __future__ import annotations

import numpy as np
import pandas as pd

from aocs.core.dimensions import N_RESIDUALS, N_WHEELS

__all__ = [
    "RESIDUAL_NAMES",
    "RESIDUAL_GROUPS",
    "N_RESIDUALS",
    "N_WHEELS",
    "LABELS",
    "DECISION_WINDOW_S",
    "signature_matrix",
    "isolate",
    "gather_decisions",
    "isolate_sequence",
    "decision_window_steps",
    "equipment_of",
    "fault_type_of",
]

#: The residuals of (4.35) in the order of the residual vector.
RESIDUAL_NAMES = (
    "att1_x",
    "att1_y",
    "att1_z",
    "att2_x",
    "att2_y",
    "att2_z",
    "rate_x",
    "rate_y",
    "rate_z",
    *(f"wheel{i}_speed" for i in range(1, N_WHEELS + 1)),
    *(f"wheel{i}_friction" for i in range(1, N_WHEELS + 1)),
)
assert len(RESIDUAL_NAMES) == N_RESIDUALS  # the kernel's residual vector (4.35)

#: Residual indices of each group.
RESIDUAL_GROUPS = {
    "attitude": tuple(range(0, 6)),
    "rate": tuple(range(6, 9)),
    "wheel_speed": tuple(range(9, 13)),
    "wheel_friction": tuple(range(13, 17)),
}

_RATE = np.array(RESIDUAL_GROUPS["rate"])
_WHEEL = np.array(RESIDUAL_GROUPS["wheel_speed"] + RESIDUAL_GROUPS["wheel_friction"])

#: Every isolation outcome: the signature columns of Table 4.1, then ``unknown``.
LABELS = (
    "thrusters",
    *(f"rw{i}_tachometer" for i in range(1, N_WHEELS + 1)),
    *(f"rw{i}_friction" for i in range(1, N_WHEELS + 1)),
    "unknown",
)

#: Length of the decision-gathering window after the first alarm, s.
#:
#: The decisions compared with the signatures are those of the residuals whose GLR first
#: crosses its threshold within ``DECISION_WINDOW_S`` of the first alarm. The thesis'
#: observations bound it from both sides:
#:
#: * from above, by 1.5 s: in the stuck-open sample run (5.3.5, Fig. 5.17d) the rate GLRs
#:   cross first and the wheel-friction GLRs about 1.5 s later, yet Table 5.4 isolates
#:   100 % of the stuck-open runs to the thrusters, so the thesis' decision vector was
#:   taken before the friction residuals fired (its conclusions say detection and
#:   isolation are done simultaneously). A window of 5 s would turn those runs into
#:   wheel or unknown isolations. Leakage and stuck-closed friction crossings come later
#:   still (about 1000 s for the leakage sample run).
#: * from below, by the spread of the crossings of residuals driven by the same fault: the
#:   two tachometer GLRs of the faulty wheel cross "simultaneously" in the thesis'
#:   tachometer sample run (5.3.7, Fig. 5.19d), but with other magnitudes, wheel speeds
#:   and filter transients one may lag the other by a few 0.1-s samples while its 10-s
#:   window sum builds up; a zero-length window would then split one fault's signature.
#:
#: One second (10 samples at 0.1 s) covers that spread and leaves a 0.5-s margin to the
#: stuck-open lag.
DECISION_WINDOW_S = 1.0
#: How long after the first alarm the decision vectors are kept for isolation, s.
ISOLATION_LOG_S = 10.0


def signature_matrix() -> pd.DataFrame:
    """Fault signature matrix of Table 4.1.

    Returns
    -------
    pandas.DataFrame
        Index :data:`RESIDUAL_NAMES`, columns ``thrusters, rw1_tachometer ..
        rw4_tachometer, rw1_friction .. rw4_friction``, entries 0/1: a thruster fault is
        signed by the rate residuals, a tachometer fault of wheel i by ``wheel<i>_speed``
        and ``wheel<i>_friction``, a friction fault of wheel i by ``wheel<i>_friction``
        alone. The attitude rows are all zero (not used for isolation).
    """
    columns = LABELS[:-1]
    m = pd.DataFrame(0, index=list(RESIDUAL_NAMES), columns=list(columns), dtype=int)
    m.loc[["rate_x", "rate_y", "rate_z"], "thrusters"] = 1
    for i in range(1, N_WHEELS + 1):
        m.loc[[f"wheel{i}_speed", f"wheel{i}_friction"], f"rw{i}_tachometer"] = 1
        m.loc[f"wheel{i}_friction", f"rw{i}_friction"] = 1
    return m


# the wheel part (speed 1-4, friction 1-4) of each wheel signature, as bool rows
_WHEEL_SIGNATURES = {
    label: signature_matrix()[label].to_numpy()[_WHEEL].astype(bool) for label in LABELS[1:-1]
}


def isolate(fired: np.ndarray) -> str:
    """Isolate the fault from the decisions gathered after the first alarm (4.38, Table 4.1).

    Reading of Table 4.1 used here:

    * **thrusters**: at least one rate residual fired and no wheel residual (speed or
      friction) fired. The table marks the rate rows of the thruster column; any of the
      three suffices, since a thruster fault's torque error need not excite every axis.
    * **rw<i>_tachometer** / **rw<i>_friction**: the fired wheel residuals are exactly
      those of the column (``wheel<i>_speed`` and ``wheel<i>_friction``, or
      ``wheel<i>_friction`` alone). The rate residuals are *don't care* for the wheel
      columns: a wheel fault disturbs the delivered wheel torque until the friction
      estimate and its compensation catch up (and a tachometer fault corrupts the
      compensation itself), so a rate residual may cross briefly, while a thruster
      fault reaches the wheel residuals only later, through wheel saturation
      (about 1.5 s for the thesis' stuck-open run, much later for leakage), which the
      gathering window excludes (:data:`DECISION_WINDOW_S`).
    * **unknown**: nothing fired, only attitude residuals fired, or the wheel residuals
      that fired match no column (several wheels, or a wheel speed residual without its
      friction residual).

    Parameters
    ----------
    fired : ndarray of bool, shape (17,)
        Decision vector gathered after the first alarm (:func:`gather_decisions`), in the
        order of :data:`RESIDUAL_NAMES`.

    Returns
    -------
    str
        ``thrusters``, ``rw<i>_tachometer``, ``rw<i>_friction`` or ``unknown``.
    """
    fired = np.asarray(fired, dtype=bool)
    if fired.shape != (N_RESIDUALS,):
        raise ValueError(f"fired must have shape ({N_RESIDUALS},), got {fired.shape}")
    wheel = fired[_WHEEL]
    if not wheel.any():
        return "thrusters" if fired[_RATE].any() else "unknown"
    for label, signature in _WHEEL_SIGNATURES.items():
        if np.array_equal(wheel, signature):
            return label
    return "unknown"


def isolate_sequence(decision_log: np.ndarray) -> tuple[str, np.ndarray]:
    """Isolate from the decision vectors λ(k) logged after the first alarm (4.38).

    The first λ(k) that matches a signature of Table 4.1 (:func:`isolate`) decides. When
    none does, because the filter's coupling makes a wheel fault spread to the other
    wheels' residuals before the faulty wheel's own signature is complete, the *first
    symptoms* decide: the first λ(k) with a wheel residual names the wheel if they all
    belong to one wheel, and the fault type is ``tachometer`` if that wheel's speed
    residual is among them (a tachometer fault moves the measurement at once) and
    ``friction`` if only its friction residual is (Table 4.1: a friction fault never
    moves the speed residual).

    For a fault that acts before the FDI system is armed, the kernel's log holds the
    unheld decisions from the fault's first rate or wheel crossing instead, which may
    precede the first alarm (:mod:`aocs.fdi.outcome`, faults before arming).

    Parameters
    ----------
    decision_log : ndarray of bool, shape (m, 17)
        λ(k) of the m steps from the first alarm, in the order of :data:`RESIDUAL_NAMES`.

    Returns
    -------
    label : str
        ``thrusters``, ``rw<i>_tachometer``, ``rw<i>_friction`` or ``unknown``.
    fired : ndarray of bool, shape (17,)
        The decision vector that decided (the union of the log when none did).
    """
    log = np.asarray(decision_log, dtype=bool)
    for row in log:
        label = isolate(row)
        if label != "unknown":
            return label, row
    for row in log:
        wheels = {int(RESIDUAL_NAMES[i][5]) for i in _WHEEL if row[i]}
        if not wheels:
            continue
        if len(wheels) == 1:
            (w,) = wheels
            speed = row[RESIDUAL_NAMES.index(f"wheel{w}_speed")]
            return (f"rw{w}_tachometer" if speed else f"rw{w}_friction"), row
        break
    return "unknown", (log.any(axis=0) if len(log) else np.zeros(N_RESIDUALS, bool))


def decision_window_steps(dt_s: float, window_s: float = DECISION_WINDOW_S) -> int:
    """Gathering window in steps, ``round(window_s / dt_s)`` (10 at 0.1 s).

    Parameters
    ----------
    dt_s : float
        Step of the decisions, s.
    window_s : float, optional
        Window length, s; :data:`DECISION_WINDOW_S` by default.

    Returns
    -------
    int
        Window length in steps, at least 0.
    """
    if not dt_s > 0.0 or not window_s >= 0.0:
        raise ValueError(f"need dt_s > 0 and window_s >= 0, got {dt_s!r}, {window_s!r}")
    return round(window_s / dt_s)


def gather_decisions(
    first_cross_step: np.ndarray, first_alarm_step: int, window_steps: int
) -> np.ndarray:
    """Decision vector gathered after an alarm, for :func:`isolate`.

    A residual is counted as fired when its first threshold crossing falls within
    ``[first_alarm_step, first_alarm_step + window_steps]`` (both ends included). A
    residual that first crossed before ``first_alarm_step`` is not counted, since only its
    first crossing is known.

    Parameters
    ----------
    first_cross_step : ndarray of int, shape (17,)
        First step at which each residual's decision was 1, ``-1`` if never.
    first_alarm_step : int
        Step of the alarm the isolation follows.
    window_steps : int
        Gathering window in steps (:func:`decision_window_steps`).

    Returns
    -------
    ndarray of bool, shape (17,)
        The gathered decision vector.
    """
    s = np.asarray(first_cross_step)
    if s.shape != (N_RESIDUALS,):
        raise ValueError(f"first_cross_step must have shape ({N_RESIDUALS},), got {s.shape}")
    if window_steps < 0:
        raise ValueError(f"window_steps must be >= 0, got {window_steps!r}")
    return (s >= 0) & (s >= first_alarm_step) & (s <= first_alarm_step + window_steps)


def _check_label(label: str) -> None:
    if label not in LABELS:
        raise ValueError(f"unknown isolation label {label!r}; allowed: {', '.join(LABELS)}")


def equipment_of(label: str) -> str:
    """Equipment of an isolation label: ``thrusters``, ``rw1`` .. ``rw4`` or ``unknown``.

    Parameters
    ----------
    label : str
        One of :data:`LABELS`.

    Returns
    -------
    str
        The equipment level of the isolation (3.2.2).
    """
    _check_label(label)
    if label in ("thrusters", "unknown"):
        return label
    return label.split("_")[0]


def fault_type_of(label: str) -> str:
    """Fault type of an isolation label: ``thruster``, ``friction``, ``tachometer``, ``unknown``.

    Parameters
    ----------
    label : str
        One of :data:`LABELS`.

    Returns
    -------
    str
        The fault-type level of the isolation (3.2.2).
    """
    _check_label(label)
    if label == "thrusters":
        return "thruster"
    if label == "unknown":
        return label
    return label.split("_")[1]
