"""Variance-aware image comparison: per-pixel Welch t-tests with a Sidak correction.

Monte Carlo images are compared as Mitsuba 3's own render tests do (``src/render/tests/test_render.py``:
a per-pixel z-test of the mean against a reference with its variance, the significance level corrected
for the number of pixels with Sidak's rule alpha = 1 - (1 - level)^(1/n)). Here both images may carry
an *estimated* variance of the mean with few degrees of freedom (between-pass estimates), so the
statistic is Welch's t with the Welch-Satterthwaite degrees of freedom (Welch 1947) instead of a z.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy import stats


@dataclass(frozen=True)
class TTestResult:
    passed: bool
    p_min: float  # smallest per-pixel p-value
    alpha: float  # Sidak-corrected per-pixel significance
    failures: int  # pixels/channels with p <= alpha
    count: int  # tests made
    mean_t2: float  # mean of t^2 (about nu/(nu-2) when only noise differs)
    expected_t2: float


def sidak_alpha(level: float, n: int) -> float:
    """Per-test significance so that n independent tests together have false-alarm rate ``level``."""
    return float(-np.expm1(np.log1p(-level) / max(int(n), 1)))


def welch_t_test(a: np.ndarray, var_a: np.ndarray, dof_a: float, b: np.ndarray,
                 var_b: np.ndarray | None = None, dof_b: float = np.inf, *, level: float = 0.01,
                 variance_floor: float = 0.0,
                 mask: np.ndarray | None = None) -> TTestResult:
    """Test per pixel and channel whether means ``a`` and ``b`` differ beyond their noise.

    Parameters
    ----------
    a, b : arrays of the same shape
        Means (``b`` may be an exact expectation: ``var_b`` None, ``dof_b`` inf).
    var_a, var_b : arrays
        Variances *of the means*.
    dof_a, dof_b : float
        Degrees of freedom of the variance estimates (passes - 1; inf when exact).
    level : float
        Family-wise significance level (Sidak-corrected over all tests).
    variance_floor : float
        Lower bound of var_a + var_b (guards pixels whose estimated variance happens to be ~0).
    mask : bool array (H, W), optional
        Pixels to test.
    """
    a = np.asarray(a, np.float64)
    b = np.asarray(b, np.float64)
    va = np.asarray(var_a, np.float64)
    vb = np.zeros_like(va) if var_b is None else np.asarray(var_b, np.float64)
    if a.shape != b.shape or va.shape != a.shape or vb.shape != a.shape:
        raise ValueError(f"shapes differ: {a.shape}, {b.shape}, {va.shape}, {vb.shape}")
    if mask is not None:
        sel = np.broadcast_to(mask.reshape(mask.shape + (1,) * (a.ndim - mask.ndim)), a.shape)
        a, b, va, vb = a[sel], b[sel], va[sel], vb[sel]
    v = np.maximum(va + vb, variance_floor)
    # Welch-Satterthwaite degrees of freedom (exact variances contribute nothing to the denominator)
    den = (np.where(np.isfinite(dof_a), va ** 2 / dof_a, 0.0)
           + np.where(np.isfinite(dof_b), vb ** 2 / dof_b, 0.0))
    nu = np.where(den > 0, v ** 2 / np.where(den > 0, den, 1.0), np.inf)
    nu = np.maximum(nu, min(dof_a, dof_b))  # never fewer than the smaller sample's
    t = np.abs(a - b) / np.sqrt(np.where(v > 0, v, np.inf))
    p = 2.0 * stats.t.sf(t, np.minimum(nu, 1e6))
    n = int(t.size)
    alpha = sidak_alpha(level, n)
    fails = int(np.sum(p <= alpha))
    # E[t^2] = nu / (nu - 2) for Student's t (1 for a z); nu <= 2 has no finite second moment
    fin = np.isfinite(nu)
    nuc = np.where(fin, np.maximum(nu, 2.5), 3.0)
    exp_t2 = float(np.mean(np.where(fin, nuc / (nuc - 2.0), 1.0))) if n else 1.0
    return TTestResult(passed=fails == 0, p_min=float(p.min()) if n else 1.0, alpha=alpha, failures=fails,
                       count=n, mean_t2=float(np.mean(t ** 2)) if n else 0.0, expected_t2=exp_t2)
