"""Uncertain parameters of the second campaign (3.1.5, Table 5.3).

Each run of the campaign with uncertainties draws, from its own seed, the diagonal
inertias J(i,i) and one misalignment angle per unit (each star tracker, the rate unit,
each wheel, each thruster), normal with mean nominal. A misalignment turns the unit's
nominal direction about a random axis normal to it (3.8, 3.13), fixed for the run; the
star trackers and the rate unit, which have no single nominal direction here, turn about
a random axis. The FDI system, guidance and control always use the nominal values.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass

import numpy as np

from aocs._validate import check_float, plain
from aocs.core.quaternion import axis_angle_quat, rotate_about_axis
from aocs.model.case import StudyCase

__all__ = ["UNCERTAINTY_SOURCES", "Uncertainty", "nominal_uncertainty", "draw_uncertainty"]

#: The uncertainty sources of Table 5.3, each switchable on its own
#: (:meth:`Uncertainty.restricted_to`): the inertia diagonal, each star tracker's
#: misalignment, the rate unit's, the wheels' and the thrusters'.
UNCERTAINTY_SOURCES = (
    "inertia",
    "star_tracker_1",
    "star_tracker_2",
    "rate_unit",
    "wheels",
    "thrusters",
)


@dataclass(frozen=True)
class Uncertainty:
    """The true values of the uncertain parameters of one run.

    Attributes
    ----------
    inertia_rel_error : ndarray, shape (3,)
        Relative error of each diagonal inertia, ``J_true(i,i) = (1 + δ_i) J(i,i)``.
    star_tracker_angles_rad : ndarray, shape (2,)
        Misalignment angle of each star tracker, rad.
    star_tracker_axes : ndarray, shape (2, 3)
        Unit misalignment axes of the star trackers.
    rmu_angle_rad : float
        Misalignment angle of the rate unit, rad.
    rmu_axis : ndarray, shape (3,)
        Unit misalignment axis of the rate unit.
    wheel_angles_rad : ndarray, shape (4,)
        Misalignment angle of each wheel axis, rad.
    wheel_rotation_axes : ndarray, shape (4, 3)
        Unit axes, normal to each nominal spin axis, of the wheel misalignments.
    thruster_angles_rad : ndarray, shape (12,)
        Misalignment angle of each thruster, rad.
    thruster_rotation_axes : ndarray, shape (12, 3)
        Unit axes, normal to each nominal force direction, of the thruster misalignments.
    """

    inertia_rel_error: np.ndarray
    star_tracker_angles_rad: np.ndarray
    star_tracker_axes: np.ndarray
    rmu_angle_rad: float
    rmu_axis: np.ndarray
    wheel_angles_rad: np.ndarray
    wheel_rotation_axes: np.ndarray
    thruster_angles_rad: np.ndarray
    thruster_rotation_axes: np.ndarray

    def __post_init__(self) -> None:
        # frozen: the checked values (float arrays, a Python float) replace the given ones
        object.__setattr__(
            self, "rmu_angle_rad", check_float("Uncertainty.rmu_angle_rad", self.rmu_angle_rad)
        )
        pairs = {
            "star_tracker": ("star_tracker_angles_rad", "star_tracker_axes"),
            "wheel": ("wheel_angles_rad", "wheel_rotation_axes"),
            "thruster": ("thruster_angles_rad", "thruster_rotation_axes"),
        }
        arrays = {"inertia_rel_error": (3,), "rmu_axis": (3,)}
        for angles, axes in pairs.values():
            n = np.shape(getattr(self, angles))[0] if np.ndim(getattr(self, angles)) == 1 else -1
            arrays[angles] = (n,)
            arrays[axes] = (n, 3)
        for name, shape in arrays.items():
            value = getattr(self, name)
            try:
                arr = np.array(value, dtype=float)
            except (TypeError, ValueError):
                arr = None
            if arr is None or arr.shape != shape or not np.all(np.isfinite(arr)):
                raise ValueError(
                    f"Uncertainty.{name} must be a finite array of shape "
                    f"{shape if shape[0] >= 0 else '(n,)'}, got {plain(value)}"
                )
            object.__setattr__(self, name, arr)
        if np.any(self.inertia_rel_error <= -1.0):
            raise ValueError(
                "Uncertainty.inertia_rel_error must be > -1 (a positive true inertia), got "
                f"{self.inertia_rel_error.tolist()}"
            )

    def restricted_to(self, sources: tuple[str, ...]) -> Uncertainty:
        """The same draw with only the named sources kept, every other error zero.

        The drawn values of the kept sources are unchanged, so switching sources on one at
        a time on the same seed attributes an effect to each (issue 12's attribution).

        Parameters
        ----------
        sources : tuple of str
            Names from :data:`UNCERTAINTY_SOURCES`.

        Returns
        -------
        Uncertainty
            A copy; the misalignment axes are kept, only the angles of dropped sources
            (and the inertia errors, if dropped) are zero.

        Raises
        ------
        ValueError
            For a name not in :data:`UNCERTAINTY_SOURCES`.

        Examples
        --------
        >>> import numpy as np, aocs
        >>> u = draw_uncertainty(aocs.load_case(), np.random.default_rng(1))
        >>> only = u.restricted_to(("rate_unit",))
        >>> bool(only.rmu_angle_rad == u.rmu_angle_rad), float(abs(only.inertia_rel_error).max())
        (True, 0.0)
        """
        unknown = [s for s in sources if s not in UNCERTAINTY_SOURCES]
        if unknown or isinstance(sources, str):
            raise ValueError(
                f"uncertainty sources must be a tuple of names among "
                f"{', '.join(UNCERTAINTY_SOURCES)}; got {plain(sources)}"
            )
        keep = set(sources)
        str_angles = self.star_tracker_angles_rad.copy()
        for s in range(str_angles.shape[0]):
            if f"star_tracker_{s + 1}" not in keep:
                str_angles[s] = 0.0
        return dataclasses.replace(
            self,
            inertia_rel_error=self.inertia_rel_error * ("inertia" in keep),
            star_tracker_angles_rad=str_angles,
            rmu_angle_rad=self.rmu_angle_rad * ("rate_unit" in keep),
            wheel_angles_rad=self.wheel_angles_rad * ("wheels" in keep),
            thruster_angles_rad=self.thruster_angles_rad * ("thrusters" in keep),
        )

    def inertia(self, case: StudyCase) -> np.ndarray:
        """True inertia: the nominal one with its diagonal scaled, kg m^2 (3.1.5)."""
        j = np.array(case.spacecraft.inertia_kg_m2, dtype=float)
        j[np.diag_indices(3)] *= 1.0 + self.inertia_rel_error
        return j

    def wheel_axes(self, case: StudyCase) -> np.ndarray:
        """True spin axes ``θ(m_i, ε_i)``, shape (3, 4), columns (3.13)."""
        m = case.wheels.axes
        cols = [
            rotate_about_axis(
                m[:, i].copy(), self.wheel_rotation_axes[i], self.wheel_angles_rad[i]
            )
            for i in range(m.shape[1])
        ]
        return np.column_stack(cols)

    def thruster_directions(self, case: StudyCase) -> np.ndarray:
        """True force directions ``θ(f_i, ε_i)``, shape (12, 3) (3.8)."""
        f = case.thrusters.force_directions
        return np.array(
            [
                rotate_about_axis(
                    f[i].copy(), self.thruster_rotation_axes[i], self.thruster_angles_rad[i]
                )
                for i in range(f.shape[0])
            ]
        )

    def star_tracker_quaternions(self) -> np.ndarray:
        """Misalignment quaternions ``χ(ε)`` of the trackers, shape (2, 4) (3.14)."""
        return np.array(
            [
                axis_angle_quat(self.star_tracker_axes[s], self.star_tracker_angles_rad[s])
                for s in range(self.star_tracker_axes.shape[0])
            ]
        )

    def as_dict(self) -> dict[str, float]:
        """Flat ``name -> value`` of the drawn scalars (for campaign result rows).

        Returns
        -------
        dict
            ``inertia_{x,y,z}_rel_error``, ``str{1,2}_misalignment_rad``,
            ``rmu_misalignment_rad``, ``wheel{i}_misalignment_rad``,
            ``thruster{i}_misalignment_rad``.
        """
        out = {
            f"inertia_{a}_rel_error": float(v)
            for a, v in zip("xyz", self.inertia_rel_error, strict=True)
        }
        for s, v in enumerate(self.star_tracker_angles_rad, start=1):
            out[f"str{s}_misalignment_rad"] = float(v)
        out["rmu_misalignment_rad"] = float(self.rmu_angle_rad)
        for i, v in enumerate(self.wheel_angles_rad, start=1):
            out[f"wheel{i}_misalignment_rad"] = float(v)
        for i, v in enumerate(self.thruster_angles_rad, start=1):
            out[f"thruster{i}_misalignment_rad"] = float(v)
        return out


def _normal_axes(rng: np.random.Generator, nominal: np.ndarray) -> np.ndarray:
    """Random unit axes normal to each row of ``nominal`` (uniform in the normal plane)."""
    out = np.empty_like(nominal)
    for i, n in enumerate(nominal):
        v = rng.standard_normal(3)
        v -= (v @ n) * n
        out[i] = v / np.linalg.norm(v)
    return out


def _random_axes(rng: np.random.Generator, count: int) -> np.ndarray:
    """Unit axes uniform on the sphere."""
    v = rng.standard_normal((count, 3))
    return v / np.linalg.norm(v, axis=1, keepdims=True)


def nominal_uncertainty(case: StudyCase) -> Uncertainty:
    """The fault-free-parameter run: every error zero (first campaign, 3.2.1).

    Parameters
    ----------
    case : StudyCase
        The study case.

    Returns
    -------
    Uncertainty
        Zero inertia errors and zero misalignment angles.
    """
    n_str = case.sensors.star_tracker_count
    n_thr = case.thrusters.count
    e = np.eye(3)
    return Uncertainty(
        inertia_rel_error=np.zeros(3),
        star_tracker_angles_rad=np.zeros(n_str),
        star_tracker_axes=np.tile(e[0], (n_str, 1)),
        rmu_angle_rad=0.0,
        rmu_axis=e[0].copy(),
        wheel_angles_rad=np.zeros(case.wheels.count),
        wheel_rotation_axes=np.tile(e[0], (case.wheels.count, 1)),
        thruster_angles_rad=np.zeros(n_thr),
        thruster_rotation_axes=np.tile(e[0], (n_thr, 1)),
    )


def draw_uncertainty(case: StudyCase, rng: np.random.Generator) -> Uncertainty:
    """Draw the uncertain parameters of one run (3.1.5, Table 5.3).

    Parameters
    ----------
    case : StudyCase
        The study case; its ``uncertainty`` section gives the standard deviations.
    rng : numpy.random.Generator
        The run's generator for uncertainties; the draw order is fixed, so the same
        generator state gives the same values.

    Returns
    -------
    Uncertainty
        The drawn true values.

    Examples
    --------
    >>> import numpy as np, aocs
    >>> from aocs.model.uncertainty import draw_uncertainty
    >>> u = draw_uncertainty(aocs.load_case(), np.random.default_rng(1))
    >>> u.inertia_rel_error.shape
    (3,)
    """
    if not isinstance(rng, np.random.Generator):
        raise ValueError(f"rng must be a numpy.random.Generator, got {type(rng).__name__}")
    spec = case.uncertainty
    deg = math.pi / 180.0
    n_str = case.sensors.star_tracker_count
    inertia = rng.normal(0.0, spec.inertia_rel_sigma, 3)
    str_angles = rng.normal(0.0, spec.star_tracker_misalignment_deg * deg, n_str)
    str_axes = _random_axes(rng, n_str)
    rmu_angle = float(rng.normal(0.0, spec.rmu_misalignment_deg * deg))
    rmu_axis = _random_axes(rng, 1)[0]
    wheel_angles = rng.normal(0.0, spec.wheel_misalignment_deg * deg, case.wheels.count)
    wheel_axes = _normal_axes(rng, case.wheels.axes.T)
    thr_angles = rng.normal(0.0, spec.thruster_misalignment_deg * deg, case.thrusters.count)
    thr_axes = _normal_axes(rng, case.thrusters.force_directions)
    return Uncertainty(
        inertia_rel_error=inertia,
        star_tracker_angles_rad=str_angles,
        star_tracker_axes=str_axes,
        rmu_angle_rad=rmu_angle,
        rmu_axis=rmu_axis,
        wheel_angles_rad=wheel_angles,
        wheel_rotation_axes=wheel_axes,
        thruster_angles_rad=thr_angles,
        thruster_rotation_axes=thr_axes,
    )
