"""How large a wheel fault is: friction factors and tachometer scale (issue 14).

After an alarm isolated to a wheel (Table 4.1's ``rw<i>_friction`` or
``rw<i>_tachometer``), the FDI system's own signals size the fault:

* **Friction** (3.23): each wheel's own balance ``J_w ω̇ = u + T_f`` (3.11), with the
  commanded motor torque ``u`` and ``T_f = -m_c ζ_c tanh ω - m_v ζ_v sign(ω) |ω|^p``, is
  linear in the fault factors. Over the window after the first alarm the kernel keeps,
  per 1-s segment, the means of ``L = J_w ω_m - Σ u Δt`` and of the two regressors
  ``X_c = -ζ_c Σ tanh(ω_m) Δt``, ``X_v = -ζ_v Σ sign(ω_m) |ω_m|^p Δt`` (sums from the
  window's start), so ``L = J_w ω(t_a) + m_c X_c + m_v X_v + noise``: a least-squares fit
  with an intercept. The levels carry the tachometer noise once each, not differenced.
  At the wheels' working speeds the viscous regressor is nearly proportional to the
  Coulomb one (``ζ_v |ω|^p`` is 1-2 % of ``ζ_c`` and nearly constant), so ``m_v`` is
  barely observable: the fit takes the study case's range of ``m_v`` (Table 5.1, uniform)
  as a prior of its mean and standard deviation, which then dominates ``m̂_v`` and enters
  ``m̂_c``'s standard error as it should.
* **Tachometer scale** (3.22): the reading jumps from ``ω`` to ``ψ ω`` at the fault, while
  the wheel itself, whose speed the loop now misreads, starts to move at once. The kernel
  keeps each tachometer's readings and its motor commands over
  :data:`TACHOMETER_WINDOW_S` either side of the first alarm; the wheel's momentum
  follows its commands (3.11), so ψ is the ratio of the readings after the fault step to
  the speed the commands make of the level before it (:func:`tachometer_scale`). A
  wheel near zero speed gives no jump to read: the standard error says so.

Examples
--------
>>> import numpy as np
>>> from aocs.fdi.wheel_faults import tachometer_scale
>>> u = np.where(np.arange(200) < 120, 0.0, 0.05)  # the loop reacts to the fault
>>> speed = 50.0 + np.concatenate([[0.0], np.cumsum(u[:-1])]) * 0.1 / 0.1
>>> readings = np.where(np.arange(200) < 120, speed, 1.5 * speed)
>>> psi, sigma, step = tachometer_scale(readings, u, 0.1, (0.0, 0.0, 0.5), 0.1, 0.0, 0.0)
>>> round(psi, 6), step
(1.5, 120)
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from aocs.model.case import StudyCase

__all__ = [
    "TACHOMETER_WINDOW_S",
    "WheelDiagnosis",
    "friction_factors",
    "tachometer_scale",
    "diagnose_wheel",
    "wheel_of",
]

#: Tachometer readings the kernel keeps either side of the first alarm, s.
TACHOMETER_WINDOW_S = 10.0


@dataclass(frozen=True)
class WheelDiagnosis:
    """The size of a wheel fault.

    Attributes
    ----------
    kind : str
        ``"rw_friction"`` or ``"rw_tachometer"``.
    wheel : int
        1-based wheel.
    magnitude : float
        Coulomb factor m̂_c (friction) or scale ψ̂ (tachometer).
    magnitude_sigma : float
        Its standard error.
    viscous : float
        Viscous factor m̂_v (friction; NaN for a tachometer).
    viscous_sigma : float
        Its standard error (NaN for a tachometer).
    """

    kind: str
    wheel: int
    magnitude: float
    magnitude_sigma: float
    viscous: float = np.nan
    viscous_sigma: float = np.nan

    @property
    def label(self) -> str:
        """``wheel<i>``."""
        return f"wheel{self.wheel}"


def wheel_of(label: str | None) -> tuple[str, int] | None:
    """The fault kind and 1-based wheel of an isolation label, or None for another label.

    Parameters
    ----------
    label : str or None
        An ``isolated_as`` label: ``rw<i>_friction`` or ``rw<i>_tachometer`` name a wheel.

    Returns
    -------
    tuple of (str, int) or None
        ``("rw_friction", i)`` or ``("rw_tachometer", i)``.

    Examples
    --------
    >>> wheel_of("rw3_tachometer"), wheel_of("thrusters")
    (('rw_tachometer', 3), None)
    """
    if not label or not label.startswith("rw") or "_" not in label:
        return None
    head, _, tail = label.partition("_")
    if tail not in ("friction", "tachometer") or not head[2:].isdigit():
        return None
    return f"rw_{tail}", int(head[2:])


def friction_factors(
    segments: np.ndarray,
    viscous_prior: tuple[float, float],
    reading_sd: float,
    walk_sd: float,
    segment_steps: int,
) -> tuple[float, float, float, float]:
    """Fault factors of one wheel's friction from its balance over the window (3.11, 3.23).

    Generalised least squares of ``L = c + m_c X_c + m_v X_v`` over the segments, with
    the two noises of the balance: the tachometer's, white in each segment's mean level
    (variance ``(J_w σ_t)² / n``), and the motor-torque noise's random walk
    (``(σ_τ Δt)²`` per step from the window's start); the prior of m_v as one more
    observation.

    Parameters
    ----------
    segments : ndarray, shape (n, 3)
        Per segment the means of ``J_w ω_m - Σ u Δt``, ``X_c`` and ``X_v`` (module
        docstring; ``LoopSummary.wheel_segments[:, wheel]``).
    viscous_prior : tuple of float
        Mean and standard deviation of the prior of m_v.
    reading_sd : float
        ``J_w σ_t``: one reading's noise in momentum, N m s.
    walk_sd : float
        ``σ_τ Δt``: one step's motor-torque noise in momentum, N m s.
    segment_steps : int
        Steps per segment.

    Returns
    -------
    tuple of float
        ``(m̂_c, σ_c, m̂_v, σ_v)``; NaN with fewer than four segments.
    """
    seg = np.asarray(segments, dtype=float)
    n = seg.shape[0]
    if n < 4:
        return (np.nan,) * 4
    y = seg[:, 0]
    x = np.column_stack([np.ones(n), seg[:, 1], seg[:, 2]])
    # each segment's mean level sits at its mid step from the window's start
    mid = np.arange(n) * segment_steps + 0.5 * (segment_steps - 1)
    cov = reading_sd**2 / segment_steps * np.eye(n) + walk_sd**2 * np.minimum.outer(mid, mid)
    weighted = np.linalg.solve(cov, x)
    info = x.T @ weighted
    rhs = weighted.T @ y
    mean, sd = viscous_prior
    info[2, 2] += 1.0 / sd**2
    rhs[2] += mean / sd**2
    est = np.linalg.solve(info, rhs)
    var = np.diag(np.linalg.inv(info))
    return float(est[1]), float(np.sqrt(var[1])), float(est[2]), float(np.sqrt(var[2]))


def tachometer_scale(
    readings: np.ndarray,
    commands: np.ndarray,
    wheel_inertia: float,
    friction: tuple[float, float, float],
    dt_s: float,
    reading_sd: float,
    walk_sd: float,
    min_side: int = 5,
) -> tuple[float, float, int]:
    """Scale ψ of a tachometer from the jump of its readings (3.22).

    The wheel's momentum follows its commands, ``J_w ω(k) = c + S(k)`` with
    ``S(k) = Σ_{j<k} (u_j + T_f(ω_j)) Δt`` (3.11, nominal friction); the readings are
    ``ω`` before the fault and ``ψ ω`` after it. For each candidate fault step, ``c`` is
    the mean of ``J_w ω_m - S`` before it and ``ψ`` the least-squares ratio of
    ``J_w ω_m`` to ``c + S`` after it; the step of least total residual is taken. The
    standard error is the estimate's linear response to the two noises of the balance:
    the readings' white noise and the random walk the motor-torque noise adds to the
    wheel's momentum (which the commands do not show), scaled by ψ after the fault.

    Parameters
    ----------
    readings : ndarray, shape (m,)
        One tachometer's readings around the fault, NaN where not kept.
    commands : ndarray, shape (m,)
        The wheel's motor torque commands of the same steps, N m.
    wheel_inertia : float
        J_w, kg m².
    friction : tuple of float
        Nominal ``(ζ_c, ζ_v, p)`` of (3.11).
    dt_s : float
        Step, s.
    reading_sd : float
        ``J_w σ_t``: one reading's noise in momentum, N m s.
    walk_sd : float
        ``σ_τ Δt``: one step's motor-torque noise in momentum, N m s.
    min_side : int, default 5
        Fewest readings either side of a candidate step.

    Returns
    -------
    tuple of (float, float, int)
        ``ψ̂``, its standard error, and the first kept step read as faulty; NaN, NaN and
        -1 when too few steps are kept or the wheel stands still.
    """
    y = np.asarray(readings, dtype=float)
    u = np.asarray(commands, dtype=float)
    keep = np.isfinite(y) & np.isfinite(u)
    first = int(np.argmax(keep)) if keep.any() else 0
    y, u = y[keep], u[keep]
    m = y.size
    if m < 2 * min_side:
        return np.nan, np.nan, -1
    zc, zv, p = friction
    psi, best = 1.0, (np.inf, -1, np.nan, np.nan)
    for _ in range(2):  # the friction after the jump at ω_m / ψ̂
        best = (np.inf, -1, np.nan, np.nan)
        for j in range(min_side, m - min_side + 1):
            speed = np.where(np.arange(m) < j, y, y / psi)
            torque = u - zc * np.tanh(speed) - zv * np.sign(speed) * np.abs(speed) ** p
            s = np.concatenate([[0.0], np.cumsum(torque[:-1]) * dt_s])
            level = wheel_inertia * y - s
            c = level[:j].mean()
            x = c + s[j:]
            xx = float(x @ x)
            if xx <= 0.0:
                continue
            ratio = float(wheel_inertia * y[j:] @ x) / xx
            rss = float(np.sum((level[:j] - c) ** 2))
            rss += float(np.sum((wheel_inertia * y[j:] - ratio * x) ** 2))
            if rss < best[0]:
                best = (rss, j, ratio, c)
        if best[1] < 0:
            return np.nan, np.nan, -1
        psi = best[2]
    _, j, psi, c = best
    speed = np.where(np.arange(m) < j, y, y / psi)
    torque = u - zc * np.tanh(speed) - zv * np.sign(speed) * np.abs(speed) ** p
    s = np.concatenate([[0.0], np.cumsum(torque[:-1]) * dt_s])
    x = c + s[j:]
    xx = float(x @ x)
    # ψ̂ = Σ z x / Σ x² with z = J_w ω_m, x = ĉ + S, ĉ = mean(z - S) before the step:
    # its gradient in z is x / Σ x² after, (Σ z - 2 ψ̂ Σ x) / (Σ x² j) before
    gain = np.empty(m)
    gain[j:] = x / xx
    gain[:j] = (float(np.sum(wheel_inertia * y[j:])) - 2.0 * psi * float(x.sum())) / (xx * j)
    # the walk enters the readings as it is before the fault and scaled by ψ after it;
    # Σ_kl a_k a_l min(k, l) = Σ_i (Σ_{k>=i} a_k)²
    walked = gain * np.where(np.arange(m) < j, 1.0, psi)
    tails = np.cumsum(walked[::-1])[::-1]
    var = reading_sd**2 * float(gain @ gain) + walk_sd**2 * float(tails[1:] @ tails[1:])
    sigma = float(np.sqrt(var))
    return float(psi), sigma, first + int(j)


def diagnose_wheel(
    label: str | None,
    wheel_segments: np.ndarray,
    tacho_around_alarm: np.ndarray,
    case: StudyCase,
    segment_s: float = 1.0,
) -> WheelDiagnosis | None:
    """The size of the wheel fault an isolation label names.

    Parameters
    ----------
    label : str or None
        The run's ``isolated_as``.
    wheel_segments : ndarray, shape (n, 4, 3)
        The kept segments of the window after the first alarm
        (``LoopSummary.wheel_segments[:count]``).
    tacho_around_alarm : ndarray, shape (2 m, 4, 2)
        The kept readings and motor commands around the first alarm.
    case : StudyCase
        The study case: the noises, the nominal friction, the prior of m_v (the range
        Table 5.1 draws).
    segment_s : float, default 1
        Length of the window's segments, s.

    Returns
    -------
    WheelDiagnosis or None
        None when the label names no wheel.
    """
    found = wheel_of(label)
    if found is None:
        return None
    kind, wheel = found
    w, dt = case.wheels, case.simulation.dt_s
    if kind == "rw_tachometer":
        around = np.asarray(tacho_around_alarm)[:, wheel - 1]
        friction = (w.coulomb_friction_Nm, w.viscous_friction_Nm, w.viscous_exponent)
        psi, sigma, _ = tachometer_scale(
            around[:, 0],
            around[:, 1],
            w.inertia_kg_m2,
            friction,
            dt,
            w.inertia_kg_m2 * case.sensors.tachometer_noise_rad_s,
            w.torque_noise_Nm * dt,
        )
        return WheelDiagnosis(kind, wheel, psi, sigma)
    lo, hi = case.faults.rw_friction_viscous_magnitude
    prior = (0.5 * (lo + hi), (hi - lo) / np.sqrt(12.0))
    m_c, s_c, m_v, s_v = friction_factors(
        np.asarray(wheel_segments)[:, wheel - 1],
        prior,
        w.inertia_kg_m2 * case.sensors.tachometer_noise_rad_s,
        w.torque_noise_Nm * dt,
        max(1, round(segment_s / dt)),
    )
    return WheelDiagnosis(kind, wheel, m_c, s_c, m_v, s_v)
