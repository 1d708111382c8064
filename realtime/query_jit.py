"""Compiled height queries: the whole damped Newton of :func:`realtime.query.solve` and the answer as
one fused Dr.Jit LLVM kernel per call (SIMD-vectorised over the points, run on Dr.Jit's thread pool).
The default backend of :func:`realtime.query.query` where it is usable (``backend="drjit"``).

The numpy kernels of :mod:`realtime.query_kernels` spend ~40 array passes per Newton step, each a
round trip through memory; here every point runs its own Newton in registers, so one kernel reads
the query points once and writes the answers once (and small copy kernels lay the (N, 3) outputs out
for numpy). The kernels take the numbers of a :mod:`realtime.query_kernels` kernel, so both backends
evaluate the same waves and grids:

* **Wave sums** (:class:`JitWaveSum`, from a :class:`~realtime.query_kernels.WaveSumKernel`): per
  wave ``theta_i = f32(reduce(k_i D_i.x + c_i)) + f32(k_i D_i).u``, the first term formed in float64
  and reduced to [-pi, pi] at every evaluation (the numpy kernel forms it once per query: the same
  value up to the float64 rounding of the reduction, fused here), the rest in float32 with Dr.Jit's
  ``sincos``; the rows are the numpy kernel's weights ``Ws``/``Wc`` on sin/cos. The error bound is the
  numpy kernel's ``(4 + n) eps32 sum a`` (``accuracy``): Dr.Jit's float32 sin/cos err by < 0.8 eps32
  (absolute, measured on 2e6 arguments within +-60 rad; numpy's by < 0.6 eps32), within the 2 ulp the
  bound allows. tests/test_query.py compares both backends with each other and with the float64
  reference.
* **Spectrum** (:class:`JitSpectrum`, from a :class:`~realtime.query_kernels.SpectrumKernel`): the
  strategy's own point-major grids ``(C, N, N, 8)`` of the time asked, read at the four corners of
  each point's cell by packet gathers (one 16-byte load per corner for the iterations, which need
  Dx, Dz; 32 bytes for the answer, whose cache lines the iterations have made hot), wrapped by
  ``& (N - 1)`` (no padded copy), the cell coordinates in float64 as in the numpy kernel; Newton uses
  the derivative of the bilinear interpolant, as the numpy kernel does.

**The inversion** is the numpy path's, per point: Newton from ``u = 0`` on ``r = u + D(x + u)``,
``u <- u - M^-1 r`` (``r`` itself where ``|det M| <= 1e-6``), a step that does not reduce
``|r|_inf`` halved up to :data:`realtime.query.DAMPING_HALVINGS` times (the last halving accepted),
at most ``min(max_iter, STALL_ITER)`` steps, until ``|r|_inf <= tol``. It is written as one
symbolic ``dr.while_loop`` whose every iteration is one evaluation (an equivalent formulation of
the numpy path's nested loops): an accepted evaluation becomes the new point and its Newton step the
next trial, a rejected one halves the trial step; the same evaluations in the same order, per point
(the numpy path stops a whole block at the iteration cap, which caps each point the same). A fixed,
unrolled count of evaluations with per-lane masking measured slower: 5 evaluations (the fewest that
left no point open on the default seas) took 1.24x (Gerstner) and 1.08x (spectrum) the loop's
kernel time, 4 left 1.4-1.6 % of the points open (1e5 points, 1 thread, load 2.5). Points
still open afterwards (folds: ~1 % of the points above a breaking Gerstner sea) go to the numpy
path with its restarts (:func:`realtime.query.solve_jit`), so the guarantees (converged flags,
:class:`~realtime.query.QueryError`, tolerances) are the numpy path's.

**No recompilation per call**: the wave numbers, phases, weights, grid scales, tolerance and the
iteration cap are kernel inputs (``dr.opaque`` scalars, arrays), never literals, and every input
array has one alignment (:data:`INPUT_ALIGN`), so a query at another time or of another sea with
the same structure (wave count and rows, cascades, dtype) replays the compiled kernel from Dr.Jit's
cache (tests/test_query.py checks ``dr.kernel_history``'s ``cache_hit`` and hashes). The first
call of a structure in a process traces and compiles (60-110 ms of LLVM time for 1e5 points,
``ocean-ref bench strategies``) or loads the kernel from Dr.Jit's disk cache (``~/.drjit``).

**Threads**: Dr.Jit's pool (default one thread per core); :func:`thread_pool` sets it for a call.

**Availability** (:func:`available`): Dr.Jit's LLVM backend with libLLVM >= :data:`MIN_LLVM_MAJOR`.
libLLVM 15 binds but aborts the process on ``llvm.minimum``/``maximum`` (docs/renderer-notes.md §8),
which the Newton's ``dr.maximum`` lowers to, so the version is checked first. Decided once per
process from ``dr.has_backend`` and ``dr.detail.llvm_version`` (no kernel is run to find out, so
nothing can abort); otherwise :func:`realtime.query.query` uses the numpy kernels. ``ocean_ref``
points Dr.Jit at the newest libLLVM >= 16 before it first imports drjit (ocean_ref/variant.py); a
program using :mod:`realtime` alone may set ``DRJIT_LIBLLVM_PATH`` itself.
"""

from __future__ import annotations

import contextlib
import math

import numpy as np

from .query import DET_MIN, QueryError
from .query_kernels import TWO_PI

MIN_LLVM_MAJOR = 16  # 15 aborts on llvm.minimum/maximum (docs/renderer-notes.md §8); 16-18 untested, 19
# measured good (also ocean_ref/variant.py's bound for the Mitsuba variants)
INPUT_ALIGN = 16  # bytes: the alignment of every input array (numpy's own), so one IR per structure

_STATE: dict = {}


def available() -> bool:
    """Whether the compiled backend can run here (decided once per process, module docstring)."""
    if "ok" not in _STATE:
        try:
            import drjit as dr

            ok = bool(dr.has_backend(dr.JitBackend.LLVM)) and dr.detail.llvm_version()[0] >= MIN_LLVM_MAJOR
        except (ImportError, AttributeError, RuntimeError):
            ok = False
        _STATE["ok"] = ok
    return _STATE["ok"]


@contextlib.contextmanager
def thread_pool(threads: int | None):
    """Dr.Jit's (global) pool at ``threads`` threads for the block, restored afterwards (None: as is)."""
    import drjit as dr

    if threads is None:
        yield
        return
    old = dr.thread_count()
    dr.set_thread_count(int(threads))
    try:
        yield
    finally:
        dr.set_thread_count(old)


class _Types:
    """Dr.Jit LLVM array types for a float dtype."""

    def __init__(self, dtype):
        import drjit as dr
        from drjit import llvm

        self.dr = dr
        self.F = llvm.Float if np.dtype(dtype) == np.float32 else llvm.Float64
        self.F32, self.F64, self.U, self.I = llvm.Float, llvm.Float64, llvm.UInt32, llvm.Int32
        f32 = np.dtype(dtype) == np.float32
        self.A4 = llvm.Array4f if f32 else llvm.Array4f64
        self.AX = llvm.ArrayXf if f32 else llvm.ArrayXf64


def _inputs(T, xz):
    """The query points (N, 2) as two Dr.Jit float64 arrays, gathered in the kernel from a view of
    the numpy memory (no copy unless it is not C-contiguous or not 16-byte aligned: the kernel's IR,
    hence its cache entry, depends on whether the packet load of a point's (x, z) is possible)."""
    xz = np.asarray(xz, np.float64)
    if not xz.flags.c_contiguous or xz.ctypes.data % INPUT_ALIGN:
        xz = _aligned(xz, INPUT_ALIGN).reshape(xz.shape)
    p = T.dr.gather(T.dr.llvm.Array2f64, T.F64(xz.reshape(-1)), T.dr.arange(T.U, len(xz)))
    return p.x, p.y


def _tol(T, F, tol):
    """The tolerance as a kernel input: one opaque scalar where it is the same at every point (the
    float32 kernels' :func:`realtime.query.fast_tol`), else an array."""
    tol = np.asarray(tol, np.float64)
    if tol.size and (tol.strides == (0,) or tol.min() == tol.max()):
        return T.dr.opaque(F, float(tol[0]))
    return F(_aligned(tol.astype(np.float32 if F is T.F32 else np.float64), INPUT_ALIGN))


def _newton(dr, T, evaluate, x, z, tol, cap, halvings: int, s_type):
    """The damped Newton loop (module docstring) around ``evaluate(u0, u1) -> (d0, d1, bx, bz, tx, tz)``
    (the horizontal displacement and the 2x2 derivative M at x + u). Returns u0, u1, |r|_inf, steps."""
    F, U = s_type, T.U
    zero = dr.zeros(F, dr.width(x))
    u0, u1, s0, s1 = zero, dr.zeros(F, dr.width(x)), dr.zeros(F, dr.width(x)), dr.zeros(F, dr.width(x))
    rmax = dr.full(F, math.inf, dr.width(x))
    acc = dr.zeros(U, dr.width(x))  # accepted evaluations: the first one, then one per Newton step
    h = dr.zeros(U, dr.width(x))  # halvings of the current step
    halv = dr.opaque(U, halvings)

    def cond(u0, u1, s0, s1, rmax, acc, h):
        return (rmax > tol) & (acc <= cap)

    def body(u0, u1, s0, s1, rmax, acc, h):
        v0, v1 = u0 - s0, u1 - s1
        d0, d1, bx, bz, tx, tz = evaluate(v0, v1)
        r0, r1 = v0 + d0, v1 + d1
        r1max = dr.maximum(dr.abs(r0), dr.abs(r1))
        take = ~(r1max >= rmax) | (h >= halv)
        det = bx * tz - tx * bz
        ok = dr.abs(det) > DET_MIN
        inv = dr.rcp(dr.select(ok, det, 1.0))
        n0 = dr.select(ok, (tz * r0 - tx * r1) * inv, r0)
        n1 = dr.select(ok, (bx * r1 - bz * r0) * inv, r1)
        u0, u1 = dr.select(take, v0, u0), dr.select(take, v1, u1)
        s0, s1 = dr.select(take, n0, s0 * 0.5), dr.select(take, n1, s1 * 0.5)
        rmax = dr.select(take, r1max, rmax)
        acc = dr.select(take, acc + 1, acc)
        h = dr.select(take, 0, h + 1)
        return u0, u1, s0, s1, rmax, acc, h

    u0, u1, s0, s1, rmax, acc, h = dr.while_loop((u0, u1, s0, s1, rmax, acc, h), cond, body,
                                                 labels=("u0", "u1", "s0", "s1", "rmax", "acc", "h"),
                                                 mode="symbolic")
    return u0, u1, rmax, acc


class JitWaveSum:
    """The compiled twin of a :class:`~realtime.query_kernels.WaveSumKernel` (module docstring)."""

    def __init__(self, kern):
        self.k = kern
        self.T = _Types(np.float32)

    def run(self, xz, tol, cap: int, halvings: int):
        """Newton and the answer at the points xz (N, 2) (float64 numpy), tolerance ``tol`` (N,) (m),
        at most ``cap`` Newton steps of at most ``halvings`` halvings each; returns :func:`_finish`'s."""
        T, k = self.T, self.k
        dr = T.dr
        X, Z = _inputs(T, xz)
        n = k.n
        op64 = lambda v: dr.opaque(T.F64, float(v))  # noqa: E731
        op32 = lambda v: dr.opaque(T.F32, float(v))  # noqa: E731
        kx = [op64(v) for v in k.kx]
        kz = [op64(v) for v in k.kz]
        c = [op64(v) for v in k.c]
        kx32 = [op32(v) for v in k.kx32[:, 0]]
        kz32 = [op32(v) for v in k.kz32[:, 0]]
        Ws = [[op32(v) for v in row] for row in k.Ws]
        Wc = [[op32(v) for v in row] for row in k.Wc]
        ks = len(k.Ws)
        inv2pi, twopi = op64(1.0 / TWO_PI), op64(TWO_PI)
        theta0 = []
        for i in range(n):  # the float64 reduced phases at the query point (float32 afterwards)
            th = dr.fma(kx[i], X, dr.fma(kz[i], Z, c[i]))
            theta0.append(T.F32(dr.fma(-dr.round(th * inv2pi), twopi, th)))

        def rows(u0, u1, names):
            """The rows ``names`` (sin rows and cos rows) at x + u."""
            out = {}
            for i in range(n):
                th = theta0[i] if u0 is None else dr.fma(kx32[i], u0, dr.fma(kz32[i], u1, theta0[i]))
                s, co = dr.sincos(th)
                for name in names:
                    j = k.row[name]
                    w, v = (Ws[j][i], s) if j < ks else (Wc[j - ks][i], co)
                    out[name] = w * v if name not in out else dr.fma(w, v, out[name])
            return out

        N = len(xz)
        tolv = _tol(T, T.F32, tol)
        if k.horizontal:
            def evaluate(v0, v1):
                r = rows(v0, v1, ("dx", "dz", "bx", "bz", "tz"))
                return r["dx"], r["dz"], r["bx"] + 1.0, r["bz"], r["bz"], r["tz"] + 1.0

            u0, u1, rmax, acc = _newton(dr, T, evaluate, X, Z, tolv, dr.opaque(T.U, cap), halvings, T.F32)
            names = list(k.row)
            r = rows(u0, u1, names)
            bx, by, bz, ty, tz = r["bx"] + 1.0, r["by"], r["bz"], r["ty"], r["tz"] + 1.0
            tx = bz
            pos = (X + T.F64(u0) + T.F64(r["dx"]), T.F64(r["y"]), Z + T.F64(u1) + T.F64(r["dz"]))
            nrm = (ty * bz - tz * by, tz * bx - tx * bz, tx * by - ty * bx)
            vel = (r["vx"], r["vy"], r["vz"]) if k.with_velocity else None
            steps = acc - 1
        else:
            r = rows(None, None, list(k.row))  # a height field: x0 = x, no inversion
            zero = dr.zeros(T.F32, N)
            pos = (X, T.F64(r["y"]), Z)
            nrm = (-r["hx"], zero + 1.0, -r["hz"])
            vel = (zero, r["vy"], zero) if k.with_velocity else None
            return _finish(dr, T, xz, X, Z, None, None, pos, nrm, vel, None, None)
        return _finish(dr, T, xz, X, Z, u0, u1, pos, nrm, vel, rmax, steps)


def _finish(dr, T, xz, X, Z, u0, u1, pos, nrm, vel, rmax, steps):
    """Evaluate every output in one kernel launch; return numpy views of Dr.Jit's float64 outputs
    (no copy): rest points (N, 2), positions (N, 3), unit normals (N, 3), velocity (N, 3) or None,
    residual (N,), steps (N,) (u, rmax, steps None for a height field: the rest point is x, zeros)."""
    from drjit import llvm

    A2, A3 = llvm.Array2f64, llvm.Array3f64
    n64 = [T.F64(c) for c in nrm]
    inv = dr.rsqrt(dr.fma(n64[0], n64[0], dr.fma(n64[1], n64[1], n64[2] * n64[2])))
    outs = [A3(*(T.F64(c) for c in pos)), A3(*(c * inv for c in n64))]
    outs.append(None if vel is None else A3(*(T.F64(c) for c in vel)))
    inverted = u0 is not None
    if inverted:
        outs += [A2(X + T.F64(u0), Z + T.F64(u1)), T.F64(rmax), T.U(steps)]
    dr.eval(*[o for o in outs if o is not None])
    pos, nrm, vel = (None if o is None else o.numpy().T for o in outs[:3])
    N = dr.width(X)
    if not inverted:
        return np.asarray(xz, np.float64), pos, nrm, vel, np.zeros(N), np.zeros(N, np.uint32)
    return outs[3].numpy().T, pos, nrm, vel, outs[4].numpy(), outs[5].numpy()


class JitSpectrum:
    """The compiled twin of a :class:`~realtime.query_kernels.SpectrumKernel` (module docstring)."""

    def __init__(self, kern, strategy, t: float):
        self.k = kern
        self.T = _Types(kern.dtype)
        self.scale = [float(s) for s in kern.scale[:, 0]]
        self.C, self.n = kern.C, kern.n
        self.grid, self.vel = _spectrum_tables(self.T, strategy, float(t), kern.with_velocity)

    def run(self, xz, tol, cap: int, halvings: int):
        """As :meth:`JitWaveSum.run`."""
        T, k = self.T, self.k
        dr, F, U = T.dr, T.F, T.U
        A4 = T.A4
        X, Z = _inputs(T, xz)
        N, n, C = len(xz), self.n, self.C
        scale = [dr.opaque(T.F64, s) for s in self.scale]
        scaleF = [dr.opaque(F, s) for s in self.scale]
        mask = dr.opaque(T.I, n - 1)
        nn = dr.opaque(T.I, n)
        base = [dr.opaque(T.I, c * n * n) for c in range(C)]

        def corners(v0, v1):
            """Per cascade: the point indices (C N^2 grid points) of the cell's four corners, wrapped
            by & (N - 1), and the cell fractions; the cell coordinates in float64."""
            Xc = X if v0 is None else X + T.F64(v0)
            Zc = Z if v1 is None else Z + T.F64(v1)
            out = []
            for c in range(C):
                gu, gv = Xc * scale[c], Zc * scale[c]
                cu, cv = dr.floor(gu), dr.floor(gv)
                fu, fv = F(gu - cu), F(gv - cv)
                i0, j0 = T.I(cu) & mask, T.I(cv) & mask
                i1, j1 = (i0 + 1) & mask, (j0 + 1) & mask
                r0, r1 = base[c] + j0 * nn, base[c] + j1 * nn
                out.append((U(r0 + i0), U(r0 + i1), U(r1 + i0), U(r1 + i1), fu, fv))
            return out

        def sample(fetch, cs, derivatives):
            """Sums over cascades of the bilinear samples of the values ``fetch(corner indices)`` (a
            list per corner) and, with ``derivatives``, of the interpolant's x0 and z0 derivatives."""
            val = gx = gz = None
            for c, (*idx, a, b) in enumerate(cs):
                f00, f10, f01, f11 = fetch(*idx)
                d0 = [q - p for p, q in zip(f00, f10, strict=True)]  # along x at row j
                d1 = [q - p for p, q in zip(f01, f11, strict=True)]  # along x at row j + 1
                lo = [dr.fma(d, a, p) for d, p in zip(d0, f00, strict=True)]
                dv = [dr.fma(d, a, p) - q for d, p, q in zip(d1, f01, lo, strict=True)]  # hi - lo
                v = [dr.fma(d, b, q) for d, q in zip(dv, lo, strict=True)]
                val = v if val is None else [p + q for p, q in zip(val, v, strict=True)]
                if derivatives:
                    ex = [dr.fma(q - p, b, p) * scaleF[c] for p, q in zip(d0, d1, strict=True)]
                    ez = [d * scaleF[c] for d in dv]
                    gx = ex if gx is None else [p + q for p, q in zip(gx, ex, strict=True)]
                    gz = ez if gz is None else [p + q for p, q in zip(gz, ez, strict=True)]
            return val, gx, gz

        def disp(*corner):  # (dx, dz) at the 4 corners, from the packets the answer reads (then hot)
            return [(lambda g: [g.y, g.z])(dr.gather(A4, self.grid, 2 * i)) for i in corner]

        def fields(*corner):  # eta, dx, dz, eta_x, eta_z, dx_x, dz_z, dx_z: one packet per corner
            out = []
            for i in corner:
                g = dr.gather(T.AX, self.grid, i, shape=(8, N))
                out.append([g[q] for q in range(8)])
            return out

        def vels(*corner):  # vy, vx, vz
            out = []
            for i in corner:
                g = dr.gather(A4, self.vel, i)
                out.append([g.x, g.y, g.z])
            return out

        tolv = _tol(T, F, tol)
        if k.horizontal:
            def evaluate(v0, v1):
                (dx, dz), (dxx, dzx), (dxz, dzz) = sample(disp, corners(v0, v1), True)
                return dx, dz, dxx + 1.0, dzx, dxz, dzz + 1.0

            u0, u1, rmax, acc = _newton(dr, T, evaluate, X, Z, tolv, dr.opaque(U, cap), halvings, F)
            steps = acc - 1
        else:
            u0 = u1 = None
            rmax = steps = None
        cs = corners(u0, u1)
        (eta, dx, dz, ex, ez, dxx, dzz, dxz), _, _ = sample(fields, cs, False)
        bx, by, bz = dxx + 1.0, ex, dxz  # B and T from the interpolated derivative fields, as the mesh's
        tx, ty, tz = dxz, ez, dzz + 1.0
        nrm = (ty * bz - tz * by, tz * bx - tx * bz, tx * by - ty * bx)
        if u0 is None:
            pos = (X + T.F64(dx), T.F64(eta), Z + T.F64(dz))
        else:
            pos = (X + T.F64(u0) + T.F64(dx), T.F64(eta), Z + T.F64(u1) + T.F64(dz))
        vel = None
        if self.vel is not None:
            vy, vx, vz = sample(vels, cs, False)[0]
            vel = (vx, vy, vz)
        return _finish(dr, T, xz, X, Z, u0, u1, pos, nrm, vel, rmax, steps)


ALIGN = 32  # bytes (float32; 64 for float64): Dr.Jit reads a point's 4 or 8 values with one packet load
# only from aligned tables (measured: numpy's 16-byte aligned buffers fell back to one gather per value)


def _aligned(a, align: int = ALIGN) -> np.ndarray:
    """A flat copy of ``a`` starting on an ``align``-byte boundary (Dr.Jit views it, no copy)."""
    a = np.asarray(a)
    buf = np.empty(a.size + align // a.itemsize, a.dtype)
    off = (-buf.ctypes.data % align) // a.itemsize
    out = buf[off:off + a.size]
    out.reshape(a.shape)[...] = a
    return out


def _spectrum_tables(T, strategy, t: float, with_velocity: bool):
    """The Dr.Jit tables of the spectral ocean at t: its 8 fields per grid point (C, N, N, 8: the
    iterations read the packet of eta, Dx, Dz, eta_x, the answer both packets, so its cache lines are
    hot) and the velocities (C, N, N, 4); cached on the strategy for the time of its cached grids.
    Dr.Jit views the numpy memory (no copy; an :data:`ALIGN`-aligned copy where the grids are not
    aligned), so the cache is keyed by the time: the strategy may reuse the buffer for another."""
    g = strategy._grids(t)  # (C, N, N, 8) point-major, cached by the strategy for the time t
    key = (t, id(g), g.dtype)
    align = ALIGN * g.itemsize // 4
    cache = getattr(strategy, "_query_jit_tables", None)
    if cache is None or cache[0] != key:
        g8 = g.reshape(-1) if g.flags.c_contiguous and g.ctypes.data % align == 0 else _aligned(g, align)
        cache = strategy._query_jit_tables = [key, g8, T.F(g8), None]
    if with_velocity and cache[3] is None:
        v = _aligned(strategy.velocity_fields(t), align)  # (C, N, N, 4): vy, vx, vz, 0
        cache[3] = (v, T.F(v))
    return cache[2], (cache[3][1] if with_velocity else None)


def compiled(kern, strategy, t: float):
    """The compiled twin of a numpy query kernel, or None if the kernel has none."""
    from .query_kernels import SpectrumKernel, WaveSumKernel

    if isinstance(kern, WaveSumKernel):
        return JitWaveSum(kern)
    if isinstance(kern, SpectrumKernel):
        return JitSpectrum(kern, strategy, t)
    return None


PERLIN_ROWS = 12  # rows of the plane's per-cell table (realtime.noise._slice_table)
PERLIN_CELLS = 256 * 256


def perlin_field(strategy, x, z, t: float, threads: int | None = None):
    """Perlin noise's height field at the points, compiled: ``(H, H_x, H_z)`` float32 numpy arrays.

    The numpy path's arithmetic (:class:`realtime.noise.SlicePoints` and its ``_block``, summed over
    the octaves as :func:`realtime.query_kernels.height_field` does) in one kernel: per octave the
    coordinates ``x f`` in float64, split there into cell and fraction, the fraction in float32; the 12
    per-cell values of the plane's table (the z-folded corner functions at ``t``) gathered, the quintic
    fade and its derivative, the two lerps and their gradient. The octaves' amplitudes and frequencies
    are kernel inputs (no recompilation per scene), the table a Dr.Jit copy cached for the time.
    """
    import drjit as dr
    from drjit import llvm

    from .noise import _slice_table

    dt = np.dtype(strategy.dtype)
    if dt != np.float32:
        raise QueryError(f"the compiled Perlin field is float32 (the mesh's dtype), got {dt}")
    tau = float(t) * float(strategy.cfg.noise_speed)
    cache = getattr(strategy, "_query_jit_perlin", None)
    if cache is None or cache[0] != tau:
        table = _slice_table(tau, dt.str)  # (12, 65536), rows of one corner function each
        cache = strategy._query_jit_perlin = (tau, llvm.Float(_aligned(table.reshape(-1))))
    table = cache[1]
    with thread_pool(threads):
        X0, Z0 = llvm.Float64(_aligned(np.asarray(x, np.float64), INPUT_ALIGN)), \
            llvm.Float64(_aligned(np.asarray(z, np.float64), INPUT_ALIGN))
        F = llvm.Float
        H, Hx, Hz = dr.zeros(F, len(x)), dr.zeros(F, len(x)), dr.zeros(F, len(x))
        cells = dr.opaque(llvm.UInt32, PERLIN_CELLS)
        for a, f in zip(strategy.amplitudes, strategy.frequencies, strict=True):
            fo = dr.opaque(llvm.Float64, float(f))
            X, Z = X0 * fo, Z0 * fo
            cx, cz = dr.floor(X), dr.floor(Z)
            fx, fy = F(X - cx), F(Z - cz)  # the fraction, formed in float64 (exact), then float32
            idx = llvm.UInt32((llvm.Int32(cx) & 255) * 256 + (llvm.Int32(cz) & 255))
            Tr = [dr.gather(F, table, idx + cells * r) for r in range(PERLIN_ROWS)]
            u = fx * fx * fx * (fx * (fx * 6 - 15) + 10)  # fade (realtime.noise.fade)
            v = fy * fy * fy * (fy * (fy * 6 - 15) + 10)
            tx, ty = fx * (fx - 1), fy * (fy - 1)
            dux, duy = 30 * tx * tx, 30 * ty * ty  # fade'
            d0 = [Tr[0 + k] * fx + Tr[2 + k] * fy + Tr[4 + k] for k in (0, 1)]  # dx = 0 corners
            dd = [Tr[6 + k] * fx + Tr[8 + k] * fy + Tr[10 + k] for k in (0, 1)]  # their x-differences
            lo, hi = d0[0] + u * dd[0], d0[1] + u * dd[1]  # x-lerp at dy = 0 and dy = 1
            ba = hi - lo
            n = lo + v * ba  # y-lerp
            g0, g1 = Tr[0] + u * Tr[6] + dux * dd[0], Tr[1] + u * Tr[7] + dux * dd[1]
            h0, h1 = Tr[2] + u * Tr[8], Tr[3] + u * Tr[9]
            gx = g0 + v * (g1 - g0)
            gy = h0 + v * (h1 - h0) + duy * ba
            ao, afo = dr.opaque(F, float(np.float32(a))), dr.opaque(F, float(np.float32(a * f)))
            H, Hx, Hz = H + ao * n, Hx + afo * gx, Hz + afo * gy
        dr.eval(H, Hx, Hz)
        return np.array(H), np.array(Hx), np.array(Hz)
