"""Re-deciding one run for other thresholds (4.37, 4.38), from its recorded GLR statistics.

:func:`rethreshold` gives the outcome of one *traced* run (``record_every=1``) for other
thresholds, exactly as the closed-loop kernel would have decided, without simulating
again. Thresholds are given as one scale factor per residual group of
:data:`aocs.fdi.isolation.RESIDUAL_GROUPS` applied to the calibrated thresholds Υ_i (Table
5.2): ``{"rate": 0.5}`` halves the three rate thresholds and keeps the others
(:func:`group_thresholds`).
"""

from __future__ import annotations

from collections.abc import Mapping

import numpy as np

from aocs._validate import Options, Real, check_parameters
from aocs.core.isolation import redecide_recorded
from aocs.fdi.isolation import (
    N_RESIDUALS,
    RESIDUAL_GROUPS,
    friction_shown,
    isolation_log_steps,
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
        scale_name = f"scale of {group!r}"
        checked = check_parameters(
            {"scales key": group, scale_name: scale},
            {"scales key": Options(GROUPS), scale_name: Real(0.0, low_open=True)},
        )
        out[list(RESIDUAL_GROUPS[group])] *= checked[scale_name]
    return out


def check_thresholds(thresholds: np.ndarray) -> np.ndarray:
    """The thresholds as a float array, checked: 17 finite numbers > 0 (4.37)."""
    thr = np.asarray(thresholds, dtype=float)
    if thr.shape != (N_RESIDUALS,) or not np.all(np.isfinite(thr) & (thr > 0)):
        raise ValueError(f"thresholds must be {N_RESIDUALS} finite numbers > 0")
    return thr


def rethreshold(result, thresholds: np.ndarray) -> dict:
    """Outcome of a traced run had its thresholds been ``thresholds`` (4.37, 4.38).

    Re-decides every step from the run's recorded GLR statistics g(k) with the closed
    loop's own steps (:func:`aocs.core.isolation.redecide_recorded`): λ_i(k) = [g_i(k) >=
    Υ_i] from the arming step on, the first crossing of each residual, the decision log of
    :data:`aocs.fdi.isolation.ISOLATION_LOG_S` from the first crossing after the fault's
    first effect (before arming, for a fault that acts before it, on the rate and wheel
    residuals only), and the indices of :func:`aocs.fdi.outcome.run_outcome`. The
    thresholds do not act back on the loop (the FDI system only observes), so the result
    is exact.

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
    schedule = result._scenario.schedule
    effect = first_effect_step(result.fault, schedule, dt)
    # the closed loop's own decision and log steps (aocs.core.isolation) on the recorded g(k)
    first, log, log_start = redecide_recorded(
        np.ascontiguousarray(result.traces.glr, dtype=np.float64),
        thr,
        int(round(case.fdi.arm_after_s / dt)),
        int(result.fault.kernel_values(dt, case.simulation.n_steps)[4]),
        0 if effect is None else int(effect),
        isolation_log_steps(dt),
    )
    shown = None
    start = int(log_start[0])
    if result.design is not None and result.design.momentum_isolation and start >= 0:
        # the balances at the log's first step and its latest, as the kernel keeps them
        last = min(start + isolation_log_steps(dt), case.simulation.n_steps) - 1
        balance = result.traces.momentum_balance[[start, last]]
        shown = friction_shown(balance, case, last - start)
    out = run_outcome(
        result.fault,
        schedule,
        dt,
        first,
        log > 0.5 if start >= 0 else None,
        friction_shown=shown,
    )
    out["first_cross_s"] = np.where(first >= 0, first * dt, np.nan)
    return out
