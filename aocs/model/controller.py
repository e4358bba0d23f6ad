"""Per-axis attitude controller: H-infinity mixed-sensitivity synthesis (thesis 5.1.3).

The thesis (5.1.3) controls the attitude error between the reference and the
star-tracker-1 attitude, as body X-Y-Z error angles, axis by axis, with H-infinity
designs it does not disclose. This module re-creates them with ``python-control``:

* **Plant of one axis.** Body torque (N m) to error angle (rad),
  ``G_i(s) = 1 / (J_ii s^2)`` with ``J_ii`` the diagonal of the nominal inertia. In
  the loop it is the exact zero-order-hold (ZOH) discretisation at the simulation
  step ``dt`` (the torque is held over each step),
  ``G_i(z) = dt^2 (z + 1) / (2 J_ii (z - 1)^2)``.
* **Synthesis.** :func:`control.mixsyn` on the double integrator with its poles
  shifted to ``-eps`` (``eps = 0.01 w_c``), in units normalised by the target
  crossover ``w_c`` (time ``* w_c``, torque ``/ (J_ii w_c^2)``); in these units the
  three axis problems coincide and the axes differ only by ``J_ii`` and their
  star-tracker noise. The weights (normalised frequency ``s~ = s / w_c``) are

  - ``W1 = W_S + W_d G~`` on ``S``. ``W_S = (s~/1.3 + 1.3) / (s~ + 1.3e-4)``
    bounds ``|S|`` by 1.3 at high frequency and makes it integral-like (1e-4) at
    low frequency. ``W_d = 0.3 (s~ + 0.1) / (s~ + 1.3e-4)`` multiplies the shifted
    plant ``G~ = 1/(s~ + 0.01)^2``, so that ``W_d G~ S`` weights the *input
    disturbance* sensitivity ``G S``: without it the S/KS solution cancels the
    slightly shifted plant poles with controller zeros at ``-eps``, which leaves
    closed-loop modes of time constant about ``1/eps`` (1000 s) for the true double
    integrator, and the response to the constant solar torque on Y would hardly
    settle within a run. (The
    stacked two-output W1 that would express this more directly is not usable:
    ``control.augw`` 0.10.2 mis-indexes non-square weights.)
  - ``W2 = 0.1 (s~/3 + 1)^2 / (s~/100 + 1)^2`` on ``K S``: the controller gain must
    roll off (second order) above ``3 w_c``, which keeps the star-tracker noise out
    of the torque command.
  - no ``W3``.

  The optimal ``gamma`` is about 1.49 (the weights ask for more than is possible;
  the solution trades them).
* **Clean-up and order reduction.** Controller modes faster than ``1000 w_c`` (an
  artefact of the near-optimal solution) are residualised; the controller is then
  balanced-truncated (:func:`control.balred`) to the lowest order that keeps the
  discrete crossover within 1 %, the phase margin within 1 deg and the torque noise
  within 5 % of the unreduced design (order 4 for the study case). The weight's
  slow pole (``-1.3e-4 w_c``) becomes an exact integrator: in real Schur
  coordinates it is the first state and its eigenvalue is set to 0, so the
  constant solar torque leaves no steady error (final value theorem).
* **Discretisation.** Tustin (bilinear) with prewarping at ``w_c``: the controller's
  frequency response is reproduced exactly at the crossover, where the margins are
  decided (ZOH of the controller would add a further half-sample lag there); the
  integrator maps exactly to ``z = 1`` and the left half plane to the unit disc, so
  stability and the low-frequency behaviour are kept. Tustin gives a direct
  feed-through ``D``.
* **Fallback.** If the discretised mixsyn loop misses
  ``case.controller.min_phase_margin_deg`` (or is not stable), the axis gets a
  loop-shaped PID with filtered derivative,
  ``k (1 + 0.1 w_c/s) (1 + s/(0.2 w_c)) / (1 + s/(5 w_c))^2``, its gain ``k`` set
  so that the discrete crossover is exactly ``w_c``; ``AxisController.method`` says
  which one an axis got.

Sign convention (the simulation kernel relies on it): the discrete state space
``(A, B, C, D)`` realises ``K(z)`` with ``x[k+1] = A x[k] + B e[k]``,
``y[k] = C x[k] + D e[k]``, where ``e[k]`` is the error angle (measured minus
reference, rad); the torque command applied to the body is ``T[k] = -y[k]``,
held over the step. ``K`` has positive low-frequency gain.

Notes for the simulation kernel: at step k, compute ``y = C x + D e`` from the
error of that sample *before* updating ``x``, apply ``T = -y`` as the body torque
held over the step (the margins assume no extra delay; one more sample of delay
costs ``w_c dt`` = 0.57 deg of phase margin), start from ``x = 0``. The wheel
reaction torque enters the body with a minus sign, so the wheels must be commanded
to produce ``-T``. State 0 is a pure integrator (``A[0, 0] = 1``; no other state
depends on it), which is where anti-windup belongs (e.g. freeze ``x[0]`` while the
wheel torque saturates). The loop is conditionally stable: besides the gain-increase
margin it has a gain-*reduction* margin of about -20 dB (near 0.015 rad/s for the
study case), so a sustained saturation that cuts the effective gain by more than
~10x can make the loop oscillate.

Examples
--------
>>> import aocs
>>> from aocs.model.controller import design_attitude_controller
>>> ctrl = design_attitude_controller(aocs.load_case())
>>> [ax.method for ax in ctrl.axes]
['mixsyn', 'mixsyn', 'mixsyn']
>>> bool(min(ax.phase_margin_deg for ax in ctrl.axes) >= 45.0)
True
"""

from __future__ import annotations

import contextlib
import ctypes
import functools
import math
import warnings
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path

import control
import numpy as np
import pandas as pd
import scipy.linalg as sla
import scipy.optimize as sopt

from aocs.model.case import StudyCase

__all__ = [
    "AxisController",
    "AttitudeController",
    "design_attitude_controller",
    "loop_transfer",
]

AXES = ("X", "Y", "Z")
METHODS = ("mixsyn", "pid")

# --- Synthesis weights, in units normalised by the crossover target w_c -------------
_EPS = 0.01  # pole shift of the synthesis plant 1/(s + eps)^2
_WS_PEAK = 1.3  # high-frequency bound of |S| (W_S)
_WS_BAND = 1.3  # W_S corner
_WS_LOW = 1e-4  # low-frequency bound of |S|; W_S pole at -_WS_BAND * _WS_LOW
_WD_GAIN = 0.3  # gain of the G S (input-disturbance) weight W_d
_WD_ZERO = 0.1  # W_d zero: integral action below 0.1 w_c
_W2_GAIN = 10.0  # |K S| may reach 10 J w_c^2 ...
_W2_ROLL = 3.0  # ... up to 3 w_c, then has to fall off at 40 dB/decade
_W2_FAR = 100.0  # W2 poles (keep W2 proper)
_FAST = 1e3  # controller modes faster than this are residualised
# --- Loop-shaped PID fallback (normalised) ------------------------------------------
_PID_INT = 0.1  # integral corner
_PID_DER = 0.2  # derivative (lead) corner
_PID_FILT = 5.0  # double derivative filter / roll-off pole


@contextlib.contextmanager
def _no_control_futurewarnings() -> Iterator[None]:
    """Ignore FutureWarnings raised from inside python-control (and only those)."""
    with warnings.catch_warnings():
        warnings.filterwarnings("ignore", category=FutureWarning, module=r"control(\.|$)")
        yield


@contextlib.contextmanager
def _single_threaded_slycot_blas() -> Iterator[None]:
    """Run slycot's bundled OpenBLAS on one thread for the duration of the block.

    The H-infinity solver (slycot ``sb10ad``) works on matrices of order ~10, for
    which a multi-threaded BLAS on a loaded machine is up to 100 times slower (seconds
    instead of ~0.1 s). The previous thread count is restored afterwards; if the
    library or its symbols cannot be found this is a no-op.
    """
    setter = getter = None
    try:
        import slycot

        libs = Path(slycot.__file__).resolve().parent.parent / "slycot.libs"
        for path in sorted(libs.glob("lib*openblas*.so*")):
            lib = ctypes.CDLL(str(path))
            for prefix in ("scipy_openblas", "openblas"):
                if hasattr(lib, f"{prefix}_set_num_threads") and hasattr(
                    lib, f"{prefix}_get_num_threads"
                ):
                    setter = getattr(lib, f"{prefix}_set_num_threads")
                    getter = getattr(lib, f"{prefix}_get_num_threads")
                    break
            if setter is not None:
                break
    except (ImportError, OSError, AttributeError):  # pragma: no cover - platform specific
        setter = getter = None
    if setter is None or getter is None:
        yield
        return
    setter.argtypes = [ctypes.c_int]
    getter.restype = ctypes.c_int
    previous = int(getter())
    setter(1)
    try:
        yield
    finally:
        setter(previous)


@dataclass(frozen=True, eq=False)
class AxisController:
    """Discrete controller of one body axis (thesis 5.1.3).

    ``x[k+1] = A x[k] + B e[k]``, ``y[k] = C x[k] + D e[k]``, with ``e`` the error
    angle (measured minus reference, rad) and ``T[k] = -y[k]`` the torque command
    (N m) applied to the body and held over the step.

    Attributes
    ----------
    axis : str
        ``"X"``, ``"Y"`` or ``"Z"``.
    A : ndarray, shape (n, n)
        Discrete state matrix (real Schur form; state 0 is the exact integrator when
        the controller has one, ``A[0, 0] == 1``).
    B : ndarray, shape (n,)
        Input vector.
    C : ndarray, shape (n,)
        Output vector, N m per state unit.
    D : float
        Direct feed-through, N m / rad.
    dt_s : float
        Sample time, s.
    method : str
        ``"mixsyn"`` (H-infinity mixed sensitivity) or ``"pid"`` (fallback).
    crossover_rad_s : float
        Gain crossover of the discrete loop ``K(z) G_zoh(z)``, rad/s.
    phase_margin_deg : float
        Phase margin at that crossover, deg.
    gain_margin_db : float
        Gain margin closest to 0 dB (as :func:`control.margin` chooses it), dB;
        positive for a gain-increase margin, negative for a gain-reduction margin of
        the conditionally stable loop.
    torque_noise_Nm : float
        1-sigma torque command caused by the star-tracker noise, N m.
    """

    axis: str
    A: np.ndarray
    B: np.ndarray
    C: np.ndarray
    D: float
    dt_s: float
    method: str
    crossover_rad_s: float
    phase_margin_deg: float
    gain_margin_db: float
    torque_noise_Nm: float

    def __post_init__(self) -> None:
        if self.axis not in AXES:
            raise ValueError(f"axis must be one of {AXES}, got {self.axis!r}")
        if self.method not in METHODS:
            raise ValueError(f"method must be one of {METHODS}, got {self.method!r}")
        a = np.array(self.A, dtype=float)
        n = a.shape[0] if a.ndim == 2 else -1
        b = np.array(self.B, dtype=float)
        c = np.array(self.C, dtype=float)
        if a.shape != (n, n) or b.shape != (n,) or c.shape != (n,):
            raise ValueError(
                f"A, B, C must have shapes (n, n), (n,), (n,); got {a.shape}, {b.shape}, {c.shape}"
            )
        if not (math.isfinite(self.dt_s) and self.dt_s > 0):
            raise ValueError(f"dt_s must be positive and finite, got {self.dt_s}")
        for name, arr in (("A", a), ("B", b), ("C", c)):
            arr.flags.writeable = False
            object.__setattr__(self, name, arr)
        object.__setattr__(self, "D", float(self.D))

    @property
    def order(self) -> int:
        """Number of controller states n."""
        return int(self.A.shape[0])

    def transfer_function(self) -> control.TransferFunction:
        """Return K(z) as a discrete transfer function (thesis 5.1.3).

        Returns
        -------
        control.TransferFunction
            ``K(z) = C (zI - A)^-1 B + D`` with ``dt = dt_s``; the torque is ``-K e``.

        Examples
        --------
        >>> import aocs
        >>> from aocs.model.controller import design_attitude_controller
        >>> k = design_attitude_controller(aocs.load_case()).axes[0].transfer_function()
        >>> k.dt
        0.1
        """
        sys = control.ss(self.A, self.B[:, None], self.C[None, :], [[self.D]], self.dt_s)
        with _no_control_futurewarnings():
            return control.ss2tf(sys)


@dataclass(frozen=True, eq=False)
class AttitudeController:
    """The three per-axis controllers (thesis 5.1.3).

    Attributes
    ----------
    axes : tuple of AxisController
        Controllers of body X, Y and Z, in that order.
    dt_s : float
        Common sample time, s.
    """

    axes: tuple[AxisController, AxisController, AxisController]
    dt_s: float

    def __post_init__(self) -> None:
        if tuple(ax.axis for ax in self.axes) != AXES:
            raise ValueError(f"axes must be the controllers of {AXES}, in that order")
        if any(ax.dt_s != self.dt_s for ax in self.axes):
            raise ValueError("every axis must share dt_s")

    def stacked(self) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """Return the three controllers zero-padded to a common order, for jitted kernels.

        The padded states have zero dynamics, input and output, so they stay zero and
        change nothing.

        Returns
        -------
        A : ndarray, shape (3, n, n)
        B : ndarray, shape (3, n)
        C : ndarray, shape (3, n)
        D : ndarray, shape (3,)
            Axis i realises ``y_i = C[i] x_i + D[i] e_i``,
            ``x_i <- A[i] x_i + B[i] e_i``; the body torque is ``-y``.

        Examples
        --------
        >>> import aocs
        >>> from aocs.model.controller import design_attitude_controller
        >>> A, B, C, D = design_attitude_controller(aocs.load_case()).stacked()
        >>> A.shape[0], B.shape == C.shape, D.shape
        (3, True, (3,))
        """
        n = max(ax.order for ax in self.axes)
        a = np.zeros((3, n, n))
        b = np.zeros((3, n))
        c = np.zeros((3, n))
        d = np.zeros(3)
        for i, ax in enumerate(self.axes):
            m = ax.order
            a[i, :m, :m] = ax.A
            b[i, :m] = ax.B
            c[i, :m] = ax.C
            d[i] = ax.D
        return a, b, c, d

    def report(self) -> pd.DataFrame:
        """Return the design table, one row per axis (thesis 5.1.3).

        Returns
        -------
        pandas.DataFrame
            Index ``axis``; columns ``method``, ``order``, ``crossover_rad_s``,
            ``phase_margin_deg``, ``gain_margin_db``, ``torque_noise_Nm``.

        Examples
        --------
        >>> import aocs
        >>> from aocs.model.controller import design_attitude_controller
        >>> list(design_attitude_controller(aocs.load_case()).report().index)
        ['X', 'Y', 'Z']
        """
        rows = [
            {
                "axis": ax.axis,
                "method": ax.method,
                "order": ax.order,
                "crossover_rad_s": ax.crossover_rad_s,
                "phase_margin_deg": ax.phase_margin_deg,
                "gain_margin_db": ax.gain_margin_db,
                "torque_noise_Nm": ax.torque_noise_Nm,
            }
            for ax in self.axes
        ]
        return pd.DataFrame(rows).set_index("axis")


# --------------------------------------------------------------------------------------
# Discrete-loop analysis
# --------------------------------------------------------------------------------------


def _check_inertia(inertia_kg_m2: float, name: str = "inertia_kg_m2") -> float:
    j = float(inertia_kg_m2)
    if not (math.isfinite(j) and j > 0):
        raise ValueError(f"{name} must be a positive finite inertia (kg m^2), got {j!r}")
    return j


def _zoh_plant(z: np.ndarray, inertia: float, dt: float) -> np.ndarray:
    """Evaluate the ZOH double integrator dt^2 (z + 1) / (2 J (z - 1)^2)."""
    return dt**2 * (z + 1.0) / (2.0 * inertia * (z - 1.0) ** 2)


def _freqresp(a: np.ndarray, b: np.ndarray, c: np.ndarray, d: float, z: np.ndarray):
    """Evaluate C (zI - A)^-1 B + D at the points z (1-D complex array)."""
    z = np.atleast_1d(np.asarray(z, dtype=complex))
    n = a.shape[0]
    if n == 0:
        return np.full(z.shape, d, dtype=complex)
    m = z[:, None, None] * np.eye(n) - a
    x = np.linalg.solve(m, np.broadcast_to(b.astype(complex)[:, None], (z.size, n, 1)))
    return (x[:, :, 0] @ c) + d


@dataclass(frozen=True)
class _Margins:
    crossover: float
    phase_margin: float
    gain_margin_db: float
    crossovers: tuple[float, ...]
    phase_crossovers: tuple[float, ...]
    gain_margins_db: tuple[float, ...]


def _margins(a, b, c, d, inertia: float, dt: float, w_hint: float) -> _Margins:
    """Compute the margins of K(z) G_zoh(z) by a dense search and root refinement."""

    def loop(w):
        z = np.exp(1j * np.atleast_1d(w) * dt)
        return _freqresp(a, b, c, d, z) * _zoh_plant(z, inertia, dt)

    w_nyq = math.pi / dt
    w = np.geomspace(w_hint * 1e-4, w_nyq * (1 - 1e-9), 6000)
    lw = loop(w)
    mag = np.abs(lw) - 1.0
    crossovers = []
    for i in np.flatnonzero(np.sign(mag[:-1]) * np.sign(mag[1:]) < 0):
        crossovers.append(
            sopt.brentq(lambda x: abs(loop(x)[0]) - 1.0, w[i], w[i + 1], xtol=1e-15, rtol=1e-15)
        )
    pms = [float(np.degrees(np.angle(-loop(x)[0]))) for x in crossovers]
    im = lw.imag
    phase_cross = []
    for i in np.flatnonzero(np.sign(im[:-1]) * np.sign(im[1:]) < 0):
        if lw[i].real < 0 and lw[i + 1].real < 0:
            phase_cross.append(
                sopt.brentq(lambda x: loop(x)[0].imag, w[i], w[i + 1], xtol=1e-15, rtol=1e-15)
            )
    gms = [float(-20.0 * np.log10(abs(loop(x)[0]))) for x in phase_cross]
    if not crossovers:
        return _Margins(math.nan, math.nan, math.nan, (), tuple(phase_cross), tuple(gms))
    k = int(np.argmin(pms))
    gm = gms[int(np.argmin(np.abs(gms)))] if gms else math.inf
    return _Margins(
        float(crossovers[k]),
        pms[k],
        float(gm),
        tuple(float(x) for x in crossovers),
        tuple(float(x) for x in phase_cross),
        tuple(gms),
    )


def _closed_loop(a, b, c, d, inertia: float, dt: float):
    """Build the closed loop from star-tracker noise n to torque T (exact ZOH plant).

    State ``[angle, rate, x]``; ``e = angle + n``, ``T = -(C x + D e)``.
    """
    n = a.shape[0]
    h = dt**2 / (2.0 * inertia)
    g = dt / inertia
    acl = np.zeros((n + 2, n + 2))
    # T = -d*angle - c @ x - d*n
    acl[0, 0] = 1.0 - h * d
    acl[0, 1] = dt
    acl[0, 2:] = -h * c
    acl[1, 0] = -g * d
    acl[1, 1] = 1.0
    acl[1, 2:] = -g * c
    acl[2:, 0] = b
    acl[2:, 2:] = a
    bcl = np.concatenate(([-h * d, -g * d], b))
    ccl = np.concatenate(([-d, 0.0], -c))
    dcl = -d
    return acl, bcl, ccl, dcl


def _torque_noise(a, b, c, d, inertia: float, dt: float, sigma: float) -> float:
    """1-sigma torque: sigma times the discrete H2 norm from noise to torque (Lyapunov)."""
    acl, bcl, ccl, dcl = _closed_loop(a, b, c, d, inertia, dt)
    p = sla.solve_discrete_lyapunov(acl, np.outer(bcl, bcl))
    return float(sigma * math.sqrt(ccl @ p @ ccl + dcl**2))


def _stable(a, b, c, d, inertia: float, dt: float) -> bool:
    acl = _closed_loop(a, b, c, d, inertia, dt)[0]
    return bool(np.max(np.abs(np.linalg.eigvals(acl))) < 1.0 - 1e-9)


# --------------------------------------------------------------------------------------
# Continuous design, normalised units (frequency / w_c, torque / (J w_c^2))
# --------------------------------------------------------------------------------------

_Ss = tuple[np.ndarray, np.ndarray, np.ndarray, float]


def _residualise_fast(sys: control.StateSpace, fast: float) -> control.StateSpace:
    """Replace the modes faster than ``fast`` by their static gain."""
    t, z, n_slow = sla.schur(sys.A, output="real", sort=lambda x, y: math.hypot(x, y) < fast)
    b = z.T @ sys.B
    c = sys.C @ z
    if n_slow == t.shape[0]:
        return control.ss(t, b, c, sys.D)
    a11, a12, a22 = t[:n_slow, :n_slow], t[:n_slow, n_slow:], t[n_slow:, n_slow:]
    # Block-diagonalise with x1 <- x1 + X x2, where a11 X - X a22 = a12.
    x = sla.solve_sylvester(a11, -a22, a12)
    b1 = b[:n_slow] + x @ b[n_slow:]
    b2 = b[n_slow:]
    c1 = c[:, :n_slow]
    c2 = c[:, n_slow:] - c1 @ x
    d = sys.D - c2 @ np.linalg.solve(a22, b2)
    return control.ss(a11, b1, c1, d)


@functools.lru_cache(maxsize=4)
def _mixsyn_normalised() -> tuple[control.StateSpace, float]:
    """Run mixsyn on the normalised, shifted double integrator; return (K, gamma)."""
    s = control.tf("s")
    with _no_control_futurewarnings():
        g = control.tf([1.0], [1.0, 2.0 * _EPS, _EPS**2])
        pole = _WS_BAND * _WS_LOW
        w_s = (s / _WS_PEAK + _WS_BAND) / (s + pole)
        w_d = _WD_GAIN * (s + _WD_ZERO) / (s + pole)
        w1 = control.minreal(w_s + w_d * g, verbose=False)
        w2 = (1.0 / _W2_GAIN) * (s / _W2_ROLL + 1.0) ** 2 / (s / _W2_FAR + 1.0) ** 2
        with _single_threaded_slycot_blas():
            k, _cl, (gamma, _rcond) = control.mixsyn(control.ss(g), control.ss(w1), control.ss(w2))
        k = _residualise_fast(k, _FAST)
    return k, float(gamma)


def _pid_normalised() -> control.StateSpace:
    """Loop-shaped PID with double-filtered derivative, unit gain (normalised)."""
    s = control.tf("s")
    with _no_control_futurewarnings():
        k = (1.0 + _PID_INT / s) * (1.0 + s / _PID_DER) / (1.0 + s / _PID_FILT) ** 2
        return control.ss(k)


def _with_integrator(sys: control.StateSpace, max_pole: float) -> _Ss:
    """Real Schur form with the slowest real pole first, moved exactly to s = 0.

    Raises
    ------
    ValueError
        If the controller has no real pole within ``max_pole`` of the origin.
    """
    lam = np.linalg.eigvals(sys.A)
    real = lam[np.abs(lam.imag) < 1e-12 * np.maximum(1.0, np.abs(lam))].real
    if real.size == 0 or np.min(np.abs(real)) > max_pole:
        raise ValueError("controller has no near-integrator pole to make exact")
    target = real[np.argmin(np.abs(real))]
    tol = 1e-9 * max(1.0, abs(target))

    def first(x: float, y: float) -> bool:
        return y == 0.0 and abs(x - target) <= tol

    t, z, n_sel = sla.schur(sys.A, output="real", sort=first)
    if n_sel != 1:
        raise ValueError("could not isolate the integrator pole")
    t = t.copy()
    t[0, 0] = 0.0
    t[1:, 0] = 0.0
    return t, (z.T @ sys.B)[:, 0], (sys.C @ z)[0], float(sys.D[0, 0])


def _discretise(kn: _Ss, inertia: float, wc: float, dt: float) -> _Ss:
    """Scale a normalised controller to physical units and apply prewarped Tustin.

    With ``alpha = w_c / tan(w_c dt / 2)`` and ``M = (alpha I - A)^-1``:
    ``A_d = M (alpha I + A)``, ``B_d = sqrt(2 alpha) M B``, ``C_d = sqrt(2 alpha) C M``,
    ``D_d = D + C M B``; an exact integrator (first column of ``A`` zero) maps to a
    first column ``e_0`` of ``A_d``.
    """
    an, bn, cn, dn = kn
    scale = inertia * wc**2
    a, b, c, d = wc * an, wc * bn, scale * cn, scale * dn
    n = a.shape[0]
    alpha = wc / math.tan(wc * dt / 2.0)
    m = np.linalg.inv(alpha * np.eye(n) - a)
    ad = m @ (alpha * np.eye(n) + a)
    bd = math.sqrt(2.0 * alpha) * (m @ b)
    cd = math.sqrt(2.0 * alpha) * (c @ m)
    dd = float(d + c @ m @ b)
    if n and not np.any(an[:, 0]):
        ad[:, 0] = 0.0
        ad[0, 0] = 1.0
    return ad, bd, cd, dd


@dataclass(frozen=True)
class _Candidate:
    kd: _Ss
    margins: _Margins
    noise: float
    stable: bool


def _evaluate(kn: _Ss, inertia: float, sigma: float, wc: float, dt: float) -> _Candidate:
    kd = _discretise(kn, inertia, wc, dt)
    stable = _stable(*kd, inertia, dt)
    m = _margins(*kd, inertia, dt, wc)
    noise = _torque_noise(*kd, inertia, dt, sigma) if stable else math.inf
    return _Candidate(kd, m, noise, stable)


def _acceptable(cand: _Candidate, min_pm: float) -> bool:
    return (
        cand.stable
        and math.isfinite(cand.margins.crossover)
        and (cand.margins.phase_margin >= min_pm)
    )


def _mixsyn_axis(inertia: float, sigma: float, wc: float, dt: float, min_pm: float):
    """Return the reduced, discretised mixsyn design of one axis, or None if it fails."""
    k, _gamma = _mixsyn_normalised()
    max_pole = 10.0 * _WS_BAND * _WS_LOW
    try:
        full = _evaluate(_with_integrator(k, max_pole), inertia, sigma, wc, dt)
    except (ValueError, np.linalg.LinAlgError):
        return None
    if not _acceptable(full, min_pm):
        return None
    for order in range(2, k.nstates):
        try:
            with _no_control_futurewarnings():
                kr = control.balred(k, order, method="truncate")
            cand = _evaluate(_with_integrator(kr, max_pole), inertia, sigma, wc, dt)
        except (ValueError, np.linalg.LinAlgError):
            continue
        if (
            _acceptable(cand, min_pm)
            and abs(cand.margins.crossover / full.margins.crossover - 1.0) <= 0.01
            and cand.margins.phase_margin >= full.margins.phase_margin - 1.0
            and cand.noise <= 1.05 * full.noise
        ):
            return cand
    return full


def _pid_axis(inertia: float, sigma: float, wc: float, dt: float, min_pm: float):
    """Return the loop-shaped PID design of one axis, gain set for crossover w_c."""
    base = _with_integrator(_pid_normalised(), 1e-9)
    unit = _discretise(base, inertia, wc, dt)
    z = np.exp(1j * wc * dt)
    gain = 1.0 / abs(_freqresp(*unit, np.array([z]))[0] * _zoh_plant(z, inertia, dt))
    a, b, c, d = base
    cand = _evaluate((a, b, gain * c, gain * d), inertia, sigma, wc, dt)
    if not _acceptable(cand, min_pm):
        raise ValueError(
            f"neither mixsyn nor the PID fallback reaches a {min_pm} deg phase margin at "
            f"crossover {wc} rad/s with dt = {dt} s; lower controller.crossover_rad_s "
            f"(w_c dt well below 1) or the margin requirement"
        )
    return cand


@functools.lru_cache(maxsize=16)
def _design(
    inertia: tuple[float, float, float],
    sigma: tuple[float, float, float],
    dt: float,
    wc: float,
    min_pm: float,
    method: str,
) -> AttitudeController:
    axes = []
    for name, j, sig in zip(AXES, inertia, sigma, strict=True):
        cand = None
        used = "mixsyn"
        if method in ("auto", "mixsyn"):
            cand = _mixsyn_axis(j, sig, wc, dt, min_pm)
            if cand is None and method == "mixsyn":
                raise ValueError(
                    f"the mixsyn design of axis {name} misses the {min_pm} deg phase margin"
                )
        if cand is None:
            cand = _pid_axis(j, sig, wc, dt, min_pm)
            used = "pid"
        a, b, c, d = cand.kd
        axes.append(
            AxisController(
                axis=name,
                A=a,
                B=b,
                C=c,
                D=d,
                dt_s=dt,
                method=used,
                crossover_rad_s=cand.margins.crossover,
                phase_margin_deg=cand.margins.phase_margin,
                gain_margin_db=cand.margins.gain_margin_db,
                torque_noise_Nm=cand.noise,
            )
        )
    return AttitudeController(axes=tuple(axes), dt_s=dt)  # type: ignore[arg-type]


def design_attitude_controller(case: StudyCase, *, method: str = "auto") -> AttitudeController:
    """Design the three per-axis attitude controllers (thesis 5.1.3).

    Each body axis gets an H-infinity mixed-sensitivity controller from
    :func:`control.mixsyn` for ``1/(J_ii s^2)`` (see the module docstring for the
    weights, the order reduction and the prewarped Tustin discretisation at
    ``case.simulation.dt_s``), or the loop-shaped PID fallback when the discrete
    mixsyn loop misses ``case.controller.min_phase_margin_deg``. The result is cached
    on the values it depends on (inertia diagonal, star-tracker noise, dt, crossover
    target, margin requirement).

    Parameters
    ----------
    case : StudyCase
        Uses ``spacecraft.inertia_kg_m2`` (diagonal), ``sensors.star_tracker_noise_rad``,
        ``simulation.dt_s``, ``controller.crossover_rad_s`` and
        ``controller.min_phase_margin_deg``.
    method : {"auto", "mixsyn", "pid"}, optional
        ``"auto"`` (default) tries mixsyn and falls back to the PID per axis;
        ``"mixsyn"`` raises instead of falling back; ``"pid"`` forces the fallback.

    Returns
    -------
    AttitudeController
        The discrete controllers with their margins and noise torque.

    Raises
    ------
    ValueError
        If an inertia diagonal entry, the noise, dt or the crossover is not positive
        and finite, if the crossover is not below the Nyquist frequency, if ``method``
        is unknown, or if no design reaches the phase margin.

    Examples
    --------
    >>> import aocs
    >>> ctrl = design_attitude_controller(aocs.load_case())
    >>> ctrl.report()[["method", "order"]].values.tolist()
    [['mixsyn', 4], ['mixsyn', 4], ['mixsyn', 4]]
    """
    if method not in ("auto", "mixsyn", "pid"):
        raise ValueError(f"method must be 'auto', 'mixsyn' or 'pid', got {method!r}")
    diag = np.diagonal(np.asarray(case.spacecraft.inertia_kg_m2, dtype=float))
    inertia = tuple(
        _check_inertia(j, f"spacecraft.inertia_kg_m2[{i}, {i}]") for i, j in enumerate(diag)
    )
    sigma = tuple(float(x) for x in np.asarray(case.sensors.star_tracker_noise_rad))
    if len(sigma) != 3 or not all(math.isfinite(x) and x >= 0 for x in sigma):
        raise ValueError(
            f"sensors.star_tracker_noise_rad must be three non-negative finite values, got {sigma}"
        )
    dt = float(case.simulation.dt_s)
    wc = float(case.controller.crossover_rad_s)
    min_pm = float(case.controller.min_phase_margin_deg)
    if not (math.isfinite(dt) and dt > 0):
        raise ValueError(f"simulation.dt_s must be positive and finite, got {dt}")
    if not (math.isfinite(wc) and 0 < wc < math.pi / dt):
        raise ValueError(
            f"controller.crossover_rad_s must be positive and below the Nyquist frequency "
            f"pi/dt = {math.pi / dt:.4g} rad/s, got {wc}"
        )
    if not (math.isfinite(min_pm) and 0 <= min_pm < 90):
        raise ValueError(f"controller.min_phase_margin_deg must be in [0, 90), got {min_pm}")
    return _design(inertia, sigma, dt, wc, min_pm, method)  # type: ignore[arg-type]


def loop_transfer(axis: AxisController, inertia_kg_m2: float) -> control.TransferFunction:
    """Return the discrete loop transfer L(z) = K(z) G_zoh(z) of one axis (thesis 5.1.3).

    Parameters
    ----------
    axis : AxisController
        The axis controller.
    inertia_kg_m2 : float
        The axis inertia J_ii of the plant ``1/(J s^2)``, kg m^2 (need not be the
        design value, e.g. for robustness checks).

    Returns
    -------
    control.TransferFunction
        ``K(z) dt^2 (z + 1) / (2 J (z - 1)^2)`` with ``dt = axis.dt_s``. Its
        polynomial form has poles and zeros clustered near ``z = 1``, so near the
        crossover it evaluates to about 1e-5 relative; for precise work evaluate the
        state space ``(A, B, C, D)`` times the closed-form plant instead.

    Raises
    ------
    ValueError
        If the inertia is not positive and finite.

    Examples
    --------
    >>> import aocs
    >>> from aocs.model.controller import design_attitude_controller
    >>> case = aocs.load_case()
    >>> ax = design_attitude_controller(case).axes[1]
    >>> L = loop_transfer(ax, case.spacecraft.inertia_kg_m2[1, 1])
    >>> L.dt
    0.1
    """
    j = _check_inertia(inertia_kg_m2)
    dt = axis.dt_s
    h = dt**2 / (2.0 * j)
    with _no_control_futurewarnings():
        plant = control.tf([h, h], [1.0, -2.0, 1.0], dt)
        return axis.transfer_function() * plant
