"""A stored campaign for other thresholds: Tables 5.4/5.5 indices and ROC curves.

Without rerunning, from the per-residual GLR maxima every campaign row keeps:

- :func:`rethreshold_rows` and :func:`threshold_rates` -- the indices of Tables 5.4/5.5
  for other thresholds (see the caveats there);
- :func:`rethreshold_at_scales` -- the same at scales of
  :data:`aocs.fdi.outcome.CROSSING_SCALES`, where false alarm, detection and detection
  time are exact (issue 12);
- :func:`scale_for_false_alarm_rate`, :func:`rethreshold_at_false_alarm_rate` -- the
  threshold scale of a wanted false-alarm rate;
- :func:`roc_curve`, :func:`roc_auc` -- the ROC curve of one residual group.
"""

from __future__ import annotations

import math

import numpy as np
import pandas as pd

from aocs._validate import Options, Real, Subset, check_parameters
from aocs.fdi.isolation import (
    RESIDUAL_GROUPS,
    RESIDUAL_NAMES,
    equipment_of,
    isolate,
)
from aocs.fdi.outcome import (
    CROSSING_SCALES,
    DETECTORS,
    crossing_column,
    expected_label,
    isolation_column,
    run_outcome,
)
from aocs.fdi.redecide import GROUPS, check_thresholds, group_thresholds
from aocs.model.case import StudyCase, load_case
from aocs.model.faults import FAULT_KINDS, WHEEL_FAULTS, Fault
from aocs.model.scenario import scenario_for
from aocs.montecarlo import sampling
from aocs.montecarlo.metrics import case_summary

__all__ = [
    "row_faults",
    "rethreshold_rows",
    "rethreshold_at_scales",
    "threshold_rates",
    "kept_scales",
    "scale_for_false_alarm_rate",
    "rethreshold_at_false_alarm_rate",
    "roc_curve",
    "roc_auc",
]


def _maxima(rows: pd.DataFrame, which: str, detector: str = "glr") -> np.ndarray:
    """A detector's maxima ``before`` or ``after`` the fault step, one column per statistic.

    17 columns (a residual's GLR or CUSUM), or 4 for the group GLR (issue 15).
    """
    names = tuple(RESIDUAL_GROUPS) if detector == "group_glr" else RESIDUAL_NAMES
    cols = [f"{detector}_max_{which}_{name}" for name in names]
    missing = [c for c in cols if c not in rows.columns]
    if missing:
        raise ValueError(f"rows lack the {detector} maxima columns, e.g. {missing[0]!r}")
    return rows[cols].to_numpy(dtype=float)


def rethreshold_rows(rows: pd.DataFrame, thresholds: np.ndarray) -> pd.DataFrame:
    """Campaign rows with their outcome recomputed for other thresholds, without rerunning.

    Every campaign row keeps, per residual, the largest GLR of the armed run before the
    fault step (``glr_max_before_<r>``) and from it on (``glr_max_after_<r>``). For new
    thresholds Υ' (4.37):

    - *false alarm*: some ``glr_max_before`` >= Υ' (in a fault-free run: anywhere).
      Exact for faults whose first effect is at t_f (leakage, stuck-open, wheel faults);
      for LOE and stuck-closed, whose first effect is the first faulty opening after
      t_f, an alarm between t_f and that opening is counted as a detection, not a false
      alarm (the maxima do not resolve it);
    - *detected*: detectable, no false alarm, and some ``glr_max_after`` >= Υ'; *missed*:
      detectable, no false alarm and no ``glr_max_after`` >= Υ';
    - *isolation*: the rule's signature matching (:func:`aocs.fdi.isolation.isolate`,
      :mod:`aocs.core.isolation`) applied to an approximation of the deciding decision
      vector, since a row keeps only its GLR maxima, not the log: the residuals of the
      vector that decided at the calibrated thresholds (``fired``) that still reach Υ'
      after the fault, the stored label when they all do; if none does, every residual
      whose ``glr_max_after`` reaches Υ' (the union over the whole post-fault run, where
      a residual that fires much later joins). It equals the stored isolation at the
      calibrated thresholds and drops residuals that no longer fire, but cannot add
      residuals that would fire early only at lower thresholds (the exact re-decision of
      a traced run is :func:`aocs.fdi.redecide.rethreshold`);
    - the detection time is not known (``NaN``).

    Parameters
    ----------
    rows : pandas.DataFrame
        Campaign rows (:func:`aocs.montecarlo.campaign.run` /
        :func:`aocs.montecarlo.campaign.load`).
    thresholds : ndarray, shape (17,)
        The new thresholds Υ'.

    Returns
    -------
    pandas.DataFrame
        A copy of ``rows`` with ``false_alarm``, ``detected``, ``missed``,
        ``detection_time_s``, ``isolated_as``, ``equipment_isolated``,
        ``fault_type_isolated`` and ``fired`` recomputed (failed runs untouched).
    """
    thr = check_thresholds(thresholds)
    before = _maxima(rows, "before") >= thr
    after = _maxima(rows, "after") >= thr
    out = rows.copy()
    ok = out["status"].eq("ok").to_numpy()
    kinds = out["kind"].astype(str).to_numpy()
    detectable = out["detectable"].astype(object).where(out["detectable"].notna(), False)
    detectable = detectable.astype(bool).to_numpy()
    cols = {c: out[c].astype(object).to_numpy().copy() for c in _RECOMPUTED}
    components = (
        out["component"].to_numpy(dtype=object)
        if "component" in out.columns
        else np.full(len(out), None, dtype=object)
    )
    for i in np.flatnonzero(ok):
        kind = kinds[i]
        fault_free = kind == "none"
        fa = bool(before[i].any() or (fault_free and after[i].any()))
        det = bool(detectable[i] and not fa and after[i].any())
        reach = after[i] if not fault_free else (before[i] | after[i])
        # the residuals isolation used at the calibrated thresholds that still fire, else
        # every residual that reaches its new threshold after the fault
        stored = _fired_mask(out["fired"].iat[i])
        kept = stored & reach
        fired = kept if kept.any() else reach
        if kept.any() and np.array_equal(kept, stored):
            label = str(out["isolated_as"].iat[i])  # unchanged (may be the first-symptom rule)
        else:
            label = isolate(fired) if fired.any() else "unknown"
        truth = expected_label(_kind_fault(kind, components[i]))
        cols["false_alarm"][i] = fa
        cols["detected"][i] = det
        # exclusive as in aocs.fdi.outcome: a run with a false alarm is neither detected nor missed
        cols["missed"][i] = bool(detectable[i] and not fa and not after[i].any())
        cols["detection_time_s"][i] = math.nan
        cols["isolated_as"][i] = label
        cols["equipment_isolated"][i] = bool(
            det and truth is not None and equipment_of(label) == equipment_of(truth)
        )
        cols["fault_type_isolated"][i] = (
            bool(det and label == truth) if kind in WHEEL_FAULTS else None
        )
        cols["fired"][i] = ",".join(n for n, f in zip(RESIDUAL_NAMES, fired, strict=True) if f)
    for c, values in cols.items():
        out[c] = values
    for c in ("false_alarm", "detected", "missed", "equipment_isolated", "fault_type_isolated"):
        out[c] = pd.array(
            [None if v is None or v is pd.NA else bool(v) for v in out[c]], dtype="boolean"
        )
    out["detection_time_s"] = pd.to_numeric(out["detection_time_s"], errors="coerce")
    return out


_RECOMPUTED = (
    "false_alarm",
    "detected",
    "missed",
    "detection_time_s",
    "isolated_as",
    "equipment_isolated",
    "fault_type_isolated",
    "fired",
)


def rethreshold_at_scales(
    rows: pd.DataFrame,
    base_thresholds: np.ndarray,
    scales: dict[str, float],
    case: StudyCase | None = None,
) -> pd.DataFrame:
    """Campaign rows re-decided at kept threshold scales: detection exact (issue 12).

    Every row keeps each residual's first armed crossing of ``s Υ_i`` at every scale s of
    :data:`aocs.fdi.outcome.CROSSING_SCALES`. With one such scale per residual group, the
    first crossings of the new thresholds are known exactly, and so, by the rule of
    :func:`aocs.fdi.outcome.run_outcome`, are ``false_alarm``, ``detected``, ``missed``,
    ``first_alarm_s`` and ``detection_time_s``, for every fault kind: what a rerun at
    those thresholds gives (the thresholds do not act back on the loop). With one scale
    for every group the isolation is exact too: a row keeps the label of the decision
    log at each kept scale (:func:`aocs.fdi.outcome.isolation_column`). With different
    scales per group the isolation columns are :func:`rethreshold_rows`' approximation.

    Parameters
    ----------
    rows : pandas.DataFrame
        Campaign rows with the crossing columns (made by this version's
        :func:`aocs.montecarlo.campaign.run_one`).
    base_thresholds : ndarray, shape (17,)
        The calibrated thresholds Υ_i the rows were made with.
    scales : dict of str to float
        Scale per residual group of :data:`GROUPS` (others 1), each one of
        :data:`aocs.fdi.outcome.CROSSING_SCALES`.
    case : StudyCase, optional
        The study case of the rows; the shipped one when omitted.

    Returns
    -------
    pandas.DataFrame
        A copy of ``rows`` with the outcome columns recomputed (failed runs untouched).

    Raises
    ------
    ValueError
        For a scale not kept (the message lists the kept ones), an unknown group, or rows
        without the crossing columns.
    """
    allowed = ", ".join(f"{c:.4g}" for c in CROSSING_SCALES)
    index = {}
    for group, value in scales.items():
        check_parameters({"scales key": group}, {"scales key": Options(GROUPS)})
        hits = [j for j, c in enumerate(CROSSING_SCALES) if abs(float(value) - c) <= 1e-9 * c]
        if not hits:
            raise ValueError(
                f"scale of {group!r} must be one of the kept crossing scales ({allowed}), "
                f"got {value!r}; other scales: rethreshold_rows (approximate)"
            )
        index[group] = hits[0]
    scale_of = np.full(len(RESIDUAL_NAMES), CROSSING_SCALES.index(1.0))
    for group, j in index.items():
        scale_of[list(RESIDUAL_GROUPS[group])] = j
    cols = [
        crossing_column(n, CROSSING_SCALES[j])
        for n, j in zip(RESIDUAL_NAMES, scale_of, strict=True)
    ]
    missing = [c for c in cols if c not in rows.columns]
    if missing:
        raise ValueError(f"rows lack the crossing columns, e.g. {missing[0]!r}: rerun them")
    case = load_case() if case is None else case
    out = rethreshold_rows(rows, group_thresholds(base_thresholds, scales))
    schedule = scenario_for(case).schedule
    dt = case.simulation.dt_s
    times = rows[cols].to_numpy(dtype=float)
    # one scale for all: the row's label of that scale's decision log makes isolation exact
    used = set(scale_of.tolist())
    uniform = CROSSING_SCALES[used.pop()] if len(used) == 1 else None
    if uniform is not None and isolation_column(uniform) not in rows.columns:
        raise ValueError(f"rows lack {isolation_column(uniform)!r}: rerun them")
    labels = rows[isolation_column(uniform)].to_numpy() if uniform is not None else None
    exact = {c: out[c].astype(object).to_numpy().copy() for c in _EXACT + _EXACT_ISOLATION}
    ok = np.flatnonzero(out["status"].eq("ok").to_numpy())
    for i, fault in zip(ok, row_faults(rows.iloc[ok], case), strict=True):
        first = np.where(np.isfinite(times[i]), np.round(times[i] / dt), -1).astype(np.int64)
        if uniform is not None:
            res = run_outcome(fault, schedule, dt, first, None, str(labels[i]))
            for c in _EXACT_ISOLATION:
                exact[c][i] = res[c]
        else:
            res = run_outcome(fault, schedule, dt, first, None)
            truth = expected_label(fault)
            label = str(out["isolated_as"].iat[i])
            exact["equipment_isolated"][i] = bool(
                res["detected"]
                and truth is not None
                and equipment_of(label) == equipment_of(truth)
            )
        for c in _EXACT[:-1]:
            exact[c][i] = res[c]
    for c, values in exact.items():
        out[c] = values
    for c in ("false_alarm", "detected", "missed", "equipment_isolated", "fault_type_isolated"):
        out[c] = pd.array(
            [None if v is None or v is pd.NA else bool(v) for v in out[c]], dtype="boolean"
        )
    for c in ("detection_time_s", "first_alarm_s"):
        out[c] = pd.to_numeric(out[c], errors="coerce")
    return out


_EXACT = (
    "false_alarm",
    "detected",
    "missed",
    "detection_time_s",
    "first_alarm_s",
    "equipment_isolated",
)
# the columns of a row that make its fault (aocs.montecarlo.sampling.row_fault)
_FAULT_COLUMNS = (
    "kind",
    "component",
    "magnitude",
    "coulomb_magnitude",
    "viscous_magnitude",
    "t_f_s",
)
# exact too when one scale holds for every group
_EXACT_ISOLATION = ("isolated_as", "equipment_isolated", "fault_type_isolated")


def row_faults(rows: pd.DataFrame, case: StudyCase | None = None) -> list[Fault]:
    """The fault of every campaign row (:func:`aocs.montecarlo.sampling.row_fault`).

    Read from the few columns a fault is made of, as plain records: a whole row per
    fault (``iterrows``, ``Series.to_dict``) costs about a hundred times more, as a
    campaign row holds some 500 columns.

    Parameters
    ----------
    rows : pandas.DataFrame
        Campaign rows (or :func:`aocs.montecarlo.sampling.sample_runs`).
    case : StudyCase, optional
        When given, each fault is validated against it.

    Returns
    -------
    list of Fault
        One per row, in order.
    """
    columns = [c for c in _FAULT_COLUMNS if c in rows.columns]
    return [sampling.row_fault(record, case) for record in rows[columns].to_dict("records")]


def _fired_mask(fired: object) -> np.ndarray:
    """Boolean mask of a row's comma-joined ``fired`` residual names."""
    names = set(str(fired).split(",")) if isinstance(fired, str) and fired else set()
    return np.array([name in names for name in RESIDUAL_NAMES])


def _kind_fault(kind: str, component: object) -> Fault:
    """A Fault of the row's kind and component, enough for :func:`expected_label`."""
    if kind == "none":
        return Fault()
    comp = None if component is None or pd.isna(component) else int(component)
    return Fault(kind, component=comp) if kind not in ("loe",) else Fault(kind)


def threshold_rates(rows: pd.DataFrame, thresholds: np.ndarray) -> pd.DataFrame:
    """The indices of Tables 5.4/5.5 of a stored campaign for other thresholds.

    :func:`aocs.montecarlo.metrics.case_summary` of :func:`rethreshold_rows` (see its caveats);
    the detection-time columns are NaN.

    Parameters
    ----------
    rows : pandas.DataFrame
        Campaign rows.
    thresholds : ndarray, shape (17,)
        The new thresholds Υ'.

    Returns
    -------
    pandas.DataFrame
        As :func:`aocs.montecarlo.metrics.case_summary`.
    """
    return case_summary(rethreshold_rows(rows, thresholds), with_times=False)


def kept_scales(rows: pd.DataFrame, scales: dict[str, float]) -> dict[str, float] | None:
    """The scales as kept crossing scales, if the rows can be re-decided at them exactly.

    Parameters
    ----------
    rows : pandas.DataFrame
        Campaign rows.
    scales : dict of str to float
        Threshold scale per residual group (others 1).

    Returns
    -------
    dict of str to float or None
        ``scales`` with each value replaced by the kept scale of
        :data:`aocs.fdi.outcome.CROSSING_SCALES` it equals (to 1e-9), for
        :func:`rethreshold_at_scales`; None when a scale is not kept or the rows lack
        the crossing or isolation columns (rows of an older version).

    Examples
    --------
    >>> kept_scales(pd.DataFrame(), {"rate": 0.7}) is None
    True
    """
    out = {}
    for group, value in scales.items():
        hits = [c for c in CROSSING_SCALES if abs(float(value) - c) <= 1e-9 * c]
        if not hits:
            return None
        out[group] = hits[0]
    used = {1.0, *out.values()}
    needed = [crossing_column(RESIDUAL_NAMES[0], c) for c in used]
    needed += [isolation_column(c) for c in used]
    return out if all(c in rows.columns for c in needed) else None


def scale_for_false_alarm_rate(rows: pd.DataFrame, thresholds: np.ndarray, rate: float) -> float:
    """The uniform threshold scale at which a campaign's fault-free runs alarm at ``rate``.

    A fault-free run alarms at scale c when some residual's armed GLR reaches c Υ_i, i.e.
    when its statistic ``s = max_i g_i^max / Υ_i`` is >= c. The returned c is the
    smallest for which at most ``floor(rate × n)`` of the n fault-free runs alarm, so
    that :func:`rethreshold_rows` at ``c × thresholds`` has exactly that many false
    alarms among them. Used to compare the uncertainty analysis at the thesis'
    operating point (25 % false alarms in its fault-free uncertain runs, Table 5.5).

    Parameters
    ----------
    rows : pandas.DataFrame
        Campaign rows with the GLR maxima and at least one finished fault-free run.
    thresholds : ndarray, shape (17,)
        The thresholds the scale multiplies.
    rate : float
        Target fraction of fault-free runs with a false alarm, 0 <= rate < 1.

    Returns
    -------
    float
        The scale factor c.

    Raises
    ------
    ValueError
        For a rate outside [0, 1) or rows without a finished fault-free run.
    """
    rate = check_parameters({"rate": rate}, {"rate": Real(0.0, 1.0, high_open=True)})["rate"]
    thr = check_thresholds(thresholds)
    free = rows[rows["kind"].astype(str).eq("none") & rows["status"].eq("ok")]
    if free.empty:
        raise ValueError("rows hold no finished fault-free run")
    g = np.maximum(_maxima(free, "before"), _maxima(free, "after"))
    s = np.sort((g / thr).max(axis=1))[::-1]  # descending
    m = int(math.floor(rate * s.size))
    # just above the (m+1)-th largest statistic: the m largest alarm, the rest do not (the
    # relative 1e-12 keeps g_i >= c Υ_i and g_i / Υ_i >= c from differing by a rounding)
    return float(s[m] * (1.0 + 1e-12))


def rethreshold_at_false_alarm_rate(
    rows: pd.DataFrame, thresholds: np.ndarray, rate: float
) -> tuple[pd.DataFrame, float]:
    """Campaign rows re-decided at the uniform scale giving ``rate`` fault-free false alarms.

    :func:`rethreshold_rows` at :func:`scale_for_false_alarm_rate` times ``thresholds``
    (exact for the fault-free runs; see the caveats of :func:`rethreshold_rows`).

    Parameters
    ----------
    rows : pandas.DataFrame
        Campaign rows.
    thresholds : ndarray, shape (17,)
        The thresholds the scale multiplies.
    rate : float
        Target fraction of fault-free runs with a false alarm, 0 <= rate < 1.

    Returns
    -------
    (pandas.DataFrame, float)
        The re-decided rows and the scale.
    """
    scale = scale_for_false_alarm_rate(rows, thresholds, rate)
    return rethreshold_rows(rows, np.asarray(thresholds, dtype=float) * scale), scale


def roc_curve(
    rows: pd.DataFrame,
    group: str,
    thresholds: np.ndarray,
    kinds: tuple[str, ...] | None = None,
    detector: str = "glr",
) -> pd.DataFrame:
    """Empirical ROC curve of one residual group over a campaign.

    The group's detector statistic of a run is ``s = max_i g_i^max / Υ_i`` over the
    group's residuals: it alarms at scale factor ``c`` when ``s >= c``. The *false-alarm
    rate* at ``c`` is the fraction of fault-free stretches -- the whole of each
    fault-free run and the part before t_f of each faulty run -- whose ``s_before >= c``;
    the *detection rate* is the fraction of detectable faulty runs of ``kinds`` whose
    post-fault statistic ``s_after >= c``. Every distinct value of the statistics is a
    point of the curve, so the curve is exact for this campaign.

    Parameters
    ----------
    rows : pandas.DataFrame
        Campaign rows with the GLR maxima columns.
    group : str
        One of :data:`GROUPS`.
    thresholds : ndarray, shape (17,)
        The reference thresholds Υ_i the scale factor multiplies (Table 5.2).
    kinds : tuple of str, optional
        Fault kinds whose runs count for the detection rate (a collection, or one
        comma-separated string); all faulty kinds when omitted.
    detector : str, default "glr"
        The detector whose maxima make the statistic
        (:data:`aocs.fdi.outcome.DETECTORS`): ``"cusum"`` with the 17 CUSUM thresholds
        as ``thresholds``, ``"group_glr"`` with the 4 group thresholds (the group's one
        statistic over its threshold). See :mod:`aocs.montecarlo.detectors`.

    Returns
    -------
    pandas.DataFrame
        Columns ``scale`` (decreasing), ``false_alarm_rate``, ``detection_rate`` (0-1),
        starting at (0, 0) and ending at (1, 1).

    Raises
    ------
    ValueError
        For an unknown group or kind, or rows with no run on either side.
    """
    faulty = tuple(k for k in FAULT_KINDS if k != "none")
    # None (all faulty kinds) is resolved first: the message lists the kinds only
    checked = check_parameters(
        {"group": group, "kinds": faulty if kinds is None else kinds, "detector": detector},
        {"group": Options(GROUPS), "kinds": Subset(faulty), "detector": Options(DETECTORS)},
    )
    kinds, detector = checked["kinds"], checked["detector"]
    if detector == "group_glr":
        thr = np.asarray(thresholds, dtype=float)
        if thr.shape != (len(GROUPS),) or not np.all(np.isfinite(thr) & (thr > 0)):
            raise ValueError(f"group-GLR thresholds must be {len(GROUPS)} finite numbers > 0")
        idx = [GROUPS.index(group)]
    else:
        thr = check_thresholds(thresholds)
        idx = list(RESIDUAL_GROUPS[group])
    ok = rows[rows["status"].eq("ok")]
    s_before = (_maxima(ok, "before", detector)[:, idx] / thr[idx]).max(axis=1)
    s_after = (_maxima(ok, "after", detector)[:, idx] / thr[idx]).max(axis=1)
    kind = ok["kind"].astype(str).to_numpy()
    free = kind == "none"
    negatives = np.concatenate([np.maximum(s_before[free], s_after[free]), s_before[~free]])
    detectable = ok["detectable"].astype(object).where(ok["detectable"].notna(), False)
    pos_mask = np.isin(kind, kinds) & detectable.astype(bool).to_numpy()
    positives = s_after[pos_mask]
    if negatives.size == 0 or positives.size == 0:
        raise ValueError("ROC needs fault-free stretches and detectable faulty runs")
    scales = np.unique(np.concatenate([negatives, positives]))[::-1]
    fa = (negatives[None, :] >= scales[:, None]).mean(axis=1)
    det = (positives[None, :] >= scales[:, None]).mean(axis=1)
    return pd.DataFrame(
        {
            "scale": np.concatenate([[np.inf], scales, [0.0]]),
            "false_alarm_rate": np.concatenate([[0.0], fa, [1.0]]),
            "detection_rate": np.concatenate([[0.0], det, [1.0]]),
        }
    )


def roc_auc(curve: pd.DataFrame) -> float:
    """Area under an ROC curve of :func:`roc_curve` (trapezoidal rule).

    Parameters
    ----------
    curve : pandas.DataFrame
        Output of :func:`roc_curve`.

    Returns
    -------
    float
        The area, 0-1; equals the Mann-Whitney probability P(s_fault > s_free) + ½ P(=).
    """
    return float(np.trapezoid(curve["detection_rate"], curve["false_alarm_rate"]))
