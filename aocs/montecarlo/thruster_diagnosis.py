"""The thruster diagnosis (issue 14) over a campaign's draws: which thruster, how large.

The campaign rows do not keep the signals after the alarm, so this reruns the campaign's
own draws (:func:`aocs.montecarlo.sampling.sample_runs`, the run seeds of
:func:`aocs.montecarlo.sampling.run_seed`: the same faults, noises and uncertainties as
the rows of the same seed and index) traced, and applies
:func:`aocs.fdi.thruster_faults.diagnose_run` to every detected run isolated to the
thrusters.

Examples
--------
>>> from aocs.montecarlo.thruster_diagnosis import diagnose_campaign_draws
>>> table = diagnose_campaign_draws("leakage", 2)  # doctest: +SKIP
>>> bool((table["est_thruster"] == table["component"]).all())  # doctest: +SKIP
True
"""

from __future__ import annotations

import numpy as np
import pandas as pd

from aocs._validate import Boolean, Integer, Options, Real, check_parameters
from aocs.fdi.designs import FDI_CHOICES, fdi_design
from aocs.fdi.thruster_faults import diagnose_run
from aocs.model.case import load_case
from aocs.model.faults import THRUSTER_FAULTS
from aocs.montecarlo import sampling
from aocs.simulation import simulate

__all__ = ["diagnose_campaign_draws"]


def diagnose_campaign_draws(
    kind: str,
    n_runs: int,
    uncertain: bool = False,
    seed: int = 2019,
    fdi: bool | str = True,
    window_s: float = 300.0,
) -> pd.DataFrame:
    """Diagnose the first ``n_runs`` draws of a thruster-fault campaign, one row per run.

    Parameters
    ----------
    kind : {"leakage", "loe", "stuck_closed", "stuck_open"}
        The thruster fault kind.
    n_runs : int
        Runs, the campaign's indices ``0 .. n_runs - 1``.
    uncertain : bool, default False
        The second campaign's draws (3.1.5).
    seed : int, default 2019
        Campaign seed.
    fdi : bool or str, default True
        The FDI design that detects and isolates (:data:`aocs.fdi.designs.FDI_DESIGNS`).
    window_s : float, default 300.0
        Window after the first alarm (:func:`aocs.fdi.thruster_faults.diagnose_run`).

    Returns
    -------
    pandas.DataFrame
        ``run_index``, ``component``, ``magnitude``, ``t_f_s``, ``detected``,
        ``isolated_as``; for the diagnosed runs also ``est_kind``, ``est_thruster``,
        ``est_magnitude``, ``est_sigma`` (NaN elsewhere).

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
            "window_s": window_s,
        },
        {
            "kind": Options(tuple(THRUSTER_FAULTS)),
            "n_runs": Integer(1),
            "uncertain": Boolean(),
            "seed": Integer(0),
            "fdi": FDI_CHOICES,
            "window_s": Real(0.0, low_open=True),
        },
    )
    if fdi_design(c["fdi"]) is None:
        raise ValueError("fdi must name an FDI system (True or a design name), got False")
    case = load_case()
    draws = sampling.sample_runs(c["kind"], c["n_runs"], c["seed"], case)
    rows = []
    for i in range(c["n_runs"]):
        fault = sampling.row_fault(draws.iloc[i].to_dict(), case)
        run = simulate(
            fault,
            seed=sampling.run_seed(c["seed"], c["kind"], i),
            uncertain=c["uncertain"],
            case=case,
            record_every=1,
            fdi=c["fdi"],
        )
        out = run.outcome()
        row = {
            "run_index": i,
            "component": fault.component,
            "magnitude": fault.magnitude,
            "t_f_s": fault.t_f_s,
            "detected": bool(out["detected"]),
            "isolated_as": out["isolated_as"],
            "est_kind": None,
            "est_thruster": np.nan,
            "est_magnitude": np.nan,
            "est_sigma": np.nan,
        }
        if out["detected"] and out["isolated_as"] == "thrusters":
            d = diagnose_run(run, c["window_s"])
            row.update(
                est_kind=d.kind,
                est_thruster=np.nan if d.thruster is None else d.thruster,
                est_magnitude=d.magnitude,
                est_sigma=d.magnitude_sigma,
            )
        rows.append(row)
    return pd.DataFrame(rows)
