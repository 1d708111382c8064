"""Least-squares fit of the thesis' exp2 fog to observed radiance.

The real-time shader mixes toward a constant colour ``c`` with the factor ``f = exp2(-d rho)``
(docs/design.md §3, ``d`` the distance to the eye, ``rho`` the fog density):

.. math:: L_{obs} = \\mathrm{mix}(c, L_{nofog}, f) = c\\,(1 - f) + L_{nofog}\\, f .

Given the radiance without fog and with a physical fog (or any observation), :func:`fit_exp2_fog`
finds the ``c`` (RGB) and ``rho`` that best explain it in least squares over the pixels. For fixed
``rho`` the model is linear in ``c``, with the closed form per channel

.. math:: c_k(\\rho) = \\frac{\\sum_j (1-f_j)(L_{obs,jk} - f_j L_{jk})}{\\sum_j (1-f_j)^2},

clipped at 0 (a colour is not negative), so only ``rho`` is searched (variable projection [1]_), by
:func:`~ocean_ref.analysis.optimum.minimise_positive`: a log-spaced scan with the given (scene's)
density among the candidates, Brent's method from every local minimum, the search interval widened
where the minimum sits on its edge. The fit is therefore never worse than the given fog on the same
objective (:attr:`FogFit.rms` <= :attr:`FogFit.rms_given`), and a density that is still on an edge
of the widest interval is reported (:attr:`FogFit.at_bound`) instead of being passed off as a fit.

References
----------
.. [1] G. H. Golub, V. Pereyra, "The differentiation of pseudo-inverses and nonlinear least squares
   problems whose variables separate", SIAM J. Numer. Anal. 10(2), 1973.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass

import numpy as np
from ..errors import UsageError
from .optimum import minimise_positive


def apply_exp2_fog(L: np.ndarray, d: np.ndarray, colour, density: float) -> np.ndarray:
    """``mix(colour, L, exp2(-d * density))`` per pixel (the shader's fog; ``d`` has L's shape minus RGB)."""
    f = np.exp2(-np.abs(np.asarray(d, np.float64)) * float(density))[..., None]
    return np.asarray(colour, np.float64) * (1.0 - f) + np.asarray(L, np.float64) * f


@dataclass(frozen=True)
class FogFit:
    colour: tuple[float, float, float]
    density: float
    rms: float  # sqrt(mean over pixels and channels of the squared residual) of the fit
    rms_given: float | None  # the same for the colour/density given as a starting point (the scene's)
    n_pixels: int
    identifiable: bool  # False when the distances are too short for the fog to be seen (1 - f ~ 0)
    at_bound: str | None = None  # "lower"/"upper": the density is on that edge of the widest search
    searched: tuple[float, float] | None = None  # the density interval finally searched (1/m)
    colour_at_zero: tuple[bool, bool, bool] = (False, False, False)  # channels clipped at c_k = 0

    def to_dict(self) -> dict:
        return asdict(self)


def _colour_for(rho, d, L, Lobs, w):
    f = np.exp2(-d * rho)
    g = 1.0 - f
    den = np.sum(w * g * g)
    c_free = np.sum((w * g)[:, None] * (Lobs - f[:, None] * L), axis=0) / max(den, 1e-300)
    # radiance is >= 0: each channel's objective is a 1-D quadratic in c_k, so the constrained
    # minimum is the unconstrained one clipped at 0
    c = np.maximum(c_free, 0.0)
    r = Lobs - c[None, :] * g[:, None] - f[:, None] * L
    return c, float(np.sum(w[:, None] * r * r)), den, c_free < 0


def fit_exp2_fog(L_nofog: np.ndarray, L_obs: np.ndarray, distance: np.ndarray,
                 mask: np.ndarray | None = None, weights: np.ndarray | None = None, *,
                 given: tuple | None = None, density_range: tuple[float, float] = (1e-7, 10.0),
                 density_limits: tuple[float, float] | None = None) -> FogFit:
    """Fog colour and density of ``L_obs = mix(c, L_nofog, exp2(-d rho))`` in least squares.

    Parameters
    ----------
    L_nofog, L_obs : ndarray (..., 3)
        Radiance without fog and the observed (fogged) radiance, same shape.
    distance : ndarray (...)
        Distance from the eye to the surface seen in each pixel (m).
    mask : ndarray (...) of bool, optional
        Pixels to fit (default: all with finite values and distance > 0).
    weights : ndarray (...), optional
        Per-pixel weights (e.g. inverse reference variance).
    given : (colour, density), optional
        A fog (the scene's) whose residual is reported beside the fit's.
    density_range : (float, float)
        First search interval of ``rho`` (1/m).
    density_limits : (float, float), optional
        How far the search may widen where the minimum is on an edge (default: ``density_range``).

    Returns
    -------
    FogFit
    """
    L = np.asarray(L_nofog, np.float64)
    O = np.asarray(L_obs, np.float64)
    d = np.asarray(distance, np.float64)
    if L.shape != O.shape or L.shape[-1] != 3 or L.shape[:-1] != d.shape:
        raise UsageError(f"fit_exp2_fog: shapes differ (L_nofog {L.shape}, L_obs {O.shape}, "
                         f"distance {d.shape}); expected (..., 3), (..., 3), (...)")
    m = np.isfinite(d) & (d > 0) & np.all(np.isfinite(L), -1) & np.all(np.isfinite(O), -1)
    if mask is not None:
        m &= np.asarray(mask, bool)
    w = np.ones(d.shape) if weights is None else np.asarray(weights, np.float64)
    m &= np.isfinite(w) & (w > 0)
    if not np.any(m):
        raise UsageError("fit_exp2_fog: no pixel to fit (every pixel masked, non-finite or at distance 0)")
    L, O, d, w = L[m], O[m], d[m], w[m]
    npx = int(d.size)
    sw = float(np.sum(w)) * 3.0

    obj = lambda r: _colour_for(r, d, L, O, w)[1]  # noqa: E731 - the objective of rho alone
    best = minimise_positive(obj, density_range, limits=density_limits,
                             given=() if given is None else (float(given[1]),))
    rho = best.x
    c, s, den, clipped = _colour_for(rho, d, L, O, w)
    identifiable = den / np.sum(w) > 1e-8
    rms_given = None
    if given is not None:
        gc, gr = given
        r = O - apply_exp2_fog(L, d, gc, gr)
        s_given = float(np.sum(w[:, None] * r * r))
        rms_given = float(np.sqrt(s_given / sw))
        if s_given < s:  # the given fog is the optimum to rounding (its colour is the closed form's)
            c, rho, s = np.asarray(gc, np.float64), float(gr), s_given
    return FogFit(colour=tuple(float(x) for x in c), density=rho, rms=float(np.sqrt(s / sw)),
                  rms_given=rms_given, n_pixels=npx, identifiable=bool(identifiable), at_bound=best.at_bound,
                  searched=best.searched, colour_at_zero=tuple(bool(k) for k in clipped))
