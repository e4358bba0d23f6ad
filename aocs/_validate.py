"""Argument checks: declared domains, one checking function, one style of error message.

In the spirit of scikit-learn's ``_param_validation``: a function (or a notebook's
validation cell) declares the domain of each of its parameters with the small constraint
types below, and :func:`check_parameters` checks the values against them, in the declared
order, before anything is computed. Every check accepts the numpy scalar types alongside
the Python ones (a value read back from a campaign table is ``np.int64`` or
``np.float64``), refuses what is not of the domain's kind (``bool`` where a number is
meant, strings, NaN and infinities), and raises :class:`ValueError` naming the parameter,
the domain and the value in plain Python form (``7``, not ``np.int64(7)``). The values
come back as plain Python ``int``, ``float``, ``bool`` or ``str``, so that the caller
stores no numpy scalar.

Public API (stable; other modules of the package rely on it):

* the constraint types :class:`Integer`, :class:`Real`, :class:`Boolean`,
  :class:`Options`, :class:`Subset`, :class:`NonEmptyPath`, :class:`NonEmptyText` and
  :class:`InstanceOf` (all :class:`Constraint`); ``None`` in a list of constraints allows
  ``None`` as an alternative;
* :func:`check_parameters` -- check named values against their declared constraints;
* :func:`check_int`, :func:`check_float`, :func:`check_bool`, :func:`check_choice` -- one
  scalar at a time, with their own (older) wording of the domains;
* :func:`plain` -- the plain Python ``repr`` used in the messages.

Examples
--------
>>> import numpy as np
>>> from aocs._validate import Integer, Options, Real, check_parameters
>>> constraints = {
...     "n_runs": Integer(1),
...     "rate": Real(0.0, 1.0, high_open=True),
...     "workers": [None, Integer(1)],
...     "thresholds": Options(("nominal", "uncertain")),
... }
>>> values = {"n_runs": np.int64(150), "rate": 0.25, "workers": None, "thresholds": "nominal"}
>>> check_parameters(values, constraints)
{'n_runs': 150, 'rate': 0.25, 'workers': None, 'thresholds': 'nominal'}
>>> check_parameters({**values, "n_runs": np.int64(0)}, constraints)
Traceback (most recent call last):
...
ValueError: n_runs must be an integer >= 1, got 0
>>> check_parameters({**values, "workers": 0}, constraints)
Traceback (most recent call last):
...
ValueError: workers must be None or an integer >= 1, got 0
>>> check_parameters({**values, "rate": float("nan")}, constraints)
Traceback (most recent call last):
...
ValueError: rate must be in [0, 1), got nan
>>> check_parameters({**values, "thresholds": "loose"}, constraints)  # doctest: +ELLIPSIS
Traceback (most recent call last):
...
ValueError: thresholds must be one of the valid values: nominal, uncertain; got 'loose' (...)

The single-scalar checks:

>>> from aocs._validate import check_float, check_int
>>> check_int("component", np.int64(7), 1, 12)
7
>>> check_float("magnitude", np.float32(2.0), 1.0, 3.0, low_open=True)
2.0
>>> check_int("component", 13, 1, 12)
Traceback (most recent call last):
...
ValueError: component must be an int in 1..12, got 13
>>> check_float("torque_noise_Nm", float("nan"), 0.0)
Traceback (most recent call last):
...
ValueError: torque_noise_Nm must be non-negative (a finite number >= 0), got nan
"""

from __future__ import annotations

import math
import numbers
import os
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass
from typing import Any, TypeAlias

import numpy as np

__all__ = [
    "Constraint",
    "Integer",
    "Real",
    "Boolean",
    "Options",
    "Subset",
    "NonEmptyPath",
    "NonEmptyText",
    "InstanceOf",
    "ConstraintSpec",
    "check_parameters",
    "check_int",
    "check_float",
    "check_bool",
    "check_choice",
    "plain",
]


def plain(value: Any) -> str:
    """``repr`` of a value with numpy scalars shown as the Python scalar they hold.

    Parameters
    ----------
    value : Any
        The value to show.

    Returns
    -------
    str
        ``repr(value.item())`` for a numpy scalar (``7`` for ``np.int64(7)``, ``nan`` for
        ``np.float64("nan")``), ``repr(value)`` otherwise.

    Examples
    --------
    >>> import numpy as np
    >>> plain(np.int64(7)), plain(np.float32(0.5)), plain("7")
    ('7', '0.5', "'7'")
    """
    if isinstance(value, np.generic):
        value = value.item()
    return repr(value)


def _is_bool(value: Any) -> bool:
    return isinstance(value, (bool, np.bool_))


def _fail(name: str, domain: str, value: Any) -> ValueError:
    return ValueError(f"{name} must be {domain}, got {plain(value)}")


# Values shown in full in a message; anything else (an array, a DataFrame, a run) by its
# type, since its repr can run over many lines.
_SHOWN_IN_FULL = (
    type(None),
    bool,
    numbers.Number,
    np.generic,
    str,
    bytes,
    os.PathLike,
    tuple,
    list,
    set,
    frozenset,
    range,
)


def _shown(value: Any) -> str:
    if isinstance(value, _SHOWN_IN_FULL):
        return plain(value)
    return f"a value of type {type(value).__qualname__}"


# --------------------------------------------------------------------------- constraints


class Constraint:
    """A domain of allowed values of one parameter (the base of the constraint types).

    A subclass says whether a value is in the domain (:meth:`is_satisfied_by`), gives it
    back as a plain Python value (:meth:`convert`) and describes the domain in words for
    the error message (:meth:`describe`). A domain of a few named values also lists them
    (:attr:`words`), and the message then ends with ``(allowed: ...)``.
    """

    #: The named values of the domain, in order, or None for a domain not listed by name.
    words: tuple[str, ...] | None = None

    def is_satisfied_by(self, value: Any) -> bool:
        """Whether ``value`` is in the domain.

        Parameters
        ----------
        value : Any
            The value given.

        Returns
        -------
        bool
            True if the value is allowed.
        """
        raise NotImplementedError

    def convert(self, value: Any) -> Any:
        """``value`` (in the domain) as a plain Python value.

        Parameters
        ----------
        value : Any
            A value for which :meth:`is_satisfied_by` is True.

        Returns
        -------
        Any
            The value without numpy scalar types; the value itself by default.
        """
        return value

    def describe(self) -> str:
        """The domain in words, to follow "must be" in the error message.

        Returns
        -------
        str
            E.g. ``"an integer >= 1"``.
        """
        raise NotImplementedError


def _int_bound(name: str, bound: Any) -> int | None:
    if bound is None:
        return None
    if _is_bool(bound) or not isinstance(bound, numbers.Integral):
        raise TypeError(f"Integer {name} must be an int or None, got {plain(bound)}")
    return int(bound)


@dataclass(frozen=True)
class Integer(Constraint):
    """An integer in the closed interval ``low..high`` (unbounded on a side left None).

    Python ``int`` and the numpy integers are accepted; ``bool``, floats (even integral
    ones such as ``7.0``: a count is counted, not measured) and strings are not.

    Parameters
    ----------
    low, high : int, optional
        Inclusive bounds.

    Examples
    --------
    >>> Integer(1).describe(), Integer(0).describe(), Integer(1, 12).describe()
    ('an integer >= 1', 'a non-negative integer', 'one of 1..12')
    >>> Integer(1, 12).is_satisfied_by(np.int64(12)), Integer(1).is_satisfied_by(True)
    (True, False)
    """

    low: int | None = None
    high: int | None = None

    def __post_init__(self) -> None:
        low, high = _int_bound("low", self.low), _int_bound("high", self.high)
        if low is not None and high is not None and low > high:
            raise ValueError(f"Integer bounds must have low <= high, got {low}..{high}")
        object.__setattr__(self, "low", low)
        object.__setattr__(self, "high", high)

    def is_satisfied_by(self, value: Any) -> bool:
        """Whether ``value`` is an integer within the bounds (see the class)."""
        if _is_bool(value) or not isinstance(value, numbers.Integral):
            return False
        v = int(value)
        return (self.low is None or v >= self.low) and (self.high is None or v <= self.high)

    def convert(self, value: Any) -> int:
        """``value`` as a Python ``int``."""
        return int(value)

    def describe(self) -> str:
        """``one of 1..12``, ``a non-negative integer``, ``an integer >= 1``, ..."""
        if self.low is not None and self.high is not None:
            return f"one of {self.low}..{self.high}"
        if self.low == 0:
            return "a non-negative integer"
        if self.low is not None:
            return f"an integer >= {self.low}"
        if self.high is not None:
            return f"an integer <= {self.high}"
        return "an integer"


def _real_bound(name: str, bound: Any) -> float | None:
    if bound is None:
        return None
    ok = not _is_bool(bound) and isinstance(bound, numbers.Real)
    if not ok or not math.isfinite(float(bound)):
        raise TypeError(f"Real {name} must be a finite number or None, got {plain(bound)}")
    return float(bound)


def _float_domain(low: float | None, high: float | None, low_open: bool, high_open: bool) -> str:
    """Words for the domain of :func:`check_float`."""
    lo = f"{'>' if low_open else '>='} {low:g}" if low is not None else ""
    hi = f"{'<' if high_open else '<='} {high:g}" if high is not None else ""
    if low is not None and high is not None:
        return f"a finite number {_interval(low, high, low_open, high_open)}"
    if low == 0 and high is None:
        # the common physical domains get a word, the bound follows for precision
        return f"{'positive' if low_open else 'non-negative'} (a finite number {lo})"
    if lo or hi:
        return f"a finite number {lo or hi}"
    return "a finite number"


def _interval(low: float, high: float, low_open: bool, high_open: bool) -> str:
    left, right = "([ "[0 if low_open else 1], ")]"[0 if high_open else 1]
    return f"in {left}{low:g}, {high:g}{right}"


@dataclass(frozen=True)
class Real(Constraint):
    """A finite real number within optional bounds, each open or closed.

    Python ``int`` and ``float`` and the numpy integer and floating scalars are accepted
    (``np.float32(2.0)`` too); ``bool``, strings, complex numbers, NaN, infinities and
    integers beyond the float range are not.

    Parameters
    ----------
    low, high : float, optional
        Bounds; unbounded on a side left None.
    low_open, high_open : bool, default False
        Exclude the bound itself (``low < value`` rather than ``low <= value``).

    Examples
    --------
    >>> Real(0.0, 1.0, high_open=True).describe(), Real(1.0, low_open=True).describe()
    ('in [0, 1)', 'a finite number > 1')
    >>> Real(0.0, low_open=True).describe(), Real(0.0).describe()
    ('positive (a finite number > 0)', 'non-negative (a finite number >= 0)')
    >>> Real(0.0, 1.0).is_satisfied_by(np.float32(0.5)), Real().is_satisfied_by(np.inf)
    (True, False)
    """

    low: float | None = None
    high: float | None = None
    low_open: bool = False
    high_open: bool = False

    def __post_init__(self) -> None:
        low, high = _real_bound("low", self.low), _real_bound("high", self.high)
        if low is not None and high is not None and low > high:
            raise ValueError(f"Real bounds must have low <= high, got {low:g}, {high:g}")
        object.__setattr__(self, "low", low)
        object.__setattr__(self, "high", high)
        object.__setattr__(self, "low_open", check_bool("Real low_open", self.low_open))
        object.__setattr__(self, "high_open", check_bool("Real high_open", self.high_open))

    def _float(self, value: Any) -> float | None:
        """``value`` as a finite float, or None if it is not one."""
        if _is_bool(value) or not isinstance(value, numbers.Real):
            return None
        try:
            v = float(value)
        except (OverflowError, TypeError, ValueError):  # e.g. an int beyond the float range
            return None
        return v if math.isfinite(v) else None

    def is_satisfied_by(self, value: Any) -> bool:
        """Whether ``value`` is a finite real number within the bounds (see the class)."""
        v = self._float(value)
        if v is None:
            return False
        if self.low is not None and (v <= self.low if self.low_open else v < self.low):
            return False
        return self.high is None or (v < self.high if self.high_open else v <= self.high)

    def convert(self, value: Any) -> float:
        """``value`` as a Python ``float``."""
        return float(value)

    def describe(self) -> str:
        """``in [0, 1)``, ``positive (a finite number > 0)``, ``a finite number > 1``, ..."""
        if self.low is not None and self.high is not None:
            # an interval is finite: no need to say so
            return _interval(self.low, self.high, self.low_open, self.high_open)
        return _float_domain(self.low, self.high, self.low_open, self.high_open)


@dataclass(frozen=True)
class Boolean(Constraint):
    """A switch: ``True`` or ``False`` (Python or numpy ``bool_``), not ``0``, ``1`` or ``"yes"``.

    Examples
    --------
    >>> Boolean().is_satisfied_by(np.bool_(True)), Boolean().is_satisfied_by(1)
    (True, False)
    """

    def is_satisfied_by(self, value: Any) -> bool:
        """Whether ``value`` is a Python or numpy boolean."""
        return _is_bool(value)

    def convert(self, value: Any) -> bool:
        """``value`` as a Python ``bool``."""
        return bool(value)

    def describe(self) -> str:
        """``True or False``."""
        return "True or False"


def _names(values: Iterable[Any], what: str) -> tuple[str, ...]:
    names = tuple(values)
    if not names or not all(isinstance(v, str) for v in names):
        raise TypeError(f"{what} must be a non-empty collection of str, got {plain(names)}")
    return tuple(str(v) for v in names)


@dataclass(frozen=True)
class Options(Constraint):
    """One of a fixed set of strings (a numpy ``str_`` too).

    Parameters
    ----------
    values : iterable of str
        The allowed values, in the order the message lists them.

    Examples
    --------
    >>> Options(("nominal", "uncertain")).describe()
    'one of the valid values: nominal, uncertain'
    >>> Options(("none", "loe")).is_satisfied_by(np.str_("loe"))
    True
    """

    values: tuple[str, ...]

    def __post_init__(self) -> None:
        object.__setattr__(self, "values", _names(self.values, "Options values"))

    @property
    def words(self) -> tuple[str, ...]:
        """The allowed values."""
        return self.values

    def is_satisfied_by(self, value: Any) -> bool:
        """Whether ``value`` is a string among the allowed values."""
        return isinstance(value, str) and value in self.values

    def convert(self, value: Any) -> str:
        """``value`` as a Python ``str``."""
        return str(value)

    def describe(self) -> str:
        """``one of the valid values: a, b, c``."""
        return f"one of the valid values: {', '.join(self.values)}"


@dataclass(frozen=True)
class Subset(Constraint):
    """One or more of a fixed set of strings: a collection, or one comma-separated string.

    A ``list``, ``tuple``, ``set`` or ``frozenset`` of the allowed strings, or one string
    holding them separated by commas (``"none, leakage"``, as given to a notebook by
    ``papermill -p``), with at least one value and no unknown one. :meth:`convert` gives
    the chosen values as a tuple, in the order given, each once.

    Parameters
    ----------
    values : iterable of str
        The allowed values, in the order the message lists them.
    everything : str, optional
        A word that, alone, stands for all of ``values`` (e.g. ``"all"``).

    Examples
    --------
    >>> kinds = Subset(("none", "leakage", "loe"), everything="all")
    >>> kinds.convert("leakage, none"), kinds.convert("all")
    (('leakage', 'none'), ('none', 'leakage', 'loe'))
    >>> kinds.is_satisfied_by("leak"), kinds.is_satisfied_by(()), kinds.is_satisfied_by("")
    (False, False, False)
    """

    values: tuple[str, ...]
    everything: str | None = None

    def __post_init__(self) -> None:
        object.__setattr__(self, "values", _names(self.values, "Subset values"))
        if self.everything is not None and (
            not isinstance(self.everything, str) or self.everything in self.values
        ):
            raise TypeError(
                f"Subset everything must be None or a str not among the values, "
                f"got {plain(self.everything)}"
            )

    @property
    def words(self) -> tuple[str, ...]:
        """The allowed values, ``everything`` first."""
        return self.values if self.everything is None else (self.everything, *self.values)

    def _chosen(self, value: Any) -> tuple[str, ...] | None:
        """The chosen values, or None if ``value`` is not a selection of them."""
        if isinstance(value, str):
            if self.everything is not None and value.strip() == self.everything:
                return self.values
            items: tuple[Any, ...] = tuple(v.strip() for v in value.split(","))
        elif isinstance(value, (list, tuple, set, frozenset)):
            items = tuple(value)
        else:
            return None
        if not items or not all(isinstance(v, str) and v in self.values for v in items):
            return None
        return tuple(dict.fromkeys(str(v) for v in items))

    def is_satisfied_by(self, value: Any) -> bool:
        """Whether ``value`` selects one or more of the allowed values (see the class)."""
        return self._chosen(value) is not None

    def convert(self, value: Any) -> tuple[str, ...]:
        """The chosen values as a tuple of Python ``str``, in the order given, each once."""
        chosen = self._chosen(value)
        if chosen is None:
            raise ValueError(f"not {self.describe()}: {_shown(value)}")
        return chosen

    def describe(self) -> str:
        """``one or more of the valid values: a, b, c (comma-separated in a string)``."""
        alone = f"; {self.everything} alone for all" if self.everything is not None else ""
        return (
            f"one or more of the valid values: {', '.join(self.words)} "
            f"(comma-separated in a string{alone})"
        )


@dataclass(frozen=True)
class NonEmptyPath(Constraint):
    """A file or folder path: a ``str`` or ``os.PathLike`` that is not empty or blank.

    Examples
    --------
    >>> from pathlib import Path
    >>> NonEmptyPath().is_satisfied_by(Path("results")), NonEmptyPath().is_satisfied_by(" ")
    (True, False)
    """

    def is_satisfied_by(self, value: Any) -> bool:
        """Whether ``value`` is a non-blank ``str`` or an ``os.PathLike``."""
        return isinstance(value, (str, os.PathLike)) and bool(str(value).strip())

    def convert(self, value: Any) -> str | os.PathLike:
        """``value``, a numpy ``str_`` as a Python ``str``."""
        return str(value) if isinstance(value, str) else value

    def describe(self) -> str:
        """``a non-empty path (a str or os.PathLike)``."""
        return "a non-empty path (a str or os.PathLike)"


@dataclass(frozen=True)
class NonEmptyText(Constraint):
    """A ``str`` that is not empty or blank (e.g. a scheduler address).

    Parameters
    ----------
    what : str, optional
        What the string names, for the message (``"a dask scheduler address"``).

    Examples
    --------
    >>> address = NonEmptyText("a dask scheduler address")
    >>> address.is_satisfied_by("tcp://10.0.0.5:8786"), address.is_satisfied_by(" ")
    (True, False)
    >>> address.describe()
    'a dask scheduler address (a non-empty string)'
    """

    what: str | None = None

    def is_satisfied_by(self, value: Any) -> bool:
        """Whether ``value`` is a non-blank ``str``."""
        return isinstance(value, str) and bool(value.strip())

    def convert(self, value: Any) -> str:
        """``value`` as a Python ``str``."""
        return str(value)

    def describe(self) -> str:
        """``a non-empty string``, or ``<what> (a non-empty string)``."""
        return "a non-empty string" if self.what is None else f"{self.what} (a non-empty string)"


@dataclass(frozen=True)
class InstanceOf(Constraint):
    """An instance of a class (or of one of several classes).

    Parameters
    ----------
    types : type or tuple of type
        The accepted class(es), as for :func:`isinstance`.
    description : str, optional
        The domain in words, e.g. ``"an aocs.RunResult"``; by default
        ``"an instance of <class name>"``.

    Examples
    --------
    >>> import fractions
    >>> InstanceOf(fractions.Fraction).describe()
    'an instance of Fraction'
    >>> InstanceOf(fractions.Fraction).is_satisfied_by(fractions.Fraction(1, 3))
    True
    """

    types: type | tuple[type, ...]
    description: str | None = None

    def __post_init__(self) -> None:
        types = self.types if isinstance(self.types, tuple) else (self.types,)
        if not types or not all(isinstance(t, type) for t in types):
            raise TypeError(f"InstanceOf types must be classes, got {self.types!r}")

    def is_satisfied_by(self, value: Any) -> bool:
        """Whether ``isinstance(value, types)``."""
        return isinstance(value, self.types)

    def describe(self) -> str:
        """``description``, or ``an instance of <class name>``."""
        if self.description is not None:
            return self.description
        types = self.types if isinstance(self.types, tuple) else (self.types,)
        return f"an instance of {' or '.join(t.__qualname__ for t in types)}"


#: What a parameter may be declared as: one constraint, ``None`` (the value must be
#: None), or a sequence of them, the alternatives tried in order.
ConstraintSpec: TypeAlias = Constraint | None | Sequence[Constraint | None]


def _alternatives(name: str, spec: Any) -> tuple[Constraint | None, ...]:
    """The declared alternatives of one parameter, checked to be constraints or None."""
    alternatives = tuple(spec) if isinstance(spec, (list, tuple)) else (spec,)
    bad = [c for c in alternatives if c is not None and not isinstance(c, Constraint)]
    if not alternatives or bad:
        raise TypeError(
            f"the constraint of {name!r} must be a Constraint, None or a non-empty list of "
            f"them, got {spec!r}"
        )
    return alternatives


def _message(name: str, alternatives: tuple[Constraint | None, ...], value: Any) -> str:
    domain = " or ".join("None" if c is None else c.describe() for c in alternatives)
    named = [("None",) if c is None else c.words for c in alternatives]
    if any(c is not None for c in alternatives) and all(w is not None for w in named):
        # a domain of named values: list every one, None included, for a quick copy
        words = ", ".join(w for ws in named for w in ws)
        return f"{name} must be {domain}; got {_shown(value)} (allowed: {words})"
    return f"{name} must be {domain}, got {_shown(value)}"


def check_parameters(
    values: Mapping[str, Any], constraints: Mapping[str, ConstraintSpec]
) -> dict[str, Any]:
    """Check named values against their declared constraints; return them as plain values.

    Each parameter named in ``constraints`` is checked, in the order of ``constraints``,
    against its declared alternatives, the first that accepts it giving the returned
    value. Values without a constraint are ignored, so a notebook's validation cell can
    pass ``globals()``.

    Parameters
    ----------
    values : Mapping of str to Any
        The values given, by parameter name (e.g. ``locals()`` or ``globals()``).
    constraints : Mapping of str to constraint spec
        Per parameter, a :class:`Constraint`, ``None`` (only None allowed) or a list of
        them (alternatives, e.g. ``[None, Integer(1)]`` for "None or an integer >= 1").

    Returns
    -------
    dict of str to Any
        The checked values of the parameters of ``constraints``, in its order, as plain
        Python values (:meth:`Constraint.convert`).

    Raises
    ------
    ValueError
        For the first value outside its domain: ``"<name> must be <domain>, got
        <value>"``, the value in plain Python form; a domain of named values
        (:class:`Options`, :class:`Subset`) adds ``(allowed: a, b, c)``.
    KeyError
        If ``values`` lacks a parameter named in ``constraints`` (a misspelt declaration).
    TypeError
        If a declared constraint is not a :class:`Constraint`, None or a list of them.

    Examples
    --------
    >>> check_parameters({"seed": -1}, {"seed": Integer(0)})
    Traceback (most recent call last):
    ...
    ValueError: seed must be a non-negative integer, got -1
    >>> check_parameters({"group": "x"}, {"group": [None, Options(["rate"])]})
    Traceback (most recent call last):
    ...
    ValueError: group must be None or one of the valid values: rate; got 'x' (allowed: None, rate)
    """
    # the declarations first: a mistake in them is found whatever the values
    declared = {name: _alternatives(name, spec) for name, spec in constraints.items()}
    missing = [name for name in declared if name not in values]
    if missing:
        raise KeyError(f"no value given for the declared parameter(s) {', '.join(missing)}")
    out = {}
    for name, alternatives in declared.items():
        value = values[name]
        for constraint in alternatives:
            if constraint is None:
                if value is None:
                    out[name] = None
                    break
            elif constraint.is_satisfied_by(value):
                out[name] = constraint.convert(value)
                break
        else:
            raise ValueError(_message(name, alternatives, value))
    return out


# ------------------------------------------------------------------ single-scalar checks


def check_int(name: str, value: Any, low: int | None = None, high: int | None = None) -> int:
    """Check an integer parameter, ``low <= value <= high``.

    :class:`Integer` with this function's own wording of the domain.

    Parameters
    ----------
    name : str
        Parameter name used in the message, e.g. ``"component"`` or ``"sensors.count"``.
    value : Any
        The value given: a Python ``int`` or a numpy integer. ``bool``, floats (even
        integral ones such as ``7.0``) and strings are refused.
    low, high : int, optional
        Inclusive bounds; unbounded on a side left as None.

    Returns
    -------
    int
        ``value`` as a Python ``int``.

    Raises
    ------
    ValueError
        ``"<name> must be an int in <low>..<high>, got <value>"`` (or ``an int >= low``,
        ``an int <= high``, ``an int``).
    """
    constraint = Integer(low, high)
    if not constraint.is_satisfied_by(value):
        if low is not None and high is not None:
            domain = f"an int in {low}..{high}"
        elif low is not None:
            domain = f"an int >= {low}"
        elif high is not None:
            domain = f"an int <= {high}"
        else:
            domain = "an int"
        raise _fail(name, domain, value)
    return constraint.convert(value)


def check_float(
    name: str,
    value: Any,
    low: float | None = None,
    high: float | None = None,
    *,
    low_open: bool = False,
    high_open: bool = False,
) -> float:
    """Check a finite real parameter against optional bounds.

    :class:`Real` with this function's own wording of a bounded interval.

    Parameters
    ----------
    name : str
        Parameter name used in the message, e.g. ``"wheels.torque_noise_Nm"``.
    value : Any
        The value given: a Python ``int`` or ``float``, or a numpy integer or floating
        scalar (``np.float32(2.0)`` is accepted). ``bool``, strings, complex numbers, NaN
        and infinities are refused.
    low, high : float, optional
        Bounds; unbounded on a side left as None.
    low_open, high_open : bool, default False
        Exclude the bound itself (``low < value`` rather than ``low <= value``).

    Returns
    -------
    float
        ``value`` as a Python ``float``.

    Raises
    ------
    ValueError
        ``"<name> must be <domain>, got <value>"``, the domain written as ``a finite number
        in (low, high]``, ``a finite number > low``, ``positive (a finite number > 0)``,
        ``non-negative (a finite number >= 0)`` or ``a finite number``.
    """
    constraint = Real(low, high, low_open=low_open, high_open=high_open)
    if not constraint.is_satisfied_by(value):
        raise _fail(name, _float_domain(low, high, low_open, high_open), value)
    return constraint.convert(value)


def check_bool(name: str, value: Any) -> bool:
    """Check a switch: ``True`` or ``False`` (Python or numpy ``bool_``).

    Parameters
    ----------
    name : str
        Parameter name used in the message.
    value : Any
        The value given; ``0``, ``1`` and strings such as ``"yes"`` are refused.

    Returns
    -------
    bool
        ``value`` as a Python ``bool``.

    Raises
    ------
    ValueError
        ``"<name> must be True or False, got <value>"``.
    """
    if not _is_bool(value):
        raise _fail(name, "True or False", value)
    return bool(value)


def check_choice(name: str, value: Any, choices: Iterable[str]) -> str:
    """Check that a parameter is one of a fixed set of strings.

    :class:`Options` with this function's own wording of the message.

    Parameters
    ----------
    name : str
        Parameter name used in the message, e.g. ``"fault kind"``.
    value : Any
        The value given (a ``str``, numpy ``str_`` included).
    choices : iterable of str
        The allowed values, in the order the message lists them.

    Returns
    -------
    str
        ``value`` as a Python ``str``.

    Raises
    ------
    ValueError
        ``"<name> must be one of the allowed values, got <value> (allowed: a, b, c)"``.
    """
    constraint = Options(choices)
    if not constraint.is_satisfied_by(value):
        raise ValueError(
            f"{name} must be one of the allowed values, got {plain(value)} "
            f"(allowed: {', '.join(constraint.values)})"
        )
    return constraint.convert(value)
