"""Which thruster, and how large: a hypothesis bank on the momentum balance (issue 14).

Table 4.1 stops at "a thruster fault". After a thruster alarm, the body's angular
momentum tells more: with ``H = J ω + J_w M ω_w`` (3.17)-(3.18, wheels inside the
body), the internal motor and friction torques cancel and

``H(t_b) - H(t_a) = ∫ (T_thr + T_D - ω × H) dt``,

so, from the rate unit, the tachometers and the commanded openings alone (the signals the
FDI system has), the integral of the thrusters' torque *error* over a segment of the
window is ``y = ΔH - Σ (T̂_thr(u_k) + T_D - ω_k × H_k) Δt``, with ``T̂_thr`` the torque of
the commanded openings on the nominal geometry (4.17). Each fault of (3.21) makes that
error a known function of the openings, scaled by one magnitude:

* thruster i leaking with opening m (stuck open: m = 1): ``e = max(0, m - u_i) A_i``;
* thruster i stuck closed: ``e = -u_i A_i``, fitted as ``-β u_i A_i``;
* loss of effectiveness m of every thruster (3.21's φ_i = m): ``e = -m Σ_i u_i A_i``,

with ``A_i = F_i (r_i × f_i)`` the full-opening torque of thruster i. Every hypothesis is
fitted by least squares over the segments (the leak's m by a bounded scalar search, the
others in closed form); the one of least residual sum of squares names the thruster and
the kind, and its fitted magnitude is the fault's estimate, with the least-squares
standard error from the residual scatter. A leak and a stuck-open thruster are the same
model: the study case draws leaks up to m = 0.5 (Table 5.1), so a fitted m above
:data:`STUCK_OPEN_ABOVE` is called stuck open.

Examples
--------
>>> import numpy as np
>>> from aocs.fdi.thruster_faults import torque_error_model
>>> arms = np.eye(3)[[0, 1, 2, 0]]  # four thrusters' full-opening torques
>>> u = np.array([[0.0, 0.5, 0.0, 0.2]])
>>> torque_error_model("leakage", 3, 0.3, u, arms)  # thruster 4 (0-based 3) leaks 0.3
array([[0.1, 0. , 0. ]])
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np
import pandas as pd
from scipy.optimize import minimize_scalar

from aocs._validate import Real, check_parameters
from aocs.fdi.designs import FDI_DESIGNS
from aocs.fdi.estimator import EstimatorModel, estimator_model
from aocs.model.scenario import scenario_for

__all__ = [
    "HYPOTHESIS_KINDS",
    "STUCK_OPEN_ABOVE",
    "ThrusterDiagnosis",
    "torque_error_model",
    "torque_error_segments",
    "diagnose_thruster_fault",
    "diagnose_segments",
    "diagnose_run",
    "DIAGNOSIS_WINDOW_S",
    "DIAGNOSIS_SEGMENT_S",
]

#: The window after the first alarm that the bank reads, s, and its integration segments,
#: s: long enough to average the rate unit's noise, short against the firings. Every run
#: keeps this window's segment integrals (:func:`aocs.core.closed_loop.run_closed_loop`).
DIAGNOSIS_WINDOW_S = 300.0
DIAGNOSIS_SEGMENT_S = 1.0

#: The fault models of the bank: a single thruster's leak (or stuck open), a single
#: thruster stuck closed, the loss of effectiveness of all.
HYPOTHESIS_KINDS = ("leakage", "stuck_closed", "loe")

#: A fitted leak opening above this is a stuck-open thruster: leaks are drawn in
#: (0, 0.5] (Table 5.1), a stuck-open thruster is m = 1; the midpoint separates them.
STUCK_OPEN_ABOVE = 0.75


def torque_error_model(
    kind: str, thruster: int, magnitude: float, openings: np.ndarray, arms: np.ndarray
) -> np.ndarray:
    """The thrusters' torque error of one fault hypothesis at the commanded openings (3.21).

    Parameters
    ----------
    kind : {"leakage", "stuck_closed", "loe"}
        The hypothesis (:data:`HYPOTHESIS_KINDS`); stuck open is a leak of m = 1.
    thruster : int
        0-based faulty thruster (ignored for ``"loe"``).
    magnitude : float
        Leak opening m, the stuck-closed scale β (1 for the fault itself), or the LOE
        fraction m.
    openings : ndarray, shape (n, N)
        Commanded openings u_k of the N thrusters at n steps, in [0, 1].
    arms : ndarray, shape (N, 3)
        Full-opening torques ``A_i = F_i (r_i × f_i)``, N m.

    Returns
    -------
    ndarray, shape (n, 3)
        Delivered minus commanded torque, N m.
    """
    if kind == "leakage":
        return np.maximum(0.0, magnitude - openings[:, thruster])[:, None] * arms[thruster]
    if kind == "stuck_closed":
        return -magnitude * openings[:, thruster][:, None] * arms[thruster]
    if kind == "loe":
        return -magnitude * (openings @ arms)
    raise ValueError(f"kind must be one of {list(HYPOTHESIS_KINDS)}, got {kind!r}")


def _segment_sums(values: np.ndarray, edges: np.ndarray) -> np.ndarray:
    """Sum of ``values[k]`` over each segment ``edges[j] <= k < edges[j + 1]``."""
    cum = np.concatenate([np.zeros((1, values.shape[1])), np.cumsum(values, axis=0)])
    return cum[edges[1:]] - cum[edges[:-1]]


def torque_error_segments(
    rate: np.ndarray,
    wheel_speed: np.ndarray,
    openings: np.ndarray,
    dt: float,
    segment_steps: int,
    model: EstimatorModel,
) -> tuple[np.ndarray, np.ndarray]:
    """Integrated thruster torque error per segment, from the momentum balance.

    ``y_j = H(b_j) - H(a_j) - Σ_{a_j <= k < b_j} (T̂_thr(u_k) + T_D - ω_k × H_k) Δt`` with
    ``H = J ω + J_w M ω_w`` of the measured rate and wheel speeds, nominal J, M, J_w, the
    inputs held over each step as in the kernel.

    Parameters
    ----------
    rate : ndarray, shape (n + 1, 3)
        Rate-unit readings at the steps of the window and the one after, rad/s.
    wheel_speed : ndarray, shape (n + 1, 4)
        Tachometer readings at the same steps, rad/s.
    openings : ndarray, shape (n, N)
        Commanded openings at the window's steps.
    dt : float
        Step, s.
    segment_steps : int
        Steps per segment (the last, partial segment is dropped).
    model : EstimatorModel
        The FDI system's nominal model (:func:`aocs.fdi.estimator.estimator_model`).

    Returns
    -------
    y : ndarray, shape (m, 3)
        Integrated torque error of each of the m segments, N m s.
    edges : ndarray of int, shape (m + 1,)
        Segment boundaries, step indices into ``openings``.
    """
    n = openings.shape[0]
    m = n // segment_steps
    if m < 1:
        raise ValueError(f"the window holds {n} steps, fewer than one segment ({segment_steps})")
    edges = np.arange(m + 1) * segment_steps
    h = rate @ model.inertia.T + model.wheel_inertia * wheel_speed @ model.wheel_axes.T
    rhs = openings @ model.thrust_torque + model.disturbance - np.cross(rate[:n], h[:n])
    y = h[edges[1:]] - h[edges[:-1]] - _segment_sums(rhs, edges) * dt
    return y, edges


@dataclass(frozen=True)
class ThrusterDiagnosis:
    """The bank's answer: which fault, how large, and how the hypotheses compare.

    Attributes
    ----------
    kind : str
        ``"leakage"``, ``"stuck_open"``, ``"stuck_closed"`` or ``"loe"``.
    thruster : int or None
        1-based faulty thruster; None for a loss of effectiveness of all.
    magnitude : float
        Fitted magnitude: leak opening m (1 for stuck open), stuck-closed scale β (1 for
        the fault as modelled), LOE fraction m.
    magnitude_sigma : float
        Its least-squares standard error.
    hypotheses : pandas.DataFrame
        Every hypothesis (``kind``, ``thruster``, ``magnitude``, ``magnitude_sigma``,
        ``rss``), best first; ``rss`` in (N m s)².
    rss_no_fault : float
        Residual sum of squares with no fault at all.
    """

    kind: str
    thruster: int | None
    magnitude: float
    magnitude_sigma: float
    hypotheses: pd.DataFrame
    rss_no_fault: float

    @property
    def label(self) -> str:
        """``thruster<i>`` for a single thruster, ``thrusters`` for a loss of effectiveness."""
        return "thrusters" if self.thruster is None else f"thruster{self.thruster}"


def _standard_error(x: np.ndarray, rss: float) -> float:
    """Least-squares standard error of β in ``y ≈ β x``: ``sqrt(RSS / (n - 1) / Σ x²)``."""
    xx = float(np.sum(x * x))
    return float(np.sqrt(rss / max(x.size - 1, 1) / xx)) if xx > 0.0 else np.inf


def _linear_fit(x: np.ndarray, y: np.ndarray) -> tuple[float, float, float]:
    """Least squares ``y ≈ β x`` over segments: β, its standard error, the RSS."""
    xx = float(np.sum(x * x))
    if xx <= 0.0:
        return 0.0, np.inf, float(np.sum(y * y))
    beta = float(np.sum(x * y)) / xx
    rss = float(np.sum((y - beta * x) ** 2))
    return beta, _standard_error(x, rss), rss


def diagnose_thruster_fault(
    rate: np.ndarray,
    wheel_speed: np.ndarray,
    openings: np.ndarray,
    model: EstimatorModel,
    dt: float,
    segment_s: float = 1.0,
) -> ThrusterDiagnosis:
    """Name the faulty thruster, its fault kind and its magnitude from a window of signals.

    Parameters
    ----------
    rate : ndarray, shape (n + 1, 3)
        Rate-unit readings over the window (from the alarm on) and one step after, rad/s.
    wheel_speed : ndarray, shape (n + 1, 4)
        Tachometer readings at the same steps, rad/s.
    openings : ndarray, shape (n, N)
        Commanded openings at the window's steps, in [0, 1].
    model : EstimatorModel
        The FDI system's nominal model (:func:`aocs.fdi.estimator.estimator_model`).
    dt : float
        Step, s.
    segment_s : float, default 1.0
        Length of the integration segments, s: long enough to average the rate unit's
        noise, short against the firings.

    Returns
    -------
    ThrusterDiagnosis

    Raises
    ------
    ValueError
        For arrays of the wrong shapes, openings outside [0, 1], or a window shorter than
        one segment.
    """
    c = check_parameters(
        {"dt": dt, "segment_s": segment_s},
        {"dt": Real(0.0, low_open=True), "segment_s": Real(0.0, low_open=True)},
    )
    rate, wheel_speed = np.asarray(rate, float), np.asarray(wheel_speed, float)
    openings = np.asarray(openings, float)
    n_thr = model.thrust_torque.shape[0]
    if openings.ndim != 2 or openings.shape[1] != n_thr:
        raise ValueError(f"openings must have shape (n, {n_thr}), got {openings.shape}")
    n = openings.shape[0]
    if rate.shape != (n + 1, 3) or wheel_speed.shape != (n + 1, model.wheel_axes.shape[1]):
        raise ValueError(
            f"rate and wheel_speed must have n + 1 = {n + 1} rows of 3 and "
            f"{model.wheel_axes.shape[1]} columns, got {rate.shape} and {wheel_speed.shape}"
        )
    if np.any((openings < 0.0) | (openings > 1.0)):
        raise ValueError("openings must be in [0, 1]")
    steps = max(1, int(round(c["segment_s"] / c["dt"])))
    y, edges = torque_error_segments(rate, wheel_speed, openings, c["dt"], steps, model)
    return diagnose_segments(y, openings[: edges[-1]], model.thrust_torque, c["dt"], steps)


def diagnose_segments(
    y: np.ndarray, openings: np.ndarray, arms: np.ndarray, dt: float, segment_steps: int
) -> ThrusterDiagnosis:
    """The hypothesis bank on the integrated torque errors of consecutive segments.

    Parameters
    ----------
    y : ndarray, shape (m, 3)
        Integrated thruster torque error of each segment (:func:`torque_error_segments`,
        or the window a run keeps, :meth:`aocs.simulation.RunResult.thruster_diagnosis`),
        N m s.
    openings : ndarray, shape (m × segment_steps, N)
        Commanded openings at the segments' steps, in [0, 1].
    arms : ndarray, shape (N, 3)
        Full-opening torque of each thruster on the nominal geometry, N m.
    dt : float
        Step, s.
    segment_steps : int
        Steps per segment.

    Returns
    -------
    ThrusterDiagnosis

    Raises
    ------
    ValueError
        For fewer than two segments or shapes that do not agree.
    """
    y = np.asarray(y, dtype=float)
    openings = np.asarray(openings, dtype=float)
    m = y.shape[0]
    if y.ndim != 2 or y.shape[1] != 3 or m < 2:
        raise ValueError(f"y must hold at least 2 segments of 3 components, got {y.shape}")
    if openings.shape != (m * segment_steps, arms.shape[0]):
        raise ValueError(
            f"openings must have shape ({m * segment_steps}, {arms.shape[0]}) for {m} "
            f"segments of {segment_steps} steps, got {openings.shape}"
        )
    edges = np.arange(m + 1) * segment_steps
    c = {"dt": float(dt)}
    n_thr = arms.shape[0]
    rows = []

    def integrated(kind: str, thruster: int, magnitude: float) -> np.ndarray:
        """A hypothesis' torque error integrated over the segments, like y."""
        e = torque_error_model(kind, thruster, magnitude, openings, arms)
        return _segment_sums(e, edges) * c["dt"]

    for i in range(n_thr):
        # a leak of opening m, nonlinear in m: a bounded scalar search
        fit = minimize_scalar(
            lambda m, i=i: float(np.sum((y - integrated("leakage", i, m)) ** 2)),
            bounds=(0.0, 1.0),
            method="bounded",
            options={"xatol": 1e-6},
        )
        m_hat = float(fit.x)
        # standard error from the local linearisation ∂e/∂m = 1[u_i < m] A_i
        x = _segment_sums((openings[:, i] < m_hat)[:, None] * arms[i], edges) * c["dt"]
        rows.append(("leakage", i + 1, m_hat, _standard_error(x, float(fit.fun)), float(fit.fun)))
        # stuck closed: e = -β u_i A_i, linear in β
        beta, sigma, value = _linear_fit(integrated("stuck_closed", i, 1.0), y)
        rows.append(("stuck_closed", i + 1, beta, sigma, value))
    m_loe, sigma, value = _linear_fit(integrated("loe", 0, 1.0), y)
    rows.append(("loe", None, m_loe, sigma, value))
    table = pd.DataFrame(rows, columns=["kind", "thruster", "magnitude", "magnitude_sigma", "rss"])
    table = table.sort_values("rss", kind="stable").reset_index(drop=True)
    best = table.iloc[0]
    kind = str(best["kind"])
    if kind == "leakage" and best["magnitude"] > STUCK_OPEN_ABOVE:
        kind = "stuck_open"
    thruster = None if pd.isna(best["thruster"]) else int(best["thruster"])
    return ThrusterDiagnosis(
        kind=kind,
        thruster=thruster,
        magnitude=float(best["magnitude"]),
        magnitude_sigma=float(best["magnitude_sigma"]),
        hypotheses=table,
        rss_no_fault=float(np.sum(y * y)),
    )


def diagnose_run(run: Any, window_s: float = 300.0, segment_s: float = 1.0) -> ThrusterDiagnosis:
    """The hypothesis bank on a traced run's momentum balance, from its first alarm on.

    The balance is the kernel's own (``traces.momentum_balance``: the filter's Ĵ and
    thruster model, which for the thesis' design are the nominal ones of
    :func:`torque_error_segments`), so with the kernel's window and segments this is
    :meth:`aocs.simulation.RunResult.thruster_diagnosis`.

    Parameters
    ----------
    run : aocs.RunResult
        A run traced at every step (``record_every=1``) whose FDI system raised an alarm.
    window_s : float, default 300.0
        Length of the window after the first alarm, s (cut at the end of the run).
    segment_s : float, default 1.0
        See :func:`diagnose_thruster_fault`.

    Returns
    -------
    ThrusterDiagnosis

    Raises
    ------
    ValueError
        For a run not traced at every step, a run without an alarm, or a bad window.

    Examples
    --------
    >>> import aocs
    >>> from aocs.fdi.thruster_faults import diagnose_run
    >>> run = aocs.simulate(aocs.Fault("leakage", 6, 0.2, t_f_s=3000.0), seed=1)  # doctest: +SKIP
    >>> diagnose_run(run).label, round(diagnose_run(run).magnitude, 2)  # doctest: +SKIP
    ('thruster6', 0.2)
    """
    c = check_parameters(
        {"window_s": window_s, "segment_s": segment_s},
        {"window_s": Real(0.0, low_open=True), "segment_s": Real(0.0, low_open=True)},
    )
    if getattr(run, "record_every", None) != 1:
        raise ValueError("the run must be traced at every step: simulate(..., record_every=1)")
    alarm_s = run.outcome()["first_alarm_s"]
    if not np.isfinite(alarm_s):
        raise ValueError("the run raised no alarm: there is no fault to diagnose")
    case = run.case
    dt = case.simulation.dt_s
    k0 = int(round(alarm_s / dt))
    k1 = min(k0 + int(round(c["window_s"] / dt)), len(run.t_s) - 1)
    design = run.design if run.design is not None else FDI_DESIGNS["thesis"]
    steps = max(1, int(round(c["segment_s"] / dt)))
    count = (k1 - k0) // steps
    if count < 1:
        raise ValueError(f"the window holds {k1 - k0} steps, fewer than one segment ({steps})")
    # the kernel's own momentum balance of the body (its Ĵ and thruster model), at the edges
    balance = run.traces.momentum_balance[k0 + steps * np.arange(count + 1), :3]
    return diagnose_segments(
        np.diff(balance, axis=0),
        scenario_for(case).schedule[k0 : k0 + count * steps],
        estimator_model(case, design).thrust_torque,
        dt,
        steps,
    )
