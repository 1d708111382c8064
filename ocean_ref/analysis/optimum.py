"""A global minimum of a smooth 1-D objective over a positive parameter, never silently at a bound.

The judge's fitted parameters (the Fresnel exponent ``p``, the fog density ``rho``) are minima of a
stated objective over a positive scale parameter. :func:`minimise_positive` finds the global minimum
on a search interval and says where it stands:

1. scan ``f`` on a log-spaced grid of the interval (the objectives vary on the scale of the parameter
   itself), plus the caller's ``given`` values (the scene's own parameter is always a candidate, so the
   result is never worse than it);
2. refine every local minimum of the scan with Brent's bounded method in ``log x`` between its grid
   neighbours (multiple starts: an objective with two valleys keeps the deeper one);
3. where the best point lies on an edge of the interval, widen that edge by :data:`WIDEN` and repeat,
   up to the hard ``limits``; a minimum still on an edge is reported ``at_bound`` ("lower" or
   "upper"): the objective keeps falling beyond every value searched, so the parameter is not
   determined by the data (only a bound on it is).

References
----------
.. [1] R. P. Brent, *Algorithms for Minimization without Derivatives*, Prentice-Hall, 1973, ch. 5.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np
from scipy.optimize import minimize_scalar

WIDEN = 30.0  # an edge that holds the minimum moves out by this factor per round
GRID = 160  # scan points per search interval
EDGE_REL = 1e-6  # a minimum within this relative distance of an edge is on it


@dataclass(frozen=True)
class Minimum:
    """The minimum found: ``x``, ``f(x)``, the interval finally searched and whether ``x`` is on its edge."""

    x: float
    fun: float
    searched: tuple[float, float]
    at_bound: str | None  # None, "lower" or "upper"


def _on_edge(x: float, lo: float, hi: float) -> str | None:
    if abs(math.log(x / lo)) <= EDGE_REL:
        return "lower"
    if abs(math.log(hi / x)) <= EDGE_REL:
        return "upper"
    return None


def minimise_positive(f: Callable[[float], float], interval: tuple[float, float], *,
                      limits: tuple[float, float] | None = None, given: Sequence[float] = (),
                      xatol: float = 1e-9) -> Minimum:
    """Global minimum of ``f(x)`` over ``x > 0``, searched on ``interval`` and widened up to ``limits``.

    Parameters
    ----------
    f : callable
        The objective, finite for every ``x`` in ``limits``.
    interval : (float, float)
        The first search interval, ``0 < lo < hi`` (extended to hold the ``given`` values).
    limits : (float, float), optional
        How far an edge holding the minimum may be widened (default: the interval, no widening).
    given : sequence of float
        Values that are candidates whatever the scan finds (the scene's own parameter).
    xatol : float
        Brent's tolerance in ``log x``.

    Returns
    -------
    Minimum
    """
    lo, hi = (float(v) for v in interval)
    lim_lo, lim_hi = (lo, hi) if limits is None else (float(v) for v in limits)
    if not 0 < lim_lo <= lo < hi <= lim_hi:
        raise ValueError(f"minimise_positive: need 0 < limits[0] <= lo < hi <= limits[1], got {interval} "
                         f"within {limits}")
    given = [float(g) for g in given if lim_lo <= g <= lim_hi]
    cand = [(float(f(g)), g) for g in given]
    # the interval holds the given values: a given point is never better than the scan around it
    lo, hi = min([lo, *given]), max([hi, *given])
    while True:
        grid = np.geomspace(lo, hi, GRID)
        vals = np.array([f(x) for x in grid], np.float64)
        cand += list(zip(vals.tolist(), grid.tolist(), strict=True))
        inner = (vals[1:-1] <= vals[:-2]) & (vals[1:-1] <= vals[2:])
        for j in np.flatnonzero(inner) + 1:  # every local minimum of the scan: one Brent start each
            res = minimize_scalar(lambda t: f(math.exp(t)), bounds=(math.log(grid[j - 1]), math.log(grid[j + 1])),
                                  method="bounded", options={"xatol": xatol})
            cand.append((float(res.fun), float(math.exp(res.x))))
        fun, x = min(cand)
        edge = _on_edge(x, lo, hi)
        if edge == "lower" and lo > lim_lo:
            lo = max(lo / WIDEN, lim_lo)
        elif edge == "upper" and hi < lim_hi:
            hi = min(hi * WIDEN, lim_hi)
        else:
            return Minimum(x, fun, (lo, hi), edge)


def refit_intervals(fit: Callable[[np.ndarray], Sequence[float]], n_passes: int, *,
                    groups: int | None = None, spp: int | None = None) -> list:
    """The 95 % interval of each component of a fit, from refits with one group of passes left out.

    ``fit(keep)`` refits from the passes ``keep`` (indices; it recombines them itself, so paired renders
    leave out the same passes) and returns the fitted vector. The values are those of the fit on every
    pass; the half-widths the jackknife's (:func:`ocean_ref.metrics.intervals.jackknife`) of each
    component over the groups of :func:`~ocean_ref.metrics.intervals.pass_groups`.
    """
    from ..metrics.intervals import jackknife, pass_groups

    everything = np.arange(n_passes)
    full = np.asarray(fit(everything), np.float64)
    gs = pass_groups(n_passes, groups)
    loo = np.array([fit(np.setdiff1d(everything, g)) for g in gs] if len(gs) > 1 else [], np.float64)
    method = f"jackknife refits over {len(gs)} groups of {n_passes} passes"
    return [jackknife(full[i], loo[:, i] if loo.size else [], n_passes, spp=spp, method=method)
            for i in range(full.size)]
