"""Calibrating the GLR on fault-free runs (5.2, Table 5.2): the procedure.

The thesis sets μ_i and σ_i of each residual "after running several fault free cases,
evaluating the statistical properties (mean and variance) of each GLR signal per test,
and taking the average values for all the tests run" (5.2, Table 5.2), and chooses the
thresholds Υ_i by hand. :func:`calibrate` does this reproducibly: pass 1 pools the
residual moments of N fault-free runs into μ_i, σ_i; pass 2 reruns them with those values
and sets each threshold to ``margin`` times the largest GLR any run reached, so the
calibration runs are alarm-free with that margin. The result, an
:class:`aocs.fdi.calibration.Calibration`, carries its provenance (seeds, N, case
fingerprint, package version).
"""

from __future__ import annotations

import argparse
import time
from concurrent.futures import ProcessPoolExecutor
from importlib import resources

import numpy as np

from aocs._validate import Boolean, InstanceOf, Integer, Real, check_parameters
from aocs._version import __version__
from aocs.fdi.calibration import (
    Calibration,
    calibration_file,
    calibration_key,
    starting_calibration,
)
from aocs.fdi.designs import DEFAULT_DESIGN, FDI_CHOICES, FDI_DESIGNS
from aocs.model.case import StudyCase, load_case
from aocs.simulation import simulate

__all__ = ["calibrate", "CALIBRATION_SEED_BASE", "DEFAULT_MARGIN", "main"]

#: Calibration runs use seeds from here on; no test uses seeds this large.
CALIBRATION_SEED_BASE = 1_000_000
#: Thresholds are this many times the largest fault-free GLR of the calibration runs.
DEFAULT_MARGIN = 2.0


def _fault_free_run(args: tuple) -> tuple[np.ndarray, np.ndarray]:
    seed, case, cal, uncertain, fdi = args
    run = simulate(
        seed=seed, case=case, record_every=0, calibration=cal, uncertain=uncertain, fdi=fdi
    )
    return run.fdi.residual_moments.copy(), run.fdi.glr_max_before.copy()


def _map(fn, items: list, workers: int | None) -> list:
    if workers == 1:
        return [fn(i) for i in items]

    with ProcessPoolExecutor(workers) as pool:
        return list(pool.map(fn, items))


def calibrate(
    n_runs: int = 50,
    case: StudyCase | None = None,
    seed_base: int = CALIBRATION_SEED_BASE,
    margin: float = DEFAULT_MARGIN,
    workers: int | None = None,
    uncertain: bool = False,
    fdi: bool | str = DEFAULT_DESIGN,
) -> Calibration:
    """Calibrate μ_i, σ_i and Υ_i of the 17 residuals on fault-free runs (5.2, Table 5.2).

    Pass 1 pools each residual's moments over the runs (from the time the FDI system is
    armed) into μ_i and σ_i. Pass 2 reruns the same seeds with them and takes the largest
    GLR each residual reached; ``Υ_i = margin × max``, so none of the calibration runs
    raises an alarm, with that margin.

    Parameters
    ----------
    n_runs : int, default 50
        Number of fault-free runs.
    case : StudyCase, optional
        The study case; the shipped one when omitted.
    seed_base : int, default CALIBRATION_SEED_BASE
        Run i uses seed ``seed_base + i``.
    margin : float, default DEFAULT_MARGIN
        Threshold over the largest fault-free GLR, > 1.
    workers : int, optional
        Worker processes (default: all cores; 1 runs in this process).
    uncertain : bool, default False
        Calibrate on runs with the second campaign's uncertainties drawn (each run from
        its seed) instead of nominal ones. The shipped calibration is nominal, as the
        thesis' Table 5.2; with it nearly every uncertain run raises a false alarm.
    fdi : bool or str, default "thesis"
        The FDI design to calibrate (:data:`aocs.fdi.designs.FDI_DESIGNS`); the
        calibration records it and runs of another design refuse it.

    Returns
    -------
    Calibration
        With provenance: seeds, run count, margin, case fingerprint, package version and
        the largest fault-free GLR of each residual.

    Raises
    ------
    ValueError
        Before any run, for ``n_runs < 2``, ``margin <= 1`` or another parameter outside
        its domain.
    """
    checked = check_parameters(
        locals(),
        {
            "n_runs": Integer(2),
            "case": [None, InstanceOf(StudyCase, "a StudyCase")],
            "seed_base": Integer(0),
            "margin": Real(1.0, low_open=True),
            "workers": [None, Integer(1)],
            "uncertain": Boolean(),
            "fdi": FDI_CHOICES[1:],
        },
    )
    n_runs, seed_base, margin = checked["n_runs"], checked["seed_base"], checked["margin"]
    workers, uncertain = checked["workers"], checked["uncertain"]
    design = checked["fdi"]
    tag = {"fdi_design": design}
    case = load_case() if case is None else case
    seeds = [seed_base + i for i in range(n_runs)]
    start = starting_calibration(case)
    start = Calibration(start.mu, start.sigma, start.thresholds, {**start.provenance, **tag})
    first = _map(_fault_free_run, [(s, case, start, uncertain, design) for s in seeds], workers)
    moments = np.sum([m for m, _ in first], axis=0)
    n, s1, s2 = moments
    mu = s1 / n
    sigma = np.sqrt(np.maximum(s2 / n - mu**2, 0.0))
    pooled = Calibration(mu, sigma, start.thresholds, tag)
    second = _map(_fault_free_run, [(s, case, pooled, uncertain, design) for s in seeds], workers)
    g_max = np.max([g for _, g in second], axis=0)
    provenance = {
        "source": "aocs.montecarlo.calibrate.calibrate",
        "n_runs": n_runs,
        "seeds": [seeds[0], seeds[-1]],
        "margin": margin,
        "uncertain": uncertain,
        "fdi_design": design,
        "case_fingerprint": calibration_key(case),
        "package_version": __version__,
        "max_fault_free_glr": [float(v) for v in g_max],
    }
    return Calibration(mu, sigma, margin * g_max, provenance)


def main(argv: list[str] | None = None) -> None:
    """``aocs calibrate``: calibrate the shipped case and write the JSON file.

    Parameters
    ----------
    argv : list of str, optional
        ``--runs N`` (default 50), ``--margin M``, ``--workers W``, ``--uncertain``,
        ``--out PATH`` (default: the package's ``data/calibration.json``, or
        ``data/calibration_uncertain.json`` with ``--uncertain``).
    """
    parser = argparse.ArgumentParser(prog="aocs calibrate", description=__doc__)
    parser.add_argument("--runs", type=int, default=50)
    parser.add_argument("--margin", type=float, default=DEFAULT_MARGIN)
    parser.add_argument("--workers", type=int, default=None)
    parser.add_argument("--uncertain", action="store_true", help="calibrate on uncertain runs")
    parser.add_argument(
        "--fdi", default=DEFAULT_DESIGN, choices=tuple(FDI_DESIGNS), help="the FDI design"
    )
    parser.add_argument("--out", default=None, help="default: the package's shipped file")
    args = parser.parse_args(argv)
    if args.out is None:
        args.out = str(resources.files("aocs") / calibration_file(args.uncertain, args.fdi))
    t0 = time.perf_counter()
    cal = calibrate(
        n_runs=args.runs,
        margin=args.margin,
        workers=args.workers,
        uncertain=args.uncertain,
        fdi=args.fdi,
    )
    cal.provenance["wall_s"] = round(time.perf_counter() - t0, 1)
    cal.provenance["command"] = (
        f"aocs calibrate --runs {args.runs}"
        + (" --uncertain" if args.uncertain else "")
        + (f" --fdi {args.fdi}" if args.fdi != DEFAULT_DESIGN else "")
    )
    cal.to_json(args.out)
    print(f"wrote {args.out}: {args.runs} fault-free runs, margin {args.margin}")
