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
from scipy import stats

from aocs.core import isolation as _rule
from aocs.core.dimensions import N_RESIDUALS, N_WHEELS, RESIDUAL_GROUP_STARTS
from aocs.model.case import StudyCase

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
    "MOMENTUM_TEST_QUANTILE",
    "momentum_balance_noise",
    "friction_shown",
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


#: The significance of the momentum-balance tests of :func:`friction_shown`: a
#: fault-free window reads as a friction fault, or as an external torque error, once in
#: 1000; a fault that moves the rate residuals first reads far beyond it.
MOMENTUM_TEST_QUANTILE = 0.999


def momentum_balance_noise(case: StudyCase, steps: int) -> tuple[np.ndarray, np.ndarray]:
    """Noise of the momentum balances' change over ``steps`` steps (issue 12).

    The body's ``B = H - Σ (T̂_thr + T_D - ω × H) Δt`` with ``H = J ω_m + J_w M ω_w,m``
    (3.17): each end carries the rate unit's and the tachometers' white noise (3.14,
    3.16), ``J Jᵀ σ_ω² + J_w² M Mᵀ σ_t²``; the wheels' motor noise is internal and the
    thrusters' force noise, integrated, orders of magnitude less. Each wheel's own
    ``J_w ω_m - Σ (u + T_f) Δt`` (3.11): its tachometer at both ends, and the motor
    torque noise summed over the steps, ``steps (σ_u Δt)²``. Nominal J and M, the FDI
    system's model.

    Parameters
    ----------
    case : StudyCase
        Nominal inertia, wheels and sensors.
    steps : int
        Length of the window, steps.

    Returns
    -------
    body : ndarray, shape (3, 3)
        Covariance of the body's balance change, (N m s)².
    wheels : ndarray, shape (4,)
        Variance of each wheel's, (N m s)².
    """
    j = np.asarray(case.spacecraft.inertia_kg_m2, dtype=float)
    m = np.asarray(case.wheels.axes, dtype=float)
    tacho = case.wheels.inertia_kg_m2 * case.sensors.tachometer_noise_rad_s
    body = 2.0 * (case.sensors.rmu_noise_rad_s**2 * j @ j.T + tacho**2 * m @ m.T)
    motor = case.wheels.torque_noise_Nm * case.simulation.dt_s
    wheels = np.full(m.shape[1], 2.0 * tacho**2 + steps * motor**2)
    return body, wheels


def friction_shown(balance: np.ndarray, case: StudyCase, steps: int) -> np.ndarray:
    """The wheels whose own balance shows a friction fault while the body's shows none.

    Over a decision log's window (the kernel's ``log_balance``: the balances at its first
    and latest step), a wheel friction fault moves momentum between the wheel and the
    body only: the wheel's own balance (3.11) changes by the torque its model misses, the
    body's total (3.17)-(3.18) does not. A thruster fault does the opposite: the body's
    changes by the missing thruster torque, every wheel keeps to its model. A wheel is
    marked when its change is significant (χ²₁ beyond the :data:`MOMENTUM_TEST_QUANTILE`
    quantile) and the body's is not (χ²₃ below it).

    Parameters
    ----------
    balance : ndarray, shape (2, 7)
        The body's three balances and each wheel's, at the window's first and latest step.
    case : StudyCase
        For the noise (:func:`momentum_balance_noise`).
    steps : int
        Steps from the first to the latest.

    Returns
    -------
    ndarray of bool, shape (4,)
        All False also for a non-finite balance.

    Examples
    --------
    >>> import aocs, numpy as np
    >>> case = aocs.load_case()
    >>> still = np.zeros((2, 7))
    >>> wheel2 = still.copy(); wheel2[1, 4] = -0.3  # 0.03 N m of friction over 10 s
    >>> friction_shown(still, case, 100).tolist(), friction_shown(wheel2, case, 100).tolist()
    ([False, False, False, False], [False, True, False, False])
    >>> both = wheel2.copy(); both[1, 0] = 2.0  # and 0.2 N m of external torque
    >>> friction_shown(both, case, 100).any()
    np.False_
    """
    y = np.asarray(balance, dtype=float)
    y = y[1] - y[0]
    shown = np.zeros(N_WHEELS, dtype=bool)
    if not np.all(np.isfinite(y)):
        return shown
    body, wheels = momentum_balance_noise(case, steps)
    external = float(y[:3] @ np.linalg.solve(body, y[:3]))
    if external >= stats.chi2.ppf(MOMENTUM_TEST_QUANTILE, 3):
        return shown
    return y[3:] ** 2 / wheels >= stats.chi2.ppf(MOMENTUM_TEST_QUANTILE, 1)


def isolate_sequence(
    decision_log: np.ndarray, friction_shown: np.ndarray | None = None
) -> tuple[str, np.ndarray]:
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
    friction_shown : ndarray of bool, shape (4,), optional
        For the designs that read the momentum balances, :func:`friction_shown` of the
        log's window: a thrusters' match gives way to a later friction match of a marked
        wheel (:func:`aocs.core.isolation.isolate_log`). None: Table 4.1 alone.

    Returns
    -------
    label : str
        ``thrusters``, ``rw<i>_tachometer``, ``rw<i>_friction`` or ``unknown``.
    fired : ndarray of bool, shape (17,)
        The decision vector that decided (the union of the log when none did).
    """
    log = np.asarray(decision_log, dtype=bool).reshape(-1, N_RESIDUALS)
    shown = np.zeros(N_WHEELS, dtype=np.bool_)
    if friction_shown is not None:
        shown[:] = np.asarray(friction_shown, dtype=bool)
    code, row = _rule.isolate_log(log.astype(np.float64), shown)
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
