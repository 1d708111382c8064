"""Whitecap coverage: the empirical law of Monahan & O'Muircheartaigh (1980), and foam-mask statistics.

The law gives the fraction of the sea surface covered by whitecaps as a power of the wind speed at
10 m, ``W = 3.84e-6 * U10^3.41`` (``U10`` in m/s, ``W`` a fraction), fitted to observations for
``U10`` up to about 20 m/s. The foam experiment compares it with the fraction of water pixels that the
real-time heuristic ``dot(up, N)`` and the physical folding mask (Jacobian ``J <= 0``) cover, and uses
it to pick a coverage-matched threshold (:func:`mask_at_coverage`).

References
----------
.. [1] E. C. Monahan, I. O'Muircheartaigh, "Optimal power-law description of oceanic whitecap
   coverage dependence on wind speed", J. Phys. Oceanogr. 10(12), 2094-2099, 1980.
.. [2] J. Tessendorf, "Simulating Ocean Water", SIGGRAPH course notes, 2001 (the Jacobian of the
   horizontal displacement as a foam indicator).
"""

from __future__ import annotations

import numpy as np

from ..errors import UsageError

MONAHAN_A = 3.84e-6  # [1], eq. (5): W = a U^b with U in m/s
MONAHAN_B = 3.41
MONAHAN_FIT_RANGE = (0.0, 20.0)  # m/s: the wind speeds the law was fitted to


def monahan_coverage(u10) -> np.ndarray:
    """Whitecap fraction ``W = 3.84e-6 U10^3.41`` of [1]_, clipped to [0, 1].

    Parameters
    ----------
    u10 : float or array_like
        Wind speed 10 m above the sea (m/s), >= 0.
    """
    u = np.asarray(u10, np.float64)
    if np.any(~np.isfinite(u)) or np.any(u < 0):
        raise UsageError(f"wind speed must be finite and >= 0 m/s (got {u10!r})")
    return np.clip(MONAHAN_A * u ** MONAHAN_B, 0.0, 1.0)


def _valid(mask: np.ndarray, valid: np.ndarray | None) -> np.ndarray:
    return np.ones(mask.shape, bool) if valid is None else np.asarray(valid, bool)


def coverage(mask: np.ndarray, valid: np.ndarray | None = None, weights: np.ndarray | None = None) -> float:
    """Fraction of the valid pixels (or weighted fraction, for soft masks in [0, 1]) that ``mask`` covers."""
    v = _valid(mask, valid)
    m = np.asarray(mask, np.float64)[v]
    if m.size == 0:
        return 0.0
    wt = np.ones_like(m) if weights is None else np.asarray(weights, np.float64)[v]
    return float(np.sum(m * wt) / max(np.sum(wt), 1e-300))


def iou(a: np.ndarray, b: np.ndarray, valid: np.ndarray | None = None) -> float:
    """Intersection over union of two boolean masks on the valid pixels (1.0 when both are empty)."""
    v = _valid(a, valid)
    a = np.asarray(a, bool) & v
    b = np.asarray(b, bool) & v
    union = np.count_nonzero(a | b)
    return 1.0 if union == 0 else float(np.count_nonzero(a & b) / union)


def mask_at_coverage(score: np.ndarray, fraction: float, valid: np.ndarray | None = None
                     ) -> tuple[np.ndarray, float]:
    """The mask ``score >= s`` whose coverage of the valid pixels is ``fraction`` (largest scores first).

    Returns the boolean mask and the threshold ``s`` (``inf`` for an empty mask). Ties at the threshold
    are all included, so the coverage can exceed ``fraction`` by the size of the tie.
    """
    if not 0.0 <= fraction <= 1.0:
        raise UsageError(f"coverage fraction must lie in [0, 1] (got {fraction!r})")
    v = _valid(score, valid)
    s = np.asarray(score, np.float64)
    vals = np.sort(s[v])[::-1]
    k = int(round(fraction * vals.size))
    if k == 0:
        return np.zeros(s.shape, bool), float("inf")
    thr = float(vals[k - 1])
    return (s >= thr) & v, thr
