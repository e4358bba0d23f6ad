"""GLR calibration: residual means, deviations and thresholds from fault-free runs (5.2).

The thesis sets μ_i and σ_i of each residual "after running several fault free cases,
evaluating the statistical properties (mean and variance) of each GLR signal per test,
and taking the average values for all the tests run" (5.2, Table 5.2), and chooses the
thresholds Υ_i by hand. :func:`calibrate` does this reproducibly: pass 1 pools the
residual moments of N fault-free runs into μ_i, σ_i; pass 2 reruns them with those values
and sets each threshold to ``margin`` times the largest GLR any run reached, so the
calibration runs are alarm-free with that margin. The result is written with its
provenance (seeds, N, case fingerprint, package version).
"""

from __future__ import annotations

import json
from dataclasses import asdict, dataclass, field
from importlib import resources
from pathlib import Path

import numpy as np

from aocs.case import StudyCase

__all__ = [
    "Calibration",
    "calibration_key",
    "default_calibration",
    "starting_calibration",
    "load_calibration",
    "calibrate",
    "CALIBRATION_SEED_BASE",
    "CALIBRATION_FILES",
]

N_RESIDUALS = 17
#: The parameter sections a calibration depends on (not the fault ranges or uncertainties).
CALIBRATION_SECTIONS = (
    "simulation",
    "spacecraft",
    "wheels",
    "thrusters",
    "sensors",
    "guidance",
    "controller",
    "fdi",
)


def calibration_key(case: StudyCase) -> str:
    """Fingerprint of the parameters a calibration is valid for."""
    return case.fingerprint(CALIBRATION_SECTIONS)


@dataclass(frozen=True, eq=False)
class Calibration:
    """μ, σ and thresholds of the 17 residuals (Table 5.2), with their provenance.

    Attributes
    ----------
    mu : ndarray, shape (17,)
        Fault-free mean of each residual (order of :data:`aocs.isolation.RESIDUAL_NAMES`).
    sigma : ndarray, shape (17,)
        Fault-free standard deviation of each residual.
    thresholds : ndarray, shape (17,)
        Decision thresholds Υ_i (4.37).
    provenance : dict
        How it was made: seeds, run count, margin, case fingerprint, package version, the
        largest fault-free GLR of each residual.
    """

    mu: np.ndarray
    sigma: np.ndarray
    thresholds: np.ndarray
    provenance: dict = field(default_factory=dict)

    def __post_init__(self) -> None:
        for name in ("mu", "sigma", "thresholds"):
            a = np.array(getattr(self, name), dtype=float)
            if a.shape != (N_RESIDUALS,) or not np.all(np.isfinite(a)):
                raise ValueError(f"calibration {name} must be 17 finite numbers")
            a.flags.writeable = False
            object.__setattr__(self, name, a)
        if np.any(self.sigma <= 0) or np.any(self.thresholds <= 0):
            raise ValueError("calibration sigma and thresholds must be positive")

    def with_thresholds(self, thresholds: np.ndarray) -> Calibration:
        """Return a copy with other thresholds (e.g. from a threshold study).

        Parameters
        ----------
        thresholds : array_like, shape (17,)
            New thresholds.

        Returns
        -------
        Calibration
            Same μ and σ, the new thresholds.
        """
        prov = dict(self.provenance, thresholds_changed=True)
        return Calibration(self.mu, self.sigma, np.asarray(thresholds, float), prov)

    def to_json(self, path: str | Path) -> None:
        """Write the calibration as JSON.

        Parameters
        ----------
        path : str or Path
            Output file.
        """
        d = asdict(self)
        for k in ("mu", "sigma", "thresholds"):
            d[k] = [float(v) for v in d[k]]
        Path(path).write_text(json.dumps(d, indent=1, sort_keys=True) + "\n")


def load_calibration(path: str | Path) -> Calibration:
    """Read a calibration file written by :meth:`Calibration.to_json`.

    Parameters
    ----------
    path : str or Path
        The JSON file.

    Returns
    -------
    Calibration
        The calibration.
    """
    d = json.loads(Path(path).read_text())
    return Calibration(d["mu"], d["sigma"], d["thresholds"], d.get("provenance", {}))


def starting_calibration(case: StudyCase) -> Calibration:
    """The uncalibrated starting point: μ = 0, σ from the sensor noise, Table 5.2's Υ.

    Parameters
    ----------
    case : StudyCase
        The study case (sensor noise, starting thresholds of its ``fdi`` section).

    Returns
    -------
    Calibration
        A calibration whose provenance says it is uncalibrated.
    """
    s = case.sensors
    f = case.fdi
    sigma = np.concatenate(
        [
            np.tile(s.star_tracker_noise_rad, 2),
            [s.rmu_noise_rad_s] * 3,
            [s.tachometer_noise_rad_s] * 4,
            [f.friction_random_walk_Nm * 10] * 4,
        ]
    )
    thresholds = np.concatenate(
        [
            [f.threshold_attitude] * 6,
            f.threshold_rate,
            [f.threshold_wheel_speed] * 4,
            [f.threshold_wheel_friction] * 4,
        ]
    )
    return Calibration(np.zeros(17), sigma, thresholds, {"source": "uncalibrated (Table 5.2)"})


#: The shipped calibration files: thresholds from nominal fault-free runs (Table 5.2, the
#: thesis' choice) and, as an option for the second campaign, from uncertain ones.
CALIBRATION_FILES = {False: "data/calibration.json", True: "data/calibration_uncertain.json"}


def default_calibration(case: StudyCase, uncertain: bool = False) -> Calibration:
    """The shipped calibration of the study case, or the starting point if none fits.

    Parameters
    ----------
    case : StudyCase
        The study case; the shipped file is used only if it was made for this case.
    uncertain : bool, default False
        The calibration made on fault-free runs *with* the second campaign's
        uncertainties (``aocs/data/calibration_uncertain.json``) instead of the thesis'
        nominal one (``aocs/data/calibration.json``).

    Returns
    -------
    Calibration
        The shipped file when its case fingerprint matches, else
        :func:`starting_calibration`.
    """
    if not isinstance(uncertain, (bool, np.bool_)):
        raise ValueError(f"uncertain must be True or False, got {uncertain!r}")
    ref = resources.files("aocs").joinpath(CALIBRATION_FILES[bool(uncertain)])
    if ref.is_file():
        cal = load_calibration(Path(str(ref)))
        if cal.provenance.get("case_fingerprint") == calibration_key(case):
            return cal
    return starting_calibration(case)


#: Calibration runs use seeds from here on; no test uses seeds this large.
CALIBRATION_SEED_BASE = 1_000_000
#: Thresholds are this many times the largest fault-free GLR of the calibration runs.
DEFAULT_MARGIN = 2.0


def _fault_free_run(args: tuple) -> tuple[np.ndarray, np.ndarray]:
    from aocs.simulation import simulate

    seed, case, cal, uncertain = args
    run = simulate(seed=seed, case=case, record_every=0, calibration=cal, uncertain=uncertain)
    return run.fdi.residual_moments.copy(), run.fdi.glr_max_before.copy()


def _map(fn, items: list, workers: int | None) -> list:
    if workers == 1:
        return [fn(i) for i in items]
    from concurrent.futures import ProcessPoolExecutor

    with ProcessPoolExecutor(workers) as pool:
        return list(pool.map(fn, items))


def calibrate(
    n_runs: int = 50,
    case: StudyCase | None = None,
    seed_base: int = CALIBRATION_SEED_BASE,
    margin: float = DEFAULT_MARGIN,
    workers: int | None = None,
    uncertain: bool = False,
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

    Returns
    -------
    Calibration
        With provenance: seeds, run count, margin, case fingerprint, package version and
        the largest fault-free GLR of each residual.

    Raises
    ------
    ValueError
        For ``n_runs < 2`` or ``margin <= 1``.
    """
    from aocs import __version__
    from aocs.case import load_case

    if not (isinstance(n_runs, int) and n_runs >= 2):
        raise ValueError(f"n_runs must be an int >= 2, got {n_runs!r}")
    if not margin > 1.0:
        raise ValueError(f"margin must be > 1, got {margin!r}")
    case = load_case() if case is None else case
    seeds = [seed_base + i for i in range(n_runs)]
    start = starting_calibration(case)
    if not isinstance(uncertain, bool):
        raise ValueError(f"uncertain must be True or False, got {uncertain!r}")
    first = _map(_fault_free_run, [(s, case, start, uncertain) for s in seeds], workers)
    moments = np.sum([m for m, _ in first], axis=0)
    n, s1, s2 = moments
    mu = s1 / n
    sigma = np.sqrt(np.maximum(s2 / n - mu**2, 0.0))
    pooled = Calibration(mu, sigma, start.thresholds, {})
    second = _map(_fault_free_run, [(s, case, pooled, uncertain) for s in seeds], workers)
    g_max = np.max([g for _, g in second], axis=0)
    provenance = {
        "source": "aocs.calibration.calibrate",
        "n_runs": n_runs,
        "seeds": [seeds[0], seeds[-1]],
        "margin": margin,
        "uncertain": uncertain,
        "case_fingerprint": calibration_key(case),
        "package_version": __version__,
        "max_fault_free_glr": [float(v) for v in g_max],
    }
    return Calibration(mu, sigma, margin * g_max, provenance)


def main(argv: list[str] | None = None) -> None:
    """``python -m aocs.calibration``: calibrate the shipped case and write the JSON file.

    Parameters
    ----------
    argv : list of str, optional
        ``--runs N`` (default 50), ``--margin M``, ``--workers W``, ``--uncertain``,
        ``--out PATH`` (default: the package's ``data/calibration.json``, or
        ``data/calibration_uncertain.json`` with ``--uncertain``).
    """
    import argparse
    import time

    parser = argparse.ArgumentParser(prog="python -m aocs.calibration", description=__doc__)
    parser.add_argument("--runs", type=int, default=50)
    parser.add_argument("--margin", type=float, default=DEFAULT_MARGIN)
    parser.add_argument("--workers", type=int, default=None)
    parser.add_argument("--uncertain", action="store_true", help="calibrate on uncertain runs")
    parser.add_argument("--out", default=None, help="default: the package's shipped file")
    args = parser.parse_args(argv)
    if args.out is None:
        args.out = str(resources.files("aocs") / CALIBRATION_FILES[args.uncertain])
    # under ``python -m`` this file runs as __main__: use the package's own module so that
    # the Calibration class the workers and simulate() see is the one of aocs.calibration
    from aocs import calibration as module

    t0 = time.perf_counter()
    cal = module.calibrate(
        n_runs=args.runs, margin=args.margin, workers=args.workers, uncertain=args.uncertain
    )
    cal.provenance["wall_s"] = round(time.perf_counter() - t0, 1)
    cal.provenance["command"] = f"python -m aocs.calibration --runs {args.runs}" + (
        " --uncertain" if args.uncertain else ""
    )
    cal.to_json(args.out)
    print(f"wrote {args.out}: {args.runs} fault-free runs, margin {args.margin}")


if __name__ == "__main__":
    main()
