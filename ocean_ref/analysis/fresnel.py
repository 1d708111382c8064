"""Fresnel reflectance of the air-water interface: the exact term, Schlick's and the thesis' power term.

The OceanApp fragment shader (docs/design.md §3) replaces the exact unpolarised Fresnel reflectance

.. math:: F(\\theta_i) = \\tfrac12\\left[\\frac{\\sin^2(\\theta_i-\\theta_t)}{\\sin^2(\\theta_i+\\theta_t)}
          + \\frac{\\tan^2(\\theta_i-\\theta_t)}{\\tan^2(\\theta_i+\\theta_t)}\\right],
          \\qquad \\sin\\theta_i = n \\sin\\theta_t

by ``pow(1 + dot(I, N), p) = (1 - cos(theta_i))^p``. The three terms are the shading contract's numpy
references (:mod:`realtime.shading_terms`: ``fresnel_exact``, ``fresnel_schlick``, ``fresnel_power``,
re-exported here, the same functions the twin shades with). This module finds the exponent ``p`` that
fits the exact term best, in the weighted least-squares sense

.. math:: p^* = \\arg\\min_p \\int_0^1 w(\\mu)\\,[F(\\mu) - (1-\\mu)^p]^2\\,d\\mu,
          \\qquad \\mu = \\cos\\theta_i,

for three weightings ``w``:

* ``"view"``: the histogram of incidence angles a rendered view actually contains (one sample per
  water pixel, from the reference's position and normal layers: :func:`incidence_cosines`);
* ``"solid_angle"``: uniform over the hemisphere of directions, ``d omega = d mu d phi`` so ``w = 1``;
* ``"cosine"``: cosine-weighted hemisphere (projected solid angle, the measure of irradiance),
  ``w = 2 mu``.

References
----------
.. [1] M. Born, E. Wolf, *Principles of Optics*, 7th ed., §1.5.2 (Fresnel formulae).
.. [2] C. Schlick, "An Inexpensive BRDF Model for Physically-based Rendering", Computer Graphics
   Forum 13(3), 1994.
.. [3] M. Pharr, W. Jakob, G. Humphreys, *Physically Based Rendering*, 4th ed., §9.3 (FrDielectric).
"""

from __future__ import annotations

from dataclasses import asdict, dataclass

import numpy as np
from realtime.scene import SCHEMA
from realtime.shading_terms import fresnel_exact, fresnel_power, fresnel_schlick

from ..errors import UsageError
from .optimum import minimise_positive

__all__ = ["IOR", "P_SCENE", "WEIGHTINGS", "FresnelFit", "angle_histogram", "fit_power_exponent",
           "fresnel_exact", "fresnel_power", "fresnel_schlick", "hemisphere_nodes", "incidence_cosines",
           "power_error"]

WEIGHTINGS = ("view", "solid_angle", "cosine")
# The defaults of the fits are the scene's: water against air, the thesis' exponent.
IOR = SCHEMA["water"]["ior"].default
P_SCENE = SCHEMA["shading"]["fresnel_power"].default


def _cos(cos_i) -> np.ndarray:
    return np.clip(np.asarray(cos_i, np.float64), 0.0, 1.0)


def hemisphere_nodes(weighting: str = "solid_angle", n_nodes: int = 256) -> tuple[np.ndarray, np.ndarray]:
    """Gauss-Legendre nodes ``mu`` in (0, 1) and normalised weights for a hemisphere weighting.

    ``"solid_angle"``: uniform in solid angle, ``w(mu) = 1``; ``"cosine"``: ``w(mu) = 2 mu``.
    The weights sum to 1, so weighted sums are averages over the chosen distribution.
    """
    if weighting not in ("solid_angle", "cosine"):
        raise UsageError(f"unknown hemisphere weighting {weighting!r}; allowed: solid_angle | cosine")
    x, w = np.polynomial.legendre.leggauss(int(n_nodes))
    mu = 0.5 * (x + 1.0)  # [-1, 1] -> [0, 1]
    w = 0.5 * w
    if weighting == "cosine":
        w = w * 2.0 * mu
    return mu, w / w.sum()


def incidence_cosines(P: np.ndarray, N: np.ndarray, eye, mask: np.ndarray | None = None) -> np.ndarray:
    """``cos(theta_i) = dot(normalize(eye - P), N)`` per water pixel (clipped to [0, 1]).

    Parameters
    ----------
    P, N : ndarray (H, W, 3)
        World position and unit shading normal layers.
    eye : array_like (3,)
        Camera position.
    mask : ndarray (H, W) of bool, optional
        Pixels that show water; default: every pixel with a non-zero normal.

    Returns
    -------
    ndarray (K,)
        The cosines of the K selected pixels, in row-major pixel order.
    """
    P = np.asarray(P, np.float64)
    N = np.asarray(N, np.float64)
    if mask is None:
        mask = np.linalg.norm(N, axis=-1) > 0.5
    V = np.asarray(eye, np.float64) - P[mask]  # towards the eye: -I
    V /= np.maximum(np.linalg.norm(V, axis=-1, keepdims=True), 1e-30)
    n = N[mask] / np.maximum(np.linalg.norm(N[mask], axis=-1, keepdims=True), 1e-30)
    return np.clip(np.einsum("ij,ij->i", V, n), 0.0, 1.0)


def angle_histogram(cos_i: np.ndarray, bin_deg: float = 1.0) -> tuple[np.ndarray, np.ndarray]:
    """Histogram of incidence angles (degrees, [0, 90]): returns bin edges and counts."""
    edges = np.arange(0.0, 90.0 + 0.5 * bin_deg, bin_deg)
    th = np.degrees(np.arccos(_cos(cos_i)))
    counts, _ = np.histogram(th, bins=edges)
    return edges, counts


@dataclass(frozen=True)
class FresnelFit:
    """Best power exponent for a distribution of incidence angles, and how far each term is from exact.

    Errors are over the weighting's distribution of ``mu = cos(theta_i)``: ``rms_*`` is
    ``sqrt(E_w[(F_model - F_exact)^2])``, ``mean_abs_*`` is ``E_w|F_model - F_exact|``.
    """

    weighting: str  # view | solid_angle | cosine
    ior: float
    p_best: float
    rms_best: float
    mean_abs_best: float
    max_abs_best: float  # over the support of the distribution
    p_scene: float
    rms_scene: float
    mean_abs_scene: float
    rms_schlick: float
    mean_abs_schlick: float
    mean_f_exact: float  # E_w[F]: the reflectance this distribution averages to
    at_bound: str | None = None  # "lower"/"upper": p_best is on that edge of the widest search
    searched: tuple[float, float] | None = None  # the interval of p finally searched

    def to_dict(self) -> dict:
        return asdict(self)


def power_error(mu: np.ndarray, w: np.ndarray, p: float, n: float = IOR) -> float:
    """Weighted mean squared error ``sum_j w_j [(1-mu_j)^p - F(mu_j)]^2 / sum_j w_j``."""
    d = fresnel_power(mu, p) - fresnel_exact(mu, n)
    return float(np.sum(w * d * d) / np.sum(w))


def fit_power_exponent(mu=None, weights=None, *, weighting: str = "view", n: float = IOR,
                       p_scene: float = P_SCENE, p_range: tuple[float, float] = (0.05, 64.0),
                       p_limits: tuple[float, float] = (1e-3, 1e4), n_nodes: int = 256) -> FresnelFit:
    """The exponent ``p`` of ``(1 - cos)^p`` closest to the exact Fresnel term, in weighted least squares.

    Parameters
    ----------
    mu, weights : array_like, optional
        Samples of ``cos(theta_i)`` and their weights (e.g. the bin centres and counts of this view's
        histogram, or one sample per pixel with weight 1). Required for ``weighting="view"``; ignored
        for the hemisphere weightings, which use :func:`hemisphere_nodes`.
    weighting : {"view", "solid_angle", "cosine"}
    n : float
        Index of refraction (default: the scene default ``water.ior``).
    p_scene : float
        The scene's exponent, whose error is reported beside the best one (default: the scene
        default ``shading.fresnel_power``).
    p_range : (float, float)
        First search interval of ``p``.
    p_limits : (float, float)
        How far the search widens where the minimum is on an edge of ``p_range``.

    Returns
    -------
    FresnelFit

    Notes
    -----
    The objective is smooth in ``p``; :func:`~ocean_ref.analysis.optimum.minimise_positive` scans it
    on a log grid with ``p_scene`` among the candidates (so ``rms_best <= rms_scene``), refines every
    local minimum with Brent's method (to ~1e-7 in ``log p``) and widens the interval where the
    minimum is on its edge; one still on an edge of ``p_limits`` is reported in ``at_bound``.
    """
    if weighting == "view":
        if mu is None:
            raise UsageError("fit_power_exponent: weighting='view' needs the samples mu")
        mu = _cos(mu).ravel()
        w = np.ones_like(mu) if weights is None else np.asarray(weights, np.float64).ravel()
        if w.shape != mu.shape:
            raise UsageError(f"fit_power_exponent: {w.size} weights for {mu.size} samples")
        if not np.all(np.isfinite(w)) or np.any(w < 0) or w.sum() <= 0:
            raise UsageError("fit_power_exponent: weights must be finite, >= 0 and not all 0")
    elif weighting in WEIGHTINGS:
        mu, w = hemisphere_nodes(weighting, n_nodes)
    else:
        raise UsageError(f"unknown weighting {weighting!r}; allowed: " + " | ".join(WEIGHTINGS))
    w = w / w.sum()
    keep = w > 0
    mu, w = mu[keep], w[keep]

    best = minimise_positive(lambda p: power_error(mu, w, p, n), p_range, limits=p_limits,
                             given=(float(p_scene),), xatol=1e-7)
    p_best = best.x

    fe = fresnel_exact(mu, n)

    def stats(model):
        d = model - fe
        return float(np.sqrt(np.sum(w * d * d))), float(np.sum(w * np.abs(d))), float(np.max(np.abs(d)))

    rb, mb, xb = stats(fresnel_power(mu, p_best))
    rs, ms, _ = stats(fresnel_power(mu, p_scene))
    rk, mk, _ = stats(fresnel_schlick(mu, n))
    return FresnelFit(weighting=weighting, ior=float(n), p_best=p_best, rms_best=rb, mean_abs_best=mb,
                      max_abs_best=xb, p_scene=float(p_scene), rms_scene=rs, mean_abs_scene=ms,
                      rms_schlick=rk, mean_abs_schlick=mk, mean_f_exact=float(np.sum(w * fe)),
                      at_bound=best.at_bound, searched=best.searched)
