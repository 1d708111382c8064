"""Height queries: height, normal and surface velocity at arbitrary horizontal points, for every strategy.

The surface of a strategy is a map from rest points to displaced points, ``P(x0, z0, t)``
(:meth:`~realtime.waves.base.WaveStrategy.surface`). A query asks the inverse question: which surface
point lies above the horizontal point (x, z)? For height fields (flat, perlin, sines; spectrum with
``choppiness = 0``) the rest point is (x, z) itself. Where the surface also moves sideways (Gerstner,
GerstnerPerlin, choppy spectrum) the rest point x0 solves ``x0 + D(x0, t) = x`` with D the horizontal
displacement.

**Fast path** (default): the strategy's kernel (:mod:`realtime.query_kernels`: float32 waves with
float64 phases for the wave sums, the spectrum's own FFT grids of the time asked) and Newton on the
offset ``u = x0 - x`` from ``u = 0``, run by one of two backends (``query(..., backend=)``,
:func:`backend_of`): ``"drjit"`` (the default where Dr.Jit's LLVM backend is usable: the whole Newton
and the answer as one compiled kernel per call, :mod:`realtime.query_jit`, :func:`solve_jit`) or
``"numpy"`` (:func:`solve`, :func:`solve_blocks`; the fallback, and where the compiled Newton leaves
points open). Both evaluate the same float32 numbers and agree within the kernels' float32 budget::

    u <- u - M^-1 r,   r = u + D(x + u),   M = [B.x T.x; B.z T.z] = I + dD/dx0

with the analytic derivative M of the horizontal map (of the bilinear interpolant itself for the
spectrum), so the rest point converges quadratically (3-4 steps to 1e-6 m on the shipped seas; Crest's
fixed-point iteration ``x0 <- x - D(x0)`` converges only linearly, at rate up to ``|dD/dx0|``). A step
that does not reduce ``|r|_inf`` is halved up to :data:`DAMPING_HALVINGS` times (where the surface
folds, J < 0, several rest points land on x, and |det M| ~ 0 nearby); points still open after
:data:`STALL_ITER` steps start again from a 5 x 5 grid of offsets within the displacement bound
(:func:`restarts`: Gerstner loops with ``steepness_mode = break`` trap Newton from u = 0 at ~1 % of
their points; the compiled backend hands such points to the numpy path). The numpy backend takes the
points in blocks of :data:`CHUNK` (the work arrays stay in the L2 cache), on ``workers`` threads
(numpy's ufuncs release the GIL; default :data:`WORKERS`); the compiled one runs on Dr.Jit's pool.
**Convergence criterion**: ``|P_h(x0) - x|_inf <= tol`` per point, :func:`fast_tol`: 1e-6 m in
float32, raised to ``4 eps32 H`` for large displacements (H the strategy's horizontal offset bound:
the residual is a float32 sum of terms up to H), ``max(1e-7 m, 16 eps |x|)`` for float64 strategies.
The float32 error of the answers is stated in :mod:`realtime.query_kernels` (``(4 + n) eps32 sum a`` for
n waves) and tested against the reference path (``tests/test_query.py``).

**Height fields without a wave set** (flat water, Perlin noise): no inversion; the fast path is
:func:`realtime.query_kernels.height_field`, their surface at the points in their own dtype (as the
mesh), Perlin's octave cells split in float64 so that far points keep their sub-cell position; on
the drjit backend Perlin's octave sum is one compiled kernel (:func:`realtime.query_jit.perlin_field`,
the same arithmetic), on numpy
:data:`realtime.query_kernels.HEIGHT_FIELD_WORKERS` threads.

**Reference path** (``exact=True``, :func:`invert`): the strategy's own ``surface`` evaluated in float64 (:func:`precise`: the same waves;
for GerstnerPerlin the exact Gerstner sum its float32 shader twin approximates), one fixed-point step
(:data:`FIXED_POINT_STEPS`) then damped Newton, to ``tol = max(1e-7 m, 16 eps |x|)``.

Points that do not meet the tolerance within ``max_iter`` iterations (per start) are reported
(:attr:`QueryResult.converged`; :func:`query` raises :class:`QueryError` unless ``strict=False``),
never returned silently. Both paths agree with the Frame's float32 mesh at its vertices to <= 1e-5 m
for meshes within ~100 m of the origin (``ulp(|x|) / 2`` times the slope is the mesh's own rounding).

**Velocity** is the time derivative of the displaced position at the fixed rest point (the water
particle's velocity in the Lagrangian strategies): analytic for the wave-set strategies (sines:
``dy/dt = -sum a omega cos(theta)``; Gerstner and GerstnerPerlin: ``dx/dt = sum a omega D.x
cos(theta)``, ``dy/dt = sum a omega sin(theta)``, ``dz/dt = sum a omega D.z cos(theta)``, theta =
k D.x0 - omega t + phi) and for the spectrum (its velocity fields); a central difference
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
DAMPING_HALVINGS = 6  # a Newton step that does not reduce |P_h(x0) - x|_inf is halved up to 6 times
ULPS = 16.0  # ... raised to ULPS x eps |x| for far points (eps of float64)
TOL_FLOOR32 = 1e-6  # m, the fast kernels' horizontal tolerance in float32 (query_kernels.py)
ULPS32 = 4.0  # ... raised to ULPS32 x eps32 x the horizontal offset bound
EPS = float(np.finfo(np.float64).eps)
DET_MIN = 1e-6  # the fast path's |det M| at or below which the Newton step is r itself (a fixed-point step)
CHUNK = 16384  # points per block: a block's (waves, points) float32 arrays stay in the 2 MB L2
STALL_ITER = 12  # Newton steps per start before the fast path tries the next start (restarts())
BACKENDS = ("auto", "drjit", "numpy")  # query(backend=...): backend_of()
AUTO_MIN_POINTS = 2000  # "auto" takes numpy for wave sums below this many points: the compiled call costs
# ~0.5-0.9 ms however few (tracing); same-run crossovers at load 1.6: sines ~4000 points, Gerstner ~1000
# (the spectrum's compiled path is faster at any count: 1.4 ms against 9.6 ms at 4 points)
WORKERS = 1  # threads over the numpy kernels' blocks (numpy's ufuncs release the GIL): 2 were slower in CPU
# and wall time at load 4-5 on the 2 shared cores (ocean-ref bench strategies); workers=2 for an idle machine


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
        x1 = x0a - step
        sa = strategy.surface(x1[:, 0], x1[:, 1], t)
        pa, na = np.asarray(sa.positions, np.float64), np.asarray(sa.normals, np.float64)
        Ba, Ta = np.asarray(sa.binormals, np.float64), np.asarray(sa.tangents, np.float64)
        r1 = pa[:, [0, 2]] - xa
        if it > FIXED_POINT_STEPS:  # damped Newton: halve the steps that do not reduce the residual
            r_old = ra_max[open_] if not open_.all() else ra_max
            for _ in range(DAMPING_HALVINGS):  # (where the surface folds, J < 0, or |det M| ~ 0)
                worse = np.flatnonzero(np.maximum(np.abs(r1[:, 0]), np.abs(r1[:, 1])) >= r_old)
                if worse.size == 0:
                    break
                step[worse] *= 0.5
                x1[worse] = x0a[worse] - step[worse]
                sw = strategy.surface(x1[worse, 0], x1[worse, 1], t)
                pa[worse], na[worse] = sw.positions, sw.normals
                Ba[worse], Ta[worse] = sw.binormals, sw.tangents
                r1[worse] = pa[worse][:, [0, 2]] - xa[worse]
        x0a, ra = x1, r1
        pos[idx], nrm[idx], x0[idx] = pa, na, x0a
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


def kernel(strategy, t: float, *, with_velocity: bool = True):
    """The fast evaluator (:mod:`realtime.query_kernels`) of ``strategy`` at ``t``, or None for the
    strategies without one (flat water, Perlin noise: height fields, answered by
    :func:`realtime.query_kernels.height_field`). Sum-of-waves strategies (their current :meth:`wave_set`; GerstnerPerlin's exact Gerstner
    sum) and the spectral ocean (its own grids of time t)."""
    from .query_kernels import SpectrumKernel, WaveSumKernel

    if hasattr(strategy, "cascades") and hasattr(strategy, "fields"):
        return SpectrumKernel(strategy, t, with_velocity=with_velocity)
    w = strategy.wave_set()
    if w is None:
        return None
    return WaveSumKernel(w, t, horizontal=bool(getattr(strategy, "moves_horizontally", False)),
                         with_velocity=with_velocity)


def fast_tol(kern, xz, tol=None) -> np.ndarray:
    """Per-point horizontal tolerance (m) of a kernel's inversion: ``tol`` (default
    :data:`TOL_FLOOR` in float64, :data:`TOL_FLOOR32` in float32), raised to :data:`ULPS` eps |x| for
    far points (float64) or to :data:`ULPS32` eps32 H (float32: the residual ``u + D`` is a float32
    sum of terms up to H = ``kern.offset``, the bound on the horizontal displacement at t)."""
    if np.dtype(kern.dtype) == np.float64:
        return np.maximum(TOL_FLOOR if tol is None else float(tol),
                          ULPS * EPS * np.maximum(np.abs(xz).max(axis=1), 1.0))
    floor = TOL_FLOOR32 if tol is None else float(tol)
    eps32 = float(np.finfo(np.float32).eps)
    # one value for every point: a read-only broadcast (no per-point memory to fill)
    return np.broadcast_to(np.float64(max(floor, ULPS32 * eps32 * kern.offset)), (len(xz),))


def backend_of(backend: str = "auto") -> str:
    """The kernel backend a query uses: ``"drjit"`` (:mod:`realtime.query_jit`, the default where
    Dr.Jit's LLVM backend is usable: :func:`realtime.query_jit.available`) or ``"numpy"``
    (:mod:`realtime.query_kernels`). ``"drjit"`` where it is not usable raises :class:`QueryError`."""
    if backend not in BACKENDS:
        raise QueryError(f"unknown query backend {backend!r}; allowed: {', '.join(BACKENDS)}")
    if backend == "numpy":
        return "numpy"
    from .query_jit import available

    if available():
        return "drjit"
    if backend == "drjit":
        raise QueryError("query backend 'drjit' is not usable here (Dr.Jit's LLVM backend needs "
                         "libLLVM >= 16); use backend='numpy' or 'auto'")
    return "numpy"


def query(strategy, xz, t: float, *, tol=None, max_iter: int = 40, with_velocity: bool = True,
          strict: bool = True, exact: bool = False, workers: int | None = None,
          backend: str = "auto") -> QueryResult:
    """Height, normal and velocity of ``strategy``'s surface above the points ``xz`` (N, 2) at ``t``.

    Parameters
    ----------
    strategy : a :class:`~realtime.waves.base.WaveStrategy` (its current waves).
    xz : (N, 2) horizontal points (x, z) in metres (a single (2,) point is accepted).
    t : time (s).
    tol : horizontal tolerance (m); default :func:`fast_tol` (1e-6 m, float32 kernels) or ``1e-7``
        (the exact path and float64 strategies), raised far away or for large displacements.
    max_iter : iteration cap of the inversion (the fast path: per start, at most :data:`STALL_ITER`).
    with_velocity : also compute the velocity (else zeros).
    strict : raise :class:`QueryError` when some point does not converge.
    exact : False (default): the strategy's fast kernel (:func:`kernel`; float32 waves with
        float64 phases, the spectrum's own FFT grids); True: the float64 reference path (the
        float64 twin :func:`precise` evaluated by :func:`invert`; ~10-30x slower). Flat water and
        Perlin noise (height fields) take :func:`realtime.query_kernels.height_field` (their own
        dtype, as the mesh; no inversion), or the float64 twin with ``exact``.
    workers : threads: numpy, over the blocks of :data:`CHUNK` points (default :data:`WORKERS`);
        drjit, the size of Dr.Jit's thread pool for this call (default: the pool as it is, one
        thread per core unless set otherwise; the pool is global, so it is set and restored).
    backend : ``"auto"`` (default: ``"drjit"`` where usable, else ``"numpy"``, :func:`backend_of`;
        numpy also for wave sums at fewer than :data:`AUTO_MIN_POINTS` points, where it is faster),
        ``"drjit"`` (one fused compiled kernel per call, :mod:`realtime.query_jit`) or ``"numpy"``
        (:mod:`realtime.query_kernels`); both run the same inversion to the same tolerances. The
        exact path does not depend on it (nor imports Dr.Jit for it).

    Raises
    ------
    QueryError
        Bad points (shape, NaN), an unknown or unusable ``backend``, or non-convergence with
        ``strict``.
    """
    xz = _as_points(xz)
    t = float(t)
    if backend not in BACKENDS:
        raise QueryError(f"unknown query backend {backend!r}; allowed: {', '.join(BACKENDS)}")
    if workers is not None and not int(workers) >= 1:
        raise QueryError(f"workers must be >= 1; got {workers}")
    kern = None if exact else kernel(strategy, t, with_velocity=with_velocity)
    field = None
    if kern is None and not exact:  # flat water, Perlin noise: the surface above x is at x itself
        from .query_kernels import height_field

        x, z = np.ascontiguousarray(xz[:, 0]), np.ascontiguousarray(xz[:, 1])
        jit = strategy.name == "perlin" and backend_of(backend) == "drjit"
        field = height_field(strategy, x, z, t, workers, jit=jit)
    if field is not None:
        pos, n = field
        x0, it = xz.copy(), 0
        res, tol_pts = np.zeros(len(xz)), np.full(len(xz), TOL_FLOOR if tol is None else float(tol))
        v = velocity(precise(strategy), x, z, t) if with_velocity else None
    elif kern is None:
        strategy = precise(strategy)
        x0, pos, n, res, ok, it, tol_pts = invert(strategy, xz, t, tol=tol, max_iter=max_iter)
        v = velocity(strategy, x0[:, 0], x0[:, 1], t) if with_velocity else None
        n = n / np.linalg.norm(n, axis=1, keepdims=True)
    else:
        tol_pts = fast_tol(kern, xz, tol)
        from .query_kernels import WaveSumKernel

        if backend == "auto" and len(xz) < AUTO_MIN_POINTS and isinstance(kern, WaveSumKernel):
            use = "numpy"  # few points on a wave sum: the compiled call's fixed cost (its trace) is more
        else:  # (Dr.Jit is imported only here, where the compiled path may run)
            use = backend_of(backend)
        if use == "drjit" and len(xz):
            x0, pos, n, v, res, it = solve_jit(kern, strategy, t, xz, tol_pts, max_iter, workers)
        else:
            x, z = np.ascontiguousarray(xz[:, 0]), np.ascontiguousarray(xz[:, 1])
            u, pos, n, v, res, it = solve_blocks(kern, x, z, tol_pts, max_iter,
                                                 WORKERS if workers is None else workers)
            x0 = xz + u.T.astype(np.float64)
            n = n / np.linalg.norm(n, axis=1, keepdims=True)
    ok = res <= tol_pts
    if strict and not ok.all():
        bad = np.flatnonzero(~ok)
        within = f"{max_iter} iterations"
        if kern is not None:
            starts = 1 + len(restarts(kern.offset, 1))
            within = f"{min(max_iter, STALL_ITER)} iterations from each of {starts} starts"
        raise QueryError(f"height query did not converge at {bad.size} of {len(xz)} points within "
                         f"{within} (largest residual {res[bad].max():.3g} m at "
                         f"x, z = {xz[bad[0], 0]:g}, {xz[bad[0], 1]:g}; strategy '{strategy.name}', "
                         f"t = {t:g} s)")
    v = np.zeros((len(xz), 3)) if v is None else v
    return QueryResult(position=pos, height=np.ascontiguousarray(pos[:, 1]), normal=n, velocity=v, rest=x0,
                       residual=res, converged=ok, iterations=it, tol=tol_pts)






def _newton_step(kern, rows, r):
    """``M^-1 r`` with M the kernel's 2x2 derivative of the horizontal map (r where |det M| ~ 0)."""
    bx, bz, tx, tz = kern.jacobian(rows)
    det = bx * tz - tx * bz
    ok = np.abs(det) > DET_MIN
    if ok.all():
        inv = 1 / det
        return np.stack([(tz * r[0] - tx * r[1]) * inv, (bx * r[1] - bz * r[0]) * inv])
    det = np.where(ok, det, 1)
    return np.where(ok, np.stack([(tz * r[0] - tx * r[1]) / det, (bx * r[1] - bz * r[0]) / det]), r)


def solve(kern, x, z, tol, max_iter: int, u0=None):
    """Damped Newton on the offsets u = x0 - x of a :mod:`realtime.query_kernels` kernel.

    Returns (u (2, N) in the kernel's dtype, rows (K, N) at the rest points x + u, residual (N,),
    iterations). Starts at u = 0 (or ``u0``); each step ``u <- u - M^-1 r``, ``r = u + D(x + u)``, is
    halved up
    to :data:`DAMPING_HALVINGS` times where it does not reduce ``|r|_inf``. Converged points keep
    their rest point (their step is 0, so re-evaluating them changes nothing) and leave the working
    set once half of it has converged.
    """
    from .query_kernels import Workspace

    ws = Workspace()
    ctx = kern.prepare(x, z)
    N = len(x)
    u = np.zeros((2, N), kern.dtype) if u0 is None else np.array(u0, kern.dtype)
    rows = kern.evaluate(ctx, None if u0 is None else u, ws)
    res = np.zeros(N)
    if not kern.horizontal:
        return u, rows, res, 0
    idx = None  # None: the working set is every point (no copies)
    ua, ra, ta, ca = u, rows, tol, ctx
    d = kern.displacement(ra)
    r = np.stack([u[0] + d[0], u[1] + d[1]])
    rmax = np.abs(r).max(axis=0)
    it = 0
    while True:
        open_ = rmax > ta
        n_open = int(np.count_nonzero(open_))
        if n_open == 0 or it >= max_iter:
            break
        if 2 * n_open < open_.size:  # compact: write the converged points back, keep the open ones
            if idx is None:
                idx = np.arange(N)
            done = ~open_
            u[:, idx[done]], rows[:, idx[done]], res[idx[done]] = ua[:, done], ra[:, done], rmax[done]
            idx = idx[open_]
            ua, ra, ta, ca, r, rmax = (v[..., open_] for v in (ua, ra, ta, ca, r, rmax))
            open_ = np.ones(idx.size, bool)
        it += 1
        step = _newton_step(kern, ra, r)
        if n_open < open_.size:
            step *= open_  # the converged points stay where they are
        u1 = ua - step
        r1_rows = kern.evaluate(ca, u1, ws)
        d = kern.displacement(r1_rows)
        r1 = np.stack([u1[0] + d[0], u1[1] + d[1]])
        r1max = np.abs(r1).max(axis=0)
        for _ in range(DAMPING_HALVINGS):  # where the surface folds (J < 0) or |det M| ~ 0
            worse = np.flatnonzero((r1max >= rmax) & open_)
            if worse.size == 0:
                break
            step[:, worse] *= 0.5
            u1[:, worse] = ua[:, worse] - step[:, worse]
            rw = kern.evaluate(ca[..., worse], u1[:, worse], ws)
            r1_rows[:, worse] = rw
            dw = kern.displacement(rw)
            r1[:, worse] = np.stack([u1[0, worse] + dw[0], u1[1, worse] + dw[1]])
            r1max[worse] = np.abs(r1[:, worse]).max(axis=0)
        ua, ra, r, rmax = u1, r1_rows, r1, r1max
    if idx is None:
        return ua, ra, rmax.astype(np.float64), it
    u[:, idx], rows[:, idx], res[idx] = ua, ra, rmax
    return u, rows, res, it


def solve_jit(kern, strategy, t: float, xz, tol, max_iter: int, workers: int | None = None):
    """The inversion and the answer as one compiled kernel (:mod:`realtime.query_jit`), the points
    it leaves open (folds) then solved by the numpy path with its restarts (:func:`solve_blocks`).

    Returns (rest points (N, 2), positions (N, 3), unit normals (N, 3), velocity (N, 3) or None,
    residual (N,), iterations (the most any point used))."""
    from .query_jit import compiled, thread_pool

    cap = min(max_iter, STALL_ITER)
    with thread_pool(workers):
        x0, pos, nrm, vel, res, steps = compiled(kern, strategy, t).run(xz, tol, cap, DAMPING_HALVINGS)
    it = int(steps.max()) if steps.size else 0
    bad = np.flatnonzero(res > tol)
    if bad.size:  # where Newton from u = 0 stalled: the numpy path from u = 0, then its restarts
        x0, pos, nrm, res = (np.array(a) for a in (x0, pos, nrm, res))  # writable copies
        vel = None if vel is None else np.array(vel)
        ub, pb, nb, vb, rb, itb = solve_blocks(kern, xz[bad, 0].copy(), xz[bad, 1].copy(), tol[bad],
                                               max_iter, 1)
        won = rb < res[bad]
        w = bad[won]
        x0[w] = xz[w] + ub[:, won].T.astype(np.float64)
        pos[w] = pb[won]
        nrm[w] = nb[won] / np.linalg.norm(nb[won], axis=1, keepdims=True)
        res[w] = rb[won]
        if vel is not None:
            vel[w] = vb[won]
        it = max(it, itb)
    return x0, pos, nrm, vel, res, it


_POOLS: dict = {}


def worker_pool(workers: int):
    """A thread pool of ``workers`` threads, made once per size (the numpy backend's blocks and the
    height fields' parts, :func:`realtime.query_kernels.height_field`, share it)."""
    if workers not in _POOLS:
        from concurrent.futures import ThreadPoolExecutor

        _POOLS[workers] = ThreadPoolExecutor(workers, thread_name_prefix="ocean-query")
    return _POOLS[workers]


def restarts(offset: float, n_bad: int):
    """Starting offsets u0 for the points where Newton from u = 0 did not converge: a 5 x 5 grid over
    the square ``|u| <= offset`` (every rest point lies in it), nearest to 0 first."""
    if n_bad == 0 or not offset > 0:
        return []
    g = np.linspace(-1.0, 1.0, 5) * float(offset)
    pts = np.stack(np.meshgrid(g, g), -1).reshape(-1, 2)
    pts = pts[np.argsort(np.hypot(pts[:, 0], pts[:, 1]), kind="stable")][1:]  # 0 was the first try
    return list(pts)


def solve_blocks(kern, x, z, tol, max_iter: int, workers: int = WORKERS):
    """:func:`solve` and the kernel's answer over blocks of :data:`CHUNK` points, on ``workers`` threads.

    Returns (u (2, N), positions (N, 3), normals (N, 3) unnormalised, velocity (N, 3) or None,
    residual (N,), iterations (the most any block used))."""
    N = len(x)
    blocks = [slice(i, min(i + CHUNK, N)) for i in range(0, N, CHUNK)] or [slice(0, 0)]

    cap = min(max_iter, STALL_ITER)  # Newton converges within a few steps or has stalled (a fold)

    def work(b):
        u, rows, res, it = solve(kern, x[b], z[b], tol[b], cap)
        bad = np.flatnonzero(res > tol[b])
        for start in restarts(kern.offset, bad.size):  # where Newton from u = 0 stalled (folds)
            if bad.size == 0:
                break
            xb, zb, tb = x[b][bad], z[b][bad], tol[b][bad]
            u1, rows1, res1, it1 = solve(kern, xb, zb, tb, cap, np.repeat(start[:, None], bad.size, 1))
            won = res1 < res[bad]
            u[:, bad[won]], rows[:, bad[won]], res[bad[won]] = u1[:, won], rows1[:, won], res1[won]
            it = max(it, it1)
            bad = bad[res[bad] > tb]
        return (u, *kern.answer(x[b], z[b], u, rows), res, it)

    parts = list(worker_pool(workers).map(work, blocks) if workers > 1 and len(blocks) > 1 else map(work, blocks))
    if len(parts) == 1:
        return parts[0]
    u, pos, nrm, vel, res, it = zip(*parts, strict=True)
    return (np.concatenate(u, axis=1), np.concatenate(pos), np.concatenate(nrm),
            None if vel[0] is None else np.concatenate(vel), np.concatenate(res), max(it))


__all__ = ["QueryError", "QueryResult", "query", "backend_of", "kernel", "invert", "solve", "solve_blocks",
           "solve_jit", "velocity", "BACKENDS", "VELOCITY_STEP"]
