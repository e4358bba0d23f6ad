"""Regenerate every report figure into ``figures/`` (PNG and PDF).

``python -m aocs.figures`` draws the figures of each thesis chapter with the functions of
:mod:`aocs.plotting` and saves each as ``<stem>.png`` and ``<stem>.pdf``, the stem named
after the thesis figure it corresponds to (e.g. ``fig5_35_uncertainty_correlation``):

==============  ===========================================  ==============================
group           figures                                      made from
==============  ===========================================  ==============================
study_case      layout, Figs. 5.4-5.6, B.1-B.6               the study case (simulated)
fdi             Table 4.1, Figs. B.7-B.11, GLR explained     two runs (simulated)
sample_runs     Figs. 5.7-5.19                               seven runs (simulated)
campaign        Figs. 5.20-5.33, ROC of the residual groups  the reference study's rows
                and the measured isolability (issue 15),
                the detectors' ROC and delays (issue 15), the
                thruster diagnosis' confusion (issue 14)
uncertainty     Figs. 5.34-5.38, C.4                         its uncertain campaigns
reconstruction  each reconstructed value's distance          ``aocs reconstruction``
==============  ===========================================  ==============================

The campaign and uncertainty figures of the robust FDI design (issue 12,
``fdi="robust"``) carry the suffix ``_robust``, drawn when its study is stored (``python
-m aocs campaign --study --fdi robust``). The uncertainty figures are also drawn with
the suffix ``_thesis_false_alarm_rate``, from
the same runs re-decided at the uniform threshold scale that gives the thesis' 25 %
fault-free false alarms (:func:`aocs.montecarlo.thresholds.rethreshold_at_false_alarm_rate`), and
with
the suffix ``_uncertain_thresholds`` from the uncertain campaign run with thresholds
calibrated on uncertain fault-free runs
(``aocs.montecarlo.study.load_or_run(..., thresholds="uncertain")``) when it is stored.

The campaign figures are drawn from the shipped reference study
(:mod:`aocs.montecarlo.reference_study`, refreshed by ``python -m aocs campaign --study``, about
25 minutes on two cores), and only when it was made by the installed code, case and
calibration; otherwise, or with ``--results DIR`` for another stored study, those groups
are reported as skipped and the others are still drawn. An index ``figures/README.md``
lists every figure with its group; a regeneration of some groups keeps the others' lines.

Examples
--------
>>> from aocs.figures import regenerate                  # doctest: +SKIP
>>> regenerate("figures", groups=("study_case",))        # doctest: +SKIP
"""

from __future__ import annotations

import argparse
import os
import re
import sys
import time
from collections.abc import Callable, Iterable, Mapping, Sequence
from pathlib import Path

import matplotlib
import matplotlib.pyplot as plt
from matplotlib.figure import Figure

from aocs import thesis
from aocs._validate import Boolean, Integer, NonEmptyPath, check_parameters
from aocs.fdi.calibration import default_calibration
from aocs.model.case import load_case
from aocs.montecarlo import reconstruction as reconstruction_study
from aocs.montecarlo import reference_study
from aocs.montecarlo.campaign import load as load_campaign
from aocs.montecarlo.metrics import isolation_confusion
from aocs.montecarlo.study import DETECTOR_FALSE_ALARM_RATE, resolve_results_folder
from aocs.montecarlo.thresholds import rethreshold_at_false_alarm_rate
from aocs.montecarlo.thruster_diagnosis import thruster_confusion
from aocs.plotting import campaign, fdi, reconstruction, sample_runs, study_case, uncertainty
from aocs.plotting.structural import measured_isolation_figure

__all__ = ["GROUPS", "save_figures", "regenerate", "main"]

#: The figure groups, in drawing order.
GROUPS = ("study_case", "fdi", "sample_runs", "campaign", "uncertainty", "reconstruction")


def save_figures(
    figures: Mapping[str, Figure],
    folder: str | os.PathLike,
    *,
    formats: Sequence[str] = ("png",),
    dpi: int = 150,
    close: bool = True,
    bbox_inches: str | None = None,
) -> list[Path]:
    """Save figures as ``<folder>/<stem>.<format>`` (notebooks' and this command's last step).

    Parameters
    ----------
    figures : mapping of str to Figure
        ``stem -> figure``, e.g. a ``report_figures`` result of :mod:`aocs.plotting`.
    folder : str or path
        Created if missing.
    formats : sequence of str, default ("png",)
        File formats (extensions) to write.
    dpi : int, default 150
        Resolution of raster formats.
    close : bool, default True
        Close each figure after saving (frees memory; a notebook does not show it again).
    bbox_inches : str, optional
        ``"tight"`` crops the saved image to the drawn content (matplotlib's ``savefig``).

    Returns
    -------
    list of pathlib.Path
        The files written.
    """
    out = Path(folder)
    out.mkdir(parents=True, exist_ok=True)
    written = []
    for stem, fig in figures.items():
        for fmt in formats:
            path = out / f"{stem}.{fmt}"
            fig.savefig(path, dpi=dpi, bbox_inches=bbox_inches)
            written.append(path)
        if close:
            plt.close(fig)
    return written


def _study_rows(
    results: Path | None,
    seed: int,
    uncertain: bool,
    other_thresholds: bool = False,
    fdi: str = "thesis",
):
    """The stored campaign rows (of an FDI design), or a string saying why there are none.

    ``results`` None means the shipped reference study (:mod:`aocs.montecarlo.reference_study`),
    used only when it was made by the installed code, case and calibration.
    """
    if results is None:
        state = reference_study.status()
        if not state.matches:
            return f"{state.reason}; run `python -m aocs campaign --study` first"
        if int(state.manifest["seed"]) != int(seed):
            return f"the shipped reference study has seed {state.manifest['seed']}, not {seed}"
        root = reference_study.campaign_folder(other_thresholds)
    else:
        root = resolve_results_folder(results)
        if other_thresholds:
            root = root / "uncertain_thresholds"
    try:
        return load_campaign(root, seed=seed, uncertain=uncertain, fdi=fdi)
    except FileNotFoundError:
        return (
            f"no stored campaign under {root} (seed {seed}); run `python -m aocs campaign "
            f"--study --out {results}` first"
        )


def _makers(results: Path | None, seed: int) -> dict[str, Callable[[], dict | str]]:
    """Per group, a function returning its figures, or a string saying why it is skipped."""

    def campaign_figures() -> dict | str:
        nominal = _study_rows(results, seed, False)
        if isinstance(nominal, str):
            return nominal
        uncertain = _study_rows(results, seed, True)
        figures = campaign.report_figures(
            nominal, None if isinstance(uncertain, str) else uncertain
        )
        # the robust FDI design's (issue 12), when its study is stored
        robust = _study_rows(results, seed, False, fdi="robust")
        if not isinstance(robust, str):
            robust_uncertain = _study_rows(results, seed, True, fdi="robust")
            extra = campaign.report_figures(
                robust,
                None if isinstance(robust_uncertain, str) else robust_uncertain,
                thresholds=default_calibration(load_case(), fdi="robust").thresholds,
                design="robust",
            )
            figures.update({f"{stem}_robust": f for stem, f in extra.items()})
        # what the campaigns isolate beside what the structure allows (issue 15); the
        # thesis design's second campaign alarms in almost every run, so it is left out
        measured = {"thesis design, 1st campaign": isolation_confusion(nominal)}
        if not isinstance(robust, str):
            measured["robust design, 1st campaign"] = isolation_confusion(robust)
            if not isinstance(robust_uncertain, str):
                measured["robust design, 2nd campaign"] = isolation_confusion(robust_uncertain)
        figures["isolability_measured"] = measured_isolation_figure(measured)
        # the detectors on the same runs (issue 15) and the thruster diagnosis (issue 14)
        case = load_case()
        thesis_cal = default_calibration(case)
        detector_panels = {"thesis design, 1st campaign": (nominal, thesis_cal)}
        named = {"thesis design, 1st campaign": thruster_confusion(nominal)}
        if not isinstance(uncertain, str):
            detector_panels["thesis design, 2nd campaign"] = (uncertain, thesis_cal)
        if not isinstance(robust, str):
            robust_cal = default_calibration(case, fdi="robust")
            detector_panels["robust design, 1st campaign"] = (robust, robust_cal)
            named["robust design, 1st campaign"] = thruster_confusion(robust)
            if not isinstance(robust_uncertain, str):
                detector_panels["robust design, 2nd campaign"] = (robust_uncertain, robust_cal)
                named["robust design, 2nd campaign"] = thruster_confusion(robust_uncertain)
        figures["detectors_roc"] = campaign.detector_roc_figure(
            detector_panels, DETECTOR_FALSE_ALARM_RATE
        )
        figures["detectors_delay"] = campaign.detector_delay_figure(
            {title: rows for title, (rows, _) in detector_panels.items()}
        )
        figures["thruster_diagnosis_confusion"] = campaign.thruster_confusion_figure(named)
        return figures

    def uncertainty_figures() -> dict | str:
        rows = _study_rows(results, seed, True)
        if isinstance(rows, str):
            return rows
        figures = uncertainty.report_figures(rows)
        # the same runs re-decided at the thesis' 25 % fault-free false alarms (Table 5.5)
        matched, _ = rethreshold_at_false_alarm_rate(
            rows, default_calibration(load_case()).thresholds, thesis.FALSE_ALARM_RATE_UNCERTAIN
        )
        for stem, fig in uncertainty.report_figures(matched).items():
            if stem.startswith("fig5_34"):  # the drawn uncertainties: the same runs
                plt.close(fig)
                continue
            figures[f"{stem}_thesis_false_alarm_rate"] = fig
        # the option of thresholds calibrated on uncertain runs (aocs.montecarlo.study.load_or_run)
        other = _study_rows(results, seed, True, other_thresholds=True)
        if not isinstance(other, str):
            extra = uncertainty.report_figures(other)
            figures.update({f"{stem}_uncertain_thresholds": f for stem, f in extra.items()})
        # the robust FDI design's (issue 12), when its study is stored
        robust = _study_rows(results, seed, True, fdi="robust")
        if not isinstance(robust, str):
            extra = uncertainty.report_figures(robust)
            figures.update({f"{stem}_robust": f for stem, f in extra.items()})
        return figures

    def reconstruction_figures() -> dict | str:
        # the shipped study, or the one under <results>/reconstruction (aocs reconstruction)
        if results is None:
            folder = None
        else:
            folder = resolve_results_folder(results) / "reconstruction"
            if not (folder / "terms.csv").is_file():
                return (
                    f"no reconstruction study under {folder}; run `aocs reconstruction "
                    f"--out {folder}` first"
                )
        try:
            terms = reconstruction_study.load_terms(folder)
        except FileNotFoundError as exc:
            return str(exc)
        return reconstruction.report_figures(terms)

    return {
        "study_case": lambda: study_case.report_figures(),
        "fdi": lambda: fdi.report_figures(),
        "sample_runs": lambda: sample_runs.report_figures(),
        "campaign": campaign_figures,
        "uncertainty": uncertainty_figures,
        "reconstruction": reconstruction_figures,
    }


def regenerate(
    out_dir: str | Path = "figures",
    groups: Iterable[str] = GROUPS,
    results: str | Path | None = None,
    seed: int = 2019,
    pdf: bool = True,
    dpi: int = 120,
) -> dict[str, list[Path] | str]:
    """Draw and save the report figures of ``groups``.

    Parameters
    ----------
    out_dir : str or Path, default "figures"
        Where the files go (created if missing).
    groups : iterable of str, default all of :data:`GROUPS`
        Which figure groups to draw.
    results : str or Path, optional
        Folder of a stored campaign study (:func:`aocs.montecarlo.study.study`) to draw the
        campaign figures from; by default the shipped reference study
        (:mod:`aocs.montecarlo.reference_study`), the only source of the committed report figures.
    seed : int, default 2019
        Campaign seed of the stored study.
    pdf : bool, default True
        Also save each figure as PDF.
    dpi : int, default 120
        Resolution of the PNG files (the PDFs are vector graphics, for print).

    Returns
    -------
    dict
        Per group, the PNG paths written, or the reason it was skipped.

    Raises
    ------
    ValueError
        Before drawing anything, for an unknown group or another parameter outside its
        domain (``dpi`` an integer >= 1, ``seed`` >= 0, ``pdf`` True or False).
    """
    groups = tuple(groups)
    unknown = [g for g in groups if g not in GROUPS]
    if unknown or not groups:
        # kept in words of its own: the command line shows it as "unknown figure group"
        raise ValueError(f"unknown figure group(s) {unknown}; allowed: {', '.join(GROUPS)}")
    checked = check_parameters(
        locals(),
        {
            "out_dir": NonEmptyPath(),
            "results": [None, NonEmptyPath()],
            "seed": Integer(0),
            "pdf": Boolean(),
            "dpi": Integer(1),
        },
    )
    seed, pdf, dpi = checked["seed"], checked["pdf"], checked["dpi"]
    matplotlib.use("Agg")
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    makers = _makers(None if results is None else Path(results), seed)
    done: dict[str, list[Path] | str] = {}
    for group in groups:
        t0 = time.perf_counter()
        # a group's figures are drawn together, then saved and closed: matplotlib's
        # warning about more than 20 open figures does not apply
        with plt.rc_context({"figure.max_open_warning": 0}):
            figures = makers[group]()
        if isinstance(figures, str):
            done[group] = figures
            print(f"{group}: skipped: {figures}", flush=True)
            continue
        formats = ("png", "pdf") if pdf else ("png",)
        written = save_figures(figures, out, formats=formats, dpi=dpi)
        paths = [p for p in written if p.suffix == ".png"]
        done[group] = paths
        print(f"{group}: {len(paths)} figures in {time.perf_counter() - t0:.1f} s", flush=True)
    _write_index(out, done)
    return done


def _write_index(out: Path, done: dict[str, list[Path] | str]) -> None:
    """List every figure in ``<out>/README.md`` with its group.

    Figures of the groups drawn now get their group; the others keep the group the
    index gave them before, so a regeneration of some groups leaves the rest of the
    index as it was.
    """
    index = out / "README.md"
    earlier: dict[str, str] = {}
    if index.is_file():
        for line in index.read_text().splitlines():
            match = re.fullmatch(r"- `([^`]+)` \((\w+)\)", line.strip())
            if match and match.group(2) in GROUPS:
                earlier[match.group(1)] = match.group(2)
    groups = {p.name: g for g, paths in done.items() if not isinstance(paths, str) for p in paths}
    lines = [
        "# Report figures",
        "",
        "Regenerated by `python -m aocs.figures` (see `aocs/figures.py`); PNG committed,",
        "PDF beside each when made. One line per figure: file, figure group.",
        "",
    ]
    for name in sorted(p.name for p in out.glob("*.png")):
        lines.append(f"- `{name}` ({groups.get(name) or earlier.get(name, 'unknown group')})")
    skipped = {g: why for g, why in done.items() if isinstance(why, str)}
    if skipped:
        lines += ["", "Skipped in the last regeneration:", ""]
        lines += [f"- {g}: {why}" for g, why in skipped.items()]
    index.write_text("\n".join(lines) + "\n")


def main(argv: Sequence[str] | None = None) -> int:
    """Command line: ``python -m aocs.figures [--out DIR] [--groups a,b] [--results DIR]``.

    Parameters
    ----------
    argv : sequence of str, optional
        Arguments (``sys.argv[1:]`` when omitted).

    Returns
    -------
    int
        Exit status: 0, or 2 for bad arguments.
    """
    parser = argparse.ArgumentParser(prog="aocs figures", description=__doc__.split("\n")[0])
    parser.add_argument("--out", default="figures", help="output folder (default: figures)")
    parser.add_argument(
        "--groups", default="all", help=f"comma-separated of {', '.join(GROUPS)}, or all"
    )
    parser.add_argument(
        "--results",
        default=None,
        help="a stored study folder to draw the campaign figures from (default: the shipped "
        "reference study)",
    )
    parser.add_argument("--seed", type=int, default=2019, help="campaign seed of the study")
    parser.add_argument("--no-pdf", action="store_true", help="PNG only")
    args = parser.parse_args(argv)
    groups = GROUPS if args.groups == "all" else tuple(g.strip() for g in args.groups.split(","))
    try:
        regenerate(args.out, groups, args.results, args.seed, pdf=not args.no_pdf)
    except ValueError as exc:
        parser.error(str(exc))
    return 0


if __name__ == "__main__":
    sys.exit(main())
