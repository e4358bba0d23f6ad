"""The study: both campaigns of every case, its summaries and the notebooks' entry point.

- :func:`study` -- the thesis' two campaigns of all seven cases (5.4) plus the uncertain
  campaign with thresholds calibrated on uncertain runs, the summary tables 5.4-5.6 and,
  at the reference seed and size, the shipped reference study
  (:mod:`aocs.montecarlo.reference_study`);
- :func:`load_or_run` -- what the notebooks call: a complete stored campaign, the shipped
  reference study when it was made by the installed code, or a fresh campaign;
- :func:`main` -- ``aocs campaign`` (``python -m aocs campaign``).
"""

from __future__ import annotations

import argparse
import os
import time
from pathlib import Path

import pandas as pd

from aocs._cache import PACKAGE_DIR
from aocs._validate import Boolean, Integer, NonEmptyPath, Options, check_parameters
from aocs.fdi.calibration import default_calibration
from aocs.fdi.designs import FDI_DESIGNS
from aocs.model.case import load_case
from aocs.model.faults import FAULT_KINDS
from aocs.montecarlo import campaign, reference_study
from aocs.montecarlo.metrics import campaign_difference, case_summary

#: Seed and runs per case of the reference study (the committed summaries, the shipped rows).
REFERENCE_SEED, REFERENCE_RUNS = 2019, 150


def study(
    n_runs: int = 150,
    seed: int = 2019,
    *,
    workers: int | None = None,
    out_dir: str | Path = "results",
    summary_dir: str | Path | None = None,
    progress: bool = True,
    uncertain_thresholds: bool = True,
    refresh_reference: bool = False,
) -> dict[str, pd.DataFrame]:
    """Run the thesis' full study: both campaigns, all 7 cases (3.2.1, 5.4).

    Parameters
    ----------
    n_runs : int, default 150
        Runs per case and campaign (the thesis: 150, i.e. 2100 runs in all).
    seed : int, default 2019
        Campaign seed of both campaigns.
    workers : int, optional
        Worker processes (default: all cores).
    out_dir : str or Path, default "results"
        Where the campaigns' result files go.
    summary_dir : str or Path, optional
        If given, the summary tables are written there as ``summary_no_uncertainty.csv``,
        ``summary_uncertainty.csv`` and ``summary_difference.csv`` (Tables 5.4-5.6).
    progress : bool, default True
        Show progress.
    uncertain_thresholds : bool, default True
        Also run the uncertain campaign with thresholds calibrated on uncertain fault-free
        runs (``load_or_run(..., thresholds="uncertain")``, 1050 more runs), kept under
        ``<out_dir>/uncertain_thresholds``; the report figures ``*_uncertain_thresholds``
        are drawn from it.
    refresh_reference : bool, default False
        Replace the shipped rows (:mod:`aocs.montecarlo.reference_study`) with this study's. Only
        the
        reference study (seed :data:`REFERENCE_SEED`, :data:`REFERENCE_RUNS` runs, with
        ``uncertain_thresholds``) may: anything else raises before running.

    Returns
    -------
    dict of pandas.DataFrame
        ``no_uncertainty``, ``uncertainty`` (Tables 5.4, 5.5) and ``difference`` (5.6).

    Raises
    ------
    ValueError
        Before anything runs, for a parameter outside its domain, or for
        ``refresh_reference`` with another seed, run count or without
        ``uncertain_thresholds``.
    """
    checked = check_parameters(
        locals(),
        {
            "n_runs": Integer(1),
            "seed": Integer(0),
            "workers": [None, Integer(1)],
            "out_dir": NonEmptyPath(),
            "summary_dir": [None, NonEmptyPath()],
            "progress": Boolean(),
            "uncertain_thresholds": Boolean(),
            "refresh_reference": Boolean(),
        },
    )
    n_runs, seed, workers = checked["n_runs"], checked["seed"], checked["workers"]
    if refresh_reference and (
        seed != REFERENCE_SEED or n_runs != REFERENCE_RUNS or not uncertain_thresholds
    ):
        raise ValueError(
            f"only the reference study (seed {REFERENCE_SEED}, {REFERENCE_RUNS} runs per case, "
            f"with uncertain_thresholds) refreshes the shipped rows; got seed {seed}, "
            f"n_runs {n_runs}, uncertain_thresholds {uncertain_thresholds}"
        )
    # what made the rows is what was installed when they started
    fingerprints = reference_study.current_fingerprints() if refresh_reference else None
    out = Path(out_dir)
    plan = [("no_uncertainty", False, None, out)]
    plan.append(("uncertainty", True, None, out))
    if uncertain_thresholds:
        cal = default_calibration(load_case(), uncertain=True)
        plan.append(("uncertain_thresholds", True, cal, out / "uncertain_thresholds"))
    tables, walls = {}, {}
    for label, uncertain, calibration, root in plan:
        t0 = time.perf_counter()
        rows = campaign.run(
            "all",
            n_runs=n_runs,
            uncertain=uncertain,
            seed=seed,
            calibration=calibration,
            workers=workers,
            out_dir=root,
            progress=progress,
        )
        walls[(root / campaign.campaign_name(seed, uncertain)).relative_to(out).as_posix()] = (
            time.perf_counter() - t0
        )
        if label != "uncertain_thresholds":
            tables[label] = case_summary(rows)
    tables["difference"] = campaign_difference(tables["no_uncertainty"], tables["uncertainty"])
    if summary_dir is not None:
        folder = Path(summary_dir)
        folder.mkdir(parents=True, exist_ok=True)
        for label, table in tables.items():
            table.to_csv(folder / f"summary_{label}.csv", float_format="%.4g")
    if refresh_reference:
        path = reference_study.write(
            out,
            seed,
            n_runs,
            walls,
            command="python -m aocs campaign --study",
            fingerprints=fingerprints,
        )
        print(f"shipped reference study refreshed: {path.parent}", flush=True)
    return tables


# shown verbatim (RawDescriptionHelpFormatter): lines kept under 80 characters
_CLI_DESCRIPTION = """\
Monte Carlo campaigns of the study case (thesis 3.2.1, 5.4): one campaign of
the given fault kind(s), or --study for both campaigns of all seven cases.
Every finished run is stored at once, so a campaign run again resumes where
it stopped, or grows to more runs.
"""

_CLI_EPILOG = """\
examples:
  python -m aocs campaign --kind leakage --runs 150 --out results
  python -m aocs campaign --kind all --runs 150 --uncertain --workers 2
  python -m aocs campaign --study --runs 150

files (<name> is seed<S>_nominal or seed<S>_uncertain):
  <out>/<name>/<kind>.parquet                 consolidated rows, sorted by run_index
  <out>/<name>/<kind>.parts/<run_id>.parquet  one row per run finished since
  <out>/<name>/quarantine/                    unreadable files, moved aside
"""


def main(argv: list[str] | None = None) -> None:
    """``python -m aocs campaign``: one campaign, or ``--study`` for both campaigns.

    Parameters
    ----------
    argv : list of str, optional
        ``--kind K`` (a fault kind or ``all``), ``--runs N``, ``--uncertain``, ``--seed S``,
        ``--workers W``, ``--out DIR``; ``--study`` runs both campaigns of all cases and
        writes the summary tables to ``--summary-dir`` (default ``campaigns``).
    """
    # argparse reflows a description: the module docstring (reST, a file layout block)
    # came out garbled, so a plain first paragraph and a verbatim epilog
    parser = argparse.ArgumentParser(
        prog="aocs campaign",
        description=_CLI_DESCRIPTION,
        epilog=_CLI_EPILOG,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    parser.add_argument(
        "--kind",
        default="all",
        choices=campaign.CAMPAIGN_KINDS,
        help="fault kind of the campaign, or all seven cases (default: all)",
    )
    parser.add_argument("--runs", type=int, default=150, help="runs per case (default: 150)")
    parser.add_argument(
        "--uncertain", action="store_true", help="draw the uncertain parameters (3.1.5)"
    )
    parser.add_argument("--seed", type=int, default=2019, help="campaign seed (default: 2019)")
    parser.add_argument(
        "--workers", type=int, default=None, help="worker processes (default: all cores)"
    )
    parser.add_argument(
        "--out", default="results", help="root folder of the result files (default: results)"
    )
    parser.add_argument(
        "--fdi",
        default="thesis",
        choices=tuple(FDI_DESIGNS),
        help="the FDI design of a single campaign (default: thesis); --study runs the "
        "thesis' design",
    )
    parser.add_argument(
        "--study",
        action="store_true",
        help="both campaigns of all cases and the uncertain campaign with thresholds "
        "calibrated on uncertain runs; at seed 2019 and 150 runs the reference study",
    )
    parser.add_argument(
        "--summary-dir",
        default=None,
        help="where --study writes its summary CSVs (default: campaigns/ for the reference "
        "study, which also refreshes the shipped rows; <out>/summaries otherwise)",
    )
    args = parser.parse_args(argv)

    t0 = time.perf_counter()
    if args.study:
        # only the reference study (seed 2019, 150 runs) replaces the committed summaries
        # and the shipped rows; any other study writes next to its results
        is_reference = (args.seed, args.runs) == (REFERENCE_SEED, REFERENCE_RUNS)
        summary_dir = args.summary_dir
        if summary_dir is None:
            summary_dir = "campaigns" if is_reference else str(Path(args.out) / "summaries")
        tables = study(
            args.runs,
            args.seed,
            workers=args.workers,
            out_dir=args.out,
            summary_dir=summary_dir,
            refresh_reference=is_reference,
        )
        for label, table in tables.items():
            print(f"\n{label}\n{table.filter(like='_pct').round(2).to_string()}")
    else:
        rows = campaign.run(
            args.kind,
            args.runs,
            args.uncertain,
            args.seed,
            workers=args.workers,
            out_dir=args.out,
            fdi=args.fdi,
        )
        print(case_summary(rows).filter(like="_pct").round(2).to_string())
    print(f"\nwall time {time.perf_counter() - t0:.1f} s")


# --------------------------------------------------------------------------- notebooks


def resolve_results_folder(results_folder: str | os.PathLike) -> Path:
    """A results folder as a notebook means it: cwd-relative if there, else the repository's.

    Parameters
    ----------
    results_folder : str or path
        Absolute, or relative to the working directory if it exists there, else to the
        repository (the parent of the ``aocs`` package) if it exists there.

    Returns
    -------
    pathlib.Path
        The folder (the working-directory one when neither exists).
    """
    path = Path(results_folder).expanduser()
    if path.is_absolute() or path.exists():
        return path
    # the default "results" names the repository's folder (a clone's layout) when a
    # notebook runs from another working directory, e.g. papermill's
    repo = PACKAGE_DIR.parent / path
    return repo if repo.exists() else path


#: The threshold choices of :func:`load_or_run`: the calibration on nominal fault-free
#: runs (Table 5.2, the thesis'), or on fault-free runs with the uncertainties (3.1.5).
THRESHOLDS = ("nominal", "uncertain")


def load_or_run(
    results_folder: str | os.PathLike = "results",
    seed: int = 2019,
    n_runs: int = 150,
    uncertain: bool = False,
    workers: int | None = None,
    *,
    thresholds: str = "nominal",
    progress: bool = True,
    reference: bool = True,
) -> pd.DataFrame:
    """Rows of runs ``0 .. n_runs-1`` of all seven cases, computing only what is missing.

    In this order:

    1. the campaign stored under :func:`resolve_results_folder` (:func:`load`), if it holds
       every case with ``n_runs`` runs;
    2. else the shipped reference study (:mod:`aocs.montecarlo.reference_study`), if ``reference``,
       it holds the campaign with as many runs and its manifest matches the installed
       code, study case and calibration (:func:`aocs.montecarlo.reference_study.status`);
    3. else ``campaign.run("all", n_runs=n_runs, uncertain=uncertain, seed=seed, out_dir=folder,
       workers=workers, calibration=...)``, which resumes (finished runs are kept), after
       saying how many runs it is about to compute and about how long that takes.

    One line says which of them was used (and, for 3, why not the reference).

    Parameters
    ----------
    results_folder : str or path, default "results"
        Root folder of the result files (see :func:`resolve_results_folder`).
    seed : int, default 2019
        Campaign seed.
    n_runs : int, default 150
        Runs per case (the thesis: 150).
    uncertain : bool, default False
        The second campaign (uncertainties of 3.1.5).
    workers : int, optional
        Local worker processes when runs are computed (default: all cores).
    thresholds : {"nominal", "uncertain"}, default "nominal"
        The GLR calibration: the shipped nominal one (the thesis' choice), or the one
        made on uncertain fault-free runs
        (``aocs.fdi.calibration.default_calibration(case, uncertain=True)``), whose
        campaigns are kept apart under ``<results_folder>/uncertain_thresholds``.
    progress : bool, default True
        Show progress while computing runs (a bar in a notebook, plain lines on the
        terminal).
    reference : bool, default True
        Allow the shipped reference study to stand in for a missing campaign.

    Returns
    -------
    pandas.DataFrame
        The campaign rows, as :func:`load` returns them.

    Raises
    ------
    ValueError
        Before anything is read or run, for a bad ``results_folder``, ``seed``, ``n_runs``,
        ``workers``, ``thresholds`` or switch.
    """
    checked = check_parameters(
        locals(),
        {
            "results_folder": NonEmptyPath(),
            "seed": Integer(0),
            "n_runs": Integer(1),
            "workers": [None, Integer(1)],
            "thresholds": Options(THRESHOLDS),
            "uncertain": Boolean(),
            "progress": Boolean(),
            "reference": Boolean(),
        },
    )
    seed, n_runs, workers = checked["seed"], checked["n_runs"], checked["workers"]
    name = campaign.campaign_name(seed, uncertain)
    other_thresholds = thresholds == "uncertain"
    folder = resolve_results_folder(results_folder)
    calibration = None
    if other_thresholds:
        folder = folder / "uncertain_thresholds"
        calibration = default_calibration(load_case(), uncertain=True)
    label = f"{name}{' (uncertain thresholds)' if other_thresholds else ''}"

    def complete(root: Path) -> pd.DataFrame | None:
        try:
            rows = campaign.load(root, seed=seed, uncertain=uncertain)
        except FileNotFoundError:
            return None
        rows = rows[rows["run_index"] < n_runs].reset_index(drop=True)
        counts = rows.groupby("kind")["run_id"].nunique()
        return rows if all(int(counts.get(k, 0)) >= n_runs for k in FAULT_KINDS) else None

    rows = complete(folder)
    if rows is not None:
        print(f"{label}: {len(rows)} runs stored under {folder}")
        return rows
    why_not = "not asked for (reference=False)"
    if reference:
        state = reference_study.status()
        shipped = state.manifest or {}
        if not state.matches:
            why_not = state.reason
        elif int(shipped["seed"]) != int(seed) or int(shipped["n_runs"]) < n_runs:
            why_not = (
                f"the shipped reference study has seed {shipped['seed']} and "
                f"{shipped['n_runs']} runs per case"
            )
        else:
            rows = complete(reference_study.campaign_folder(other_thresholds))
            if rows is not None:
                print(f"{label}: {len(rows)} runs from the {state.reason}")
                return rows
            why_not = "the shipped reference study does not hold this campaign"
    try:
        stored = len(
            campaign.load(folder, seed=seed, uncertain=uncertain).query("run_index < @n_runs")
        )
    except FileNotFoundError:
        stored = 0
    missing = len(FAULT_KINDS) * n_runs - stored
    minutes = missing * reference_study.seconds_per_run_two_cores() / 60.0
    print(
        f"{label}: computing {missing} runs into {folder} ({why_not}); about "
        f"{minutes:.0f} min on two cores"
    )
    return campaign.run(
        "all",
        n_runs=n_runs,
        uncertain=uncertain,
        seed=seed,
        calibration=calibration,
        out_dir=folder,
        workers=workers,
        progress=progress,
    )
