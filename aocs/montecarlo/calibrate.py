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
from aocs.core.dimensions import N_RESIDUAL_GROUPS, N_RESIDUALS, RESIDUAL_GROUP_STARTS
from aocs.fdi.calibration import (
    DEFAULT_CUSUM_DRIFT,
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

_GROUP_OF = np.searchsorted(RESIDUAL_GROUP_STARTS, np.arange(N_RESIDUALS), side="right")
#: Where the residual covariance is kept: within each residual group.
_WITHIN_GROUPS = _GROUP_OF[:, None] == _GROUP_OF[None, :]


def _fault_free_run(args: tuple) -> dict[str, np.ndarray]:
    seed, case, cal, uncertain, fdi = args
    run = simulate(
        seed=seed, case=case, record_every=0, calibration=cal, uncertain=uncertain, fdi=fdi
    )
    keep = ("residual_moments", "residual_products", "glr_max_before", "cusum_max_before")
    out = {name: getattr(run.fdi, name).copy() for name in keep}
    out["group_glr_max_before"] = run.fdi.group_glr_max_before.copy()
    return out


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
    uncertain: bool | None = None,
    fdi: bool | str = DEFAULT_DESIGN,
    cusum_drift: float = DEFAULT_CUSUM_DRIFT,
) -> Calibration:
    """Calibrate μ_i, σ_i and Υ_i of the 17 residuals on fault-free runs (5.2, Table 5.2).

    Pass 1 pools each residual's moments over the runs (from the time the FDI system is
    armed) into μ_i and σ_i, and the products within each residual group into the group
    covariance. Pass 2 reruns the same seeds with them and takes the largest GLR each
    residual reached; ``Υ_i = margin × max``, so none of the calibration runs raises an
    alarm, with that margin. The detectors beside the GLR (issue 15) are calibrated the
    same way in the same pass: each residual's two-sided CUSUM threshold and each group
    GLR's threshold are ``margin`` times their largest fault-free value.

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
    uncertain : bool, optional
        Calibrate on runs with the second campaign's uncertainties drawn (each run from
        its seed) instead of nominal ones. By default the design's choice
        (:attr:`aocs.fdi.designs.FdiDesign.calibrated_on_uncertain_runs`): nominal for
        the thesis' design, as its Table 5.2 (with it nearly every uncertain run raises
        a false alarm), uncertain for the robust one.
    fdi : bool or str, default "thesis"
        The FDI design to calibrate (:data:`aocs.fdi.designs.FDI_DESIGNS`); the
        calibration records it and runs of another design refuse it.
    cusum_drift : float, default DEFAULT_CUSUM_DRIFT
        The CUSUM's drift ν >= 0, in σ (:mod:`aocs.core.cusum`).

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
            "uncertain": [None, Boolean()],
            "fdi": FDI_CHOICES[1:],
            "cusum_drift": Real(0.0),
        },
    )
    n_runs, seed_base, margin = checked["n_runs"], checked["seed_base"], checked["margin"]
    workers, uncertain = checked["workers"], checked["uncertain"]
    design, drift = checked["fdi"], checked["cusum_drift"]
    if uncertain is None:
        uncertain = FDI_DESIGNS[design].calibrated_on_uncertain_runs
    tag = {"fdi_design": design}
    case = load_case() if case is None else case
    seeds = [seed_base + i for i in range(n_runs)]
    start = starting_calibration(case)
    start = Calibration(start.mu, start.sigma, start.thresholds, {**start.provenance, **tag})
    first = _map(_fault_free_run, [(s, case, start, uncertain, design) for s in seeds], workers)
    n, s1, s2 = np.sum([r["residual_moments"] for r in first], axis=0)
    mu = s1 / n
    sigma = np.sqrt(np.maximum(s2 / n - mu**2, 0.0))
    # the kernel keeps the products within each group only, so is the covariance
    products = np.sum([r["residual_products"] for r in first], axis=0)
    covariance = np.where(_WITHIN_GROUPS, products / n[0] - np.outer(mu, mu), 0.0)
    pooled = Calibration(
        mu,
        sigma,
        start.thresholds,
        tag,
        cusum_drift=drift,
        cusum_thresholds=start.thresholds,  # pass 2 keeps maxima: no threshold acts
        residual_covariance=0.5 * (covariance + covariance.T),
        group_thresholds=np.ones(N_RESIDUAL_GROUPS),
    )
    second = _map(_fault_free_run, [(s, case, pooled, uncertain, design) for s in seeds], workers)
    g_max = np.max([r["glr_max_before"] for r in second], axis=0)
    c_max = np.max([r["cusum_max_before"] for r in second], axis=0)
    gg_max = np.max([r["group_glr_max_before"] for r in second], axis=0)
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
        "max_fault_free_cusum": [float(v) for v in c_max],
        "max_fault_free_group_glr": [float(v) for v in gg_max],
    }
    return Calibration(
        mu,
        sigma,
        margin * g_max,
        provenance,
        cusum_drift=drift,
        cusum_thresholds=margin * c_max,
        residual_covariance=pooled.residual_covariance,
        group_thresholds=margin * gg_max,
    )


def main(argv: list[str] | None = None) -> None:
    """``aocs calibrate``: calibrate the shipped case and write the JSON file.

    Parameters
    ----------
    argv : list of str, optional
        ``--runs N`` (default 50), ``--margin M``, ``--workers W``, ``--uncertain``
        (default: the design's choice), ``--fdi NAME``, ``--out PATH`` (default: the
        package's file of the design, :func:`aocs.fdi.calibration.calibration_file`).
    """
    parser = argparse.ArgumentParser(prog="aocs calibrate", description=__doc__)
    parser.add_argument("--runs", type=int, default=50)
    parser.add_argument("--margin", type=float, default=DEFAULT_MARGIN)
    parser.add_argument("--workers", type=int, default=None)
    parser.add_argument(
        "--uncertain",
        action="store_true",
        default=None,
        help="calibrate on uncertain runs (default: the design's choice, uncertain for robust)",
    )
    parser.add_argument(
        "--fdi", default=DEFAULT_DESIGN, choices=tuple(FDI_DESIGNS), help="the FDI design"
    )
    parser.add_argument(
        "--cusum-drift", type=float, default=DEFAULT_CUSUM_DRIFT, help="the CUSUM's ν, in σ"
    )
    parser.add_argument("--out", default=None, help="default: the package's shipped file")
    args = parser.parse_args(argv)
    if args.out is None:  # a design calibrated on uncertain runs has one file whatever the flag
        args.out = str(resources.files("aocs") / calibration_file(bool(args.uncertain), args.fdi))
    t0 = time.perf_counter()
    cal = calibrate(
        n_runs=args.runs,
        margin=args.margin,
        workers=args.workers,
        uncertain=args.uncertain,
        fdi=args.fdi,
        cusum_drift=args.cusum_drift,
    )
    cal.provenance["wall_s"] = round(time.perf_counter() - t0, 1)
    cal.provenance["command"] = (
        f"aocs calibrate --runs {args.runs}"
        + (" --uncertain" if args.uncertain else "")
        + (f" --fdi {args.fdi}" if args.fdi != DEFAULT_DESIGN else "")
        + (f" --cusum-drift {args.cusum_drift}" if args.cusum_drift != DEFAULT_CUSUM_DRIFT else "")
    )
    cal.to_json(args.out)
    print(f"wrote {args.out}: {args.runs} fault-free runs, margin {args.margin}")
