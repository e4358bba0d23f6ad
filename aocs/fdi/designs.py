"""The FDI designs the workbench can run: the thesis' one and the robust ones (issue 12).

A design is what the FDI system *is*, beside the study case it watches: which states its
filter estimates and how its test reads the residuals. ``aocs.simulate(..., fdi=name)``
selects one by name (:data:`FDI_DESIGNS`); ``fdi=True`` is the thesis' design and
``fdi=False`` runs no FDI system at all.

* ``"thesis"``: chapter 4 as printed: the 14-state hybrid EKF/MEKF (4.16) on the
  nominal model, the windowed GLR (4.36) against fixed thresholds (Table 5.2).
* ``"inertia"``: the *estimation* remedy. The filter also estimates the relative errors
  of the three diagonal inertias, ``J = J_0 + diag(θ ∘ diag J_0)``, as slowly varying
  states (17 states), which the slews make observable; the thesis' conclusions
  recommend this online inertia estimation. Their prior is the uncertainty table's
  (Table 5.3, ``case.uncertainty.inertia_rel_sigma``), the FDI system's only knowledge
  of the second campaign.
* ``"rate_unit"``: the estimation remedy for the rate unit: the filter also estimates the
  rate unit's small misalignment rotation ε (3 constant states), ``ω_m = ω + ε × ω``
  (3.15 to first order), observable whenever the body turns.
* ``"alignment"``: the estimation remedy for the thrusters: the filter also estimates
  each thruster's misalignment (3.8) as two small angles (24 constant states), whose
  torque error at the commanded openings enters the model (4.17).
* ``"thruster_noise"``, ``"baseline"``: the remedies that adapt the test (process noise
  of the thrusters' misalignment torque by the openings; a per-run baseline of the
  attitude residuals).
* ``"robust_thruster_noise"``: the previous best combination, which took the thrusters'
  misalignment torque as process noise; kept for the comparison.
* ``"robust"``: the best combination found (see ``environment-notes.md``): inertia,
  thruster- and rate-unit-misalignment states, the attitude baseline, the friction hold,
  and isolation that reads the momentum balance.

Examples
--------
>>> from aocs.fdi.designs import FDI_DESIGNS, fdi_design
>>> sorted(FDI_DESIGNS)  # doctest: +NORMALIZE_WHITESPACE
['alignment', 'baseline', 'inertia', 'rate_unit', 'robust', 'robust_thruster_noise', 'thesis',
 'thruster_noise']
>>> fdi_design(True).name, fdi_design(False)
('thesis', None)
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

from aocs._validate import Boolean, Options, check_parameters
from aocs.core.dimensions import N_THRUSTERS

__all__ = ["FdiDesign", "FDI_DESIGNS", "DEFAULT_DESIGN", "FDI_CHOICES", "fdi_design"]


@dataclass(frozen=True)
class FdiDesign:
    """One FDI design: its filter states and its test.

    Attributes
    ----------
    name : str
        Its name in :data:`FDI_DESIGNS`.
    description : str
        One line for tables and result folders.
    estimate_inertia : bool
        The filter estimates the relative errors θ of the diagonal inertias (3 more
        states after the thesis' 14).
    inertia_random_walk_per_sqrt_s : float
        1σ growth of θ per √s (a slow random walk: a constant parameter that the filter
        must not freeze at its first, slew-limited estimate).
    inertia_bound : float
        After every update θ̂ is projected onto ``[-inertia_bound, inertia_bound]``: an
        inertia that far off is not physical (Table 5.3 draws σ = 5 %), and an
        estimate beyond it means the filter is following a fault, not the inertia; the
        bound keeps Ĵ positive definite.
    estimate_rate_unit_alignment : bool
        The filter estimates the rate unit's misalignment rotation ε (3 more states after
        any inertia states), ``ω_m = ω + ε × ω`` to first order in ε (3.15); a constant,
        with the uncertainty table's prior (Table 5.3).
    thruster_error_correlation_s : float
        0 for none, else the filter's process noise of the body rate grows with the
        commanded openings by the torque error the thruster misalignments of Table 5.3
        can cause (:func:`aocs.fdi.estimator.thruster_error_psd`), a bias treated as
        white noise of this correlation time.
    baseline_time_constant_s : float
        0 for none, else the GLR of the residuals of ``baseline_groups`` is taken
        against a per-run baseline: their running mean, from the run's start (a plain
        mean while it holds fewer samples than this time, then exponentially forgetting
        with it), instead of the calibrated fault-free mean μ_i (4.36). A constant bias
        of the run (a tracker misalignment) goes into the baseline; a fault, which the
        10-s window sees within seconds, does not have the time to.
    baseline_groups : tuple of str
        Residual groups (:data:`aocs.fdi.isolation.RESIDUAL_GROUPS`) with the baseline.
    friction_hold_s : float
        0 for none, else a wheel's friction residual is not tested (its GLR reads 0)
        while the wheel's momentum is inside the sign-ambiguity band of (4.28),
        ``J_w |ω̂_w| < γ``, and for this long after: at a zero crossing the Coulomb
        friction changes sign faster than the estimate can follow, a transient of the
        known excitation that no fault-free nominal run shows.
    estimate_thruster_alignment : bool
        The filter estimates each thruster's misalignment (3.8) as two small angles about
        two fixed axes normal to its nominal direction (24 constant states after any
        inertia states), whose torque error ``F u r × (δ × f)`` enters (4.17) at the
        commanded openings.
    momentum_isolation : bool
        Isolation reads the momentum balances over the decision log's window
        (:func:`aocs.fdi.isolation.friction_shown`): when a wheel's own balance shows its
        friction off the model and the body's shows no external torque error, a
        thrusters' signature gives way to a later friction signature of that wheel
        (:func:`aocs.core.isolation.isolate_log`).
    calibrated_on_uncertain_runs : bool
        The design's thresholds (and μ_i, σ_i) are calibrated on fault-free runs with
        the second campaign's uncertainties drawn (3.1.5), not on nominal ones as the
        thesis' Table 5.2: a design meant to hold under the uncertainties is calibrated
        under them. Its one shipped calibration is then that one
        (:func:`aocs.fdi.calibration.calibration_file`), for both campaigns.
    """

    name: str
    description: str
    estimate_inertia: bool = False
    inertia_random_walk_per_sqrt_s: float = 0.0
    inertia_bound: float = 0.5
    estimate_rate_unit_alignment: bool = False
    thruster_error_correlation_s: float = 0.0
    baseline_time_constant_s: float = 0.0
    baseline_groups: tuple[str, ...] = ()
    friction_hold_s: float = 0.0
    estimate_thruster_alignment: bool = False
    momentum_isolation: bool = False
    calibrated_on_uncertain_runs: bool = False

    @property
    def n_states(self) -> int:
        """Number of filter states: 14 (4.16), then inertia, thruster and rate-unit sets."""
        return (
            14
            + 3 * self.estimate_inertia
            + 2 * N_THRUSTERS * self.estimate_thruster_alignment
            + 3 * self.estimate_rate_unit_alignment
        )

    @property
    def inertia_states(self) -> int:
        """Index of the first inertia state, or -1 for a design without them."""
        return 14 if self.estimate_inertia else -1

    @property
    def thruster_alignment_states(self) -> int:
        """Index of the first thruster misalignment state, or -1 for none."""
        if not self.estimate_thruster_alignment:
            return -1
        return 14 + 3 * self.estimate_inertia

    @property
    def rate_unit_states(self) -> int:
        """Index of the first rate-unit misalignment state, or -1 for none."""
        if not self.estimate_rate_unit_alignment:
            return -1
        return 14 + 3 * self.estimate_inertia + 2 * N_THRUSTERS * self.estimate_thruster_alignment


_INERTIA = dict(estimate_inertia=True, inertia_random_walk_per_sqrt_s=1.0e-5)
_THRUSTER = dict(thruster_error_correlation_s=10.0)
_BASELINE = dict(baseline_time_constant_s=1000.0, baseline_groups=("attitude",))
_RATE_UNIT = dict(estimate_rate_unit_alignment=True)
_ALIGNMENT = dict(estimate_thruster_alignment=True)

#: The designs by name.
FDI_DESIGNS: dict[str, FdiDesign] = {
    "thesis": FdiDesign("thesis", "thesis chapter 4: 14-state EKF/MEKF, GLR, fixed thresholds"),
    "inertia": FdiDesign("inertia", "thesis + inertia diagonal as filter states", **_INERTIA),
    "thruster_noise": FdiDesign(
        "thruster_noise",
        "thesis + rate process noise of the thruster misalignments, by the openings",
        **_THRUSTER,
    ),
    "baseline": FdiDesign(
        "baseline", "thesis + per-run baseline of the attitude residuals", **_BASELINE
    ),
    "rate_unit": FdiDesign(
        "rate_unit", "thesis + rate-unit misalignment as filter states", **_RATE_UNIT
    ),
    "alignment": FdiDesign(
        "alignment", "thesis + thruster misalignments as filter states", **_ALIGNMENT
    ),
    "robust_thruster_noise": FdiDesign(
        "robust_thruster_noise",
        "inertia and rate-unit states + thruster-misalignment process noise + attitude baseline",
        **_INERTIA,
        **_RATE_UNIT,
        **_THRUSTER,
        **_BASELINE,
        friction_hold_s=30.0,
    ),
    "robust": FdiDesign(
        "robust",
        "inertia, thruster- and rate-unit-misalignment states + attitude baseline"
        " + momentum-balance isolation",
        **_INERTIA,
        **_ALIGNMENT,
        **_RATE_UNIT,
        **_BASELINE,
        friction_hold_s=30.0,
        momentum_isolation=True,
        calibrated_on_uncertain_runs=True,
    ),
}

#: The design ``fdi=True`` means, and every function's default.
DEFAULT_DESIGN = "thesis"

#: What an ``fdi`` argument may be: a switch or a design name.
FDI_CHOICES = [Boolean(), Options(tuple(FDI_DESIGNS))]


def fdi_design(fdi: Any) -> FdiDesign | None:
    """The design an ``fdi`` argument names, checked.

    Parameters
    ----------
    fdi : bool or str
        ``True`` (the thesis' design), ``False`` (no FDI system) or a name of
        :data:`FDI_DESIGNS`.

    Returns
    -------
    FdiDesign or None
        None for ``False``.

    Raises
    ------
    ValueError
        For anything else, naming the allowed values.
    """
    value = check_parameters({"fdi": fdi}, {"fdi": FDI_CHOICES})["fdi"]
    if value is False:
        return None
    return FDI_DESIGNS[DEFAULT_DESIGN if value is True else value]
