"""The scenario: what every run of a study case shares (3.1.1, 5.1.3).

The guidance profile, the RCS on-time schedule that realises its feed-forward torque,
and the attitude controller depend on the case only, never on the fault, seed or
uncertainties. They are computed once per case and process, and the schedule (about
1800 linear programmes) is also cached on disk so that campaign workers and fresh
processes reuse it. The disk cache lives in ``$AOCS_CACHE_DIR`` (default
``~/.cache/aocs``); delete it to force a recomputation.
"""

from __future__ import annotations

import os
import tempfile
from dataclasses import dataclass

import numpy as np

from aocs._cache import cache_root, per_case
from aocs.model.case import StudyCase
from aocs.model.controller import AttitudeController, design_attitude_controller
from aocs.model.guidance import GuidanceProfile, guidance_profile
from aocs.model.rcs import rcs_schedule

__all__ = ["Scenario", "scenario_for", "SCENARIO_SECTIONS"]

_SCHEDULE_VERSION = "1"  # bump when the RCS algorithm changes: invalidates disk caches
#: The case sections the RCS schedule depends on (its disk cache's key).
_SCHEDULE_SECTIONS = ("simulation", "spacecraft", "thrusters", "guidance")


@dataclass(frozen=True)
class Scenario:
    """Guidance, RCS schedule and controller of a study case.

    Attributes
    ----------
    guidance : GuidanceProfile
        Reference attitude, rate and feed-forward torque.
    schedule : ndarray, shape (n_steps, 12)
        Commanded thruster openings of every step (5.1.3).
    controller : AttitudeController
        The per-axis attitude controller.
    score_mask : ndarray, shape (n_steps,)
        Steps inside the observation phases, after the settling time, used for the
        pointing statistics.
    """

    guidance: GuidanceProfile
    schedule: np.ndarray
    controller: AttitudeController
    score_mask: np.ndarray


def _schedule(case: StudyCase, profile: GuidanceProfile) -> np.ndarray:
    key = case.fingerprint(_SCHEDULE_SECTIONS)
    path = cache_root() / f"rcs_schedule_v{_SCHEDULE_VERSION}_{key[:24]}.npy"
    n = case.simulation.n_steps
    if path.exists():
        try:
            sched = np.load(path)
            if sched.shape == (n, case.thrusters.count):
                sched.flags.writeable = False
                return sched
        except (OSError, ValueError):
            pass  # unreadable cache entry: recompute and overwrite
    sched = rcs_schedule(profile.torque_ff, case.thrusters, case.simulation.dt_s)
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        # atomic replace: concurrent workers never see a half-written file
        with tempfile.NamedTemporaryFile(dir=path.parent, suffix=".npy", delete=False) as f:
            np.save(f, sched)
        os.replace(f.name, path)
    except OSError:
        pass  # a read-only home is fine: the schedule is then recomputed per process
    sched = np.asarray(sched, dtype=float)
    sched.flags.writeable = False
    return sched


def _score_mask(case: StudyCase, profile: GuidanceProfile) -> np.ndarray:
    dt = case.simulation.dt_s
    t = np.arange(case.simulation.n_steps) * dt
    mask = np.zeros(t.shape, dtype=bool)
    settle = case.controller.settling_s
    for i, (start, end) in enumerate(profile.observation_windows()):
        # the first phase starts at rest on the reference: nothing to settle
        lo = start + (settle if i > 0 else 0.0)
        mask |= (t >= lo - 1e-9) & (t < end - 1e-9)
    mask.flags.writeable = False
    return mask


#: The case sections a scenario depends on: guidance, RCS schedule, controller, scoring.
SCENARIO_SECTIONS = ("simulation", "spacecraft", "thrusters", "sensors", "guidance", "controller")


@per_case(SCENARIO_SECTIONS)
def scenario_for(case: StudyCase) -> Scenario:
    """Return the scenario of a case, computing it on first use (then cached).

    Parameters
    ----------
    case : StudyCase
        The study case.

    Returns
    -------
    Scenario
        Guidance profile, RCS schedule, controller and scoring mask.
    """
    profile = guidance_profile(case)
    return Scenario(
        guidance=profile,
        schedule=_schedule(case, profile),
        controller=design_attitude_controller(case),
        score_mask=_score_mask(case, profile),
    )
