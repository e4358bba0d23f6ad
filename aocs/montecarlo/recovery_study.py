"""Recovery over a campaign's draws (issue 14): pointing and fuel with and without it.

:func:`recovery_draws` reruns the first draws of a thruster-fault campaign (the rows'
faults, seeds and uncertainties: :func:`aocs.montecarlo.sampling.sample_runs`,
:func:`~aocs.montecarlo.sampling.run_seed`) with :func:`aocs.recovery.simulate_with_recovery`
and tabulates, per run, what the diagnosis found, the pointing error over the observation
phases after the switch, the largest wheel speed after the unloading and the impulse
delivered, each without and with the recovery; :func:`recovery_summary` condenses the
table per fault kind.

:func:`friction_sweep_draws` does the same for the wheel friction case with the friction
sweep (:func:`aocs.recovery.simulate_friction_sweep`): per run the passive window's and
the sweep's m̂_c and m̂_v with their standard errors beside the drawn truth, and what the
sweep costs in pointing; :func:`friction_sweep_summary` gives their bias, RMS and
interval coverage.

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
from scipy import stats

from aocs._validate import Boolean, Integer, Options, Real, check_parameters
from aocs.fdi.designs import FDI_CHOICES, fdi_design
from aocs.model.case import load_case
from aocs.model.faults import THRUSTER_FAULTS
from aocs.montecarlo import sampling
from aocs.montecarlo.thruster_diagnosis import magnitude_accuracy
from aocs.recovery import simulate_friction_sweep, simulate_with_recovery

__all__ = [
    "recovery_draws",
    "recovery_summary",
    "friction_sweep_draws",
    "friction_sweep_summary",
    "POINTING_GOAL_ARCSEC",
]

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
    return pd.DataFrame(_map(_one, jobs, c["workers"]))


def _map(one, jobs: list, workers: int | None) -> list[dict]:
    """``one`` over the jobs, in this process (``workers`` 1) or a pool, in order."""
    if workers == 1:
        return [one(j) for j in jobs]
    with ProcessPoolExecutor(workers) as pool:
        return list(pool.map(one, jobs))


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


def _one_sweep(args: tuple) -> dict:
    index, seed, uncertain, fdi, row = args
    fault = sampling.row_fault(row, load_case())
    out = {
        "run_index": index,
        "component": fault.component,
        "coulomb_magnitude": fault.coulomb_magnitude,
        "viscous_magnitude": fault.viscous_magnitude,
        "t_f_s": fault.t_f_s,
    }
    try:
        r = simulate_friction_sweep(
            fault, seed=sampling.run_seed(seed, "rw_friction", index), uncertain=uncertain,
            fdi=fdi,
        )  # fmt: skip
    except Exception as exc:  # a failed run is a row, never a lost run
        out.update(status="failed", error=f"{type(exc).__name__}: {exc}")
        out["error"] += "\n" + "".join(traceback.format_exception(exc, limit=-2))
        return out
    d, s = r.diagnosis, r.sweep
    dt = load_case().simulation.dt_s
    out.update(
        status="ok",
        error="",
        isolated_as=r.without.outcome()["isolated_as"],
        passive_coulomb=np.nan if d is None else d.magnitude,
        passive_coulomb_sigma=np.nan if d is None else d.magnitude_sigma,
        passive_viscous=np.nan if d is None else d.viscous,
        passive_viscous_sigma=np.nan if d is None else d.viscous_sigma,
        sweep_start_s=np.nan if s is None else s.start_step * dt,
        sweep_wheel=np.nan if s is None else s.wheel,
        sweep_coulomb=np.nan if s is None else s.coulomb,
        sweep_coulomb_sigma=np.nan if s is None else s.coulomb_sigma,
        sweep_viscous=np.nan if s is None else s.viscous,
        sweep_viscous_sigma=np.nan if s is None else s.viscous_sigma,
        pointing_without_arcsec=r.pointing_rms_without_arcsec,
        pointing_with_arcsec=r.pointing_rms_with_arcsec,
        wheel_speed_without_rad_s=r.without.max_wheel_speed_rad_s,
        wheel_speed_with_rad_s=r.wheel_speed_with_rad_s,
        wheel_command_with_Nm=r.wheel_command_with_Nm,
    )
    return out


def friction_sweep_draws(
    n_runs: int,
    seed: int = 2019,
    uncertain: bool = False,
    fdi: bool | str = True,
    workers: int | None = None,
) -> pd.DataFrame:
    """The friction sweep on the first ``n_runs`` draws of the wheel friction campaign.

    Parameters
    ----------
    n_runs : int
        Runs, the campaign's indices ``0 .. n_runs - 1``.
    seed : int, default 2019
        Campaign seed.
    uncertain : bool, default False
        The second campaign's draws (3.1.5).
    fdi : bool or str, default True
        The FDI design that detects and isolates.
    workers : int, optional
        Worker processes (default: all cores; 1 runs in this process).

    Returns
    -------
    pandas.DataFrame
        ``run_index``, ``component`` (the drawn wheel), ``coulomb_magnitude`` and
        ``viscous_magnitude`` (the drawn m_c, m_v), ``t_f_s``, ``status`` (``ok`` or
        ``failed``, ``error`` says why), ``isolated_as``; ``passive_*`` and ``sweep_*``:
        m̂_c (``coulomb``), m̂_v (``viscous``) and their ``_sigma`` from the window after
        the first alarm and from the sweep (NaN: no sweep, the alarm was not isolated to
        a wheel's friction), ``sweep_start_s``, ``sweep_wheel``; the pointing without
        and with the sweep over the observation phases from its start
        (``pointing_*_arcsec``), the largest wheel speed without and with it
        (``wheel_speed_*_rad_s``) and the swept run's largest motor command.

    Raises
    ------
    ValueError
        For a bad argument, before any run.
    """
    c = check_parameters(
        {"n_runs": n_runs, "uncertain": uncertain, "seed": seed, "fdi": fdi, "workers": workers},
        {
            "n_runs": Integer(1),
            "uncertain": Boolean(),
            "seed": Integer(0),
            "fdi": FDI_CHOICES,
            "workers": [None, Integer(1)],
        },
    )
    if fdi_design(c["fdi"]) is None:
        raise ValueError("fdi must name an FDI system (True or a design name), got False")
    draws = sampling.sample_runs("rw_friction", c["n_runs"], c["seed"], load_case())
    jobs = [
        (i, c["seed"], c["uncertain"], c["fdi"], draws.iloc[i].to_dict())
        for i in range(c["n_runs"])
    ]
    return pd.DataFrame(_map(_one_sweep, jobs, c["workers"]))


def friction_sweep_summary(table: pd.DataFrame, level: float = 0.95) -> pd.DataFrame:
    """Bias, RMS and interval coverage of m̂_c and m̂_v, passive and swept.

    Over the runs whose alarm was isolated to the faulty wheel's friction (the sizing is
    for correctly isolated runs); relative errors ``m̂ / m − 1``.

    Parameters
    ----------
    table : pandas.DataFrame
        Rows of :func:`friction_sweep_draws`.
    level : float, default 0.95
        Nominal level of the intervals ``m̂ ± z σ``.

    Returns
    -------
    pandas.DataFrame
        Index ``(estimate, factor)``: ``passive`` or ``sweep`` and ``coulomb`` or
        ``viscous``; ``n_sized``, ``magnitude_bias_pct``, ``magnitude_rms_pct``,
        ``coverage_pct`` (:func:`aocs.montecarlo.thruster_diagnosis.magnitude_accuracy`),
        ``sigma_median``. One more row ``(sweep, cost)`` has ``n_sized`` the swept runs,
        ``pointing_within_goal_pct`` (under :data:`POINTING_GOAL_ARCSEC`),
        ``pointing_max_arcsec``, ``pointing_without_max_arcsec``,
        ``wheel_speed_max_rad_s``, ``wheel_speed_without_max_rad_s`` and
        ``wheel_command_max_Nm``.
    """
    lvl = check_parameters(
        {"level": level}, {"level": Real(0.0, 1.0, low_open=True, high_open=True)}
    )["level"]
    z = float(stats.norm.ppf(0.5 + lvl / 2.0))
    ok = table[table["status"].eq("ok")]
    named = ok[ok["isolated_as"].eq(ok["component"].map(lambda w: f"rw{int(w)}_friction"))]
    out = []
    for estimate in ("passive", "sweep"):
        for factor, truth in (("coulomb", "coulomb_magnitude"), ("viscous", "viscous_magnitude")):
            sized = named[named[f"{estimate}_{factor}"].notna()]
            accuracy = magnitude_accuracy(
                sized[truth].to_numpy(dtype=float),
                sized[f"{estimate}_{factor}"].to_numpy(dtype=float),
                sized[f"{estimate}_{factor}_sigma"].to_numpy(dtype=float),
                z,
            )
            out.append(
                {
                    "estimate": estimate,
                    "factor": factor,
                    "n_sized": len(sized),
                    **accuracy,
                    "sigma_median": float(sized[f"{estimate}_{factor}_sigma"].median()),
                }
            )
    swept = named[named["sweep_viscous"].notna()]
    out.append(
        {
            "estimate": "sweep",
            "factor": "cost",
            "n_sized": len(swept),
            "pointing_within_goal_pct": 100.0
            * float((swept["pointing_with_arcsec"] < POINTING_GOAL_ARCSEC).mean()),
            "pointing_max_arcsec": float(swept["pointing_with_arcsec"].max()),
            "pointing_without_max_arcsec": float(swept["pointing_without_arcsec"].max()),
            "wheel_speed_max_rad_s": float(swept["wheel_speed_with_rad_s"].max()),
            "wheel_speed_without_max_rad_s": float(swept["wheel_speed_without_rad_s"].max())
            if "wheel_speed_without_rad_s" in swept
            else np.nan,
            "wheel_command_max_Nm": float(swept["wheel_command_with_Nm"].max()),
        }
    )
    return pd.DataFrame(out).set_index(["estimate", "factor"])
