"""Per-run parameters of the Monte Carlo campaigns (3.2.1, 5.4, Table 5.3).

Every run of a campaign is named by ``(campaign_seed, kind, run_index)``. Its random
streams all derive from one :class:`numpy.random.SeedSequence` with spawn key
``(CASE_INDEX[kind], run_index)`` (:func:`run_seed`): the simulator spawns children
``(..., 0)`` for the noise and ``(..., 1)`` for the uncertain parameters
(:func:`aocs.simulation.run_seeds`), and the fault parameters of Table 5.3 come from child
``(..., 2)`` (:func:`sample_runs`). A run therefore has the same fault, noise and
uncertainties whatever the number of runs drawn, the first run index, the number of
workers, their order or the executor.

Distributions (Table 5.3): ``t_f ~ U(0, 7000]`` s; faulty thruster ``~ U{1..12}``; faulty
wheel ``~ U{1..4}``; the magnitudes (leakage m, LOE m, tachometer m, friction m_c and m_v)
uniform on their ``(low, high]`` ranges of ``case.faults``. The open low end is honoured by
drawing ``u`` in ``(0, 1]`` as ``1 - U[0, 1)``.

Examples
--------
>>> from aocs import load_case
>>> from aocs.montecarlo.sampling import row_fault, sample_runs, wald_runs
>>> runs = sample_runs("leakage", 3, campaign_seed=2019, case=load_case())
>>> list(runs["run_id"])
['leakage-00000', 'leakage-00001', 'leakage-00002']
>>> row_fault(runs.iloc[0], case=load_case()).kind
'leakage'
>>> wald_runs(0.95, 0.05)
385
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from typing import Any

import numpy as np
import pandas as pd
from scipy import stats

from aocs._validate import Integer, Options, Real, check_parameters
from aocs.model.case import StudyCase
from aocs.model.faults import FAULT_KINDS, THRUSTER_FAULTS, WHEEL_FAULTS, Fault

__all__ = ["CASE_INDEX", "COLUMNS", "row_fault", "run_seed", "sample_runs", "wald_runs"]

#: Stable index of each case (the position in :data:`aocs.model.faults.FAULT_KINDS`), the first
#: element of every run's spawn key.
CASE_INDEX: dict[str, int] = {kind: i for i, kind in enumerate(FAULT_KINDS)}

#: Columns of :func:`sample_runs`, in order.
COLUMNS = (
    "run_id",
    "kind",
    "run_index",
    "campaign_seed",
    "component",
    "magnitude",
    "coulomb_magnitude",
    "viscous_magnitude",
    "t_f_s",
)

#: Spawn-key child of a run's seed that draws its fault parameters (0 and 1 are the
#: simulator's noise and uncertainty children).
FAULT_CHILD = 2

# magnitude column -> FaultRanges attribute, per kind, in drawing order
_MAGNITUDE_RANGES: dict[str, tuple[tuple[str, str], ...]] = {
    "none": (),
    "leakage": (("magnitude", "leakage_magnitude"),),
    "loe": (("magnitude", "loe_magnitude"),),
    "stuck_closed": (),
    "stuck_open": (),
    "rw_friction": (
        ("coulomb_magnitude", "rw_friction_coulomb_magnitude"),
        ("viscous_magnitude", "rw_friction_viscous_magnitude"),
    ),
    "rw_tachometer": (("magnitude", "rw_tachometer_magnitude"),),
}


def run_seed(campaign_seed: int, kind: str, run_index: int) -> np.random.SeedSequence:
    """Seed of one campaign run, independent of worker count, order and executor.

    Parameters
    ----------
    campaign_seed : int
        Non-negative seed of the campaign.
    kind : str
        The case, one of :data:`aocs.model.faults.FAULT_KINDS`.
    run_index : int
        Non-negative index of the run within its case.

    Returns
    -------
    numpy.random.SeedSequence
        ``SeedSequence(campaign_seed, spawn_key=(CASE_INDEX[kind], run_index))``, to pass
        as the ``seed`` of :func:`aocs.simulate`.

    Raises
    ------
    ValueError
        For an unknown kind or a negative or non-integer seed or index.
    """
    c = check_parameters(
        {"campaign_seed": campaign_seed, "kind": kind, "run_index": run_index},
        {"campaign_seed": Integer(0), "kind": Options(FAULT_KINDS), "run_index": Integer(0)},
    )
    return np.random.SeedSequence(
        c["campaign_seed"], spawn_key=(CASE_INDEX[c["kind"]], c["run_index"])
    )


def _uniform_open_low(rng: np.random.Generator, low: float, high: float) -> float:
    """One draw from U(low, high]: ``u = 1 - U[0, 1)`` lies in (0, 1]."""
    u = 1.0 - rng.random()
    value = low + (high - low) * u
    if value <= low:  # rounding guard; cannot happen for the ranges of Table 5.3
        value = float(np.nextafter(low, np.inf))
    return min(value, high)


def _draw_row(kind: str, campaign_seed: int, run_index: int, case: StudyCase) -> dict[str, Any]:
    """Fault parameters of one run from its own generator (spawn-key child 2)."""
    row: dict[str, Any] = {
        "run_id": f"{kind}-{run_index:05d}",
        "kind": kind,
        "run_index": run_index,
        "campaign_seed": campaign_seed,
        "component": pd.NA,
        "magnitude": math.nan,
        "coulomb_magnitude": math.nan,
        "viscous_magnitude": math.nan,
        "t_f_s": math.nan,
    }
    if kind == "none":
        return row
    rng = np.random.default_rng(
        np.random.SeedSequence(campaign_seed, spawn_key=(CASE_INDEX[kind], run_index, FAULT_CHILD))
    )
    # fixed drawing order: t_f, component, magnitudes
    row["t_f_s"] = _uniform_open_low(rng, *case.faults.t_f_s)
    if kind in THRUSTER_FAULTS and kind != "loe":
        row["component"] = int(rng.integers(1, case.thrusters.count + 1))
    elif kind in WHEEL_FAULTS:
        row["component"] = int(rng.integers(1, case.wheels.count + 1))
    for column, attribute in _MAGNITUDE_RANGES[kind]:
        row[column] = _uniform_open_low(rng, *getattr(case.faults, attribute))
    return row


def sample_runs(
    kind: str, n_runs: int, campaign_seed: int, case: StudyCase, start: int = 0
) -> pd.DataFrame:
    """Draw the fault parameters of ``n_runs`` runs of one case (Table 5.3).

    Parameters
    ----------
    kind : str
        The case, one of :data:`aocs.model.faults.FAULT_KINDS`.
    n_runs : int
        Number of runs, at least 1.
    campaign_seed : int
        Non-negative seed of the campaign.
    case : StudyCase
        Gives the ranges (``case.faults``) and the thruster and wheel counts.
    start : int, default 0
        Index of the first run; rows ``start .. start + n_runs - 1`` are drawn.

    Returns
    -------
    pandas.DataFrame
        One row per run with the columns of :data:`COLUMNS`: ``run_id``
        (``f"{kind}-{run_index:05d}"``), ``kind``, ``run_index``, ``campaign_seed``,
        ``component`` (nullable ``Int64``, 1-based thruster or wheel; NA for ``loe`` and
        ``none``), ``magnitude``, ``coulomb_magnitude``, ``viscous_magnitude``, ``t_f_s``
        (floats, NaN where the kind takes none). Row ``i`` depends only on
        ``(campaign_seed, kind, run_index)``.

    Raises
    ------
    ValueError
        For an unknown kind, ``n_runs < 1``, or a negative seed or start.
    """
    c = check_parameters(
        {"kind": kind, "n_runs": n_runs, "campaign_seed": campaign_seed, "start": start},
        {
            "kind": Options(FAULT_KINDS),
            "n_runs": Integer(1),
            "campaign_seed": Integer(0),
            "start": Integer(0),
        },
    )
    seed, first = c["campaign_seed"], c["start"]
    rows = [_draw_row(kind, seed, i, case) for i in range(first, first + c["n_runs"])]
    frame = pd.DataFrame(rows, columns=list(COLUMNS))
    frame["run_index"] = frame["run_index"].astype("int64")
    frame["campaign_seed"] = frame["campaign_seed"].astype("int64")
    frame["component"] = frame["component"].astype("Int64")
    for column in ("magnitude", "coulomb_magnitude", "viscous_magnitude", "t_f_s"):
        frame[column] = frame[column].astype("float64")
    return frame


def _present(value: Any) -> bool:
    """True unless ``value`` is None, NaN or pandas.NA."""
    return value is not None and not bool(pd.isna(value))


def row_fault(row: Mapping[str, Any] | pd.Series, case: StudyCase | None = None) -> Fault:
    """The :class:`~aocs.model.faults.Fault` of one row of :func:`sample_runs`.

    Parameters
    ----------
    row : mapping or pandas.Series
        A row with ``kind`` and, as the kind needs, ``component``, ``magnitude``,
        ``coulomb_magnitude``, ``viscous_magnitude``, ``t_f_s`` (NaN/NA/None or missing
        where unused).
    case : StudyCase, optional
        When given, the fault is validated against it (:meth:`Fault.validate`).

    Returns
    -------
    Fault
        ``Fault()`` for kind ``none``.

    Raises
    ------
    ValueError
        For an unknown kind, or a fault the case rejects.
    """
    kind = check_parameters({"kind": str(row["kind"])}, {"kind": Options(FAULT_KINDS)})["kind"]
    if kind == "none":
        fault = Fault()
    else:

        def get(name: str) -> Any:
            value = row.get(name) if hasattr(row, "get") else row[name]
            return value if _present(value) else None

        component = get("component")
        values = {
            name: (float(v) if (v := get(name)) is not None else None)
            for name in ("magnitude", "coulomb_magnitude", "viscous_magnitude", "t_f_s")
        }
        fault = Fault(kind, component=int(component) if component is not None else None, **values)
    if case is not None:
        fault.validate(case)
    return fault


def wald_runs(
    confidence: float = 0.95, half_width: float = 0.05, p: float = 0.5, z: float | None = None
) -> int:
    """Minimum number of runs by Wald's proportion interval (3.2.1, eq. 3.24).

    ``N = z_{a/2}^2 p (1 - p) / Delta^2``, rounded up.

    Parameters
    ----------
    confidence : float, default 0.95
        Confidence level, in (0, 1).
    half_width : float, default 0.05
        Half length Delta of the interval, as a fraction, in (0, 1).
    p : float, default 0.5
        Expected fraction of success, in (0, 1); 0.5 maximises N.
    z : float, optional
        The normal quantile z_{a/2}; by default the two-decimal table value the thesis uses
        (1.96 for 95 %), so that ``wald_runs(0.95, 0.005) == 38416`` as in 3.2.1.

    Returns
    -------
    int
        The number of runs.

    Raises
    ------
    ValueError
        For an argument out of its range.
    """
    unit = Real(0.0, 1.0, low_open=True, high_open=True)
    c = check_parameters(
        {"confidence": confidence, "half_width": half_width, "p": p, "z": z},
        {"confidence": unit, "half_width": unit, "p": unit, "z": [None, Real(0.0, low_open=True)]},
    )
    confidence, half_width, p, z = c["confidence"], c["half_width"], c["p"], c["z"]
    if z is None:
        z = round(float(stats.norm.ppf(0.5 + confidence / 2.0)), 2)
    n = z * z * p * (1.0 - p) / (half_width * half_width)
    # the rounding keeps exact products (1.96^2 0.25 / 0.005^2 = 38416) from ceiling up
    return max(1, math.ceil(round(n, 6)))
