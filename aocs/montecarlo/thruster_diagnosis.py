"""The thruster diagnosis (issue 14) over a campaign: which thruster, which kind, how large.

Every campaign row isolated to the thrusters carries the hypothesis bank's answer on the
window after its first alarm (:meth:`aocs.simulation.RunResult.thruster_diagnosis`:
``diagnosed_as``, ``diagnosed_kind``, ``diagnosed_magnitude``,
``diagnosed_magnitude_sigma``). From the rows:

- :func:`thruster_confusion` -- the true faulty thruster against the one named;
- :func:`kind_confusion` -- the true fault kind against the diagnosed one;
- :func:`diagnosis_summary` -- per fault kind, how often the thruster and the kind were
  right, and the magnitude estimate's relative bias, RMS and the coverage of its interval.

Examples
--------
>>> import pandas as pd
>>> rows = pd.DataFrame({"kind": ["leakage", "leakage"], "component": [3, 5],
...                      "status": "ok", "detected": True, "isolated_as": "thrusters",
...                      "diagnosed_as": ["thruster3", "thruster4"],
...                      "diagnosed_kind": ["leakage", "leakage"]})
>>> thruster_confusion(rows).loc["thruster5", "thruster4"]
np.int64(1)
"""

from __future__ import annotations

import numpy as np
import pandas as pd
from scipy import stats

from aocs._validate import InstanceOf, Real, check_parameters
from aocs.core.dimensions import N_THRUSTERS
from aocs.model.faults import THRUSTER_FAULTS

__all__ = [
    "THRUSTER_LABELS",
    "thruster_confusion",
    "kind_confusion",
    "diagnosis_summary",
    "magnitude_accuracy",
    "detected_rows",
]

#: What the bank names: a single thruster, or all of them (a loss of effectiveness).
THRUSTER_LABELS = (*(f"thruster{i}" for i in range(1, N_THRUSTERS + 1)), "thrusters")

#: The diagnosed kinds (:class:`aocs.fdi.thruster_faults.ThrusterDiagnosis`).
_KINDS = ("leakage", "stuck_open", "stuck_closed", "loe")

#: The magnitude the bank fits for each true kind when it diagnoses that kind: a leak's
#: opening and a loss of effectiveness' fraction are the drawn ``magnitude``; a stuck-open
#: thruster is a leak of 1; a stuck-closed one has the scale 1.
_TRUE_MAGNITUDE = {"leakage": None, "loe": None, "stuck_open": 1.0, "stuck_closed": 1.0}


def detected_rows(
    rows: pd.DataFrame, kinds: tuple[str, ...], need: tuple[str, ...]
) -> pd.DataFrame:
    """The rows of finished, detected runs of the given fault kinds.

    Parameters
    ----------
    rows : pandas.DataFrame
        Campaign rows.
    kinds : tuple of str
        Fault kinds kept.
    need : tuple of str
        Columns the caller reads.

    Returns
    -------
    pandas.DataFrame
        The rows with ``status`` ok, ``detected`` true and ``kind`` in ``kinds``.

    Raises
    ------
    ValueError
        For something other than a DataFrame, or rows without a needed column, naming it.
    """
    checked = check_parameters({"rows": rows}, {"rows": InstanceOf(pd.DataFrame, "a DataFrame")})
    rows = checked["rows"]
    missing = [c for c in ("kind", "status", "detected", *need) if c not in rows.columns]
    if missing:
        raise ValueError(
            f"campaign rows need the columns {missing} (campaigns run since issue 14 keep "
            "the diagnosis): rerun the campaign"
        )
    detected = rows["detected"].astype(object).where(rows["detected"].notna(), False)
    return rows[rows["kind"].isin(kinds) & rows["status"].eq("ok") & detected.astype(bool)]


def _detected_thruster_rows(rows: pd.DataFrame) -> pd.DataFrame:
    sel = detected_rows(rows, tuple(THRUSTER_FAULTS), ("component", "isolated_as", "diagnosed_as"))
    return sel[sel["isolated_as"].eq("thrusters")]


def _true_label(kind: str, component: object) -> str:
    return "thrusters" if kind == "loe" else f"thruster{int(component)}"


def thruster_confusion(rows: pd.DataFrame) -> pd.DataFrame:
    """The faulty thruster against the one the bank named, over the detected thruster faults.

    Each finished, detected thruster-fault run isolated to the thrusters counts once: row
    its true label (``thruster<i>``, or ``thrusters`` for a loss of effectiveness of
    all), column the label diagnosed (``undiagnosed`` when its window was too short).

    Parameters
    ----------
    rows : pandas.DataFrame
        Campaign rows.

    Returns
    -------
    pandas.DataFrame
        Counts; index the true labels present (name ``fault``), columns
        :data:`THRUSTER_LABELS` and ``undiagnosed`` (name ``diagnosed_as``).
    """
    sel = _detected_thruster_rows(rows)
    truth = [_true_label(k, c) for k, c in zip(sel["kind"], sel["component"], strict=True)]
    named = sel["diagnosed_as"].where(sel["diagnosed_as"].notna(), "undiagnosed")
    columns = [*THRUSTER_LABELS, "undiagnosed"]
    table = pd.crosstab(
        pd.Series(truth, name="fault"), pd.Series(named.to_numpy(), name="diagnosed_as")
    )
    present = [t for t in THRUSTER_LABELS if t in set(truth)]
    return table.reindex(index=present, columns=columns, fill_value=0).astype(int)


def kind_confusion(rows: pd.DataFrame) -> pd.DataFrame:
    """The true thruster fault kind against the diagnosed one.

    Parameters
    ----------
    rows : pandas.DataFrame
        Campaign rows.

    Returns
    -------
    pandas.DataFrame
        Counts; index the true kinds present (name ``fault``), columns the diagnosed kinds
        and ``undiagnosed`` (name ``diagnosed_kind``).
    """
    sel = _detected_thruster_rows(rows)
    named = sel["diagnosed_kind"].where(sel["diagnosed_kind"].notna(), "undiagnosed")
    table = pd.crosstab(
        pd.Series(sel["kind"].to_numpy(), name="fault"),
        pd.Series(named.to_numpy(), name="diagnosed_kind"),
    )
    present = [k for k in _KINDS if k in set(sel["kind"])]
    return table.reindex(index=present, columns=[*_KINDS, "undiagnosed"], fill_value=0).astype(int)


def magnitude_accuracy(
    truth: np.ndarray, estimate: np.ndarray, sigma: np.ndarray, z: float, prefix: str = ""
) -> dict[str, float]:
    """Relative bias and RMS of magnitude estimates, and the coverage of ``m̂ ± z σ̂``.

    Parameters
    ----------
    truth, estimate, sigma : ndarray, shape (n,)
        True magnitudes, estimates and their standard errors.
    z : float
        Half-width of the interval in standard errors.
    prefix : str, default ""
        Put before the keys (e.g. ``"viscous_"``).

    Returns
    -------
    dict
        ``magnitude_bias_pct``, ``magnitude_rms_pct`` (relative to the truth) and
        ``coverage_pct``, each NaN without runs.

    Examples
    --------
    >>> import numpy as np
    >>> magnitude_accuracy(np.array([1.0, 2.0]), np.array([1.1, 1.8]), np.array([0.05, 0.2]), 1.96)
    {'magnitude_bias_pct': 0.0, 'magnitude_rms_pct': 10.0, 'coverage_pct': 50.0}
    """
    truth, estimate, sigma = (np.asarray(a, dtype=float) for a in (truth, estimate, sigma))
    keys = ("magnitude_bias_pct", "magnitude_rms_pct", "coverage_pct")
    if truth.size == 0:
        return {prefix + k: np.nan for k in keys}
    rel = (estimate - truth) / truth
    values = (
        100.0 * float(rel.mean()),
        100.0 * float(np.sqrt(np.mean(rel**2))),
        100.0 * float(np.mean(np.abs(estimate - truth) <= z * sigma)),
    )
    return {prefix + k: round(v, 12) for k, v in zip(keys, values, strict=True)}


def diagnosis_summary(rows: pd.DataFrame, confidence: float = 0.95) -> pd.DataFrame:
    """How well the bank names and sizes the detected thruster faults, per fault kind.

    Parameters
    ----------
    rows : pandas.DataFrame
        Campaign rows.
    confidence : float, default 0.95
        Level of the magnitude interval ``m̂ ± z σ̂`` whose coverage is counted.

    Returns
    -------
    pandas.DataFrame
        Index the thruster fault kinds present (name ``kind``); columns ``n_diagnosed``
        (detected, isolated to the thrusters), ``thruster_pct`` (the true label named),
        ``kind_pct`` (the true kind diagnosed), and over the runs with both right:
        ``n_sized``, ``magnitude_bias_pct`` and ``magnitude_rms_pct`` (relative to the
        true magnitude: the drawn one, 1 for stuck open and stuck closed),
        ``coverage_pct`` (the true magnitude inside the interval).
    """
    level = check_parameters(
        {"confidence": confidence}, {"confidence": Real(0.0, 1.0, low_open=True, high_open=True)}
    )["confidence"]
    z = float(stats.norm.ppf(0.5 + level / 2.0))
    sel = _detected_thruster_rows(rows)
    out = []
    for kind in _KINDS:
        part = sel[sel["kind"].eq(kind)]
        if part.empty:
            continue
        truth = [_true_label(kind, c) for c in part["component"]]
        thruster_ok = part["diagnosed_as"].to_numpy(dtype=object) == np.array(truth, dtype=object)
        kind_ok = part["diagnosed_kind"].to_numpy(dtype=object) == kind
        both = part[thruster_ok & kind_ok]
        true_m = (
            both["magnitude"].to_numpy(dtype=float)
            if _TRUE_MAGNITUDE[kind] is None
            else np.full(len(both), _TRUE_MAGNITUDE[kind])
        )
        est = both["diagnosed_magnitude"].to_numpy(dtype=float)
        sigma = both["diagnosed_magnitude_sigma"].to_numpy(dtype=float)
        out.append(
            {
                "kind": kind,
                "n_diagnosed": len(part),
                "thruster_pct": 100.0 * thruster_ok.mean(),
                "kind_pct": 100.0 * kind_ok.mean(),
                "n_sized": len(both),
                **magnitude_accuracy(true_m, est, sigma, z),
            }
        )
    columns = ["kind", "n_diagnosed", "thruster_pct", "kind_pct", "n_sized"]
    columns += ["magnitude_bias_pct", "magnitude_rms_pct", "coverage_pct"]
    return pd.DataFrame(out, columns=columns).set_index("kind")
