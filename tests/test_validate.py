"""The shared scalar checks of aocs._validate: numpy scalars in, plain values and messages out."""

import math
import re

import numpy as np
import pytest

from aocs._validate import check_bool, check_choice, check_float, check_int, plain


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
