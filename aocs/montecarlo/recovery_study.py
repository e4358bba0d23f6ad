"""Recovery over a campaign's draws (issue 14): pointing and fuel with and without it.

:func:`recovery_draws` reruns the first draws of a thruster-fault campaign (the rows'
faults, seeds and uncertainties: :func:`aocs.montecarlo.sampling.sample_runs`,
:func:`~aocs.montecarlo.sampling.run_seed`) with :func:`aocs.recovery.simulate_with_recovery`
and tabulates, per run, what the diagnosis found, the pointing error over the observation
phases after the switch, the largest wheel speed after the unloading and the impulse
delivered, each without and with the recovery; :func:`recovery_summary` condenses the
table per fault kind.

Examples
--------
>>> from aocs.montecarlo.recovery_study import recovery_draws
>>> table = recovery_draws("stuck_open", 2, workers=1)  # doctest: +SKIP
>>> bool((table["pointing_with_arcsec"] < 10).all())  # doctest: +SKIP
True
"""

from __future__ import annotations

import traceback
from concurrent.futures import ProcessPoolExecutor

import numpy as np
import pandas as pd

from aocs._validate import Boolean, Integer, Options, Real, check_parameters
from aocs.fdi.designs import FDI_CHOICES, fdi_design
from aocs.model.case import load_case
from aocs.model.faults import THRUSTER_FAULTS
from aocs.montecarlo import sampling
from aocs.recovery import simulate_with_recovery

__all__ = ["recovery_draws", "recovery_summary", "POINTING_GOAL_ARCSEC"]

#: Issue 14's goal: the pointing error after isolation under this RMS, arcsec.
POINTING_GOAL_ARCSEC = 10.0


def _one(args: tuple) -> dict:
    kind, index, seed, uncertain, fdi, row = args
    case = load_case()
    fault = sampling.row_fault(row, case)
    out = {
        "kind": kind,
        "run_index": index,
        "component": fault.component,
        "magnitude": fault.magnitude,
        "t_f_s": fault.t_f_s,
    }
    try:
        r = simulate_with_recovery(
            fault, seed=sampling.run_seed(seed, kind, index), uncertain=uncertain, fdi=fdi
        )
    except Exception as exc:  # a refused recovery is a row, never a lost run
        out.update(status="failed", error=f"{type(exc).__name__}: {exc}")
        out["error"] += "\n" + "".join(traceback.format_exception(exc, limit=-2))
        return out
    d = r.diagnosis
    correction = None if r.recovered is None else r.recovered.recovery.correction
    out.update(
        status="ok",
        error="",
        diagnosed_as=None if d is None else d.label,
        diagnosed_kind=None if d is None else d.kind,
        diagnosed_magnitude=np.nan if d is None else d.magnitude,
        corrected_magnitude=np.nan if correction is None else correction[1].magnitude,
        recovery_s=np.nan if r.recovery_step is None else r.recovery_step * case.simulation.dt_s,
        pointing_without_arcsec=r.pointing_rms_without_arcsec,
        pointing_with_arcsec=r.pointing_rms_with_arcsec,
        wheel_speed_without_rad_s=r.wheel_speed_without_rad_s,
        wheel_speed_with_rad_s=r.wheel_speed_with_rad_s,
        impulse_without_Ns=r.impulse_without_Ns,
        impulse_with_Ns=r.impulse_with_Ns,
    )
    return out


def recovery_draws(
    kind: str,
    n_runs: int,
    seed: int = 2019,
    uncertain: bool = False,
    fdi: bool | str = True,
    workers: int | None = None,
) -> pd.DataFrame:
    """Recovery on the first ``n_runs`` draws of a thruster-fault campaign, one row per run.

    Parameters
    ----------
    kind : {"leakage", "loe", "stuck_closed", "stuck_open"}
        The thruster fault kind.
    n_runs : int
        Runs, the campaign's indices ``0 .. n_runs - 1``.
    seed : int, default 2019
        Campaign seed.
    uncertain : bool, default False
        The second campaign's draws (3.1.5).
    fdi : bool or str, default True
        The FDI design that detects, isolates and diagnoses.
    workers : int, optional
        Worker processes (default: all cores; 1 runs in this process).

    Returns
    -------
    pandas.DataFrame
        ``kind``, ``run_index``, ``component``, ``magnitude``, ``t_f_s``, ``status``
        (``ok`` or ``failed``: the recovery was refused, ``error`` says why),
        ``diagnosed_as``, ``diagnosed_kind``, ``diagnosed_magnitude`` (at the switch),
        ``corrected_magnitude`` (refitted at the window's end; NaN: no correction),
        ``recovery_s``
        (NaN: no thruster diagnosis, no recovery), and without/with the recovery:
        ``pointing_*_arcsec`` (RMS over the three axes of the observation phases after
        the switch), ``wheel_speed_*_rad_s`` (largest after the unloading of the
        fault's momentum), ``impulse_*_Ns`` (from the switch on).

    Raises
    ------
    ValueError
        For a bad argument, before any run.
    """
    c = check_parameters(
        {
            "kind": kind,
            "n_runs": n_runs,
            "uncertain": uncertain,
            "seed": seed,
            "fdi": fdi,
            "workers": workers,
        },
        {
            "kind": Options(tuple(THRUSTER_FAULTS)),
            "n_runs": Integer(1),
            "uncertain": Boolean(),
            "seed": Integer(0),
            "fdi": FDI_CHOICES,
            "workers": [None, Integer(1)],
        },
    )
    if fdi_design(c["fdi"]) is None:
        raise ValueError("fdi must name an FDI system (True or a design name), got False")
    draws = sampling.sample_runs(c["kind"], c["n_runs"], c["seed"], load_case())
    jobs = [
        (c["kind"], i, c["seed"], c["uncertain"], c["fdi"], draws.iloc[i].to_dict())
        for i in range(c["n_runs"])
    ]
    if c["workers"] == 1:
        rows = [_one(j) for j in jobs]
    else:
        with ProcessPoolExecutor(c["workers"]) as pool:
            rows = list(pool.map(_one, jobs))
    return pd.DataFrame(rows)


def recovery_summary(
    table: pd.DataFrame, goal_arcsec: float = POINTING_GOAL_ARCSEC
) -> pd.DataFrame:
    """Per fault kind: how many runs recovered, how well, and at what fuel.

    Parameters
    ----------
    table : pandas.DataFrame
        Rows of :func:`recovery_draws` (any kinds).
    goal_arcsec : float, default POINTING_GOAL_ARCSEC
        The pointing goal after the switch.

    Returns
    -------
    pandas.DataFrame
        Index ``kind``; ``n_runs``, ``n_refused``, ``n_recovered`` (a recovery ran),
        ``within_goal_without_pct`` and ``within_goal_with_pct`` (of the recovered runs,
        pointing under the goal), ``pointing_with_median_arcsec``,
        ``wheel_speed_with_max_rad_s``, ``wheels_within_limit_with_pct`` (after the
        unloading, every wheel below its speed limit to the end), ``extra_impulse_median_Ns``.
    """
    goal = check_parameters(
        {"goal_arcsec": goal_arcsec}, {"goal_arcsec": Real(0.0, low_open=True)}
    )["goal_arcsec"]
    limit = load_case().wheels.speed_limit_rad_s
    out = []
    for kind, part in table.groupby("kind", sort=False):
        ok = part[part["status"].eq("ok")]
        rec = ok[ok["recovery_s"].notna()]
        out.append(
            {
                "kind": kind,
                "n_runs": len(part),
                "n_refused": int((part["status"] != "ok").sum()),
                "n_recovered": len(rec),
                "within_goal_without_pct": 100.0
                * float((rec["pointing_without_arcsec"] < goal).mean())
                if len(rec)
                else np.nan,
                "within_goal_with_pct": 100.0 * float((rec["pointing_with_arcsec"] < goal).mean())
                if len(rec)
                else np.nan,
                "pointing_with_median_arcsec": float(rec["pointing_with_arcsec"].median())
                if len(rec)
                else np.nan,
                "wheel_speed_with_max_rad_s": float(rec["wheel_speed_with_rad_s"].max())
                if len(rec)
                else np.nan,
                "wheels_within_limit_with_pct": 100.0
                * float((rec["wheel_speed_with_rad_s"] < limit).mean())
                if len(rec)
                else np.nan,
                "extra_impulse_median_Ns": float(
                    (rec["impulse_with_Ns"] - rec["impulse_without_Ns"]).median()
                )
                if len(rec)
                else np.nan,
            }
        )
    return pd.DataFrame(out).set_index("kind")
