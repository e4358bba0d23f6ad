"""Which reconstructed values the thesis' own printed results support (issue 11).

The thesis text lost most powers of ten and the row labels of Table 5.3; the study case
fills them in (``[reconstructed]`` of ``aocs/data/study_case.toml``). This module moves
the reconstructions that can change FDI results one at a time to the alternatives the
thesis' text and layout allow, redoes the GLR calibration for each (the thresholds
depend on the noise), runs both Monte Carlo campaigns on the same seeds, and measures a
distance to the thesis' printed results, stated here before any alternative was run.

The distance
------------
Each printed result the study case can be compared with is a *term* with a z-score,
``z = (ours - thesis) / sqrt(s_ours^2 + s_thesis^2)``, its difference in units of the
two results' standard errors:

* Tables 5.4 and 5.5, per case (the six faults and the fault-free case): detection,
  equipment isolation and false alarm in %, with ``s`` from the 95 % Wilson interval
  (half its width / 1.96) of each side (the thesis: 150 runs per case); the mean
  detection time with ``s = std / sqrt(n_detected)`` of each side (the thesis' "σ" row),
  each time's variance raised by ``Δt²/12`` (both simulations know it to a 0.1-s step).
  A detection-time term is left out when either side has fewer than two detected runs.
* The LOE miss boundary (5.4.1, "the miss-detected cases are the ones [with] m < 0.085"):
  the share of missed LOE runs below m = 0.085 (thesis 100 % of the 19 missed runs of
  its 12.67 %) and the share of detected LOE runs at or above it (thesis 131 of 131),
  first campaign.
* The alarm-free inertia ranges of 5.4.2: the share of alarm-free fault-free uncertain
  runs among those whose three inertia errors lie inside the thesis' ranges
  ([-7, 7] %, [-10, 7] %, [-7, 10] %); the thesis' reading is 100 %, counted on the 101
  of its 150 runs expected inside them at σ = 5 %.
* App. B.1: the share of 10 000 random RCS commands within the 1 % criterion, with the
  thrust noise on (thesis 99.97 %), Wilson on both sides.
* App. B.2: the mean share of samples inside ±3σ over the variables of Table B.2 (true
  errors) and of Table B.3 (innovations) on one fault-free run (seed
  :data:`aocs.thesis.SAMPLE_SEED`), with ``s`` the spread (standard deviation) of the
  thesis' own values in that table, what the thesis treats as one result.

The distance of a case is the root mean square of its z over the terms defined for it,
``D = sqrt(mean z^2)``; :func:`distances` also gives it per group of terms
(:data:`TERM_GROUPS`). An alternative is *supported against today's value* when it
lowers the sum of z^2 by at least :data:`DECISIVE_CHI2` (6.63, the 99 % point of χ² with
one degree of freedom: a likelihood ratio of about 28 if the terms were independent
Gaussians, which they are only roughly) without raising the validation group's.

Terms a value cannot change are known from the model's structure and skipped in the
run: the misalignments enter neither the first campaign nor the fault-free run of B.2
(their alternatives reuse today's rows there) nor the calibration (its fingerprint
excludes the uncertainties, so they keep the shipped one); B.1 depends only on the
thruster section. The first campaign's fault-free false alarm is held near 0 % by the
calibration's margin, whatever the noise.

Runs per case
-------------
:data:`PLAN`: 20 leakage and 30 LOE runs and 5 of each other case in the first campaign
(LOE: about 5 of 30 fall below the thesis' boundary), 20 fault-free runs and 5 of each
fault in the second; every alternative uses the same seeds (run indices ``0..n-1`` of
the seed-2019 study), so alternatives differ by their values, not by their draws. At
20 runs a Wilson interval is at most ±20 percentage points wide: enough to tell the
thesis' 25 % fault-free false alarms from today's 100 %, and 87 % LOE detection from
100 % on the same 30 runs. It is a screening design; a value it supports is confirmed
on the full 150-run study before it becomes the default.
"""

from __future__ import annotations

import argparse
import itertools
import json
import math
import time
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

from aocs._cache import PACKAGE_DIR
from aocs._validate import InstanceOf, Integer, NonEmptyPath, check_parameters
from aocs.fdi.calibration import (
    Calibration,
    calibration_key,
    default_calibration,
    load_calibration,
)
from aocs.fdi.consistency import consistency_table
from aocs.model.case import StudyCase, load_case
from aocs.model.faults import FAULT_KINDS, Fault
from aocs.model.rcs.verification import monte_carlo_cycles, verification_summary
from aocs.montecarlo import campaign, metrics, reference_study
from aocs.montecarlo.calibrate import calibrate
from aocs.simulation import simulate
from aocs.thesis import (
    ALARM_FREE_RANGES,
    CONSISTENCY_PCT,
    RCS_PASS_FRACTION,
    SAMPLE_SEED,
    result_tables,
)

__all__ = [
    "Alternative",
    "PLAN",
    "BASELINE",
    "DECISIVE_CHI2",
    "TERM_GROUPS",
    "alternatives",
    "combination",
    "COMBINATIONS",
    "run_alternative",
    "distance_terms",
    "distances",
    "against_today",
    "decisions",
    "study",
    "load_terms",
    "reference_study_terms",
    "uniform_plan",
    "SHIPPED_TERMS",
    "SHIPPED_CONFIRMATION",
    "main",
]

#: Name of today's study case among the alternatives.
BASELINE = "today"
#: Campaign seed of every run of the study (the reference study's, so today's rows are
#: the shipped ones).
SEED = 2019
#: Runs per case: ``PLAN[uncertain][kind]`` (see the module docstring for why).
PLAN: dict[bool, dict[str, int]] = {
    False: {
        "none": 5,
        "leakage": 20,
        "loe": 30,
        "stuck_closed": 5,
        "stuck_open": 5,
        "rw_friction": 5,
        "rw_tachometer": 5,
    },
    True: {
        "none": 20,
        "leakage": 5,
        "loe": 5,
        "stuck_closed": 5,
        "stuck_open": 5,
        "rw_friction": 5,
        "rw_tachometer": 5,
    },
}
#: The study's terms as shipped with the package (``aocs reconstruction`` with
#: :data:`PLAN`), read by :func:`load_terms` when no study folder holds them.
SHIPPED_TERMS = PACKAGE_DIR / "data" / "reconstruction_terms.csv"
#: The full 150-run reference study scored by the distance, before (the ``spec`` variant)
#: and after the decision (the default), :func:`reference_study_terms` of each.
SHIPPED_CONFIRMATION = PACKAGE_DIR / "data" / "reconstruction_confirmation.csv"
#: The second stage: combinations run after the one-at-a-time study showed that the
#: star trackers' misalignment masks every other value in the second campaign (an alarm
#: at arming in all fault-free runs). With the tracker noise ten times today's (the one
#: single value that removes it), each value that could let the rate residuals tolerate
#: the inertia errors (more measurement or process noise, another friction random walk),
#: and every assignment of Table 5.3 that keeps the trackers' misalignment at 0.001°
#: (with ten times the noise, 0.01° on the trackers is again five noise σ, today's ratio);
#: and the two values the first stage found decisive (tracker noise, thrust noise), together.
#: A combination is judged against the tracker noise alone (``decisions(terms,
#: reference="star_tracker_noise_x10")``) by the same rule as the first stage.
COMBINATIONS = tuple(
    f"star_tracker_noise_x10+{name}"
    for name in (
        "thrust_noise_div10",
        "rmu_noise_x10",
        "rmu_noise_per_root_hz",
        "thrust_noise_x10",
        "wheel_torque_noise_x10",
        "friction_random_walk_4e-5",
        "friction_random_walk_4e-3",
        "misalignment_0.001_0.1_0.01_0.5",
        "misalignment_0.001_0.1_0.5_0.01",
        "misalignment_0.001_0.01_0.5_0.1",
        "misalignment_0.001_0.5_0.01_0.1",
        "misalignment_0.001_0.5_0.1_0.01",
    )
)
#: Sum of z^2 an alternative must remove to count as supported (χ²₁ at 99 %).
DECISIVE_CHI2 = 6.63
#: Groups of terms reported as sub-distances.
TERM_GROUPS = ("table_5_4", "table_5_5", "detection_time", "loe_boundary", "validation")

_THESIS_RUNS = 150
_LOE_BOUNDARY = 0.085
_THESIS_LOE_MISSED = 19  # 12.67 % of 150, all below the boundary (5.4.1)
_THESIS_LOE_DETECTED = 131
_THESIS_RUNS_IN_BOX = 101  # 150 x P(inside the alarm-free ranges) at sigma 5 %
_B1_COMMANDS = 10_000
_Z95 = 1.959963984540054
_CAMPAIGN_NAMES = {False: "no_uncertainty", True: "uncertainty"}
_MISALIGNMENT_KEYS = (
    "uncertainty.star_tracker_misalignment_deg",
    "uncertainty.rmu_misalignment_deg",
    "uncertainty.wheel_misalignment_deg",
    "uncertainty.thruster_misalignment_deg",
)


@dataclass(frozen=True)
class Alternative:
    """One reconstructed value (or one Table 5.3 assignment) set to an alternative.

    Attributes
    ----------
    name : str
        Short identifier, also the alternative's results folder.
    parameter : str
        The reconstruction it varies (a ``section.key`` of the study case, or
        ``uncertainty.misalignment_assignment``).
    changes : Mapping[str, Any]
        ``section.key`` -> value, applied with :meth:`StudyCase.with_values`.
    source : str
        Where the alternative comes from in the thesis' text or layout.
    """

    name: str
    parameter: str
    changes: Mapping[str, Any] = field(default_factory=dict)
    source: str = ""

    @property
    def uncertainty_only(self) -> bool:
        """Whether it changes only the second campaign's uncertainties."""
        return bool(self.changes) and all(k.startswith("uncertainty.") for k in self.changes)

    @property
    def thrusters_changed(self) -> bool:
        """Whether it changes the thruster model (the only input of App. B.1)."""
        return any(k.startswith("thrusters.") for k in self.changes)


def _scaled(value: Any, factor: float) -> Any:
    if isinstance(value, (list, tuple, np.ndarray)):
        return [float(f"{v * factor:.6g}") for v in value]
    return float(f"{value * factor:.6g}")


def alternatives(case: StudyCase | None = None) -> list[Alternative]:
    """Today's case and every alternative of the study, today's first.

    The lost exponents (rate unit, star tracker, thrust and wheel torque noise, ζ_v)
    get the powers of ten either side of today's value. The rate unit also gets its
    value read as a noise density per √Hz at the 10-Hz sampling (5.7e-8 · √10), the
    reading that puts the innovation's 3σ at the ±5e-7 rad/s axis of Fig. B.10. The
    friction random walk, printed "4 · 10^?" N m in Table 5.1 and tuned today to 6e-4,
    gets 4e-5 (the spec's start), 4e-4 and 4e-3. The four misalignment σ of Table 5.3
    (0.1°, 0.001°, 0.01°, 0.5°) lost their row labels and share one unit; the 5 % of the
    inertia is the only percentage, so every one of the 24 assignments of the four
    angles to star trackers, rate unit, wheels and thrusters is allowed by the layout.

    Parameters
    ----------
    case : StudyCase, optional
        The case whose values are varied; the shipped one when omitted.

    Returns
    -------
    list of Alternative
    """
    case = load_case() if case is None else case
    out = [Alternative(BASELINE, "", {}, "the shipped study case")]

    def powers(key: str, value: Any, label: str) -> None:
        for factor, tag in ((0.1, "div10"), (10.0, "x10")):
            out.append(
                Alternative(
                    f"{label}_{tag}",
                    key,
                    {key: _scaled(value, factor)},
                    "Table 5.1 lost the exponent: the power of ten "
                    + ("below" if factor < 1 else "above"),
                )
            )

    powers("sensors.rmu_noise_rad_s", case.sensors.rmu_noise_rad_s, "rmu_noise")
    out.append(
        Alternative(
            "rmu_noise_per_root_hz",
            "sensors.rmu_noise_rad_s",
            {"sensors.rmu_noise_rad_s": _scaled(case.sensors.rmu_noise_rad_s, math.sqrt(10.0))},
            "5.7e-8 read as rad/s/√Hz at 10 Hz: 3σ of the innovation at Fig. B.10's ±5e-7 axis",
        )
    )
    powers(
        "sensors.star_tracker_noise_rad",
        list(case.sensors.star_tracker_noise_rad),
        "star_tracker_noise",
    )
    powers("thrusters.force_noise_N", case.thrusters.force_noise_N, "thrust_noise")
    powers("wheels.torque_noise_Nm", case.wheels.torque_noise_Nm, "wheel_torque_noise")
    for value, tag in ((4e-5, "4e-5"), (4e-4, "4e-4"), (4e-3, "4e-3")):
        out.append(
            Alternative(
                f"friction_random_walk_{tag}",
                "fdi.friction_random_walk_Nm",
                {"fdi.friction_random_walk_Nm": value},
                "Table 5.1 prints 4 · 10^? N m; today's 6e-4 is tuned"
                + (" (4e-5 is the spec's starting value)" if value == 4e-5 else ""),
            )
        )
    powers("wheels.viscous_friction_Nm", case.wheels.viscous_friction_Nm, "zeta_v")
    today = tuple(
        float(getattr(case.uncertainty, k.partition(".")[2])) for k in _MISALIGNMENT_KEYS
    )
    for perm in itertools.permutations(sorted(today)):
        if perm == today:
            continue
        name = "misalignment_" + "_".join(f"{v:g}" for v in perm)
        out.append(
            Alternative(
                name,
                "uncertainty.misalignment_assignment",
                dict(zip(_MISALIGNMENT_KEYS, perm, strict=True)),
                "Table 5.3 lost its row labels: star tracker, RMU, wheel, thruster σ "
                + ", ".join(f"{v:g}°" for v in perm),
            )
        )
    return out


def combination(names: Sequence[str], case: StudyCase | None = None) -> Alternative:
    """Several alternatives of different reconstructions at once (``"a+b"``).

    One value at a time cannot show a value whose effect another mechanism masks: in
    the second campaign the star trackers' misalignment raises an alarm at arming in
    every run, whatever the rate unit's noise. A combination shows what the masked
    value does once the masking one is moved.

    Parameters
    ----------
    names : sequence of str
        Names of :func:`alternatives` (not today's), each varying another reconstruction.
    case : StudyCase, optional
        The case they change; the shipped one when omitted.

    Returns
    -------
    Alternative
        Named ``"+".join(names)``, its parameter the ``"+"``-joined parameters.

    Raises
    ------
    ValueError
        For an unknown name (listing the allowed), fewer than two names, or two that
        vary the same reconstruction.
    """
    every = {a.name: a for a in alternatives(case) if a.name != BASELINE}
    names = [str(n) for n in names]
    unknown = [n for n in names if n not in every]
    if unknown or len(names) < 2:
        raise ValueError(
            f"a combination needs two or more of {', '.join(every)}; got {'+'.join(names)!r}"
        )
    parts = [every[n] for n in names]
    parameters = [a.parameter for a in parts]
    if len(set(parameters)) < len(parameters):
        raise ValueError(f"{'+'.join(names)!r} varies one reconstruction twice")
    changes: dict[str, Any] = {}
    for a in parts:
        changes.update(a.changes)
    return Alternative(
        "+".join(names),
        "+".join(parameters),
        changes,
        "combination: " + "; ".join(a.source for a in parts),
    )


# ------------------------------------------------------------------ running the cases


def _calibration_for(
    alt: Alternative, case: StudyCase, out_dir: Path, workers: int | None
) -> Calibration:
    """The shipped calibration of the case, or the one made for it (kept on disk).

    The shipped one serves the default case, its variants and any alternative that
    changes only the uncertainties. A calibration stored for another alternative of the
    study with the same :func:`~aocs.fdi.calibration.calibration_key` is the same
    calibration: it is reused.
    """
    key = calibration_key(case)
    shipped = default_calibration(case)
    if shipped.provenance.get("case_fingerprint") == key:  # the default or a shipped variant
        return shipped
    for path in sorted(out_dir.glob("*/calibration.json")):
        stored = load_calibration(path)
        if stored.provenance.get("case_fingerprint") == key:
            return stored
    cal = calibrate(50, case, workers=workers)
    folder = out_dir / alt.name
    folder.mkdir(parents=True, exist_ok=True)
    cal.to_json(folder / "calibration.json")
    return cal


def _plan_rows(
    uncertain: bool,
    plan: Mapping[bool, Mapping[str, int]],
    case: StudyCase,
    calibration: Calibration,
    out_dir: Path,
    workers: int | None,
    progress: bool,
) -> pd.DataFrame:
    frames = [
        campaign.run(
            kind,
            n,
            uncertain,
            SEED,
            case=case,
            calibration=calibration,
            out_dir=out_dir,
            workers=workers,
            progress=progress,
        )
        for kind, n in plan[uncertain].items()
        if n > 0
    ]
    return pd.concat(frames, ignore_index=True)


def _subset(rows: pd.DataFrame, plan: Mapping[str, int]) -> pd.DataFrame:
    keep = np.zeros(len(rows), dtype=bool)
    for kind, n in plan.items():
        keep |= (rows["kind"] == kind).to_numpy() & (rows["run_index"] < n).to_numpy()
    return rows[keep].reset_index(drop=True)


def _shipped_rows(
    uncertain: bool, plan: Mapping[str, int], case: StudyCase
) -> pd.DataFrame | None:
    """The case's rows from the shipped study, if it was made by this code for this case."""
    state = reference_study.status()
    if not state.matches or state.manifest["fingerprints"]["case"] != case.fingerprint()[:16]:
        return None
    rows = campaign.load(reference_study.campaign_folder(False), SEED, uncertain)
    rows = _subset(rows, plan)
    counts = rows.groupby("kind").size()
    if any(counts.get(k, 0) < n for k, n in plan.items() if n > 0):
        return None
    return rows


def validation_checks(case: StudyCase, calibration: Calibration) -> dict[str, float]:
    """App. B.1 pass share and the App. B.2 consistency means of one case.

    Parameters
    ----------
    case : StudyCase
        The study case.
    calibration : Calibration
        Its GLR calibration (the consistency run is a full FDI run).

    Returns
    -------
    dict
        ``b1_pass_pct`` (10 000 random commands with thrust noise, seed 2019),
        ``b2_true_error_pct`` and ``b3_innovation_pct`` (means over the variables of
        Tables B.2 and B.3 on the fault-free run of seed :data:`SAMPLE_SEED`).
    """
    cycles = monte_carlo_cycles(_B1_COMMANDS, case, seed=SEED, noise=True)
    b1 = 100.0 * float(verification_summary(cycles).attrs["pass_fraction"])
    run = simulate(Fault("none"), seed=SAMPLE_SEED, case=case, calibration=calibration)
    table = consistency_table(run.to_frame(), case.fdi.arm_after_s)
    return {
        "b1_pass_pct": b1,
        "b2_true_error_pct": float(table.loc[table["table"] == "B.2", "within_pct"].mean()),
        "b3_innovation_pct": float(table.loc[table["table"] == "B.3", "within_pct"].mean()),
    }


def run_alternative(
    alt: Alternative,
    out_dir: str | Path,
    *,
    plan: Mapping[bool, Mapping[str, int]] = PLAN,
    case: StudyCase | None = None,
    workers: int | None = None,
    progress: bool = False,
    baseline: Mapping[str, Any] | None = None,
    same_model: Mapping[str, Any] | None = None,
) -> dict[str, Any]:
    """Calibrate, run both campaigns and the validation checks of one alternative.

    Everything is kept under ``<out_dir>/<alt.name>/`` (the calibration, the campaign
    rows in :func:`aocs.montecarlo.campaign.run`'s layout, ``validation.json``), so an
    interrupted study resumes where it stopped and loses no finished run.

    Parameters
    ----------
    alt : Alternative
        The alternative (:func:`alternatives`).
    out_dir : str or Path
        Folder of the study.
    plan : mapping, default :data:`PLAN`
        Runs per case, ``plan[uncertain][kind]``.
    case : StudyCase, optional
        The case the alternative changes; the shipped one when omitted.
    workers : int, optional
        Worker processes (default: all cores).
    progress : bool, default False
        Show the campaigns' progress.
    baseline : mapping, optional
        Today's result (this function's return for :data:`BASELINE`); App. B.1 is taken
        from it when the thrusters are unchanged.
    same_model : mapping, optional
        The result of an alternative whose case differs from this one's only in the
        second campaign's uncertainties (equal :func:`aocs.fdi.calibration.calibration_key`):
        its calibration, first-campaign rows and validation checks are this one's too
        (none of them reads the uncertainties).

    Returns
    -------
    dict
        ``calibration``, ``nominal`` and ``uncertain`` (campaign rows) and
        ``validation`` (:func:`validation_checks`).
    """
    base = load_case() if case is None else case
    case = base.with_values(alt.changes)
    folder = Path(out_dir) / alt.name
    if same_model is not None:
        calibration = same_model["calibration"]
    else:
        calibration = _calibration_for(alt, case, Path(out_dir), workers)
    result: dict[str, Any] = {"calibration": calibration}
    for uncertain in (False, True):
        label = "uncertain" if uncertain else "nominal"
        rows = None
        if same_model is not None and not uncertain:
            rows = same_model["nominal"]
        elif not alt.changes:
            rows = _shipped_rows(uncertain, plan[uncertain], case)
        if rows is None:
            rows = _plan_rows(uncertain, plan, case, calibration, folder, workers, progress)
        result[label] = rows
    path = folder / "validation.json"
    if same_model is not None:
        validation = dict(same_model["validation"])
    elif path.exists():
        validation = json.loads(path.read_text())
    else:
        validation = validation_checks(case, calibration)
        if baseline is not None and not alt.thrusters_changed:
            validation["b1_pass_pct"] = baseline["validation"]["b1_pass_pct"]
        folder.mkdir(parents=True, exist_ok=True)
        path.write_text(json.dumps(validation, indent=1))
    result["validation"] = validation
    return result


# ------------------------------------------------------------------ the distance


def _wilson_se(successes: float, n: float) -> float:
    lo, hi = metrics.wilson_interval(int(round(successes)), int(n))
    return 100.0 * (hi - lo) / (2.0 * _Z95)


def _share_term(
    group: str,
    term: str,
    k: int,
    n: int,
    k_thesis: int,
    n_thesis: int,
    thesis_pct: float | None = None,
) -> dict[str, Any]:
    """A percentage term; the thesis' printed value when given, its count for the error."""
    ours = 100.0 * k / n if n else float("nan")
    thesis = 100.0 * k_thesis / n_thesis if thesis_pct is None else float(thesis_pct)
    s = math.hypot(_wilson_se(k, n), _wilson_se(k_thesis, n_thesis)) if n else float("nan")
    return {
        "group": group,
        "term": term,
        "ours": ours,
        "thesis": thesis,
        "n": n,
        "z": (ours - thesis) / s if n else float("nan"),
    }


def distance_terms(
    nominal: pd.DataFrame,
    uncertain: pd.DataFrame,
    validation: Mapping[str, float],
    thesis: pd.DataFrame | None = None,
    dt_s: float = 0.1,
) -> pd.DataFrame:
    """Every term of the distance to the thesis (module docstring) for one case.

    Parameters
    ----------
    nominal, uncertain : pandas.DataFrame
        Campaign rows of the first and second campaign
        (:func:`aocs.montecarlo.campaign.run`).
    validation : mapping
        :func:`validation_checks` of the case.
    thesis : pandas.DataFrame, optional
        :func:`aocs.thesis.result_tables` (read when omitted).
    dt_s : float, default 0.1
        Simulation step of both sides (the thesis': 0.1 s); a detection time is known
        to a step, which adds ``dt_s**2 / 12`` to its variance.

    Returns
    -------
    pandas.DataFrame
        One row per term: ``group`` (:data:`TERM_GROUPS`), ``term``, ``ours``,
        ``thesis``, ``n`` (our runs behind it) and ``z`` (NaN when undefined).
    """
    thesis = result_tables() if thesis is None else thesis
    dt_s = float(dt_s)
    terms: list[dict[str, Any]] = []
    for second, rows in ((False, nominal), (True, uncertain)):
        cname = _CAMPAIGN_NAMES[second]
        group = "table_5_5" if second else "table_5_4"
        summary = metrics.case_summary(rows)
        ok = rows[rows["status"] == "ok"]
        for kind in FAULT_KINDS:
            ref = thesis[(thesis["campaign"] == cname) & (thesis["case"] == kind)]
            if kind not in summary.index:
                continue
            if ref.empty:  # the thesis' first campaign prints no fault-free row
                ref = pd.DataFrame([{"false_alarm_pct": 0.0}])
            ours = summary.loc[kind]
            n = int((ok["kind"] == kind).sum())
            for index in ("detection_pct", "equipment_isolation_pct", "false_alarm_pct"):
                t = float(ref.iloc[0].get(index, float("nan")))
                if math.isnan(t) or math.isnan(float(ours[index])):
                    continue
                k = float(ours[index]) * n / 100.0
                row = _share_term(
                    group,
                    f"{cname}.{kind}.{index}",
                    round(k),
                    n,
                    round(t * _THESIS_RUNS / 100.0),
                    _THESIS_RUNS,
                    t,
                )
                row["ours"] = float(ours[index])
                terms.append(row)
            t_mean = float(ref.iloc[0].get("detection_time_mean_s", float("nan")))
            if math.isnan(t_mean):
                continue
            times = (
                ok.loc[(ok["kind"] == kind) & ok["detected"].astype(bool), "detection_time_s"]
                .astype(float)
                .dropna()
            )
            n_t = round(float(ref.iloc[0]["detection_pct"]) * _THESIS_RUNS / 100.0)
            z = float("nan")
            if len(times) >= 2 and n_t >= 2:
                # Both simulations know a detection time only to a step: rounding adds
                # dt^2/12 to each time's variance.
                step_var = dt_s**2 / 12.0
                se = math.sqrt(
                    (times.var(ddof=1) + step_var) / len(times)
                    + (float(ref.iloc[0]["detection_time_std_s"]) ** 2 + step_var) / n_t
                )
                z = (times.mean() - t_mean) / se if se > 0 else float("nan")
            terms.append(
                {
                    "group": "detection_time",
                    "term": f"{cname}.{kind}.detection_time_mean_s",
                    "ours": float(times.mean()) if len(times) else float("nan"),
                    "thesis": t_mean,
                    "n": len(times),
                    "z": z,
                }
            )
    loe = nominal[(nominal["kind"] == "loe") & (nominal["status"] == "ok")]
    below = loe["magnitude"].astype(float) < _LOE_BOUNDARY
    missed = loe["missed"].astype(bool)
    detected = loe["detected"].astype(bool)
    terms.append(
        _share_term(
            "loe_boundary",
            "loe.missed_below_0.085_pct",
            int((missed & below).sum()),
            int(below.sum()),
            _THESIS_LOE_MISSED,
            _THESIS_LOE_MISSED,
        )
    )
    terms.append(
        _share_term(
            "loe_boundary",
            "loe.detected_from_0.085_pct",
            int((detected & ~below).sum()),
            int((~below).sum()),
            _THESIS_LOE_DETECTED,
            _THESIS_LOE_DETECTED,
        )
    )
    free = uncertain[(uncertain["kind"] == "none") & (uncertain["status"] == "ok")]
    inside = np.ones(len(free), dtype=bool)
    for axis, (lo, hi) in ALARM_FREE_RANGES.items():
        err = free[f"inertia_{axis}_rel_error"].astype(float).to_numpy()
        inside &= (err >= lo) & (err <= hi)
    alarm_free = ~free["false_alarm"].astype(bool).to_numpy()
    terms.append(
        _share_term(
            "table_5_5",
            "uncertainty.none.alarm_free_inside_ranges_pct",
            int((alarm_free & inside).sum()),
            int(inside.sum()),
            _THESIS_RUNS_IN_BOX,
            _THESIS_RUNS_IN_BOX,
        )
    )
    k_b1 = round(validation["b1_pass_pct"] * _B1_COMMANDS / 100.0)
    terms.append(
        _share_term(
            "validation",
            "b1.pass_pct",
            k_b1,
            _B1_COMMANDS,
            round(RCS_PASS_FRACTION * _B1_COMMANDS),
            _B1_COMMANDS,
        )
    )
    for key, table, label in (
        ("b2_true_error_pct", "B.2", "b2.true_error_pct"),
        ("b3_innovation_pct", "B.3", "b3.innovation_pct"),
    ):
        ref = np.array(
            [v for k, v in CONSISTENCY_PCT.items() if _consistency_table_of(k) == table]
        )
        ours = float(validation[key])
        terms.append(
            {
                "group": "validation",
                "term": label,
                "ours": ours,
                "thesis": float(ref.mean()),
                "n": 1,
                "z": (ours - ref.mean()) / ref.std(ddof=1),
            }
        )
    return pd.DataFrame(terms)


def _consistency_table_of(variable: str) -> str:
    """``B.3`` for the innovations (rate unit, tachometers), ``B.2`` for the true errors."""
    return "B.3" if variable.startswith(("rmu_", "tacho")) else "B.2"


def _rms(z: pd.Series) -> float:
    z = z.dropna()
    return float(np.sqrt(np.mean(z**2))) if len(z) else float("nan")


def distances(terms: pd.DataFrame) -> pd.DataFrame:
    """Distance to the thesis per alternative, in all and per group of terms.

    Parameters
    ----------
    terms : pandas.DataFrame
        :func:`distance_terms` rows of several alternatives, with a column
        ``alternative`` (and ``parameter``).

    Returns
    -------
    pandas.DataFrame
        Index ``alternative`` (in the order of ``terms``); columns ``parameter``,
        ``distance`` (RMS of z over the defined terms), ``chi2`` (their sum of z²),
        ``n_terms`` and ``distance_<group>`` for each of :data:`TERM_GROUPS`.
    """
    out = []
    for name, sub in terms.groupby("alternative", sort=False):
        row = {
            "alternative": name,
            "parameter": sub["parameter"].iloc[0] if "parameter" in sub else "",
            "distance": _rms(sub["z"]),
            "chi2": float((sub["z"].dropna() ** 2).sum()),
            "n_terms": int(sub["z"].notna().sum()),
        }
        for group in TERM_GROUPS:
            row[f"distance_{group}"] = _rms(sub.loc[sub["group"] == group, "z"])
        out.append(row)
    return pd.DataFrame(out).set_index("alternative")


def against_today(terms: pd.DataFrame, reference: str = BASELINE) -> pd.DataFrame:
    """Each alternative's sum of z² beside today's, on the terms defined for both.

    A detection time that one of the two cannot define (fewer than two detected runs) is
    left out of both sums, so they compare like with like.

    Parameters
    ----------
    terms : pandas.DataFrame
        :func:`distance_terms` rows with ``alternative`` and ``parameter`` columns,
        including :data:`BASELINE`.
    reference : str, default :data:`BASELINE`
        The alternative that stands for "today" (e.g. a value already decided, to judge
        the combinations built on it).

    Returns
    -------
    pandas.DataFrame
        Index ``alternative`` (every one but the reference); columns ``parameter``,
        ``chi2_today``, ``chi2``, ``delta_chi2`` (today's minus the alternative's:
        positive when the alternative is closer to the thesis), ``validation_chi2_today``,
        ``validation_chi2`` and ``n_shared``.
    """
    if reference not in set(terms["alternative"]):
        raise ValueError(f"reference {reference!r} is not among the terms' alternatives")
    base = terms[terms["alternative"] == reference].set_index("term")
    rows = []
    others = terms[terms["alternative"] != reference]
    for name, alt in others.groupby("alternative", sort=False):
        z_alt = alt.set_index("term")["z"].reindex(base.index)
        shared = base["z"].notna() & z_alt.notna()
        z_base, z_alt = base.loc[shared, "z"], z_alt[shared]
        val = base.loc[shared, "group"] == "validation"
        c_base, c_alt = float((z_base**2).sum()), float((z_alt**2).sum())
        rows.append(
            {
                "alternative": name,
                "parameter": alt["parameter"].iloc[0],
                "chi2_today": c_base,
                "chi2": c_alt,
                "delta_chi2": c_base - c_alt,
                "validation_chi2_today": float((z_base[val] ** 2).sum()),
                "validation_chi2": float((z_alt[val] ** 2).sum()),
                "n_shared": int(shared.sum()),
            }
        )
    return pd.DataFrame(rows).set_index("alternative")


def decisions(terms: pd.DataFrame, reference: str = BASELINE) -> pd.DataFrame:
    """For each reconstruction, the value closest to the thesis, and whether it is decisive.

    Parameters
    ----------
    terms : pandas.DataFrame
        :func:`distance_terms` rows with ``alternative`` and ``parameter`` columns,
        including :data:`BASELINE`.
    reference : str, default :data:`BASELINE`
        The alternative the others are judged against (:func:`against_today`).

    Returns
    -------
    pandas.DataFrame
        Index ``parameter``; columns ``best`` (the alternative with the largest
        :func:`against_today` ``delta_chi2``, or the reference when none is closer),
        ``delta_chi2`` (0 for today), ``validation_delta_chi2`` (today's validation sum
        of z² minus the best's) and ``decisive`` (``delta_chi2 >= DECISIVE_CHI2`` and
        the validation group not farther from the thesis).
    """
    table = against_today(terms, reference)
    rows = []
    for parameter, sub in table.groupby("parameter", sort=False):
        top = sub["delta_chi2"].idxmax()
        delta = float(sub.loc[top, "delta_chi2"])
        v_delta = float(sub.loc[top, "validation_chi2_today"] - sub.loc[top, "validation_chi2"])
        closer = delta > 0
        rows.append(
            {
                "parameter": parameter,
                "best": top if closer else reference,
                "delta_chi2": delta if closer else 0.0,
                "validation_delta_chi2": v_delta if closer else 0.0,
                "decisive": bool(closer and delta >= DECISIVE_CHI2 and v_delta >= -1e-9),
            }
        )
    return pd.DataFrame(rows).set_index("parameter")


def study(
    out_dir: str | Path = "results/reconstruction",
    *,
    names: Sequence[str] | None = None,
    plan: Mapping[bool, Mapping[str, int]] = PLAN,
    case: StudyCase | None = None,
    workers: int | None = None,
    progress: bool = False,
    log: bool = True,
) -> pd.DataFrame:
    """Run the sensitivity study (or read what is stored) and return every term.

    Parameters
    ----------
    out_dir : str or Path, default "results/reconstruction"
        Folder of the study; each alternative in its own subfolder. ``terms.csv`` and
        ``distances.csv`` are written there at the end.
    names : sequence of str, optional
        Alternatives to run (names of :func:`alternatives`, or ``"a+b"`` for a
        :func:`combination`); all single alternatives and :data:`COMBINATIONS` when
        omitted. Today's case is always included.
    plan : mapping, default :data:`PLAN`
        Runs per case, ``plan[uncertain][kind]``.
    case : StudyCase, optional
        The case that stands for "today" and whose values the alternatives vary (e.g.
        ``load_case(variant=...)``); the shipped default when omitted.
    workers : int, optional
        Worker processes (default: all cores).
    progress : bool, default False
        Show each campaign's progress bar.
    log : bool, default True
        Print one line per finished alternative.

    Returns
    -------
    pandas.DataFrame
        :func:`distance_terms` of every alternative, with columns ``alternative`` and
        ``parameter``.

    Raises
    ------
    ValueError
        Before any run, for a name that is not an alternative (the message lists them) or
        a bad plan.
    """
    checked = check_parameters(
        {"out_dir": out_dir, "workers": workers, "case": case},
        {
            "out_dir": NonEmptyPath(),
            "workers": [None, Integer(1)],
            "case": [None, InstanceOf(StudyCase, "a StudyCase")],
        },
    )
    out = Path(checked["out_dir"])
    base_case = load_case() if case is None else case
    every = alternatives(base_case)
    if names is None:
        every = every + [combination(n.split("+"), base_case) for n in COMBINATIONS]
    else:
        singles = [n for n in names if "+" not in n]
        known = {a.name for a in every}
        unknown = [n for n in singles if n not in known]
        if unknown:
            raise ValueError(
                f"unknown alternative(s) {', '.join(map(repr, unknown))}; allowed: "
                + ", ".join(a.name for a in every)
                + ", or several of them joined by '+'"
            )
        combined = [combination(n.split("+"), base_case) for n in names if "+" in n]
        every = [a for a in every if a.name == BASELINE or a.name in singles] + combined
    for uncertain in (False, True):
        kinds = plan.get(uncertain) if isinstance(plan, Mapping) else None
        if (
            not isinstance(kinds, Mapping)
            or not set(kinds) <= set(FAULT_KINDS)
            or any(not isinstance(n, int) or isinstance(n, bool) or n < 0 for n in kinds.values())
        ):
            raise ValueError(
                "plan must map False and True to {kind: runs >= 0} with kinds among "
                + ", ".join(FAULT_KINDS)
            )
    thesis = result_tables()
    frames = []
    baseline = None
    by_model: dict[str, dict[str, Any]] = {}
    for alt in every:
        t0 = time.perf_counter()
        model = calibration_key(base_case.with_values(alt.changes))
        result = run_alternative(
            alt,
            out,
            plan=plan,
            case=base_case,
            workers=workers,
            progress=progress,
            baseline=baseline,
            same_model=by_model.get(model),
        )
        by_model.setdefault(model, result)
        if alt.name == BASELINE:
            baseline = result
        terms = distance_terms(
            result["nominal"], result["uncertain"], result["validation"], thesis
        )
        terms.insert(0, "alternative", alt.name)
        terms.insert(1, "parameter", alt.parameter)
        frames.append(terms)
        out.mkdir(parents=True, exist_ok=True)
        pd.concat(frames, ignore_index=True).to_csv(out / "terms.csv", index=False)
        if log:
            print(
                f"{alt.name}: distance {_rms(terms['z']):.2f} ({time.perf_counter() - t0:.0f} s)",
                flush=True,
            )
    every_term = pd.concat(frames, ignore_index=True)
    distances(every_term).to_csv(out / "distances.csv")
    return every_term


def uniform_plan(runs_per_case: int) -> dict[bool, dict[str, int]]:
    """A plan of ``runs_per_case`` runs for every case of both campaigns (for quick looks).

    Parameters
    ----------
    runs_per_case : int
        Runs per case, >= 1.

    Returns
    -------
    dict
        ``plan[uncertain][kind]`` as :data:`PLAN`.
    """
    n = check_parameters({"runs_per_case": runs_per_case}, {"runs_per_case": Integer(1)})[
        "runs_per_case"
    ]
    return {u: dict.fromkeys(FAULT_KINDS, n) for u in (False, True)}


def load_terms(folder: str | Path | None = None) -> pd.DataFrame:
    """The terms of a finished study: ``<folder>/terms.csv``, else the shipped ones.

    Parameters
    ----------
    folder : str or Path, optional
        A study folder (:func:`study`'s ``out_dir``); when omitted, or when it holds no
        ``terms.csv``, the study shipped with the package (:data:`SHIPPED_TERMS`).

    Returns
    -------
    pandas.DataFrame
        As :func:`study` returns, with ``frame.attrs["source"]`` the file read.

    Raises
    ------
    FileNotFoundError
        When neither file exists.
    """
    path = SHIPPED_TERMS
    if folder is not None and (Path(folder) / "terms.csv").is_file():
        path = Path(folder) / "terms.csv"
    if not path.is_file():
        raise FileNotFoundError(
            f"no study terms at {path}; run `aocs reconstruction --out {folder or 'DIR'}`"
        )
    terms = pd.read_csv(path)
    terms["parameter"] = terms["parameter"].fillna("")
    terms.attrs["source"] = str(path)
    return terms


def reference_study_terms() -> pd.DataFrame:
    """The distance terms of the shipped 150-run reference study (today's default case).

    The screening plan of :func:`study` compares values; this is the confirmation on
    the full study (every run of both campaigns of ``aocs campaign --study``).

    Returns
    -------
    pandas.DataFrame
        :func:`distance_terms` of the shipped rows, with App. B.1/B.2 recomputed for the
        default case.

    Raises
    ------
    ValueError
        When the shipped study was not made by the installed code, case and calibration
        (the message says what differs).
    """
    state = reference_study.status()
    if not state.matches:
        raise ValueError(state.reason)
    folder = reference_study.campaign_folder(False)
    nominal = campaign.load(folder, SEED, False)
    uncertain = campaign.load(folder, SEED, True)
    case = load_case()
    validation = validation_checks(case, default_calibration(case))
    return distance_terms(nominal, uncertain, validation, dt_s=case.simulation.dt_s)


def main(argv: list[str] | None = None) -> None:
    """``aocs reconstruction``: the sensitivity study of the reconstructed values.

    Parameters
    ----------
    argv : list of str, optional
        ``--out DIR`` (default ``results/reconstruction``), ``--only NAME ...``,
        ``--workers N``, ``--variant NAME``, ``--list``.
    """
    parser = argparse.ArgumentParser(
        prog="aocs reconstruction",
        description="Sensitivity of the distance to the thesis to each reconstructed value.",
    )
    parser.add_argument("--out", default="results/reconstruction", help="study folder")
    parser.add_argument(
        "--only",
        nargs="+",
        help="alternatives to run (today's always); 'a+b' runs a and b together",
    )
    parser.add_argument("--workers", type=int, default=None, help="worker processes")
    parser.add_argument(
        "--variant", default=None, help="a shipped variant of the study case as today's case"
    )
    parser.add_argument("--list", action="store_true", help="list the alternatives and stop")
    args = parser.parse_args(argv)
    if args.list:
        for alt in alternatives():
            print(f"{alt.name:40s} {alt.parameter:38s} {alt.source}")
        return
    case = None if args.variant is None else load_case(variant=args.variant)
    terms = study(args.out, names=args.only, case=case, workers=args.workers)
    pd.set_option("display.width", 200)
    print(distances(terms).round(2).to_string())
    print(decisions(terms).round(2).to_string())


if __name__ == "__main__":
    main()
