"""Attitude guidance: slew planning, reference attitude and rate, feed-forward torque (5.1.3).

The scenario (3.1.1, Fig. 5.6) is four inertially fixed observations joined by slews. Each
slew is a sequence of back-to-back body-axis sub-manoeuvres (Y, X, Y in the study case),
each a rest-to-rest bang-bang about the body's own current axis (right-hand rule). The
acceleration of a sub-manoeuvre about axis ``a`` is limited by the per-axis torque budget,
``α_max = budget / J_aa``; its half-duration is rounded *up* to whole steps,
``T_h = ceil(sqrt(|θ| / α_max) / dt) dt``, and ``α = θ / T_h²`` so that every switching time
falls on a step boundary and ``|α| <= α_max``.

The reference attitude and rate come from RK4 integration of the acceleration profile
(Algorithm 1, :func:`aocs.core.reference.integrate_reference`); the feed-forward torque
``T_ff = J α_ref + ω × (J ω)`` over each step (step-midpoint rate, full nominal inertia)
is what the RCS realises as a cycle mean.

Examples
--------
>>> import aocs
>>> from aocs.model.guidance import guidance_profile
>>> profile = guidance_profile(aocs.load_case())
>>> [round(end) for _, end in profile.slew_windows()]
[2327, 4994, 7426]
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import pandas as pd

from aocs._cache import per_case
from aocs.core.quaternion import quats_to_euler_xyz
from aocs.core.reference import feedforward_torque, integrate_reference
from aocs.model.case import StudyCase

__all__ = ["Manoeuvre", "GuidanceProfile", "plan_manoeuvres", "guidance_profile"]

_AXES = {"X": 0, "Y": 1, "Z": 2}


@dataclass(frozen=True)
class Manoeuvre:
    """One rest-to-rest bang-bang sub-manoeuvre about a body axis.

    The body accelerates at ``alpha_rad_s2`` for ``half_steps`` steps from ``start_step``,
    then decelerates at ``-alpha_rad_s2`` for ``half_steps`` steps, turning by
    ``angle_rad = alpha_rad_s2 (half_steps dt_s)²`` about its own ``axis``.

    Attributes
    ----------
    slew : int
        0-based index of the slew in ``case.guidance.slews``.
    axis : str
        Body axis, ``"X"``, ``"Y"`` or ``"Z"``.
    angle_rad : float
        Signed rotation angle (right-hand rule about the body axis), rad.
    start_step : int
        Step index at which the sub-manoeuvre starts (``t = start_step dt_s``).
    half_steps : int
        Number of steps of the accelerating (and of the decelerating) phase.
    alpha_rad_s2 : float
        Signed acceleration of the accelerating phase, rad/s^2.
    dt_s : float
        Simulation step, s.
    """

    slew: int
    axis: str
    angle_rad: float
    start_step: int
    half_steps: int
    alpha_rad_s2: float
    dt_s: float

    @property
    def axis_index(self) -> int:
        """Body axis as an index 0, 1, 2."""
        return _AXES[self.axis]

    @property
    def switch_step(self) -> int:
        """Step index at which the acceleration changes sign."""
        return self.start_step + self.half_steps

    @property
    def end_step(self) -> int:
        """Step index at which the body is at rest again."""
        return self.start_step + 2 * self.half_steps

    @property
    def start_s(self) -> float:
        """Start time, s."""
        return self.start_step * self.dt_s

    @property
    def switch_s(self) -> float:
        """Switching time (acceleration to deceleration), s."""
        return self.switch_step * self.dt_s

    @property
    def end_s(self) -> float:
        """End time (back at rest), s."""
        return self.end_step * self.dt_s


@dataclass(frozen=True, eq=False)
class GuidanceProfile:
    """Reference attitude, rate, acceleration and feed-forward torque of a scenario.

    Sample ``k`` of ``q_ref`` and ``omega_ref`` is at ``t_k = k dt_s``; row ``k`` of
    ``alpha_ref`` and ``torque_ff`` holds the constant value over ``[t_k, t_k + dt_s)``.
    All arrays are read-only (profiles are cached and shared). Equality is identity.

    Attributes
    ----------
    dt_s : float
        Step, s.
    q_ref : ndarray, shape (n + 1, 4)
        Reference quaternion, scalar last, body w.r.t. inertial, ``q4 >= 0``.
    omega_ref : ndarray, shape (n + 1, 3)
        Reference body rate, rad/s.
    alpha_ref : ndarray, shape (n, 3)
        Reference body angular acceleration over each step, rad/s^2.
    torque_ff : ndarray, shape (n, 3)
        Feed-forward torque over each step in body axes, N m.
    manoeuvres : tuple of Manoeuvre
        The sub-manoeuvres in time order.
    sun_direction_inertial : ndarray, shape (3,)
        Unit vector to the Sun in inertial axes.
    """

    dt_s: float
    q_ref: np.ndarray
    omega_ref: np.ndarray
    alpha_ref: np.ndarray
    torque_ff: np.ndarray
    manoeuvres: tuple[Manoeuvre, ...]
    sun_direction_inertial: np.ndarray

    @property
    def n_steps(self) -> int:
        """Number of steps ``n``."""
        return int(self.alpha_ref.shape[0])

    @property
    def t_s(self) -> np.ndarray:
        """Sample times ``t_k = k dt``, shape (n + 1,), s."""
        return np.arange(self.n_steps + 1) * self.dt_s

    @property
    def t_end_s(self) -> float:
        """Scenario end time, s."""
        return self.n_steps * self.dt_s

    def slew_windows(self) -> list[tuple[float, float]]:
        """Return the time window of each slew.

        Returns
        -------
        list of (float, float)
            ``(start_s, end_s)`` of each slew in time order: start of its first
            sub-manoeuvre, end (back at rest) of its last.

        Examples
        --------
        >>> import aocs
        >>> from aocs.model.guidance import guidance_profile
        >>> guidance_profile(aocs.load_case()).slew_windows()[0][0]
        600.0
        """
        out: dict[int, tuple[float, float]] = {}
        for m in self.manoeuvres:
            start, end = out.get(m.slew, (m.start_s, m.end_s))
            out[m.slew] = (min(start, m.start_s), max(end, m.end_s))
        return [out[s] for s in sorted(out)]

    def observation_windows(self) -> list[tuple[float, float]]:
        """Return the rest (observation) phases between the slews.

        Returns
        -------
        list of (float, float)
            ``(start_s, end_s)`` of each phase: from 0 to the first slew, between
            consecutive slews, and from the last slew to the end of the scenario
            (``len(slew_windows()) + 1`` phases).

        Examples
        --------
        >>> import aocs
        >>> from aocs.model.guidance import guidance_profile
        >>> w = guidance_profile(aocs.load_case()).observation_windows()
        >>> len(w), w[0], w[-1][1]
        (4, (0.0, 600.0), 9000.0)
        """
        edges = [0.0]
        for start, end in self.slew_windows():
            edges.extend([start, end])
        edges.append(self.t_end_s)
        return [(edges[i], edges[i + 1]) for i in range(0, len(edges), 2)]

    def sun_angle_deg(self) -> np.ndarray:
        """Return the angle between body +Z and the Sun direction at each sample.

        Body +Z in inertial axes is ``A(q)ᵀ e_z``, the third row of ``A(q)``.

        Returns
        -------
        ndarray, shape (n + 1,)
            Angle, deg.

        Examples
        --------
        >>> import aocs
        >>> from aocs.model.guidance import guidance_profile
        >>> bool(guidance_profile(aocs.load_case()).sun_angle_deg().min() > 45.0)
        True
        """
        x, y, z, w = self.q_ref.T
        zb = np.stack(
            [2.0 * (x * z + w * y), 2.0 * (y * z - w * x), w * w - x * x - y * y + z * z],
            axis=1,
        )
        s = self.sun_direction_inertial / np.linalg.norm(self.sun_direction_inertial)
        c = (zb @ s) / np.linalg.norm(zb, axis=1)
        return np.degrees(np.arccos(np.clip(c, -1.0, 1.0)))

    def to_frame(self) -> pd.DataFrame:
        """Return the profile as a table indexed by time.

        Returns
        -------
        pandas.DataFrame
            Index ``t_s`` (s, n + 1 rows) and columns

            - ``q1, q2, q3, q4``: reference quaternion, scalar last;
            - ``omega_x_rad_s, omega_y_rad_s, omega_z_rad_s``: reference body rate;
            - ``euler_x_rad, euler_y_rad, euler_z_rad``: intrinsic X-Y-Z Euler angles of
              the reference attitude;
            - ``alpha_x_rad_s2, alpha_y_rad_s2, alpha_z_rad_s2``: acceleration over the
              step starting at ``t_s``;
            - ``torque_ff_x_Nm, torque_ff_y_Nm, torque_ff_z_Nm``: feed-forward torque over
              the step starting at ``t_s``;
            - ``sun_angle_deg``: angle between body +Z and the Sun.

            The step quantities are NaN in the last row (no step starts at ``t_end``).

        Examples
        --------
        >>> import aocs
        >>> from aocs.model.guidance import guidance_profile
        >>> df = guidance_profile(aocs.load_case()).to_frame()
        >>> df.shape
        (90001, 17)
        """
        pad = np.full((1, 3), np.nan)
        data: dict[str, np.ndarray] = {}
        for i, name in enumerate(("q1", "q2", "q3", "q4")):
            data[name] = self.q_ref[:, i]
        euler = quats_to_euler_xyz(np.ascontiguousarray(self.q_ref))
        alpha = np.vstack([self.alpha_ref, pad])
        torque = np.vstack([self.torque_ff, pad])
        for i, ax in enumerate("xyz"):
            data[f"omega_{ax}_rad_s"] = self.omega_ref[:, i]
        for i, ax in enumerate("xyz"):
            data[f"euler_{ax}_rad"] = euler[:, i]
        for i, ax in enumerate("xyz"):
            data[f"alpha_{ax}_rad_s2"] = alpha[:, i]
        for i, ax in enumerate("xyz"):
            data[f"torque_ff_{ax}_Nm"] = torque[:, i]
        data["sun_angle_deg"] = self.sun_angle_deg()
        return pd.DataFrame(data, index=pd.Index(self.t_s, name="t_s"))


def plan_manoeuvres(case: StudyCase) -> tuple[Manoeuvre, ...]:
    """Plan the bang-bang sub-manoeuvres of every slew on the step grid.

    Each slew starts at its ``start_s`` rounded to the nearest step; its sub-manoeuvres
    follow back to back. Sub-manoeuvre about axis ``a`` with angle ``θ``:
    ``α_max = torque_budget / J_aa``, ``h = ceil(sqrt(|θ| / α_max) / dt)`` steps (one more
    if rounding would put ``|α|`` above ``α_max``), ``α = θ / (h dt)²``. A zero angle gives
    a zero-length sub-manoeuvre.

    Parameters
    ----------
    case : StudyCase
        Uses ``simulation``, ``spacecraft.inertia_kg_m2`` (diagonal) and ``guidance``.

    Returns
    -------
    tuple of Manoeuvre
        All sub-manoeuvres in time order.

    Raises
    ------
    ValueError
        If an axis letter is not one of ``X, Y, Z``, a slew has no sub-manoeuvre or a
        different number of angles and axes, the torque budget is not positive, or a slew
        starts before 0, overlaps the next slew or ends after ``simulation.t_end_s``.

    Examples
    --------
    >>> import aocs
    >>> from aocs.model.guidance import plan_manoeuvres
    >>> m = plan_manoeuvres(aocs.load_case())[0]
    >>> m.axis, m.start_s, m.half_steps
    ('Y', 600.0, 3368)
    """
    dt = case.simulation.dt_s
    n = case.simulation.n_steps
    budget = case.guidance.torque_budget_Nm
    if not budget > 0.0:
        raise ValueError(f"guidance.torque_budget_Nm must be positive, got {budget}")
    inertia = np.asarray(case.spacecraft.inertia_kg_m2, dtype=float)
    out: list[Manoeuvre] = []
    prev_end: int | None = None
    for s_idx, slew in enumerate(case.guidance.slews):
        if len(slew.axes) == 0 or len(slew.axes) != len(slew.angles_deg):
            raise ValueError(
                f"slew {s_idx}: needs one angle per axis letter and at least one "
                f"sub-manoeuvre; got axes {slew.axes!r} and {len(slew.angles_deg)} angles"
            )
        step = int(round(slew.start_s / dt))
        if step < 0:
            raise ValueError(f"slew {s_idx}: start_s must be >= 0, got {slew.start_s}")
        if prev_end is not None and step < prev_end:
            raise ValueError(
                f"slew {s_idx} starts at {step * dt:g} s, before the previous slew ends at "
                f"{prev_end * dt:g} s; slews must be in time order and must not overlap"
            )
        for letter, angle_deg in zip(slew.axes, slew.angles_deg, strict=True):
            if letter not in _AXES:
                raise ValueError(
                    f"slew {s_idx}: unknown axis {letter!r}; allowed axes are 'X', 'Y', 'Z'"
                )
            a = _AXES[letter]
            theta = math.radians(angle_deg)
            alpha_max = budget / inertia[a, a]
            if theta == 0.0:
                h, alpha = 0, 0.0
            else:
                h = max(1, math.ceil(math.sqrt(abs(theta) / alpha_max) / dt))
                while abs(theta) / (h * dt) ** 2 > alpha_max:
                    h += 1
                alpha = theta / (h * dt) ** 2
            out.append(Manoeuvre(s_idx, letter, theta, step, h, alpha, dt))
            step += 2 * h
        if step > n:
            raise ValueError(
                f"slew {s_idx} ends at {step * dt:g} s, after the end of the run "
                f"(simulation.t_end_s = {n * dt:g} s); every slew must end by t_end_s"
            )
        prev_end = step
    return tuple(out)


def _alpha_steps(manoeuvres: tuple[Manoeuvre, ...], n_steps: int) -> np.ndarray:
    """Piecewise-constant body acceleration of each step, shape (n, 3)."""
    alpha = np.zeros((n_steps, 3))
    for m in manoeuvres:
        alpha[m.start_step : m.switch_step, m.axis_index] = m.alpha_rad_s2
        alpha[m.switch_step : m.end_step, m.axis_index] = -m.alpha_rad_s2
    return alpha


def _readonly(a: np.ndarray) -> np.ndarray:
    a = np.ascontiguousarray(a, dtype=float)
    a.flags.writeable = False
    return a


@per_case(("simulation", "spacecraft", "guidance"), maxsize=16)
def guidance_profile(case: StudyCase) -> GuidanceProfile:
    """Compute (or fetch from the cache) the guidance profile of a study case.

    Plans the sub-manoeuvres (:func:`plan_manoeuvres`), builds the acceleration profile,
    integrates it with RK4 from ``spacecraft.initial_quaternion`` at rest (Algorithm 1;
    ``spacecraft.initial_rate_rad_s`` is not used: the reference starts at rest) and
    computes the feed-forward torque with the full nominal inertia. The result is cached
    on ``case.fingerprint(("simulation", "spacecraft", "guidance"))``.

    Parameters
    ----------
    case : StudyCase
        The study case.

    Returns
    -------
    GuidanceProfile
        The profile, with read-only arrays (shared between callers).

    Raises
    ------
    ValueError
        As :func:`plan_manoeuvres`.

    Examples
    --------
    >>> import aocs
    >>> from aocs.model.guidance import guidance_profile
    >>> p = guidance_profile(aocs.load_case())
    >>> p.q_ref.shape, p.torque_ff.shape
    ((90001, 4), (90000, 3))
    >>> guidance_profile(aocs.load_case()) is p
    True
    """
    manoeuvres = plan_manoeuvres(case)
    n = case.simulation.n_steps
    dt = case.simulation.dt_s
    alpha = _alpha_steps(manoeuvres, n)
    q0 = np.array(case.spacecraft.initial_quaternion, dtype=float)
    q, w = integrate_reference(q0, alpha, dt)
    inertia = np.ascontiguousarray(case.spacecraft.inertia_kg_m2, dtype=float)
    torque = feedforward_torque(w, alpha, inertia)
    sun = np.array(case.guidance.sun_direction_inertial, dtype=float)
    profile = GuidanceProfile(
        dt_s=dt,
        q_ref=_readonly(q),
        omega_ref=_readonly(w),
        alpha_ref=_readonly(alpha),
        torque_ff=_readonly(torque),
        manoeuvres=manoeuvres,
        sun_direction_inertial=_readonly(sun / np.linalg.norm(sun)),
    )
    return profile
