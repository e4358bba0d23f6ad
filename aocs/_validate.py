"""Checks of scalar arguments: one place for their domains and their error messages.

In the spirit of scikit-learn's ``_param_validation``: each check is given the parameter's
name and its allowed domain, accepts the numpy scalar types alongside the Python ones (a
value read back from a campaign table is ``np.int64`` or ``np.float64``), refuses what is
not of the domain's kind (``bool`` where a number is meant, strings, NaN and infinities),
and raises :class:`ValueError` naming the parameter, the domain and the value in plain
Python form (``7``, not ``np.int64(7)``). Each returns the value as a plain Python
``int``, ``float``, ``bool`` or ``str``, so that the caller stores no numpy scalar.

Public API (stable; other modules of the package rely on it):

* :func:`check_int` -- an integer, optionally bounded (closed bounds);
* :func:`check_float` -- a finite real number, optionally bounded (open or closed);
* :func:`check_bool` -- ``True`` or ``False``;
* :func:`check_choice` -- one of a fixed set of strings;
* :func:`plain` -- the plain Python ``repr`` used in the messages.

Examples
--------
>>> import numpy as np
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
from collections.abc import Iterable
from typing import Any

import numpy as np

__all__ = ["check_int", "check_float", "check_bool", "check_choice", "plain"]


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


def check_int(name: str, value: Any, low: int | None = None, high: int | None = None) -> int:
    """Check an integer parameter, ``low <= value <= high``.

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
    if low is not None and high is not None:
        domain = f"an int in {low}..{high}"
    elif low is not None:
        domain = f"an int >= {low}"
    elif high is not None:
        domain = f"an int <= {high}"
    else:
        domain = "an int"
    if _is_bool(value) or not isinstance(value, numbers.Integral):
        raise _fail(name, domain, value)
    v = int(value)
    if (low is not None and v < low) or (high is not None and v > high):
        raise _fail(name, domain, value)
    return v


def _float_domain(low: float | None, high: float | None, low_open: bool, high_open: bool) -> str:
    """Words for the domain of :func:`check_float`."""
    lo = f"{'>' if low_open else '>='} {low:g}" if low is not None else ""
    hi = f"{'<' if high_open else '<='} {high:g}" if high is not None else ""
    if low is not None and high is not None:
        left, right = "([ "[0 if low_open else 1], ")]"[0 if high_open else 1]
        return f"a finite number in {left}{low:g}, {high:g}{right}"
    if low == 0 and high is None:
        # the common physical domains get a word, the bound follows for precision
        return f"{'positive' if low_open else 'non-negative'} (a finite number {lo})"
    if lo or hi:
        return f"a finite number {lo or hi}"
    return "a finite number"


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
    domain = _float_domain(low, high, low_open, high_open)
    if _is_bool(value) or not isinstance(value, numbers.Real):
        raise _fail(name, domain, value)
    try:
        v = float(value)
    except (OverflowError, TypeError, ValueError):  # e.g. an int beyond the float range
        raise _fail(name, domain, value) from None
    if not math.isfinite(v):
        raise _fail(name, domain, value)
    if low is not None and (v <= low if low_open else v < low):
        raise _fail(name, domain, value)
    if high is not None and (v >= high if high_open else v > high):
        raise _fail(name, domain, value)
    return v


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
    allowed = tuple(choices)
    if not isinstance(value, str) or value not in allowed:
        raise ValueError(
            f"{name} must be one of the allowed values, got {plain(value)} "
            f"(allowed: {', '.join(allowed)})"
        )
    return str(value)
