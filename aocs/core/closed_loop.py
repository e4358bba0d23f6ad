"""The closed-loop run kernel: one jitted loop over the whole scenario (5.1, Fig. 5.1).

Each 0.1-s step k, at ``t_k = k dt``:

1. sensors measure the truth state (3.14)-(3.16), faulty tachometer scale (3.22);
2. the FDI system updates its EKF/MEKF with the measurements (4.21)-(4.29), forms the 17
   residuals (4.31)-(4.35) and runs the windowed GLR test and decisions (4.36)-(4.37);
3. the attitude controller turns the star-tracker-1 error w.r.t. the reference into a
   body torque command (5.1.3), which the wheel commanding allocates with the estimated
   friction compensation (5.2, 4.1.7);
4. the RCS schedule's commanded openings pass through the thruster faults (3.21) and the
   equipment model (3.7)-(3.9);
5. the filter predicts the next step from the commanded inputs (4.17)-(4.20), and the
   truth state is propagated by RK4 with the inputs held (3.10)-(3.19).

Parameters and pre-drawn noise come in as :class:`LoopParams` and :class:`LoopNoise`
named tuples of plain arrays and scalars, built by :mod:`aocs.simulation`.
"""

from __future__ import annotations

import itertools
import math
import threading
import weakref
from typing import NamedTuple

import numpy as np
from numba import njit

from aocs.core.cusum import cusum_update
from aocs.core.dimensions import (
    N_MEASUREMENTS,
    N_RESIDUAL_GROUPS,
    N_RESIDUALS,
    N_STATES,
    N_THRUSTERS,
    N_TRUTH_STATES,
    N_WHEELS,
)
from aocs.core.dynamics import rk4_step_into
from aocs.core.estimator import (
    UPDATE_WORK_ROWS,
    active_columns_into,
    add_alignment_torque,
    alignment_jacobian_into,
    attitude_measurement_into,
    discrete_process_noise_into,
    estimated_inertia_into,
    filter_jacobian_into,
    inertia_jacobian_into,
    measurement_update_into,
    propagate_covariance_into,
    propagate_state_into,
    rate_unit_prediction_into,
    transition_matrix_into,
)
from aocs.core.glr import (
    decisions,
    glr_update,
    group_glr_update,
    record_first_crossings,
    record_scale_crossings,
)
from aocs.core.isolation import log_decisions
from aocs.core.quaternion import attitude_error_angles_into, quat_to_euler_xyz_into, wrap_angle
from aocs.core.sensors import rate_unit_into, star_tracker_into, tachometers_into
from aocs.core.thrusters import (
    FAULT_RW_FRICTION,
    FAULT_RW_TACHOMETER,
    delivered_force_torque_into,
    faulty_openings_into,
)
from aocs.core.wheels import (
    command_wheels_into,
    friction_torque,
    null_motion_torque,
    viscous_power,
)

__all__ = [
    "Reference",
    "PlantTruth",
    "ControlLaw",
    "FdiModel",
    "FdiTuning",
    "FaultInjection",
    "NullMotion",
    "LoopParams",
    "LoopNoise",
    "TRACE_SHAPES",
    "SUMMARY_FIELDS",
    "LoopTraces",
    "LoopSummary",
    "empty_traces",
    "empty_summary",
    "CALIBRATION_AXIS",
    "calibration_summary",
    "run_closed_loop",
]


class Reference(NamedTuple):
    """What every run of a scenario shares: the time grid, the RCS schedule, the reference."""

    dt: float
    n_steps: int
    schedule: np.ndarray  # (n_steps, 12) commanded openings (5.1.3)
    # (n_steps, 12) the openings the FDI system predicts with: the commanded ones, or
    # after a recovery those the diagnosed fault makes of them (aocs.fdi.reconfiguration)
    assumed_openings: np.ndarray
    q_ref: np.ndarray  # (n_steps + 1, 4) reference attitude
    score_mask: np.ndarray  # (n_steps,) bool: steps counted in the pointing statistics


class PlantTruth(NamedTuple):
    """What only the truth knows: the actual spacecraft, equipment and sensors (ch. 3).

    True values where the second campaign draws uncertainties (3.1.5): inertia, wheel and
    thruster directions, sensor misalignments.
    """

    x0: np.ndarray  # (11,) [q, ω, ω_w] (3.10)-(3.12)
    inertia: np.ndarray  # (3, 3) true J
    inertia_inv: np.ndarray  # (3, 3)
    disturbance: np.ndarray  # (3,) T_D, N m
    wheel_axes: np.ndarray  # (3, 4) true spin axes
    wheel_inertia: float
    friction: np.ndarray  # (3,) ζ_c, ζ_v, p of (3.11)
    thrust: np.ndarray  # (12,) F_i
    thrust_directions: np.ndarray  # (12, 3) true unit force directions
    thrust_positions: np.ndarray  # (12, 3)
    str_misalignment: np.ndarray  # (2, 4) χ(ε) per tracker (3.14)
    rmu_axis: np.ndarray  # (3,) rate-unit misalignment axis (3.15)
    rmu_angle: float


class ControlLaw(NamedTuple):
    """The attitude controller and the wheel commanding (5.1.3, 4.1.7), nominal values."""

    ctrl_a: np.ndarray  # (3, n, n) per-axis discrete controller, state 0 the integrator
    ctrl_b: np.ndarray  # (3, n)
    ctrl_c: np.ndarray  # (3, n)
    ctrl_d: np.ndarray  # (3,)
    wheel_allocation: np.ndarray  # (4, 3) pseudo-inverse of the nominal axes
    torque_limit: float
    speed_limit: float
    compensation_limit: np.ndarray  # (2,) bound of the friction compensation (b_c, b_v)
    friction: np.ndarray  # (3,) nominal ζ_c, ζ_v, p: compensation without the FDI system


class FdiModel(NamedTuple):
    """What the FDI system's filter knows: the nominal model (4.17)-(4.30)."""

    inertia: np.ndarray  # (3, 3) nominal J
    inertia_inv: np.ndarray  # (3, 3)
    # first of the 3 inertia states θ, relative errors of diag J (issue 12), or -1;
    # kept in [-inertia_bound, inertia_bound] (a projection onto the physical set)
    inertia_states: int
    inertia_bound: float
    # first of the 3 rate-unit misalignment states ε (issue 12), or -1
    rate_unit_states: int
    # first of the 24 thruster misalignment states, two angles a thruster (issue 12), or -1
    alignment_states: int
    # (12, 3, 2) torque per unit opening of a unit angle about each misalignment axis
    alignment_torque: np.ndarray
    wheel_axes: np.ndarray  # (3, 4) nominal M
    wheel_inertia: float
    disturbance: np.ndarray  # (3,) T_D, N m
    thrust_torque: np.ndarray  # (12, 3) nominal F_i (r_i x f_i)
    friction: np.ndarray  # (3,) nominal ζ_c, ζ_v, p: the pseudo-measurement (4.32)
    q_psd: np.ndarray  # (n, n) process noise PSD Q, n = 14, 17 or 20 states
    # (12, 3, 3) body-torque PSD of each thruster's misalignment per opening² (issue 12),
    # added to Q's rate block at each step's openings when thruster_noise is set
    thruster_error_psd: np.ndarray
    thruster_noise: bool
    r_diag: np.ndarray  # (13,) measurement noise variances
    p0_diag: np.ndarray  # (n,) initial covariance
    gamma: float  # friction sign threshold, N m s (4.28)


class FdiTuning(NamedTuple):
    """The GLR test and decisions (4.36)-(4.38): calibration and timing.

    A run may be decided with several calibrations at once: the detectors only observe,
    so each decides as if it ran alone, on the same residuals. Then ``mu``, ``sigma``,
    ``thresholds`` and ``cusum_thresholds`` hold the 17 values of each calibration in
    turn, ``group_information`` the block-diagonal matrix of each on its diagonal,
    ``group_starts`` and ``group_thresholds`` the groups of each in turn (the starts
    counted in the 17 n_cal residuals); the CUSUM's drift is the same for all.
    """

    enabled: bool  # False: no FDI system; friction compensation from the model (3.11)
    glr_length: int  # L in steps
    mu: np.ndarray  # (17 n_cal,) fault-free residual means
    sigma: np.ndarray  # (17 n_cal,) fault-free residual standard deviations
    thresholds: np.ndarray  # (17 n_cal,) decision thresholds Υ
    arm_step: int  # decisions, GLR maxima and residual moments count from this step on
    # (17,) bool: residuals tested against their per-run running mean (issue 12)
    baseline: np.ndarray
    baseline_steps: float  # its forgetting time, steps (0: no baseline)
    friction_hold_steps: int  # friction tests held this long after a wheel's γ band (0: none)
    crossing_scales: np.ndarray  # (m,) increasing threshold scales kept in scale_crossings
    log_steps: int  # length of the decision log (4.38), steps
    # the detectors beside the GLR (issue 15), on the same residuals; they only observe:
    # no decision of theirs acts on the loop or the isolation
    cusum_drift: float  # ν of the two-sided CUSUM, in σ (aocs.core.cusum)
    cusum_thresholds: np.ndarray  # (17 n_cal,) h_i
    cusum_start_step: int  # the CUSUM sums from this step on (zero before)
    # (17 n_cal, 17 n_cal) block-diagonal inverse group covariance
    group_information: np.ndarray
    # (G n_cal,) first residual of each group (RESIDUAL_GROUP_STARTS, + 17 c)
    group_starts: np.ndarray
    group_thresholds: np.ndarray  # (G n_cal,) thresholds of the group GLRs
    # the thruster diagnosis' window after the first alarm (issue 14): segments of
    # diagnosis_segment_steps steps, diagnosis_segments of them at most
    diagnosis_segment_steps: int
    diagnosis_segments: int


class FaultInjection(NamedTuple):
    """The injected fault (3.21)-(3.23), as the truth applies it."""

    kind: int  # fault code of aocs.core.thrusters
    index: int  # 0-based thruster or wheel
    m1: float  # leak / LOE / tachometer magnitude, or m_c of a friction fault
    m2: float  # m_v of a friction fault
    step: int  # first step at which the fault acts
    # the decision log starts at the first crossing g >= Υ from this step, the fault's
    # first effect (truth knowledge the scoring of 3.2.2 uses); before arm_step only once
    # the fault acts (the alarm is held, the crossing kept for isolation)
    isolation_from_step: int


class NullMotion(NamedTuple):
    """The wheels' null-space motion: one wheel driven to a speed profile (issue 14).

    Torques along the null vector of the nominal axes move the wheels without a body
    torque (:func:`aocs.core.wheels.null_motion_torque`); the friction sweep of
    :mod:`aocs.fdi.friction_sweep` drives a wheel isolated as faulty between two speeds.
    """

    wheel: int  # 0-based driven wheel, -1: none (the thesis' loop)
    vector: np.ndarray  # (4,) unit null vector n of the nominal axes, M n = 0
    target: np.ndarray  # (n_steps,) the wheel's target speed, rad/s; NaN: not driven
    time_constant: float  # s
    torque_limit: float  # N m, the largest null-space torque on the driven wheel


class LoopParams(NamedTuple):
    """Everything a run needs, by concern.

    What the FDI system knows (:class:`FdiModel`, :class:`FdiTuning`) and what only the
    truth knows (:class:`PlantTruth`, :class:`FaultInjection`) are separate types.
    """

    reference: Reference
    truth: PlantTruth
    control: ControlLaw
    fdi_model: FdiModel
    fdi: FdiTuning
    fault: FaultInjection
    null_motion: NullMotion
    record_covariance: bool  # also record the full P with the traces (NEES checks)


class LoopNoise(NamedTuple):
    """Pre-drawn, already scaled noise of one run, one row per step."""

    thrust: np.ndarray  # (n_steps, 12) N
    wheel_torque: np.ndarray  # (n_steps, 4) N m
    star_tracker: np.ndarray  # (n_steps, 2, 3) rad
    rate: np.ndarray  # (n_steps, 3) rad/s
    tachometer: np.ndarray  # (n_steps, 4) rad/s


#: The recorded signals, one row per recorded step (every ``record_every`` steps): name ->
#: shape of one row, ``"n_states"`` the filter's state count (14, or 17 with the inertia
#: states). :class:`LoopTraces` has these fields, in this order.
TRACE_SHAPES: dict[str, tuple[int, ...]] = {
    "q": (4,),  # true attitude at t_k
    "rate": (3,),
    "wheel_speed": (N_WHEELS,),
    "friction": (N_WHEELS,),  # true friction torque at t_k
    "thrust_force": (N_THRUSTERS,),  # delivered force magnitude over step k
    "thrust_opening": (N_THRUSTERS,),  # delivered (faulty) opening over step k
    "q_str": (2, 4),  # star-tracker measurements
    "rate_meas": (3,),  # RMU measurement
    "wheel_speed_meas": (N_WHEELS,),  # tachometer measurements
    "error_meas": (3,),  # controller input: STR1 error angles, rad
    "torque_cmd": (3,),  # body torque command, N m
    "wheel_cmd": (N_WHEELS,),  # motor torque commands, N m
    "rcs_torque": (3,),  # delivered thruster torque over step k, N m
    "estimate": ("n_states",),  # filter state after the update (δg reset to 0)
    # the momentum balances of the measurements, the body's B(k) and each wheel's own
    # (issue 12; see run_closed_loop)
    "momentum_balance": (3 + N_WHEELS,),
    "sigma": ("n_states",),  # sqrt(diag P) after the update
    "q_hat": (4,),  # estimated attitude after the update
    "innovation": (N_MEASUREMENTS,),  # z - H x̂⁻
    "innovation_sigma": (N_MEASUREMENTS,),  # sqrt(diag(H P⁻ Hᵀ + R))
    "residual": (N_RESIDUALS,),  # residuals (4.35)
    "glr": (N_RESIDUALS,),  # GLR statistics (4.36)
    "decision": (N_RESIDUALS,),  # decisions (4.37), 0/1
    "cusum": (N_RESIDUALS,),  # two-sided CUSUM statistics (issue 15)
    "group_glr": (N_RESIDUAL_GROUPS,),  # multivariate GLR of each residual group
    "covariance": ("n_states", "n_states"),  # P after the update, if asked for (else none)
}

#: The per-run figures the kernel keeps whatever it records (the campaign path): name ->
#: (shape, initial value, dtype); ``"log_steps"`` in a shape is the decision log's length,
#: ``"n_scales"`` the number of crossing scales, ``"n_diagnosis"`` the diagnosis segments,
#: ``"n_ring"`` twice the tachometer steps kept either side of the first alarm.
#: :class:`LoopSummary` has these fields, in this order.
SUMMARY_FIELDS: dict[str, tuple[tuple[int | str, ...], float, type]] = {
    "pointing_sq": ((4,), 0.0, np.float64),  # Σ squared true pointing error per axis, count
    "extremes": ((2,), 0.0, np.float64),  # largest |ω_w|, largest |u|
    "glr_max_before": ((N_RESIDUALS,), 0.0, np.float64),  # largest GLR before the fault step
    "glr_max_after": ((N_RESIDUALS,), 0.0, np.float64),  # largest GLR from the fault step on
    "first_cross": ((N_RESIDUALS,), -1, np.int64),  # first step with decision 1, -1 if none
    "residual_moments": ((3, N_RESIDUALS), 0.0, np.float64),  # count, Σ r, Σ r² once armed
    # Σ r_i r_j once armed, within each residual group (zero across groups)
    "residual_products": ((N_RESIDUALS, N_RESIDUALS), 0.0, np.float64),
    "est_error_sq": ((4,), 0.0, np.float64),  # Σ squared attitude estimation error, count
    "decision_log": (("log_steps", N_RESIDUALS), 0.0, np.float64),  # λ(k) from the log start
    "log_start": ((1,), -1, np.int64),  # step of the first logged λ, -1 if none
    # first armed step with g_i >= s_j Υ_i at each crossing scale s_j, -1 if none
    "scale_crossings": (("n_scales", N_RESIDUALS), -1, np.int64),
    # the decision log (4.38) and its start at each crossing scale: isolation at s Υ
    "scale_decision_log": (("n_scales", "log_steps", N_RESIDUALS), 0.0, np.float64),
    "scale_log_start": (("n_scales",), -1, np.int64),
    # first step at which the filter's state or covariance was not finite, -1 if never
    "filter_diverged": ((1,), -1, np.int64),
    # the detectors beside the GLR (issue 15): maxima once armed, before and from the
    # fault step, and first armed crossings at each scale of their thresholds
    "cusum_max_before": ((N_RESIDUALS,), 0.0, np.float64),
    "cusum_max_after": ((N_RESIDUALS,), 0.0, np.float64),
    "cusum_scale_crossings": (("n_scales", N_RESIDUALS), -1, np.int64),
    "group_glr_max_before": ((N_RESIDUAL_GROUPS,), 0.0, np.float64),
    "group_glr_max_after": ((N_RESIDUAL_GROUPS,), 0.0, np.float64),
    "group_glr_scale_crossings": (("n_scales", N_RESIDUAL_GROUPS), -1, np.int64),
    # the momentum balance after the first alarm (issue 14, aocs.fdi.thruster_faults):
    # each segment's H(b) - H(a) - Σ (T̂_thr(u) + T_D - ω × H) Δt from the measurements,
    # and [first alarm step, complete segments]
    "diagnosis_segments": (("n_diagnosis", 3), 0.0, np.float64),
    # the momentum balances (the body's 3, each wheel's) at the first and the latest step
    # of the decision log, and of the log of each crossing scale (issue 12,
    # aocs.fdi.isolation.friction_shown)
    "log_balance": ((2, 3 + N_WHEELS), np.nan, np.float64),
    "scale_log_balance": (("n_scales", 2, 3 + N_WHEELS), np.nan, np.float64),
    "diagnosis_window": ((2,), -1, np.int64),
    # each wheel's own balance (3.11) over the same segments (aocs.fdi.wheel_faults): the
    # segment means of J_w ω_m - Σ u Δt, of -ζ_c Σ tanh(ω_m) Δt and of
    # -ζ_v Σ sign(ω_m) |ω_m|^p Δt, the sums running from the window's start
    "wheel_segments": (("n_diagnosis", N_WHEELS, 3), 0.0, np.float64),
    # the tachometer readings and motor commands of the steps around the first alarm:
    # half up to it (its own step last), half after it; NaN where not reached
    "tacho_around_alarm": (("n_ring", N_WHEELS, 2), np.nan, np.float64),
}

#: The summary fields that a run keeps for each calibration it is decided with
#: (:class:`FdiTuning`), and the axis along which their blocks, one per calibration, follow
#: each other; the other fields (the pointing, the wheels, the filter, the residuals'
#: moments) are the run's, whatever the calibration.
CALIBRATION_AXIS: dict[str, int] = {
    "glr_max_before": 0,
    "glr_max_after": 0,
    "first_cross": 0,
    "decision_log": 0,
    "log_start": 0,
    "scale_crossings": 1,
    "scale_decision_log": 0,
    "scale_log_start": 0,
    "cusum_max_before": 0,
    "cusum_max_after": 0,
    "cusum_scale_crossings": 1,
    "group_glr_max_before": 0,
    "group_glr_max_after": 0,
    "group_glr_scale_crossings": 1,
    "diagnosis_segments": 0,
    "log_balance": 0,
    "scale_log_balance": 0,
    "diagnosis_window": 0,
    "wheel_segments": 0,
    "tacho_around_alarm": 0,
}

LoopTraces = NamedTuple("LoopTraces", [(name, np.ndarray) for name in TRACE_SHAPES])
LoopTraces.__doc__ = "Recorded signals, one row per recorded step (:data:`TRACE_SHAPES`)."
LoopSummary = NamedTuple("LoopSummary", [(name, np.ndarray) for name in SUMMARY_FIELDS])
LoopSummary.__doc__ = "A run's figures kept whatever it records (:data:`SUMMARY_FIELDS`)."


def empty_traces(rows: int, covariance_rows: int = 0, n_states: int = N_STATES) -> LoopTraces:
    """Allocate the traces of a run, by keyword from :data:`TRACE_SHAPES`.

    The traces but the covariance are views of one block of memory, which is the block of
    an earlier traced run of the same size where no such run is referenced any more
    (:class:`_TraceMemory`).

    Parameters
    ----------
    rows : int
        Recorded steps (0 records nothing).
    covariance_rows : int, default 0
        Rows of the ``covariance`` trace (``rows`` to record P, else 0).
    n_states : int, default 14
        The filter's state count (17 with the inertia states).

    Returns
    -------
    LoopTraces
        Uninitialised arrays, filled by :func:`run_closed_loop`.
    """
    shapes = {
        name: (
            covariance_rows if name == "covariance" else rows,
            *(n_states if n == "n_states" else n for n in shape),
        )
        for name, shape in TRACE_SHAPES.items()
    }
    # the covariance (1.4 GB for a 9000-s run of the robust design) is never kept
    covariance = _empty_3d(*shapes.pop("covariance"))
    sizes = [math.prod(shape) for shape in shapes.values()]
    block = _TRACE_MEMORY.block(sum(sizes)) if rows else np.empty(0)
    ends = itertools.accumulate(sizes)
    views = {
        name: block[end - size : end].reshape(shape)
        for (name, shape), size, end in zip(shapes.items(), sizes, ends, strict=True)
    }
    return LoopTraces(**views, covariance=covariance)


class _TraceMemory:
    """The memory of traced runs, kept for the next traced runs of the same size (issue 13).

    Fresh memory costs a page fault per 4 kB page when first written: a 9000-s run
    recorded at every step (the explorer's rerun) writes 147 MB of traces, and their
    faults took 70-90 ms of its 0.53 s on the development machine (environment notes,
    item 175). A block is handed out again only once the array over it has been
    collected: every view of it (a trace, a column of one, a frame built on them) holds
    that array, so no run's traces are ever overwritten. Up to :attr:`KEPT` blocks are
    kept. When none of them is free and of the size asked for, a new block takes the
    place of a free one, or else of the oldest, which then lives as long as its run.
    """

    #: Blocks kept: the explorer holds its run while it simulates the next one, and the
    #: figure of the run before holds that one until the cyclic garbage collector frees it.
    KEPT = 3

    def __init__(self) -> None:
        self._lock = threading.Lock()
        self._kept: list[tuple[np.ndarray, weakref.ref]] = []

    def block(self, n: int) -> np.ndarray:
        """A 1-D float64 array of ``n`` uninitialised values, a free kept block's if any."""
        with self._lock:
            free = [i for i, (_, array) in enumerate(self._kept) if array() is None]
            match = [i for i in free if self._kept[i][0].shape[0] == n]
            if match:
                memory = self._kept.pop(match[0])[0]
            else:
                if len(self._kept) >= self.KEPT:
                    # release a free block if there is one, else stop keeping the oldest
                    self._kept.pop(free[0] if free else 0)
                memory = _empty_2d(1, n)[0]
            # an array over a memoryview is the base of every view of it; over the
            # numba array itself, views would skip it for that array's own base
            block = np.frombuffer(memoryview(memory), np.float64)
            self._kept.append((memory, weakref.ref(block)))
            return block


_TRACE_MEMORY = _TraceMemory()


@njit(cache=True, error_model="numpy")
def _empty_2d(rows: int, n: int) -> np.ndarray:
    """``np.empty((rows, n))`` from numba's allocator.

    numpy asks the kernel for transparent huge pages on arrays of 4 MiB and more; with the
    ``madvise`` defragmentation of common Linux set-ups, a run's 130 MB of traces so
    allocated made the DataFrame built from them wait on memory compaction (0.2-0.8 s
    instead of 0.2 s, ``python -m aocs.bench``). numba's allocator does not ask.
    """
    return np.empty((rows, n))


@njit(cache=True, error_model="numpy")
def _empty_3d(rows: int, n: int, m: int) -> np.ndarray:
    """``np.empty((rows, n, m))`` from numba's allocator (:func:`_empty_2d`)."""
    return np.empty((rows, n, m))


def empty_summary(
    log_steps: int,
    n_scales: int = 0,
    n_diagnosis: int = 0,
    n_ring: int = 0,
    n_calibrations: int = 1,
) -> LoopSummary:
    """Allocate a run's summary, by keyword from :data:`SUMMARY_FIELDS`.

    Parameters
    ----------
    log_steps : int
        Length of the decision log (4.38), steps.
    n_scales : int, default 0
        Number of threshold scales whose first crossings are kept.
    n_diagnosis : int, default 0
        Number of segments of the diagnosis' window after the first alarm.
    n_ring : int, default 0
        Tachometer readings kept around the first alarm: half up to it, half after it
        (an even number).
    n_calibrations : int, default 1
        The calibrations the run is decided with: the fields of :data:`CALIBRATION_AXIS`
        hold a block for each, one after the other along that axis.

    Returns
    -------
    LoopSummary
        The arrays at their initial values, accumulated by :func:`run_closed_loop`.
    """
    sizes = {"log_steps": log_steps, "n_scales": n_scales, "n_diagnosis": n_diagnosis,
             "n_ring": n_ring}  # fmt: skip
    arrays = {}
    for name, (shape, v, dtype) in SUMMARY_FIELDS.items():
        dims = [sizes.get(n, n) for n in shape]
        if name in CALIBRATION_AXIS:
            dims[CALIBRATION_AXIS[name]] *= n_calibrations
        arrays[name] = np.full(tuple(dims), v, dtype)
    return LoopSummary(**arrays)


def calibration_summary(summary: LoopSummary, index: int, n_calibrations: int) -> LoopSummary:
    """The summary of one of the calibrations a run was decided with.

    Parameters
    ----------
    summary : LoopSummary
        A run's summary, of :func:`empty_summary` with ``n_calibrations``.
    index : int
        Which calibration, ``0 <= index < n_calibrations`` (in :class:`FdiTuning`'s order).
    n_calibrations : int
        How many the run was decided with.

    Returns
    -------
    LoopSummary
        The fields of :data:`CALIBRATION_AXIS` as that calibration's block (views), the
        others as they are: what a run with that calibration alone keeps.
    """
    if not 0 <= index < n_calibrations:
        raise ValueError(f"index must be in [0, {n_calibrations}), got {index}")
    fields = {}
    for name, array in zip(SUMMARY_FIELDS, summary, strict=True):
        axis = CALIBRATION_AXIS.get(name)
        if axis is not None:
            block = array.shape[axis] // n_calibrations
            array = array[(slice(None),) * axis + (slice(index * block, (index + 1) * block),)]
        fields[name] = array
    return LoopSummary(**fields)


@njit(cache=True, error_model="numpy", inline="always")
def _record_row(out: np.ndarray, r: int, values: np.ndarray) -> None:
    """``out[r] = values``, element by element.

    numba compiles an array assigned to a slice or row with its shape-mismatch error and
    the error's string formatting: about 4 s of a cold start for the kernel's 1-d and 2-d
    cases (issue 13), against a fraction of a second for this loop. Inlined where it is
    used: called, each copy cost the call and a reference count up and one down on the
    tuple field passed, about 30 ns a row against the 6 ns of the copy (issue 13).
    """
    for i in range(values.shape[0]):
        out[r, i] = values[i]


@njit(cache=True, error_model="numpy", inline="always")
def _record_matrix(out: np.ndarray, r: int, values: np.ndarray) -> None:
    """``out[r] = values`` of a 2-d ``values``, element by element (see :func:`_record_row`)."""
    for i in range(values.shape[0]):
        for j in range(values.shape[1]):
            out[r, i, j] = values[i, j]


@njit(cache=True, error_model="numpy", inline="always")
def _read_row(values: np.ndarray, k: int, out: np.ndarray) -> None:
    """``out[:] = values[k]``, element by element.

    A row view passed to a call costs a reference count up and one down each step, more
    than copying the few numbers into a buffer made once (issue 13). Inlined, as
    :func:`_record_row`.
    """
    for i in range(out.shape[0]):
        out[i] = values[k, i]


@njit(cache=True, error_model="numpy", inline="always")
def _read_matrix(values: np.ndarray, k: int, out: np.ndarray) -> None:
    """``out[:, :] = values[k]`` of a 3-d ``values``, element by element (:func:`_read_row`)."""
    for i in range(out.shape[0]):
        for j in range(out.shape[1]):
            out[i, j] = values[k, i, j]


@njit(cache=True, error_model="numpy")
def _filter_finite(x_hat: np.ndarray, p_hat: np.ndarray, q_hat: np.ndarray) -> bool:
    """Whether the filter's state, covariance diagonal and quaternion are all finite.

    One exit, no early return: numba's reference-count pruning leaves the pairs of the
    arguments of a function that returns from within a loop (issue 13).
    """
    finite = True
    for i in range(x_hat.shape[0]):
        finite = finite and math.isfinite(x_hat[i]) and math.isfinite(p_hat[i, i])
    for i in range(4):
        finite = finite and math.isfinite(q_hat[i])
    return finite


@njit(cache=True, error_model="numpy")
def _measured_momentum(
    rate_m: np.ndarray,
    speed_m: np.ndarray,
    inertia: np.ndarray,
    wheel_axes: np.ndarray,
    wheel_inertia: float,
    out: np.ndarray,
) -> None:
    """``H = Ĵ ω + J_w M ω_w`` of the measured rate and wheel speeds (3.17), the filter's Ĵ.

    The model's two entries, not its tuple: a tuple argument costs a reference count of
    each of its arrays a call (issue 13).
    """
    for a in range(3):
        acc = 0.0
        for b in range(3):
            acc += inertia[a, b] * rate_m[b]
        for i in range(N_WHEELS):
            acc += wheel_inertia * wheel_axes[a, i] * speed_m[i]
        out[a] = acc


@njit(cache=True, error_model="numpy")
def _log_balance(
    k: int, log_start: np.ndarray, log_steps: int, balance: np.ndarray, out: np.ndarray
) -> None:
    """Keep the momentum balance at each decision log's first step and its latest (issue 12).

    ``log_start`` (n_logs,) and ``out`` (n_logs, 2, 3 + 4) stack the logs as
    :func:`aocs.core.isolation.log_decisions` does, walked by index (no row views).
    """
    for j in range(log_start.shape[0]):
        start = log_start[j]
        if start < 0 or k - start >= log_steps:
            continue
        for a in range(balance.shape[0]):
            if k == start:
                out[j, 0, a] = balance[a]
            out[j, 1, a] = balance[a]


@njit(cache=True, error_model="numpy")
def _residuals(
    q_hat: np.ndarray,
    q_str: np.ndarray,
    x_hat: np.ndarray,
    rate_hat: np.ndarray,
    rate_m: np.ndarray,
    speed_m: np.ndarray,
    friction: np.ndarray,
    out: np.ndarray,
    angles: np.ndarray,
) -> None:
    """The 17 residuals ``r = x̂ - z`` (4.31)-(4.35), into ``out`` (``angles``: work, (2, 3)).

    Euler angles of the estimate minus those of each tracker (wrapped), estimated minus
    measured body rate (``rate_hat``: ω̂, or the rate unit's predicted reading with the
    rate-unit states) and wheel speeds, and the friction estimate minus the
    pseudo-measured friction (3.11) at the estimated wheel speed (4.32).
    """
    e_hat = angles[0]
    e_m = angles[1]
    quat_to_euler_xyz_into(q_hat, e_hat)
    for s in range(2):
        quat_to_euler_xyz_into(q_str[s], e_m)
        for a in range(3):
            out[3 * s + a] = wrap_angle(e_hat[a] - e_m[a])
    for a in range(3):
        out[6 + a] = rate_hat[a] - rate_m[a]
    for i in range(N_WHEELS):
        out[9 + i] = x_hat[6 + i] - speed_m[i]
        out[13 + i] = x_hat[10 + i] - friction_torque(
            x_hat[6 + i], friction[0], friction[1], friction[2], 1.0, 1.0
        )


@njit(cache=True, error_model="numpy")
def run_closed_loop(
    p: LoopParams,
    noise: LoopNoise,
    record_every: int,
    summary: LoopSummary,
    tr: LoopTraces,
) -> np.ndarray:
    """Run the closed loop over the whole scenario.

    Parameters
    ----------
    p : LoopParams
        Parameters, schedule, reference and fault of the run.
    noise : LoopNoise
        Pre-drawn noise of the run.
    record_every : int
        Record traces every this many steps; 0 records nothing.
    summary : LoopSummary
        :func:`empty_summary` of ``p.fdi.log_steps``: pointing and wheel statistics, GLR
        maxima and first crossings, residual moments, the decision log; accumulated in
        place.
    tr : LoopTraces
        :func:`empty_traces` with ``ceil(n_steps / record_every)`` rows (none when
        ``record_every`` is 0; covariance rows only if ``p.record_covariance``), filled in
        place.

    Returns
    -------
    x_final : ndarray, shape (11,)
        Truth state at ``t_end``.
    """
    n = p.reference.n_steps
    m = tr.q.shape[0] if record_every > 0 else 0
    order = p.control.ctrl_a.shape[1]
    xc = np.zeros((3, order))
    xc_new = np.empty(order)
    x = p.truth.x0.copy()
    friction_factors = np.ones((N_WHEELS, 2))
    tacho_scale = np.ones(N_WHEELS)
    fault_wheel = p.fault.kind == FAULT_RW_FRICTION or p.fault.kind == FAULT_RW_TACHOMETER
    error = np.empty(3)
    torque_cmd = np.empty(3)
    ext_torque = np.empty(3)
    q_str = np.empty((2, 4))
    true_friction = np.empty(N_WHEELS)
    # FDI system state
    n_states = p.fdi_model.p0_diag.shape[0]
    i0 = p.fdi_model.inertia_states
    r0 = p.fdi_model.rate_unit_states
    a0 = p.fdi_model.alignment_states
    n_constant = 3 if r0 >= 0 else 0  # the rate-unit states come last (FdiDesign)
    xh = np.zeros(n_states)
    ph = np.zeros((n_states, n_states))
    inertia = p.fdi_model.inertia.copy()  # the filter's Ĵ: nominal, or of the inertia states
    inertia_inv = p.fdi_model.inertia_inv.copy()
    nominal_diagonal = np.empty(3)
    for a in range(3):
        nominal_diagonal[a] = p.fdi_model.inertia[a, a]
    ext_cmd = np.empty(3)
    q_step = p.fdi_model.q_psd.copy()  # Q of the step: with the thruster term, if any
    # the states the dynamics see (the rest are constants), which fixes the blocks of F,
    # Φ and Q_d, and the work arrays
    n_dynamic = n_states - n_constant
    active_buffer = np.empty(n_dynamic, dtype=np.int64)  # the columns of F in use this step
    # set here once: Φ's rows from N_EVOLVING_STATES on stay the identity's, and the
    # entries of Φ and Q_d the step does not write are never read (transition_matrix_into,
    # discrete_process_noise_into): Q_d's zeros where no process noise reaches
    phi = np.eye(n_states)
    qd = np.zeros((n_states, n_states))
    work = np.empty((n_states, n_states))
    # F in place: zero where jacobian_structure says, the rest written every step
    f = np.zeros((n_states, n_states))
    jacobian_scratch = np.empty((2, 3, 3))
    update_work = np.empty((UPDATE_WORK_ROWS, n_states))
    update_index = np.empty(6, dtype=np.int64)
    x_filter = np.empty(N_TRUTH_STATES)  # [q̂, ω̂, ω̂_w] through the prediction
    rk4_work = np.empty((5, N_TRUTH_STATES))
    # made here, not module constants: numba freezes a global array read-only, another
    # type for rk4_step_into, which would compile twice (issue 13)
    no_friction = np.array([0.0, 0.0, 1.0])  # ζ_c = ζ_v = 0: the law adds nothing
    no_fault = np.ones((N_WHEELS, 2))
    quat_work = np.empty((2, 4))
    rate_m = np.empty(3)
    speed_m = np.empty(N_WHEELS)
    angles = np.empty((2, 3))
    e = np.empty(3)  # the controller's error angles
    e_est = np.empty(3)
    e_true = np.empty(3)
    openings = np.empty(N_THRUSTERS)
    thr_force = np.empty(3)
    t_thr = np.empty(3)
    mags = np.empty(N_THRUSTERS)
    torque_psd = np.empty((3, 3))
    rate_psd = np.empty((3, 3))
    qh = np.zeros(N_WHEELS)
    z = np.empty(N_MEASUREMENTS)
    innov = np.zeros(N_MEASUREMENTS)
    innov_var = np.zeros(N_MEASUREMENTS)
    res = np.empty(N_RESIDUALS)
    # the calibrations the run is decided with (FdiTuning): every statistic, decision and
    # log below has one block of N_RESIDUALS (or of the groups) per calibration, one after
    # the other, so that the detectors' functions run on all of them in one call
    n_cal = p.fdi.mu.shape[0] // N_RESIDUALS
    n_all = n_cal * N_RESIDUALS
    # the residuals repeated for each calibration's block (the same array for one)
    res_all = res if n_cal == 1 else np.empty(n_all)
    g = np.empty(n_all)
    lam = np.zeros(n_all)
    glr_buffer = np.zeros((n_all, p.fdi.glr_length))
    glr_sums = np.zeros(n_all)
    mu = p.fdi.mu.copy()  # the GLR's means: calibrated, or the run's baseline
    hold_until = np.zeros(N_WHEELS, dtype=np.int64)
    n_scales = p.fdi.crossing_scales.shape[0]
    next_scale = np.zeros(n_all, dtype=np.int64)  # lowest scale not yet crossed
    cusum_upper = np.zeros(n_all)
    cusum_lower = np.zeros(n_all)
    cusum = np.zeros(n_all)
    next_scale_cusum = np.zeros(n_all, dtype=np.int64)
    n_groups_all = p.fdi.group_starts.shape[0]
    n_groups = n_groups_all // n_cal
    group_glr = np.zeros(n_groups_all)
    next_scale_group = np.zeros(n_groups_all, dtype=np.int64)
    included = np.ones(n_all, dtype=np.bool_)  # residuals not held this step
    # the thruster diagnosis' window (issue 14) of each calibration, from its first
    # alarm: momentum at the segment's start and the running Σ (T̂_thr + T_D - ω × H) of
    # the segment
    diag_start = np.full(n_cal, -1, dtype=np.int64)
    # the momentum balance B(k) = H(k) - Σ_{j<k} (T̂_thr(u_j) + T_D - ω_j × H_j) Δt of the
    # measurements, the filter's Ĵ and thruster model: constant but for the noise unless an
    # external torque is missing from the model, so B(b) - B(a) is the torque error
    # integrated over [a, b) (issue 14) and tells a thruster fault from a wheel's (issue 12)
    h_meas = np.zeros(3)
    # after the body's three, each wheel's own balance J_w ω_m(k) - Σ_{j<k} (u + T_f) Δt
    # (3.11, T_f of the model): constant but for the noise unless its friction is faulty
    balance = np.zeros(3 + N_WHEELS)
    integrated = np.zeros(3 + N_WHEELS)  # the sums Σ_{j<k}
    b_segment = np.empty((n_cal, 3))
    # each wheel's balance over the window: running Σ u Δt and friction regressors since
    # its start, and their sums over the segment (issue 14)
    wheel_run = np.zeros((n_cal, N_WHEELS, 3))
    wheel_sum = np.zeros((n_cal, N_WHEELS, 3))
    n_segments = summary.diagnosis_segments.shape[0] // n_cal
    n_ring = summary.tacho_around_alarm.shape[0] // (2 * n_cal)
    tacho_ring = np.full((max(n_ring, 1), N_WHEELS, 2), np.nan)
    # the logs at the kept scales, n_scales of them for each calibration in turn
    scaled_thresholds = np.empty((n_cal * n_scales, N_RESIDUALS))
    for c in range(n_cal):
        for j in range(n_scales):
            for i in range(N_RESIDUALS):
                scaled_thresholds[c * n_scales + j, i] = (
                    p.fdi.crossing_scales[j] * p.fdi.thresholds[c * N_RESIDUALS + i]
                )
    # the calibrated Υ's logs, one of each calibration, as a stack (views made once)
    log_steps = summary.decision_log.shape[0] // n_cal
    log_thresholds = p.fdi.thresholds.reshape((n_cal, N_RESIDUALS))
    main_log = summary.decision_log.reshape((n_cal, log_steps, N_RESIDUALS))
    main_balance = summary.log_balance.reshape((n_cal, 2, summary.log_balance.shape[1]))
    scale_logs = summary.scale_decision_log.reshape((n_cal * n_scales, log_steps, N_RESIDUALS))
    scale_balance = summary.scale_log_balance.reshape(
        (n_cal * n_scales, 2, summary.scale_log_balance.shape[-1])
    )
    diverged = False
    u_rw = np.zeros(N_WHEELS)
    null_torque = np.zeros(N_WHEELS)
    thr_torque_cmd = np.empty(3)
    wheel_inertia = p.fdi_model.wheel_inertia  # the filter's
    # the largest friction (3.23) at any reachable speed: the sign logic's limit (4.28)
    friction_sign_limit = (
        p.control.compensation_limit[0]
        + p.control.compensation_limit[1] * p.control.speed_limit ** p.control.friction[2]
    )
    # views of the arrays updated in place, made once: a view made in the step costs an
    # atomic reference count up and one down, more than the copy it serves (issue 13)
    q = x[0:4]
    rate = x[4:7]
    wheel_speed = x[7:11]
    q_str1, q_str2 = q_str[0], q_str[1]
    z_str1, z_str2 = z[0:3], z[3:6]
    w_hat = xh[3:6]
    ws_hat = xh[6:10]
    tf_hat = xh[10:14]
    theta_hat = xh[i0 : i0 + 3] if i0 >= 0 else xh[0:0]
    eps_hat = xh[r0 : r0 + 3] if r0 >= 0 else xh[0:0]
    rate_prediction = np.empty(3)  # ω̂ + ε̂ × ω̂ of a design with the rate-unit states
    # the rate the residuals compare with the rate unit's: chosen once (an array variable
    # bound in the step costs a reference count up and one down each time)
    rate_hat = rate_prediction if r0 >= 0 else w_hat
    str_mis1, str_mis2 = p.truth.str_misalignment[0], p.truth.str_misalignment[1]
    # the tuple fields the step passes to calls, taken out once: taken out in the step, each
    # costs an atomic reference count up and one down around the call (issue 13); likewise
    # the step's rows of the noise, reference and schedule, copied into buffers made here
    truth_inertia, truth_inertia_inv = p.truth.inertia, p.truth.inertia_inv
    truth_wheel_axes, truth_friction = p.truth.wheel_axes, p.truth.friction
    thrust, thrust_directions = p.truth.thrust, p.truth.thrust_directions
    thrust_positions = p.truth.thrust_positions
    compensation_limit = p.control.compensation_limit
    wheel_allocation = p.control.wheel_allocation
    crossing_scales = p.fdi.crossing_scales
    cusum_thresholds = p.fdi.cusum_thresholds
    group_information = p.fdi.group_information
    group_starts = p.fdi.group_starts
    group_thresholds = p.fdi.group_thresholds
    fdi_sigma = p.fdi.sigma
    thresholds = p.fdi.thresholds
    alignment_torque = p.fdi_model.alignment_torque
    model_friction = p.fdi_model.friction
    model_inertia = p.fdi_model.inertia
    r_diag = p.fdi_model.r_diag
    model_wheel_axes = p.fdi_model.wheel_axes
    null_vector = p.null_motion.vector
    rmu_axis = p.truth.rmu_axis
    first_cross = summary.first_cross
    scale_crossings = summary.scale_crossings
    cusum_scale_crossings = summary.cusum_scale_crossings
    group_glr_scale_crossings = summary.group_glr_scale_crossings
    log_start = summary.log_start
    scale_log_start = summary.scale_log_start
    star_noise = np.empty((2, 3))
    star_noise1, star_noise2 = star_noise[0], star_noise[1]
    rate_noise = np.empty(3)
    tacho_noise = np.empty(N_WHEELS)
    thrust_noise = np.empty(noise.thrust.shape[1])
    wheel_noise = np.empty(N_WHEELS)
    q_ref = np.empty(4)
    scheduled = np.empty(p.reference.schedule.shape[1])
    openings_cmd = np.empty(p.reference.assumed_openings.shape[1])
    noise_star_tracker, noise_rate, noise_tachometer = (
        noise.star_tracker,
        noise.rate,
        noise.tachometer,
    )
    noise_thrust, noise_wheel_torque = noise.thrust, noise.wheel_torque
    reference_q, schedule = p.reference.q_ref, p.reference.schedule
    assumed_openings = p.reference.assumed_openings
    for k in range(n):
        active = k >= p.fault.step
        if active and fault_wheel:
            if p.fault.kind == FAULT_RW_FRICTION:
                friction_factors[p.fault.index, 0] = p.fault.m1
                friction_factors[p.fault.index, 1] = p.fault.m2
            else:
                tacho_scale[p.fault.index] = p.fault.m1
        # 1. sensors (3.14)-(3.16)
        _read_matrix(noise_star_tracker, k, star_noise)
        _read_row(noise_rate, k, rate_noise)
        _read_row(noise_tachometer, k, tacho_noise)
        star_tracker_into(q, str_mis1, star_noise1, quat_work, q_str1)
        star_tracker_into(q, str_mis2, star_noise2, quat_work, q_str2)
        rate_unit_into(rate, rmu_axis, p.truth.rmu_angle, rate_noise, rate_m)
        tachometers_into(wheel_speed, tacho_scale, tacho_noise, speed_m)
        if n_ring > 0:
            # the ring of the latest readings (read at each calibration's first alarm)
            for i in range(N_WHEELS):
                tacho_ring[k % n_ring, i, 0] = speed_m[i]
            for c in range(n_cal):
                ds = diag_start[c]
                if ds >= 0 and k - ds <= n_ring:
                    row = (2 * c + 1) * n_ring + k - ds - 1
                    for i in range(N_WHEELS):
                        summary.tacho_around_alarm[row, i, 0] = speed_m[i]
        # 2. FDI: initialisation (4.30) or update (4.21)-(4.29) ...
        if p.fdi.enabled and not diverged:
            if k == 0:
                # element by element: an array assigned to a slice makes numba compile its
                # shape-mismatch error, string formatting and all (seconds of the cold start)
                for i in range(4):
                    qh[i] = q_str[0, i]
                xh[:] = 0.0
                for a in range(3):
                    xh[3 + a] = rate_m[a]
                for i in range(N_WHEELS):
                    xh[6 + i] = speed_m[i]
                for i in range(n_states):
                    ph[i, i] = p.fdi_model.p0_diag[i]
            else:
                attitude_measurement_into(q_str1, qh, quat_work, z_str1)
                attitude_measurement_into(q_str2, qh, quat_work, z_str2)
                for a in range(3):
                    z[6 + a] = rate_m[a]
                for i in range(N_WHEELS):
                    z[9 + i] = speed_m[i]
                measurement_update_into(
                    xh,
                    ph,
                    qh,
                    z,
                    r_diag,
                    u_rw,
                    wheel_inertia,
                    p.fdi_model.gamma,
                    innov,
                    innov_var,
                    friction_sign_limit,
                    p.fdi_model.rate_unit_states,
                    update_work,
                    update_index,
                    qh,
                )
                if i0 >= 0:
                    for a in range(i0, i0 + 3):
                        xh[a] = min(
                            max(xh[a], -p.fdi_model.inertia_bound), p.fdi_model.inertia_bound
                        )
                if not _filter_finite(xh, ph, qh):
                    # a diverged filter is an alarm on every residual from here on, and the
                    # wheels fall back on the model's friction compensation
                    diverged = True
                    summary.filter_diverged[0] = k
        if not p.fdi.enabled or diverged:
            # no estimator: compensate the friction model at the measured speed (3.11)
            for i in range(N_WHEELS):
                xh[10 + i] = friction_torque(
                    speed_m[i],
                    p.control.friction[0],
                    p.control.friction[1],
                    p.control.friction[2],
                    1.0,
                    1.0,
                )
        # ... residuals (4.31)-(4.35) and the GLR test (4.36)-(4.37) ...
        if diverged:
            res[:] = 0.0
            g[:] = np.inf
            cusum[:] = np.inf
            group_glr[:] = np.inf
        elif p.fdi.enabled:
            if r0 >= 0:
                rate_unit_prediction_into(w_hat, eps_hat, rate_prediction)
            _residuals(qh, q_str, xh, rate_hat, rate_m, speed_m, model_friction, res, angles)
            if n_cal > 1:
                for c in range(n_cal):
                    for i in range(N_RESIDUALS):
                        res_all[c * N_RESIDUALS + i] = res[i]
            glr_update(glr_buffer, glr_sums, k, res_all, mu, fdi_sigma, g)
            if k >= p.fdi.cusum_start_step:
                cusum_update(
                    cusum_upper, cusum_lower, res_all, mu, fdi_sigma, p.fdi.cusum_drift, cusum
                )
            if p.fdi.baseline_steps > 0.0:
                # the run's running mean, after the step: the window never tests itself
                alpha = max(1.0 / (k + 1.0), 1.0 / p.fdi.baseline_steps)
                for c in range(n_cal):
                    for i in range(N_RESIDUALS):
                        if p.fdi.baseline[i]:
                            ci = c * N_RESIDUALS + i
                            mu[ci] += alpha * (res[i] - mu[ci])
            if p.fdi.friction_hold_steps > 0:
                # no friction test across a zero crossing of the wheel (4.28's γ band)
                for i in range(N_WHEELS):
                    if abs(wheel_inertia * xh[6 + i]) < p.fdi_model.gamma:
                        hold_until[i] = k + p.fdi.friction_hold_steps
                    held = k < hold_until[i]
                    for c in range(n_cal):
                        ci = c * N_RESIDUALS + 13 + i
                        included[ci] = not held
                        if held:
                            g[ci] = 0.0
                            cusum[ci] = 0.0  # the held test starts afresh
                            cusum_upper[ci] = 0.0
                            cusum_lower[ci] = 0.0
            group_glr_update(
                glr_sums,
                group_information,
                group_starts,
                included,
                p.fdi.glr_length,
                group_glr,
            )
        else:
            res[:] = 0.0
            g[:] = 0.0
        # ... decisions and their statistics once the FDI system is armed
        armed = p.fdi.enabled and k >= p.fdi.arm_step
        if armed:
            decisions(g, thresholds, lam)
            record_first_crossings(lam, k, first_cross)
            # the same first crossing at every kept scale of Υ (increasing): O(1) a step
            record_scale_crossings(
                g,
                thresholds,
                crossing_scales,
                k,
                next_scale,
                scale_crossings,
            )
            record_scale_crossings(
                cusum,
                cusum_thresholds,
                crossing_scales,
                k,
                next_scale_cusum,
                cusum_scale_crossings,
            )
            record_scale_crossings(
                group_glr,
                group_thresholds,
                crossing_scales,
                k,
                next_scale_group,
                group_glr_scale_crossings,
            )
            for c in range(n_cal):
                if diag_start[c] >= 0:
                    continue
                for i in range(N_RESIDUALS):
                    if lam[c * N_RESIDUALS + i]:
                        diag_start[c] = k
                        summary.diagnosis_window[2 * c] = k
                        summary.diagnosis_window[2 * c + 1] = 0
                        # the readings up to the alarm, oldest first (and the
                        # commands up to the step before: this step's comes below)
                        first_row = 2 * c * n_ring
                        for j in range(n_ring):
                            if k - n_ring + 1 + j >= 0:
                                jr = (k - n_ring + 1 + j) % n_ring
                                for w in range(N_WHEELS):
                                    for ch in range(2):
                                        summary.tacho_around_alarm[first_row + j, w, ch] = (
                                            tacho_ring[jr, w, ch]
                                        )
                        if n_ring > 0:
                            for w in range(N_WHEELS):
                                summary.tacho_around_alarm[first_row + n_ring - 1, w, 1] = np.nan
                        break
        # the momentum balance over the window after the first alarm, from the
        # measurements and the assumed openings (aocs.fdi.thruster_faults)
        if p.fdi.enabled:
            _measured_momentum(rate_m, speed_m, inertia, model_wheel_axes, wheel_inertia, h_meas)
            for a in range(3):
                balance[a] = h_meas[a] - integrated[a]
            for i in range(N_WHEELS):
                balance[3 + i] = wheel_inertia * speed_m[i] - integrated[3 + i]
        for c in range(n_cal):
            ds = diag_start[c]
            if ds < 0 or summary.diagnosis_window[2 * c + 1] >= p.fdi.diagnosis_segments:
                continue
            if (k - ds) % p.fdi.diagnosis_segment_steps == 0:
                done = (k - ds) // p.fdi.diagnosis_segment_steps
                if done > 0:
                    row = c * n_segments + done - 1
                    for a in range(3):
                        summary.diagnosis_segments[row, a] = balance[a] - b_segment[c, a]
                    for i in range(N_WHEELS):
                        for j in range(3):
                            summary.wheel_segments[row, i, j] = (
                                wheel_sum[c, i, j] / p.fdi.diagnosis_segment_steps
                            )
                    summary.diagnosis_window[2 * c + 1] = done
                for a in range(3):
                    b_segment[c, a] = balance[a]
                for i in range(N_WHEELS):
                    for j in range(3):
                        wheel_sum[c, i, j] = 0.0
            if summary.diagnosis_window[2 * c + 1] < p.fdi.diagnosis_segments:
                for i in range(N_WHEELS):
                    wheel_sum[c, i, 0] += wheel_inertia * speed_m[i] - wheel_run[c, i, 0]
                    wheel_sum[c, i, 1] += wheel_run[c, i, 1]
                    wheel_sum[c, i, 2] += wheel_run[c, i, 2]
        # the decision log for isolation (4.38), from the first crossing after the fault's
        # first effect; a fault acting before arming is logged from its own first rate or
        # wheel crossing, not from the arming step, where its effect has spread to nearly
        # every residual at once and matches no signature (aocs.core.isolation)
        if p.fdi.enabled and k >= p.fault.isolation_from_step and (armed or active):
            log_decisions(k, g, log_thresholds, armed, main_log, log_start)
            _log_balance(k, log_start, p.fdi.log_steps, balance, main_balance)
            log_decisions(k, g, scaled_thresholds, armed, scale_logs, scale_log_start)
            _log_balance(k, scale_log_start, p.fdi.log_steps, balance, scale_balance)
        if armed:
            for i in range(n_all):
                if active:
                    summary.glr_max_after[i] = max(summary.glr_max_after[i], g[i])
                    summary.cusum_max_after[i] = max(summary.cusum_max_after[i], cusum[i])
                else:
                    summary.glr_max_before[i] = max(summary.glr_max_before[i], g[i])
                    summary.cusum_max_before[i] = max(summary.cusum_max_before[i], cusum[i])
            for i in range(n_groups_all):
                if active:
                    summary.group_glr_max_after[i] = max(
                        summary.group_glr_max_after[i], group_glr[i]
                    )
                else:
                    summary.group_glr_max_before[i] = max(
                        summary.group_glr_max_before[i], group_glr[i]
                    )
            for i in range(N_RESIDUALS):
                summary.residual_moments[0, i] += 1.0
                summary.residual_moments[1, i] += res[i]
                summary.residual_moments[2, i] += res[i] * res[i]
            # Σ r_i r_j within each group: the group covariance the group GLR calibrates on
            for grp in range(n_groups):
                lo = group_starts[grp]
                hi = group_starts[grp + 1] if grp + 1 < n_groups else N_RESIDUALS
                for i in range(lo, hi):
                    for j in range(lo, hi):
                        summary.residual_products[i, j] += res[i] * res[j]
            attitude_error_angles_into(q, qh, quat_work, e_est)
            for a in range(3):
                summary.est_error_sq[a] += e_est[a] * e_est[a]
            summary.est_error_sq[3] += 1.0
        # 3. controller on the STR1 error angles, T = -K(z) e (5.1.3)
        _read_row(reference_q, k, q_ref)
        attitude_error_angles_into(q_str1, q_ref, quat_work, e)
        for a in range(3):
            error[a] = e[a]
            y = p.control.ctrl_d[a] * e[a]
            for i in range(order):
                y += p.control.ctrl_c[a, i] * xc[a, i]
            torque_cmd[a] = -y
        # a wheel driven along the null space, if any (issue 14) ...
        driven = p.null_motion.wheel
        if driven >= 0:
            target = p.null_motion.target[k]
            if math.isnan(target):
                null_torque[:] = 0.0
            else:
                null_motion_torque(
                    driven,
                    target,
                    speed_m[driven],
                    null_vector,
                    wheel_inertia,
                    p.null_motion.time_constant,
                    p.null_motion.torque_limit,
                    null_torque,
                )
        # ... and the wheel commanding with the estimated friction compensation (4.1.7)
        command_wheels_into(
            torque_cmd,
            wheel_allocation,
            tf_hat,
            speed_m,
            p.control.torque_limit,
            p.control.speed_limit,
            compensation_limit,
            p.control.friction[2],
            null_torque,
            u_rw,
        )
        saturated = False
        for i in range(N_WHEELS):
            if abs(u_rw[i]) >= p.control.torque_limit:
                saturated = True
        if n_ring > 0:
            for i in range(N_WHEELS):
                tacho_ring[k % n_ring, i, 1] = u_rw[i]
            for c in range(n_cal):
                ds = diag_start[c]
                if ds >= 0 and k - ds <= n_ring:
                    row = (2 * c + 1) * n_ring + k - ds - 1
                    for i in range(N_WHEELS):
                        summary.tacho_around_alarm[row, i, 1] = u_rw[i]
        if p.fdi.enabled:
            # J_w ω(k+1) = J_w ω(k) + (u + T_f) Δt (3.11), T_f of the model at the measured
            # speed: each wheel's own balance, and its regressors over the diagnosis window
            for i in range(N_WHEELS):
                w = speed_m[i]
                drive = u_rw[i] * p.reference.dt
                coulomb = -model_friction[0] * math.tanh(w) * p.reference.dt
                viscous = -(
                    model_friction[1]
                    * math.copysign(viscous_power(abs(w), model_friction[2]), w)
                    * p.reference.dt
                )
                integrated[3 + i] += drive + coulomb + viscous
                for c in range(n_cal):
                    if (
                        diag_start[c] >= 0
                        and summary.diagnosis_window[2 * c + 1] < p.fdi.diagnosis_segments
                    ):
                        wheel_run[c, i, 0] += drive
                        wheel_run[c, i, 1] += coulomb
                        wheel_run[c, i, 2] += viscous
        for a in range(3):
            # x <- A x + B e, written out: BLAS calls on 4x4 blocks cost more than the math
            for i in range(order):
                acc = p.control.ctrl_b[a, i] * e[a]
                for j in range(order):
                    acc += p.control.ctrl_a[a, i, j] * xc[a, j]
                xc_new[i] = acc
            # anti-windup: state 0 is the integrator; hold it while a wheel saturates
            first = 1 if saturated else 0
            for i in range(first, order):
                xc[a, i] = xc_new[i]
        # 4. thrusters: faults (3.21) and equipment (3.7)-(3.9)
        _read_row(schedule, k, scheduled)
        _read_row(noise_thrust, k, thrust_noise)
        faulty_openings_into(scheduled, p.fault.kind, p.fault.index, p.fault.m1, active, openings)
        delivered_force_torque_into(
            openings,
            thrust,
            thrust_noise,
            thrust_directions,
            thrust_positions,
            thr_force,
            t_thr,
            mags,
        )
        for j in range(3):
            ext_torque[j] = t_thr[j] + p.truth.disturbance[j]
        # statistics of the truth before the step
        if p.reference.score_mask[k]:
            attitude_error_angles_into(q, q_ref, quat_work, e_true)
            for j in range(3):
                summary.pointing_sq[j] += e_true[j] * e_true[j]
            summary.pointing_sq[3] += 1.0
        for i in range(N_WHEELS):
            summary.extremes[0] = max(summary.extremes[0], abs(x[7 + i]))
            summary.extremes[1] = max(summary.extremes[1], abs(u_rw[i]))
        if m > 0 and k % record_every == 0:
            r = k // record_every
            for i in range(N_WHEELS):
                true_friction[i] = friction_torque(
                    x[7 + i],
                    p.truth.friction[0],
                    p.truth.friction[1],
                    p.truth.friction[2],
                    friction_factors[i, 0],
                    friction_factors[i, 1],
                )
            _record_row(tr.q, r, q)
            _record_row(tr.rate, r, rate)
            _record_row(tr.wheel_speed, r, wheel_speed)
            _record_row(tr.friction, r, true_friction)
            _record_row(tr.thrust_force, r, mags)
            _record_row(tr.thrust_opening, r, openings)
            _record_matrix(tr.q_str, r, q_str)
            _record_row(tr.rate_meas, r, rate_m)
            _record_row(tr.wheel_speed_meas, r, speed_m)
            _record_row(tr.error_meas, r, error)
            _record_row(tr.torque_cmd, r, torque_cmd)
            _record_row(tr.wheel_cmd, r, u_rw)
            _record_row(tr.rcs_torque, r, t_thr)
            _record_row(tr.estimate, r, xh)
            _record_row(tr.momentum_balance, r, balance)
            for i in range(n_states):
                tr.sigma[r, i] = math.sqrt(ph[i, i])
            _record_row(tr.q_hat, r, qh)
            _record_row(tr.innovation, r, innov)
            for j in range(N_MEASUREMENTS):
                tr.innovation_sigma[r, j] = math.sqrt(innov_var[j])
            _record_row(tr.residual, r, res)
            # the statistics of the first calibration (the traces hold one)
            for i in range(N_RESIDUALS):
                tr.glr[r, i] = g[i]
                tr.decision[r, i] = lam[i]
                tr.cusum[r, i] = cusum[i]
            for i in range(n_groups):
                tr.group_glr[r, i] = group_glr[i]
            if p.record_covariance:
                _record_matrix(tr.covariance, r, ph)
        # 5. filter prediction from the assumed inputs (4.17)-(4.20) ...
        if p.fdi.enabled and not diverged:
            _read_row(assumed_openings, k, openings_cmd)
            for j in range(3):
                acc = 0.0
                for i in range(p.fdi_model.thrust_torque.shape[0]):
                    acc += openings_cmd[i] * p.fdi_model.thrust_torque[i, j]
                thr_torque_cmd[j] = acc
            if a0 >= 0:  # the estimated misalignments' torque (issue 12)
                add_alignment_torque(
                    openings_cmd, alignment_torque, xh, a0,
                    thr_torque_cmd,
                )  # fmt: skip
            if i0 >= 0:
                estimated_inertia_into(model_inertia, theta_hat, inertia, inertia_inv)
            filter_jacobian_into(
                w_hat,
                ws_hat,
                inertia,
                inertia_inv,
                model_wheel_axes,
                wheel_inertia,
                f,
                jacobian_scratch,
            )
            if i0 >= 0:
                for j in range(3):
                    ext_cmd[j] = thr_torque_cmd[j] + p.fdi_model.disturbance[j]
                inertia_jacobian_into(
                    f,
                    w_hat,
                    ws_hat,
                    tf_hat,
                    ext_cmd,
                    u_rw,
                    inertia,
                    inertia_inv,
                    nominal_diagonal,
                    model_wheel_axes,
                    wheel_inertia,
                )
            if a0 >= 0:
                alignment_jacobian_into(
                    f, openings_cmd, alignment_torque,
                    inertia_inv, a0,
                )  # fmt: skip
            # the rate-unit states are constants: their rows and columns of f stay zero
            if p.fdi_model.thruster_noise:
                # the misalignments' torque error at the commanded openings, in ω̇ (issue 12)
                for a in range(3):
                    for b in range(3):
                        torque_psd[a, b] = 0.0
                        rate_psd[a, b] = 0.0
                n_open = 0
                for i in range(p.fdi_model.thruster_error_psd.shape[0]):
                    u2 = openings_cmd[i] * openings_cmd[i]
                    if u2 > 0.0:
                        n_open += 1
                        for a in range(3):
                            for b in range(3):
                                torque_psd[a, b] += u2 * p.fdi_model.thruster_error_psd[i, a, b]
                # J⁻¹ T J⁻ᵀ, the nine sums term by term side by side (one at a time waits
                # out the add's latency at each of its 9 terms); with every thruster
                # closed T is zero and so is the sum
                if n_open > 0:
                    for c in range(3):
                        for d in range(3):
                            for a in range(3):
                                w = inertia_inv[a, c] * torque_psd[c, d]
                                for b in range(3):
                                    rate_psd[a, b] += w * inertia_inv[b, d]
                for a in range(3):
                    for b in range(3):
                        q_step[3 + a, 3 + b] = p.fdi_model.q_psd[3 + a, 3 + b] + rate_psd[a, b]
            # Φ, Q_d and Φ P Φᵀ + Q_d on their blocks, in place (issue 13)
            n_active = active_columns_into(openings_cmd, a0, n_dynamic, active_buffer)
            active = active_buffer[:n_active]
            transition_matrix_into(f, p.reference.dt, active, phi)
            discrete_process_noise_into(f, q_step, p.reference.dt, active, work, qd)
            propagate_covariance_into(ph, phi, active, qd, work)
            # [q̂, ω̂, ω̂_w] is x_filter[0:11]; ω̂ and ω̂_w are xh[3:10], one place on from q̂'s 4
            for i in range(4):
                x_filter[i] = qh[i]
            for i in range(4, N_TRUTH_STATES):
                x_filter[i] = xh[i - 1]
            for j in range(3):
                ext_cmd[j] = thr_torque_cmd[j] + p.fdi_model.disturbance[j]
            for a in range(3):  # the balance's integral over this step: T̂_thr + T_D - ω × H
                b = (a + 1) % 3
                c = (a + 2) % 3
                integrated[a] += (
                    ext_cmd[a] - (rate_m[b] * h_meas[c] - rate_m[c] * h_meas[b])
                ) * p.reference.dt
            propagate_state_into(
                x_filter,
                tf_hat,
                ext_cmd,
                u_rw,
                p.reference.dt,
                inertia,
                inertia_inv,
                model_wheel_axes,
                wheel_inertia,
                no_friction,
                no_fault,
                rk4_work,
            )
            for i in range(4):
                qh[i] = x_filter[i]
            for i in range(4, N_TRUTH_STATES):
                xh[i - 1] = x_filter[i]
        # ... and the truth propagation (3.10)-(3.19)
        _read_row(noise_wheel_torque, k, wheel_noise)
        rk4_step_into(
            x,
            p.reference.dt,
            ext_torque,
            u_rw,
            wheel_noise,
            truth_inertia,
            truth_inertia_inv,
            truth_wheel_axes,
            p.truth.wheel_inertia,
            truth_friction,
            friction_factors,
            rk4_work,
            x,
        )
    for i in range(N_WHEELS):
        summary.extremes[0] = max(summary.extremes[0], abs(x[7 + i]))
    return x
