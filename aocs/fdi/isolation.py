"""Fault isolation by fault signatures (4.38, Table 4.1): names, labels and the rule's API.

The decision vector λ (4.38) of the 17 residuals (4.35) is compared with the columns of
the fault signature matrix of Table 4.1. Thruster faults are isolated at the level of the
whole RCS (the thesis does not isolate the faulty thruster); reaction-wheel faults are
isolated to the wheel and to the fault type (tachometer or friction). The attitude
residuals are not used for isolation.

The rule itself, which decision vectors are read and how, is one jitted rule in
:mod:`aocs.core.isolation`, used by the closed loop as it runs and by the re-decision of
recorded runs; :func:`isolate` and :func:`isolate_sequence` are its plain-Python faces
(labels instead of codes).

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

from aocs.core import isolation as _rule
from aocs.core.dimensions import N_RESIDUALS, N_WHEELS, RESIDUAL_GROUP_STARTS

__all__ = [
    "RESIDUAL_NAMES",
    "RESIDUAL_GROUPS",
    "N_RESIDUALS",
    "N_WHEELS",
    "LABELS",
    "ISOLATION_LOG_S",
    "signature_matrix",
    "isolate",
    "isolate_sequence",
    "isolation_log_steps",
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

#: Residual indices of each group, in the kernel's group order (the multivariate GLR of
#: :func:`aocs.core.glr.group_glr_update` tests each group as one vector).
RESIDUAL_GROUPS = {
    name: tuple(range(start, end))
    for name, start, end in zip(
        ("attitude", "rate", "wheel_speed", "wheel_friction"),
        RESIDUAL_GROUP_STARTS,
        (*RESIDUAL_GROUP_STARTS[1:], N_RESIDUALS),
        strict=True,
    )
}


#: Every isolation outcome: the signature columns of Table 4.1, then ``unknown``.
LABELS = (
    "thrusters",
    *(f"rw{i}_tachometer" for i in range(1, N_WHEELS + 1)),
    *(f"rw{i}_friction" for i in range(1, N_WHEELS + 1)),
    "unknown",
)

#: How long after the first alarm the decision vectors are kept for isolation, s.
#:
#: The first λ(k) that matches a signature decides (:mod:`aocs.core.isolation`), so the
#: log only needs to reach the first complete signature: in the thesis' sample runs the
#: matching vector comes with the first alarm (stuck open: the rate GLRs cross about 1.5 s
#: before the wheel-friction GLRs, 5.3.5, Fig. 5.17d, and Table 5.4 isolates 100 % of the
#: stuck-open runs to the thrusters) or within a few 0.1-s samples (the two tachometer
#: GLRs of the faulty wheel, 5.3.7, Fig. 5.19d). Ten seconds leave room for slow filter
#: transients.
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


def isolate(fired: np.ndarray) -> str:
    """The column of Table 4.1 a decision vector matches (4.38), as a label.

    :func:`aocs.core.isolation.match_signature`: **thrusters** when at least one rate
    residual fired and no wheel residual (speed or friction) did; **rw<i>_tachometer** /
    **rw<i>_friction** when the fired wheel residuals are exactly those of the column
    (``wheel<i>_speed`` and ``wheel<i>_friction``, or ``wheel<i>_friction`` alone), the
    rate residuals being *don't care* for the wheel columns (a wheel fault disturbs the
    delivered torque until the friction estimate and its compensation catch up);
    **unknown** when nothing or only attitude residuals fired, or the wheel residuals
    match no column (several wheels, a speed residual without its friction residual).

    Parameters
    ----------
    fired : ndarray of bool, shape (17,)
        A decision vector λ(k), in the order of :data:`RESIDUAL_NAMES`.

    Returns
    -------
    str
        ``thrusters``, ``rw<i>_tachometer``, ``rw<i>_friction`` or ``unknown``.
    """
    fired = np.asarray(fired, dtype=bool)
    if fired.shape != (N_RESIDUALS,):
        raise ValueError(f"fired must have shape ({N_RESIDUALS},), got {fired.shape}")
    return LABELS[_rule.match_signature(fired.astype(np.float64))]


def isolate_sequence(decision_log: np.ndarray) -> tuple[str, np.ndarray]:
    """Isolate from the decision vectors λ(k) logged after the first alarm (4.38).

    :func:`aocs.core.isolation.isolate_log`: the first λ(k) that matches a signature of
    Table 4.1 (:func:`isolate`) decides. When none does, because the filter's coupling
    makes a wheel fault spread to the other wheels' residuals before the faulty wheel's
    own signature is complete, the *first symptoms* decide: the first λ(k) with a wheel
    residual names the wheel if they all belong to one wheel, and the fault type is
    ``tachometer`` if that wheel's speed residual is among them (a tachometer fault moves
    the measurement at once) and ``friction`` if only its friction residual is (Table 4.1:
    a friction fault never moves the speed residual).

    For a fault that acts before the FDI system is armed, the kernel's log holds the
    unheld decisions from the fault's first rate or wheel crossing instead, which may
    precede the first alarm (:mod:`aocs.core.isolation`).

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
    log = np.asarray(decision_log, dtype=bool).reshape(-1, N_RESIDUALS)
    code, row = _rule.isolate_log(log.astype(np.float64))
    fired = log[row] if row >= 0 else log.any(axis=0)
    return LABELS[code], fired


def isolation_log_steps(dt_s: float) -> int:
    """Length of the isolation log in steps, ``round(ISOLATION_LOG_S / dt_s)`` (100 at 0.1 s).

    Parameters
    ----------
    dt_s : float
        Step of the decisions, s, > 0.

    Returns
    -------
    int
        Steps of :data:`ISOLATION_LOG_S`.
    """
    if not dt_s > 0.0:
        raise ValueError(f"need dt_s > 0, got {dt_s!r}")
    return round(ISOLATION_LOG_S / dt_s)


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
