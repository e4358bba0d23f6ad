"""Thruster Reaction Control System command algorithm (5.1.3, Figs. 5.2-5.3, App. B.1).

The RCS works in 3-s cycles. At the start of each cycle the on-times ``t_i`` of the
twelve thrusters that realise the cycle's mean commanded force ``F_cmd`` and torque
``T_cmd`` are found by the linear programme of minimum total on-time (5.1.3)::

    minimise   sum_i t_i
    subject to sum_i t_i F_i [f_i ; r_i x f_i] = cycle_s [F_cmd ; T_cmd],
               0 <= t_i <= cycle_s,

solved with HiGHS (``scipy.optimize.linprog(method="highs")``). Each column
``F_i [f_i ; r_i x f_i]`` of :func:`thrust_matrix` is the force and torque thruster i
delivers per second of on-time, the same arithmetic as the equipment model
:func:`aocs.core.thrusters.delivered_force_torque` (3.7)-(3.9) with no noise and no fault.

The on-times are then quantised to the 10-ms quantum (:func:`quantise_on_times`) and
turned into valve openings on the 0.1-s simulation grid (:func:`cycle_openings`): a
thruster is fully open for whole steps from the start of the cycle and partially open in
its last step, so that the impulse is exact (Fig. 5.3).

In the closed loop the RCS is fed only the guidance feed-forward torque (force command
zero), which is the same in every run of a scenario; :func:`rcs_schedule` computes the
commanded openings of a whole scenario once.

The envelope of the cycle-mean torques (5.2, Figs. 5.4-5.5) is :func:`torque_envelope`
(pure torque per axis) and :func:`torque_polygons` (exact polygons per body plane).

The validation and verification of App. B.1 (Table B.1) runs commands through the
command algorithm and the equipment model: :func:`random_commands` draws the random
commands of B.1.2-B.1.3; :func:`deliver_cycles` (command -> on-times -> openings ->
equipment model) and :func:`deliver_on_times` (given on-times -> openings -> equipment
model) return :class:`DeliveredCycles`; :func:`monte_carlo_cycles` is the seeded Monte
Carlo test (B.1.3); :func:`verification_errors` gives the relative errors and the success
criterion Υ of each cycle and :func:`verification_summary` their statistics (Fig. B.6).

Examples
--------
>>> import aocs
>>> from aocs.rcs import allocate_on_times, cycle_openings, thrust_matrix
>>> thr = aocs.load_case().thrusters
>>> t = allocate_on_times([0.0, 0.0, 0.0], [0.3, 0.0, 0.0], thr)
>>> bool(t.min() >= 0.0 and t.max() <= thr.cycle_s)
True
>>> mean = thrust_matrix(thr) @ t / thr.cycle_s
>>> bool(abs(mean[3] - 0.3) < 0.01 and abs(mean[4:]).max() < 0.01)
True
>>> u = cycle_openings(t, 0.1, thr.cycle_s)
>>> u.shape
(30, 12)
"""

from __future__ import annotations

import itertools
import math
from dataclasses import dataclass
from functools import lru_cache

import numpy as np
import pandas as pd
from numpy.typing import ArrayLike
from scipy.optimize import linprog
from scipy.spatial import ConvexHull

from aocs.case import StudyCase, Thrusters, load_case
from aocs.core.thrusters import delivered_force_torque

__all__ = [
    "thrust_matrix",
    "allocate_on_times",
    "quantise_on_times",
    "cycle_openings",
    "rcs_schedule",
    "torque_envelope",
    "TORQUE_PLANES",
    "torque_polygons",
    "VV_INDIVIDUAL_COMMAND",
    "VV_COMMAND_MIN",
    "VV_COMMAND_MAX",
    "VV_THRESHOLD_PCT",
    "DeliveredCycles",
    "random_commands",
    "deliver_on_times",
    "deliver_cycles",
    "monte_carlo_cycles",
    "verification_errors",
    "verification_summary",
]

#: Fractional on-time counts (in quanta) this close to an integer are taken as integers.
_INTEGER_TOL = 1e-6
#: Resolution, in steps, to which :func:`cycle_openings` resolves an on-time.
_STEP_DECIMALS = 9
_AXES = ("X", "Y", "Z")

#: The body planes of Fig. 5.5 as (name, horizontal axis, vertical axis, third axis).
TORQUE_PLANES = (("x-y", 0, 1, 2), ("x-z", 0, 2, 1), ("z-y", 2, 1, 0))


def _read_only(values: ArrayLike) -> np.ndarray:
    """A read-only float array (a module constant must not be changed in place)."""
    out = np.array(values, dtype=float)
    out.flags.writeable = False
    return out


#: Command of the individual test of Table B.1 (B.1.1): force u_F = [0, 0, 0] N, torque
#: u_T = [1, 1.1, -0.8] N m, as one (6,) vector (force x, y, z; torque x, y, z).
VV_INDIVIDUAL_COMMAND = _read_only([0.0, 0.0, 0.0, 1.0, 1.1, -0.8])
#: Smallest random command component magnitude u_min of Table B.1 (0.1 N / 0.1 N m).
VV_COMMAND_MIN = 0.1
#: Largest random command component magnitudes (force x, y, z in N; torque x, y, z in
#: N m). The thesis does not give its upper bounds (its Figs. B.4-B.5 show order 1); this
#: box is shaped to the RCS envelope (the thrusters mostly fire along +-Z: the pure-force
#: envelope is about +-1.1-1.5 N in X, Y and +4.7/-4.2 N in Z) and its 64 corners are
#: feasible, hence (the feasible set being convex) every command in it is.
VV_COMMAND_MAX = _read_only([0.3, 0.3, 1.5, 0.75, 0.75, 0.75])
#: Success criterion Υ of Table B.1 (App. B.1.3): relative error below 1 %.
VV_THRESHOLD_PCT = 1.0


def thrust_matrix(thrusters: Thrusters) -> np.ndarray:
    """Force and torque per second of on-time of each thruster (3.7)-(3.9), 5.1.3.

    Parameters
    ----------
    thrusters : Thrusters
        Thruster set (:attr:`aocs.StudyCase.thrusters`).

    Returns
    -------
    ndarray, shape (6, N)
        Column i is ``F_i [f_i ; r_i x f_i]``: rows 0-2 the force (N), rows 3-5 the
        torque about the CoM (N m) of thruster i fully open, nominal directions.

    Examples
    --------
    >>> import aocs
    >>> from aocs.rcs import thrust_matrix
    >>> a = thrust_matrix(aocs.load_case().thrusters)
    >>> a.shape
    (6, 12)
    >>> [round(float(v), 3) for v in a[:, 0]]
    [0.205, 0.0, 1.182, 0.946, -0.308, -0.164]
    """
    f = np.asarray(thrusters.max_thrust_N, dtype=float)
    dirs = np.asarray(thrusters.force_directions, dtype=float)
    arms = np.cross(np.asarray(thrusters.positions_m, dtype=float), dirs)
    return np.vstack([dirs.T * f, arms.T * f])


def _command_vector(force_cmd_N: ArrayLike, torque_cmd_Nm: ArrayLike) -> np.ndarray:
    """Stack the force and torque commands into a finite (6,) vector."""
    force = np.asarray(force_cmd_N, dtype=float)
    torque = np.asarray(torque_cmd_Nm, dtype=float)
    if force.shape != (3,) or torque.shape != (3,):
        raise ValueError(
            f"force and torque commands must have shape (3,), got {force.shape} and {torque.shape}"
        )
    cmd = np.concatenate([force, torque])
    if not np.all(np.isfinite(cmd)):
        raise ValueError("force and torque commands must be finite")
    return cmd


def _solve_lp(a: np.ndarray, impulse: np.ndarray, cycle_s: float) -> np.ndarray:
    """Minimum-total-on-time LP (5.1.3): ``min sum t`` s.t. ``a t = impulse``, ``0<=t<=cycle``.

    Raises ValueError when the LP is infeasible (command outside the RCS envelope).
    """
    n = a.shape[1]
    res = linprog(np.ones(n), A_eq=a, b_eq=impulse, bounds=(0.0, cycle_s), method="highs")
    if res.status == 2:
        mean = impulse / cycle_s
        raise ValueError(
            "RCS command outside the RCS envelope (no on-times 0 <= t_i <= "
            f"{cycle_s:g} s realise it): force {mean[:3].tolist()} N, torque "
            f"{mean[3:].tolist()} N m"
        )
    if res.status != 0:
        raise RuntimeError(f"RCS linear programme failed: {res.message}")
    return np.clip(res.x, 0.0, cycle_s)


@lru_cache(maxsize=16)
def _bit_table(n: int) -> np.ndarray:
    """All 2**n floor(0)/ceil(1) choices for n thrusters, shape (2**n, n)."""
    codes = np.arange(2**n)[:, None]
    table = ((codes >> np.arange(n)) & 1).astype(float)
    table.flags.writeable = False
    return table


def _quantise_counts(
    counts: np.ndarray,
    max_count: int,
    a: np.ndarray | None = None,
    target: np.ndarray | None = None,
) -> np.ndarray:
    """Quantise on-times given in quanta to integer counts in [0, max_count].

    Without ``a``/``target``: nearest integer. With them: floor or ceil per fractional
    count, exhaustively, minimising the larger of the relative force and torque errors
    of ``a @ counts`` vs ``target`` (see :func:`quantise_on_times`).
    """
    x = np.clip(np.asarray(counts, dtype=float), 0.0, float(max_count))
    nearest = np.rint(x)
    if a is None or target is None:
        return nearest.astype(np.int64)
    fractional = np.abs(x - nearest) > _INTEGER_TOL
    base = np.where(fractional, np.floor(x), nearest)
    idx = np.flatnonzero(fractional)
    if idx.size == 0:
        return base.astype(np.int64)
    f_norm = float(np.linalg.norm(target[:3]))
    t_norm = float(np.linalg.norm(target[3:]))
    if f_norm == 0.0 and t_norm == 0.0:
        return nearest.astype(np.int64)
    # A zero part is scaled by the other part's norm (N and N m on the same footing).
    f_scale = f_norm if f_norm > 0.0 else t_norm
    t_scale = t_norm if t_norm > 0.0 else f_norm
    bits = _bit_table(idx.size)  # (2**n, n)
    residual0 = a @ base - target  # (6,)
    residual = residual0[None, :] + bits @ a[:, idx].T  # (2**n, 6)
    e_f = np.linalg.norm(residual[:, :3], axis=1) / f_scale
    e_t = np.linalg.norm(residual[:, 3:], axis=1) / t_scale
    worst = np.maximum(e_f, e_t)
    best = worst.min()
    tie = worst <= best * (1.0 + 1e-9) + 1e-15
    second = np.where(tie, e_f**2 + e_t**2, np.inf)
    choice = int(np.argmin(second))
    out = base.copy()
    out[idx] += bits[choice]
    return out.astype(np.int64)


def _quantum_counts(thrusters: Thrusters, length_s: float) -> tuple[float, int]:
    """Return the quantum and the number of quanta in ``length_s`` (must be whole)."""
    quantum = float(thrusters.on_time_quantum_s)
    if not quantum > 0.0:
        raise ValueError("on_time_quantum_s must be positive")
    n = int(round(length_s / quantum))
    if abs(n * quantum - length_s) > 1e-9 * max(length_s, quantum):
        raise ValueError(
            f"{length_s:g} s is not a whole number of on-time quanta of {quantum:g} s"
        )
    return quantum, n


def quantise_on_times(
    on_times_s: ArrayLike,
    thrusters: Thrusters,
    force_cmd_N: ArrayLike | None = None,
    torque_cmd_Nm: ArrayLike | None = None,
) -> np.ndarray:
    """Quantise on-times to multiples of the on-time quantum within [0, cycle_s] (5.1.3).

    Two quantisers:

    - without a command (``force_cmd_N`` and ``torque_cmd_Nm`` both None): each on-time is
      rounded to the nearest multiple of ``on_time_quantum_s`` independently. That leaves
      a torque error of up to ``F_i |r_i x f_i| (quantum/2) / cycle_s`` per thruster
      (about 3e-3 N m for the study case), too coarse for the 1 % V&V criterion of
      App. B.1 on small commands;
    - with a command (the default of :func:`allocate_on_times`): on-times already on the
      grid (to 1e-6 quantum, e.g. zero or ``cycle_s``) are kept; for each of the other
      ``n`` thrusters the floor or the ceil is chosen, exhaustively over the ``2**n``
      combinations (``n`` <= 6 for a vertex of the LP, at most N = 12), minimising the
      larger of the relative errors ``||dF|| / ||F_cmd||`` and ``||dT|| / ||T_cmd||`` of
      the cycle-mean force and torque (ties broken by the sum of their squares). If one
      of the two commands is zero, its error is scaled by the norm of the other (N and
      N m on the same footing, as in the thesis' u_min = 0.1 N / 0.1 N m). Each on-time
      moves by less than one quantum from the LP solution, so a component error is
      bounded by ``sum_i F_i |(r_i x f_i)_j| quantum / cycle_s``.

    Parameters
    ----------
    on_times_s : array_like, shape (N,)
        On-times from the LP, s (clipped to [0, cycle_s]).
    thrusters : Thrusters
        Thruster set; gives ``on_time_quantum_s`` and ``cycle_s``.
    force_cmd_N : array_like, shape (3,), optional
        Cycle-mean commanded force, N (body axes).
    torque_cmd_Nm : array_like, shape (3,), optional
        Cycle-mean commanded torque, N m (body axes). Give both commands or neither (a
        single one given means the other is zero).

    Returns
    -------
    ndarray, shape (N,)
        Quantised on-times, s: integer multiples of ``on_time_quantum_s`` in
        [0, cycle_s].

    Notes
    -----
    Measured on the App. B.1 Monte Carlo (``tests/test_rcs.py``, 10 000 commands with
    components of magnitude 0.1-0.3 N (X, Y), 0.1-1.5 N (Z), 0.1-0.75 N m), fraction with
    both relative errors < 1 %: nearest rounding 92.1 % (94.8 % without thrust noise),
    floor/ceil 99.2 % (99.97 % without noise), so with the 10-ms quantum the App. B.1
    criterion (>= 99.9 % with noise) is not met. A better integer solution is costly: the
    symmetric thruster set gives a nearly degenerate lattice of reachable impulses, and a
    mixed-integer search over +-5 quanta of all 12 thrusters (0.1-0.3 s more on-time,
    ~0.5 s of MILP per command) still leaves 0.03-0.24 % residuals (floor/ceil:
    0.2-0.5 %). With a 2-ms (1-ms) quantum the floor/ceil quantiser gives 99.97 %
    (99.94 %), limited by the thrust noise.

    Examples
    --------
    >>> import aocs
    >>> from aocs.rcs import quantise_on_times
    >>> thr = aocs.load_case().thrusters
    >>> t = quantise_on_times([2.2449] + [0.0] * 11, thr)
    >>> round(float(t[0]), 2), float(t[1:].max())
    (2.24, 0.0)
    """
    quantum, n_max = _quantum_counts(thrusters, float(thrusters.cycle_s))
    t = np.asarray(on_times_s, dtype=float)
    if t.shape != (thrusters.count,):
        raise ValueError(f"on_times_s must have shape ({thrusters.count},), got {t.shape}")
    if force_cmd_N is None and torque_cmd_Nm is None:
        counts = _quantise_counts(t / quantum, n_max)
    else:
        cmd = _command_vector(
            np.zeros(3) if force_cmd_N is None else force_cmd_N,
            np.zeros(3) if torque_cmd_Nm is None else torque_cmd_Nm,
        )
        # Work in quanta: a (6, N) per quantum, target impulse in quanta.
        a = thrust_matrix(thrusters)
        counts = _quantise_counts(t / quantum, n_max, a, cmd * (thrusters.cycle_s / quantum))
    return counts * quantum


def _allocate_counts(cmd: np.ndarray, a: np.ndarray, quantum: float, n_max: int) -> np.ndarray:
    """LP then floor/ceil quantiser for a cycle of ``n_max`` quanta; integer counts."""
    if not np.any(cmd):
        return np.zeros(a.shape[1], dtype=np.int64)
    length_s = n_max * quantum
    raw = _solve_lp(a, cmd * length_s, length_s)
    return _quantise_counts(raw / quantum, n_max, a, cmd * (length_s / quantum))


def allocate_on_times(
    force_cmd_N: ArrayLike,
    torque_cmd_Nm: ArrayLike,
    thrusters: Thrusters,
    *,
    quantise: bool = True,
) -> np.ndarray:
    """On-times of the thrusters over one RCS cycle (5.1.3, App. B.1).

    Solves the minimum-total-on-time linear programme (HiGHS)
    ``min sum_i t_i`` subject to ``sum_i t_i F_i [f_i ; r_i x f_i] = cycle_s [F ; T]`` and
    ``0 <= t_i <= cycle_s``, then quantises the on-times with the command-aware
    floor/ceil quantiser of :func:`quantise_on_times`.

    Parameters
    ----------
    force_cmd_N : array_like, shape (3,)
        Cycle-mean commanded force, N (body axes).
    torque_cmd_Nm : array_like, shape (3,)
        Cycle-mean commanded torque about the CoM, N m (body axes).
    thrusters : Thrusters
        Thruster set.
    quantise : bool, optional
        If False, return the LP solution before quantisation (for analysis).

    Returns
    -------
    ndarray, shape (N,)
        On-times in [0, cycle_s], s; multiples of ``on_time_quantum_s`` if ``quantise``.
        A zero command gives zero on-times (no LP).

    Raises
    ------
    ValueError
        If the command is outside the RCS envelope (the LP is infeasible), or malformed.

    Examples
    --------
    >>> import aocs
    >>> from aocs.rcs import allocate_on_times
    >>> thr = aocs.load_case().thrusters
    >>> t = allocate_on_times([0.1, -0.2, 0.3], [0.5, -0.4, 0.2], thr)
    >>> t.shape
    (12,)
    >>> allocate_on_times([0, 0, 0], [5.0, 0, 0], thr)  # doctest: +ELLIPSIS
    Traceback (most recent call last):
    ...
    ValueError: RCS command outside the RCS envelope ...
    """
    cmd = _command_vector(force_cmd_N, torque_cmd_Nm)
    cycle_s = float(thrusters.cycle_s)
    quantum, n_max = _quantum_counts(thrusters, cycle_s)
    a = thrust_matrix(thrusters)
    if not quantise:
        return _solve_lp(a, cmd * cycle_s, cycle_s) if np.any(cmd) else np.zeros(a.shape[1])
    return _allocate_counts(cmd, a, quantum, n_max) * quantum


def _openings_from_counts(counts: np.ndarray, per_step: int, n_steps: int) -> np.ndarray:
    """Openings (n_steps, N) from integer on-time counts, ``per_step`` counts a step."""
    k = np.arange(n_steps, dtype=np.int64)[:, None] * per_step
    open_counts = np.clip(np.asarray(counts, dtype=np.int64)[None, :] - k, 0, per_step)
    return open_counts / per_step


def cycle_openings(on_times_s: ArrayLike, dt_s: float, cycle_s: float) -> np.ndarray:
    """Valve openings of one RCS cycle on the simulation grid (5.1.3, Fig. 5.3).

    A thruster with on-time ``t`` is fully open (opening 1) for the first
    ``floor(t / dt)`` steps of the cycle and open ``t / dt - floor(t / dt)`` in the next
    one, so that ``sum_k u_k dt = t`` exactly (the simulated valve may open partially, the
    real one cannot). ``t / dt`` is resolved to 1e-9 of a step, so that e.g.
    ``2.24 / 0.1`` counts as 22.4 steps, not 22.400000000000002.

    Parameters
    ----------
    on_times_s : array_like, shape (N,)
        On-times in [0, cycle_s], s.
    dt_s : float
        Simulation step, s.
    cycle_s : float
        RCS cycle, s; a whole number of steps.

    Returns
    -------
    ndarray, shape (round(cycle_s / dt_s), N)
        Openings in [0, 1], step k of the cycle in row k.

    Examples
    --------
    >>> from aocs.rcs import cycle_openings
    >>> u = cycle_openings([2.24, 0.0, 3.0], 0.1, 3.0)
    >>> u.shape
    (30, 3)
    >>> [float(v) for v in (u[:22, 0].min(), u[22, 0], u[23:, 0].max(), u[:, 2].min())]
    [1.0, 0.4, 0.0, 1.0]
    """
    if not dt_s > 0.0:
        raise ValueError("dt_s must be positive")
    n_steps = int(round(cycle_s / dt_s))
    if n_steps < 1 or abs(n_steps * dt_s - cycle_s) > 1e-9 * cycle_s:
        raise ValueError(f"cycle_s={cycle_s:g} is not a whole number of steps of {dt_s:g} s")
    t = np.asarray(on_times_s, dtype=float)
    if t.ndim != 1:
        raise ValueError("on_times_s must be one-dimensional")
    if np.any(t < 0.0) or np.any(t > cycle_s * (1.0 + 1e-12)) or not np.all(np.isfinite(t)):
        raise ValueError(f"on-times must lie in [0, {cycle_s:g}] s")
    x = np.minimum(np.round(t / dt_s, _STEP_DECIMALS), float(n_steps))
    full = np.floor(x)
    partial = np.round(x - full, _STEP_DECIMALS)
    k = np.arange(n_steps, dtype=float)[:, None]
    return np.where(k < full[None, :], 1.0, np.where(k == full[None, :], partial, 0.0))


def rcs_schedule(torque_ff_Nm: ArrayLike, thrusters: Thrusters, dt_s: float) -> np.ndarray:
    """Commanded valve openings of a whole scenario from the feed-forward torque (5.1.3).

    The sequence is cut into RCS cycles of ``cycle_s / dt_s`` steps from step 0. For each
    cycle the command is the mean feed-forward torque over the cycle's steps, with zero
    force; the on-times come from :func:`allocate_on_times` (LP + quantiser) and the
    openings from the exact-impulse rule of :func:`cycle_openings`. A cycle whose mean
    torque is exactly zero gets zero openings without an LP; identical cycle commands are
    solved once. A last partial cycle of ``m`` steps is a shorter cycle: its command is the
    mean over its ``m`` steps and its on-times lie in ``[0, m dt]``. The arithmetic on
    steps is on integers (on-times as counts of quanta), so there is no floating drift.

    Parameters
    ----------
    torque_ff_Nm : ndarray, shape (n_steps, 3)
        Feed-forward torque at each simulation step, body axes, N m.
    thrusters : Thrusters
        Thruster set; ``dt_s`` must be a whole number of on-time quanta and
        ``cycle_s`` a whole number of steps.
    dt_s : float
        Simulation step, s.

    Returns
    -------
    ndarray, shape (n_steps, N)
        Commanded openings in [0, 1] at each step, to be fed to the thruster fault model
        (3.21) and :func:`aocs.core.thrusters.delivered_force_torque` (3.7)-(3.9).

    Raises
    ------
    ValueError
        If a cycle's mean torque is outside the RCS envelope, or the grids do not fit.

    Examples
    --------
    >>> import numpy as np, aocs
    >>> from aocs.rcs import rcs_schedule
    >>> thr = aocs.load_case().thrusters
    >>> torque = np.zeros((75, 3))
    >>> torque[30:60, 1] = 0.8
    >>> u = rcs_schedule(torque, thr, 0.1)
    >>> u.shape, float(u[:30].max()), float(u[60:].max())
    ((75, 12), 0.0, 0.0)
    """
    torque = np.asarray(torque_ff_Nm, dtype=float)
    if torque.ndim != 2 or torque.shape[1] != 3:
        raise ValueError(f"torque_ff_Nm must have shape (n_steps, 3), got {torque.shape}")
    if not np.all(np.isfinite(torque)):
        raise ValueError("torque_ff_Nm must be finite")
    quantum, per_step = _quantum_counts(thrusters, float(dt_s))
    steps_per_cycle = int(round(thrusters.cycle_s / dt_s))
    if steps_per_cycle < 1 or abs(steps_per_cycle * dt_s - thrusters.cycle_s) > 1e-9 * dt_s:
        raise ValueError(
            f"cycle_s={thrusters.cycle_s:g} is not a whole number of steps of {dt_s:g} s"
        )
    a = thrust_matrix(thrusters)
    n_steps = torque.shape[0]
    out = np.zeros((n_steps, thrusters.count))
    cache: dict[tuple[int, bytes], np.ndarray] = {}
    zero_force = np.zeros(3)
    for start in range(0, n_steps, steps_per_cycle):
        stop = min(start + steps_per_cycle, n_steps)
        m = stop - start
        mean = torque[start:stop].mean(axis=0)
        if not np.any(mean):
            continue
        key = (m, mean.tobytes())
        block = cache.get(key)
        if block is None:
            cmd = np.concatenate([zero_force, mean])
            counts = _allocate_counts(cmd, a, quantum, m * per_step)
            block = _openings_from_counts(counts, per_step, m)
            cache[key] = block
        out[start:stop] = block
    return out


def torque_envelope(thrusters: Thrusters) -> pd.DataFrame:
    """Largest pure torque per body axis the RCS can deliver as a cycle mean (5.1.3).

    For each axis and sign, the LP ``max ±T_j`` subject to zero net force, zero torque on
    the other two axes and ``0 <= t_i <= cycle_s`` (HiGHS); the value is the cycle mean.

    Parameters
    ----------
    thrusters : Thrusters
        Thruster set.

    Returns
    -------
    pandas.DataFrame
        Index ``X, Y, Z`` (name ``axis``); columns ``positive_Nm`` (largest positive
        torque, > 0) and ``negative_Nm`` (most negative torque, < 0), N m.

    Examples
    --------
    >>> import aocs
    >>> from aocs.rcs import torque_envelope
    >>> env = torque_envelope(aocs.load_case().thrusters)
    >>> env.round(2).to_dict("index")  # doctest: +NORMALIZE_WHITESPACE
    {'X': {'positive_Nm': 2.28, 'negative_Nm': -2.52},
     'Y': {'positive_Nm': 2.32, 'negative_Nm': -2.3},
     'Z': {'positive_Nm': 1.62, 'negative_Nm': -1.9}}
    """
    a = thrust_matrix(thrusters)
    cycle = float(thrusters.cycle_s)
    rows = {}
    for j, name in enumerate(_AXES):
        row = 3 + j
        others = [k for k in range(6) if k != row]
        values = []
        for sign in (1.0, -1.0):
            res = linprog(
                -sign * a[row],
                A_eq=a[others],
                b_eq=np.zeros(5),
                bounds=(0.0, cycle),
                method="highs",
            )
            if res.status != 0:
                raise RuntimeError(f"envelope LP failed on axis {name}: {res.message}")
            values.append(float(a[row] @ res.x) / cycle)
        rows[name] = values
    frame = pd.DataFrame.from_dict(rows, orient="index", columns=["positive_Nm", "negative_Nm"])
    frame.index.name = "axis"
    return frame


# ----------------------------------------------------------------------------------------
# The torque envelope per body plane (5.2, Fig. 5.5)
# ----------------------------------------------------------------------------------------


def _zero_force_vertices(a: np.ndarray, tol: float = 1e-12) -> np.ndarray:
    """Vertices (superset) of ``{s in [0,1]^N : A_F s = 0}``, in cycle-mean torque.

    ``a`` is the (6, N) thrust matrix. A vertex of the polytope is a basic feasible
    solution: three basic fractions ``s_B`` (``A_F[:, B]`` non-singular) and every other
    fraction at a bound, 0 or 1, with ``s_B = -A_F[:, B]^-1 A_F[:, N] s_N`` in [0, 1]. All
    ``C(N, 3) 2^(N-3)`` candidates are enumerated (112 640 for N = 12, vectorised).
    """
    a_f, a_t = a[:3], a[3:]
    n = a.shape[1]
    bits = ((np.arange(2 ** (n - 3))[:, None] >> np.arange(n - 3)) & 1).astype(float)
    points = []
    for basis in itertools.combinations(range(n), 3):
        sub = a_f[:, basis]
        if abs(np.linalg.det(sub)) < 1e-12:
            continue
        rest = [i for i in range(n) if i not in basis]
        m = -np.linalg.solve(sub, a_f[:, rest])  # (3, N-3)
        s_b = bits @ m.T  # (2^(N-3), 3)
        ok = np.all((s_b >= -tol) & (s_b <= 1.0 + tol), axis=1)
        s = np.zeros((int(ok.sum()), n))
        s[:, rest] = bits[ok]
        s[:, list(basis)] = np.clip(s_b[ok], 0.0, 1.0)
        points.append(s @ a_t.T)
    return np.unique(np.round(np.vstack(points), 12), axis=0)


def _hull_2d(points: np.ndarray) -> np.ndarray:
    """Counter-clockwise vertices of the convex hull of 2-D points."""
    hull = ConvexHull(points)
    return points[hull.vertices]


def _section(hull: ConvexHull, axis: int) -> np.ndarray:
    """Points where the edges of a 3-D hull cross the plane ``T[axis] = 0``."""
    pts = hull.points
    out = [pts[hull.vertices][np.abs(pts[hull.vertices, axis]) < 1e-12]]
    edges = set()
    for simplex in hull.simplices:
        for i, j in ((0, 1), (1, 2), (0, 2)):
            edges.add((min(simplex[i], simplex[j]), max(simplex[i], simplex[j])))
    e = np.array(sorted(edges))
    p, q = pts[e[:, 0]], pts[e[:, 1]]
    cross = p[:, axis] * q[:, axis] < 0.0
    w = p[cross, axis] / (p[cross, axis] - q[cross, axis])
    out.append(p[cross] + w[:, None] * (q[cross] - p[cross]))
    return np.vstack(out)


def torque_polygons(thrusters: Thrusters) -> dict[str, dict[str, np.ndarray]]:
    """RCS torque envelope per body plane, exact polygons (5.2, Fig. 5.5).

    The cycle-mean torque of the thrusters with on-time fractions ``s_i = t_i / cycle``
    in [0, 1] is ``T = sum_i s_i F_i (r_i x f_i)`` (3.7), (3.9) (the torque rows of
    :func:`thrust_matrix`). Three sets per plane (a, b) with third axis c:

    - ``"zonotope"``: the thrusters alone, any net force, any ``T_c``: the projection of
      the zonotope of the 12 torque columns, the convex hull of the 2^12 corner sums
      projected on the plane;
    - ``"projection"``: as the RCS operates them (the guidance feeds it torque only,
      5.2), with zero net force ``sum_i s_i F_i f_i = 0``, any ``T_c`` ("all axes");
    - ``"section"``: zero net force and ``T_c = 0`` ("isolated" plane); its intersections
      with the axes are the per-axis limits of :func:`torque_envelope` (Fig. 5.4).

    The zero-force polytope is built from its vertices (every basic feasible solution of
    ``A_F s = 0``, ``0 <= s <= 1``), then hulled in 3-D with ``scipy.spatial.ConvexHull``;
    the section is the hull's edges cut by the plane.

    Parameters
    ----------
    thrusters : Thrusters
        Thruster set (:attr:`aocs.StudyCase.thrusters`).

    Returns
    -------
    dict
        ``{plane: {"zonotope" | "projection" | "section": ndarray (k, 2)}}`` with plane
        names of :data:`TORQUE_PLANES` (``"x-y"``, ``"x-z"``, ``"z-y"``), each array the
        counter-clockwise vertices (in the plane's (horizontal, vertical) axes, N m), not
        closed.

    Examples
    --------
    >>> import aocs
    >>> from aocs.rcs import torque_polygons
    >>> poly = torque_polygons(aocs.load_case().thrusters)
    >>> sorted(poly["x-y"])
    ['projection', 'section', 'zonotope']
    >>> bool(poly["x-y"]["zonotope"][:, 0].max() > poly["x-y"]["projection"][:, 0].max())
    True
    """
    a = thrust_matrix(thrusters)
    a_t = a[3:]
    n = a.shape[1]
    corners = ((np.arange(2**n)[:, None] >> np.arange(n)) & 1).astype(float) @ a_t.T
    zero_force = _zero_force_vertices(a)
    hull3 = ConvexHull(zero_force)
    out: dict[str, dict[str, np.ndarray]] = {}
    for name, h, v, c in TORQUE_PLANES:
        section = _section(hull3, c)
        out[name] = {
            "zonotope": _hull_2d(corners[:, [h, v]]),
            "projection": _hull_2d(zero_force[:, [h, v]]),
            "section": _hull_2d(section[:, [h, v]]),
        }
    return out


# ----------------------------------------------------------------------------------------
# Validation and verification (App. B.1, Table B.1)
# ----------------------------------------------------------------------------------------


@dataclass(frozen=True)
class DeliveredCycles:
    """RCS cycles run through the equipment model (3.7)-(3.9), App. B.1.

    Attributes
    ----------
    commands : ndarray, shape (n, 6)
        Cycle-mean commanded force (N, body x, y, z) and torque (N m) of each cycle.
    on_times_s : ndarray, shape (n, N)
        On-times of the thrusters, s (from :func:`deliver_cycles`: LP + quantiser, 5.1.3).
    openings : ndarray, shape (n, m, N)
        Valve openings of the m simulation steps of each cycle (Fig. 5.3).
    noise_N : ndarray, shape (n, m, N)
        Thrust noise η of each thruster at each step, N (zeros when noise free).
    thrust_N : ndarray, shape (n, m, N)
        Delivered force magnitude ``(F_i + η_i) ū_i`` of each thruster at each step (3.8).
    delivered : ndarray, shape (n, 6)
        Cycle-mean delivered force (N) and torque (N m) from the equipment model (3.9).
    max_thrust_N : ndarray, shape (N,)
        Maximum thrusts F_i, N.
    dt_s, cycle_s : float
        Simulation step and RCS cycle, s.
    """

    commands: np.ndarray
    on_times_s: np.ndarray
    openings: np.ndarray
    noise_N: np.ndarray
    thrust_N: np.ndarray
    delivered: np.ndarray
    max_thrust_N: np.ndarray
    dt_s: float
    cycle_s: float

    @property
    def n_cycles(self) -> int:
        """Number of cycles."""
        return int(self.commands.shape[0])

    @property
    def steps_per_cycle(self) -> int:
        """Simulation steps per cycle."""
        return int(self.openings.shape[1])


def _is_count(value: object) -> bool:
    """True for an int (not a bool) >= 1."""
    return not isinstance(value, bool) and isinstance(value, (int, np.integer)) and value >= 1


def random_commands(n: int, rng: np.random.Generator) -> np.ndarray:
    """Random V&V commands of the multiple and Monte Carlo tests (App. B.1.2-B.1.3).

    Each of the six components (force x, y, z, N; torque x, y, z, N m) has a random sign
    and a magnitude uniform in [:data:`VV_COMMAND_MIN`, :data:`VV_COMMAND_MAX`]: at least
    u_min = 0.1 N / 0.1 N m (Table B.1) so that relative errors are defined ("to avoid
    commands too close to zero", App. B.1), and inside the RCS envelope. The magnitudes
    (an (n, 6) draw) come first, then the signs.

    Parameters
    ----------
    n : int
        Number of commands (>= 1).
    rng : numpy.random.Generator
        The seeded generator; the only source of randomness.

    Returns
    -------
    ndarray, shape (n, 6)
        Commands, N and N m.

    Raises
    ------
    ValueError
        If ``n`` is not a positive integer or ``rng`` is not a Generator.

    Examples
    --------
    >>> import numpy as np
    >>> from aocs.rcs import VV_COMMAND_MAX, VV_COMMAND_MIN, random_commands
    >>> u = random_commands(4, np.random.default_rng(1))
    >>> u.shape
    (4, 6)
    >>> bool(np.all((np.abs(u) >= VV_COMMAND_MIN) & (np.abs(u) <= VV_COMMAND_MAX)))
    True
    """
    if not _is_count(n):
        raise ValueError(f"n must be an integer >= 1, got {n!r}")
    if not isinstance(rng, np.random.Generator):
        raise ValueError("rng must be a numpy.random.Generator (seeded)")
    mags = rng.uniform(VV_COMMAND_MIN, VV_COMMAND_MAX, size=(int(n), 6))
    signs = rng.choice([-1.0, 1.0], size=(int(n), 6))
    return mags * signs


def _commands_2d(commands: ArrayLike) -> np.ndarray:
    """Commands as a finite (n, 6) array, n >= 1."""
    cmds = np.atleast_2d(np.asarray(commands, dtype=float))
    if cmds.ndim != 2 or cmds.shape[1] != 6 or cmds.shape[0] < 1:
        raise ValueError(f"commands must have shape (n, 6), got {np.shape(commands)}")
    if not np.all(np.isfinite(cmds)):
        raise ValueError("commands must be finite")
    return cmds


def deliver_on_times(
    commands: ArrayLike,
    on_times_s: ArrayLike,
    thrusters: Thrusters,
    dt_s: float,
    noise_N: ArrayLike | None = None,
) -> DeliveredCycles:
    """Force and torque the equipment model delivers for given on-times (3.7)-(3.9), App. B.1.

    For each cycle: the valve openings of :func:`cycle_openings` (fully open for whole
    steps, partially in the last, Fig. 5.3), then at every simulation step the force and
    torque of :func:`aocs.core.thrusters.delivered_force_torque` (3.7)-(3.9) with the
    thrust noise η of that step (uncorrelated between thrusters, 5.1.3), nominal
    directions, no fault; their means over the cycle are the delivered command. This is
    the equipment side of :func:`deliver_cycles`, for on-times from elsewhere (another
    quantiser, the LP before quantisation).

    Parameters
    ----------
    commands : array_like, shape (n, 6) or (6,)
        Cycle-mean commanded force (N) and torque (N m) of each cycle; carried into the
        result for :func:`verification_errors` (the delivery does not use them).
    on_times_s : array_like, shape (n, N) or (N,)
        On-times of the thrusters in [0, cycle_s], s.
    thrusters : Thrusters
        Thruster set (maximum thrusts, directions, positions, ``cycle_s``).
    dt_s : float
        Simulation step, s; ``cycle_s`` must be a whole number of steps.
    noise_N : array_like, shape (n, m, N) or (m, N), optional
        Thrust noise η of each thruster at each of the m steps, N; noise free when
        omitted.

    Returns
    -------
    DeliveredCycles
        Commands, on-times, openings, noise, per-thruster forces and delivered means.

    Raises
    ------
    ValueError
        If the shapes do not agree or the on-times are outside [0, cycle_s].

    Examples
    --------
    >>> import aocs
    >>> from aocs.rcs import allocate_on_times, deliver_on_times
    >>> case = aocs.load_case()
    >>> cmd = [0.0, 0.0, 0.0, 0.3, 0.0, 0.0]
    >>> t = allocate_on_times(cmd[:3], cmd[3:], case.thrusters, quantise=False)
    >>> d = deliver_on_times(cmd, t, case.thrusters, case.simulation.dt_s)
    >>> [round(float(v), 9) + 0.0 for v in d.delivered[0]]
    [0.0, 0.0, 0.0, 0.3, 0.0, 0.0]
    """
    cmds = _commands_2d(commands)
    n = cmds.shape[0]
    on_times = np.atleast_2d(np.asarray(on_times_s, dtype=float))
    if on_times.shape != (n, thrusters.count):
        raise ValueError(
            f"on_times_s must have shape ({n}, {thrusters.count}) for {n} commands, "
            f"got {np.shape(on_times_s)}"
        )
    cycle = float(thrusters.cycle_s)
    m = int(round(cycle / dt_s))
    if noise_N is None:
        noise = np.zeros((n, m, thrusters.count))
    else:
        noise = np.asarray(noise_N, dtype=float)
        if noise.ndim == 2:
            noise = noise[None]
        if noise.shape != (n, m, thrusters.count):
            raise ValueError(
                f"noise_N must have shape ({n}, {m}, {thrusters.count}), got {np.shape(noise_N)}"
            )
    f_max = np.ascontiguousarray(thrusters.max_thrust_N, dtype=float)
    dirs = np.ascontiguousarray(thrusters.force_directions, dtype=float)
    pos = np.ascontiguousarray(thrusters.positions_m, dtype=float)
    openings = np.zeros((n, m, thrusters.count))
    thrust = np.zeros((n, m, thrusters.count))
    delivered = np.zeros((n, 6))
    for c in range(n):
        openings[c] = cycle_openings(on_times[c], dt_s, cycle)
        for k in range(m):
            force, torque, mags = delivered_force_torque(
                np.ascontiguousarray(openings[c, k]),
                f_max,
                np.ascontiguousarray(noise[c, k]),
                dirs,
                pos,
            )
            delivered[c, :3] += force
            delivered[c, 3:] += torque
            thrust[c, k] = mags
    delivered /= m
    return DeliveredCycles(
        commands=cmds,
        on_times_s=on_times,
        openings=openings,
        noise_N=noise,
        thrust_N=thrust,
        delivered=delivered,
        max_thrust_N=f_max.copy(),
        dt_s=float(dt_s),
        cycle_s=cycle,
    )


def deliver_cycles(
    commands: ArrayLike,
    case: StudyCase | None = None,
    *,
    rng: np.random.Generator | None = None,
) -> DeliveredCycles:
    """Run RCS cycles through the command algorithm and the equipment model (App. B.1).

    For each commanded (force, torque): on-times from :func:`allocate_on_times`
    (minimum-on-time LP and floor/ceil quantiser, 5.1.3), then the openings and the
    delivered force and torque of :func:`deliver_on_times` (Fig. 5.3, (3.7)-(3.9)). The
    individual and multiple tests of App. B.1.1-B.1.2 are one and several such cycles.

    Parameters
    ----------
    commands : array_like, shape (n, 6) or (6,)
        Cycle-mean commanded force (N) and torque (N m) of each cycle.
    case : StudyCase, optional
        The study case (:func:`aocs.load_case` when omitted): thrusters and time step.
    rng : numpy.random.Generator, optional
        Source of the thrust noise η ~ N(0, force_noise_N²) per thruster per step,
        drawn for all cycles at once, shape (n, m, N); noise free when omitted.

    Returns
    -------
    DeliveredCycles
        Commands, on-times, openings, noise, per-thruster forces and delivered means.

    Raises
    ------
    ValueError
        If the commands are malformed or a command lies outside the RCS envelope.

    Examples
    --------
    >>> from aocs.rcs import VV_INDIVIDUAL_COMMAND, deliver_cycles, verification_errors
    >>> cycles = deliver_cycles(VV_INDIVIDUAL_COMMAND)
    >>> cycles.openings.shape
    (1, 30, 12)
    >>> bool(verification_errors(cycles).loc[1, "passed"])
    True
    """
    case = load_case() if case is None else case
    thr = case.thrusters
    dt = float(case.simulation.dt_s)
    cmds = _commands_2d(commands)
    if rng is not None and not isinstance(rng, np.random.Generator):
        raise ValueError("rng must be None or a numpy.random.Generator")
    n = cmds.shape[0]
    m = int(round(thr.cycle_s / dt))
    noise = None if rng is None else rng.normal(0.0, thr.force_noise_N, size=(n, m, thr.count))
    on_times = np.vstack([allocate_on_times(c[:3], c[3:], thr) for c in cmds])
    return deliver_on_times(cmds, on_times, thr, dt, noise)


def monte_carlo_cycles(
    n_runs: int = 50,
    case: StudyCase | None = None,
    *,
    seed: int | np.random.SeedSequence = 2019,
    noise: bool = True,
) -> DeliveredCycles:
    """Random-command RCS cycles of the Monte Carlo test (App. B.1.3, Figs. B.5-B.6).

    One ``numpy.random.default_rng(seed)`` draws the commands (:func:`random_commands`)
    and then, if ``noise``, the thrust noise (:func:`deliver_cycles`).

    Parameters
    ----------
    n_runs : int, optional
        Number of random commands (the thesis ran 10 000 and shows 50).
    case : StudyCase, optional
        The study case (:func:`aocs.load_case` when omitted).
    seed : int or numpy.random.SeedSequence, optional
        Seed of the generator.
    noise : bool, optional
        Include the study case's thrust noise (the thesis' B.1 uses the 5.2 parameters).

    Returns
    -------
    DeliveredCycles
        The runs.

    Raises
    ------
    ValueError
        If ``n_runs`` is not a positive integer or ``seed`` not a non-negative integer.

    Examples
    --------
    >>> from aocs.rcs import monte_carlo_cycles, verification_summary
    >>> cycles = monte_carlo_cycles(5, seed=1)
    >>> cycles.commands.shape, cycles.thrust_N.shape
    ((5, 6), (5, 30, 12))
    >>> summary = verification_summary(cycles)
    >>> bool(summary.loc[("torque", "X"), "max_abs_pct"] < 1.0)
    True
    """
    if not isinstance(seed, np.random.SeedSequence) and (
        isinstance(seed, bool) or not isinstance(seed, (int, np.integer)) or seed < 0
    ):
        raise ValueError(f"seed must be a non-negative integer, got {seed!r}")
    rng = np.random.default_rng(seed)
    commands = random_commands(n_runs, rng)
    return deliver_cycles(commands, case, rng=rng if noise else None)


def verification_errors(cycles: DeliveredCycles) -> pd.DataFrame:
    """Commanded, delivered and relative errors of each cycle (App. B.1, Figs. B.4-B.6).

    Per component j the relative error is ``100 (d_j - u_j) / |u_j|`` %, NaN where the
    command component is zero (the thesis: "not-computable", B.1.1). The success
    criterion of App. B.1.3 (Υ of Table B.1) is applied to the vector errors
    ``100 ||d_F - u_F|| / ||u_F||`` and ``100 ||d_T - u_T|| / ||u_T||``: a cycle passes
    when every defined one is below :data:`VV_THRESHOLD_PCT` (the thesis does not say
    whether per component or per vector; per component, a component near u_min would
    fail on one 10-ms quantum).

    Parameters
    ----------
    cycles : DeliveredCycles
        From :func:`deliver_cycles`, :func:`deliver_on_times` or
        :func:`monte_carlo_cycles`.

    Returns
    -------
    pandas.DataFrame
        Index ``cycle`` (1-based); columns ``cmd_force_x_N`` ... ``cmd_torque_z_Nm``,
        ``del_force_x_N`` ... ``del_torque_z_Nm``, ``rel_err_force_x_pct`` ...
        ``rel_err_torque_z_pct``, ``rel_err_force_pct``, ``rel_err_torque_pct`` and
        ``passed`` (bool).

    Examples
    --------
    >>> from aocs.rcs import VV_INDIVIDUAL_COMMAND, deliver_cycles, verification_errors
    >>> table = verification_errors(deliver_cycles(VV_INDIVIDUAL_COMMAND))
    >>> bool(table.loc[1, "rel_err_torque_pct"] < 1.0), bool(table.loc[1, "passed"])
    (True, True)
    >>> float(table.loc[1, "rel_err_force_pct"])  # zero force command: not computable
    nan
    """
    names = [f"force_{a}_N" for a in "xyz"] + [f"torque_{a}_Nm" for a in "xyz"]
    short = [f"force_{a}" for a in "xyz"] + [f"torque_{a}" for a in "xyz"]
    cmd = cycles.commands
    dlv = cycles.delivered
    data: dict[str, np.ndarray] = {}
    for j, name in enumerate(names):
        data[f"cmd_{name}"] = cmd[:, j]
    for j, name in enumerate(names):
        data[f"del_{name}"] = dlv[:, j]
    with np.errstate(divide="ignore", invalid="ignore"):
        rel = np.where(cmd != 0.0, 100.0 * (dlv - cmd) / np.abs(cmd), np.nan)
        for j, name in enumerate(short):
            data[f"rel_err_{name}_pct"] = rel[:, j]
        for part, sl in (("force", slice(0, 3)), ("torque", slice(3, 6))):
            norm = np.linalg.norm(cmd[:, sl], axis=1)
            err = np.linalg.norm(dlv[:, sl] - cmd[:, sl], axis=1)
            data[f"rel_err_{part}_pct"] = np.where(norm > 0.0, 100.0 * err / norm, np.nan)
    frame = pd.DataFrame(data, index=pd.Index(np.arange(1, cycles.n_cycles + 1), name="cycle"))
    ef = frame["rel_err_force_pct"].to_numpy()
    et = frame["rel_err_torque_pct"].to_numpy()
    frame["passed"] = (np.isnan(ef) | (ef < VV_THRESHOLD_PCT)) & (
        np.isnan(et) | (et < VV_THRESHOLD_PCT)
    )
    return frame


def verification_summary(cycles: DeliveredCycles) -> pd.DataFrame:
    """Mean and maximum relative errors per axis (App. B.1.3, Fig. B.6).

    Parameters
    ----------
    cycles : DeliveredCycles
        From :func:`monte_carlo_cycles` (or :func:`deliver_cycles`).

    Returns
    -------
    pandas.DataFrame
        Index (``quantity`` in ``force``/``torque``, ``axis`` in ``X, Y, Z, norm``);
        columns ``mean_pct`` (mean signed relative error, the bias), ``mean_abs_pct`` and
        ``max_abs_pct`` (mean and maximum of its magnitude), %, over the cycles with a
        non-zero command component; ``norm`` is the vector error of the criterion
        (``rel_err_force_pct`` / ``rel_err_torque_pct`` of :func:`verification_errors`).
        ``frame.attrs["pass_fraction"]`` is the share of cycles meeting the criterion of
        :func:`verification_errors` (the thesis: 99.97 % of 10 000).
    """
    table = verification_errors(cycles)
    rows = {}
    for quantity in ("force", "torque"):
        columns = [f"rel_err_{quantity}_{a}_pct" for a in "xyz"] + [f"rel_err_{quantity}_pct"]
        for axis, col in zip((*_AXES, "norm"), columns, strict=True):
            e = table[col].dropna().to_numpy()
            rows[(quantity, axis)] = (
                (float(e.mean()), float(np.abs(e).mean()), float(np.abs(e).max()))
                if e.size
                else (math.nan, math.nan, math.nan)
            )
    frame = pd.DataFrame.from_dict(
        rows, orient="index", columns=["mean_pct", "mean_abs_pct", "max_abs_pct"]
    )
    frame.index = pd.MultiIndex.from_tuples(frame.index, names=["quantity", "axis"])
    frame.attrs["pass_fraction"] = float(table["passed"].mean())
    return frame
