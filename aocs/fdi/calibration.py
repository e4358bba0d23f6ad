"""The GLR calibration: residual means, deviations and thresholds (5.2, Table 5.2).

:class:`Calibration` holds μ_i, σ_i and Υ_i of the 17 residuals with their provenance;
:func:`default_calibration` gives the shipped one of a study case (``aocs/data/``), or
:func:`starting_calibration` when none fits. The procedure that makes one from
fault-free runs is :func:`aocs.montecarlo.calibrate.calibrate` (``aocs calibrate``).
"""

from __future__ import annotations

import hashlib
import json
from dataclasses import dataclass, field, replace
from importlib import resources
from pathlib import Path

import numpy as np

from aocs._validate import Boolean, check_parameters
from aocs.core.dimensions import N_RESIDUAL_GROUPS, N_RESIDUALS, RESIDUAL_GROUP_STARTS
from aocs.fdi.designs import DEFAULT_DESIGN, fdi_design
from aocs.model.case import VARIANTS_DIR, StudyCase

__all__ = [
    "Calibration",
    "calibration_key",
    "calibration_fingerprint",
    "default_calibration",
    "shipped_calibration_files",
    "calibration_file",
    "calibration_design",
    "starting_calibration",
    "load_calibration",
    "CALIBRATION_FILES",
    "DEFAULT_CUSUM_DRIFT",
    "group_information",
]

#: The CUSUM's drift ν, in σ: half of a one-σ mean change, the textbook choice for a test
#: tuned to that change (Basseville & Nikiforov 1993, 2.2.2).
DEFAULT_CUSUM_DRIFT = 0.5

#: The detectors' calibration fields of :class:`Calibration`, given together or not at all.
_DETECTOR_FIELDS = ("cusum_thresholds", "residual_covariance", "group_thresholds")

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

    Beside the GLR's, the thresholds of the two detectors that watch the same residuals
    (issue 15): the two-sided CUSUM of each residual (:mod:`aocs.core.cusum`) and the
    multivariate GLR of each residual group (:func:`aocs.core.glr.group_glr_update`),
    with the group covariance it needs. Left out, they take uncalibrated starting values
    (``residual_covariance = diag σ²``, ``h_i = Υ_i``, each group's threshold the sum of
    its Υ_i) and :attr:`detectors_calibrated` is False.

    Attributes
    ----------
    mu : ndarray, shape (17,)
        Fault-free mean of each residual (order of :data:`aocs.fdi.isolation.RESIDUAL_NAMES`).
    sigma : ndarray, shape (17,)
        Fault-free standard deviation of each residual.
    thresholds : ndarray, shape (17,)
        Decision thresholds Υ_i (4.37).
    provenance : dict
        How it was made: seeds, run count, margin, case fingerprint, package version, the
        largest fault-free GLR of each residual.
    cusum_drift : float
        The CUSUM's drift ν >= 0, in σ; its thresholds hold for this drift only.
    cusum_thresholds : ndarray, shape (17,), optional
        CUSUM thresholds h_i.
    residual_covariance : ndarray, shape (17, 17), optional
        Fault-free covariance of the residuals within each group (zero across groups),
        each group's block positive definite.
    group_thresholds : ndarray, shape (4,), optional
        Thresholds of the group GLRs, in the order of
        :data:`aocs.fdi.isolation.RESIDUAL_GROUPS`.
    """

    mu: np.ndarray
    sigma: np.ndarray
    thresholds: np.ndarray
    provenance: dict = field(default_factory=dict)
    cusum_drift: float = DEFAULT_CUSUM_DRIFT
    cusum_thresholds: np.ndarray | None = None
    residual_covariance: np.ndarray | None = None
    group_thresholds: np.ndarray | None = None

    def __post_init__(self) -> None:
        for name in ("mu", "sigma", "thresholds"):
            a = np.array(getattr(self, name), dtype=float)
            if a.shape != (N_RESIDUALS,) or not np.all(np.isfinite(a)):
                raise ValueError(f"calibration {name} must be {N_RESIDUALS} finite numbers")
            a.flags.writeable = False
            object.__setattr__(self, name, a)
        if np.any(self.sigma <= 0) or np.any(self.thresholds <= 0):
            raise ValueError("calibration sigma and thresholds must be positive")
        drift = float(self.cusum_drift)
        if not (np.isfinite(drift) and drift >= 0.0):
            raise ValueError(
                f"calibration cusum_drift must be a finite number >= 0, got {drift!r}"
            )
        object.__setattr__(self, "cusum_drift", drift)
        given = [getattr(self, n) is not None for n in _DETECTOR_FIELDS]
        if any(given) and not all(given):
            raise ValueError(
                "calibration cusum_thresholds, residual_covariance and group_thresholds "
                "come together (all three, or none for the starting values)"
            )
        object.__setattr__(self, "_detectors_given", all(given))
        defaults = {
            "cusum_thresholds": self.thresholds,
            "residual_covariance": np.diag(self.sigma**2),
            "group_thresholds": [
                self.thresholds[_group_slice(g)].sum() for g in range(N_RESIDUAL_GROUPS)
            ],
        }
        shapes = {
            "cusum_thresholds": (N_RESIDUALS,),
            "residual_covariance": (N_RESIDUALS, N_RESIDUALS),
            "group_thresholds": (N_RESIDUAL_GROUPS,),
        }
        for name, shape in shapes.items():
            value = getattr(self, name)
            a = np.array(defaults[name] if value is None else value, dtype=float)
            if a.shape != shape or not np.all(np.isfinite(a)):
                raise ValueError(f"calibration {name} must be finite numbers of shape {shape}")
            a.flags.writeable = False
            object.__setattr__(self, name, a)
        if np.any(self.cusum_thresholds <= 0) or np.any(self.group_thresholds <= 0):
            raise ValueError("calibration cusum_thresholds and group_thresholds must be positive")
        group_information(self.residual_covariance)  # refused here if not invertible

    @property
    def detectors_calibrated(self) -> bool:
        """Whether the CUSUM and group-GLR thresholds were calibrated (not starting values)."""
        return self._detectors_given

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
        detectors = {} if self.detectors_calibrated else dict.fromkeys(_DETECTOR_FIELDS)
        return replace(
            self, thresholds=np.asarray(thresholds, float), provenance=prov, **detectors
        )

    def to_json(self, path: str | Path) -> None:
        """Write the calibration as JSON.

        Parameters
        ----------
        path : str or Path
            Output file.
        """
        d = {"provenance": self.provenance, "cusum_drift": self.cusum_drift}
        names = ["mu", "sigma", "thresholds"]
        if self.detectors_calibrated:
            names += ["cusum_thresholds", "residual_covariance", "group_thresholds"]
        for k in names:
            d[k] = np.asarray(getattr(self, k), dtype=float).tolist()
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
    return Calibration(
        d["mu"],
        d["sigma"],
        d["thresholds"],
        d.get("provenance", {}),
        cusum_drift=d.get("cusum_drift", DEFAULT_CUSUM_DRIFT),
        cusum_thresholds=d.get("cusum_thresholds"),
        residual_covariance=d.get("residual_covariance"),
        group_thresholds=d.get("group_thresholds"),
    )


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


#: The shipped calibration files of the thesis' design: thresholds from nominal fault-free
#: runs (Table 5.2, the thesis' choice) and, as an option for the second campaign, from
#: uncertain ones. Another design's are :func:`calibration_file`.
CALIBRATION_FILES = {False: "data/calibration.json", True: "data/calibration_uncertain.json"}


def calibration_file(uncertain: bool = False, fdi: bool | str = DEFAULT_DESIGN) -> str:
    """The package path of a design's shipped calibration file.

    Parameters
    ----------
    uncertain : bool, default False
        The calibration on uncertain fault-free runs.
    fdi : bool or str, default "thesis"
        The FDI design (:data:`aocs.fdi.designs.FDI_DESIGNS`).

    Returns
    -------
    str
        ``data/calibration[_<design>][_uncertain].json``, below the package; for a
        design calibrated on uncertain runs
        (:attr:`aocs.fdi.designs.FdiDesign.calibrated_on_uncertain_runs`) its one file
        ``data/calibration_<design>.json`` whatever ``uncertain`` says.
    """
    design = fdi_design(fdi)
    if design is None:
        raise ValueError("fdi=False runs no FDI system: it has no calibration")
    if design.name == DEFAULT_DESIGN:
        return CALIBRATION_FILES[bool(uncertain)]
    if design.calibrated_on_uncertain_runs:  # its one calibration is the uncertain one
        return f"data/calibration_{design.name}.json"
    return f"data/calibration_{design.name}{'_uncertain' if uncertain else ''}.json"


def calibration_design(cal: Calibration) -> str:
    """The FDI design a calibration was made for (``"thesis"`` if it does not say)."""
    return str(cal.provenance.get("fdi_design", DEFAULT_DESIGN))


def default_calibration(
    case: StudyCase, uncertain: bool = False, fdi: bool | str = DEFAULT_DESIGN
) -> Calibration:
    """The shipped calibration of the study case, or the starting point if none fits.

    Parameters
    ----------
    case : StudyCase
        The study case; the shipped file is used only if it was made for this case.
    uncertain : bool, default False
        The calibration made on fault-free runs *with* the second campaign's
        uncertainties (``aocs/data/calibration_uncertain.json``) instead of the thesis'
        nominal one (``aocs/data/calibration.json``).
    fdi : bool or str, default "thesis"
        The FDI design (:data:`aocs.fdi.designs.FDI_DESIGNS`); each has its own files
        (:func:`calibration_file`).

    Returns
    -------
    Calibration
        The shipped file when its case fingerprint and design match, else
        :func:`starting_calibration`.
    """
    uncertain = check_parameters({"uncertain": uncertain}, {"uncertain": Boolean()})["uncertain"]
    design = fdi_design(fdi)
    name = DEFAULT_DESIGN if design is None else design.name
    key = calibration_key(case)
    for ref in shipped_calibration_files(bool(uncertain), name):
        cal = load_calibration(ref)
        if cal.provenance.get("case_fingerprint") == key and calibration_design(cal) == name:
            return cal
    return starting_calibration(case)


def shipped_calibration_files(
    uncertain: bool = False, fdi: bool | str = DEFAULT_DESIGN
) -> list[Path]:
    """The shipped calibration files: today's first, then those of the case variants.

    A variant of the study case (:func:`aocs.model.case.case_variants`) ships its
    calibrations beside it as ``data/variants/<name>.calibration.json`` and
    ``<name>.calibration_uncertain.json`` (the thesis' design only).

    Parameters
    ----------
    uncertain : bool, default False
        The calibrations made on uncertain fault-free runs instead of nominal ones.
    fdi : bool or str, default "thesis"
        The FDI design.

    Returns
    -------
    list of pathlib.Path
    """
    files = []
    ref = resources.files("aocs").joinpath(calibration_file(uncertain, fdi))
    if ref.is_file():
        files.append(Path(str(ref)))
    folder = resources.files("aocs").joinpath(VARIANTS_DIR)
    suffix = ".calibration_uncertain.json" if uncertain else ".calibration.json"
    if folder.is_dir():
        files.extend(sorted(Path(str(e)) for e in folder.iterdir() if e.name.endswith(suffix)))
    return files


def calibration_fingerprint(cal: Calibration) -> str:
    """Fingerprint of a calibration's values μ, σ and Υ (16 hex digits of a SHA-256).

    Parameters
    ----------
    cal : Calibration
        The calibration.

    Returns
    -------
    str
        The same for calibrations with bit-identical values, whatever their provenance.
    """
    h = hashlib.sha256()
    arrays = [cal.mu, cal.sigma, cal.thresholds]
    if cal.detectors_calibrated:  # a calibration without them keeps its earlier fingerprint
        arrays += [
            [cal.cusum_drift],
            cal.cusum_thresholds,
            cal.residual_covariance,
            cal.group_thresholds,
        ]
    for arr in arrays:
        h.update(np.ascontiguousarray(np.asarray(arr, dtype=np.float64)).tobytes())
    return h.hexdigest()[:16]


def _group_slice(group: int) -> slice:
    starts = (*RESIDUAL_GROUP_STARTS, N_RESIDUALS)
    return slice(starts[group], starts[group + 1])


def group_information(covariance: np.ndarray) -> np.ndarray:
    """The block-diagonal inverse of the residual groups' covariance blocks.

    Parameters
    ----------
    covariance : ndarray, shape (17, 17)
        Residual covariance; only its blocks within the groups are read.

    Returns
    -------
    ndarray, shape (17, 17)
        ``C_G⁻¹`` in each group's block, zero across groups: what
        :func:`aocs.core.glr.group_glr_update` takes.

    Raises
    ------
    ValueError
        If a group's block is not symmetric positive definite.
    """
    c = np.asarray(covariance, dtype=float)
    out = np.zeros((N_RESIDUALS, N_RESIDUALS))
    for g in range(N_RESIDUAL_GROUPS):
        sl = _group_slice(g)
        block = c[sl, sl]
        if not np.allclose(block, block.T, rtol=1e-10, atol=0.0):
            raise ValueError(f"residual covariance block of group {g} is not symmetric")
        try:
            chol = np.linalg.cholesky(block)
        except np.linalg.LinAlgError:
            raise ValueError(
                f"residual covariance block of group {g} is not positive definite"
            ) from None
        inv_chol = np.linalg.inv(chol)
        out[sl, sl] = inv_chol.T @ inv_chol
    return out
