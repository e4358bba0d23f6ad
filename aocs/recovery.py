"""Recovery over one run, with and without it (issue 14).

:func:`aocs.simulation.simulate` with ``recovery=True`` runs the recovered scenario: after
an alarm isolated to the thrusters, the hypothesis bank's diagnosis
(:mod:`aocs.fdi.thruster_faults`) names the thruster, and from the next RCS cycle the RCS
allocates around it (:mod:`aocs.fdi.reconfiguration`), unloads the momentum the fault
added, and the FDI filter predicts with the openings the diagnosed fault makes.

:func:`simulate_with_recovery` puts the two side by side on the same seed: the run as it
is (which alarms and is diagnosed), the same run scored from the recovery on, and the
recovered run, both scored over the observation phases from the switch plus the
controller's settling time on (the settling the thesis' scoring leaves after every slew).
The noise is drawn before the run, so the faulty runs are identical up to the switch: the
recovery acts only on what was measured before it, as it would in flight.
:func:`delivered_impulse` is the fuel measure.

:func:`simulate_friction_sweep` does the same for a wheel friction fault: once the alarm is
isolated to ``rw<i>_friction``, the wheels move along their null space so that the faulty
wheel holds two speeds in turn (:mod:`aocs.fdi.friction_sweep`), which sizes both friction
factors of (3.23), the viscous one out of reach of a passive window.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass

import numpy as np

from aocs._validate import Boolean, InstanceOf, Real, check_parameters
from aocs.core.closed_loop import NullMotion
from aocs.fdi.designs import FDI_CHOICES, fdi_design
from aocs.fdi.friction_sweep import (
    TIME_CONSTANT_S,
    TORQUE_LIMIT_NM,
    FrictionSweep,
    null_vector,
    plan_sweep,
    replanned_targets,
    size_friction,
    sweep_targets,
)
from aocs.fdi.isolation import isolation_log_steps
from aocs.fdi.reconfiguration import (
    RECOVERY_DIAGNOSIS_S,
    RECOVERY_MIN_DIAGNOSIS_S,
    RECOVERY_UNLOAD_S,
    recovered_schedule,
)
from aocs.fdi.thruster_faults import DIAGNOSIS_WINDOW_S, ThrusterDiagnosis
from aocs.fdi.wheel_faults import WheelDiagnosis, wheel_of
from aocs.model.case import StudyCase, load_case
from aocs.model.faults import Fault
from aocs.model.uncertainty import UNCERTAINTY_SOURCES
from aocs.simulation import (
    RunResult,
    _cycle_steps,
    _prepared_run,
    _recovery,
    _Run,
    scenario_for,
)

__all__ = [
    "recovered_schedule",
    "RecoveryResult",
    "simulate_with_recovery",
    "delivered_impulse",
    "FrictionSweepResult",
    "simulate_friction_sweep",
]

_ARCSEC = math.pi / 180.0 / 3600.0
#: The most re-plans of a friction sweep (:func:`aocs.fdi.friction_sweep.replanned_targets`),
#: each a kernel run.
MAX_REPLANS = 8


def delivered_impulse(
    openings: np.ndarray, fault: Fault, case: StudyCase, from_step: int
) -> float:
    """Total valve-open impulse ``Σ_k Σ_i u_i F_i Δt`` the thrusters deliver from a step, N s.

    The fuel measure: the commanded openings through the fault (3.21): a leaking thruster
    opens at least m, a stuck-open one fully, a stuck-closed one not at all; a loss of
    effectiveness burns the commanded time at the full propellant flow.

    Parameters
    ----------
    openings : ndarray, shape (n_steps, N)
        Commanded openings of the run.
    fault : Fault
        The injected fault.
    case : StudyCase
        The study case.
    from_step : int
        First step counted.

    Returns
    -------
    float
        Impulse of the valve-open times, N s.
    """
    dt = case.simulation.dt_s
    u = np.array(openings[from_step:], dtype=float)
    k_f = fault.kernel_values(dt, case.simulation.n_steps)[4] if fault.kind != "none" else None
    if k_f is not None and fault.component is not None:
        active = np.arange(from_step, from_step + u.shape[0]) >= k_f
        i = fault.component - 1
        if fault.kind == "leakage":
            u[active, i] = np.maximum(u[active, i], fault.magnitude)
        elif fault.kind == "stuck_open":
            u[active, i] = 1.0
        elif fault.kind == "stuck_closed":
            u[active, i] = 0.0
    return float(np.sum(u @ np.asarray(case.thrusters.max_thrust_N, dtype=float)) * dt)


@dataclass(frozen=True)
class RecoveryResult:
    """A run with and without recovery, scored from the recovery on.

    Attributes
    ----------
    diagnosis : ThrusterDiagnosis or None
        What the bank found (None: no thruster isolation, or a window too short).
    recovery_step : int or None
        First step of the recovered schedule (None: no recovery).
    without : RunResult
        The run as it is, its pointing scored from ``recovery_step`` plus the
        controller's settling time on.
    recovered : RunResult or None
        The run with the recovered schedule from ``recovery_step``, scored likewise.
    impulse_without_Ns, impulse_with_Ns : float
        Valve-open impulse from ``recovery_step`` on (:func:`delivered_impulse`), N s.
    unloaded_step : int or None
        First step after the unloading of the fault's momentum.

    Both runs are traced every RCS cycle (3 s).
    """

    diagnosis: ThrusterDiagnosis | None
    recovery_step: int | None
    without: RunResult
    recovered: RunResult | None
    impulse_without_Ns: float
    impulse_with_Ns: float
    unloaded_step: int | None = None

    @property
    def pointing_rms_without_arcsec(self) -> float:
        """RMS of the three axes' pointing RMS without recovery, after the switch, arcsec."""
        return float(np.sqrt(np.mean(self.without.pointing_rms_rad**2)) / _ARCSEC)

    def _wheel_speed_after(self, run: RunResult) -> float:
        rows = run.t_s >= (self.unloaded_step or 0) * run.case.simulation.dt_s - 1e-9
        return float(np.abs(run.traces.wheel_speed[rows]).max()) if rows.any() else math.nan

    @property
    def wheel_speed_without_rad_s(self) -> float:
        """Largest true wheel speed after the unloading, without recovery (3-s rows), rad/s."""
        return self._wheel_speed_after(self.without)

    @property
    def wheel_speed_with_rad_s(self) -> float:
        """The same with recovery, rad/s (NaN without a recovery)."""
        return math.nan if self.recovered is None else self._wheel_speed_after(self.recovered)

    @property
    def pointing_rms_with_arcsec(self) -> float:
        """The same with recovery, arcsec (NaN without a recovery)."""
        if self.recovered is None:
            return math.nan
        return float(np.sqrt(np.mean(self.recovered.pointing_rms_rad**2)) / _ARCSEC)


def _checked_run(
    given: dict,
    seed: int | np.random.SeedSequence,
    more: dict | None = None,
    more_constraints: dict | None = None,
) -> tuple[dict, _Run]:
    """The checked arguments of a run with an FDI system and its draws, before any run."""
    checked = check_parameters(
        {**given, **(more or {})},
        {
            "fault": InstanceOf(Fault, "an aocs.Fault"),
            "uncertain": Boolean(),
            "fdi": FDI_CHOICES,
            "case": InstanceOf(StudyCase, "an aocs.StudyCase"),
            **(more_constraints or {}),
        },
    )
    design = fdi_design(checked["fdi"])
    if design is None:
        raise ValueError("fdi must name an FDI system (True or a design name), got False")
    case, fault = checked["case"], checked["fault"]
    fault.validate(case)
    sources = UNCERTAINTY_SOURCES if checked["uncertain"] else ()
    return checked, _prepared_run(case, fault, seed, sources, design, None)


def simulate_with_recovery(
    fault: Fault,
    seed: int | np.random.SeedSequence = 0,
    uncertain: bool = False,
    case: StudyCase | None = None,
    fdi: bool | str = True,
    diagnosis_s: float = RECOVERY_DIAGNOSIS_S,
    unload_s: float = RECOVERY_UNLOAD_S,
) -> RecoveryResult:
    """Run a scenario with a thruster fault, and again with the RCS recovering from it.

    As :func:`aocs.simulation.simulate` with ``recovery=True``: the diagnosis reads the
    window every run keeps after its first alarm until its answer is decisive (at most
    ``diagnosis_s``, :func:`aocs.fdi.reconfiguration.decisive_diagnosis`); at the
    next RCS cycle the schedule switches to :func:`recovered_schedule` of the
    feed-forward torque plus an unloading torque that removes, over ``unload_s``, the
    angular momentum the fault added (the measured total momentum at the switch minus
    the planned one, :func:`aocs.simulation.planned_momentum`), and the filter predicts
    with the diagnosed openings. Both runs are scored from the switch plus the
    controller's settling time on; three kernel runs from the same draws.

    Parameters
    ----------
    fault : Fault
        The injected fault.
    seed : int or numpy.random.SeedSequence, default 0
        The run seed (as :func:`aocs.simulation.simulate`).
    uncertain : bool, default False
        Draw the second campaign's uncertainties.
    case : StudyCase, optional
        The study case; the shipped one when omitted.
    fdi : bool or str, default True
        The FDI design (an FDI system must run: it is what finds the fault).
    diagnosis_s : float, default 300
        The longest part of the kept window the diagnosis reads, s (from
        :data:`aocs.fdi.reconfiguration.RECOVERY_MIN_DIAGNOSIS_S` to
        :data:`aocs.fdi.thruster_faults.DIAGNOSIS_WINDOW_S`).
    unload_s : float, default 120
        Time over which the fault's momentum is unloaded, s.

    Returns
    -------
    RecoveryResult

    Raises
    ------
    ValueError
        Before any run for a bad argument; after the diagnosis when the balance is
        outside the remaining thrusters' envelope.
    """
    case = load_case() if case is None else case
    checked, run = _checked_run(
        {"fault": fault, "uncertain": uncertain, "fdi": fdi, "case": case},
        seed,
        {"diagnosis_s": diagnosis_s, "unload_s": unload_s},
        {
            "diagnosis_s": Real(RECOVERY_MIN_DIAGNOSIS_S, DIAGNOSIS_WINDOW_S),
            "unload_s": Real(0.0, low_open=True),
        },
    )
    fault = checked["fault"]
    scenario = scenario_for(case)
    per_cycle = _cycle_steps(case)
    first = run.result(scenario, per_cycle)
    found = _recovery(run, first, checked["diagnosis_s"], checked["unload_s"])
    n = case.simulation.n_steps
    step = n if found is None else found[0].switch_step
    settle = int(round(case.controller.settling_s / case.simulation.dt_s))
    after = np.arange(n) >= step + settle
    scored = dataclasses.replace(scenario, score_mask=scenario.score_mask & after)
    without = run.result(scored, per_cycle)
    if found is None:
        return RecoveryResult(None, None, without, None, math.nan, math.nan)
    action, recovered_scenario, assumed = found
    recovered_scenario = dataclasses.replace(recovered_scenario, score_mask=scored.score_mask)
    recovered = run.result(recovered_scenario, per_cycle, False, assumed, action)
    return RecoveryResult(
        action.diagnosis,
        step,
        without,
        recovered,
        delivered_impulse(scenario.schedule, fault, case, step),
        delivered_impulse(recovered_scenario.schedule, fault, case, step),
        action.unloaded_step,
    )


def _rms_arcsec(run: RunResult) -> float:
    return float(np.sqrt(np.mean(run.pointing_rms_rad**2)) / _ARCSEC)


@dataclass(frozen=True)
class FrictionSweepResult:
    """A run with a wheel friction fault, without and with the friction sweep.

    Attributes
    ----------
    diagnosis : WheelDiagnosis or None
        The passive sizing of the window after the first alarm
        (:meth:`aocs.simulation.RunResult.wheel_diagnosis`; None: no wheel isolation).
    sweep : FrictionSweep or None
        The sweep and what it found (None: the alarm was not isolated to a wheel's
        friction, nothing swept).
    without : RunResult
        The run as it is (traced every RCS cycle), its pointing scored from the sweep's
        start plus the controller's settling time on.
    swept : RunResult or None
        The run with the sweep (traced every step), scored likewise.
    """

    diagnosis: WheelDiagnosis | None
    sweep: FrictionSweep | None
    without: RunResult
    swept: RunResult | None

    @property
    def pointing_rms_without_arcsec(self) -> float:
        """RMS of the three axes' pointing RMS without the sweep, after its start, arcsec."""
        return _rms_arcsec(self.without)

    @property
    def pointing_rms_with_arcsec(self) -> float:
        """The same with the sweep, arcsec (NaN without a sweep)."""
        return math.nan if self.swept is None else _rms_arcsec(self.swept)

    @property
    def wheel_speed_with_rad_s(self) -> float:
        """Largest true wheel speed of the swept run, rad/s (NaN without a sweep)."""
        return math.nan if self.swept is None else self.swept.max_wheel_speed_rad_s

    @property
    def wheel_command_with_Nm(self) -> float:
        """Largest motor command of the swept run, N m (NaN without a sweep)."""
        return math.nan if self.swept is None else self.swept.max_wheel_command_Nm


def simulate_friction_sweep(
    fault: Fault,
    seed: int | np.random.SeedSequence = 0,
    uncertain: bool = False,
    case: StudyCase | None = None,
    fdi: bool | str = True,
) -> FrictionSweepResult:
    """Run a scenario with a wheel fault, and again with the friction sweep after isolation.

    The run as it is finds and isolates the fault. If it names ``rw<i>_friction``, the
    sweep starts when the isolation is known (the decision log's end, 4.38), from the same
    draws: wheel i is driven along the wheels' null space to a low speed for the first
    half of the rest of the run and to a high one for the second, in its own direction of
    rotation, as far apart as the wheels' room below their limit allows
    (:func:`aocs.fdi.friction_sweep.plan_sweep`), and m_c and m_v are fitted to its
    balance over the sweep (:func:`aocs.fdi.friction_sweep.size_friction`). The wheels'
    own motion changes their room meanwhile: the high speed is set again at the switch
    from the speeds measured there, and a wheel crossing 0.9 of its limit brings the
    targets from there into the room left (:func:`aocs.fdi.friction_sweep.
    replanned_targets`; at most :data:`MAX_REPLANS` changes, each a rerun of the same
    draws). Both runs are scored over the observation phases from the sweep's start
    plus the controller's settling time on: what the sweep costs in pointing. Three to
    eleven kernel runs.

    Parameters
    ----------
    fault : Fault
        The injected fault.
    seed : int or numpy.random.SeedSequence, default 0
        The run seed (as :func:`aocs.simulation.simulate`).
    uncertain : bool, default False
        Draw the second campaign's uncertainties (the true wheel axes then differ from
        the nominal ones, so the null-space motion leaves a small body torque).
    case : StudyCase, optional
        The study case; the shipped one when omitted.
    fdi : bool or str, default True
        The FDI design (an FDI system must run: it is what finds the fault).

    Returns
    -------
    FrictionSweepResult

    Raises
    ------
    ValueError
        Before any run, for a bad argument.

    Examples
    --------
    >>> import aocs
    >>> from aocs.recovery import simulate_friction_sweep
    >>> fault = aocs.Fault("rw_friction", 2, coulomb_magnitude=4, viscous_magnitude=10,
    ...                    t_f_s=1000)
    >>> r = simulate_friction_sweep(fault, seed=1)  # doctest: +SKIP
    >>> round(r.sweep.viscous, 1), round(r.sweep.viscous_sigma, 2)  # doctest: +SKIP
    (10.1, 0.17)
    """
    case = load_case() if case is None else case
    _, run = _checked_run({"fault": fault, "uncertain": uncertain, "fdi": fdi, "case": case}, seed)
    scenario = scenario_for(case)
    per_cycle = _cycle_steps(case)
    first = run.result(scenario, per_cycle)
    n, dt = case.simulation.n_steps, case.simulation.dt_s
    found = wheel_of(first.outcome()["isolated_as"])
    log_start = int(first.fdi.log_start[0])
    start = log_start + isolation_log_steps(dt)
    plan = None
    if found is not None and found[0] == "rw_friction" and log_start >= 0 and start < n:
        wheel = found[1]
        # the measured speeds of the last traced row before the start
        speeds = first.traces.wheel_speed_meas[start // per_cycle]
        null = null_vector(case.wheels.axes)
        plan = plan_sweep(wheel, start, speeds, n, null, case.wheels.speed_limit_rad_s)
    settle = int(round(case.controller.settling_s / dt))
    after = np.arange(n) >= (n if plan is None else start) + settle
    scored = dataclasses.replace(scenario, score_mask=scenario.score_mask & after)
    without = run.result(scored, per_cycle)
    if plan is None:
        return FrictionSweepResult(first.wheel_diagnosis(), None, without, None)

    def swept_run(targets: np.ndarray) -> RunResult:
        motion = NullMotion(
            wheel=plan.wheel - 1,
            vector=null,
            target=targets,
            time_constant=TIME_CONSTANT_S,
            torque_limit=TORQUE_LIMIT_NM,
        )
        return run.result(scored, 1, null_motion=motion)

    targets = sweep_targets(plan, n)
    swept = swept_run(targets)
    # the wheels' own motion changes their room: re-plan on what each run measured
    read_from, replans = plan.start_step, 0
    limit = case.wheels.speed_limit_rad_s
    for _ in range(MAX_REPLANS):
        change = replanned_targets(
            plan, targets, swept.traces.wheel_speed_meas, null, limit, read_from
        )
        if change is None:
            break
        targets, step = change
        if step == plan.switch_step:
            plan = dataclasses.replace(plan, high_speed_rad_s=float(targets[step]))
        else:
            replans += 1
        read_from = step + 1
        swept = swept_run(targets)
    plan = dataclasses.replace(plan, replans=replans)
    w = plan.wheel - 1
    sweep = size_friction(
        plan, swept.traces.wheel_speed_meas[:, w], swept.traces.wheel_cmd[:, w], case
    )
    return FrictionSweepResult(first.wheel_diagnosis(), sweep, without, swept)
