"""Thruster Reaction Control System command algorithm (5.1.3, Figs. 5.2-5.3).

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

Examples
--------
>>> import aocs
>>> from aocs.model.rcs import allocate_on_times, cycle_openings, thrust_matrix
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

import dataclasses
from collections.abc import Callable
from functools import lru_cache

import numpy as np
from numpy.typing import ArrayLike
from scipy.optimize import linprog

from aocs.model.case import Thrusters

__all__ = [
    "thrust_matrix",
    "allocate_on_times",
    "quantise_on_times",
    "cycle_openings",
    "rcs_schedule",
]

#: Fractional on-time counts (in quanta) this close to an integer are taken as integers.
_INTEGER_TOL = 1e-6
#: Resolution, in steps, to which :func:`cycle_openings` resolves an on-time.
_STEP_DECIMALS = 9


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
    >>> from aocs.model.rcs import thrust_matrix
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
    >>> from aocs.model.rcs import quantise_on_times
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
    >>> from aocs.model.rcs import allocate_on_times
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
    >>> from aocs.model.rcs import cycle_openings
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


def rcs_schedule(
    torque_ff_Nm: ArrayLike,
    thrusters: Thrusters,
    dt_s: float,
    *,
    known_wrench: ArrayLike | None = None,
    cycle_on_times: Callable[[np.ndarray, Thrusters], np.ndarray] | None = None,
) -> np.ndarray:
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
    known_wrench : array_like, shape (6,), optional
        Force and torque ``[F ; T]`` another source adds every step (a leaking thruster
        after a recovery, :mod:`aocs.fdi.reconfiguration`): each cycle commands the
        feed-forward minus it, so that the net force and torque are the guidance's.
    cycle_on_times : callable, optional
        ``cycle_on_times(command, cycle_thrusters) -> on_times`` for one cycle's
        ``[F ; T]`` command on the thruster set with ``cycle_s`` set to the cycle's
        length (a recovery's fallbacks beyond the envelope); the openings then follow
        :func:`cycle_openings`. Default: :func:`allocate_on_times`' LP and quantiser on
        integer counts.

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
    >>> from aocs.model.rcs import rcs_schedule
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
    offset = np.zeros(6) if known_wrench is None else np.asarray(known_wrench, dtype=float)
    if offset.shape != (6,) or not np.all(np.isfinite(offset)):
        raise ValueError(f"known_wrench must be 6 finite numbers [F ; T], got {offset!r}")
    for start in range(0, n_steps, steps_per_cycle):
        stop = min(start + steps_per_cycle, n_steps)
        m = stop - start
        cmd = np.concatenate([np.zeros(3), torque[start:stop].mean(axis=0)]) - offset
        if not np.any(cmd):
            continue
        key = (m, cmd.tobytes())
        block = cache.get(key)
        if block is None:
            if cycle_on_times is None:
                counts = _allocate_counts(cmd, a, quantum, m * per_step)
                block = _openings_from_counts(counts, per_step, m)
            else:
                cycle = dataclasses.replace(thrusters, cycle_s=m * float(dt_s))
                block = cycle_openings(cycle_on_times(cmd, cycle), dt_s, m * float(dt_s))
            cache[key] = block
        out[start:stop] = block
    return out
