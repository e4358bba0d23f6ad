"""Which test: the windowed GLR, the CUSUM and the group GLR on the same runs (issue 15).

Every campaign row keeps, for each of the three detectors of
:data:`aocs.fdi.outcome.DETECTORS` (the thesis' windowed GLR of each residual (4.36), the
two-sided CUSUM of each residual, :mod:`aocs.core.cusum`, and the multivariate windowed
GLR of each residual group, :func:`aocs.core.glr.group_glr_update`), the largest value of
each statistic before and from the fault step, and each residual group's first alarm at
every kept threshold scale (:data:`aocs.fdi.outcome.CROSSING_SCALES`). From them, without
a rerun:

- :func:`detector_roc` -- a group's ROC curve for one detector, exact at every threshold
  (:func:`aocs.montecarlo.thresholds.roc_curve`);
- :func:`operating_points` -- false alarms, detection and mean detection delay of a group
  and detector at every kept scale, by the definitions of 3.2.2 applied to the group
  alone (:func:`all_operating_points`: of every group and detector at once);
- :func:`detector_comparison` -- at a stated false-alarm rate, the best detector of each
  group and its margin over the GLR.

A group alarms at scale ``s`` when one of its statistics reaches ``s`` times its
calibrated threshold (the calibration's ``thresholds``, ``cusum_thresholds`` or
``group_thresholds``, each ``margin`` times its largest fault-free value,
:func:`aocs.montecarlo.calibrate.calibrate`).
"""

from __future__ import annotations

import numpy as np
import pandas as pd

from aocs._validate import Options, Real, Subset, check_parameters
from aocs.fdi.calibration import Calibration
from aocs.fdi.isolation import RESIDUAL_GROUPS, RESIDUAL_NAMES
from aocs.fdi.outcome import CROSSING_SCALES, DETECTORS, crossing_column, detector_crossing_column
from aocs.model.case import StudyCase, load_case
from aocs.model.faults import FAULT_KINDS
from aocs.montecarlo.thresholds import roc_auc, roc_curve, row_faults

__all__ = [
    "DETECTOR_LABELS",
    "detector_thresholds",
    "detector_roc",
    "group_alarm_times",
    "operating_points",
    "all_operating_points",
    "detector_comparison",
]

#: How figures and tables name the detectors of :data:`aocs.fdi.outcome.DETECTORS`.
DETECTOR_LABELS = {
    "glr": "windowed GLR (4.36)",
    "cusum": "two-sided CUSUM",
    "group_glr": "group GLR (χ²)",
}

_FAULTY = tuple(k for k in FAULT_KINDS if k != "none")


def detector_thresholds(calibration: Calibration, detector: str) -> np.ndarray:
    """The calibrated thresholds of a detector.

    Parameters
    ----------
    calibration : Calibration
        The campaign's calibration.
    detector : str
        One of :data:`aocs.fdi.outcome.DETECTORS`.

    Returns
    -------
    ndarray
        Shape (17,) for ``glr`` (Υ_i) and ``cusum`` (h_i), (4,) for ``group_glr``.

    Raises
    ------
    ValueError
        For an unknown detector, or a calibration whose CUSUM and group-GLR thresholds are
        starting values (:attr:`Calibration.detectors_calibrated`).
    """
    detector = check_parameters({"detector": detector}, {"detector": Options(DETECTORS)})[
        "detector"
    ]
    if detector == "glr":
        return np.asarray(calibration.thresholds, dtype=float)
    if not calibration.detectors_calibrated:
        raise ValueError(
            "the calibration's CUSUM and group-GLR thresholds are uncalibrated starting "
            "values: calibrate them (aocs calibrate) before comparing detectors"
        )
    if detector == "cusum":
        return np.asarray(calibration.cusum_thresholds, dtype=float)
    return np.asarray(calibration.group_thresholds, dtype=float)


def _check_kinds(kinds: object) -> tuple[str, ...]:
    checked = check_parameters(
        {"kinds": _FAULTY if kinds is None else kinds}, {"kinds": Subset(_FAULTY)}
    )
    return tuple(checked["kinds"])


def _check(detector: str, group: str, kinds: object) -> tuple[str, str, tuple[str, ...]]:
    checked = check_parameters(
        {"detector": detector, "group": group},
        {"detector": Options(DETECTORS), "group": Options(tuple(RESIDUAL_GROUPS))},
    )
    return checked["detector"], checked["group"], _check_kinds(kinds)


def detector_roc(
    rows: pd.DataFrame,
    detector: str,
    group: str,
    calibration: Calibration,
    kinds: tuple[str, ...] | str | None = None,
) -> pd.DataFrame:
    """ROC curve of one residual group for one detector over a campaign.

    :func:`aocs.montecarlo.thresholds.roc_curve` with the detector's maxima and
    calibrated thresholds: exact at every threshold scale.

    Parameters
    ----------
    rows : pandas.DataFrame
        Campaign rows (:func:`aocs.montecarlo.campaign.load`).
    detector : str
        One of :data:`aocs.fdi.outcome.DETECTORS`.
    group : str
        One of :data:`aocs.fdi.isolation.RESIDUAL_GROUPS`.
    calibration : Calibration
        The calibration the rows were made with.
    kinds : tuple of str or str, optional
        Fault kinds whose runs count for the detection rate; all faulty kinds if omitted.

    Returns
    -------
    pandas.DataFrame
        Columns ``scale``, ``false_alarm_rate``, ``detection_rate``.
    """
    detector, group, kinds = _check(detector, group, kinds)
    thr = detector_thresholds(calibration, detector)
    return roc_curve(rows, group, thr, kinds, detector=detector)


def group_alarm_times(rows: pd.DataFrame, detector: str, group: str, scale: float) -> np.ndarray:
    """Each run's first armed alarm time of a group by a detector at a kept scale, s.

    Parameters
    ----------
    rows : pandas.DataFrame
        Campaign rows.
    detector : str
        One of :data:`aocs.fdi.outcome.DETECTORS`.
    group : str
        One of :data:`aocs.fdi.isolation.RESIDUAL_GROUPS`.
    scale : float
        One of :data:`aocs.fdi.outcome.CROSSING_SCALES` (to 1e-9).

    Returns
    -------
    ndarray, shape (len(rows),)
        NaN where the group never alarmed.
    """
    detector, group, _ = _check(detector, group, None)
    s = _kept_scale(scale)
    if detector == "glr":
        cols = [crossing_column(RESIDUAL_NAMES[i], s) for i in RESIDUAL_GROUPS[group]]
    else:
        cols = [detector_crossing_column(detector, group, s)]
    missing = [c for c in cols if c not in rows.columns]
    if missing:
        raise ValueError(f"rows lack the alarm-time column {missing[0]!r}: rerun the campaign")
    t = rows[cols].to_numpy(dtype=float)
    out = np.full(t.shape[0], np.nan)
    hit = np.isfinite(t).any(axis=1)
    out[hit] = np.nanmin(t[hit], axis=1)
    return out


def _kept_scale(scale: float) -> float:
    s = check_parameters({"scale": scale}, {"scale": Real(0.0, low_open=True)})["scale"]
    hits = [c for c in CROSSING_SCALES if abs(s - c) <= 1e-9 * c]
    if not hits:
        kept = ", ".join(f"{c:.4g}" for c in CROSSING_SCALES)
        raise ValueError(f"scale must be one of the kept scales ({kept}), got {scale!r}")
    return hits[0]


def _fault_steps(rows: pd.DataFrame, case: StudyCase) -> np.ndarray:
    """The fault step ``k_f`` times dt of each row (the run's end for a fault-free one)."""
    dt, n = case.simulation.dt_s, case.simulation.n_steps
    return np.array([f.kernel_values(dt, n)[4] * dt for f in row_faults(rows, case)], dtype=float)


def operating_points(
    rows: pd.DataFrame,
    detector: str,
    group: str,
    kinds: tuple[str, ...] | str | None = None,
    case: StudyCase | None = None,
) -> pd.DataFrame:
    """False alarms, detection and detection delay of one group and detector per kept scale.

    The definitions of 3.2.2 for the group alone, exact at each kept scale:

    - *false-alarm rate*: the fraction of fault-free stretches (every fault-free run, and
      each faulty run before its fault step) in which the group alarmed, as
      :func:`detector_roc` counts them;
    - *detection rate*: the fraction of the detectable runs of ``kinds`` whose group's
      first alarm came at or after the fault's first effect;
    - *mean detection delay*: over the detected runs, that alarm minus the first effect
      (loss of effectiveness, stuck closed) or the fault time (the others), as
      :func:`aocs.fdi.outcome.run_outcome` measures the detection time.

    Parameters
    ----------
    rows : pandas.DataFrame
        Campaign rows.
    detector : str
        One of :data:`aocs.fdi.outcome.DETECTORS`.
    group : str
        One of :data:`aocs.fdi.isolation.RESIDUAL_GROUPS`.
    kinds : tuple of str or str, optional
        Fault kinds whose runs count for detection; all faulty kinds if omitted.
    case : StudyCase, optional
        The study case the rows were made with (the shipped one when omitted).

    Returns
    -------
    pandas.DataFrame
        One row per kept scale: ``scale``, ``false_alarm_rate``, ``detection_rate``,
        ``mean_delay_s``, ``n_stretches``, ``n_detectable``.
    """
    detector, group, kinds = _check(detector, group, kinds)
    case = load_case() if case is None else case
    ok = rows[rows["status"].eq("ok")]
    return _operating_points(ok, _fault_steps(ok, case), detector, group, kinds)


def all_operating_points(
    rows: pd.DataFrame,
    kinds: tuple[str, ...] | str | None = None,
    case: StudyCase | None = None,
) -> pd.DataFrame:
    """:func:`operating_points` of every residual group and detector, in one table.

    The same numbers, with the rows' faults read once for all of them.

    Parameters
    ----------
    rows : pandas.DataFrame
        Campaign rows.
    kinds : tuple of str or str, optional
        Fault kinds whose runs count for detection; all faulty kinds if omitted.
    case : StudyCase, optional
        The study case the rows were made with (the shipped one when omitted).

    Returns
    -------
    pandas.DataFrame
        The columns of :func:`operating_points` after ``group`` and ``detector``, the
        groups in :data:`aocs.fdi.isolation.RESIDUAL_GROUPS` order, the detectors in
        :data:`aocs.fdi.outcome.DETECTORS` order.
    """
    kinds = _check_kinds(kinds)
    case = load_case() if case is None else case
    ok = rows[rows["status"].eq("ok")]
    t_f = _fault_steps(ok, case)
    parts = []
    for group in RESIDUAL_GROUPS:
        for detector in DETECTORS:
            points = _operating_points(ok, t_f, detector, group, kinds)
            points.insert(0, "detector", detector)
            points.insert(0, "group", group)
            parts.append(points)
    return pd.concat(parts, ignore_index=True)


def _operating_points(
    ok: pd.DataFrame, t_f: np.ndarray, detector: str, group: str, kinds: tuple[str, ...]
) -> pd.DataFrame:
    """:func:`operating_points` on the rows that ran, with their fault steps given."""
    kind = ok["kind"].astype(str).to_numpy()
    free = kind == "none"
    detectable = ok["detectable"].astype(object).where(ok["detectable"].notna(), False)
    pos = np.isin(kind, kinds) & detectable.astype(bool).to_numpy()
    if not free.any() or not pos.any():
        raise ValueError("operating points need fault-free runs and detectable faulty runs")
    effect = ok["first_effect_s"].to_numpy(dtype=float)
    reference = np.where(np.isin(kind, ("loe", "stuck_closed")), effect, t_f)
    out = []
    for scale in CROSSING_SCALES:
        t = group_alarm_times(ok, detector, group, scale)
        alarmed = np.isfinite(t)
        stretches = np.concatenate([alarmed[free], (alarmed & (t < t_f))[~free]])
        detected = pos & alarmed & (t >= effect - 1e-9)
        out.append(
            {
                "scale": scale,
                "false_alarm_rate": float(stretches.mean()),
                "detection_rate": float(detected.sum() / pos.sum()),
                "mean_delay_s": float(np.mean(t[detected] - reference[detected]))
                if detected.any()
                else np.nan,
                "n_stretches": int(stretches.size),
                "n_detectable": int(pos.sum()),
            }
        )
    return pd.DataFrame(out)


def detector_comparison(
    rows: pd.DataFrame,
    calibration: Calibration,
    false_alarm_rate: float = 0.02,
    kinds: tuple[str, ...] | str | None = None,
    case: StudyCase | None = None,
) -> pd.DataFrame:
    """Every detector of every group at a stated false-alarm rate, on the same runs.

    For each group and detector, the operating point of :func:`operating_points` at the
    lowest kept scale whose false-alarm rate is at most ``false_alarm_rate`` (so the
    rates are exact and never above the target), beside the area under the detector's
    exact ROC curve (:func:`detector_roc`). The best detector of a group has the highest
    detection rate there (then the shortest mean delay); the margins are its detection
    rate and delay against the GLR's.

    Parameters
    ----------
    rows : pandas.DataFrame
        Campaign rows.
    calibration : Calibration
        The calibration the rows were made with (detectors calibrated).
    false_alarm_rate : float, default 0.02
        Largest false-alarm rate over the fault-free stretches, 0-1.
    kinds : tuple of str or str, optional
        Fault kinds whose runs count for detection; all faulty kinds if omitted.
    case : StudyCase, optional
        The study case of the rows (the shipped one when omitted).

    Returns
    -------
    pandas.DataFrame
        One row per group and detector: ``group``, ``detector``, ``scale`` (NaN if no kept
        scale is low enough in false alarms), ``false_alarm_rate``, ``detection_rate``,
        ``mean_delay_s``, ``roc_detection_rate`` (the exact ROC curve's detection at
        at most ``false_alarm_rate``, any threshold), ``auc``, ``best`` (bool),
        ``detection_margin_vs_glr``, ``delay_margin_vs_glr_s`` (GLR's delay minus this
        one's: positive is faster), ``roc_margin_vs_glr`` (of ``roc_detection_rate``).
    """
    rate = check_parameters(
        {"false_alarm_rate": false_alarm_rate}, {"false_alarm_rate": Real(0.0, 1.0)}
    )["false_alarm_rate"]
    for detector in DETECTORS:
        detector_thresholds(calibration, detector)  # refused here, before any work
    table = all_operating_points(rows, kinds, case)
    out = []
    for group in RESIDUAL_GROUPS:
        for detector in DETECTORS:
            points = table[table["group"].eq(group) & table["detector"].eq(detector)]
            within = points[points["false_alarm_rate"] <= rate]
            if within.empty:
                point = {"scale": np.nan, "false_alarm_rate": np.nan}
                point.update(detection_rate=np.nan, mean_delay_s=np.nan)
            else:
                point = within.iloc[0][
                    ["scale", "false_alarm_rate", "detection_rate", "mean_delay_s"]
                ].to_dict()
            curve = detector_roc(rows, detector, group, calibration, kinds)
            # at any threshold, not only the kept scales: the exact curve's best detection
            # with at most that false-alarm rate
            exact = float(curve.loc[curve["false_alarm_rate"] <= rate, "detection_rate"].max())
            out.append(
                {
                    "group": group,
                    "detector": detector,
                    **point,
                    "roc_detection_rate": exact,
                    "auc": roc_auc(curve),
                }
            )
    table = pd.DataFrame(out)
    table["best"] = False
    table["detection_margin_vs_glr"] = np.nan
    table["delay_margin_vs_glr_s"] = np.nan
    table["roc_margin_vs_glr"] = np.nan
    for _, part in table.groupby("group", sort=False):
        glr = part[part["detector"].eq("glr")].iloc[0]
        ranked = part.sort_values(
            ["detection_rate", "mean_delay_s"], ascending=[False, True], na_position="last"
        )
        if np.isfinite(ranked["detection_rate"].iloc[0]):
            table.loc[ranked.index[0], "best"] = True
        table.loc[part.index, "detection_margin_vs_glr"] = (
            part["detection_rate"] - glr["detection_rate"]
        )
        table.loc[part.index, "delay_margin_vs_glr_s"] = glr["mean_delay_s"] - part["mean_delay_s"]
        table.loc[part.index, "roc_margin_vs_glr"] = (
            part["roc_detection_rate"] - glr["roc_detection_rate"]
        )
    return table
