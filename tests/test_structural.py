"""Structural analysis (aocs.fdi.structural) against derivations by hand.

Conventions: M+ is the overdetermined part; a residual can be built from an MSO (minimal
structurally overdetermined set); fault a is isolable from fault b when some residual
reacts to a and not to b. Causality: "mixed" may integrate and differentiate, "int" only
integrates (a differential constraint dx = d/dt x may give x from dx, not dx from x),
"der" only differentiates.
"""

import itertools

import matplotlib.pyplot as plt
import numpy as np
import pytest
from matplotlib.patches import Rectangle

from aocs import load_case
from aocs.fdi import structural as st
from aocs.fdi.structural import Equation
from aocs.plotting.structural import isolability_comparison_figure

FRIC, TACHO = "rw1_friction", "rw1_tachometer"
WHEELS = (1, 2, 3, 4)


@pytest.fixture(autouse=True)
def close_figures():
    yield
    plt.close("all")


@pytest.fixture(scope="module")
def grouped():
    return st.structural_model("grouped")


@pytest.fixture(scope="module")
def single():
    return st.structural_model("single")


def one_axis_body() -> list[Equation]:
    """A one-axis body turned by wheel 1 only, with a rate gyro: 3 equations."""
    return [
        Equation("body", ("dw", "c_1")),  # J dw/dt = -c_1, (3.17) on one axis
        Equation.diff("dw", "w"),
        Equation("gyro", ("w",), ("y_w",)),  # (3.15)
    ]


def isolable_pairs(im):
    return {(a, b) for a in im.index for b in im.columns if im.loc[a, b]}


# ----------------------------------------------------------------- hand-checked models


def test_one_wheel_alone_detects_both_faults_and_isolates_neither():
    """One wheel with its tachometer: e1..e5 of :func:`wheel_equations`.

    e1  c = u + T_f                  (3.10)   unknowns c, T_f
    e2  T_f = friction(w_w) + f_fric (3.11)   unknowns T_f, w_w
    e3  dw_w = c / J_w               (3.12)   unknowns dw_w, c
    e4  dw_w = d/dt w_w                       unknowns dw_w, w_w
    e5  y = w_w + f_tacho            (3.16)   unknown w_w

    Five equations, four unknowns: redundancy 1. Removing any one equation leaves four
    equations in the four unknowns (e.g. without e2, e1 only gives T_f and e3-e5 give
    c, w_w, dw_w), so the only MSO is {e1..e5}, whose residual
    y - (integral of (u + friction(y)) / J_w) holds both faults. Both faults are
    detectable, neither is isolable from the other, whatever the causality (the one
    residual can be had by integrating, with e5 as residual equation, or by
    differentiating y, with e2 as residual equation).
    """
    model = st.diagnosis_model(st.wheel_equations(1))
    assert (model.ne(), model.nx(), model.Redundancy()) == (5, 4, 1)
    names = {"wheel1_torque", "wheel1_friction", "wheel1_dyn", "diff_w_w_1", "tacho1"}
    assert [set(s) for s in st.minimal_residual_sets(model)] == [names]
    for causality in st.CAUSALITIES:
        assert st.detectability(model, causality)["detectable"].all()
        assert not st.isolability_matrix(model, causality).to_numpy().any()
    dm = st.dulmage_mendelsohn(model)
    assert set(dm.overdetermined[0]) == names
    assert dm.underdetermined == ((), ()) and dm.just_determined == ()


def test_a_wheel_without_its_tachometer_detects_nothing():
    """e1..e4 of the wheel without e5: four equations in c, T_f, w_w, dw_w.

    Exactly determined (the wheel speed is simulated from the command): no M+, so the
    friction fault is not detectable; the Dulmage-Mendelsohn decomposition has only
    just-determined parts holding every equation.
    """
    eqs = [e for e in st.wheel_equations(1) if e.name != "tacho1"]
    model = st.diagnosis_model(eqs)
    assert not st.detectability(model).loc[FRIC, "detectable"]
    dm = st.dulmage_mendelsohn(model)
    assert dm.overdetermined[0] == () and dm.underdetermined[0] == ()
    assert sorted(e for block in dm.just_determined for e in block[0]) == sorted(
        e.name for e in eqs
    )


def test_wheel_and_body_isolate_friction_and_tachometer_by_hand():
    """The wheel e1..e5 and a one-axis body with a gyro:

    e6  J dw = -c_1     unknowns dw, c
    e7  dw = d/dt w     unknowns dw, w
    e8  y_w = w         unknown w

    Eight equations, six unknowns: redundancy 2. The MSOs (redundancy 1, minimal):

    - M1 = {e1..e5}: the wheel alone (previous test); faults fric, tacho;
    - M2 = {e3, e4, e5, e6, e7, e8}: momentum exchange, the wheel's acceleration from the
      tachometer against the body's from the gyro; fault tacho;
    - M3 = {e1, e2, e5, e6, e7, e8}: the wheel torque from the body (gyro) against
      u + friction(tachometer speed); faults fric, tacho;
    - M4 = {e1, e2, e3, e4, e6, e7, e8}: the wheel simulated from u through the friction
      model against the body's rate; no tachometer; fault fric.

    (Any MSO needs a sensor: with e5 alone it is M1; with e8 alone, M4; with both, a set
    without e2 is M2, and one with e2 but not e3 is M3.) MTES (minimal fault supports):
    M2 {tacho} and M4 {fric}.

    Mixed causality: fric isolable from tacho (M4) and tacho from fric (M2).
    Derivative causality: the same: M2 differentiates y and y_w; M4 differentiates y_w
    for c (e6), inverts the friction model for w_w (e2) and differentiates it (e4).
    Integral causality: M4 integrates the wheel (e4 gives w_w from dw_w) and the body
    (e7 gives w from dw) and compares with the gyro, so fric stays isolable from tacho;
    M2 needs c, which e3 and e6 give only from a derivative, dw_w or dw, that only
    differentiation gives: no integral residual is insensitive to fric, so tacho is not
    isolable from fric. Both faults stay detectable (M1 integrates).
    """
    model = st.diagnosis_model(st.wheel_equations(1) + one_axis_body())
    assert (model.ne(), model.nx(), model.Redundancy()) == (8, 6, 2)
    e1, e2, e3, e4, e5 = "wheel1_torque", "wheel1_friction", "wheel1_dyn", "diff_w_w_1", "tacho1"
    e6, e7, e8 = "body", "diff_w", "gyro"
    m1 = frozenset({e1, e2, e3, e4, e5})
    m2 = frozenset({e3, e4, e5, e6, e7, e8})
    m3 = frozenset({e1, e2, e5, e6, e7, e8})
    m4 = frozenset({e1, e2, e3, e4, e6, e7, e8})
    msos = st.minimal_residual_sets(model, "mso")
    assert {frozenset(s) for s in msos} == {m1, m2, m3, m4} and len(msos) == 4
    assert {frozenset(s) for s in st.minimal_residual_sets(model, "mtes")} == {m2, m4}

    fsm = st.fault_signatures(model, [sorted(m) for m in (m1, m2, m3, m4)])
    assert fsm[[FRIC, TACHO]].to_numpy().tolist() == [[1, 1], [0, 1], [1, 1], [1, 0]]

    for causality in st.CAUSALITIES:
        assert st.detectability(model, causality)["detectable"].all()
    both = {(FRIC, TACHO), (TACHO, FRIC)}
    assert isolable_pairs(st.isolability_matrix(model, "mixed")) == both
    assert isolable_pairs(st.isolability_matrix(model, "der")) == both
    assert isolable_pairs(st.isolability_matrix(model, "int")) == {(FRIC, TACHO)}


# ------------------------------------------------------------------- the full model


def test_full_model_sizes_and_redundancy(grouped, single):
    # Without its 13 sensor equations (6 star tracker, 3 rate unit, 4 tachometer) the
    # model is exactly determined by the commands: each unknown has its equation.
    # Unknowns per axis: w, dw, A, dA, T_thr, T_rw, h (21); per thruster F_i (12), per
    # wheel c, T_f, w_w, dw_w (16); grouped adds the RCS effectiveness.
    assert (single.nx(), single.ne(), single.Redundancy()) == (49, 62, 13)
    assert (grouped.nx(), grouped.ne(), grouped.Redundancy()) == (50, 63, 13)
    assert len(single.DifferentialConstraints()) == 10  # dA (3), dw (3), dw_w (4)
    for model in (grouped, single):
        dm = st.dulmage_mendelsohn(model)
        assert dm.underdetermined == ((), ())  # every unknown is determined
    no_str = st.structural_model(star_trackers=False)
    assert (no_str.nx(), no_str.ne(), no_str.Redundancy()) == (44, 51, 7)


def test_incidence_follows_the_wheel_axes_and_thruster_arms():
    # M of the pyramid: wheels 1 and 3 on x and z, 2 and 4 on y and z (3.13), (3.18);
    # every thruster's arm r_i x f_i has three non-zero components (3.7).
    eqs = {e.name: e for e in st.study_case_equations("single")}
    assert {v for v in eqs["T_rw_x"].unknowns if v.startswith("c_")} == {"c_1", "c_3"}
    assert {v for v in eqs["h_y"].unknowns if v.startswith("w_w_")} == {"w_w_2", "w_w_4"}
    assert {v for v in eqs["T_rw_z"].unknowns if v.startswith("c_")} == {f"c_{i}" for i in WHEELS}
    arms = load_case().thrusters.torque_directions
    assert (np.abs(arms) > 1e-6).all()
    for a in "xyz":
        assert {v for v in eqs[f"T_thr_{a}"].unknowns if v.startswith("F_")} == {
            f"F_{i}" for i in range(1, 13)
        }


@pytest.mark.parametrize("causality", st.CAUSALITIES)
def test_every_fault_is_detectable(grouped, single, causality):
    # Each wheel's own MSO (its five equations, the first test) holds its two faults and
    # can be computed in every causality; the thrusters enter the body dynamics (3.17),
    # which the rate unit makes redundant.
    for model in (grouped, single):
        assert st.detectability(model, causality)["detectable"].all()


def test_tachometer_isolable_from_friction_of_the_same_wheel(grouped):
    # With wheel i's friction equation removed, c_i comes from differentiating the
    # tachometer (3.12), and the body dynamics with the rate unit check it (M2 of the
    # hand-checked model): possible with mixed or derivative causality, not integral.
    for causality, expected in (("mixed", True), ("der", True), ("int", False)):
        im = st.isolability_matrix(grouped, causality)
        for i in WHEELS:
            assert im.loc[f"rw{i}_tachometer", f"rw{i}_friction"] == expected, causality


def test_friction_isolable_from_tachometer_of_the_same_wheel(grouped):
    # The tachometer-free residual: wheel i simulated from its command through the
    # friction model, its torque in (3.17), against the rate unit (M4 of the hand model).
    for causality in st.CAUSALITIES:
        im = st.isolability_matrix(grouped, causality)
        for i in WHEELS:
            assert im.loc[f"rw{i}_friction", f"rw{i}_tachometer"], causality


def test_faults_of_different_wheels_are_isolable(grouped):
    # wheel i's own MSO holds only wheel i's faults
    im = st.isolability_matrix(grouped)
    for i, j in itertools.permutations(WHEELS, 2):
        for a, b in itertools.product(("friction", "tachometer"), repeat=2):
            assert im.loc[f"rw{i}_{a}", f"rw{j}_{b}"]


def test_single_thrusters_isolable_from_each_other_in_mixed_causality():
    """Thruster j's force equation removed, F_j is one unknown in the three torque rows
    (3.9), which (3.17) with the rate unit fixes: two redundant relations remain, holding
    every other thruster. With integral causality, the three rows of (3.17) would have
    to give dw_x, dw_y, dw_z (to be integrated) and F_j: four unknowns in three rows, so
    no thruster is isolable from another. The analytic condition of the mixed result,
    pairwise non-parallel torque arms, holds for the study case's geometry.
    """
    im = st.single_thruster_isolability("mixed")
    assert im.shape == (12, 12)
    assert im.to_numpy().sum() == 12 * 11 and not np.diag(im.to_numpy()).any()
    assert not st.single_thruster_isolability("int").to_numpy().any()
    arms = load_case().thrusters.torque_directions
    for i, j in itertools.combinations(range(12), 2):
        assert np.linalg.matrix_rank(np.c_[arms[i], arms[j]], tol=1e-6) == 2


def test_grouped_mtes_supports_by_hand(grouped):
    """The fault supports of the MTES sets of the grouped model, 60 of them.

    Besides the four wheels' own tests {rw<i>_friction, rw<i>_tachometer}, every test
    of the body dynamics (3.17) (three rows, ω from the rate unit) may leave out exactly
    two of the five torque sources -- the RCS (its effectiveness ε unknown) and the four
    wheel torques c_i -- eliminating them with two rows and keeping one residual; each
    wheel kept brings either its tachometer (c_i from the speed's derivative) or its
    friction (c_i from the command and the friction model). So: RCS and one wheel left
    out, 4 x 2^3 = 32; two wheels left out, C(4, 2) x 2^2 = 24; 4 + 32 + 24 = 60.
    """
    sets = st.minimal_residual_sets(grouped, "mtes")
    fsm = st.fault_signatures(grouped, sets)
    supports = {frozenset(fsm.columns[row.astype(bool)]) for row in fsm.to_numpy()}
    expected = {frozenset({f"rw{i}_friction", f"rw{i}_tachometer"}) for i in WHEELS}
    for out in itertools.combinations(("thrusters", *WHEELS), 2):
        kept = [i for i in WHEELS if i not in out]
        for kinds in itertools.product(("friction", "tachometer"), repeat=len(kept)):
            chosen = {f"rw{i}_{k}" for i, k in zip(kept, kinds, strict=True)}
            expected.add(frozenset(chosen | ({"thrusters"} - set(out))))
    assert len(sets) == 60 and supports == expected


def test_star_trackers_add_only_fault_free_redundancy():
    # the trackers and the kinematics hold no fault: leaving them out changes nothing
    # detectable or isolable, and leaves 3 + 4 sensor equations of redundancy
    for causality in st.CAUSALITIES:
        for thrusters in st.THRUSTER_MODES:
            full = st.structural_model(thrusters)
            reduced = st.structural_model(thrusters, star_trackers=False)
            assert st.isolability_matrix(full, causality).equals(
                st.isolability_matrix(reduced, causality)
            )
            assert st.detectability(reduced, causality)["detectable"].all()


def test_mso_enumeration_refused_above_the_redundancy_limit(grouped):
    with pytest.raises(ValueError, match="redundancy 13 > max_redundancy=8.*mtes"):
        st.minimal_residual_sets(grouped, "mso")


# ------------------------------------------------------------ Table 4.1 and comparison


def test_table_4_1_isolability_by_hand():
    # Signatures: thrusters {rate}, tachometer i {speed i, friction i}, friction i
    # {friction i}. Without exoneration a is isolable from b when a's signature has a
    # residual b's has not: every pair but friction i from tachometer i (friction i's
    # signature lies in tachometer i's). With exoneration: all columns differ.
    table = st.table_4_1_isolability()
    expected = {(a, b) for a in st.EQUIPMENT for b in st.EQUIPMENT if a != b} - {
        (f"rw{i}_friction", f"rw{i}_tachometer") for i in WHEELS
    }
    assert isolable_pairs(table) == expected
    exonerated = st.table_4_1_isolability(exoneration=True)
    assert exonerated.to_numpy().sum() == 9 * 8


@pytest.mark.parametrize("thrusters", st.THRUSTER_MODES)
def test_structural_against_table_4_1(thrusters):
    # mixed causality: everything structurally isolable (the tests above), so the
    # differences are exactly the four pairs Table 4.1 leaves out
    comparison = st.compare_with_table_4_1(thrusters)
    diff = comparison.differences
    assert set(zip(diff["fault"], diff["from_fault"], strict=True)) == {
        (f"rw{i}_friction", f"rw{i}_tachometer") for i in WHEELS
    }
    assert diff["structural"].all() and not diff["table_4_1"].any()
    assert st.compare_with_table_4_1(thrusters, exoneration=True).differences.empty


def test_grouped_and_single_thrusters_agree_at_equipment_level():
    for causality in st.CAUSALITIES:
        assert st.equipment_isolability("grouped", causality).equals(
            st.equipment_isolability("single", causality)
        )


def test_comparison_figure_frames_the_differences():
    fig = isolability_comparison_figure()
    assert len(fig.axes) == 2
    for ax in fig.axes:
        assert ax.images[0].get_array().shape == (9, 9)
        assert len(ax.texts) == 81
        frames = [p for p in ax.patches if isinstance(p, Rectangle)]
        assert sorted((p.get_x() + 0.5, p.get_y() + 0.5) for p in frames) == [
            (float(i), float(4 + i)) for i in WHEELS
        ]


# --------------------------------------------------------------------- bad parameters


@pytest.mark.parametrize(
    "call, message",
    [
        (lambda: st.structural_model("pairs"), r"thrusters must be .*grouped, single"),
        (lambda: st.structural_model(star_trackers="yes"), "star_trackers must be True or"),
        (lambda: st.structural_model(case="shipped"), "case must be None or an aocs.StudyCase"),
        (lambda: st.wheel_equations(5), "wheel must be"),
        (lambda: st.detectability("model"), "model must be a faultdiagnosistoolbox"),
        (
            lambda: st.isolability_matrix(st.structural_model(), "forward"),
            r"causality must be .*mixed, int, der",
        ),
        (
            lambda: st.minimal_residual_sets(st.structural_model(), "msos"),
            r"kind must be .*mso, mtes",
        ),
        (lambda: st.equipment_isolability(causality="both"), r"allowed: mixed, int, der"),
        (lambda: st.table_4_1_isolability(exoneration=1), "exoneration must be True or"),
        (
            lambda: st.diagnosis_model([Equation("a", ("x",)), Equation("a", ("x",))]),
            "unique names",
        ),
        (
            lambda: st.diagnosis_model(
                [Equation("a", ("x",), faults=("f",)), Equation("b", ("x",), faults=("f",))]
            ),
            "fault f must lie in exactly one equation",
        ),
    ],
)
def test_bad_parameters_are_refused(call, message):
    with pytest.raises(ValueError, match=message):
        call()


def test_measured_isolation_figure_frames_every_confusion_and_writes_the_shares(isolation_rows):
    from aocs.montecarlo.metrics import isolation_confusion
    from aocs.plotting.structural import measured_isolation_figure

    conf = isolation_confusion(isolation_rows)
    fig = measured_isolation_figure({"hand-made": conf})
    assert len(fig.axes) == 2
    ax = fig.axes[1]
    share = ax.images[0].get_array()
    assert share.shape == (9, 10)
    rows = [str(c) for c in st.equipment_isolability().index]
    r, c = rows.index("rw2_friction"), 0  # 1 of its 3 runs isolated as thrusters
    assert share[r, c] == pytest.approx(100.0 / 3.0)
    # one frame per off-diagonal non-zero count: 4 confusions of the hand-made rows
    frames = {(p.get_x() + 0.5, p.get_y() + 0.5) for p in ax.patches if isinstance(p, Rectangle)}
    assert len(frames) == 4
    assert (float(c), float(r)) in frames
    assert len(ax.texts) == int((conf.to_numpy() > 0).sum())


@pytest.mark.parametrize(
    "measured, message",
    [({}, "non-empty mapping"), ({"a": 1}, "must be a pandas DataFrame")],
)
def test_measured_isolation_figure_refuses_bad_input(measured, message):
    from aocs.plotting.structural import measured_isolation_figure

    with pytest.raises(ValueError, match=message):
        measured_isolation_figure(measured)
