"""Which uncertainty source raises the second campaign's false alarms (issue 12).

With the shipped calibration (thresholds set on fault-free runs *without* uncertainties,
5.2), almost every fault-free run of the second campaign (3.1.5, Table 5.3) raises a
false alarm, the first mostly on the rate residual ``rate_y`` at the start of the first
slew (600 s). Before a cure is designed, this module attributes those alarms to the
uncertainty sources: it switches the sources of
:data:`aocs.model.uncertainty.UNCERTAINTY_SOURCES` on one at a time on the *same* seeds
(the run seeds of the second campaign's fault-free case,
``run_seed(2019, "none", i)``), so that every configuration sees the same noise and the
same drawn values, only fewer of them (:meth:`aocs.model.uncertainty.Uncertainty.restricted_to`),
and it shows which residual group each source trips, in which phase (observation or
slew), and by how much relative to its threshold.

What is measured
----------------
:data:`SOURCE_SETS` are the configurations: ``"none"`` (the nominal model, the first
campaign's fault-free case, for reference), each source alone, and ``"all"`` (today's
second campaign). For every (configuration, run) :func:`attribution_run` simulates the
fault-free run with its GLR traces (4.36) and keeps, from the FDI system's arming on
(``case.fdi.arm_after_s``; decisions are held at 0 before it):

* whether the run raises a false alarm (3.2.2: any alarm in a fault-free run), and the
  first alarm's residual and residual group (:data:`aocs.fdi.isolation.RESIDUAL_GROUPS`:
  attitude, rate, wheel speed, wheel friction; the attitude group holds both trackers'
  residuals, the residual's name tells which), its time and phase (``"observation k"``
  or ``"slew k"``, k from 1, of the guidance profile's
  :meth:`~aocs.model.guidance.GuidanceProfile.slew_windows` and
  :meth:`~aocs.model.guidance.GuidanceProfile.observation_windows`), and whether it came
  at the arming step itself;
* for each residual group and each phase type, the largest ``g_i(k) / Υ_i``, the GLR
  over its threshold (4.37): a value >= 1 is an alarm, and the value says how far the
  source pushes that group past (or how close to) its threshold.

:func:`attribution_table` sums the runs up per configuration: the false-alarm rate with
its 95 % Wilson interval (:func:`aocs.montecarlo.metrics.wilson_interval`), the most
frequent first-alarm residual, group and phase type, and the median and the largest of
each group x phase-type ratio over the runs.

The rates do not add up to today's: a run can cross with all sources on while under the
threshold with each alone (two trackers misaligned disagree by more than either with the
truth), and the first alarm of one source hides the later ones of another. So the ratios
matter as much as the rates: sources that trip the same group in the same phase add up, a
source that leaves every ratio where the nominal model has it can be left out of the cure.

The committed tables ``campaigns/attribution_uncertain.csv`` (per configuration) and
``campaigns/attribution_uncertain_runs.csv`` (per run) were written by
``python -m aocs.montecarlo.attribution --runs 30 --workers 2 --out
campaigns/attribution_uncertain.csv`` (8 configurations x 30 runs, the shipped
calibration; 6 min wall on the 2-core development machine, 2026-12-15);
:data:`SHIPPED_TABLE` and :data:`SHIPPED_RUNS` are their paths in a source checkout,
read by ``notebooks/fdi_strategy.ipynb``.

Examples
--------
>>> from aocs.montecarlo.attribution import SOURCE_SETS, phase_of
>>> list(SOURCE_SETS)[:3], SOURCE_SETS["star_tracker_1"]
(['none', 'inertia', 'star_tracker_1'], ('star_tracker_1',))
>>> phase_of(600.0), phase_of(599.9)
(('slew 1', 'slew'), ('observation 1', 'observation'))
"""

from __future__ import annotations

import argparse
import concurrent.futures as cf
import os
import sys
import time
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

from aocs._cache import code_fingerprint
from aocs._validate import (
    Boolean,
    InstanceOf,
    Integer,
    NonEmptyPath,
    Options,
    Real,
    Subset,
    check_parameters,
)
from aocs.fdi.calibration import Calibration
from aocs.fdi.designs import FDI_DESIGNS
from aocs.fdi.isolation import RESIDUAL_GROUPS, RESIDUAL_NAMES
from aocs.model.case import StudyCase, load_case
from aocs.model.scenario import scenario_for
from aocs.model.uncertainty import UNCERTAINTY_SOURCES
from aocs.montecarlo import campaign, metrics, sampling
from aocs.simulation import simulate

__all__ = [
    "SOURCE_SETS",
    "PHASE_TYPES",
    "SEED",
    "SHIPPED_TABLE",
    "SHIPPED_RUNS",
    "RUN_COLUMNS",
    "phase_of",
    "attribution_run",
    "attribution_runs",
    "attribution_table",
    "runs_path",
    "main",
]

#: The configurations compared on the same seeds: configuration name -> the uncertainty
#: sources switched on (the ``uncertain`` argument of :func:`aocs.simulate`). ``"none"``
#: is the nominal model (first campaign), ``"all"`` today's second campaign (3.1.5).
SOURCE_SETS: dict[str, tuple[str, ...]] = {
    "none": (),
    **{source: (source,) for source in UNCERTAINTY_SOURCES},
    "all": tuple(UNCERTAINTY_SOURCES),
}
#: The two kinds of phase of the scenario (5.1.1): at rest, and slewing.
PHASE_TYPES = ("observation", "slew")
#: Campaign seed of the attribution: the reference study's, whose fault-free uncertain
#: runs are today's false alarms.
SEED = 2019
#: The committed per-configuration table, in a source checkout (``campaigns/``).
SHIPPED_TABLE = Path(__file__).resolve().parents[2] / "campaigns" / "attribution_uncertain.csv"
#: The committed per-run rows beside it.
SHIPPED_RUNS = SHIPPED_TABLE.with_name("attribution_uncertain_runs.csv")

_KIND = "none"  # the fault-free case of the campaigns: its run seeds
_RATIO_COLUMNS = tuple(
    f"max_ratio_{group}_{phase}" for group in RESIDUAL_GROUPS for phase in PHASE_TYPES
)
#: Columns of one row of :func:`attribution_run`, before the drawn values
#: (:meth:`aocs.model.uncertainty.Uncertainty.as_dict`) that follow them.
RUN_COLUMNS = (
    "configuration",
    "sources",
    "run_index",
    "campaign_seed",
    "false_alarm",
    "first_alarm_residual",
    "first_alarm_residuals",
    "first_alarm_group",
    "first_alarm_s",
    "first_alarm_phase",
    "first_alarm_phase_type",
    "first_alarm_at_arming",
    "max_ratio",
    "max_ratio_residual",
    *_RATIO_COLUMNS,
    "wall_s",
    "code_fingerprint",
)
_GROUP_OF = {i: group for group, idx in RESIDUAL_GROUPS.items() for i in idx}


def _phases(case: StudyCase) -> tuple[np.ndarray, list[str], list[str]]:
    """Start times, labels and types of the scenario's phases, in time order."""
    guidance = scenario_for(case).guidance
    phases = [
        (start, f"observation {k}", "observation")
        for k, (start, _end) in enumerate(guidance.observation_windows(), start=1)
    ]
    phases += [
        (start, f"slew {k}", "slew")
        for k, (start, _end) in enumerate(guidance.slew_windows(), start=1)
    ]
    phases.sort(key=lambda p: p[0])
    starts = np.array([p[0] for p in phases])
    return starts, [p[1] for p in phases], [p[2] for p in phases]


def _phase_index(t_s: np.ndarray, starts: np.ndarray) -> np.ndarray:
    """Index of the phase each time falls in: phase j holds ``[start_j, start_{j+1})``."""
    return np.searchsorted(starts, t_s, side="right") - 1


def phase_of(t_s: float, case: StudyCase | None = None) -> tuple[str, str]:
    """The phase of the scenario a time falls in (5.1.1).

    A phase holds its start and not its end: the first slew starts at 600 s, so 600 s is
    in ``"slew 1"`` and 599.9 s in ``"observation 1"``; the scenario's end belongs to the
    last observation.

    Parameters
    ----------
    t_s : float
        Time in ``[0, case.simulation.t_end_s]``, s.
    case : StudyCase, optional
        The study case; the shipped one when omitted.

    Returns
    -------
    tuple of str
        The phase's label (``"observation k"`` or ``"slew k"``, k counted from 1 in each
        kind) and its type (one of :data:`PHASE_TYPES`).

    Raises
    ------
    ValueError
        For a time outside the scenario.

    Examples
    --------
    >>> phase_of(60.0), phase_of(9000.0)
    (('observation 1', 'observation'), ('observation 4', 'observation'))
    """
    case = load_case() if case is None else case
    t_end = float(scenario_for(case).guidance.observation_windows()[-1][1])
    t_s = check_parameters({"t_s": t_s}, {"t_s": Real(0.0, t_end)})["t_s"]
    starts, labels, types = _phases(case)
    j = int(_phase_index(np.array([t_s]), starts)[0])
    return labels[j], types[j]


def attribution_run(
    configuration: str,
    run_index: int,
    campaign_seed: int = SEED,
    case: StudyCase | None = None,
    calibration: Calibration | None = None,
    fdi: str = "thesis",
) -> dict[str, Any]:
    """Simulate one fault-free run of one configuration and summarise its alarms.

    The run's GLR traces (recorded at every step) are reduced to the figures below and
    dropped before returning, so a worker holds one run's traces at a time. This is the
    task :func:`attribution_runs` submits; its arguments are plain and picklable.

    Parameters
    ----------
    configuration : str
        A name of :data:`SOURCE_SETS`.
    run_index : int
        Index of the run, >= 0: the seed is
        ``aocs.montecarlo.sampling.run_seed(campaign_seed, "none", run_index)``, the
        fault-free case's seed of a campaign, for noise and drawn values alike.
    campaign_seed : int, default :data:`SEED`
        The campaign seed, >= 0.
    case : StudyCase, optional
        The study case; the shipped one when omitted.
    calibration : Calibration, optional
        The GLR calibration; the design's shipped (nominal) one when omitted.
    fdi : str, default "thesis"
        The FDI design (:data:`aocs.fdi.designs.FDI_DESIGNS`).

    Returns
    -------
    dict
        :data:`RUN_COLUMNS`: ``sources`` (the switched-on sources, comma-separated),
        ``false_alarm``; of the first alarm (None or NaN without one): the residual
        (among several crossing at the same step, the one furthest over its threshold),
        all residuals crossing at that step (comma-separated), its group, time (s),
        phase label and type, ``first_alarm_at_arming`` (at the arming step itself);
        ``max_ratio`` and ``max_ratio_residual``, the largest g/Υ of the run after
        arming and its residual; ``max_ratio_<group>_<phase type>`` the largest g/Υ of
        each residual group of :data:`aocs.fdi.isolation.RESIDUAL_GROUPS` in each phase
        type of :data:`PHASE_TYPES`; ``wall_s``; ``code_fingerprint`` (of the code
        that made the row, :func:`aocs._cache.code_fingerprint`); then the drawn values kept
        (:meth:`aocs.model.uncertainty.Uncertainty.as_dict`; zero for the sources
        switched off).

    Raises
    ------
    ValueError
        For an unknown configuration (the message names the allowed) or a bad index.
    """
    checked = check_parameters(
        {
            "configuration": configuration,
            "run_index": run_index,
            "campaign_seed": campaign_seed,
            "case": case,
            "calibration": calibration,
            "fdi": fdi,
        },
        {
            "configuration": Options(tuple(SOURCE_SETS)),
            "run_index": Integer(0),
            "campaign_seed": Integer(0),
            "case": [None, InstanceOf(StudyCase, "an aocs.StudyCase")],
            "calibration": [None, InstanceOf(Calibration, "an aocs Calibration")],
            "fdi": Options(tuple(FDI_DESIGNS)),
        },
    )
    name = checked["configuration"]
    index, seed_value = checked["run_index"], checked["campaign_seed"]
    case = load_case() if case is None else case
    sources = SOURCE_SETS[name]
    t0 = time.perf_counter()
    run = simulate(
        seed=sampling.run_seed(seed_value, _KIND, index),
        uncertain=sources if sources else False,
        case=case,
        record_every=1,
        calibration=calibration,
        fdi=checked["fdi"],
    )
    dt = case.simulation.dt_s
    arm_step = int(round(case.fdi.arm_after_s / dt))
    thresholds = np.asarray(run.calibration.thresholds, dtype=float)
    # g/Υ of every armed step; the traces are dropped right after
    ratio = np.asarray(run.traces.glr, dtype=float)[arm_step:] / thresholds
    steps = np.arange(arm_step, arm_step + ratio.shape[0]) * run.record_every
    starts, labels, types = _phases(case)
    phase = _phase_index(steps * dt, starts)
    slewing = np.isin(phase, [j for j, kind in enumerate(types) if kind == "slew"])
    first = np.asarray(run.fdi.first_cross, dtype=np.int64)
    outcome = run.outcome()
    uncertainty = run.uncertainty.as_dict()
    del run  # the traces: about 130 MB

    row: dict[str, Any] = {
        "configuration": name,
        "sources": ",".join(sources),
        "run_index": index,
        "campaign_seed": seed_value,
        "false_alarm": bool(outcome["false_alarm"]),
    }
    crossed = np.flatnonzero(first >= 0)
    if crossed.size:
        step = int(first[crossed].min())
        tied = crossed[first[crossed] == step]
        # decisions start at arming, so step >= arm_step: one trace row per step
        lead = int(tied[np.argmax(ratio[step - arm_step, tied])])
        t_first = step * dt
        j = int(_phase_index(np.array([t_first]), starts)[0])
        row.update(
            first_alarm_residual=RESIDUAL_NAMES[lead],
            first_alarm_residuals=",".join(RESIDUAL_NAMES[i] for i in tied),
            first_alarm_group=_GROUP_OF[lead],
            first_alarm_s=t_first,
            first_alarm_phase=labels[j],
            first_alarm_phase_type=types[j],
            first_alarm_at_arming=step == arm_step,
        )
    else:
        row.update(
            first_alarm_residual=None,
            first_alarm_residuals=None,
            first_alarm_group=None,
            first_alarm_s=float("nan"),
            first_alarm_phase=None,
            first_alarm_phase_type=None,
            first_alarm_at_arming=False,
        )
    peak = np.unravel_index(int(np.argmax(ratio)), ratio.shape)
    row["max_ratio"] = float(ratio[peak])
    row["max_ratio_residual"] = RESIDUAL_NAMES[int(peak[1])]
    for group, idx in RESIDUAL_GROUPS.items():
        per_step = ratio[:, list(idx)].max(axis=1)
        for kind, mask in (("observation", ~slewing), ("slew", slewing)):
            row[f"max_ratio_{group}_{kind}"] = (
                float(per_step[mask].max()) if mask.any() else float("nan")
            )
    row["wall_s"] = time.perf_counter() - t0
    row["code_fingerprint"] = code_fingerprint()
    row.update(uncertainty)
    return row


def _task(args: tuple) -> dict[str, Any]:
    return attribution_run(*args)


def attribution_runs(
    n_runs: int = 30,
    campaign_seed: int = SEED,
    case: StudyCase | None = None,
    calibration: Calibration | None = None,
    workers: int | None = None,
    configurations: Sequence[str] | str | None = None,
    progress: bool = False,
    fdi: str = "thesis",
) -> pd.DataFrame:
    """Every configuration's fault-free runs on the same seeds, one row per run.

    Parameters
    ----------
    n_runs : int, default 30
        Runs per configuration, >= 1 (run indices ``0 .. n_runs - 1``).
    campaign_seed : int, default :data:`SEED`
        The campaign seed, >= 0 (the seeds are the second campaign's fault-free ones).
    case : StudyCase, optional
        The study case; the shipped one when omitted.
    calibration : Calibration, optional
        The GLR calibration; the case's shipped (nominal) one when omitted.
    workers : int, optional
        Worker processes, >= 1 (default: all cores); with one, the runs are computed in
        this process. The rows do not depend on it (the seeds come from
        :func:`aocs.montecarlo.sampling.run_seed`).
    configurations : sequence of str or str, optional
        Names of :data:`SOURCE_SETS` (or one comma-separated string); all when omitted.
    progress : bool, default False
        Print a progress line to stderr now and then.
    fdi : str, default "thesis"
        The FDI design (:data:`aocs.fdi.designs.FDI_DESIGNS`), e.g. ``"robust"`` to see
        what is left of each source's effect (issue 12).

    Returns
    -------
    pandas.DataFrame
        :func:`attribution_run` rows, ordered by configuration (in the order of
        :data:`SOURCE_SETS`) then run index.

    Raises
    ------
    ValueError
        Before any run, for a bad argument (the message names the allowed values).

    Examples
    --------
    >>> runs = attribution_runs(1, configurations="none", workers=1)  # doctest: +SKIP
    >>> bool(runs["false_alarm"].iloc[0])  # doctest: +SKIP
    False
    """
    checked = check_parameters(
        {
            "n_runs": n_runs,
            "campaign_seed": campaign_seed,
            "case": case,
            "calibration": calibration,
            "workers": workers,
            "configurations": configurations,
            "progress": progress,
            "fdi": fdi,
        },
        {
            "n_runs": Integer(1),
            "campaign_seed": Integer(0),
            "case": [None, InstanceOf(StudyCase, "an aocs.StudyCase")],
            "calibration": [None, InstanceOf(Calibration, "an aocs Calibration")],
            "workers": [None, Integer(1)],
            "configurations": [None, Subset(tuple(SOURCE_SETS))],
            "progress": Boolean(),
            "fdi": Options(tuple(FDI_DESIGNS)),
        },
    )
    n, seed_value = checked["n_runs"], checked["campaign_seed"]
    chosen = checked["configurations"] or tuple(SOURCE_SETS)
    chosen = tuple(c for c in SOURCE_SETS if c in chosen)
    case = load_case() if case is None else case
    design = checked["fdi"]
    tasks = [(c, i, seed_value, case, calibration, design) for i in range(n) for c in chosen]
    n_workers = checked["workers"] or os.cpu_count() or 1
    lines = None
    if checked["progress"]:
        lines = campaign._ProgressLines(
            len(tasks), lambda s: print(s, file=sys.stderr, flush=True), "attribution runs"
        )
    rows: list[dict[str, Any]] = []
    try:
        if n_workers == 1 or len(tasks) == 1:
            for task in tasks:
                rows.append(_task(task))
                if lines is not None:
                    lines.update()
        else:
            pool = campaign._local_pool(min(n_workers, len(tasks)))
            futures = {pool.submit(_task, task): task for task in tasks}
            try:
                for fut in cf.as_completed(futures):
                    task = futures[fut]
                    try:
                        rows.append(fut.result())
                    except Exception as exc:
                        raise RuntimeError(
                            f"attribution run {task[1]} of configuration {task[0]!r} failed: "
                            f"{type(exc).__name__}: {exc}"
                        ) from exc
                    if lines is not None:
                        lines.update()
            finally:
                pool.shutdown(wait=True, cancel_futures=True)
    finally:
        if lines is not None:
            lines.close()
    order = {c: k for k, c in enumerate(SOURCE_SETS)}
    frame = pd.DataFrame(rows)
    frame = frame.sort_values(
        ["configuration", "run_index"],
        key=lambda s: s.map(order) if s.name == "configuration" else s,
    )
    return frame.reset_index(drop=True)


def _mode(values: pd.Series, order: Sequence[str]) -> tuple[Any, int]:
    """The most frequent value (ties: the first in ``order``) and its count."""
    counts = values.dropna().value_counts()
    if counts.empty:
        return None, 0
    rank = {v: k for k, v in enumerate(order)}
    best = sorted(counts.index, key=lambda v: (-counts[v], rank.get(v, len(rank)), str(v)))[0]
    return best, int(counts[best])


def attribution_table(runs: pd.DataFrame) -> pd.DataFrame:
    """The runs summed up per configuration.

    Parameters
    ----------
    runs : pandas.DataFrame
        :func:`attribution_runs` rows (or the same read back from a CSV file).

    Returns
    -------
    pandas.DataFrame
        Index ``configuration`` (in the order of :data:`SOURCE_SETS`); columns
        ``sources``, ``runs``, ``false_alarms``, ``false_alarm_pct`` with its 95 % Wilson
        interval ``false_alarm_pct_lo``/``_hi``; ``first_alarm_residual``,
        ``first_alarm_group`` and ``first_alarm_phase_type``, the most frequent among the
        runs with an alarm (ties: the first in the order of
        :data:`aocs.fdi.isolation.RESIDUAL_NAMES`, :data:`~aocs.fdi.isolation.RESIDUAL_GROUPS`,
        :data:`PHASE_TYPES`), each with ``_runs``, how many runs it was; ``at_arming``, the
        runs whose first alarm came at the arming step; ``first_alarm_median_s``; then for
        each residual group and phase type, ``ratio_<group>_<phase type>_median`` and
        ``_max``, the median and the largest over the runs of the run's largest g/Υ.

    Raises
    ------
    ValueError
        For a frame that is empty or lacks the columns of :data:`RUN_COLUMNS`, or with a
        configuration not in :data:`SOURCE_SETS`.

    Examples
    --------
    >>> rows = pd.DataFrame(
    ...     [{c: None for c in RUN_COLUMNS} | {"configuration": "none", "sources": "",
    ...       "false_alarm": False, "run_index": 0, "campaign_seed": 2019}]
    ... )
    >>> table = attribution_table(rows)
    >>> row = table.loc["none"]
    >>> int(row["runs"]), int(row["false_alarms"]), float(row["false_alarm_pct"])
    (1, 0, 0.0)
    >>> round(float(table.loc["none", "false_alarm_pct_hi"]), 1)  # Wilson, 0 of 1
    79.3
    """
    if not isinstance(runs, pd.DataFrame) or runs.empty:
        raise ValueError("runs must be a non-empty DataFrame of attribution_runs rows")
    optional = ("wall_s", "code_fingerprint")
    missing = [c for c in RUN_COLUMNS if c not in runs.columns and c not in optional]
    if missing:
        raise ValueError(f"runs lack the column(s) {', '.join(missing)} of attribution_runs rows")
    unknown = sorted(set(runs["configuration"]) - set(SOURCE_SETS))
    if unknown:
        raise ValueError(
            f"unknown configuration(s) {', '.join(map(str, unknown))}; allowed: "
            + ", ".join(SOURCE_SETS)
        )
    out = []
    for name in [c for c in SOURCE_SETS if c in set(runs["configuration"])]:
        sub = runs[runs["configuration"] == name]
        n = len(sub)
        flags = sub["false_alarm"].astype(object).where(sub["false_alarm"].notna(), False)
        k = int(flags.astype(bool).sum())
        lo, hi = metrics.wilson_interval(k, n)
        row: dict[str, Any] = {
            "configuration": name,
            "sources": ",".join(SOURCE_SETS[name]),
            "runs": n,
            "false_alarms": k,
            "false_alarm_pct": 100.0 * k / n,
            "false_alarm_pct_lo": 100.0 * lo,
            "false_alarm_pct_hi": 100.0 * hi,
        }
        for column, order in (
            ("first_alarm_residual", RESIDUAL_NAMES),
            ("first_alarm_group", tuple(RESIDUAL_GROUPS)),
            ("first_alarm_phase_type", PHASE_TYPES),
        ):
            row[column], row[f"{column}_runs"] = _mode(sub[column], order)
        arming = sub["first_alarm_at_arming"].astype(object)
        row["at_arming"] = int(arming.where(arming.notna(), False).astype(bool).sum())
        times = pd.to_numeric(sub["first_alarm_s"], errors="coerce").dropna()
        row["first_alarm_median_s"] = float(times.median()) if len(times) else float("nan")
        for column in _RATIO_COLUMNS:
            values = pd.to_numeric(sub[column], errors="coerce").dropna()
            stem = column.removeprefix("max_")
            row[f"{stem}_median"] = float(values.median()) if len(values) else float("nan")
            row[f"{stem}_max"] = float(values.max()) if len(values) else float("nan")
        out.append(row)
    return pd.DataFrame(out).set_index("configuration")


def runs_path(out: str | os.PathLike) -> Path:
    """The per-run file written beside a table: ``<stem>_runs<suffix>``.

    Parameters
    ----------
    out : str or path
        The table's path.

    Returns
    -------
    pathlib.Path

    Examples
    --------
    >>> runs_path("campaigns/attribution_uncertain.csv").as_posix()
    'campaigns/attribution_uncertain_runs.csv'
    """
    out = Path(check_parameters({"out": out}, {"out": NonEmptyPath()})["out"])
    return out.with_name(f"{out.stem}_runs{out.suffix or '.csv'}")


def main(argv: list[str] | None = None) -> None:
    """``python -m aocs.montecarlo.attribution``: the attribution, written as CSV.

    Parameters
    ----------
    argv : list of str, optional
        ``--runs N`` (default 30), ``--seed S`` (default 2019), ``--workers W``,
        ``--configurations a,b`` (default all), ``--out FILE.csv`` (the table; the runs
        go to ``FILE_runs.csv`` beside it), ``--force`` to write over existing files,
        ``--fdi DESIGN`` (default ``thesis``).
    """
    parser = argparse.ArgumentParser(
        prog="aocs attribution",
        description=(
            "Attribute the second campaign's fault-free false alarms to each uncertainty "
            "source, switched on one at a time on the same seeds (issue 12)."
        ),
    )
    parser.add_argument("--runs", type=int, default=30, help="runs per configuration")
    parser.add_argument("--seed", type=int, default=SEED, help="campaign seed")
    parser.add_argument("--workers", type=int, default=None, help="worker processes")
    parser.add_argument(
        "--configurations",
        default=None,
        help=f"comma-separated, among {', '.join(SOURCE_SETS)} (default: all)",
    )
    parser.add_argument("--out", default="attribution_uncertain.csv", help="the table's CSV file")
    parser.add_argument("--force", action="store_true", help="write over existing files")
    parser.add_argument(
        "--fdi", default="thesis", choices=tuple(FDI_DESIGNS), help="the FDI design"
    )
    args = parser.parse_args(argv)
    out = Path(check_parameters({"out": args.out}, {"out": NonEmptyPath()})["out"])
    targets = (out, runs_path(out))
    existing = [str(p) for p in targets if p.exists()]
    if existing and not args.force:
        parser.error(f"{' and '.join(existing)} exist(s); pass --force to write over")
    try:
        t0 = time.perf_counter()
        runs = attribution_runs(
            args.runs,
            args.seed,
            workers=args.workers,
            configurations=args.configurations,
            progress=True,
            fdi=args.fdi,
        )
        wall = time.perf_counter() - t0
    except ValueError as exc:  # a bad argument, refused before any run
        parser.error(str(exc))
    table = attribution_table(runs)
    out.parent.mkdir(parents=True, exist_ok=True)
    table.to_csv(out, float_format="%.6g")
    runs.to_csv(targets[1], index=False, float_format="%.6g")
    pd.set_option("display.width", 200)
    print(table.round(3).T.to_string())
    print(
        f"{len(runs)} runs in {wall:.1f} s wall; wrote {out} and {targets[1]}",
        flush=True,
    )


if __name__ == "__main__":
    main()
