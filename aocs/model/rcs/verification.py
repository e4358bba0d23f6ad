"""Validation and verification of the RCS command algorithm (App. B.1, Table B.1).

Commands are run through the command algorithm and the equipment model:
:func:`random_commands` draws the random commands of B.1.2-B.1.3; :func:`deliver_cycles`
(command -> on-times -> openings -> equipment model) and :func:`deliver_on_times` (given
on-times -> openings -> equipment model) return :class:`DeliveredCycles`;
:func:`monte_carlo_cycles` is the seeded Monte Carlo test (B.1.3);
:func:`verification_errors` gives the relative errors and the success criterion Υ of each
cycle and :func:`verification_summary` their statistics (Fig. B.6).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import pandas as pd
from numpy.typing import ArrayLike

from aocs.core.thrusters import delivered_force_torque
from aocs.model.case import StudyCase, Thrusters, load_case
from aocs.model.rcs.allocation import allocate_on_times, cycle_openings

__all__ = [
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

_AXES = ("X", "Y", "Z")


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
    >>> from aocs.model.rcs import VV_COMMAND_MAX, VV_COMMAND_MIN, random_commands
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
    >>> from aocs.model.rcs import allocate_on_times, deliver_on_times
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
    >>> from aocs.model.rcs import VV_INDIVIDUAL_COMMAND, deliver_cycles, verification_errors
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
    >>> from aocs.model.rcs import monte_carlo_cycles, verification_summary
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
    >>> from aocs.model.rcs import VV_INDIVIDUAL_COMMAND, deliver_cycles, verification_errors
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
