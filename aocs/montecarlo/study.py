"""The study: both campaigns of every case, its summaries and the notebooks' entry point.

- :func:`study` -- the thesis' two campaigns of all seven cases (5.4) plus the uncertain
  campaign with thresholds calibrated on uncertain runs, the summary tables 5.4-5.6 and,
  at the reference seed and size, the shipped reference study
  (:mod:`aocs.montecarlo.reference_study`);
- :func:`design_comparison` -- the FDI designs of issue 12 (each remedy alone, the robust
  combination, the thesis') on the same runs of both campaigns, one table;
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
from aocs._validate import Boolean, Integer, NonEmptyPath, Options, Subset, check_parameters
from aocs.fdi.calibration import calibration_fingerprint, default_calibration
from aocs.fdi.designs import FDI_DESIGNS
from aocs.model.case import load_case
from aocs.model.faults import FAULT_KINDS
from aocs.montecarlo import campaign, reference_study
from aocs.montecarlo.detectors import detector_comparison
from aocs.montecarlo.metrics import campaign_difference, case_summary, designs_side_by_side
from aocs.montecarlo.sampling import wald_runs
from aocs.montecarlo.thruster_diagnosis import diagnosis_summary, thruster_confusion
from aocs.montecarlo.wheel_diagnosis import wheel_diagnosis_summary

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
    fdi: bool | str = "thesis",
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
        ``summary_uncertainty.csv`` and ``summary_difference.csv`` (Tables 5.4-5.6), with
        ``_<design>`` before ``.csv`` for an FDI design other than the thesis'.
    progress : bool, default True
        Show progress.
    uncertain_thresholds : bool, default True
        Also decide the uncertain campaign with thresholds calibrated on uncertain
        fault-free runs (``load_or_run(..., thresholds="uncertain")``), kept under
        ``<out_dir>/uncertain_thresholds``; the report figures ``*_uncertain_thresholds``
        are drawn from it. The same runs decide both (``campaign.run(...,
        extra_calibrations=...)``): the rows are those of a campaign of its own, to the
        bit but for ``wall_s``, for a few per cent more than the uncertain campaign alone.
    refresh_reference : bool, default False
        Replace the shipped rows (:mod:`aocs.montecarlo.reference_study`) with this study's. Only
        the
        reference study (seed :data:`REFERENCE_SEED`, :data:`REFERENCE_RUNS` runs, with
        ``uncertain_thresholds`` for the thesis' design) may: anything else raises before
        running. Another design's campaigns are added beside the thesis' shipped ones.
    fdi : bool or str, default "thesis"
        The FDI design (:data:`aocs.fdi.designs.FDI_DESIGNS`). A design other than the
        thesis' runs the two campaigns only (``uncertain_thresholds`` does not apply),
        into folders of its own (:func:`aocs.montecarlo.campaign.campaign_name`).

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
            "fdi": Options(tuple(FDI_DESIGNS)),
        },
    )
    n_runs, seed, workers = checked["n_runs"], checked["seed"], checked["workers"]
    design = checked["fdi"]
    thesis_design = design == "thesis"
    uncertain_thresholds = uncertain_thresholds and thesis_design
    if refresh_reference and (
        seed != REFERENCE_SEED
        or n_runs != REFERENCE_RUNS
        or (thesis_design and not uncertain_thresholds)
    ):
        raise ValueError(
            f"only the reference study (seed {REFERENCE_SEED}, {REFERENCE_RUNS} runs per case, "
            f"with uncertain_thresholds) refreshes the shipped rows; got seed {seed}, "
            f"n_runs {n_runs}, uncertain_thresholds {uncertain_thresholds}"
        )
    # what made the rows is what was installed when they started
    fingerprints = reference_study.current_fingerprints() if refresh_reference else None
    out = Path(out_dir)
    # the uncertain runs decided with the uncertain-run thresholds as well, if asked for
    extra = []
    if uncertain_thresholds:
        extra.append(
            (out / "uncertain_thresholds", default_calibration(load_case(), uncertain=True))
        )
    plan = [("no_uncertainty", False, []), ("uncertainty", True, extra)]
    tables, walls, simulated_in = {}, {}, {}
    for label, uncertain, extra_calibrations in plan:
        t0 = time.perf_counter()
        rows = campaign.run(
            "all",
            n_runs=n_runs,
            uncertain=uncertain,
            seed=seed,
            workers=workers,
            out_dir=out,
            progress=progress,
            fdi=design,
            extra_calibrations=extra_calibrations,
        )
        name = campaign.campaign_name(seed, uncertain, design)
        walls[name] = time.perf_counter() - t0
        for folder, _ in extra_calibrations:
            decided = (folder / name).relative_to(out).as_posix()
            walls[decided] = 0.0  # in the wall of the campaign whose runs decided it
            simulated_in[decided] = name
        tables[label] = case_summary(rows)
    tables["difference"] = campaign_difference(tables["no_uncertainty"], tables["uncertainty"])
    if summary_dir is not None:
        folder = Path(summary_dir)
        folder.mkdir(parents=True, exist_ok=True)
        suffix = "" if thesis_design else f"_{design}"
        for label, table in tables.items():
            table.to_csv(folder / f"summary_{label}{suffix}.csv", float_format="%.4g")
    if summary_dir is not None:
        write_study_extras(out, seed, design, summary_dir)
    if refresh_reference and summary_dir is not None and not thesis_design:
        # the thesis, its design's two options and this design side by side
        designs_summary(out, seed).to_csv(
            Path(summary_dir) / "summary_designs.csv", index=False, float_format="%.4g"
        )
    if refresh_reference:
        path = reference_study.write(
            out,
            seed,
            n_runs,
            walls,
            command="python -m aocs campaign --study"
            + ("" if thesis_design else f" --fdi {design}"),
            fingerprints=fingerprints,
            replace=thesis_design,
            simulated_in=simulated_in,
        )
        print(f"shipped reference study refreshed: {path.parent}", flush=True)
    return tables


#: The false-alarm rate at which the study's detector comparison is made.
DETECTOR_FALSE_ALARM_RATE = 0.02


def write_study_extras(
    folder: str | Path, seed: int, design: str, summary_dir: str | Path
) -> list[Path]:
    """Write a design's study summaries beyond Tables 5.4-5.6, from its stored rows.

    For both campaigns of the design (nominal thresholds): the detector comparison
    (:func:`aocs.montecarlo.detectors.detector_comparison` at
    :data:`DETECTOR_FALSE_ALARM_RATE`, issue 15) as ``summary_detectors[_<design>].csv``,
    the thruster diagnosis (:func:`aocs.montecarlo.thruster_diagnosis.diagnosis_summary`,
    issue 14) as ``summary_thruster_diagnosis[_<design>].csv`` and its confusion
    (:func:`~aocs.montecarlo.thruster_diagnosis.thruster_confusion`, the non-zero cells) as
    ``summary_thruster_confusion[_<design>].csv``, the wheel faults' sizes
    (:func:`aocs.montecarlo.wheel_diagnosis.wheel_diagnosis_summary`) as
    ``summary_wheel_diagnosis[_<design>].csv``, each with a ``campaign`` column. The
    detector comparison is left out for a design whose shipped calibration has no
    calibrated detectors.

    Parameters
    ----------
    folder : str or Path
        The study's results folder (``--out``).
    seed : int
        The campaign seed.
    design : str
        The FDI design (:data:`aocs.fdi.designs.FDI_DESIGNS`).
    summary_dir : str or Path
        Where the CSV files go.

    Returns
    -------
    list of pathlib.Path
        The files written.

    Raises
    ------
    ValueError
        If the stored rows were made with another calibration than the design's shipped
        one (the detectors' thresholds come from it).
    """
    case = load_case()
    cal = default_calibration(case, fdi=design)
    detectors, diagnosis, confusion, wheels = [], [], [], []
    for label, uncertain in (("no_uncertainty", False), ("uncertainty", True)):
        rows = campaign.load(folder, seed=seed, uncertain=uncertain, fdi=design)
        made_with = set(rows.loc[rows["status"].eq("ok"), "calibration_fingerprint"])
        if made_with != {calibration_fingerprint(cal)}:
            raise ValueError(
                f"the {label} campaign of {design!r} under {folder} was made with another "
                "calibration than the shipped one: rerun it"
            )
        if cal.detectors_calibrated:  # a design calibrated before issue 15 has none
            detectors.append(
                detector_comparison(rows, cal, DETECTOR_FALSE_ALARM_RATE, case=case).assign(
                    campaign=label
                )
            )
        diagnosis.append(diagnosis_summary(rows).reset_index().assign(campaign=label))
        cells = thruster_confusion(rows).stack().rename("runs").reset_index()
        confusion.append(cells[cells["runs"] > 0].assign(campaign=label))
        wheels.append(wheel_diagnosis_summary(rows).reset_index().assign(campaign=label))
    out = Path(summary_dir)
    out.mkdir(parents=True, exist_ok=True)
    suffix = "" if design == "thesis" else f"_{design}"
    written = []
    for stem, parts in (
        ("summary_detectors", detectors),
        ("summary_thruster_diagnosis", diagnosis),
        ("summary_thruster_confusion", confusion),
        ("summary_wheel_diagnosis", wheels),
    ):
        if not parts:
            continue
        path = out / f"{stem}{suffix}.csv"
        table = pd.concat(parts, ignore_index=True)
        table.insert(0, "campaign", table.pop("campaign"))
        table.to_csv(path, index=False, float_format="%.4g")
        written.append(path)
    return written


#: The sources of :func:`designs_summary`: label -> (campaign folder below the reference
#: study, FDI design); the thesis' design with both of its calibrations, and the robust one.
DESIGN_SOURCES = {
    "thesis design": ("", "thesis"),
    "thesis design, uncertain thresholds": ("uncertain_thresholds", "thesis"),
    "robust design": ("", "robust"),
}


def designs_summary(folder: str | Path | None = None, seed: int = REFERENCE_SEED) -> pd.DataFrame:
    """Tables 5.4/5.5 of the thesis, its design's two options and the robust design (issue 12).

    Parameters
    ----------
    folder : str or Path, optional
        A study's results folder (``--out`` of ``aocs campaign --study``, with and without
        ``--fdi robust``); the shipped reference study when omitted.
    seed : int, default :data:`REFERENCE_SEED`
        The campaign seed.

    Returns
    -------
    pandas.DataFrame
        :func:`aocs.montecarlo.metrics.designs_side_by_side` of the sources of
        :data:`DESIGN_SOURCES` whose campaigns are stored (the uncertain-threshold option
        has the second campaign only).
    """
    root = reference_study.REFERENCE_DIR if folder is None else resolve_results_folder(folder)
    summaries: dict[str, dict[str, pd.DataFrame]] = {}
    for label, (sub, design) in DESIGN_SOURCES.items():
        for campaign_label, uncertain in (("no_uncertainty", False), ("uncertainty", True)):
            try:
                rows = campaign.load(root / sub, seed=seed, uncertain=uncertain, fdi=design)
            except FileNotFoundError:
                continue
            summaries.setdefault(label, {})[campaign_label] = case_summary(rows)
    return designs_side_by_side(summaries)


#: The FDI designs :func:`design_comparison` compares: the thesis', each remedy alone and
#: their combination (:data:`aocs.fdi.designs.FDI_DESIGNS`).
COMPARED_DESIGNS = (
    "thesis",
    "inertia",
    "rate_unit",
    "alignment",
    "thruster_noise",
    "baseline",
    "robust_thruster_noise",
    "robust",
)


def design_comparison(
    n_runs: int = 30,
    seed: int = 2019,
    *,
    designs: tuple[str, ...] = COMPARED_DESIGNS,
    workers: int | None = None,
    out_dir: str | Path = "results",
    progress: bool = True,
) -> pd.DataFrame:
    """Both campaigns of every case for several FDI designs, on the same runs (issue 12).

    Each design runs the runs ``0 .. n_runs-1`` of both campaigns with its shipped
    calibration (:func:`aocs.fdi.calibration.default_calibration`): the same sampled
    faults, seeds and drawn uncertainties for every design. Runs already stored under
    ``out_dir`` (e.g. by the full study) are reused.

    Parameters
    ----------
    n_runs : int, default 30
        Runs per case and campaign.
    seed : int, default 2019
        Campaign seed.
    designs : tuple of str, default :data:`COMPARED_DESIGNS`
        Names of :data:`aocs.fdi.designs.FDI_DESIGNS` (a tuple or a comma-separated
        string).
    workers : int, optional
        Worker processes (default: all cores).
    out_dir : str or Path, default "results"
        Where the campaigns' result files are (and go).
    progress : bool, default True
        Show progress.

    Returns
    -------
    pandas.DataFrame
        :func:`aocs.montecarlo.metrics.case_summary` of each design and campaign, stacked:
        columns ``fdi_design``, ``campaign`` (``no_uncertainty``/``uncertainty``),
        ``kind`` and the summary's.

    Raises
    ------
    ValueError
        Before anything runs, for a parameter outside its domain.
    """
    checked = check_parameters(
        locals(),
        {
            "n_runs": Integer(1),
            "seed": Integer(0),
            "designs": Subset(tuple(FDI_DESIGNS)),
            "workers": [None, Integer(1)],
            "out_dir": NonEmptyPath(),
            "progress": Boolean(),
        },
    )
    frames = []
    for design in checked["designs"]:
        for label, uncertain in (("no_uncertainty", False), ("uncertainty", True)):
            rows = campaign.run(
                "all",
                n_runs=checked["n_runs"],
                uncertain=uncertain,
                seed=checked["seed"],
                workers=checked["workers"],
                out_dir=checked["out_dir"],
                progress=progress,
                fdi=design,
            )
            table = case_summary(rows).reset_index()
            table.insert(0, "campaign", label)
            table.insert(0, "fdi_design", design)
            frames.append(table)
    return pd.concat(frames, ignore_index=True)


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
  <out>/<name>/<kind>.parts/<run_id>.json     one row per run finished since
  <out>/<name>/quarantine/                    unreadable files, moved aside
"""


def runs_per_case(runs: int | str, confidence: float = 0.95, half_width: float = 0.05) -> int:
    """The runs per case a ``--runs`` value asks for: a count, or ``"wald"``.

    ``"wald"`` sizes the study by Wald's run count (3.24) for a proportion known to
    ``±half_width`` at ``confidence`` in the worst case p = 0.5
    (:func:`aocs.montecarlo.sampling.wald_runs`): 385 runs per case for ±5 % at 95 %.

    Parameters
    ----------
    runs : int or "wald"
        A positive run count, or ``"wald"``.
    confidence : float, default 0.95
        Confidence level of the Wald interval, in (0, 1); only with ``"wald"``.
    half_width : float, default 0.05
        Its half width, in (0, 1); only with ``"wald"``.

    Returns
    -------
    int
        Runs per case.

    Raises
    ------
    ValueError
        For a ``runs`` that is neither, or a confidence or half width out of range.

    Examples
    --------
    >>> runs_per_case(150), runs_per_case("wald"), runs_per_case("wald", 0.99, 0.05)
    (150, 385, 666)
    """
    checked = check_parameters({"runs": runs}, {"runs": [Integer(1), Options(("wald",))]})["runs"]
    if checked == "wald":
        return wald_runs(confidence, half_width)
    return int(checked)


def _runs_argument(text: str) -> int | str:
    """The type of ``--runs``: a positive count or ``wald``."""
    if text == "wald":
        return text
    try:
        value = int(text)
    except ValueError:
        value = 0
    if value < 1:
        raise argparse.ArgumentTypeError(f"must be a positive run count or 'wald', got {text!r}")
    return value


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
    parser.add_argument(
        "--runs",
        type=_runs_argument,
        default=150,
        help="runs per case (default: 150), or 'wald': Wald's run count (3.24) for "
        "--half-width at --confidence (385 for the defaults)",
    )
    parser.add_argument(
        "--confidence",
        type=float,
        default=0.95,
        help="confidence of the Wald interval of --runs wald (default: 0.95)",
    )
    parser.add_argument(
        "--half-width",
        type=float,
        default=0.05,
        help="half width of the Wald interval of --runs wald, a fraction (default: 0.05)",
    )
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
        help="the FDI design (default: thesis); with --study at the reference seed and size, "
        "another design's campaigns are added to the shipped reference study",
    )
    parser.add_argument(
        "--study",
        action="store_true",
        help="both campaigns of all cases and the uncertain campaign with thresholds "
        "calibrated on uncertain runs; at seed 2019 and 150 runs the reference study",
    )
    parser.add_argument(
        "--compare",
        default=None,
        help="comma-separated FDI designs to compare on the same --runs of both campaigns "
        f"(e.g. {','.join(COMPARED_DESIGNS)}); writes <summary-dir>/design_comparison.csv",
    )
    parser.add_argument(
        "--summary-dir",
        default=None,
        help="where --study writes its summary CSVs (default: campaigns/ for the reference "
        "study, which also refreshes the shipped rows; <out>/summaries otherwise)",
    )
    args = parser.parse_args(argv)
    # before anything runs: a stated interval without --runs wald would do nothing
    if args.runs != "wald" and (args.confidence, args.half_width) != (0.95, 0.05):
        parser.error("--confidence and --half-width size the study only with --runs wald")
    sized = args.runs == "wald"
    try:
        args.runs = runs_per_case(args.runs, args.confidence, args.half_width)
    except ValueError as exc:
        parser.error(str(exc))
    if sized:
        print(
            f"Wald's run count (3.24), ±{args.half_width:.1%} at {args.confidence:.0%}: "
            f"{args.runs} runs per case"
        )

    t0 = time.perf_counter()
    if args.compare:
        table = design_comparison(
            args.runs,
            args.seed,
            designs=args.compare,
            workers=args.workers,
            out_dir=args.out,
        )
        folder = Path(args.summary_dir or Path(args.out) / "summaries")
        folder.mkdir(parents=True, exist_ok=True)
        table.to_csv(folder / "design_comparison.csv", index=False, float_format="%.4g")
        shown = ["fdi_design", "campaign", "kind", "detection_pct", "false_alarm_pct"]
        print(table[[*shown, "equipment_isolation_pct"]].round(1).to_string(index=False))
        print(f"wrote {folder / 'design_comparison.csv'}")
    elif args.study:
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
            fdi=args.fdi,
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
    fdi: bool | str = "thesis",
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
    fdi : bool or str, default "thesis"
        The FDI design (:data:`aocs.fdi.designs.FDI_DESIGNS`); thresholds calibrated on
        uncertain runs exist for the thesis' design only.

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
            "fdi": [Boolean(), Options(tuple(FDI_DESIGNS))],
        },
    )
    seed, n_runs, workers = checked["seed"], checked["n_runs"], checked["workers"]
    name = campaign.campaign_name(seed, uncertain, checked["fdi"])
    design = name.removeprefix(f"seed{seed}_{'uncertain' if uncertain else 'nominal'}")
    design = design.removeprefix("_") or "thesis"
    other_thresholds = thresholds == "uncertain"
    if other_thresholds and design != "thesis":
        raise ValueError(
            f"thresholds='uncertain' exists for the thesis' FDI design only, not {design!r}"
        )
    folder = resolve_results_folder(results_folder)
    calibration = None
    if other_thresholds:
        folder = folder / "uncertain_thresholds"
        calibration = default_calibration(load_case(), uncertain=True)
    label = f"{name}{' (uncertain thresholds)' if other_thresholds else ''}"

    def complete(root: Path) -> pd.DataFrame | None:
        try:
            rows = campaign.load(root, seed=seed, uncertain=uncertain, fdi=design)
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
            campaign.load(folder, seed=seed, uncertain=uncertain, fdi=design).query(
                "run_index < @n_runs"
            )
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
        fdi=design,
    )
