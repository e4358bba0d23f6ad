"""Re-deciding one run for other thresholds (4.37, 4.38), from its recorded GLR statistics.

:func:`rethreshold` gives the outcome of one *traced* run (``record_every=1``) for other
thresholds, exactly as the closed-loop kernel would have decided, without simulating
again. Thresholds are given as one scale factor per residual group of
:data:`aocs.fdi.isolation.RESIDUAL_GROUPS` applied to the calibrated thresholds Υ_i (Table
5.2): ``{"rate": 0.5}`` halves the three rate thresholds and keeps the others
(:func:`group_thresholds`).
"""

from __future__ import annotations

import math
from collections.abc import Mapping

import numpy as np

from aocs.fdi.isolation import (
    ISOLATION_LOG_S,
    N_RESIDUALS,
    RESIDUAL_GROUPS,
    decision_window_steps,
)
from aocs.fdi.outcome import first_effect_step, run_outcome

__all__ = ["GROUPS", "group_thresholds", "check_thresholds", "rethreshold"]

#: The residual groups that get one threshold-scale slider each.
GROUPS = tuple(RESIDUAL_GROUPS)


def group_thresholds(base: np.ndarray, scales: Mapping[str, float] | None = None) -> np.ndarray:
    """Thresholds Υ_i (4.37) with each residual group's scaled.

    Parameters
    ----------
    base : ndarray, shape (17,)
        Calibrated thresholds (Table 5.2), e.g. ``calibration.thresholds``.
    scales : Mapping of str to float, optional
        Scale factor per group of :data:`GROUPS`; groups left out keep scale 1.

    Returns
    -------
    ndarray, shape (17,)
        The scaled thresholds.

    Raises
    ------
    ValueError
        For an unknown group or a scale that is not a finite positive number.

    Examples
    --------
    >>> import numpy as np
    >>> group_thresholds(np.ones(17), {"rate": 0.5})[6:9]
    array([0.5, 0.5, 0.5])
    """
    base = np.asarray(base, dtype=float)
    if base.shape != (N_RESIDUALS,):
        raise ValueError(f"base thresholds must have shape ({N_RESIDUALS},), got {base.shape}")
    out = base.copy()
    for group, scale in (scales or {}).items():
        if group not in RESIDUAL_GROUPS:
            raise ValueError(f"unknown residual group {group!r}; allowed: {', '.join(GROUPS)}")
        s = float(scale)
        if not (math.isfinite(s) and s > 0):
            raise ValueError(f"scale of {group!r} must be a finite number > 0, got {scale!r}")
        out[list(RESIDUAL_GROUPS[group])] *= s
    return out


def check_thresholds(thresholds: np.ndarray) -> np.ndarray:
    """The thresholds as a float array, checked: 17 finite numbers > 0 (4.37)."""
    thr = np.asarray(thresholds, dtype=float)
    if thr.shape != (N_RESIDUALS,) or not np.all(np.isfinite(thr) & (thr > 0)):
        raise ValueError(f"thresholds must be {N_RESIDUALS} finite numbers > 0")
    return thr


def rethreshold(result, thresholds: np.ndarray) -> dict:
    """Outcome of a traced run had its thresholds been ``thresholds`` (4.37, 4.38).

    Re-decides every step from the run's recorded GLR statistics g(k), exactly as the
    closed-loop kernel does: λ_i(k) = [g_i(k) >= Υ_i] from the arming step on, the first
    crossing of each residual, the decision log of ``aocs.fdi.isolation.ISOLATION_LOG_S``
    from the first crossing after the fault's first effect (before arming, for a fault
    that acts before it, on the rate and wheel residuals only), and the indices of
    :func:`aocs.fdi.outcome.run_outcome`. The thresholds do not act back on the loop (the
    FDI system only observes), so the result is exact.

    Parameters
    ----------
    result : aocs.simulation.RunResult
        A run simulated with ``record_every=1`` and the FDI system on.
    thresholds : ndarray, shape (17,)
        The thresholds Υ_i, e.g. :func:`group_thresholds` of ``result.calibration``.

    Returns
    -------
    dict
        As :meth:`aocs.simulation.RunResult.outcome`, plus ``first_cross_s`` (ndarray,
        shape (17,), NaN where a residual never fires).

    Raises
    ------
    ValueError
        If the run was not traced at every step, or for bad thresholds.
    """
    if result.record_every != 1:
        raise ValueError("rethreshold needs a run simulated with record_every=1")
    thr = check_thresholds(thresholds)
    case = result.case
    dt = case.simulation.dt_s
    g = result.traces.glr
    arm = int(round(case.fdi.arm_after_s / dt))
    crossed = g >= thr
    lam = crossed.copy()
    lam[:arm] = False  # alarms are held until the filter has converged
    fired_any = lam.any(axis=0)
    first = np.where(fired_any, lam.argmax(axis=0), -1).astype(np.int64)
    schedule = result._scenario.schedule
    effect = first_effect_step(result.fault, schedule, dt)
    start_from = 0 if effect is None else int(effect)
    # the kernel's isolation log: it opens at the first crossing from the fault's first
    # effect on, before arming too once the fault acts, but then only on the rate and
    # wheel residuals; its rows are the unheld crossings
    fault_step = result.fault.kernel_values(dt, case.simulation.n_steps)[4]
    k = np.arange(crossed.shape[0])
    may_open = (k >= start_from) & ((k >= arm) | (k >= fault_step))
    opening = crossed.copy()
    opening[:arm, list(RESIDUAL_GROUPS["attitude"])] = False
    open_steps = np.flatnonzero(may_open & opening.any(axis=1))
    log = None
    if open_steps.size:
        s = int(open_steps[0])
        n_log = decision_window_steps(dt, ISOLATION_LOG_S)
        log = np.zeros((n_log, N_RESIDUALS), dtype=bool)
        chunk = crossed[s : s + n_log]
        log[: chunk.shape[0]] = chunk
    out = run_outcome(
        result.fault, schedule, dt, first, decision_window_steps(dt), decision_log=log
    )
    out["first_cross_s"] = np.where(first >= 0, first * dt, np.nan)
    return out
