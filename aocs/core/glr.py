"""Windowed GLR test for a change in the mean of each residual (4.36)-(4.37).

Each residual ``r_i`` is treated as an independent Gaussian sequence with known fault-free
mean ``μ_i`` and standard deviation ``σ_i`` (Table 5.2); the GLR statistic over a moving
window of ``L`` samples is

``g_i(k) = 1 / (2 σ_i² L) [Σ_{j=k-L+1}^{k} (r_i(j) - μ_i)]²``   (4.36)

and the decision is ``λ_i(k) = 1`` if ``g_i(k) >= Υ_i`` (4.37). With white fault-free
residuals and a full window, ``g_i(k)`` is distributed as ½ χ²(1).

Beside it, the multivariate windowed GLR of each residual group (:func:`group_glr_update`,
issue 15): the same window sums, tested as one vector against the group's fault-free
covariance ``C``, ``g_G(k) = Sᵀ C⁻¹ S / (2 L)``, distributed as ½ χ²(d) for white
fault-free residuals (Basseville & Nikiforov 1993, 4.2.7: known covariance, unknown
mean change).

The kernels work on plain arrays so that the closed-loop kernel can call them every step:
a ring buffer ``(n, L)`` of centred residuals and the running window sums ``(n,)``, both
owned by the caller (see :func:`glr_state`).
"""

from __future__ import annotations

import numpy as np
from numba import njit

__all__ = [
    "window_length",
    "glr_state",
    "glr_statistic",
    "glr_update",
    "decisions",
    "record_first_crossings",
    "record_scale_crossings",
    "group_glr_update",
]


def window_length(window_s: float, dt_s: float) -> int:
    """Window length ``L`` in samples of a window of ``window_s`` seconds (4.36).

    Parameters
    ----------
    window_s : float
        Window duration, s (10 s in Table 5.1).
    dt_s : float
        Sampling step of the residuals, s.

    Returns
    -------
    int
        ``round(window_s / dt_s)``, at least 1 (10 s at 0.1 s gives 100).
    """
    if not (window_s > 0.0 and dt_s > 0.0):
        raise ValueError(f"window and step must be positive, got {window_s!r} and {dt_s!r}")
    return max(1, round(window_s / dt_s))


def glr_state(n: int, length: int) -> tuple[np.ndarray, np.ndarray]:
    """Fresh ring buffer and window sums for :func:`glr_update`.

    Parameters
    ----------
    n : int
        Number of residuals (17 in the study case).
    length : int
        Window length ``L`` in samples.

    Returns
    -------
    buffer : ndarray, shape (n, length)
        Zeroed ring buffer of centred residuals.
    sums : ndarray, shape (n,)
        Zeroed running window sums.
    """
    return np.zeros((n, length)), np.zeros(n)


@njit(cache=True, error_model="numpy")
def glr_statistic(window_sum: float, sigma: float, length: int) -> float:
    """GLR statistic of one residual from its centred window sum (4.36).

    Parameters
    ----------
    window_sum : float
        ``Σ_{j=k-L+1}^{k} (r_i(j) - μ_i)``.
    sigma : float
        Fault-free standard deviation ``σ_i`` of the residual.
    length : int
        Window length ``L`` in samples.

    Returns
    -------
    float
        ``g_i(k) = window_sum² / (2 σ_i² L)``.
    """
    return window_sum * window_sum / (2.0 * sigma * sigma * length)


@njit(cache=True, error_model="numpy")
def glr_update(
    buffer: np.ndarray,
    sums: np.ndarray,
    k: int,
    r: np.ndarray,
    mu: np.ndarray,
    sigma: np.ndarray,
    g_out: np.ndarray,
) -> None:
    """Advance the windowed GLR test of every residual by one sample (4.36).

    The centred sample ``r_i(k) - μ_i`` enters the window and the one of step ``k - L``
    leaves it, so the cost per residual and step is O(1). During the first ``L - 1``
    samples (``k < L - 1``) the sum holds only the available terms while the normalisation
    stays ``L``, as printed in (4.36). To bound the round-off drift of the running sum, the
    window is re-summed exactly from the buffer once every ``L`` steps (at
    ``k % L == L - 1``, when the buffer holds exactly the current window), which keeps the
    amortised cost O(1).

    Parameters
    ----------
    buffer : ndarray, shape (n, L)
        Ring buffer of centred residuals; slot ``k % L`` receives step ``k``. Updated in
        place. Its contents before the first call are never read.
    sums : ndarray, shape (n,)
        Running window sums, updated in place; reset at ``k == 0``.
    k : int
        Step index, 0, 1, 2, ... without gaps (the buffer slot and the warm-up depend on it).
    r : ndarray, shape (n,)
        Residuals of step ``k`` (4.35).
    mu, sigma : ndarray, shape (n,)
        Fault-free means ``μ_i`` and standard deviations ``σ_i`` (Table 5.2).
    g_out : ndarray, shape (n,)
        Receives ``g_i(k)``.
    """
    n, length = buffer.shape
    slot = k % length
    full = k >= length
    resum = slot == length - 1
    for i in range(n):
        if k == 0:
            sums[i] = 0.0
        c = r[i] - mu[i]
        if full:
            sums[i] -= buffer[i, slot]
        buffer[i, slot] = c
        if resum:
            acc = 0.0
            for j in range(length):
                acc += buffer[i, j]
            sums[i] = acc
        else:
            sums[i] += c
        g_out[i] = glr_statistic(sums[i], sigma[i], length)


@njit(cache=True, error_model="numpy")
def decisions(g: np.ndarray, thresholds: np.ndarray, out: np.ndarray) -> None:
    """Decision of every residual, ``λ_i(k) = 1 if g_i(k) >= Υ_i else 0`` (4.37).

    Parameters
    ----------
    g : ndarray, shape (n,)
        GLR statistics ``g_i(k)``.
    thresholds : ndarray, shape (n,)
        Thresholds ``Υ_i > 0``.
    out : ndarray, shape (n,)
        Receives the decision vector λ(k) (4.38); bool or integer dtype.
    """
    for i in range(g.shape[0]):
        out[i] = g[i] >= thresholds[i]


@njit(cache=True, error_model="numpy")
def record_first_crossings(lam: np.ndarray, k: int, first_cross: np.ndarray) -> None:
    """Keep the first step at which each decision was 1.

    Parameters
    ----------
    lam : ndarray, shape (n,)
        Decision vector λ(k) of step ``k`` (4.37).
    k : int
        Step index.
    first_cross : ndarray of int, shape (n,)
        First crossing step of each residual, ``-1`` while it has never crossed; the caller
        initialises it to ``-1``. Updated in place.
    """
    for i in range(lam.shape[0]):
        if lam[i] and first_cross[i] < 0:
            first_cross[i] = k


@njit(cache=True, error_model="numpy")
def record_scale_crossings(
    statistic: np.ndarray,
    thresholds: np.ndarray,
    scales: np.ndarray,
    k: int,
    next_scale: np.ndarray,
    crossings: np.ndarray,
) -> None:
    """Keep the first step each statistic reached every scale of its threshold.

    The scales increase, so a statistic that reached ``scales[j] Υ_i`` has reached every
    lower scale: ``next_scale`` holds the lowest scale not yet reached, and the step costs
    O(1) per statistic once the statistic stays below it.

    Parameters
    ----------
    statistic : ndarray, shape (n,)
        The detector statistics of step ``k`` (a GLR (4.36), a CUSUM, a group GLR).
    thresholds : ndarray, shape (n,)
        Their thresholds Υ_i.
    scales : ndarray, shape (m,)
        Increasing threshold scales.
    k : int
        Step index.
    next_scale : ndarray of int, shape (n,)
        Lowest scale not yet reached by each statistic (0 at the start); updated in place.
    crossings : ndarray of int, shape (m, n)
        First step with ``statistic_i >= scales[j] Υ_i``, ``-1`` while never; the caller
        initialises it to ``-1``. Updated in place.
    """
    m = scales.shape[0]
    for i in range(statistic.shape[0]):
        j = next_scale[i]
        while j < m and statistic[i] >= scales[j] * thresholds[i]:
            crossings[j, i] = k
            j += 1
        next_scale[i] = j


@njit(cache=True, error_model="numpy")
def group_glr_update(
    sums: np.ndarray,
    information: np.ndarray,
    group_starts: np.ndarray,
    included: np.ndarray,
    length: int,
    out: np.ndarray,
) -> None:
    """Multivariate windowed GLR of each residual group, from the window sums (4.36).

    For a group's vector ``S`` of centred window sums (those :func:`glr_update` keeps) and
    the inverse ``C⁻¹`` of the group's fault-free residual covariance, the GLR of a
    change in the group's mean vector over the window is

    ``g_G(k) = Sᵀ C⁻¹ S / (2 L)``,

    which for one residual is (4.36) and for a diagonal ``C`` the sum of the group's
    (4.36). Residuals not ``included`` (held tests) count with ``S_i = 0``.

    Parameters
    ----------
    sums : ndarray, shape (n,)
        Centred window sums of the residuals.
    information : ndarray, shape (n, n)
        Block-diagonal ``C⁻¹``, one block per group.
    group_starts : ndarray of int, shape (G,)
        First residual of each group; a group runs to the next start (the last to ``n``).
    included : ndarray of bool, shape (n,)
        The residuals that enter the statistic at this step.
    length : int
        Window length ``L`` in samples.
    out : ndarray, shape (G,)
        Receives ``g_G(k)`` of each group.
    """
    n = sums.shape[0]
    n_groups = group_starts.shape[0]
    for grp in range(n_groups):
        lo = group_starts[grp]
        hi = group_starts[grp + 1] if grp + 1 < n_groups else n
        acc = 0.0
        for i in range(lo, hi):
            if not included[i]:
                continue
            row = 0.0
            for j in range(lo, hi):
                if included[j]:
                    row += information[i, j] * sums[j]
            acc += sums[i] * row
        out[grp] = acc / (2.0 * length)
