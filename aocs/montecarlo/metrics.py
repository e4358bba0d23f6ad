"""Performance indices of a campaign and the thesis' tables (3.2.2, 5.2, Tables 5.4-5.6).

:func:`case_summary` turns one outcome row per run (:func:`aocs.fdi.outcome.run_outcome` plus
``kind`` and ``status``) into one row per case, with the columns of the shipped
``aocs/data/thesis_results.csv`` (Tables 5.4 and 5.5) and 95 % Wilson bounds of every
percentage (:func:`wilson_interval`). Definitions, per case (the thesis reports each index
"of the total number of tests realised per type of fault", 5.4.1):

* denominator: the runs of the case that finished (``status == "ok"``); failed runs are
  counted in ``n_failed`` and nowhere else. With ``exclude_undetectable=True`` the
  undetectable runs of a fault case (``detectable`` False) are left out of the
  denominator as well (counted in ``n_undetectable`` either way): this is what Table 5.5
  appears to do for the stuck-closed case, whose 76.47 % and 23.53 % are 104 and 32 of
  136 runs, not of 150.
* ``detection_pct``, ``miss_detection_pct``, ``false_alarm_pct``: runs with ``detected``,
  ``missed``, ``false_alarm`` (exclusive for a detectable fault; an undetectable run
  without alarm is none of them).
* ``detection_time_mean_s``, ``detection_time_std_s``: mean and sample standard deviation
  (``ddof=1``, as MATLAB's ``std``) of ``detection_time_s`` over the detected runs.
* ``equipment_isolation_pct``: detected and ``equipment_isolated``;
  ``equipment_miss_isolation_pct``: detected and not ``equipment_isolated`` (the two add up
  to ``detection_pct``, as in Tables 5.4-5.5).
* ``fault_isolation_pct`` (wheel cases only): detected and ``fault_type_isolated``;
  ``fault_miss_isolation_pct``: detected, right equipment, wrong fault type (the two add up
  to ``equipment_isolation_pct``, as in Tables 5.4-5.5). NaN for thruster cases.
* case ``none``: only ``false_alarm_pct`` (any alarm); every other index NaN.
* row ``average``: the plain mean over the fault cases present of each case value
  (NaN-skipping, so the fault-type columns average the wheel cases), as the thesis'
  average column does (e.g. 97.78 = mean of the six detection percentages of Table 5.4).
  Its Wilson bounds are NaN (a mean of proportions is not one binomial proportion); its
  counts are sums over the fault cases.

Examples
--------
>>> from aocs.montecarlo.metrics import wilson_interval
>>> lo, hi = wilson_interval(81, 263)
>>> round(lo, 4), round(hi, 4)
(0.2553, 0.3662)
"""

from __future__ import annotations

import math
from collections.abc import Mapping

import numpy as np
import pandas as pd
from scipy import stats

from aocs import thesis
from aocs._validate import InstanceOf, Integer, Options, Real, check_parameters
from aocs.fdi.isolation import LABELS
from aocs.fdi.outcome import expected_label
from aocs.model.faults import FAULT_KINDS, WHEEL_FAULTS, Fault
from aocs.thesis import CAMPAIGNS, INDEX_COLUMNS

__all__ = [
    "INDEX_COLUMNS",
    "PCT_COLUMNS",
    "CAMPAIGNS",
    "wilson_interval",
    "case_summary",
    "campaign_difference",
    "side_by_side",
    "designs_side_by_side",
    "isolation_confusion",
]

#: The percentage indices (each with ``_lo``/``_hi`` Wilson bounds in :func:`case_summary`).
PCT_COLUMNS = tuple(c for c in INDEX_COLUMNS if c.endswith("_pct"))
_COUNT_COLUMNS = ("n_runs", "n_ok", "n_failed", "n_undetectable")
_OUTCOME_COLUMNS = (
    "detectable",
    "false_alarm",
    "detected",
    "missed",
    "detection_time_s",
    "equipment_isolated",
    "fault_type_isolated",
)
_ROW_ORDER = (*FAULT_KINDS, "average")


def wilson_interval(successes: int, n: int, confidence: float = 0.95) -> tuple[float, float]:
    """Wilson score interval of a binomial proportion (the rates of 3.2.2 with their CI).

    ``(p + z^2/2n -+ z sqrt(p(1-p)/n + z^2/4n^2)) / (1 + z^2/n)`` with ``p = k/n`` and
    ``z`` the two-sided normal quantile of the confidence level.

    Parameters
    ----------
    successes : int
        Number of successes k, ``0 <= k <= n``.
    n : int
        Number of trials; ``(nan, nan)`` when 0.
    confidence : float, default 0.95
        Confidence level, in (0, 1).

    Returns
    -------
    tuple of float
        Lower and upper bounds, as fractions in [0, 1].

    Raises
    ------
    ValueError
        For counts out of range or a confidence outside (0, 1).
    """
    checked = check_parameters(
        locals(),
        {
            "successes": Integer(0),
            "n": Integer(0),
            "confidence": Real(0.0, 1.0, low_open=True, high_open=True),
        },
    )
    successes, n, confidence = checked["successes"], checked["n"], checked["confidence"]
    if successes > n:  # between two parameters: not a domain of one
        raise ValueError(f"need 0 <= successes <= n, got successes={successes}, n={n}")
    if n == 0:
        return math.nan, math.nan
    z = float(stats.norm.ppf(0.5 + confidence / 2.0))
    p = successes / n
    z2n = z * z / n
    centre = (p + z2n / 2.0) / (1.0 + z2n)
    half = z / (1.0 + z2n) * math.sqrt(p * (1.0 - p) / n + z2n / (4.0 * n))
    lo = 0.0 if successes == 0 else max(0.0, centre - half)
    hi = 1.0 if successes == n else min(1.0, centre + half)
    return lo, hi


def _flags(frame: pd.DataFrame, column: str) -> np.ndarray:
    """Boolean array of an outcome column (None/NaN read as False)."""
    values = frame[column].astype(object).where(frame[column].notna(), False)
    return values.astype(bool).to_numpy()


def _case_row(
    kind: str,
    ok: pd.DataFrame,
    n_runs: int,
    n_failed: int,
    exclude_undetectable: bool,
    with_times: bool = True,
) -> dict:
    """Indices of one case from its finished runs."""
    row: dict[str, float] = dict.fromkeys(INDEX_COLUMNS, math.nan)
    detectable = _flags(ok, "detectable")
    n_undetectable = int((~detectable).sum()) if kind != "none" else 0
    if exclude_undetectable and kind != "none":
        ok = ok[detectable]
    n = len(ok)
    counts: dict[str, int] = {}
    false_alarm = _flags(ok, "false_alarm")
    counts["false_alarm_pct"] = int(false_alarm.sum())
    if kind != "none":
        detected = _flags(ok, "detected")
        missed = _flags(ok, "missed")
        both = (detected & (false_alarm | missed)) | (false_alarm & missed)
        if both.any():
            raise ValueError(
                f"{kind}: {int(both.sum())} run(s) flagged as more than one of detected, "
                "false_alarm, missed; these are exclusive (aocs.fdi.outcome)"
            )
        equipment = _flags(ok, "equipment_isolated")
        counts["detection_pct"] = int(detected.sum())
        counts["miss_detection_pct"] = int(missed.sum())
        counts["equipment_isolation_pct"] = int((detected & equipment).sum())
        counts["equipment_miss_isolation_pct"] = int((detected & ~equipment).sum())
        if kind in WHEEL_FAULTS:
            fault_type = _flags(ok, "fault_type_isolated")
            counts["fault_isolation_pct"] = int((detected & fault_type).sum())
            counts["fault_miss_isolation_pct"] = int((detected & equipment & ~fault_type).sum())
        times = ok["detection_time_s"].to_numpy(dtype=float)[detected]
        if not with_times:
            times = times[:0]
        elif not np.all(np.isfinite(times)):
            raise ValueError(f"{kind}: detected runs without a finite detection_time_s")
        if times.size:
            row["detection_time_mean_s"] = float(np.mean(times))
        if times.size > 1:
            row["detection_time_std_s"] = float(np.std(times, ddof=1))
    for column in PCT_COLUMNS:
        row[f"{column}_lo"] = row[f"{column}_hi"] = math.nan
    for column, k in counts.items():
        if n:
            row[column] = 100.0 * k / n
            lo, hi = wilson_interval(k, n)
            row[f"{column}_lo"], row[f"{column}_hi"] = 100.0 * lo, 100.0 * hi
    row.update(n_runs=n_runs, n_ok=n, n_failed=n_failed, n_undetectable=n_undetectable)
    return row


def case_summary(
    rows: pd.DataFrame, *, exclude_undetectable: bool = False, with_times: bool = True
) -> pd.DataFrame:
    """One row of indices per case, plus the fault-case average (Tables 5.4-5.5).

    Parameters
    ----------
    rows : pandas.DataFrame
        One row per run with columns ``kind``, ``status`` (``"ok"`` or ``"failed"``) and
        the outcome keys ``detectable``, ``false_alarm``, ``detected``, ``missed``,
        ``detection_time_s``, ``equipment_isolated``, ``fault_type_isolated``
        (:func:`aocs.fdi.outcome.run_outcome`); the outcome of a failed run is not read.
    exclude_undetectable : bool, default False
        Leave undetectable runs of fault cases out of the denominators (see the module
        docstring).
    with_times : bool, default True
        Compute the detection-time statistics; ``False`` leaves them NaN and does not
        read ``detection_time_s`` (rows recomputed for other thresholds,
        :func:`aocs.montecarlo.thresholds.rethreshold_rows`, know no detection times).

    Returns
    -------
    pandas.DataFrame
        Index ``kind`` (cases present, in :data:`aocs.model.faults.FAULT_KINDS` order, then
        ``average`` if a fault case is present). Columns: :data:`INDEX_COLUMNS`
        (percentages in %, times in s), ``<pct>_lo`` and ``<pct>_hi`` Wilson 95 % bounds in
        % for each of :data:`PCT_COLUMNS`, and ``n_runs`` (all rows of the case),
        ``n_ok`` (the denominator), ``n_failed``, ``n_undetectable``.

    Raises
    ------
    ValueError
        For missing columns, an unknown kind or status, inconsistent outcomes
        (more than one of detected / false alarm / missed), or a detected run without a
        detection time.
    """
    missing = [c for c in ("kind", "status", *_OUTCOME_COLUMNS) if c not in rows.columns]
    if missing:
        raise ValueError(f"rows lack the column(s) {', '.join(missing)}")
    kinds = rows["kind"].astype(str)
    unknown = sorted(set(kinds) - set(FAULT_KINDS))
    if unknown:
        raise ValueError(f"unknown kind(s) {unknown}; allowed: {', '.join(FAULT_KINDS)}")
    status = rows["status"].astype(str)
    bad = sorted(set(status) - {"ok", "failed"})
    if bad:
        raise ValueError(f"unknown status value(s) {bad}; allowed: ok, failed")
    out: dict[str, dict] = {}
    for kind in FAULT_KINDS:
        mine = kinds == kind
        if not mine.any():
            continue
        ok = rows[mine & (status == "ok")]
        n_failed = int((mine & (status == "failed")).sum())
        out[kind] = _case_row(
            kind, ok, int(mine.sum()), n_failed, exclude_undetectable, with_times
        )
    faults = [k for k in out if k != "none"]
    if faults:
        cases = pd.DataFrame([out[k] for k in faults], index=faults)
        average = dict.fromkeys(cases.columns, math.nan)
        for column in INDEX_COLUMNS:
            average[column] = float(cases[column].mean(skipna=True))
        for column in _COUNT_COLUMNS:
            average[column] = int(cases[column].sum())
        out["average"] = average
    columns = [
        *INDEX_COLUMNS,
        *(f"{c}_{end}" for c in PCT_COLUMNS for end in ("lo", "hi")),
        *_COUNT_COLUMNS,
    ]
    frame = pd.DataFrame(list(out.values()), index=pd.Index(list(out), name="kind"))
    frame = frame.reindex(columns=columns)
    for column in _COUNT_COLUMNS:
        frame[column] = frame[column].astype("int64")
    return frame


def _ordered(index: pd.Index) -> list[str]:
    """Case names of ``index`` in table order (cases, then ``average``, then others)."""
    names = [str(v) for v in index]
    known = [k for k in _ROW_ORDER if k in names]
    return known + [k for k in names if k not in _ROW_ORDER]


def campaign_difference(
    no_unc: pd.DataFrame, unc: pd.DataFrame, *, relative: bool = False
) -> pd.DataFrame:
    """Effect of the uncertainties: Table 5.6 (5.4.2).

    Parameters
    ----------
    no_unc, unc : pandas.DataFrame
        Case summaries (:func:`case_summary`, or the thesis' rows indexed by case) of the
        campaign without and with uncertainties.
    relative : bool, default False
        False: percentage-point differences ``unc - no_unc`` of the percentage columns.
        True: relative changes ``100 (unc - no_unc) / no_unc`` in % of the percentage and
        detection-time columns, as the thesis' Table 5.6 prints them (e.g. leakage
        detection 99.33 -> 66 is -33.55 %); 0 where both are 0 and NaN where only the base
        is 0 (the thesis' "-").

    Returns
    -------
    pandas.DataFrame
        Rows: the cases present in both, in table order; columns: the differenced indices.
    """
    columns = [c for c in (INDEX_COLUMNS if relative else PCT_COLUMNS) if c in no_unc.columns]
    columns = [c for c in columns if c in unc.columns]
    common = [k for k in _ordered(no_unc.index) if k in set(map(str, unc.index))]
    base = no_unc.loc[common, columns].astype(float)
    new = unc.loc[common, columns].astype(float)
    if not relative:
        out = new - base
    else:
        with np.errstate(divide="ignore", invalid="ignore"):
            out = 100.0 * (new - base) / base
        out = out.where(~((base == 0) & (new == 0)), 0.0)
        out = out.where(~((base == 0) & (new != 0)), math.nan)
    out.index.name = "kind"
    return out


def side_by_side(
    ours: pd.DataFrame, campaign: str, reference: pd.DataFrame | None = None
) -> pd.DataFrame:
    """Our case summary next to the thesis' table of the same campaign.

    Parameters
    ----------
    ours : pandas.DataFrame
        A case summary (:func:`case_summary`), indexed by case.
    campaign : str
        ``"no_uncertainty"`` (Table 5.4) or ``"uncertainty"`` (Table 5.5).
    reference : pandas.DataFrame, optional
        The thesis' table (:func:`aocs.thesis.result_tables` by default).

    Returns
    -------
    pandas.DataFrame
        Rows: the cases in either table, in table order; columns: a MultiIndex
        ``(index, source)`` with ``source`` ``"ours"`` or ``"thesis"`` for each of
        :data:`INDEX_COLUMNS`.

    Raises
    ------
    ValueError
        For an unknown campaign.
    """
    check_parameters({"campaign": campaign}, {"campaign": Options(CAMPAIGNS)})
    ref = thesis.result_tables() if reference is None else reference
    printed = ref[ref["campaign"] == campaign].set_index("case")
    cases = _ordered(pd.Index(list(dict.fromkeys([*map(str, ours.index), *printed.index]))))
    mine = ours.reindex(index=cases)
    theirs = printed.reindex(index=cases)
    data = {}
    for column in INDEX_COLUMNS:
        data[(column, "ours")] = mine[column].astype(float) if column in mine else math.nan
        data[(column, "thesis")] = theirs[column].astype(float)
    frame = pd.DataFrame(data, index=pd.Index(cases, name="kind"))
    frame.columns = pd.MultiIndex.from_tuples(frame.columns, names=["index", "source"])
    return frame


def designs_side_by_side(
    summaries: Mapping[str, Mapping[str, pd.DataFrame]],
    reference: pd.DataFrame | None = None,
) -> pd.DataFrame:
    """The thesis' printed indices beside several sources' case summaries, long format.

    The table of issue 12: the thesis, the thesis' design with its two calibrations and
    the robust design, per campaign, case and index, with the Wilson intervals of ours.

    Parameters
    ----------
    summaries : Mapping of str to Mapping of str to pandas.DataFrame
        Per source (e.g. ``"thesis design"``), per campaign of :data:`CAMPAIGNS`, a case
        summary (:func:`case_summary`); a campaign may be left out.
    reference : pandas.DataFrame, optional
        The thesis' tables (:func:`aocs.thesis.result_tables` by default).

    Returns
    -------
    pandas.DataFrame
        Columns ``campaign``, ``kind``, ``index`` (``detection_pct``,
        ``equipment_isolation_pct``, ``false_alarm_pct``), ``source`` (``"thesis"`` for
        the printed value, then the keys of ``summaries``), ``value``, ``lo``, ``hi``
        (NaN for the thesis), ``n_runs``.

    Raises
    ------
    ValueError
        For an unknown campaign.
    """
    ref = thesis.result_tables() if reference is None else reference
    shown = ("detection_pct", "equipment_isolation_pct", "false_alarm_pct")
    for per_campaign in summaries.values():
        for campaign in per_campaign:
            check_parameters({"campaign": campaign}, {"campaign": Options(CAMPAIGNS)})
    records = []
    for campaign in CAMPAIGNS:
        printed = ref[ref["campaign"] == campaign].set_index("case")
        for kind in _ordered(pd.Index(printed.index)):
            for column in shown:
                value = printed.at[kind, column] if column in printed else math.nan
                records.append((campaign, kind, column, "thesis", float(value), *[math.nan] * 3))
                for source, per_campaign in summaries.items():
                    table = per_campaign.get(campaign)
                    if table is None or kind not in table.index:
                        continue
                    row = table.loc[kind]
                    records.append(
                        (
                            campaign,
                            kind,
                            column,
                            source,
                            float(row[column]),
                            float(row.get(f"{column}_lo", math.nan)),
                            float(row.get(f"{column}_hi", math.nan)),
                            float(row.get("n_runs", math.nan)),
                        )
                    )
    return pd.DataFrame(
        records, columns=["campaign", "kind", "index", "source", "value", "lo", "hi", "n_runs"]
    )


def isolation_confusion(rows: pd.DataFrame, column: str = "isolated_as") -> pd.DataFrame:
    """How a campaign isolated the detected runs of each fault: its confusion matrix.

    Each finished (``status == "ok"``), detected run of a fault case counts once, in the
    row of the label a correct FDI system gives its fault
    (:func:`aocs.fdi.outcome.expected_label`: ``thrusters``, ``rw<i>_friction``,
    ``rw<i>_tachometer``) and the column of the label it was isolated as.

    Parameters
    ----------
    rows : pandas.DataFrame
        Campaign rows with ``kind``, ``component``, ``status``, ``detected`` and
        ``column`` (any number of fault kinds; ``none`` rows are left out).
    column : str, default "isolated_as"
        The isolation column: ``isolated_as``, or ``isolated_as_at_<scale>`` of a kept
        threshold scale (:func:`aocs.fdi.outcome.isolation_column`).

    Returns
    -------
    pandas.DataFrame
        Counts (int), index the true labels present, in :data:`aocs.fdi.isolation.LABELS`
        order (name ``fault``), columns every label of :data:`~aocs.fdi.isolation.LABELS`
        (name ``isolated_as``).

    Raises
    ------
    ValueError
        When a column is missing or an isolation label is not one of ``LABELS``.

    Examples
    --------
    >>> import pandas as pd
    >>> rows = pd.DataFrame({"kind": ["leakage", "rw_friction", "rw_friction", "none"],
    ...                      "component": [3, 2, 2, pd.NA], "status": "ok",
    ...                      "detected": [True, True, False, False],
    ...                      "isolated_as": ["thrusters", "thrusters", "", ""]})
    >>> c = isolation_confusion(rows)
    >>> c.loc["thrusters", "thrusters"], c.loc["rw2_friction", "thrusters"], int(c.sum().sum())
    (np.int64(1), np.int64(1), 2)
    """
    checked = check_parameters(
        {"rows": rows, "column": column},
        {"rows": [InstanceOf(pd.DataFrame, "a pandas DataFrame")], "column": [InstanceOf(str)]},
    )
    rows, column = checked["rows"], checked["column"]
    missing = [c for c in ("kind", "component", "status", "detected", column) if c not in rows]
    if missing:
        raise ValueError(f"campaign rows need the columns {missing}; have {list(rows.columns)}")
    faulty = rows[(rows["kind"] != "none") & (rows["status"] == "ok")]
    counted = faulty[faulty["detected"].astype(bool)]
    labels = counted[column].astype(str)
    bad = sorted(set(labels) - set(LABELS))
    if bad:
        raise ValueError(f"isolation labels must be one of {list(LABELS)}, got {bad}")
    truth = [
        expected_label(Fault(str(k), None if pd.isna(c) else int(c)))
        for k, c in zip(counted["kind"], counted["component"], strict=True)
    ]
    out = pd.crosstab(
        pd.Series(truth, name="fault"), pd.Series(labels.to_numpy(), name="isolated_as")
    )
    present = [lab for lab in LABELS if lab in out.index]
    out = out.reindex(index=present, columns=list(LABELS), fill_value=0).astype(np.int64)
    out.index.name, out.columns.name = "fault", "isolated_as"
    return out
