"""Correlation of the Monte Carlo performance indices with the drawn uncertainties.

Reproduces the uncertainty analysis of thesis section 5.4.2 (Figs. 5.35-5.38, and per
fault kind Appendix C.3, Fig. C.4):

* :func:`uncertainty_correlations` - the correlation coefficient of every performance
  index with every uncertainty (Fig. 5.35 / C.4): the point-biserial correlation for the
  dichotomous 0/1 indices, Pearson's correlation (Matlab ``corrcoef`` in the thesis) for
  the time to detection over correctly detected runs.
* :func:`geometric_mean_groups` - the thesis' grouped uncertainties, "the mean value of
  the principal moments of inertia, wheels misalignment, and thrusters misalignment,
  which are calculated using the geometric mean" (5.4.2); a star-tracker group is added.
* :func:`alarm_free_ranges` - the inertia-error ranges of fault-free runs with and
  without false alarm (Figs. 5.36-5.38; thesis: about [-7 %, 7 %] (x), [-10 %, 7 %] (y),
  [-7 %, 10 %] (z) alarm free); :func:`alarm_free_ranges_vs_thesis` puts them beside the
  thesis' (:data:`aocs.thesis.ALARM_FREE_RANGES`).
* :func:`uncertainty_correlations_per_kind` - Fig. C.4's tables, one per fault kind, and
  :func:`undefined_correlation_reasons` - why a column of a table is undefined (nan).


Input ``rows`` is a campaign table as returned by :func:`aocs.montecarlo.campaign.load` (one row
per
run, columns of :func:`aocs.montecarlo.campaign.run_one`).
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np
import pandas as pd
from scipy import stats

from aocs import thesis
from aocs._validate import Real, check_parameters
from aocs.model.faults import FAULT_KINDS

__all__ = [
    "MIN_CORRELATION_RUNS",
    "min_correlation_runs",
    "GROUP_COLUMNS",
    "INDEX_COLUMNS",
    "BINARY_INDEX_COLUMNS",
    "UNCERTAINTY_COLUMNS",
    "alarm_free_ranges",
    "alarm_free_ranges_vs_thesis",
    "geometric_mean_groups",
    "point_biserial",
    "undefined_correlation_reasons",
    "uncertainty_correlations",
    "uncertainty_correlations_per_kind",
]

#: Relative errors of the principal inertias J(i,i) (signed, fraction of nominal).
INERTIA_COLUMNS: list[str] = [f"inertia_{a}_rel_error" for a in "xyz"]
#: Misalignment angles (rad) of the star trackers, the rate unit, wheels and thrusters.
STR_COLUMNS: list[str] = [f"str{i}_misalignment_rad" for i in (1, 2)]
RMU_COLUMNS: list[str] = ["rmu_misalignment_rad"]
WHEEL_COLUMNS: list[str] = [f"wheel{i}_misalignment_rad" for i in range(1, 5)]
THRUSTER_COLUMNS: list[str] = [f"thruster{i}_misalignment_rad" for i in range(1, 13)]

#: The uncertainty columns of a campaign row (``Uncertainty.as_dict``), in a fixed order:
#: principal inertias, star trackers, rate unit, wheels, thrusters.
UNCERTAINTY_COLUMNS: list[str] = [
    *INERTIA_COLUMNS,
    *STR_COLUMNS,
    *RMU_COLUMNS,
    *WHEEL_COLUMNS,
    *THRUSTER_COLUMNS,
]

#: Geometric-mean groups of :func:`geometric_mean_groups` and their member columns.
GROUPS: dict[str, list[str]] = {
    "inertia_gm": INERTIA_COLUMNS,
    "wheel_gm": WHEEL_COLUMNS,
    "thruster_gm": THRUSTER_COLUMNS,
    "str_gm": STR_COLUMNS,
}
GROUP_COLUMNS: list[str] = list(GROUPS)

#: The dichotomous (0/1) performance indices (point-biserial correlation).
BINARY_INDEX_COLUMNS: list[str] = [
    "detected",
    "false_alarm",
    "missed",
    "equipment_isolated",
    "fault_type_isolated",
]
#: All performance indices: the 0/1 ones and the continuous time to detection (Pearson).
INDEX_COLUMNS: list[str] = [*BINARY_INDEX_COLUMNS, "detection_time_s"]

_STATUS_OK = "ok"


def _as_float(values: object) -> np.ndarray:
    """1-D float array; booleans become 0/1, pandas NA / None become nan."""
    if not isinstance(values, pd.Series):
        values = pd.Series(np.asarray(values, dtype=object).ravel())
    return values.astype("Float64").to_numpy(dtype=float, na_value=np.nan)


ArrayLike = Sequence[float] | np.ndarray | pd.Series


def point_biserial(binary: ArrayLike, values: ArrayLike) -> tuple[float, float]:
    """Point-biserial correlation of a dichotomous 0/1 variable with a continuous one.

    Closed form (thesis 5.4.2, ref. [56]): with the ``n1`` observations of group 1 having
    mean ``M1``, the ``n0`` of group 0 mean ``M0``, ``n = n0 + n1`` and ``s_n`` the
    population (``ddof=0``) standard deviation of all ``values``,

    ``r = (M1 - M0) / s_n * sqrt(n1 * n0 / n**2)``,

    which equals Pearson's r of ``values`` with the 0/1 variable. The two-sided p-value is
    from Student's t with ``n - 2`` degrees of freedom, ``t = r sqrt((n-2) / (1-r^2))``.

    Parameters
    ----------
    binary : array_like
        The dichotomous variable: 0/1 or booleans. Pairs where either entry is missing
        (nan / NA) are dropped.
    values : array_like
        The continuous variable, same length.

    Returns
    -------
    r : float
        Correlation coefficient in [-1, 1].
    p : float
        Two-sided p-value of the null hypothesis ``r = 0``.
        ``(nan, nan)`` if either variable is constant or fewer than 3 pairs remain.

    Raises
    ------
    ValueError
        If the lengths differ or ``binary`` holds values other than 0 and 1.

    Examples
    --------
    >>> r, p = point_biserial([0, 0, 1, 1], [1.0, 2.0, 3.0, 4.0])
    >>> round(r, 4)
    0.8944
    >>> point_biserial([1, 1, 1], [1.0, 2.0, 3.0])
    (nan, nan)
    """
    b = _as_float(binary)
    x = _as_float(values)
    if b.shape != x.shape:
        raise ValueError(f"binary and values differ in length: {b.size} != {x.size}")
    keep = np.isfinite(b) & np.isfinite(x)
    b, x = b[keep], x[keep]
    if not np.isin(b, (0.0, 1.0)).all():
        raise ValueError("binary must hold only 0 and 1")
    n = b.size
    n1 = int(b.sum())
    n0 = n - n1
    if n < 3 or n1 == 0 or n0 == 0:
        return math.nan, math.nan
    s_n = float(np.std(x))
    if not s_n > 0.0:
        return math.nan, math.nan
    m1 = float(x[b == 1.0].mean())
    m0 = float(x[b == 0.0].mean())
    r = (m1 - m0) / s_n * math.sqrt(n1 * n0 / n**2)
    r = max(-1.0, min(1.0, r))
    dof = n - 2
    if abs(r) == 1.0:
        return r, 0.0
    t = r * math.sqrt(dof / (1.0 - r * r))
    p = float(2.0 * stats.t.sf(abs(t), dof))
    return r, p


def _geometric_mean_abs(block: np.ndarray) -> np.ndarray:
    """Row-wise geometric mean of ``|block|`` (0 if any entry is 0, nan if any is nan)."""
    with np.errstate(divide="ignore"):
        return np.exp(np.log(np.abs(block)).mean(axis=1))


def geometric_mean_groups(rows: pd.DataFrame) -> pd.DataFrame:
    """Per run, the geometric mean of the magnitudes of each group of uncertainties.

    Thesis 5.4.2 (Fig. 5.35) defines grouped uncertainties as "the mean value of the
    principal moments of inertia, wheels misalignment, and thrusters misalignment, which
    are calculated using the geometric mean"; the star-tracker group is added here. A
    geometric mean needs positive values, while the drawn relative inertia errors and the
    misalignment angles are signed, so the mean is taken of the absolute values ``|e|``:
    the group value is the typical *magnitude* of the error of its members,
    ``(prod |e_i|)**(1/m)``.

    Parameters
    ----------
    rows : pandas.DataFrame
        Campaign rows holding the columns of :data:`UNCERTAINTY_COLUMNS`.

    Returns
    -------
    pandas.DataFrame
        Same index as ``rows``; columns ``inertia_gm`` (3 relative inertia errors),
        ``wheel_gm`` (4 wheel misalignments, rad), ``thruster_gm`` (12 thruster
        misalignments, rad), ``str_gm`` (2 star-tracker misalignments, rad). A run with a
        missing member gives nan; one with a zero member gives 0.

    Examples
    --------
    >>> df = pd.DataFrame({"inertia_x_rel_error": [1.0], "inertia_y_rel_error": [-2.0],
    ...                    "inertia_z_rel_error": [4.0]})
    >>> geometric_mean_groups(df)["inertia_gm"].round(12).tolist()
    [2.0]
    """
    out = pd.DataFrame(index=rows.index)
    for name, cols in GROUPS.items():
        if all(c in rows.columns for c in cols):
            block = np.column_stack([_as_float(rows[c]) for c in cols])
            out[name] = _geometric_mean_abs(block)
        else:
            out[name] = np.nan
    return out


def _uncertainty_table(rows: pd.DataFrame) -> pd.DataFrame:
    """Uncertainty variables correlated by :func:`uncertainty_correlations`."""
    table = pd.DataFrame(index=rows.index)
    for c in UNCERTAINTY_COLUMNS:
        v = _as_float(rows[c]) if c in rows.columns else np.full(len(rows), np.nan)
        table[c] = v if c in INERTIA_COLUMNS else np.abs(v)
    return pd.concat([table, geometric_mean_groups(rows)], axis=1)


def uncertainty_correlations(rows: pd.DataFrame, *, with_p: bool = False) -> pd.DataFrame:
    """Correlation coefficients of the performance indices with the uncertainties.

    Thesis 5.4.2, Fig. 5.35 (global results) and Appendix C.3, Fig. C.4 (per fault kind:
    pass the rows of one kind). The 0/1 indices (:data:`BINARY_INDEX_COLUMNS`) use the
    point-biserial correlation (:func:`point_biserial`) over the finished runs where the
    index is defined (not NA, e.g. ``fault_type_isolated`` only exists for wheel faults);
    the time to detection uses Pearson's r (:func:`scipy.stats.pearsonr`, the thesis'
    Matlab ``corrcoef``) over the correctly detected runs only.

    Uncertainty variables (choice): the principal-inertia errors are kept *signed* (a
    larger or smaller true inertia than the filter's model act differently: thesis'
    alarm-free ranges are asymmetric, Fig. 5.37), while the misalignment angles enter as
    magnitudes ``|e|`` (their sign only reflects the random rotation axis). The
    geometric-mean groups (:func:`geometric_mean_groups`) are magnitudes, so
    ``inertia_gm`` captures a symmetric "large inertia error" effect that the signed
    per-axis columns can miss.

    Parameters
    ----------
    rows : pandas.DataFrame
        Campaign rows (:func:`aocs.montecarlo.campaign.load`). Only rows with ``status == "ok"``
        are
        used (all rows if there is no ``status`` column).
    with_p : bool, default False
        Also return the p-values.

    Returns
    -------
    pandas.DataFrame
        Index :data:`UNCERTAINTY_COLUMNS` + :data:`GROUP_COLUMNS`, columns
        :data:`INDEX_COLUMNS`; the correlation coefficients. An index (or uncertainty)
        that is constant over the used rows, or absent, gives nan. If ``with_p``, the
        columns are a MultiIndex ``(index, "r" | "p")``.

    Examples
    --------
    >>> import aocs.montecarlo.campaign as c  # doctest: +SKIP
    >>> rows = c.load("results", seed=2019, uncertain=True)  # doctest: +SKIP
    >>> uncertainty_correlations(rows).loc["inertia_gm", "false_alarm"]  # doctest: +SKIP
    """
    if "status" in rows.columns:
        rows = rows[rows["status"] == _STATUS_OK]
    unc = _uncertainty_table(rows)
    r_tab = pd.DataFrame(np.nan, index=unc.columns, columns=INDEX_COLUMNS, dtype=float)
    p_tab = r_tab.copy()
    for idx in BINARY_INDEX_COLUMNS:
        if idx not in rows.columns:
            continue
        b = _as_float(rows[idx])
        for u in unc.columns:
            r_tab.loc[u, idx], p_tab.loc[u, idx] = point_biserial(b, unc[u].to_numpy())
    if "detection_time_s" in rows.columns and "detected" in rows.columns:
        det = _as_float(rows["detected"]) == 1.0
        t = _as_float(rows["detection_time_s"])[det]
        for u in unc.columns:
            x = unc[u].to_numpy()[det]
            keep = np.isfinite(t) & np.isfinite(x)
            tt, xx = t[keep], x[keep]
            if tt.size >= 3 and np.ptp(tt) > 0 and np.ptp(xx) > 0:
                res = stats.pearsonr(xx, tt)
                r_tab.loc[u, "detection_time_s"] = float(res.statistic)
                p_tab.loc[u, "detection_time_s"] = float(res.pvalue)
    if not with_p:
        return r_tab
    out = pd.concat({"r": r_tab, "p": p_tab}, axis=1).swaplevel(axis=1)
    return out.reindex(columns=pd.MultiIndex.from_product([INDEX_COLUMNS, ["r", "p"]]))


def alarm_free_ranges(rows: pd.DataFrame) -> pd.DataFrame:
    """Inertia-error ranges of fault-free runs without and with a false alarm.

    Thesis 5.4.2, Figs. 5.36-5.38: over the fault-free runs (``kind == "none"``,
    ``status == "ok"``) the runs free of false alarm had principal-inertia errors within
    about [-7 %, 7 %] (x), [-10 %, 7 %] (y), [-7 %, 10 %] (z), while most runs with a false
    alarm had an error beyond +-9 % on some axis.

    Parameters
    ----------
    rows : pandas.DataFrame
        Campaign rows with ``kind``, ``false_alarm`` and ``inertia_{x,y,z}_rel_error``
        (and optionally ``status``). Rows with a missing ``false_alarm`` are ignored.

    Returns
    -------
    pandas.DataFrame
        Index ``x, y, z``; columns ``no_alarm_min``, ``no_alarm_max``, ``no_alarm_count``,
        ``alarm_min``, ``alarm_max``, ``alarm_count``. Errors are relative (fractions of
        the nominal inertia, 0.07 = 7 %); nan min/max for an empty group.

    Examples
    --------
    >>> df = pd.DataFrame({"kind": ["none"] * 3, "false_alarm": [False, False, True],
    ...                    "inertia_x_rel_error": [-0.05, 0.06, 0.12],
    ...                    "inertia_y_rel_error": [0.0, 0.0, 0.0],
    ...                    "inertia_z_rel_error": [0.0, 0.0, 0.0]})
    >>> alarm_free_ranges(df).loc["x", ["no_alarm_min", "no_alarm_max", "alarm_count"]].tolist()
    [-0.05, 0.06, 1.0]
    """
    sel = rows["kind"] == "none"
    if "status" in rows.columns:
        sel &= rows["status"] == _STATUS_OK
    sub = rows[sel]
    fa = _as_float(sub["false_alarm"])
    records = {}
    for axis, col in zip("xyz", INERTIA_COLUMNS, strict=True):
        e = _as_float(sub[col])
        rec: dict[str, float | int] = {}
        for label, mask in (("no_alarm", fa == 0.0), ("alarm", fa == 1.0)):
            v = e[mask & np.isfinite(e)]
            rec[f"{label}_min"] = float(v.min()) if v.size else math.nan
            rec[f"{label}_max"] = float(v.max()) if v.size else math.nan
            rec[f"{label}_count"] = int(v.size)
        records[axis] = rec
    out = pd.DataFrame.from_dict(records, orient="index")
    out.index.name = "axis"
    return out.astype({"no_alarm_count": int, "alarm_count": int})


def alarm_free_ranges_vs_thesis(rows: pd.DataFrame) -> pd.DataFrame:
    """Alarm-free inertia-error ranges of the fault-free runs beside the thesis' (Fig. 5.37).

    Parameters
    ----------
    rows : pandas.DataFrame
        Campaign rows, as for :func:`alarm_free_ranges`.

    Returns
    -------
    pandas.DataFrame
        The columns of :func:`alarm_free_ranges`, then ``thesis_min``, ``thesis_max``
        (:data:`aocs.thesis.ALARM_FREE_RANGES`) and ``within_thesis``: whether every alarm-free
        run of the axis lies inside the thesis' range (NA when no run is alarm free).
        Relative errors (0.07 = 7 %).

    Examples
    --------
    >>> df = pd.DataFrame({"kind": ["none"] * 2, "false_alarm": [False, True],
    ...                    "inertia_x_rel_error": [0.05, 0.2], "inertia_y_rel_error": [0.0, 0.0],
    ...                    "inertia_z_rel_error": [0.12, 0.0]})
    >>> alarm_free_ranges_vs_thesis(df)["within_thesis"].tolist()
    [True, True, False]
    """
    out = alarm_free_ranges(rows)
    out["thesis_min"] = [thesis.ALARM_FREE_RANGES[a][0] for a in out.index]
    out["thesis_max"] = [thesis.ALARM_FREE_RANGES[a][1] for a in out.index]
    within = [
        pd.NA if n == 0 else bool(lo >= tlo and hi <= thi)
        for n, lo, hi, tlo, thi in zip(
            out["no_alarm_count"],
            out["no_alarm_min"],
            out["no_alarm_max"],
            out["thesis_min"],
            out["thesis_max"],
            strict=True,
        )
    ]
    out["within_thesis"] = pd.array(within, dtype="boolean")
    return out


def uncertainty_correlations_per_kind(
    rows: pd.DataFrame, kinds: Sequence[str] | None = None
) -> dict[str, pd.DataFrame]:
    """The correlation table of :func:`uncertainty_correlations` per fault kind (Fig. C.4).

    Parameters
    ----------
    rows : pandas.DataFrame
        Campaign rows with a ``kind`` column.
    kinds : sequence of str, optional
        The kinds, in this order; default: those present, in :data:`aocs.FAULT_KINDS`
        order.

    Returns
    -------
    dict of pandas.DataFrame
        ``kind -> table`` (same layout as :func:`uncertainty_correlations`).
    """
    if kinds is None:
        present = set(rows["kind"])
        kinds = [k for k in FAULT_KINDS if k in present]
    return {k: uncertainty_correlations(rows[rows["kind"] == k]) for k in kinds}


def min_correlation_runs(r_noise: float = 0.5, alpha: float = 0.05) -> int:
    """Fewest runs from which uncorrelated data reach ``|r| >= r_noise`` with ``<= alpha``.

    Without correlation (and a normal uncertainty), ``t = r sqrt((n - 2) / (1 - r^2))``
    follows Student's t with ``n - 2`` degrees of freedom, for the point-biserial r (it
    is then the two-sample t statistic) as for Pearson's; so pure noise gives
    ``|r| >= t_c / sqrt(n - 2 + t_c^2)`` with probability ``alpha``, ``t_c`` the
    two-sided critical t. That bound falls with n; the answer is the first n at which it
    is at most ``r_noise``.

    Parameters
    ----------
    r_noise : float, default 0.5
        The |r| that noise should reach only rarely, in (0, 1).
    alpha : float, default 0.05
        How rarely: the two-sided probability, in (0, 1).

    Returns
    -------
    int
        The number of runs (16 for the defaults).

    Raises
    ------
    ValueError
        If ``r_noise`` or ``alpha`` is not in (0, 1).

    Examples
    --------
    >>> min_correlation_runs()
    16
    """
    unit = Real(0.0, 1.0, low_open=True, high_open=True)
    checked = check_parameters(locals(), {"r_noise": unit, "alpha": unit})
    r_noise, alpha = checked["r_noise"], checked["alpha"]
    n = 3
    while True:
        t_c = float(stats.t.ppf(1.0 - alpha / 2.0, n - 2))
        if t_c / math.sqrt(n - 2 + t_c * t_c) <= r_noise:
            return n
        n += 1


#: Fewest runs behind a coefficient that the heat maps colour (Figs. 5.35, C.4): below 16
#: runs, |r| of uncorrelated data exceeds 0.5 with more than 5 % probability
#: (:func:`min_correlation_runs`), e.g. r = +-1 from 3 runs is common.
MIN_CORRELATION_RUNS: int = min_correlation_runs()


def _index_support(rows: pd.DataFrame, index: str) -> tuple[int, np.ndarray]:
    """Runs used for one index and their values (detection time: detected runs only)."""
    if "status" in rows.columns:
        rows = rows[rows["status"] == _STATUS_OK]
    if index not in rows.columns:
        return 0, np.array([])
    v = _as_float(rows[index])
    if index == "detection_time_s":
        det = _as_float(rows["detected"]) == 1.0 if "detected" in rows.columns else False
        v = v[det]
    v = v[np.isfinite(v)]
    return int(v.size), v


def undefined_correlation_reasons(rows: pd.DataFrame) -> dict[str, str]:
    """Why the correlations of a performance index are undefined (Fig. 5.35 / C.4 notes).

    A correlation coefficient needs at least 3 runs and both variables non-constant; with
    the reconstructed study case almost every uncertain run raises a false alarm
    (environment-notes.md, finding 30), so e.g. ``false_alarm`` is constant (all 1) in
    most kinds and its point-biserial correlation does not exist.

    Parameters
    ----------
    rows : pandas.DataFrame
        Campaign rows (only ``status == "ok"`` rows are used).

    Returns
    -------
    dict
        ``index -> reason`` for each index of :data:`INDEX_COLUMNS` that has no defined
        correlation with any uncertainty, e.g. ``{"false_alarm": "constant (all 1, 150
        runs)", "fault_type_isolated": "not applicable (no run)"}``.

    Examples
    --------
    >>> df = pd.DataFrame({"false_alarm": [True] * 4, "detected": [False] * 4,
    ...                    "detection_time_s": [float("nan")] * 4})
    >>> undefined_correlation_reasons(df)["false_alarm"]
    'constant (all 1, 4 runs)'
    """
    out: dict[str, str] = {}
    for index in INDEX_COLUMNS:
        n, v = _index_support(rows, index)
        what = "detected runs" if index == "detection_time_s" else "runs"
        if n == 0:
            out[index] = "no detected run" if index == "detection_time_s" else "not applicable"
        elif n < 3:
            out[index] = f"only {n} {what}"
        elif np.ptp(v) == 0:
            out[index] = f"constant (all {v[0]:g}, {n} {what})"
    return out
