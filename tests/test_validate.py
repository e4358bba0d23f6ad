"""The argument checks of aocs._validate: numpy scalars in, plain values and messages out.

The constraint types and check_parameters against hand-written expectations, the older
single-scalar checks, and every notebook's validation cell refusing a bad value of each of
its parameters.
"""

import fractions
import math
import re
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
from notebook_runner import code_sources, parameter_names, run_validation_cell

from aocs import FAULT_KINDS
from aocs._validate import (
    Boolean,
    Constraint,
    InstanceOf,
    Integer,
    NonEmptyPath,
    NonEmptyText,
    Options,
    Real,
    Subset,
    check_bool,
    check_choice,
    check_float,
    check_int,
    check_parameters,
    plain,
)

ROOT = Path(__file__).resolve().parents[1]


@pytest.mark.parametrize(
    ("value", "shown"),
    [
        (np.int64(7), "7"),
        (np.int32(-3), "-3"),
        (np.float32(0.5), "0.5"),
        (np.float64("nan"), "nan"),
        (np.bool_(True), "True"),
        (7, "7"),
        ("7", "'7'"),
        (None, "None"),
    ],
)
def test_plain_shows_numpy_scalars_as_python_scalars(value, shown):
    assert plain(value) == shown


@pytest.mark.parametrize("value", [7, np.int64(7), np.int8(7), np.uint16(7)])
def test_check_int_accepts_python_and_numpy_integers(value):
    out = check_int("component", value, 1, 12)
    assert out == 7 and type(out) is int


@pytest.mark.parametrize(
    ("value", "shown"),
    [
        (True, "True"),
        (np.bool_(False), "False"),
        (7.0, "7.0"),  # integral floats are not ints: a component is counted, not measured
        (np.float64(7.0), "7.0"),
        ("7", "'7'"),
        (None, "None"),
        (13, "13"),
        (np.int64(0), "0"),
    ],
)
def test_check_int_refuses_with_name_domain_and_plain_value(value, shown):
    with pytest.raises(ValueError) as err:
        check_int("component", value, 1, 12)
    assert str(err.value) == f"component must be an int in 1..12, got {shown}"


def test_check_int_domain_words():
    assert check_int("n", np.int64(0), 0) == 0
    with pytest.raises(ValueError, match=r"^n must be an int >= 0, got -1$"):
        check_int("n", -1, 0)
    with pytest.raises(ValueError, match=r"^n must be an int <= 5, got 6$"):
        check_int("n", np.int64(6), high=5)
    with pytest.raises(ValueError, match=r"^n must be an int, got 'x'$"):
        check_int("n", "x")


@pytest.mark.parametrize(
    "value", [2, 2.0, np.float32(2.0), np.float64(2.0), np.int64(2), np.float16(2.0)]
)
def test_check_float_accepts_python_and_numpy_reals(value):
    out = check_float("magnitude", value, 1.0, 3.0, low_open=True)
    assert out == 2.0 and type(out) is float


@pytest.mark.parametrize(
    ("value", "shown"),
    [
        (math.nan, "nan"),
        (np.float32("nan"), "nan"),
        (math.inf, "inf"),
        (-np.inf, "-inf"),
        (True, "True"),
        (np.bool_(True), "True"),
        ("2.0", "'2.0'"),
        (2 + 0j, "(2+0j)"),
        (10**400, str(10**400)),  # beyond the float range
        (None, "None"),
    ],
)
def test_check_float_refuses_non_finite_and_non_numbers(value, shown):
    with pytest.raises(ValueError) as err:
        check_float("magnitude", value)
    assert str(err.value) == f"magnitude must be a finite number, got {shown}"


@pytest.mark.parametrize(
    ("kwargs", "ok", "bad", "domain"),
    [
        (dict(low=0.0, high=0.5, low_open=True), [0.5, 1e-9], [0.0, 0.51], "in (0, 0.5]"),
        (dict(low=0.0, high=0.5, high_open=True), [0.0, 0.49], [0.5, -0.1], "in [0, 0.5)"),
        (dict(low=1.0, high=3.0), [1.0, 3.0], [0.99, 3.01], "in [1, 3]"),
        (dict(low=1.0, low_open=True), [1.5], [1.0], "> 1"),
        (dict(high=2.0), [-5.0, 2.0], [2.5], "<= 2"),
        (dict(high=2.0, high_open=True), [1.9], [2.0], "< 2"),
    ],
)
def test_check_float_bounds_and_their_words(kwargs, ok, bad, domain):
    for v in ok:
        assert check_float("x", v, **kwargs) == v
    for v in bad:
        with pytest.raises(ValueError, match="^x must be a finite number " + re.escape(domain)):
            check_float("x", v, **kwargs)


def test_check_float_zero_bounded_domains_get_a_word():
    with pytest.raises(ValueError) as err:
        check_float("wheels.torque_noise_Nm", -1e-3, 0.0)
    assert str(err.value) == (
        "wheels.torque_noise_Nm must be non-negative (a finite number >= 0), got -0.001"
    )
    with pytest.raises(ValueError) as err:
        check_float("spacecraft.mass_kg", np.float64(0.0), 0.0, low_open=True)
    assert str(err.value) == "spacecraft.mass_kg must be positive (a finite number > 0), got 0.0"


def test_check_bool():
    assert check_bool("fdi", np.bool_(True)) is True
    assert check_bool("fdi", False) is False
    for bad in (1, 0, "yes", None, np.int64(1)):
        with pytest.raises(ValueError, match=r"^fdi must be True or False, got "):
            check_bool("fdi", bad)


def test_check_choice():
    assert check_choice("kind", np.str_("loe"), ("none", "loe")) == "loe"
    assert type(check_choice("kind", np.str_("loe"), ("none", "loe"))) is str
    with pytest.raises(ValueError) as err:
        check_choice("kind", "leak", ("none", "loe"))
    assert str(err.value) == (
        "kind must be one of the allowed values, got 'leak' (allowed: none, loe)"
    )
    with pytest.raises(ValueError, match="allowed: none, loe"):
        check_choice("kind", ["loe"], ("none", "loe"))  # unhashable: still a ValueError


# ------------------------------------------------------------------- constraint types


@pytest.mark.parametrize("value", [0, 7, 12, np.int64(7), np.uint8(12), np.int32(0)])
def test_integer_accepts_python_and_numpy_integers_in_the_closed_interval(value):
    c = Integer(0, 12)
    assert c.is_satisfied_by(value)
    out = c.convert(value)
    assert out == int(value) and type(out) is int


@pytest.mark.parametrize(
    "value", [True, False, np.bool_(True), 7.0, np.float64(7.0), "7", None, -1, 13, 1 + 0j]
)
def test_integer_refuses_bools_floats_strings_and_out_of_range(value):
    assert not Integer(0, 12).is_satisfied_by(value)


@pytest.mark.parametrize(
    ("constraint", "words"),
    [
        (Integer(1, 12), "one of 1..12"),
        (Integer(0), "a non-negative integer"),
        (Integer(1), "an integer >= 1"),
        (Integer(-3), "an integer >= -3"),
        (Integer(high=5), "an integer <= 5"),
        (Integer(), "an integer"),
    ],
)
def test_integer_words(constraint, words):
    assert constraint.describe() == words


def test_integer_bounds_are_checked_when_declared():
    assert Integer(np.int64(1), 3) == Integer(1, 3)  # bounds stored as plain ints
    with pytest.raises(TypeError, match="Integer low must be an int or None, got 1.5"):
        Integer(1.5)
    with pytest.raises(TypeError, match="Integer high must be an int or None, got True"):
        Integer(0, True)
    with pytest.raises(ValueError, match="low <= high"):
        Integer(3, 2)


@pytest.mark.parametrize(
    "value", [2, 2.0, np.float32(2.0), np.float16(2.0), np.int64(2), fractions.Fraction(2)]
)
def test_real_accepts_python_and_numpy_reals(value):
    c = Real(1.0, 3.0)
    assert c.is_satisfied_by(value)
    out = c.convert(value)
    assert out == 2.0 and type(out) is float


@pytest.mark.parametrize(
    "value",
    [math.nan, np.float32("nan"), math.inf, -np.inf, True, np.bool_(False), "2", 2 + 0j,
     10**400, None, [2.0]],
)  # fmt: skip
def test_real_refuses_non_finite_and_non_numbers(value):
    assert not Real().is_satisfied_by(value)


@pytest.mark.parametrize(
    ("constraint", "inside", "outside", "words"),
    [
        (Real(0.0, 1.0, high_open=True), [0.0, 0.999], [1.0, -1e-12], "in [0, 1)"),
        (Real(0.0, 1.0, low_open=True), [1.0, 1e-300], [0.0, 1.1], "in (0, 1]"),
        (Real(0.0, 1.0, low_open=True, high_open=True), [0.5], [0.0, 1.0], "in (0, 1)"),
        (Real(0.0, 9000.0), [0.0, 9000.0], [-0.1, 9000.1], "in [0, 9000]"),
        (Real(0.0, low_open=True), [1e-9], [0.0, -1.0], "positive (a finite number > 0)"),
        (Real(0.0), [0.0], [-1e-9], "non-negative (a finite number >= 0)"),
        (Real(1.0, low_open=True), [1.5], [1.0], "a finite number > 1"),
        (Real(high=2.0), [-1e9, 2.0], [2.5], "a finite number <= 2"),
        (Real(high=2.0, high_open=True), [1.9], [2.0], "a finite number < 2"),
        (Real(), [-1e300, 0.0], [math.inf], "a finite number"),
    ],
)
def test_real_open_and_closed_bounds_and_their_words(constraint, inside, outside, words):
    assert all(constraint.is_satisfied_by(v) for v in inside)
    assert not any(constraint.is_satisfied_by(v) for v in outside)
    assert constraint.describe() == words


def test_real_bounds_are_checked_when_declared():
    with pytest.raises(TypeError, match="Real low must be a finite number or None, got inf"):
        Real(math.inf)
    with pytest.raises(TypeError, match="Real high must be a finite number or None, got '1'"):
        Real(0.0, "1")
    with pytest.raises(ValueError, match="low <= high"):
        Real(1.0, 0.0)
    with pytest.raises(ValueError, match="Real low_open must be True or False, got 1"):
        Real(0.0, low_open=1)


def test_boolean():
    c = Boolean()
    assert c.is_satisfied_by(True) and c.is_satisfied_by(np.bool_(False))
    assert c.convert(np.bool_(True)) is True
    assert not any(c.is_satisfied_by(v) for v in (0, 1, "yes", None, np.int64(1), 1.0))
    assert c.describe() == "True or False"


def test_options():
    c = Options(["nominal", "uncertain"])
    assert c.values == ("nominal", "uncertain") and c.words == ("nominal", "uncertain")
    assert c.is_satisfied_by(np.str_("uncertain"))
    assert type(c.convert(np.str_("uncertain"))) is str
    for bad in ("loose", "Nominal", " nominal", ["nominal"], None, 1):
        assert not c.is_satisfied_by(bad)
    assert c.describe() == "one of the valid values: nominal, uncertain"
    assert Options({"b": 1, "a": 2}).values == ("b", "a")  # a dict's keys, in order
    with pytest.raises(TypeError, match="non-empty collection of str"):
        Options([])
    with pytest.raises(TypeError, match="non-empty collection of str"):
        Options([1, 2])


def test_subset_from_a_collection_or_a_comma_separated_string():
    c = Subset(("none", "leakage", "loe"), everything="all")
    assert c.words == ("all", "none", "leakage", "loe")
    assert c.convert("all") == ("none", "leakage", "loe")
    assert c.convert(" all ") == ("none", "leakage", "loe")
    assert c.convert("loe, none") == ("loe", "none")
    assert c.convert(np.str_("loe")) == ("loe",)
    assert c.convert(["leakage", "leakage", "none"]) == ("leakage", "none")  # each once
    assert c.convert(("loe",)) == ("loe",) and c.convert(frozenset({"loe"})) == ("loe",)
    assert all(type(v) is str for v in c.convert([np.str_("loe")]))
    for bad in ("", ",", "leak", "none,leak", "all,none", (), [], ["all"], [1], 3, None):
        assert not c.is_satisfied_by(bad), bad
    assert c.describe() == (
        "one or more of the valid values: all, none, leakage, loe "
        "(comma-separated in a string; all alone for all)"
    )
    plain_subset = Subset(["a", "b"])
    assert plain_subset.words == ("a", "b") and not plain_subset.is_satisfied_by("all")
    assert plain_subset.describe() == (
        "one or more of the valid values: a, b (comma-separated in a string)"
    )
    with pytest.raises(TypeError, match="everything"):
        Subset(["a", "all"], everything="all")
    with pytest.raises(ValueError, match="not one or more"):
        plain_subset.convert("c")


def test_non_empty_path_and_text():
    p = NonEmptyPath()
    for ok in ("results", Path("results"), np.str_("r"), "a b"):
        assert p.is_satisfied_by(ok)
    assert p.convert(Path("r")) == Path("r") and type(p.convert(np.str_("r"))) is str
    for bad in ("", "   ", 3, None, b"results", True):
        assert not p.is_satisfied_by(bad)
    assert p.describe() == "a non-empty path (a str or os.PathLike)"
    t = NonEmptyText()
    assert t.is_satisfied_by("tcp://10.0.0.5:8786") and type(t.convert(np.str_("x"))) is str
    for bad in ("", " ", 8786, None, Path("x")):
        assert not t.is_satisfied_by(bad)
    assert t.describe() == "a non-empty string"
    address = NonEmptyText("a dask scheduler address")
    assert address.describe() == "a dask scheduler address (a non-empty string)"


def test_instance_of():
    c = InstanceOf(pd.DataFrame, "a pandas DataFrame")
    frame = pd.DataFrame({"a": [1]})
    assert c.is_satisfied_by(frame) and c.convert(frame) is frame
    assert not c.is_satisfied_by(frame.to_numpy())
    assert c.describe() == "a pandas DataFrame"
    both = InstanceOf((int, fractions.Fraction))
    assert both.is_satisfied_by(fractions.Fraction(1, 2)) and both.is_satisfied_by(3)
    assert both.describe() == "an instance of int or Fraction"
    with pytest.raises(TypeError, match="classes"):
        InstanceOf("DataFrame")


def test_the_base_constraint_is_abstract():
    with pytest.raises(NotImplementedError):
        Constraint().is_satisfied_by(1)
    with pytest.raises(NotImplementedError):
        Constraint().describe()


# ------------------------------------------------------------------- check_parameters

CONSTRAINTS = {
    "n_runs": Integer(1),
    "seed": Integer(0),
    "rate": [None, Real(0.0, 1.0, high_open=True)],
    "uncertain": Boolean(),
    "thresholds": Options(("nominal", "uncertain")),
    "results_folder": NonEmptyPath(),
}
GOOD = {
    "n_runs": 150,
    "seed": 2019,
    "rate": None,
    "uncertain": False,
    "thresholds": "nominal",
    "results_folder": "results",
}


def test_check_parameters_returns_plain_values_in_the_declared_order():
    values = {
        "results_folder": np.str_("results"),
        "uncertain": np.bool_(True),
        "thresholds": np.str_("uncertain"),
        "rate": np.float32(0.25),
        "seed": np.int64(7),
        "n_runs": np.int32(2),
        "not_declared": object(),  # ignored: e.g. the rest of a notebook's globals()
    }
    out = check_parameters(values, CONSTRAINTS)
    assert list(out) == list(CONSTRAINTS)
    assert out == {
        "n_runs": 2,
        "seed": 7,
        "rate": 0.25,
        "uncertain": True,
        "thresholds": "uncertain",
        "results_folder": "results",
    }
    assert [type(v) for v in out.values()] == [int, int, float, bool, str, str]
    assert check_parameters(GOOD, CONSTRAINTS) == GOOD
    assert check_parameters({}, {}) == {}


@pytest.mark.parametrize(
    ("bad", "message"),
    [
        ({"n_runs": 0}, "n_runs must be an integer >= 1, got 0"),
        ({"n_runs": np.int64(0)}, "n_runs must be an integer >= 1, got 0"),
        ({"n_runs": True}, "n_runs must be an integer >= 1, got True"),
        ({"n_runs": 2.0}, "n_runs must be an integer >= 1, got 2.0"),
        ({"seed": -1}, "seed must be a non-negative integer, got -1"),
        ({"seed": "7"}, "seed must be a non-negative integer, got '7'"),
        ({"rate": 1.0}, "rate must be None or in [0, 1), got 1.0"),
        ({"rate": np.float64("nan")}, "rate must be None or in [0, 1), got nan"),
        ({"rate": math.inf}, "rate must be None or in [0, 1), got inf"),
        ({"uncertain": 1}, "uncertain must be True or False, got 1"),
        (
            {"thresholds": "loose"},
            "thresholds must be one of the valid values: nominal, uncertain; got 'loose' "
            "(allowed: nominal, uncertain)",
        ),
        (
            {"thresholds": np.str_("loose")},
            "thresholds must be one of the valid values: nominal, uncertain; got 'loose' "
            "(allowed: nominal, uncertain)",
        ),
        (
            {"results_folder": ""},
            "results_folder must be a non-empty path (a str or os.PathLike), got ''",
        ),
    ],
)
def test_check_parameters_names_parameter_domain_and_plain_value(bad, message):
    with pytest.raises(ValueError) as err:
        check_parameters({**GOOD, **bad}, CONSTRAINTS)
    assert str(err.value) == message


def test_none_alternatives_and_named_values():
    spec = {"residual": [None, Options(["att1_x", "att1_y"])], "workers": [None, Integer(1)]}
    assert check_parameters({"residual": None, "workers": None}, spec) == {
        "residual": None,
        "workers": None,
    }
    with pytest.raises(ValueError) as err:
        check_parameters({"residual": "rate_w", "workers": None}, spec)
    assert str(err.value) == (
        "residual must be None or one of the valid values: att1_x, att1_y; got 'rate_w' "
        "(allowed: None, att1_x, att1_y)"
    )
    with pytest.raises(ValueError) as err:
        check_parameters({"residual": None, "workers": 0}, spec)
    assert str(err.value) == "workers must be None or an integer >= 1, got 0"
    # None alone: only None; alternatives are tried in order, the first to accept converts
    with pytest.raises(ValueError, match=r"^x must be None, got 1$"):
        check_parameters({"x": 1}, {"x": None})
    either = {"x": [Integer(0), Real()]}
    assert type(check_parameters({"x": np.int64(3)}, either)["x"]) is int
    assert type(check_parameters({"x": 3.5}, either)["x"]) is float
    with pytest.raises(ValueError, match=r"^x must be a non-negative integer or a finite"):
        check_parameters({"x": "3"}, either)


def test_the_first_bad_value_in_the_declared_order_is_reported():
    bad = {**GOOD, "results_folder": "", "seed": -1, "n_runs": 0}
    with pytest.raises(ValueError, match="^n_runs "):
        check_parameters(bad, CONSTRAINTS)
    reordered = dict(reversed(list(CONSTRAINTS.items())))
    with pytest.raises(ValueError, match="^results_folder "):
        check_parameters(bad, reordered)


def test_unknown_names_and_constraints_are_programming_errors():
    with pytest.raises(KeyError, match="n_run"):
        check_parameters({"n_runs": 2}, {"n_run": Integer(1)})
    for spec in ("int", int, [], [Integer(1), "x"], {"low": 1}):
        with pytest.raises(TypeError, match="the constraint of 'n' must be a Constraint"):
            check_parameters({"n": 1}, {"n": spec})
    # the declarations are checked before any value
    with pytest.raises(TypeError):
        check_parameters({"a": -1, "b": 1}, {"a": Integer(0), "b": int})


def test_values_that_print_over_many_lines_are_shown_by_their_type():
    frame = pd.DataFrame({"a": range(100)})
    spec = {"frame": InstanceOf(pd.DataFrame, "a pandas DataFrame")}
    with pytest.raises(ValueError) as err:
        check_parameters({"frame": frame.to_numpy()}, spec)
    assert str(err.value) == "frame must be a pandas DataFrame, got a value of type ndarray"
    with pytest.raises(ValueError, match=r"got \('study',\) \(allowed: a, b\)$"):
        check_parameters({"groups": ("study",)}, {"groups": Subset(["a", "b"])})


def test_the_single_scalar_checks_are_the_constraints_with_their_own_words():
    for value in (7, np.int64(7), True, 7.0, 13, "7"):
        assert Integer(1, 12).is_satisfied_by(value) == _passes(check_int, value, 1, 12)
    for value in (2.0, np.float32(2.0), math.nan, True, 1.0):
        assert Real(1.0, 3.0, low_open=True).is_satisfied_by(value) == _passes(
            check_float, value, 1.0, 3.0, low_open=True
        )
    for value in ("loe", np.str_("none"), "leak", ["loe"]):
        assert Options(("none", "loe")).is_satisfied_by(value) == _passes(
            check_choice, value, ("none", "loe")
        )


def _passes(check, value, *args, **kwargs):
    try:
        check("x", value, *args, **kwargs)
    except ValueError:
        return False
    return True


# ------------------------------------------------------ every notebook's validation cell

#: Per notebook, a bad value of each of its parameters.
BAD_PARAMETERS = {
    "notebooks/fdi_strategy.ipynb": {
        "seed": -1,
        "leak_thruster": 13,
        "leak_magnitude": 0.0,
        "leak_t_f_s": 9000.0,
        "glr_residual": "rate_w",
        "figures_folder": 3,
    },
    "notebooks/monte_carlo.ipynb": {
        "results_folder": "",
        "seed": 1.5,
        "n_runs": 0,
        "workers": 0,
        "figures_folder": "",
    },
    "notebooks/sample_runs.ipynb": {
        "seed": -1,
        "kinds": "none,leak",
        "zoom_before_s": -1.0,
        "zoom_after_s": 0.0,
        "explorer_kind": "leak",
        "figures_folder": 3,
    },
    "notebooks/study_case.ipynb": {
        "n_vv_runs": 0,
        "n_cycles": True,
        "seed": -1,
        "figures_folder": 3,
    },
    "notebooks/reconstruction.ipynb": {
        "results_folder": "",
        "run": "yes",
        "alternatives": "",
        "runs_per_case": 0,
        "workers": 0,
        "figures_folder": 3,
    },
    "notebooks/uncertainty_analysis.ipynb": {
        "results_folder": 3,
        "seed": -1,
        "n_runs": 0,
        "workers": 0,
        "figures_folder": 1,
        "thresholds": "loose",
        "matched_false_alarm_rate": 1.0,
    },
    "campaigns/calibrate.ipynb": {
        "n_runs": 1,
        "margin": 1.0,
        "workers": 0,
        "uncertain": "yes",
        "fdi": "robst",
        "output": "",
    },
    "campaigns/correlation.ipynb": {
        "results_folder": "",
        "seed": -1,
        "n_runs": 0,
        "workers": 0,
        "figures_folder": 1,
        "correlations_csv": "",
        "thresholds": "loose",
        "fdi": "Robust",
        "false_alarm_rate": 1.5,
    },
    "campaigns/mc.ipynb": {
        "fault": "leak",
        "n_runs": 0,
        "uncertain": 1,
        "fdi": True,
        "seed": -1,
        "workers": 0,
        "scheduler": 8786,
        "output_folder": "",
        "figures_folder": 3,
    },
}
NOTEBOOKS = sorted([*ROOT.glob("notebooks/*.ipynb"), *ROOT.glob("campaigns/*.ipynb")])
CASES = [
    (name, parameter, value)
    for name, bad in BAD_PARAMETERS.items()
    for parameter, value in bad.items()
]


def test_every_parameter_of_every_notebook_has_a_bad_value_here():
    assert sorted(BAD_PARAMETERS) == sorted(p.relative_to(ROOT).as_posix() for p in NOTEBOOKS)
    for name, bad in BAD_PARAMETERS.items():
        assert list(bad) == parameter_names(ROOT / name), name


@pytest.mark.parametrize("name", sorted(BAD_PARAMETERS))
def test_the_validation_cell_accepts_the_defaults(name, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)  # relative figure folders resolve here
    run_validation_cell(ROOT / name)


@pytest.mark.parametrize(
    ("name", "parameter", "value"), CASES, ids=[f"{Path(n).stem}-{p}" for n, p, _ in CASES]
)
def test_the_validation_cell_refuses_a_bad_value_naming_the_parameter(
    name, parameter, value, tmp_path, monkeypatch
):
    monkeypatch.chdir(tmp_path)
    with pytest.raises(ValueError) as err:
        run_validation_cell(ROOT / name, **{parameter: value})
    message = str(err.value)
    assert message.startswith(f"{parameter} must be "), message
    assert f"got {plain(value)}" in message, message
    assert "check_parameters(" in code_sources(ROOT / name)[1]


def test_the_sample_runs_cell_gives_the_chosen_kinds_and_zoom(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    path = ROOT / "notebooks" / "sample_runs.ipynb"
    ns = run_validation_cell(path)
    assert ns["selected"] == list(FAULT_KINDS) and ns["zoom"] == (-30.0, 120.0)
    ns = run_validation_cell(path, kinds="leakage, none", zoom_before_s=0, zoom_after_s=5)
    assert ns["selected"] == ["leakage", "none"] and ns["zoom"] == (-0.0, 5.0)
