"""The constant deep-water colour that explains a physical water body best: a weighted least-squares mean.

With the emitter model of the twin the water's radiance is linear in the constant colour ``C``: the
transmitted part of a pixel is ``T C`` with ``T = 1 - F`` (the exact Fresnel transmittance of the
matched reference), so a render made with the scene's ``C_0`` gives every other ``C`` as

.. math:: L_{emit}(C) = L_{emit}(C_0) + T\\,(C - C_0).

The colour closest to the medium render ``L_med`` minimises, per channel ``k``, the weighted squared
residual over the water pixels ``j`` (the stated objective)

.. math:: S_k(C_k) = \\sum_j w_{jk}\\,[L_{emit,jk}(C_0) + T_j (C_k - C_{0k}) - L_{med,jk}]^2,

a quadratic whose minimum is a weighted mean in closed form,

.. math:: C_k^* = C_{0k} + \\frac{\\sum_j w_{jk} T_j\\,\\Delta_{jk}}{\\sum_j w_{jk} T_j^2},
          \\qquad \\Delta = L_{med} - L_{emit}(C_0),

clipped at 0 (a colour is not negative; the constrained minimum of a 1-D quadratic is the clipped
unconstrained one, reported as ``at_bound``). The weights are the inverse variance of ``Delta`` per
pixel and channel (the paired passes' estimate, floored at its median over the water pixels so that a
pixel whose rare path never came up is not given infinite weight): a few sun-glint pixels whose noise
is orders of magnitude above the rest then no longer decide the colour (with equal weights they did,
so the fit jumped between seeds). ``S_k(C^*) <= S_k(C_0)`` by construction; both are reported.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass

import numpy as np

from ..errors import UsageError


@dataclass(frozen=True)
class DeepFit:
    colour: tuple[float, float, float]  # C*
    rms: float  # sqrt(sum w r^2 / sum w) at C*, over pixels and channels
    rms_given: float  # the same at the scene's C_0
    n_pixels: int
    at_bound: tuple[bool, bool, bool]  # channels whose unconstrained minimum is below 0 (clipped)

    def to_dict(self) -> dict:
        return asdict(self)


def variance_weights(variance: np.ndarray) -> np.ndarray:
    """``1 / max(v, median v)`` per channel over the pixels given (n, 3): inverse variance, floored."""
    v = np.asarray(variance, np.float64)
    v = np.where(np.isfinite(v), v, np.inf)
    floor = np.median(v, axis=0)
    return 1.0 / np.maximum(v, np.where(floor > 0, floor, 1e-30))


def fit_constant_colour(C0, transmittance: np.ndarray, L_emit: np.ndarray, L_med: np.ndarray,
                        weights: np.ndarray | None = None) -> DeepFit:
    """The constant colour ``C*`` of the module's weighted least squares.

    Parameters
    ----------
    C0 : array_like (3,)
        The deep colour of the emitter render.
    transmittance : ndarray (n,)
        ``1 - F`` per water pixel.
    L_emit, L_med : ndarray (n, 3)
        The emitter render (with ``C0``) and the medium render on those pixels.
    weights : ndarray (n, 3), optional
        Per pixel and channel (default 1; the experiment uses :func:`variance_weights`).
    """
    C0 = np.asarray(C0, np.float64)
    T = np.asarray(transmittance, np.float64)
    E, M = np.asarray(L_emit, np.float64), np.asarray(L_med, np.float64)
    if E.shape != M.shape or E.ndim != 2 or E.shape[1] != 3 or T.shape != E.shape[:1]:
        raise UsageError(f"fit_constant_colour: shapes {T.shape}, {E.shape}, {M.shape}; expected (n,), "
                         "(n, 3), (n, 3)")
    w = np.ones(E.shape) if weights is None else np.asarray(weights, np.float64)
    if E.shape[0] == 0 or not np.any(T > 0):
        raise UsageError("fit_constant_colour: no water pixel transmits light (1 - F > 0)")
    delta = M - E
    den = np.sum(w * (T * T)[:, None], axis=0)
    free = C0 + np.sum(w * T[:, None] * delta, axis=0) / den
    c = np.maximum(free, 0.0)

    def rms(colour):
        r = E + T[:, None] * (colour - C0) - M
        return float(np.sqrt(np.sum(w * r * r) / np.sum(w)))

    return DeepFit(tuple(float(x) for x in c), rms(c), rms(C0), int(E.shape[0]),
                   tuple(bool(x < 0) for x in free))
