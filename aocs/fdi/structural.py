"""Structural analysis of the study case's model (chapter 3) beside Table 4.1's signatures.

The thesis' model equations (3.7)-(3.23) are written as a *structural* model: for each
equation only which unknown variables, known variables (measurements and commands) and
fault variables it contains, not how. The PyPI package ``faultdiagnosistoolbox``
(Frisk, Krysander et al., Linköping University) analyses such a model by graph
algorithms on its bipartite incidence graph:

* the Dulmage-Mendelsohn decomposition (:func:`dulmage_mendelsohn`) splits the model
  into its under-, just- and over-determined parts; only the over-determined part M+
  holds redundancy, i.e. residuals;
* a fault is *structurally detectable* (:func:`detectability`) when its equation lies in
  M+, and fault f_i is *structurally isolable* from fault f_j
  (:func:`isolability_matrix`) when f_i's equation still lies in M+ of the model with
  f_j's equation removed: some residual then reacts to f_i and not to f_j;
* the minimal structurally overdetermined sets (MSOs) and minimal test equation
  supports (MTESs) are the smallest equation sets a residual can be built from
  (:func:`minimal_residual_sets`), and :func:`fault_signatures` is their fault
  signature matrix.

Structural results are *generic*: they hold for almost all parameter values and
assume every equation can be solved for any of its variables. A structurally isolable
pair may still be analytically inseparable for the particular numbers, and the
analysis knows nothing of noise, thresholds or of how often a thruster opens.

**The model** (:func:`study_case_equations`), per body axis k = x, y, z and per wheel
i = 1..4, with the nominal geometry of the study case (misalignments, noises and the
disturbance are not part of the FDI model; T_D is a known constant):

=================  ========================================================  ==========
equations          content                                                   thesis
=================  ========================================================  ==========
``dyn_k``          J dω/dt = T_thr + T_D − T_rw − ω × (J ω + h)              (3.17)
``h_k``            h = Σ_i m_i J_w ω_w,i                                     (3.18)
``kin_k``          attitude kinematics, in the Euler angles A of (4.33)      (3.19)
``T_rw_k``         T_rw = Σ_i m_i c_i                                        (3.13)
``T_thr_k``        T_thr = Σ_i (r_i × f_i) F_i                               (3.7, 3.9)
``thr<i>``         F_i = F_max,i u_i (+ fault)                               (3.8, 3.21)
``wheel<i>_*``     c_i = u_i + T_f,i; T_f,i = friction(ω_w,i) (+ fault);     (3.10-3.12,
                   dω_w,i/dt = c_i / J_w                                      3.23)
``str<s>_k``       star tracker s measures A                                 (3.14)
``rmu_k``          the rate unit measures ω                                  (3.15)
``tacho<i>``       tachometer i measures ω_w,i (+ fault)                     (3.16, 3.22)
``diff_*``         the differential constraints dx = d/dt x                  --
=================  ========================================================  ==========

Faults are one additive fault variable per faulty component, named as the isolation
labels of :mod:`aocs.fdi.isolation`: ``rw<i>_tachometer`` on the tachometer equation,
``rw<i>_friction`` on the friction equation (the increased friction (3.23); on the
torque equation (3.10) instead it gives the same structure), and for the thrusters,
``thrusters="single"``: ``thruster1`` .. ``thruster12``, each on its delivered force
(leakage, stuck open or closed change F_i = F_max,i u_i); ``thrusters="grouped"``: one
fault ``thrusters`` on an RCS effectiveness ε shared by every thruster, F_i = ε F_max,i
u_i, the structure of the loss of effectiveness of (3.21) (φ_i ≡ m) and the one RCS
column of Table 4.1.

The differential constraints are the toolbox's ``DiffConstraint``: each derivative
is its own unknown (``dw_x``, ``dA_x``, ``dw_w_1``), tied to its variable. Every
analysis takes the toolbox's ``causality``: ``"mixed"`` (the default: a residual may
integrate or differentiate), ``"int"`` (integration only: a derivative may not be
computed from its variable) or ``"der"`` (differentiation only: no state may be
integrated from its derivative).

**What it finds** (the tests check each against a derivation by hand): every fault is
structurally detectable under each causality; with mixed or derivative causality every
equipment fault of Table 4.1 is isolable from every other, and each thruster from each
other (:func:`single_thruster_isolability`); with integral causality a tachometer fault
and the thrusters are not isolable from a friction fault of a wheel, nor one thruster
from another, since without the friction model the wheel torque comes only from
differentiating the tachometer. Table 4.1 read the same way leaves a friction fault not
isolable from the same wheel's tachometer fault (:func:`compare_with_table_4_1`): the
model has a residual the thesis' filter does not build, the wheel simulated from its
command through the friction model against the body's rate.

Examples
--------
>>> from aocs.fdi import structural
>>> model = structural.structural_model()
>>> model.ne(), model.nx(), model.Redundancy()  # 13 = 6 + 3 + 4 sensor equations
(63, 50, 13)
>>> bool(structural.detectability(model)["detectable"].all())
True
"""

from __future__ import annotations

import functools
from collections.abc import Iterable, Sequence
from dataclasses import dataclass
from types import ModuleType
from typing import TYPE_CHECKING

import numpy as np
import pandas as pd

from aocs._validate import Boolean, InstanceOf, Integer, Options, check_parameters
from aocs.fdi.isolation import LABELS, signature_matrix
from aocs.model.case import StudyCase, load_case

if TYPE_CHECKING:
    import faultdiagnosistoolbox as fdt


@functools.cache
def _toolbox() -> ModuleType:
    # imported when an analysis runs: it takes seconds (scikit-learn, sympy), and
    # aocs.plotting, the figures and the command line import this module
    import faultdiagnosistoolbox

    return faultdiagnosistoolbox


__all__ = [
    "THRUSTER_MODES",
    "CAUSALITIES",
    "RESIDUAL_SET_KINDS",
    "MSO_MAX_REDUNDANCY",
    "EQUIPMENT",
    "Equation",
    "DulmageMendelsohn",
    "IsolabilityComparison",
    "wheel_equations",
    "study_case_equations",
    "diagnosis_model",
    "structural_model",
    "equations_table",
    "detectability",
    "isolability_matrix",
    "minimal_residual_sets",
    "fault_signatures",
    "dulmage_mendelsohn",
    "equipment_isolability",
    "single_thruster_isolability",
    "table_4_1_isolability",
    "compare_with_table_4_1",
]

#: How the thruster faults enter the model: one RCS fault, or one fault per thruster.
THRUSTER_MODES = ("grouped", "single")

#: The toolbox's causality assumptions for the differential constraints.
CAUSALITIES = ("mixed", "int", "der")

#: The minimal equation sets the toolbox finds: MSO sets or MTES sets.
RESIDUAL_SET_KINDS = ("mso", "mtes")

#: The highest model redundancy :func:`minimal_residual_sets` enumerates MSO sets for.
#: The study case without its star trackers (redundancy 7) has about 30 000 MSO sets
#: (under 2 s, under 0.5 GB); with them (redundancy 13) the enumeration had not ended
#: after 12 minutes and 7 GB of memory.
MSO_MAX_REDUNDANCY = 8

#: The equipment-level faults of Table 4.1, in its column order.
EQUIPMENT = LABELS[:-1]

_AXES = "xyz"
# a geometry entry this much smaller than the largest of its matrix counts as zero
_ZERO = 1e-9


@dataclass(frozen=True)
class Equation:
    """One equation of a structural model: the variables it holds, not how.

    Parameters
    ----------
    name : str
        Equation name, unique in the model (``"dyn_x"``, ``"tacho1"``).
    unknowns : tuple of str
        Unknown variables of the equation.
    known : tuple of str, optional
        Known variables: measurements and commands.
    faults : tuple of str, optional
        Fault variables; each fault of a model lies in exactly one equation.
    thesis : str, optional
        The thesis equation it encodes, e.g. ``"(3.17)"``.
    text : str, optional
        The equation in words or symbols, for the tables.
    derivative : tuple of (str, str), optional
        For a differential constraint, ``(dx, x)``: ``dx = d/dt x``; ``unknowns`` is then
        ``(dx, x)`` too.
    """

    name: str
    unknowns: tuple[str, ...]
    known: tuple[str, ...] = ()
    faults: tuple[str, ...] = ()
    thesis: str = ""
    text: str = ""
    derivative: tuple[str, str] | None = None

    @classmethod
    def diff(cls, dx: str, x: str) -> Equation:
        """The differential constraint ``dx = d/dt x``.

        Parameters
        ----------
        dx, x : str
            The derivative variable and its variable, both unknown.

        Returns
        -------
        Equation
            Named ``diff_<x>``.
        """
        return cls(f"diff_{x}", (dx, x), text=f"{dx} = d/dt {x}", derivative=(dx, x))


@dataclass(frozen=True)
class DulmageMendelsohn:
    """The Dulmage-Mendelsohn decomposition of a model's unknown-variable structure.

    Attributes
    ----------
    underdetermined : tuple of (tuple of str, tuple of str)
        (equations, unknowns) of M−, more unknowns than equations; empty for an
        observable model.
    just_determined : tuple of (tuple of str, tuple of str)
        The Hall components of M0, each (equations, unknowns), in the toolbox's order
        (each can be solved once the components before it are).
    overdetermined : tuple of (tuple of str, tuple of str)
        (equations, unknowns) of M+, the part with redundancy: every residual is built
        from its equations.
    raw : faultdiagnosistoolbox.dmperm.DMResult
        The toolbox's result (``Mm``, ``M0``, ``Mp`` with equation and variable
        indices, the permutations ``rowp``, ``colp``).
    """

    underdetermined: tuple[tuple[str, ...], tuple[str, ...]]
    just_determined: tuple[tuple[tuple[str, ...], tuple[str, ...]], ...]
    overdetermined: tuple[tuple[str, ...], tuple[str, ...]]
    raw: object


@dataclass(frozen=True)
class IsolabilityComparison:
    """The structural isolability of the equipment beside what Table 4.1 allows.

    Both matrices are fault × fault over :data:`EQUIPMENT`, True where the row fault is
    isolable from the column fault, with the same convention (see
    :func:`isolability_matrix`).

    Attributes
    ----------
    structural : pandas.DataFrame
        :func:`equipment_isolability` of the structural model.
    table_4_1 : pandas.DataFrame
        :func:`table_4_1_isolability`.
    thrusters, causality : str
        The options the structural matrix was computed with.
    exoneration : bool
        The Table 4.1 convention used (see :func:`table_4_1_isolability`).
    """

    structural: pd.DataFrame
    table_4_1: pd.DataFrame
    thrusters: str
    causality: str
    exoneration: bool

    @property
    def differences(self) -> pd.DataFrame:
        """The pairs where the two matrices disagree.

        Returns
        -------
        pandas.DataFrame
            Columns ``fault``, ``from_fault``, ``structural``, ``table_4_1``: one row per
            (row fault, column fault) pair isolable in one matrix and not in the other.
        """
        s, t = self.structural, self.table_4_1
        rows = [
            (a, b, bool(s.loc[a, b]), bool(t.loc[a, b]))
            for a in s.index
            for b in s.columns
            if bool(s.loc[a, b]) != bool(t.loc[a, b])
        ]
        return pd.DataFrame(rows, columns=["fault", "from_fault", "structural", "table_4_1"])


# ------------------------------------------------------------------------- the equations


def _nonzero(matrix: np.ndarray) -> np.ndarray:
    """Incidence of a geometry matrix: entries not negligible against its largest."""
    m = np.abs(np.asarray(matrix, dtype=float))
    return m > _ZERO * max(float(m.max()), np.finfo(float).tiny)


def _check_case(case: StudyCase | None) -> StudyCase:
    c = check_parameters(
        {"case": case}, {"case": [None, InstanceOf(StudyCase, "an aocs.StudyCase")]}
    )["case"]
    return load_case() if c is None else c


def wheel_equations(wheel: int) -> list[Equation]:
    """The equations of one reaction wheel with its tachometer (3.10)-(3.12), (3.16).

    Parameters
    ----------
    wheel : int
        Wheel number, 1..4.

    Returns
    -------
    list of Equation
        ``wheel<i>_torque``: c_i = u_i + T_f,i (3.10), the command u_i known (it already
        holds the friction compensation, 4.1.7); ``wheel<i>_friction``: T_f,i =
        −ζ_c tanh ω_w,i − ζ_v sign(ω_w,i)|ω_w,i|^p (3.11) with the fault
        ``rw<i>_friction`` (3.23); ``wheel<i>_dyn``: ω̇_w,i = c_i / J_w (3.12);
        ``diff_w_w_<i>``; ``tacho<i>``: the tachometer measures ω_w,i (3.16) with the fault
        ``rw<i>_tachometer`` (3.22). Unknowns ``c_<i>``, ``T_f_<i>``, ``w_w_<i>``,
        ``dw_w_<i>``; known ``u_rw_<i>``, ``y_tacho_<i>``.
    """
    i = check_parameters({"wheel": wheel}, {"wheel": Integer(1, 4)})["wheel"]
    c, tf, w, dw = f"c_{i}", f"T_f_{i}", f"w_w_{i}", f"dw_w_{i}"
    return [
        Equation(f"wheel{i}_torque", (c, tf), (f"u_rw_{i}",), (), "(3.10)", f"{c} = u + {tf}"),
        Equation(
            f"wheel{i}_friction",
            (tf, w),
            (),
            (f"rw{i}_friction",),
            "(3.11), (3.23)",
            f"{tf} = friction({w}) + fault",
        ),
        Equation(f"wheel{i}_dyn", (dw, c), (), (), "(3.12)", f"{dw} = {c} / J_w"),
        Equation.diff(dw, w),
        Equation(
            f"tacho{i}",
            (w,),
            (f"y_tacho_{i}",),
            (f"rw{i}_tachometer",),
            "(3.16), (3.22)",
            f"y = {w} + fault",
        ),
    ]


def _options(value: object, name: str, allowed: Sequence[str]) -> str:
    return check_parameters({name: value}, {name: Options(tuple(allowed))})[name]


def study_case_equations(
    thrusters: str = "grouped", case: StudyCase | None = None, star_trackers: bool = True
) -> list[Equation]:
    """The study case's model equations (3.7)-(3.23) as structural equations.

    Which variable enters which component equation follows the nominal geometry of
    ``case``: a wheel enters the torque and momentum rows of the axes its spin axis has a
    component on (3.13), (3.18); a thruster the torque rows of its torque arm r_i × f_i
    (3.7) (every thruster of the study case has all three); the rows of J ω̇ the
    derivatives J couples (3.17).

    Parameters
    ----------
    thrusters : {"grouped", "single"}, default "grouped"
        ``"grouped"``: one fault ``thrusters`` on a common RCS effectiveness ε, F_i = ε
        F_max,i u_i (3.21 with φ_i ≡ m); ``"single"``: one additive fault
        ``thruster<i>`` per thruster on its delivered force F_i (3.8), (3.21).
    case : StudyCase, optional
        The study case whose geometry gives the incidence; the shipped one by default.
    star_trackers : bool, default True
        Include the attitude: the kinematics (3.19), its differential constraints and
        the two star trackers (3.14). They add only fault-free redundancy (tracker 1
        against tracker 2, the trackers against the rate unit), so leaving them out
        changes no detectability or isolability but makes the MSO sets few enough to
        enumerate (:func:`minimal_residual_sets`).

    Returns
    -------
    list of Equation
        62 equations (63 grouped; 12 fewer without the star trackers): per axis the
        rigid body (3.17), its differential constraint, the wheels' momentum (3.18) and
        torque (3.13), the thrusters' torque (3.9), the kinematics (3.19) and its
        differential constraint, the rate unit (3.15) and the two star trackers (3.14);
        per thruster its force (3.8); per wheel :func:`wheel_equations`.

    Raises
    ------
    ValueError
        For a ``thrusters`` value not in :data:`THRUSTER_MODES`.

    Notes
    -----
    The attitude is the Euler angles A of the residuals (4.33), intrinsic X-Y-Z, rather
    than the quaternion of (3.19): the same three degrees of freedom without the norm
    constraint, which would add a fault-free redundancy. Their kinematics
    ``Ȧ = E(A)⁻¹ ω`` holds φ̇ = (cos ψ ω_x − sin ψ ω_y) / cos θ, θ̇ = sin ψ ω_x + cos ψ ω_y,
    ψ̇ = ω_z − sin θ φ̇, which gives the incidence. The star trackers measure A directly
    (the nominal model has no misalignment).
    """
    mode = _options(thrusters, "thrusters", THRUSTER_MODES)
    attitude = check_parameters({"star_trackers": star_trackers}, {"star_trackers": Boolean()})[
        "star_trackers"
    ]
    c = _check_case(case)
    J = _nonzero(c.spacecraft.inertia_kg_m2)
    M = _nonzero(c.wheels.axes)  # (3, 4)
    B = _nonzero(c.thrusters.torque_directions).T  # (3, n_thr)
    n_thr = c.thrusters.count
    n_rw = c.wheels.count
    if n_rw != 4:  # the isolation labels and wheel_equations are for four wheels
        raise ValueError(f"the structural model is written for 4 wheels, got {n_rw}")
    w = [f"w_{a}" for a in _AXES]
    eqs: list[Equation] = []
    for k, a in enumerate(_AXES):
        k1, k2 = (k + 1) % 3, (k + 2) % 3
        # (ω × L)_k = ω_k1 L_k2 − ω_k2 L_k1, L = J ω + h
        rates = {w[k1], w[k2]} | {w[j] for j in range(3) if J[k1, j] or J[k2, j]}
        eqs.append(
            Equation(
                f"dyn_{a}",
                (
                    *(f"dw_{_AXES[j]}" for j in range(3) if J[k, j]),
                    f"T_thr_{a}",
                    f"T_rw_{a}",
                    *sorted(rates),
                    f"h_{_AXES[k1]}",
                    f"h_{_AXES[k2]}",
                ),
                (),
                (),
                "(3.17)",
                f"(J dw)_{a} = T_thr_{a} + T_D,{a} - T_rw_{a} - (w x (J w + h))_{a}",
            )
        )
        eqs.append(Equation.diff(f"dw_{a}", f"w_{a}"))
        eqs.append(
            Equation(
                f"h_{a}",
                (f"h_{a}", *(f"w_w_{i + 1}" for i in range(n_rw) if M[k, i])),
                (),
                (),
                "(3.18)",
                f"h_{a} = sum_i m_i,{a} J_w w_w,i",
            )
        )
        eqs.append(
            Equation(
                f"T_rw_{a}",
                (f"T_rw_{a}", *(f"c_{i + 1}" for i in range(n_rw) if M[k, i])),
                (),
                (),
                "(3.13)",
                f"T_rw_{a} = sum_i m_i,{a} c_i",
            )
        )
        eqs.append(
            Equation(
                f"T_thr_{a}",
                (f"T_thr_{a}", *(f"F_{i + 1}" for i in range(n_thr) if B[k, i])),
                (),
                (),
                "(3.7), (3.9)",
                f"T_thr_{a} = sum_i (r_i x f_i)_{a} F_i",
            )
        )
    # Euler-angle kinematics (3.19) in the angles of (4.33): see Notes
    kin = {
        "x": ("A_y", "A_z", "w_x", "w_y"),
        "y": ("A_z", "w_x", "w_y"),
        "z": ("A_y", "A_z", "w_x", "w_y", "w_z"),
    }
    for a in _AXES if attitude else ():
        eqs.append(
            Equation(
                f"kin_{a}", (f"dA_{a}", *kin[a]), (), (), "(3.19)", f"dA_{a} = (E(A)^-1 w)_{a}"
            )
        )
        eqs.append(Equation.diff(f"dA_{a}", f"A_{a}"))
    for a in _AXES:
        eqs.append(Equation(f"rmu_{a}", (f"w_{a}",), (f"y_rmu_{a}",), (), "(3.15)", "y = w"))
    for s in (1, 2) if attitude else ():
        for a in _AXES:
            eqs.append(
                Equation(f"str{s}_{a}", (f"A_{a}",), (f"y_str{s}_{a}",), (), "(3.14)", "y = A")
            )
    for i in range(1, n_thr + 1):
        if mode == "single":
            eqs.append(
                Equation(
                    f"thr{i}",
                    (f"F_{i}",),
                    (f"u_thr_{i}",),
                    (f"thruster{i}",),
                    "(3.8), (3.21)",
                    f"F_{i} = F_max,{i} u_{i} + fault",
                )
            )
        else:
            eqs.append(
                Equation(
                    f"thr{i}",
                    (f"F_{i}", "eps_rcs"),
                    (f"u_thr_{i}",),
                    (),
                    "(3.8), (3.21)",
                    f"F_{i} = eps_rcs F_max,{i} u_{i}",
                )
            )
    if mode == "grouped":
        eqs.append(
            Equation("rcs", ("eps_rcs",), (), ("thrusters",), "(3.21)", "eps_rcs = 1 - fault")
        )
    for i in range(1, n_rw + 1):
        eqs.extend(wheel_equations(i))
    return eqs


def diagnosis_model(equations: Iterable[Equation], name: str = "") -> fdt.DiagnosisModel:
    """Assemble a toolbox ``DiagnosisModel`` (type ``VarStruc``) from structural equations.

    Parameters
    ----------
    equations : iterable of Equation
        The model's equations; names unique, no variable both unknown and known, each
        fault in exactly one equation (the toolbox's detectability reads one equation per
        fault).
    name : str, optional
        The model's name, shown in the toolbox's plots.

    Returns
    -------
    faultdiagnosistoolbox.DiagnosisModel
        Unknowns ``x``, faults ``f`` and known variables ``z`` in order of first
        appearance; the equation names of ``equations`` as its ``e``. The differential
        constraints are the toolbox's ``DiffConstraint`` (incidence 3 for the derivative,
        2 for its variable).

    Raises
    ------
    ValueError
        For duplicate equation names, a variable both unknown and known or fault, or a
        fault in more than one equation.
    """
    eqs = [
        check_parameters({"equation": e}, {"equation": InstanceOf(Equation)})["equation"]
        for e in equations
    ]
    names = [e.name for e in eqs]
    if not eqs or len(set(names)) != len(names):
        raise ValueError("equations must be a non-empty collection with unique names")
    x = list(dict.fromkeys(v for e in eqs for v in e.unknowns))
    z = list(dict.fromkeys(v for e in eqs for v in e.known))
    f = list(dict.fromkeys(v for e in eqs for v in e.faults))
    if set(x) & set(z) or set(x) & set(f) or set(z) & set(f):
        raise ValueError("a variable is declared in more than one of unknown, known, fault")
    for fault in f:
        holders = [e.name for e in eqs if fault in e.faults]
        if len(holders) != 1:
            raise ValueError(f"fault {fault} must lie in exactly one equation, got {holders}")
    rels = [
        _toolbox().DiffConstraint(*e.derivative)
        if e.derivative is not None
        else [*e.unknowns, *e.known, *e.faults]
        for e in eqs
    ]
    definition = {"type": "VarStruc", "x": x, "f": f, "z": z, "rels": rels}
    model = _toolbox().DiagnosisModel(definition, name)
    # the toolbox numbers its equations e1, e2, ...; ours carry names (used in its plots)
    model.e = names
    return model


def structural_model(
    thrusters: str = "grouped", case: StudyCase | None = None, star_trackers: bool = True
) -> fdt.DiagnosisModel:
    """The structural model of the study case, (3.7)-(3.23), as a toolbox ``DiagnosisModel``.

    Parameters
    ----------
    thrusters : {"grouped", "single"}, default "grouped"
        One RCS fault or one fault per thruster (:func:`study_case_equations`).
    case : StudyCase, optional
        The study case whose geometry gives the incidence; the shipped one by default.
    star_trackers : bool, default True
        Include the attitude kinematics and the star trackers
        (:func:`study_case_equations`).

    Returns
    -------
    faultdiagnosistoolbox.DiagnosisModel
        :func:`diagnosis_model` of :func:`study_case_equations`: 49 unknowns (50
        grouped), 62 equations (63 grouped) of which 10 differential constraints,
        redundancy 13, the number of sensor equations (6 star-tracker, 3 rate-unit, 4
        tachometer) since the model without them is just determined; without the star
        trackers 6 unknowns and 12 equations fewer, redundancy 7.

    Raises
    ------
    ValueError
        For a ``thrusters`` value not in :data:`THRUSTER_MODES` or a ``star_trackers``
        that is not a bool.
    """
    eqs = study_case_equations(thrusters, case, star_trackers)
    suffix = "" if star_trackers else ", no star trackers"
    return diagnosis_model(eqs, name=f"study case ({thrusters} thrusters{suffix})")


def equations_table(equations: Iterable[Equation]) -> pd.DataFrame:
    """The structural equations as a table.

    Parameters
    ----------
    equations : iterable of Equation
        E.g. :func:`study_case_equations`.

    Returns
    -------
    pandas.DataFrame
        Index the equation names; columns ``thesis``, ``equation``, ``unknowns``,
        ``known``, ``faults`` (comma-separated names).
    """
    rows = {
        e.name: {
            "thesis": e.thesis,
            "equation": e.text,
            "unknowns": ", ".join(e.unknowns),
            "known": ", ".join(e.known),
            "faults": ", ".join(e.faults),
        }
        for e in equations
    }
    return pd.DataFrame.from_dict(rows, orient="index")


# -------------------------------------------------------------------------- the analyses


def _check_model(model: object, causality: str = "mixed") -> tuple[fdt.DiagnosisModel, str]:
    c = check_parameters(
        {"model": model, "causality": causality},
        {
            "model": InstanceOf(
                _toolbox().DiagnosisModel, "a faultdiagnosistoolbox.DiagnosisModel"
            ),
            "causality": Options(CAUSALITIES),
        },
    )
    return c["model"], c["causality"]


def detectability(model: fdt.DiagnosisModel, causality: str = "mixed") -> pd.DataFrame:
    """Structural detectability of each fault (toolbox ``DetectabilityAnalysis``).

    A fault is structurally detectable when its equation lies in the overdetermined part
    M+ of the model (under ``causality``): some residual then reacts to it.

    Parameters
    ----------
    model : faultdiagnosistoolbox.DiagnosisModel
        E.g. :func:`structural_model`.
    causality : {"mixed", "int", "der"}, default "mixed"
        The toolbox's causality assumption for the differential constraints.

    Returns
    -------
    pandas.DataFrame
        Index the model's faults; columns ``detectable`` (bool) and ``equation`` (the
        equation the fault lies in).

    Raises
    ------
    ValueError
        For a ``model`` that is not a ``DiagnosisModel`` or an unknown ``causality``.
    """
    m, causality = _check_model(model, causality)
    found, _ = m.DetectabilityAnalysis(causality=causality)
    eq_of = {f: m.e[int(np.flatnonzero(m.F[:, j])[0])] for j, f in enumerate(m.f)}
    return pd.DataFrame(
        {"detectable": [f in found for f in m.f], "equation": [eq_of[f] for f in m.f]},
        index=pd.Index(list(m.f), name="fault"),
    )


def isolability_matrix(model: fdt.DiagnosisModel, causality: str = "mixed") -> pd.DataFrame:
    """Structural single-fault isolability, fault × fault (toolbox ``IsolabilityAnalysis``).

    Convention: entry (f_i, f_j) is **True when fault f_i (the row) is isolable from
    fault f_j (the column)**: with f_j's equation removed, f_i's equation is still in
    the overdetermined part, so a residual insensitive to f_j reacts to f_i and, when it
    fires, rules f_j out. The diagonal is False. Isolability need not be symmetric.

    The toolbox returns the complement, ``im[i, j] = 1`` when f_i is *not* isolable from
    f_j (its docstring states the opposite; its code and its ``TestSelection`` use this
    meaning), and this function returns ``im == 0``.

    Parameters
    ----------
    model : faultdiagnosistoolbox.DiagnosisModel
        E.g. :func:`structural_model`.
    causality : {"mixed", "int", "der"}, default "mixed"
        The toolbox's causality assumption for the differential constraints.

    Returns
    -------
    pandas.DataFrame
        Boolean, index and columns the model's faults.

    Raises
    ------
    ValueError
        For a ``model`` that is not a ``DiagnosisModel`` or an unknown ``causality``.
    """
    m, causality = _check_model(model, causality)
    im = np.asarray(m.IsolabilityAnalysis(causality=causality))
    faults = pd.Index(list(m.f), name="fault")
    return pd.DataFrame(im == 0, index=faults, columns=pd.Index(list(m.f), name="from_fault"))


def minimal_residual_sets(
    model: fdt.DiagnosisModel, kind: str = "mso", max_redundancy: int = MSO_MAX_REDUNDANCY
) -> list[tuple[str, ...]]:
    """The minimal equation sets residuals can be built from: MSO or MTES sets.

    Parameters
    ----------
    model : faultdiagnosistoolbox.DiagnosisModel
        E.g. :func:`structural_model`.
    kind : {"mso", "mtes"}, default "mso"
        ``"mso"``: the minimal structurally overdetermined sets (redundancy 1; Krysander,
        Åslund and Nyberg 2008), every residual candidate; ``"mtes"``: the minimal test
        equation supports (Krysander, Åslund and Frisk 2010), the smallest sets for
        each distinct fault signature, fewer and possibly of higher redundancy. An MTES
        keeps the fault-free redundant equations (star trackers, rate unit) of M+.
    max_redundancy : int, default :data:`MSO_MAX_REDUNDANCY`
        For ``"mso"``, refuse a model of higher redundancy: the number of MSO sets grows
        combinatorially with it (see :data:`MSO_MAX_REDUNDANCY`).

    Returns
    -------
    list of tuple of str
        Each set as the sorted names of its equations, the toolbox's order of the sets.

    Raises
    ------
    ValueError
        For a ``model`` that is not a ``DiagnosisModel``, an unknown ``kind``, or MSO sets
        asked of a model whose redundancy exceeds ``max_redundancy``.
    """
    m, _ = _check_model(model)
    kind = _options(kind, "kind", RESIDUAL_SET_KINDS)
    limit = check_parameters({"max_redundancy": max_redundancy}, {"max_redundancy": Integer(0)})[
        "max_redundancy"
    ]
    if kind == "mso" and m.Redundancy() > limit:
        raise ValueError(
            f"the model has redundancy {m.Redundancy()} > max_redundancy={limit}: its MSO "
            "sets are too many to enumerate (the full study case, redundancy 13, outgrew 7 "
            "GB); use kind='mtes', or structural_model(star_trackers=False) "
            "(redundancy 7, about 30 000 MSO sets)"
        )
    sets = m.MSO() if kind == "mso" else m.MTES()
    return [tuple(sorted(m.e[int(i)] for i in s)) for s in sets]


def fault_signatures(model: fdt.DiagnosisModel, sets: Sequence[Sequence[str]]) -> pd.DataFrame:
    """Fault signature matrix of a list of equation sets (toolbox ``FSM``).

    Parameters
    ----------
    model : faultdiagnosistoolbox.DiagnosisModel
        The model the sets are of.
    sets : sequence of sequence of str
        Equation sets by name, e.g. :func:`minimal_residual_sets`.

    Returns
    -------
    pandas.DataFrame
        0/1, one row per set (``set1``, ``set2``, ...), one column per fault: 1 when a
        residual from the set is sensitive to the fault (the set holds its equation).

    Raises
    ------
    ValueError
        For an equation name not in the model.
    """
    m, _ = _check_model(model)
    index = {e: k for k, e in enumerate(m.e)}
    rows = []
    for s in sets:
        unknown = [e for e in s if e not in index]
        if unknown:
            raise ValueError(f"equations not in the model: {', '.join(map(str, unknown))}")
        rows.append(np.array([index[e] for e in s], dtype=np.int64))
    fsm = np.asarray(m.FSM(rows), dtype=int).reshape(len(rows), m.nf())
    return pd.DataFrame(fsm, index=[f"set{k + 1}" for k in range(len(rows))], columns=list(m.f))


def dulmage_mendelsohn(model: fdt.DiagnosisModel) -> DulmageMendelsohn:
    """The Dulmage-Mendelsohn decomposition of the model (toolbox ``GetDMParts``).

    Computed on the unknown-variable incidence matrix ``model.X``, the differential
    constraints taken as plain equations in the derivative and its variable.

    Parameters
    ----------
    model : faultdiagnosistoolbox.DiagnosisModel
        E.g. :func:`structural_model`.

    Returns
    -------
    DulmageMendelsohn
        The under-, just- and over-determined parts by equation and variable name, and
        the toolbox's ``DMResult``.
    """
    m, _ = _check_model(model)
    dm = m.GetDMParts()

    def named(rows, cols) -> tuple[tuple[str, ...], tuple[str, ...]]:
        return (
            tuple(m.e[int(r)] for r in rows),
            tuple(m.x[int(c)] for c in cols),
        )

    return DulmageMendelsohn(
        underdetermined=named(dm.Mm.row, dm.Mm.col),
        just_determined=tuple(named(b.row, b.col) for b in dm.M0),
        overdetermined=named(dm.Mp.row, dm.Mp.col),
        raw=dm,
    )


# --------------------------------------------------- the equipment level and Table 4.1


def equipment_isolability(
    thrusters: str = "grouped", causality: str = "mixed", case: StudyCase | None = None
) -> pd.DataFrame:
    """Structural isolability of the equipment-level faults of Table 4.1.

    Parameters
    ----------
    thrusters : {"grouped", "single"}, default "grouped"
        ``"grouped"``: the model's one RCS fault; ``"single"``: the twelve thruster
        faults taken together: the RCS is isolable from a fault when *every* thruster's
        fault is, and a fault from the RCS when it is isolable from every thruster's
        (a single fault in any one thruster).
    causality : {"mixed", "int", "der"}, default "mixed"
        The toolbox's causality assumption for the differential constraints.
    case : StudyCase, optional
        The study case whose geometry gives the incidence; the shipped one by default.

    Returns
    -------
    pandas.DataFrame
        Boolean, index and columns :data:`EQUIPMENT`, True where the row fault is
        isolable from the column fault (:func:`isolability_matrix`); diagonal False.
    """
    mode = _options(thrusters, "thrusters", THRUSTER_MODES)
    causality = _options(causality, "causality", CAUSALITIES)
    im = isolability_matrix(structural_model(mode, case), causality)
    members = {label: [label] for label in EQUIPMENT}
    if mode == "single":
        members["thrusters"] = [f for f in im.index if f.startswith("thruster")]
    out = pd.DataFrame(False, index=list(EQUIPMENT), columns=list(EQUIPMENT))
    for a in EQUIPMENT:
        for b in EQUIPMENT:
            if a != b:
                out.loc[a, b] = bool(im.loc[members[a], members[b]].to_numpy().all())
    out.index.name, out.columns.name = "fault", "from_fault"
    return out


def single_thruster_isolability(
    causality: str = "mixed", case: StudyCase | None = None
) -> pd.DataFrame:
    """Structural isolability of single-thruster faults from each other.

    Parameters
    ----------
    causality : {"mixed", "int", "der"}, default "mixed"
        The toolbox's causality assumption for the differential constraints.
    case : StudyCase, optional
        The study case whose geometry gives the incidence; the shipped one by default.

    Returns
    -------
    pandas.DataFrame
        Boolean, 12 × 12 over ``thruster1`` .. ``thruster12``, True where the row
        thruster's fault is isolable from the column thruster's
        (:func:`isolability_matrix` of ``structural_model("single")``).

    Notes
    -----
    With thruster j's force equation removed, F_j is one unknown in the three torque
    rows (3.9), which the rigid body (3.17) with the rate unit fixes: two redundant
    relations remain, holding every other thruster's force, so each thruster is
    structurally isolable from each other. Analytically this needs the torque arms
    r_i × f_i pairwise non-parallel, which they are in the study case, and a thruster
    shows only while it is commanded; Table 4.1 does not isolate single thrusters.
    """
    causality = _options(causality, "causality", CAUSALITIES)
    im = isolability_matrix(structural_model("single", case), causality)
    names = [f for f in im.index if f.startswith("thruster")]
    return im.loc[names, names]


def table_4_1_isolability(exoneration: bool = False) -> pd.DataFrame:
    """The isolability the fault signatures of Table 4.1 allow, at the equipment level.

    Parameters
    ----------
    exoneration : bool, default False
        ``False``: the convention of the structural analysis (no exoneration): fault a
        is isolable from fault b when some residual of a's signature is not in b's, so
        that its firing rules b out. ``True``: a residual that stays silent also rules
        out the faults whose signature holds it, as the thesis' rule does in matching the
        whole decision vector to a column (4.38); then a is isolable from b when their
        columns differ.

    Returns
    -------
    pandas.DataFrame
        Boolean, index and columns :data:`EQUIPMENT`, True where the row fault is
        isolable from the column fault; diagonal False. From
        :func:`aocs.fdi.isolation.signature_matrix` as printed (the rate residuals 0 in
        the wheel columns).

    Notes
    -----
    Without exoneration, a friction fault of wheel i is not isolable from its
    tachometer fault: the friction column (``wheel<i>_friction``) lies inside the
    tachometer column (``wheel<i>_speed``, ``wheel<i>_friction``); every other pair is.
    The rule of :mod:`aocs.core.isolation` also reads the rate residuals as *don't care*
    for the wheel columns; read as "may fire", that would also make the thrusters not
    isolable from any wheel fault without exoneration.
    """
    ex = check_parameters({"exoneration": exoneration}, {"exoneration": Boolean()})["exoneration"]
    s = signature_matrix().loc[:, list(EQUIPMENT)].to_numpy().astype(bool)
    n = len(EQUIPMENT)
    out = np.zeros((n, n), dtype=bool)
    for a in range(n):
        for b in range(n):
            if a != b:
                a_not_b = bool((s[:, a] & ~s[:, b]).any())
                out[a, b] = a_not_b or (ex and bool((s[:, b] & ~s[:, a]).any()))
    return pd.DataFrame(
        out,
        index=pd.Index(list(EQUIPMENT), name="fault"),
        columns=pd.Index(list(EQUIPMENT), name="from_fault"),
    )


def compare_with_table_4_1(
    thrusters: str = "grouped",
    causality: str = "mixed",
    exoneration: bool = False,
    case: StudyCase | None = None,
) -> IsolabilityComparison:
    """The structural isolability of the equipment beside Table 4.1's.

    Parameters
    ----------
    thrusters : {"grouped", "single"}, default "grouped"
        See :func:`equipment_isolability`.
    causality : {"mixed", "int", "der"}, default "mixed"
        The toolbox's causality assumption for the differential constraints.
    exoneration : bool, default False
        The convention read from Table 4.1 (:func:`table_4_1_isolability`); False is
        the structural analysis' own.
    case : StudyCase, optional
        The study case whose geometry gives the incidence; the shipped one by default.

    Returns
    -------
    IsolabilityComparison
        Both matrices and their :attr:`~IsolabilityComparison.differences`.
    """
    structural = equipment_isolability(thrusters, causality, case)
    table = table_4_1_isolability(exoneration)
    return IsolabilityComparison(
        structural, table, str(thrusters), str(causality), bool(exoneration)
    )
