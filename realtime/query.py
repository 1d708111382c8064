"""Height queries: height, normal and surface velocity at arbitrary horizontal points, for every strategy.

The surface of a strategy is a map from rest points to displaced points, ``P(x0, z0, t)``
(:meth:`~realtime.waves.base.WaveStrategy.surface`). A query asks the inverse question: which surface
point lies above the horizontal point (x, z)? For height fields (flat, perlin, sines; spectrum with
``choppiness = 0``) the rest point is (x, z) itself. Where the surface also moves sideways (Gerstner,
GerstnerPerlin, choppy spectrum) the rest point x0 solves ``x0 + D(x0, t) = x`` with D the horizontal
displacement, found as Crest does by the fixed-point iteration::

    x0 <- x - D(x0)          (start x0 = x)

which contracts where ``|dD/dx0| < 1`` (Gerstner's steepness cap ``sum k a <= Q < 1`` makes it a
contraction everywhere), but only linearly, at rate up to Q. After :data:`FIXED_POINT_STEPS` such
steps the points still outside the tolerance take Newton steps ``x0 <- x0 - M^-1 (P_h(x0) - x)``
with the 2x2 derivative ``M = [B.x T.x; B.z T.z]`` of the horizontal map that every Surface carries
(quadratic convergence where J > 0; also where a strongly choppy fixed point oscillates).
**Convergence criterion**: ``|P_h(x0) - x|_inf <= tol`` per point, ``tol = max(1e-7 m, 16 eps |x|)``
(float64 eps). Points that do not meet it within ``max_iter`` iterations are reported
(:attr:`QueryResult.converged`; :func:`query` raises :class:`QueryError` unless ``strict=False``),
never returned silently.

The query evaluates the strategy's own ``surface`` in float64 (:func:`precise`: the same waves; for
GerstnerPerlin the exact Gerstner sum its float32 shader twin approximates). The Frame's mesh is the
float32 rendering of that surface, so the two agree at the mesh vertices to the float32 rounding of
the vertices (``ulp(|x|) / 2`` times the slope, and the twin's phase rounding): <= 1e-5 m for meshes
within ~100 m of the origin (``tests/test_query.py``).

**Velocity** is the time derivative of the displaced position at the fixed rest point (the water
particle's velocity in the Lagrangian strategies): analytic for the wave-set strategies (sines:
``dy/dt = -sum a omega cos(theta)``; Gerstner and GerstnerPerlin: ``dx/dt = sum a omega D.x
cos(theta)``, ``dy/dt = sum a omega sin(theta)``, ``dz/dt = sum a omega D.z cos(theta)``, theta =
k D.x0 - omega t + phi, in float64) and for the spectrum (its velocity fields); a central difference
``(P(t + h) - P(t - h)) / 2h``, h = :data:`VELOCITY_STEP`, for Perlin noise (truncation
``~ (omega h)^2 / 6`` relative; < 1e-7 for its time scales); 0 for flat water. The wave set of the
life-cycle strategies is the current one (its fading over t is not differentiated).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .errors import OceanError

VELOCITY_STEP = 1e-3  # s, central difference step for strategies without an analytic velocity
TOL_FLOOR = 1e-7  # m, the horizontal tolerance of the inversion (float64)
FIXED_POINT_STEPS = 1  # Crest-style fixed-point steps (the first guess) before Newton
ULPS = 16.0  # ... raised to ULPS x eps |x| for far points (eps of float64)
EPS = float(np.finfo(np.float64).eps)


class QueryError(OceanError, ArithmeticError):
    """A height query did not converge at some points (the message says how many and how far off)."""


@dataclass(frozen=True, eq=False)
class QueryResult:
    """Answers of :func:`query` for N points (float64 arrays).

    ``position`` (N, 3) is the surface point found (its x, z equal the asked point within ``tol``),
    ``height`` (N,) its y, ``normal`` (N, 3) the unit normal, ``velocity`` (N, 3) dP/dt at the rest
    point, ``rest`` (N, 2) that rest point (x0, z0), ``residual`` (N,) ``|P_h(x0) - x|_inf`` (m),
    ``converged`` (N,) bool, ``iterations`` the iterations used.
    """

    position: np.ndarray
    height: np.ndarray
    normal: np.ndarray
    velocity: np.ndarray
    rest: np.ndarray
    residual: np.ndarray
    converged: np.ndarray
    iterations: int
    tol: np.ndarray


def _as_points(xz) -> np.ndarray:
    xz = np.asarray(xz, np.float64)
    if xz.ndim == 1 and xz.shape[0] == 2:
        xz = xz[None]
    if xz.ndim != 2 or xz.shape[1] != 2:
        raise QueryError(f"query points must be an (N, 2) array of (x, z); got shape {xz.shape}")
    if not np.isfinite(xz).all():
        raise QueryError("query points must be finite")
    return xz


def precise(strategy):
    """The float64 twin of ``strategy`` with the same waves (the strategy itself if it is float64).

    Life-cycle strategies share the original's life cycle (the same waves now and later); the
    GerstnerPerlin shader twin is float32 by design, its float64 twin is the Gerstner strategy's
    exact evaluation of the same wave set; the spectrum and Perlin noise are rebuilt from the same
    ``[waves]`` section (deterministic from the seed). Cached on the strategy.
    """
    if np.dtype(getattr(strategy, "dtype", np.float64)) == np.float64 or not hasattr(strategy, "cfg"):
        return strategy
    twin = getattr(strategy, "_query_twin", None)
    if twin is None:
        from .waves import STRATEGIES
        from .waves.gerstner import Gerstner

        cls = Gerstner if strategy.name == "gerstner_perlin" else STRATEGIES[strategy.name]
        twin = cls(strategy.cfg, dtype=np.float64)
        if hasattr(strategy, "life"):
            twin.life = strategy.life
        strategy._query_twin = twin
    if hasattr(strategy, "_now"):  # the spectrum's bounds follow the original's clock
        twin._now = strategy._now
    return twin


def invert(strategy, xz, t: float, *, tol=None, max_iter: int = 40):
    """Rest points x0 with ``P_h(x0, t) = xz`` (module docstring).

    Returns (x0 (N, 2), positions (N, 3), normals (N, 3), residual (N,), converged (N,), iterations,
    tol (N,)), the positions and normals those of the surface at x0.
    """
    xz = _as_points(xz)
    eps = np.finfo(np.dtype(getattr(strategy, "dtype", np.float64))).eps
    ulps = ULPS if eps == EPS else 4.0  # float32: positions are rounded to ~1 ulp of |x|
    tol = np.maximum(TOL_FLOOR if tol is None else float(tol),
                     ulps * eps * np.maximum(np.abs(xz).max(axis=1), 1.0))
    x0 = xz.copy()
    surf = strategy.surface(x0[:, 0], x0[:, 1], t)
    pos = np.array(surf.positions, np.float64)
    nrm = np.array(surf.normals, np.float64)
    n = len(xz)
    if not getattr(strategy, "moves_horizontally", strategy.horizontal_offset > 0.0):
        return x0, pos, nrm, np.zeros(n), np.ones(n, bool), 0, tol  # a height field: x0 = x
    res = np.zeros(n)
    # the unconverged points, compacted: index, target, rest point, residual, 2x2 derivative
    idx = np.arange(n)
    xa, x0a = xz, x0.copy()
    ra = pos[:, [0, 2]] - xa
    Ba, Ta = np.asarray(surf.binormals, np.float64), np.asarray(surf.tangents, np.float64)
    it = 0
    while True:
        ra_max = np.abs(ra).max(axis=1)
        res[idx] = ra_max
        open_ = ra_max > tol[idx]
        if not open_.any() or it >= max_iter:
            break
        if not open_.all():  # drop the converged points (their pos, nrm are already stored)
            idx, xa, x0a, ra, Ba, Ta = (v[open_] for v in (idx, xa, x0a, ra, Ba, Ta))
        it += 1
        if it <= FIXED_POINT_STEPS:
            step = ra  # fixed point: x0 <- x - D(x0) = x0 - (P_h(x0) - x)
        else:  # Newton with M = [[B.x, T.x], [B.z, T.z]]
            bx, bz, tx, tz = Ba[:, 0], Ba[:, 2], Ta[:, 0], Ta[:, 2]
            det = bx * tz - tx * bz
            ok = np.abs(det) > 1e-12
            det = np.where(ok, det, 1.0)
            step = np.where(ok[:, None], np.stack([(tz * ra[:, 0] - tx * ra[:, 1]) / det,
                                                   (-bz * ra[:, 0] + bx * ra[:, 1]) / det], -1), ra)
        x0a = x0a - step
        sa = strategy.surface(x0a[:, 0], x0a[:, 1], t)
        pa = np.asarray(sa.positions, np.float64)
        pos[idx], nrm[idx], x0[idx] = pa, sa.normals, x0a
        Ba, Ta = np.asarray(sa.binormals, np.float64), np.asarray(sa.tangents, np.float64)
        ra = pa[:, [0, 2]] - xa
    return x0, pos, nrm, res, res <= tol, it, tol


def velocity(strategy, x0, z0, t: float) -> np.ndarray:
    """(N, 3) dP/dt at the rest points (module docstring)."""
    x0 = np.asarray(x0, np.float64).reshape(-1)
    z0 = np.asarray(z0, np.float64).reshape(-1)
    if hasattr(strategy, "velocity"):  # the spectrum's analytic fields
        return np.asarray(strategy.velocity(x0, z0, t), np.float64)
    if strategy.name == "flat":
        return np.zeros((len(x0), 3))
    w = strategy.wave_set()
    if w is not None:
        theta = (np.outer(x0, w.k * w.direction[:, 0]) + np.outer(z0, w.k * w.direction[:, 1])
                 + np.mod(w.phase - w.omega * float(t), 2 * np.pi))
        aw = w.amplitude * w.omega
        s, c = np.sin(theta), np.cos(theta)
        if getattr(strategy, "moves_horizontally", False):  # Gerstner, GerstnerPerlin
            return np.stack([c @ (aw * w.direction[:, 0]), s @ aw, c @ (aw * w.direction[:, 1])], -1)
        return np.stack([np.zeros(len(x0)), -(c @ aw), np.zeros(len(x0))], -1)  # sines: y = sum a sin
    h = VELOCITY_STEP
    p1 = np.asarray(strategy.surface(x0, z0, t + h).positions, np.float64)
    p0 = np.asarray(strategy.surface(x0, z0, t - h).positions, np.float64)
    return (p1 - p0) / (2 * h)


def query(strategy, xz, t: float, *, tol=None, max_iter: int = 40, with_velocity: bool = True,
          strict: bool = True, exact: bool = True) -> QueryResult:
    """Height, normal and velocity of ``strategy``'s surface above the points ``xz`` (N, 2) at ``t``.

    Parameters
    ----------
    strategy : a :class:`~realtime.waves.base.WaveStrategy` (its current waves).
    xz : (N, 2) horizontal points (x, z) in metres (a single (2,) point is accepted).
    t : time (s).
    tol : horizontal tolerance (m), default ``1e-7`` (raised to 16 eps |x| far away).
    max_iter : iteration cap of the inversion.
    with_velocity : also compute the velocity (else zeros).
    strict : raise :class:`QueryError` when some point does not converge.
    exact : evaluate the float64 twin (:func:`precise`, default); False evaluates the strategy as
        it is (float32 on the per-frame path: ~4x faster for Gerstner, but each point only to the
        float32 rounding of its position, ``ulp(|x|)`` times the slope, and tol is raised to 4 ulp).

    Raises
    ------
    QueryError
        Bad points (shape, NaN), or non-convergence with ``strict``.
    """
    xz = _as_points(xz)
    if exact:
        strategy = precise(strategy)
    x0, pos, n, res, ok, it, tol_pts = invert(strategy, xz, float(t), tol=tol, max_iter=max_iter)
    if strict and not ok.all():
        bad = np.flatnonzero(~ok)
        raise QueryError(f"height query did not converge at {bad.size} of {len(xz)} points within "
                         f"{max_iter} iterations (largest residual {res[bad].max():.3g} m at "
                         f"x, z = {xz[bad[0], 0]:g}, {xz[bad[0], 1]:g}; strategy '{strategy.name}', t = {t:g} s)")
    n = n / np.linalg.norm(n, axis=1, keepdims=True)
    v = velocity(strategy, x0[:, 0], x0[:, 1], float(t)) if with_velocity else np.zeros((len(xz), 3))
    return QueryResult(position=pos, height=pos[:, 1].copy(), normal=n, velocity=v, rest=x0,
                       residual=res, converged=ok, iterations=it, tol=tol_pts)


__all__ = ["QueryError", "QueryResult", "query", "invert", "velocity", "VELOCITY_STEP"]
