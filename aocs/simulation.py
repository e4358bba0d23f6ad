"""``aocs.simulate``: one closed-loop run of the study case, and its result.

Examples
--------
>>> import aocs
>>> run = aocs.simulate(seed=1)                                       # doctest: +SKIP
>>> run.pointing_rms_arcsec                                           # doctest: +SKIP
>>> df = run.to_frame()                                               # doctest: +SKIP
>>> leak = aocs.simulate(aocs.Fault("leakage", component=6, magnitude=0.216,
...                                 t_f_s=3071.6), seed=1)            # doctest: +SKIP
"""

from __future__ import annotations

import dataclasses
import math
import time
from dataclasses import dataclass

import numpy as np
import pandas as pd
import scipy.linalg

from aocs._cache import per_case
from aocs._validate import (
    Boolean,
    InstanceOf,
    Integer,
    Subset,
    check_int,
    check_parameters,
)
from aocs.compiled_kernel import run_closed_loop
from aocs.core.closed_loop import (
    ControlLaw,
    FaultInjection,
    FdiModel,
    FdiTuning,
    LoopNoise,
    LoopParams,
    LoopSummary,
    LoopTraces,
    NullMotion,
    PlantTruth,
    Reference,
    calibration_summary,
    empty_summary,
    empty_traces,
)
from aocs.core.dimensions import N_RESIDUALS, N_THRUSTERS, N_WHEELS, RESIDUAL_GROUP_STARTS
from aocs.core.glr import window_length
from aocs.core.quaternion import error_angles_xyz, quats_to_euler_xyz
from aocs.fdi.calibration import (
    Calibration,
    calibration_design,
    default_calibration,
    group_information,
)
from aocs.fdi.designs import FDI_CHOICES, FDI_DESIGNS, FdiDesign, fdi_design
from aocs.fdi.estimator import (
    INERTIA_STATE_NAMES,
    RATE_UNIT_STATE_NAMES,
    STATE_NAMES,
    THRUSTER_ALIGNMENT_STATE_NAMES,
    estimator_model,
)
from aocs.fdi.isolation import (
    RESIDUAL_GROUPS,
    RESIDUAL_NAMES,
    friction_shown,
    isolation_log_steps,
)
from aocs.fdi.outcome import CROSSING_SCALES, first_effect_step, run_outcome
from aocs.fdi.reconfiguration import (
    RECOVERY_DIAGNOSIS_S,
    RECOVERY_UNLOAD_S,
    RecoveryAction,
    RecoveryMeasurements,
    plan_recovery,
)
from aocs.fdi.thruster_faults import (
    DIAGNOSIS_SEGMENT_S,
    DIAGNOSIS_WINDOW_S,
    ThrusterDiagnosis,
    diagnose_segments,
)
from aocs.fdi.wheel_faults import TACHOMETER_WINDOW_S, WheelDiagnosis, diagnose_wheel
from aocs.model.case import StudyCase, load_case
from aocs.model.faults import Fault
from aocs.model.scenario import Scenario, scenario_for
from aocs.model.uncertainty import (
    UNCERTAINTY_SOURCES,
    Uncertainty,
    draw_uncertainty,
    nominal_uncertainty,
)

__all__ = [
    "simulate",
    "RunResult",
    "COLUMNS",
    "MEASUREMENT_NAMES",
    "run_seeds",
    "friction_compensation_limit",
    "RecoveryAction",
    "measured_momentum_rows",
    "planned_momentum",
    "RECOVERY_DIAGNOSIS_S",
    "RECOVERY_UNLOAD_S",
]

_ARCSEC = math.pi / 180.0 / 3600.0


#: The 13 scalar measurements of the filter (4.21): Gibbs attitude errors of both
#: trackers, the rate unit and the tachometers.
MEASUREMENT_NAMES = (
    *(f"str{s}_dg_{a}" for s in (1, 2) for a in "xyz"),
    *(f"rmu_{a}" for a in "xyz"),
    *(f"tacho{i}" for i in range(1, 5)),
)


def _column_docs() -> dict[str, str]:
    cols = {}
    for a in "xyz":
        cols[f"euler_{a}_rad"] = f"true attitude, intrinsic X-Y-Z Euler angle about {a}, rad"
        cols[f"ref_euler_{a}_rad"] = f"reference attitude, Euler angle about {a}, rad"
        cols[f"pointing_error_{a}_rad"] = f"true minus reference, body {a} error angle, rad"
        cols[f"rate_{a}_rad_s"] = f"true body rate about {a}, rad/s"
        cols[f"ref_rate_{a}_rad_s"] = f"reference body rate about {a}, rad/s"
    for s in (1, 2):
        for a in "xyz":
            cols[f"str{s}_euler_{a}_rad"] = f"star tracker {s} measured Euler angle {a}, rad"
    for a in "xyz":
        cols[f"rmu_rate_{a}_rad_s"] = f"rate unit measured rate about {a}, rad/s"
        cols[f"error_meas_{a}_rad"] = f"controller input: STR1 error angle about {a}, rad"
        cols[f"torque_cmd_{a}_Nm"] = f"controller body torque command about {a}, N m"
        cols[f"torque_ff_{a}_Nm"] = f"guidance feed-forward torque about {a} (to RCS), N m"
        cols[f"rcs_torque_{a}_Nm"] = f"delivered thruster torque about {a}, N m"
    for i in range(1, N_WHEELS + 1):
        cols[f"wheel{i}_speed_rad_s"] = f"true speed of wheel {i}, rad/s"
        cols[f"wheel{i}_friction_Nm"] = f"true friction torque of wheel {i}, N m"
        cols[f"tacho{i}_speed_rad_s"] = f"tachometer {i} measured speed, rad/s"
        cols[f"wheel{i}_cmd_Nm"] = f"motor torque command of wheel {i}, N m"
    for i in range(1, N_THRUSTERS + 1):
        cols[f"thruster{i}_command"] = f"commanded opening of thruster {i}, 0..1"
        cols[f"thruster{i}_opening"] = f"delivered (faulty) opening of thruster {i}, 0..1"
        cols[f"thruster{i}_force_N"] = f"delivered force magnitude of thruster {i}, N"
    units = ["rad"] * 3 + ["rad/s"] * 7 + ["N m"] * 4 + ["-"] * 3 + ["rad"] * 27
    names = (
        STATE_NAMES + INERTIA_STATE_NAMES + THRUSTER_ALIGNMENT_STATE_NAMES + RATE_UNIT_STATE_NAMES
    )
    for name, unit in zip(names, units, strict=True):
        cols[f"est_{name}"] = f"filter estimate of {name} after the update, {unit}"
        cols[f"est_{name}_sigma"] = f"filter 1-sigma of {name}, sqrt(P_ii), {unit}"
    for a in "xyz":
        cols[f"est_euler_{a}_rad"] = f"estimated attitude q̂, Euler angle {a}, rad"
    for name, unit in zip(MEASUREMENT_NAMES, ["-"] * 6 + ["rad/s"] * 7, strict=True):
        cols[f"innovation_{name}"] = f"filter innovation z - H x̂⁻ of {name}, {unit}"
        cols[f"innovation_{name}_sigma"] = f"innovation 1-sigma sqrt(S_jj) of {name}, {unit}"
    for name in RESIDUAL_NAMES:
        cols[f"residual_{name}"] = f"residual {name} (4.35), rad, rad/s or N m"
        cols[f"glr_{name}"] = f"GLR statistic of {name} (4.36)"
        cols[f"decision_{name}"] = f"decision of {name} (4.37), 0/1"
    for name in RESIDUAL_NAMES:
        cols[f"cusum_{name}"] = f"two-sided CUSUM statistic of {name}, σ units (issue 15)"
    for group in RESIDUAL_GROUPS:
        cols[f"group_glr_{group}"] = f"multivariate GLR statistic of the {group} residuals"
    return cols


#: Columns of :meth:`RunResult.to_frame`, name -> meaning with unit. Index: ``t_s``.
#: Each row is the state and the measurements at ``t_s`` and the commands, openings and
#: delivered thruster forces held over the step that starts at ``t_s``.
COLUMNS: dict[str, str] = _column_docs()


def _kernel_arrays(params: tuple) -> tuple:
    """The kernel's parameters with every array writable and C-ordered.

    A read-only or non-contiguous array is another numba type: every jitted callee that
    sees both would compile twice on a cold start (issue 13). Copies only where needed.
    """
    return _writable(params, {})


def _writable(params: tuple, copies: dict[int, tuple[np.ndarray, np.ndarray]]) -> tuple:
    """:func:`_kernel_arrays` with one copy of an array that several fields share."""
    fields = {}
    for name, value in params._asdict().items():
        if isinstance(value, np.ndarray):
            seen = copies.get(id(value))
            if seen is None:
                seen = copies[id(value)] = (value, np.require(value, requirements=("C", "W")))
            value = seen[1]
        elif isinstance(value, tuple) and hasattr(value, "_asdict"):
            value = _writable(value, copies)
        fields[name] = value
    return type(params)(**fields)


def _diagnosis_segment_steps(dt_s: float) -> int:
    """Steps per segment of the thruster diagnosis' window."""
    return max(1, round(DIAGNOSIS_SEGMENT_S / dt_s))


def _tachometer_steps(dt_s: float) -> int:
    """Tachometer readings kept either side of the first alarm."""
    return max(1, round(TACHOMETER_WINDOW_S / dt_s))


def run_seeds(seed: int | np.random.SeedSequence) -> tuple[np.random.SeedSequence, ...]:
    """Return the run's independent seed sequences ``(noise, uncertainty)``.

    Parameters
    ----------
    seed : int or numpy.random.SeedSequence
        The run seed (a campaign passes one ``SeedSequence`` per run).

    Returns
    -------
    tuple of numpy.random.SeedSequence
        Children for the noise and for the uncertain parameters; the same seed gives the
        same children, and the argument is not modified.
    """
    if isinstance(seed, np.random.SeedSequence):
        root = seed
    else:
        try:
            root = np.random.SeedSequence(check_int("seed", seed, 0))
        except ValueError as err:
            raise ValueError(f"{err} (or give a numpy.random.SeedSequence)") from None
    key = tuple(root.spawn_key)
    return tuple(
        np.random.SeedSequence(root.entropy, spawn_key=(*key, i), pool_size=root.pool_size)
        for i in range(2)
    )


def _draw_noise(case: StudyCase, rng: np.random.Generator) -> LoopNoise:
    """Pre-draw all per-step noise of a run in a fixed order (3.8, 3.10, 3.14-3.16)."""
    n = case.simulation.n_steps

    def scaled(shape: tuple[int, ...], sigma: float) -> np.ndarray:
        draw = rng.standard_normal(shape)
        draw *= sigma  # in place: the product of a copy, without the copy's memory
        return draw

    sensors = case.sensors
    return LoopNoise(
        thrust=scaled((n, case.thrusters.count), case.thrusters.force_noise_N),
        wheel_torque=scaled((n, 4), case.wheels.torque_noise_Nm),
        star_tracker=scaled((n, sensors.star_tracker_count, 3), sensors.star_tracker_noise_rad),
        rate=scaled((n, 3), sensors.rmu_noise_rad_s),
        tachometer=scaled((n, 4), sensors.tachometer_noise_rad_s),
    )


def friction_compensation_limit(case: StudyCase) -> np.ndarray:
    """Bound of the wheel friction compensation: the worst friction fault (3.23, Table 5.3).

    The on-board software compensates the estimated friction T̂_f (4.1.7), but never by
    more than friction can be: ``|T̂_f,i| ≤ b_c + b_v |ω_i|^p`` with the Coulomb and
    viscous coefficients of (3.11) times the largest fault factors of Table 5.3,
    ``b_c = m_c,max ζ_c`` and ``b_v = m_v,max ζ_v`` (0.045 N m and 2e-4 N m (rad/s)^-0.5
    for the study case, i.e. 0.05 N m at the speed limit, a quarter of the motor torque).

    Parameters
    ----------
    case : StudyCase
        The study case.

    Returns
    -------
    ndarray, shape (2,)
        ``[b_c, b_v]`` in N m and N m (rad/s)^-p.
    """
    w, f = case.wheels, case.faults
    return np.array(
        [
            f.rw_friction_coulomb_magnitude[1] * w.coulomb_friction_Nm,
            f.rw_friction_viscous_magnitude[1] * w.viscous_friction_Nm,
        ]
    )


def _baseline_mask(design: FdiDesign | None) -> np.ndarray:
    """The residuals a design tests against their per-run baseline (issue 12)."""
    mask = np.zeros(len(RESIDUAL_NAMES), dtype=np.bool_)
    for group in () if design is None else design.baseline_groups:
        mask[list(RESIDUAL_GROUPS[group])] = True
    return mask


#: The thesis' loop: no wheel driven along the null space.
_NO_NULL_MOTION = NullMotion(
    wheel=-1, vector=np.zeros(N_WHEELS), target=np.full(1, np.nan), time_constant=1.0,
    torque_limit=0.0,
)  # fmt: skip


def _loop_params(
    case: StudyCase,
    scenario: Scenario,
    fault: Fault,
    unc: Uncertainty,
    cal: Calibration,
    record_covariance: bool = False,
    design: FdiDesign | None = FDI_DESIGNS["thesis"],
    assumed: np.ndarray | None = None,
    null_motion: NullMotion | None = None,
    extra: tuple[Calibration, ...] = (),
) -> LoopParams:
    sim = case.simulation
    # the calibrations the run is decided with, one block of each in turn (FdiTuning)
    cals = (cal, *extra)
    est = estimator_model(case, FDI_DESIGNS["thesis"] if design is None else design)
    effect = first_effect_step(fault, scenario.schedule, sim.dt_s)
    # isolate the fault from its first effect; a run without one logs its first alarm
    isolation_from = 0 if effect is None else int(effect)
    inertia = unc.inertia(case)
    a, b, c, d = scenario.controller.stacked()
    code, index, m1, m2, step = fault.kernel_values(sim.dt_s, sim.n_steps)
    w = case.wheels
    x0 = np.concatenate(
        [
            case.spacecraft.initial_quaternion,
            case.spacecraft.initial_rate_rad_s,
            w.initial_speed_rad_s,
        ]
    )
    friction = np.array([w.coulomb_friction_Nm, w.viscous_friction_Nm, w.viscous_exponent])
    glr_length = window_length(case.fdi.glr_window_s, sim.dt_s)
    arm_step = int(round(case.fdi.arm_after_s / sim.dt_s))
    return LoopParams(
        reference=Reference(
            dt=sim.dt_s,
            n_steps=sim.n_steps,
            schedule=scenario.schedule,
            assumed_openings=scenario.schedule if assumed is None else assumed,
            q_ref=scenario.guidance.q_ref,
            score_mask=scenario.score_mask,
        ),
        truth=PlantTruth(
            x0=x0,
            inertia=inertia,
            inertia_inv=np.linalg.inv(inertia),
            disturbance=np.array(case.spacecraft.disturbance_torque_Nm),
            wheel_axes=unc.wheel_axes(case),
            wheel_inertia=w.inertia_kg_m2,
            friction=friction,
            thrust=np.array(case.thrusters.max_thrust_N),
            thrust_directions=unc.thruster_directions(case),
            thrust_positions=np.array(case.thrusters.positions_m),
            str_misalignment=unc.star_tracker_quaternions(),
            rmu_axis=np.array(unc.rmu_axis),
            rmu_angle=float(unc.rmu_angle_rad),
        ),
        control=ControlLaw(
            ctrl_a=a,
            ctrl_b=b,
            ctrl_c=c,
            ctrl_d=d,
            wheel_allocation=np.linalg.pinv(w.axes),
            torque_limit=w.torque_limit_Nm,
            speed_limit=w.speed_limit_rad_s,
            compensation_limit=friction_compensation_limit(case),
            friction=friction,
        ),
        fdi_model=FdiModel(
            inertia=est.inertia,
            inertia_inv=est.inertia_inv,
            inertia_states=est.design.inertia_states,
            inertia_bound=est.design.inertia_bound,
            rate_unit_states=est.design.rate_unit_states,
            alignment_states=est.design.thruster_alignment_states,
            alignment_torque=est.alignment_torque,
            wheel_axes=est.wheel_axes,
            wheel_inertia=w.inertia_kg_m2,
            disturbance=np.array(case.spacecraft.disturbance_torque_Nm),
            thrust_torque=est.thrust_torque,
            friction=friction,
            q_psd=est.q_psd,
            thruster_error_psd=est.thruster_error_psd,
            thruster_noise=est.design.thruster_error_correlation_s > 0.0,
            r_diag=est.r_diag,
            p0_diag=est.p0_diag,
            gamma=est.gamma,
        ),
        fdi=FdiTuning(
            enabled=design is not None,
            glr_length=glr_length,
            # writable copies: the kernel's callees compile once for writable arrays
            mu=np.concatenate([c.mu for c in cals]),
            sigma=np.concatenate([c.sigma for c in cals]),
            thresholds=np.concatenate([c.thresholds for c in cals]),
            arm_step=arm_step,
            baseline=_baseline_mask(design),
            baseline_steps=0.0 if design is None else design.baseline_time_constant_s / sim.dt_s,
            friction_hold_steps=0 if design is None else round(design.friction_hold_s / sim.dt_s),
            crossing_scales=np.array(CROSSING_SCALES),
            log_steps=isolation_log_steps(sim.dt_s),
            cusum_drift=cal.cusum_drift,
            cusum_thresholds=np.concatenate([c.cusum_thresholds for c in cals]),
            # the CUSUM sees the samples of the first armed GLR window on
            cusum_start_step=max(arm_step - glr_length, 0),
            group_information=scipy.linalg.block_diag(
                *(group_information(c.residual_covariance) for c in cals)
            ),
            group_starts=np.array(
                [N_RESIDUALS * i + s for i in range(len(cals)) for s in RESIDUAL_GROUP_STARTS],
                dtype=np.int64,
            ),
            group_thresholds=np.concatenate([c.group_thresholds for c in cals]),
            diagnosis_segment_steps=_diagnosis_segment_steps(sim.dt_s),
            diagnosis_segments=round(DIAGNOSIS_WINDOW_S / DIAGNOSIS_SEGMENT_S),
        ),
        fault=FaultInjection(
            kind=code,
            index=index,
            m1=m1,
            m2=m2,
            step=step,
            isolation_from_step=isolation_from,
        ),
        null_motion=_NO_NULL_MOTION if null_motion is None else null_motion,
        record_covariance=bool(record_covariance),
    )


@dataclass(frozen=True)
class RunResult:
    """The outcome and, if recorded, the traces of one closed-loop run.

    Attributes
    ----------
    case : StudyCase
        The study case of the run.
    fault : Fault
        The injected fault.
    seed : int or numpy.random.SeedSequence
        The run seed.
    uncertain : bool
        Whether the uncertain parameters were drawn (second campaign).
    uncertainty : Uncertainty
        The true values of the uncertain parameters (zero errors when not uncertain).
    record_every : int
        Trace decimation in steps (0: no traces).
    pointing_rms_rad : ndarray, shape (3,)
        RMS true pointing error per body axis over the observation phases, after
        ``case.controller.settling_s`` from each slew's end, rad.
    max_wheel_speed_rad_s : float
        Largest true wheel speed magnitude of the run, rad/s.
    max_wheel_command_Nm : float
        Largest motor torque command magnitude, N m.
    x_final : ndarray, shape (11,)
        Truth state ``[q, ω, ω_w]`` at the end of the run.
    wall_s : float
        Wall time of the kernel call, s.
    calibration : Calibration
        The GLR means, deviations and thresholds the run used.
    design : FdiDesign or None
        The FDI design of the run (None: no FDI system).
    fdi : LoopSummary
        The FDI figures kept for every run: GLR maxima before and after the fault step,
        first crossing step of each residual, residual moments, attitude estimation
        error (see :mod:`aocs.core.closed_loop`).
    traces : LoopTraces
        Raw recorded signals (see :meth:`to_frame`).
    recovery : RecoveryAction or None
        What the recovery did (``simulate(..., recovery=True)`` after a thruster
        diagnosis); None otherwise.
    other_calibrations : tuple of RunResult
        The same run decided with each of ``simulate``'s ``extra_calibrations``, in their
        order: the figures a run with that calibration gives, to the bit (the detectors
        only observe, so the loop is the same); empty without them.
    """

    case: StudyCase
    fault: Fault
    seed: int | np.random.SeedSequence
    uncertain: bool
    uncertainty: Uncertainty
    record_every: int
    pointing_rms_rad: np.ndarray
    max_wheel_speed_rad_s: float
    max_wheel_command_Nm: float
    x_final: np.ndarray
    wall_s: float
    calibration: Calibration
    design: FdiDesign | None
    fdi: LoopSummary
    traces: LoopTraces
    _scenario: Scenario
    recovery: RecoveryAction | None = None
    other_calibrations: tuple[RunResult, ...] = ()

    @property
    def state_names(self) -> tuple[str, ...]:
        """Names of the filter states of the run's design (14, or 17 with inertia)."""
        return estimator_model(
            self.case, FDI_DESIGNS["thesis"] if self.design is None else self.design
        ).state_names

    def outcome(self, scale: float = 1.0) -> dict:
        """Return the run's performance indices by the thesis' definitions (3.2.2, 5.2).

        Parameters
        ----------
        scale : float, default 1
            Every threshold at ``scale`` × Υ_i: 1, or one of the kept scales
            :data:`aocs.fdi.outcome.CROSSING_SCALES`, whose first crossings and decision
            logs the kernel keeps (issue 12), so the indices are exactly what a run at
            those thresholds gives.

        Returns
        -------
        dict
            See :func:`aocs.fdi.outcome.run_outcome`; isolation uses the first logged decision
            vector after the first alarm that matches a signature of Table 4.1.

        Raises
        ------
        ValueError
            For a scale that is not kept, naming the kept ones.
        """
        if scale == 1.0:
            first, start, log = self.fdi.first_cross, self.fdi.log_start[0], self.fdi.decision_log
            balance = self.fdi.log_balance
        else:
            hits = [j for j, c in enumerate(CROSSING_SCALES) if abs(float(scale) - c) <= 1e-9 * c]
            if not hits or self.fdi.scale_crossings.shape[0] != len(CROSSING_SCALES):
                kept = ", ".join(f"{c:.4g}" for c in CROSSING_SCALES)
                raise ValueError(f"scale must be one of the kept scales ({kept}), got {scale!r}")
            j = hits[0]
            first = self.fdi.scale_crossings[j]
            start, log = self.fdi.scale_log_start[j], self.fdi.scale_decision_log[j]
            balance = self.fdi.scale_log_balance[j]
        shown = None
        if self.design is not None and self.design.momentum_isolation and start >= 0:
            # the log's window: up to its length, or to the run's last step
            steps = min(log.shape[0], self.case.simulation.n_steps - int(start)) - 1
            shown = friction_shown(balance, self.case, steps)
        return run_outcome(
            self.fault,
            self._scenario.schedule,
            self.case.simulation.dt_s,
            first,
            log > 0.5 if start >= 0 else None,
            friction_shown=shown,
        )

    def thruster_diagnosis(self) -> ThrusterDiagnosis | None:
        """Which thruster, which fault and how large, from the window after the first alarm.

        The hypothesis bank of :func:`aocs.fdi.thruster_faults.diagnose_segments` on the
        momentum-balance segments the kernel kept over the
        :data:`aocs.fdi.thruster_faults.DIAGNOSIS_WINDOW_S` after the run's first alarm
        (issue 14); the same as :func:`aocs.fdi.thruster_faults.diagnose_run` on a traced
        run, without the traces.

        Returns
        -------
        ThrusterDiagnosis or None
            None when the run raised no alarm, ran no FDI system, or its window holds
            fewer than two segments (an alarm near the end of the run).
        """
        start, count = (int(v) for v in self.fdi.diagnosis_window)
        if self.design is None or start < 0 or count < 2:
            return None
        steps = _diagnosis_segment_steps(self.case.simulation.dt_s)
        openings = self._scenario.schedule[start : start + count * steps]
        arms = estimator_model(self.case, self.design).thrust_torque
        return diagnose_segments(
            self.fdi.diagnosis_segments[:count], openings, arms, self.case.simulation.dt_s, steps
        )

    def wheel_diagnosis(self) -> WheelDiagnosis | None:
        """How large the wheel fault is, after an alarm isolated to a wheel (issue 14).

        The friction factors from the wheel's own balance over the window after the first
        alarm, or the tachometer scale from the jump of its readings around the alarm
        (:mod:`aocs.fdi.wheel_faults`).

        Returns
        -------
        WheelDiagnosis or None
            None when the run ran no FDI system or was not isolated to a wheel.
        """
        start, count = (int(v) for v in self.fdi.diagnosis_window)
        if self.design is None or start < 0:
            return None
        return diagnose_wheel(
            self.outcome()["isolated_as"],
            self.fdi.wheel_segments[:count],
            self.fdi.tacho_around_alarm,
            self.case,
            DIAGNOSIS_SEGMENT_S,
        )

    @property
    def filter_diverged_s(self) -> float:
        """Time at which the filter diverged (then every residual alarms), s; NaN if never."""
        k = int(self.fdi.filter_diverged[0])
        return k * self.case.simulation.dt_s if k >= 0 else float("nan")

    @property
    def attitude_estimate_rms_rad(self) -> np.ndarray:
        """RMS attitude estimation error per body axis after the filter is armed, rad."""
        e = self.fdi.est_error_sq
        return np.sqrt(e[:3] / max(e[3], 1.0))

    @property
    def first_cross_s(self) -> np.ndarray:
        """First time each residual's decision was 1, s (NaN if never), shape (17,)."""
        steps = self.fdi.first_cross.astype(float)
        steps[steps < 0] = np.nan
        return steps * self.case.simulation.dt_s

    @property
    def scale_crossings_s(self) -> np.ndarray:
        """First armed time each residual's GLR reached ``s Υ_i``, s (NaN if never).

        Shape ``(len(CROSSING_SCALES), 17)``, one row per scale of
        :data:`aocs.fdi.outcome.CROSSING_SCALES`; the row of scale 1 is
        :attr:`first_cross_s`.
        """
        return self._steps_to_s(self.fdi.scale_crossings)

    @property
    def cusum_crossings_s(self) -> np.ndarray:
        """First armed time each residual's CUSUM reached ``s h_i``, s (NaN if never).

        Shape ``(len(CROSSING_SCALES), 17)``, like :attr:`scale_crossings_s` (issue 15).
        """
        return self._steps_to_s(self.fdi.cusum_scale_crossings)

    @property
    def group_glr_crossings_s(self) -> np.ndarray:
        """First armed time each group GLR reached ``s`` times its threshold, s (or NaN).

        Shape ``(len(CROSSING_SCALES), 4)``, groups in the order of
        :data:`aocs.fdi.isolation.RESIDUAL_GROUPS` (issue 15).
        """
        return self._steps_to_s(self.fdi.group_glr_scale_crossings)

    def _steps_to_s(self, steps: np.ndarray) -> np.ndarray:
        t = steps.astype(float)
        t[t < 0] = np.nan
        return t * self.case.simulation.dt_s

    @property
    def residual_mean(self) -> np.ndarray:
        """Mean of each residual after arming, shape (17,)."""
        n, s1, _ = self.fdi.residual_moments
        return s1 / np.maximum(n, 1.0)

    @property
    def residual_std(self) -> np.ndarray:
        """Standard deviation of each residual after arming, shape (17,)."""
        n, s1, s2 = self.fdi.residual_moments
        n = np.maximum(n, 1.0)
        return np.sqrt(np.maximum(s2 / n - (s1 / n) ** 2, 0.0))

    @property
    def pointing_rms_arcsec(self) -> np.ndarray:
        """:attr:`pointing_rms_rad` in arcsec."""
        return self.pointing_rms_rad / _ARCSEC

    @property
    def t_s(self) -> np.ndarray:
        """Times of the recorded rows, s."""
        m = self.traces.q.shape[0]
        return np.arange(m) * self.record_every * self.case.simulation.dt_s

    def summary(self) -> dict[str, float | str]:
        """Return the run's headline figures as a flat dict.

        Returns
        -------
        dict
            Fault kind, pointing RMS per axis (arcsec), largest wheel speed and command.
        """
        out: dict[str, float | str] = {"fault": self.fault.kind}
        for a, v in zip("xyz", self.pointing_rms_arcsec, strict=True):
            out[f"pointing_rms_{a}_arcsec"] = float(v)
        out["max_wheel_speed_rad_s"] = self.max_wheel_speed_rad_s
        out["max_wheel_command_Nm"] = self.max_wheel_command_Nm
        out["kernel_wall_s"] = self.wall_s
        return out

    def to_frame(self) -> pd.DataFrame:
        """Return the recorded signals as a time-indexed DataFrame.

        Returns
        -------
        pandas.DataFrame
            Index ``t_s``; the columns of :data:`COLUMNS`, whose values describe them.

        Raises
        ------
        ValueError
            If the run was made with ``record_every=0``.
        """
        if self.record_every <= 0:
            raise ValueError("this run recorded no traces; simulate with record_every >= 1")
        tr = self.traces
        rows = np.arange(tr.q.shape[0]) * self.record_every
        g = self._scenario.guidance
        q_ref = g.q_ref[rows]
        cols: dict[str, np.ndarray] = {}
        blocks = {
            "euler_{a}_rad": quats_to_euler_xyz(tr.q),
            "ref_euler_{a}_rad": quats_to_euler_xyz(np.ascontiguousarray(q_ref)),
            "pointing_error_{a}_rad": error_angles_xyz(tr.q, np.ascontiguousarray(q_ref)),
            "rate_{a}_rad_s": tr.rate,
            "ref_rate_{a}_rad_s": g.omega_ref[rows],
            "str1_euler_{a}_rad": quats_to_euler_xyz(np.ascontiguousarray(tr.q_str[:, 0])),
            "str2_euler_{a}_rad": quats_to_euler_xyz(np.ascontiguousarray(tr.q_str[:, 1])),
            "rmu_rate_{a}_rad_s": tr.rate_meas,
            "error_meas_{a}_rad": tr.error_meas,
            "torque_cmd_{a}_Nm": tr.torque_cmd,
            "torque_ff_{a}_Nm": g.torque_ff[rows],
            "rcs_torque_{a}_Nm": tr.rcs_torque,
        }
        for pattern, arr in blocks.items():
            for j, a in enumerate("xyz"):
                cols[pattern.format(a=a)] = arr[:, j]
        per_wheel = {
            "wheel{i}_speed_rad_s": tr.wheel_speed,
            "wheel{i}_friction_Nm": tr.friction,
            "tacho{i}_speed_rad_s": tr.wheel_speed_meas,
            "wheel{i}_cmd_Nm": tr.wheel_cmd,
        }
        for pattern, arr in per_wheel.items():
            for i in range(4):
                cols[pattern.format(i=i + 1)] = arr[:, i]
        sched = self._scenario.schedule[rows]
        for i in range(self.case.thrusters.count):
            cols[f"thruster{i + 1}_command"] = sched[:, i]
            cols[f"thruster{i + 1}_opening"] = tr.thrust_opening[:, i]
            cols[f"thruster{i + 1}_force_N"] = tr.thrust_force[:, i]
        for j, name in enumerate(self.state_names):
            cols[f"est_{name}"] = tr.estimate[:, j]
            cols[f"est_{name}_sigma"] = tr.sigma[:, j]
        e_hat = quats_to_euler_xyz(tr.q_hat)
        for j, a in enumerate("xyz"):
            cols[f"est_euler_{a}_rad"] = e_hat[:, j]
        for j, name in enumerate(MEASUREMENT_NAMES):
            cols[f"innovation_{name}"] = tr.innovation[:, j]
            cols[f"innovation_{name}_sigma"] = tr.innovation_sigma[:, j]
        for j, name in enumerate(RESIDUAL_NAMES):
            cols[f"residual_{name}"] = tr.residual[:, j]
            cols[f"glr_{name}"] = tr.glr[:, j]
            cols[f"decision_{name}"] = tr.decision[:, j]
            cols[f"cusum_{name}"] = tr.cusum[:, j]
        for j, group in enumerate(RESIDUAL_GROUPS):
            cols[f"group_glr_{group}"] = tr.group_glr[:, j]
        df = pd.DataFrame(cols, index=pd.Index(self.t_s, name="t_s"))
        return df[[c for c in COLUMNS if c in df.columns]]


#: The declared domains of :func:`simulate`'s arguments (:func:`aocs._validate.check_parameters`).
SIMULATE_PARAMETERS = {
    "case": InstanceOf(StudyCase, "an aocs.StudyCase"),
    "fault": InstanceOf(Fault, "an aocs.Fault"),
    "uncertain": [Boolean(), Subset(UNCERTAINTY_SOURCES, everything="all")],
    "record_every": Integer(0),
    "record_covariance": Boolean(),
    "fdi": FDI_CHOICES,
    "calibration": [None, InstanceOf(Calibration, "an aocs.fdi.calibration.Calibration")],
    "recovery": Boolean(),
}


def simulate(
    fault: Fault | None = None,
    seed: int | np.random.SeedSequence = 0,
    uncertain: bool | str | tuple[str, ...] = False,
    case: StudyCase | None = None,
    record_every: int = 1,
    calibration: Calibration | None = None,
    record_covariance: bool = False,
    fdi: bool | str = True,
    recovery: bool = False,
    extra_calibrations: tuple[Calibration, ...] | list[Calibration] = (),
) -> RunResult:
    """Run the 9000-s closed-loop scenario once (3.1, 5.1).

    Parameters
    ----------
    fault : Fault, optional
        The fault to inject; fault free when omitted.
    seed : int or numpy.random.SeedSequence, default 0
        Seed of the run's noise (and of its uncertain parameters when ``uncertain``).
        The same seed gives a bit-identical run.
    uncertain : bool, str or tuple of str, default False
        Draw the inertia and misalignments of the second campaign (3.1.5). Names of
        :data:`aocs.model.uncertainty.UNCERTAINTY_SOURCES` (a tuple, or one
        comma-separated string; ``"all"`` is ``True``) draw the same values from the
        seed but apply only those sources, every other error zero: the attribution of an
        effect to each source on the same seeds.
    case : StudyCase, optional
        The study case; the shipped one when omitted.
    record_every : int, default 1
        Keep traces every this many 0.1-s steps (1: all 90 000); 0 keeps none, which is
        what a campaign wants.
    calibration : Calibration, optional
        GLR means, deviations and thresholds; the shipped default of the case when
        omitted (:func:`aocs.fdi.calibration.default_calibration`).
    record_covariance : bool, default False
        Also keep the full filter covariance with the traces (``traces.covariance``,
        shape (m, 14, 14)); for consistency checks such as the NEES.
    fdi : bool or str, default True
        The FDI system in the loop: a design of :data:`aocs.fdi.designs.FDI_DESIGNS`
        (``"thesis"``, chapter 4, is what ``True`` means; ``"robust"`` the design of
        issue 12). ``False`` runs none: the wheel friction compensation uses the friction
        model at the measured speed, and the estimates, residuals and decisions are not
        computed (dynamics and control only).
    recovery : bool, default False
        The R of FDIR (issue 14): after an alarm isolated to the thrusters, the
        hypothesis bank reads the window after it until its diagnosis is decisive
        (:func:`aocs.fdi.reconfiguration.decisive_diagnosis`: seconds for a stuck-open
        thruster, minutes for a small leak), and from the next RCS cycle the RCS
        allocates around the named thruster
        (:func:`aocs.fdi.reconfiguration.recovered_schedule`), removes the body's rate
        error and unloads the momentum the fault gave the wheels, and the filter
        predicts with the openings the diagnosed fault makes
        (:func:`~aocs.fdi.reconfiguration.assumed_openings`); a leak's or a loss of
        effectiveness' magnitude is refitted once at the window's end
        (:func:`~aocs.fdi.reconfiguration.plan_recovery`, the rule). The run up to the
        switch is the run without recovery (the noise is drawn before it); ``.recovery``
        says what was done (None: no thruster diagnosis, nothing changed). Off by
        default, so the thesis' results stay as they are. Needs an FDI system.
    extra_calibrations : sequence of Calibration, default ()
        Further calibrations of the same FDI design to decide the same run with
        (``.other_calibrations``): the detectors only observe, so one run gives what a run
        with each would, at a fraction of a run's cost each (e.g. the thresholds of
        uncertain runs beside the nominal ones, on the same runs). Their CUSUM drift must
        be the calibration's. Only without traces (``record_every=0``: the traces hold
        one calibration's statistics) and without a recovery.

    Returns
    -------
    RunResult
        Outcome figures and traces (``.to_frame()``).

    Raises
    ------
    ValueError
        Before any computation, naming the argument and what it allows: a fault the case
        rejects (:meth:`aocs.model.faults.Fault.validate`, e.g. a ``t_f_s`` at or after the end
        of the run), a seed that is not an int >= 0 or a SeedSequence, a
        ``record_every`` that is not an int >= 0, a switch that is not True or False, an
        ``fdi`` that is no design name, a case or calibration of the wrong type, a
        calibration made for another FDI design, a recovery without an FDI system; after
        the diagnosis, a recovery the remaining thrusters cannot balance. Numpy integers
        and ``np.bool_`` are accepted where an int or a bool is meant.

    Examples
    --------
    >>> import aocs
    >>> run = aocs.simulate(seed=3, record_every=10)                   # doctest: +SKIP
    >>> run.to_frame().shape                                           # doctest: +SKIP
    (9000, 124)
    """
    case = load_case() if case is None else case
    fault = Fault() if fault is None else fault
    checked = check_parameters(
        {
            "case": case,
            "fault": fault,
            "uncertain": uncertain,
            "record_every": record_every,
            "record_covariance": record_covariance,
            "fdi": fdi,
            "calibration": calibration,
            "recovery": recovery,
        },
        SIMULATE_PARAMETERS,
    )
    uncertain, record_every = checked["uncertain"], checked["record_every"]
    sources = UNCERTAINTY_SOURCES if uncertain is True else uncertain or ()
    record_covariance = checked["record_covariance"]
    design = fdi_design(checked["fdi"])
    if checked["recovery"] and design is None:
        raise ValueError(
            "recovery=True needs an FDI system to find the fault: give fdi=True or a "
            "design name, not False"
        )
    extra = tuple(extra_calibrations) if isinstance(extra_calibrations, (tuple, list)) else None
    if extra is None or not all(isinstance(c, Calibration) for c in extra):
        raise ValueError(
            "extra_calibrations must be a tuple or list of aocs.fdi.calibration.Calibration, "
            f"got {extra_calibrations!r}"
        )
    if extra and (design is None or record_every != 0 or checked["recovery"]):
        raise ValueError(
            "extra_calibrations needs an FDI system, record_every=0 and recovery=False "
            f"(got fdi={checked['fdi']!r}, record_every={record_every}, "
            f"recovery={checked['recovery']})"
        )
    # the fault time is checked here, where the case gives the end of the run
    fault.validate(case)
    run = _prepared_run(case, fault, seed, sources, design, calibration, extra)
    scenario = scenario_for(case)
    if not checked["recovery"]:
        return run.result(scenario, int(record_every), record_covariance)
    first = run.result(scenario, _cycle_steps(case))
    recovered = _recovery(run, first, RECOVERY_DIAGNOSIS_S, RECOVERY_UNLOAD_S)
    if recovered is None:
        return run.result(scenario, int(record_every), record_covariance)
    action, scenario, assumed = recovered
    return run.result(scenario, int(record_every), record_covariance, assumed, action)


@dataclass(frozen=True)
class _Run:
    """One run's draws, calibration and design: kernel calls on any scenario of it."""

    case: StudyCase
    fault: Fault
    seed: int | np.random.SeedSequence
    uncertain: bool
    unc: Uncertainty
    noise: LoopNoise
    cal: Calibration
    design: FdiDesign | None
    extra: tuple[Calibration, ...] = ()

    def result(
        self,
        scenario: Scenario,
        record_every: int,
        record_covariance: bool = False,
        assumed: np.ndarray | None = None,
        recovery: RecoveryAction | None = None,
        null_motion: NullMotion | None = None,
    ) -> RunResult:
        """The kernel run of ``scenario`` (its schedule and scoring) from the same draws."""
        case = self.case
        params = _kernel_arrays(
            _loop_params(
                case, scenario, self.fault, self.unc, self.cal, record_covariance, self.design,
                assumed, null_motion, self.extra,
            )
        )  # fmt: skip
        n = case.simulation.n_steps
        rows = 0 if record_every == 0 else -(-n // record_every)
        summary = empty_summary(
            params.fdi.log_steps,
            len(CROSSING_SCALES),
            params.fdi.diagnosis_segments,
            2 * _tachometer_steps(case.simulation.dt_s),
            1 + len(self.extra),
        )
        n_states = params.fdi_model.p0_diag.shape[0]
        traces = empty_traces(rows, rows if record_covariance else 0, n_states)
        t0 = time.perf_counter()
        x_final = run_closed_loop(params, self.noise, int(record_every), summary, traces)
        wall = time.perf_counter() - t0
        if not np.all(np.isfinite(x_final)):
            # the kernels divide as numpy does (error_model="numpy"): a truth state gone
            # non-finite fails the run here, as a raised division error did before
            raise FloatingPointError(
                f"the truth state became non-finite in the run of {self.fault} (seed "
                f"{self.seed}): {x_final}"
            )
        pointing_sq, extremes = summary.pointing_sq, summary.extremes
        count = max(pointing_sq[3], 1.0)
        n_cal = 1 + len(self.extra)
        result = RunResult(
            case=case,
            fault=self.fault,
            seed=self.seed,
            uncertain=bool(self.uncertain),
            uncertainty=self.unc,
            record_every=int(record_every),
            pointing_rms_rad=np.sqrt(pointing_sq[:3] / count),
            max_wheel_speed_rad_s=float(extremes[0]),
            max_wheel_command_Nm=float(extremes[1]),
            x_final=x_final,
            wall_s=wall,
            calibration=self.cal,
            design=self.design,
            fdi=calibration_summary(summary, 0, n_cal) if n_cal > 1 else summary,
            traces=traces,
            _scenario=scenario,
            recovery=recovery,
        )
        if not self.extra:
            return result
        others = tuple(
            dataclasses.replace(
                result, calibration=cal, fdi=calibration_summary(summary, i, n_cal)
            )
            for i, cal in enumerate(self.extra, start=1)
        )
        return dataclasses.replace(result, other_calibrations=others)


def _prepared_run(
    case: StudyCase,
    fault: Fault,
    seed: int | np.random.SeedSequence,
    sources: tuple[str, ...],
    design: FdiDesign | None,
    calibration: Calibration | None,
    extra_calibrations: tuple[Calibration, ...] = (),
) -> _Run:
    """A run's draws and calibration from checked arguments (``sources``: () certain).

    Raises
    ------
    ValueError
        For a calibration made for another FDI design, or extra calibrations whose CUSUM
        drift differs from the calibration's.
    """
    noise_seed, unc_seed = run_seeds(seed)
    cal = (
        default_calibration(case, fdi=design.name if design else True)
        if calibration is None
        else calibration
    )
    for given in (cal, *extra_calibrations):
        if design is not None and calibration_design(given) != design.name:
            raise ValueError(
                f"the calibration was made for the FDI design {calibration_design(given)!r}, "
                f"not {design.name!r}: give fdi={calibration_design(given)!r} or a calibration "
                f"of {design.name!r} (aocs calibrate --fdi {design.name})"
            )
        if given.cusum_drift != cal.cusum_drift:
            # the kernel runs one CUSUM drift for all the calibrations of a run
            raise ValueError(
                f"extra_calibrations must have the calibration's CUSUM drift {cal.cusum_drift}, "
                f"got {given.cusum_drift}"
            )
    unc = (
        draw_uncertainty(case, np.random.default_rng(unc_seed)).restricted_to(tuple(sources))
        if sources
        else nominal_uncertainty(case)
    )
    noise = _draw_noise(case, np.random.default_rng(noise_seed))
    return _Run(
        case, fault, seed, bool(sources), unc, noise, cal, design, tuple(extra_calibrations)
    )


def _cycle_steps(case: StudyCase) -> int:
    """Steps per RCS cycle."""
    return int(round(case.thrusters.cycle_s / case.simulation.dt_s))


def measured_momentum_rows(run: RunResult) -> np.ndarray:
    """Measured total angular momentum ``J ω + J_w M ω_w`` of a traced run's rows (3.17).

    From the rate unit and the tachometers with the nominal inertia and wheel axes: what
    the flight software knows.

    Parameters
    ----------
    run : RunResult
        A run with traces (``record_every > 0``).

    Returns
    -------
    ndarray, shape (m, 3)
        Body-frame momentum of each recorded row, N m s.
    """
    model = estimator_model(run.case, FDI_DESIGNS["thesis"])
    tr = run.traces
    return tr.rate_meas @ model.inertia.T + model.wheel_inertia * tr.wheel_speed_meas @ (
        model.wheel_axes.T
    )


def _momentum_errors(run: RunResult) -> tuple[np.ndarray, np.ndarray]:
    """Total and body momentum errors of a traced FDI run's rows, N m s (3.17).

    ``J ω̂ + J_w M ω_m`` minus :func:`planned_momentum`, and ``J (ω̂ - ω_ref)``, with the
    filter's rate ω̂ rather than the rate unit's single noisy reading.
    """
    model = estimator_model(run.case, FDI_DESIGNS["thesis"])
    tr = run.traces
    rows = np.arange(tr.estimate.shape[0]) * run.record_every
    rate = tr.estimate[:, 3:6]
    total = rate @ model.inertia.T + model.wheel_inertia * tr.wheel_speed_meas @ (
        model.wheel_axes.T
    )
    body = (rate - run._scenario.guidance.omega_ref[rows]) @ model.inertia.T
    return total - planned_momentum(run.case), body


@per_case(None, maxsize=4)
def planned_momentum(case: StudyCase) -> np.ndarray:
    """The total angular momentum the plan expects at each RCS cycle's start (3.17).

    The scenario's fault-free run without noise, uncertainty or FDI system: what the
    guidance and the RCS schedule make of the nominal spacecraft.

    Parameters
    ----------
    case : StudyCase
        The study case.

    Returns
    -------
    ndarray, shape (ceil(n_steps / cycle), 3)
        Momentum at the start of each RCS cycle, N m s (read-only).
    """
    n = case.simulation.n_steps
    quiet = LoopNoise(
        thrust=np.zeros((n, case.thrusters.count)),
        wheel_torque=np.zeros((n, N_WHEELS)),
        star_tracker=np.zeros((n, case.sensors.star_tracker_count, 3)),
        rate=np.zeros((n, 3)),
        tachometer=np.zeros((n, N_WHEELS)),
    )
    plan = _Run(
        case, Fault(), 0, False, nominal_uncertainty(case), quiet, default_calibration(case), None
    ).result(scenario_for(case), _cycle_steps(case))
    rows = measured_momentum_rows(plan)
    rows.flags.writeable = False
    return rows


def _measured(result: RunResult) -> RecoveryMeasurements:
    """What a run traced once a cycle measured that a recovery may act on."""
    start, count = (int(v) for v in result.fdi.diagnosis_window)
    total, body = _momentum_errors(result)
    return RecoveryMeasurements(
        isolated_as=result.outcome()["isolated_as"],
        window_start=start,
        diagnosis_segments=result.fdi.diagnosis_segments[: max(count, 0)],
        momentum_excess_Nms=total,
        body_momentum_error_Nms=body,
        attitude_error_rad=result.traces.error_meas,
        wheel_speed_rad_s=result.traces.wheel_speed_meas,
    )


def _recovery(
    run: _Run, first: RunResult, diagnosis_s: float, unload_s: float
) -> tuple[RecoveryAction, Scenario, np.ndarray] | None:
    """The recovered scenario of a run traced once a cycle, or None if nothing to recover.

    The rule is :func:`aocs.fdi.reconfiguration.plan_recovery`'s; it acts only on what
    the runs it asks for measured before each switch, each a kernel run of the same
    draws with the schedule and assumed openings it gives.
    """
    if first.design is None:
        return None
    start = int(first.fdi.diagnosis_window[0])
    if start < 0 or first.outcome()["isolated_as"] != "thrusters":
        return None  # nothing to recover: spare the planned run
    scenario = first._scenario

    def rerun(schedule: np.ndarray, assumed: np.ndarray) -> RecoveryMeasurements:
        changed = dataclasses.replace(scenario, schedule=schedule)
        return _measured(run.result(changed, first.record_every, False, assumed))

    planned = plan_recovery(
        _measured(first),
        scenario.schedule,
        scenario.guidance.torque_ff,
        estimator_model(first.case, first.design).thrust_torque,
        first.case,
        rerun,
        diagnosis_s,
        unload_s,
    )
    if planned is None:
        return None
    action, schedule, assumed = planned
    return action, dataclasses.replace(scenario, schedule=schedule), assumed
