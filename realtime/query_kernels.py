"""Fast evaluators of the height queries (:mod:`realtime.query`): the surface and its horizontal map
at rest points ``x0 = x + u`` for the strategies with closed-form or gridded waves.

A kernel holds one time t of one strategy and answers, for N query points x (float64) and offsets u
(the rest point minus the query point, ``(2, N)``), the per-point rows its inversion and its answers
need: the horizontal displacement ``D(x + u)``, the 2x2 derivative ``M = [B.x T.x; B.z T.z]`` of the
horizontal map, and the values the answer is assembled from. The inversion itself (Newton on u) is
:func:`realtime.query.solve` (the numpy backend); the compiled backend (:mod:`realtime.query_jit`)
reads a kernel's numbers (waves, weights, scales, offset bound, accuracy) and runs the same Newton
in one Dr.Jit kernel, and uses the numpy methods here only for the points it leaves open.

**Wave sums** (sines, Gerstner, GerstnerPerlin's exact Gerstner twin) :class:`WaveSumKernel`. The
phase ``theta_i = k_i D_i.x0 - omega_i t + phi_i`` is split as ``theta_i(x + u) = theta0_i(x) + k_i
D_i.u``: ``theta0`` is formed once per query in float64 and reduced to ``[-pi, pi]`` (far points
keep their phase), the iterations then work in float32 with ``|u| <= sum a`` (float32 ``sin``/``cos``
are SIMD-vectorised in numpy: 0.6 ns per value against 17 ns in float64 on this machine). Error of a
term ``a sin theta``: the float32 rounding of the reduced phase (<= ulp(pi) / 2 = 1.2e-7 rad) and of
``k D.u`` (<= 2 ulp(k |u|)), numpy's float32 sin/cos (< 2 ulp of 1), and the float32 sum of the n
terms (<= n eps32 sum a): in all ``|dy| <= (4 + n) eps32 sum_i a_i`` (:attr:`WaveSumKernel.accuracy`;
eps32 = 1.19e-7: 5.1e-6 m for the default 8 waves with sum a = 3.6 m; measured 7e-7 m). The rows are
``W @ [sin theta; cos theta]`` with the strategy's own weights
(:func:`realtime.waves.gerstner.gerstner_weights`), velocities included when asked, as two einsum
products (every row weights only sines or only cosines).

**Spectrum** :class:`SpectrumKernel`. The strategy's own grids of the time asked (the FFT step of the
frame, cached by the strategy: nothing is re-summed) are sampled bilinearly with wrap-around, as
:meth:`realtime.waves.spectrum.SpectralOcean.surface` does, by flat-index gathers (``np.take``): a
pair of fields is one complex item, and each cascade's grid is padded periodically to (N + 1)^2, so
the four corners of a cell are four gathers at fixed offsets of one index. The iterations gather the
pair (Dx, Dz) and take the derivative ``M`` of the *interpolant itself* (its corner differences), so
Newton converges quadratically inside a cell; the answer gathers (eta, eta_x), (eta_z, dDx/dx),
(dDz/dz, dDx/dz) once at the converged rest points, and the normal is made from the interpolated
derivative fields, like the mesh's. The padded tables are made on first use (the compiled backend
reads the strategy's grids directly and never needs them).
"""

from __future__ import annotations

import functools
import math

import numpy as np

TWO_PI = 2.0 * math.pi
EPS32 = float(np.finfo(np.float32).eps)


class Workspace:
    """Named work arrays reused between the evaluations of one block (contiguous views of flat
    buffers that grow when asked for more)."""

    def __init__(self):
        self._buf: dict = {}

    def get(self, name: str, shape, dtype) -> np.ndarray:
        size = int(np.prod(shape))
        b = self._buf.get(name)
        if b is None or b.size < size or b.dtype != dtype:
            b = self._buf[name] = np.empty(size, dtype)
        return b[:size].reshape(shape)


def reduced_phase(kx, kz, c, x, z) -> np.ndarray:
    """``kx x + kz z + c`` (n, N) in float64, reduced to [-pi, pi], returned in float32."""
    th = np.multiply(kx[:, None], x[None, :])
    th += kz[:, None] * z[None, :]
    th += c[:, None]
    r = np.multiply(th, 1.0 / TWO_PI)
    np.rint(r, out=r)
    r *= TWO_PI
    th -= r
    return th.astype(np.float32)


class WaveSumKernel:
    """Sum-of-waves strategies (module docstring). ``horizontal``: Gerstner rows (x0 moves), else the
    height field of SumSinus."""

    dtype = np.dtype(np.float32)

    def __init__(self, w, t: float, *, horizontal: bool, with_velocity: bool):
        from .waves.gerstner import gerstner_weights

        n = len(w)
        self.n, self.horizontal = n, bool(horizontal)
        a = np.asarray(w.amplitude, np.float64)
        k = np.asarray(w.k, np.float64)
        dx, dz = np.asarray(w.direction[:, 0], np.float64), np.asarray(w.direction[:, 1], np.float64)
        self.kx, self.kz = k * dx, k * dz
        self.c = np.mod(np.asarray(w.phase, np.float64) - np.asarray(w.omega, np.float64) * float(t), TWO_PI)
        self.kx32, self.kz32 = self.kx.astype(np.float32)[:, None], self.kz.astype(np.float32)[:, None]
        aw = a * np.asarray(w.omega, np.float64)
        sin, cos = slice(0, n), slice(n, 2 * n)
        if self.horizontal:  # Gerstner: the Surface's own weights, and the particle velocity
            G = gerstner_weights(w)  # rows dx, y, dz, B.x - 1, B.y, B.z (= T.x), T.y, T.z - 1
            rows = dict(zip(("dx", "y", "dz", "bx", "by", "bz", "ty", "tz"), G, strict=True))
            if with_velocity:
                rows["vx"], rows["vy"], rows["vz"] = (np.zeros(2 * n) for _ in range(3))
                rows["vx"][cos], rows["vy"][sin], rows["vz"][cos] = aw * dx, aw, aw * dz
        else:  # SumSinus: H = sum a sin theta, H_x, H_z, dH/dt
            rows = {name: np.zeros(2 * n) for name in ("y", "hx", "hz") + (("vy",) if with_velocity else ())}
            rows["y"][sin], rows["hx"][cos], rows["hz"][cos] = a, a * self.kx, a * self.kz
            if with_velocity:
                rows["vy"][cos] = -aw
        # every row weights sin theta or cos theta, never both: the sin rows first, then the cos rows
        s_rows = [k for k, v in rows.items() if v[sin].any()]
        c_rows = [k for k, v in rows.items() if k not in s_rows]
        assert not any(rows[k][cos].any() for k in s_rows)
        self.row = {k: i for i, k in enumerate(s_rows + c_rows)}
        self.Ws = np.array([rows[k][sin] for k in s_rows], np.float32).reshape(len(s_rows), n)
        self.Wc = np.array([rows[k][cos] for k in c_rows], np.float32).reshape(len(c_rows), n)
        self.with_velocity = with_velocity
        self.accuracy = (4 + n) * EPS32 * float(np.sum(np.abs(a)))  # |dy| bound, module docstring
        self.offset = float(np.sum(np.abs(a))) if self.horizontal else 0.0  # |x - x0| <= sum a

    def prepare(self, x, z) -> np.ndarray:
        """Per-point context: the reduced phases theta0 (n, N) float32."""
        return reduced_phase(self.kx, self.kz, self.c, x, z)

    def evaluate(self, ctx, u, ws=None) -> np.ndarray:
        """(K, N) float32 rows at the rest points x + u (u (2, N) float32, or None for u = 0); ``ws`` a
        :class:`Workspace` for the temporaries (fresh arrays of this size cost page faults)."""
        ws = ws or Workspace()
        m = ctx.shape[1]
        if u is None:
            th = ctx
        else:
            th = ws.get("th", ctx.shape, np.float32)
            tmp = ws.get("tmp", ctx.shape, np.float32)
            np.multiply(self.kx32, u[0], out=th)
            np.multiply(self.kz32, u[1], out=tmp)
            th += tmp
            th += ctx
        sc = ws.get("trig", ctx.shape, np.float32)
        out = np.empty((len(self.row), m), np.float32)
        ks = len(self.Ws)
        # einsum, not BLAS: OpenBLAS threads these thin products (realtime/waves/sumwaves.py)
        np.einsum("ij,jn->in", self.Ws, np.sin(th, out=sc), out=out[:ks])
        np.einsum("ij,jn->in", self.Wc, np.cos(th, out=sc), out=out[ks:])
        return out

    def displacement(self, rows) -> tuple[np.ndarray, np.ndarray]:
        return rows[self.row["dx"]], rows[self.row["dz"]]

    def jacobian(self, rows):
        """(B.x, B.z, T.x, T.z) of the horizontal map."""
        r = self.row
        return rows[r["bx"]] + 1, rows[r["bz"]], rows[r["bz"]], rows[r["tz"]] + 1

    def answer(self, x, z, u, rows):
        """(positions (N, 3), unnormalised normals (N, 3), velocity (N, 3) or None) in float64."""
        r = {k: rows[i].astype(np.float64) for k, i in self.row.items()}
        N = len(x)
        zero = np.zeros(N)
        if not self.horizontal:
            pos = np.stack([x, r["y"], z], -1)
            nrm = np.stack([-r["hx"], np.ones(N), -r["hz"]], -1)  # T x B, B = (1, H_x, 0), T = (0, H_z, 1)
            vel = np.stack([zero, r["vy"], zero], -1) if self.with_velocity else None
            return pos, nrm, vel
        bx, by, bz, ty, tz = r["bx"] + 1, r["by"], r["bz"], r["ty"], r["tz"] + 1
        tx = bz
        pos = np.stack([x + u[0] + r["dx"], r["y"], z + u[1] + r["dz"]], -1)
        nrm = np.stack([ty * bz - tz * by, tz * bx - tx * bz, tx * by - ty * bx], -1)  # T x B
        vel = np.stack([r["vx"], r["vy"], r["vz"]], -1) if self.with_velocity else None
        return pos, nrm, vel


class SpectrumKernel:
    """The spectral ocean's grids at one time (module docstring). A pair of real fields is one
    complex item (``a + i b``), so one gather and one complex multiply-add serve both."""

    def __init__(self, strategy, t: float, *, with_velocity: bool):
        f = strategy.fields(t)  # (C, 8, N, N): eta, dx, dz, eta_x, eta_z, dx_x, dz_z, dx_z (cached)
        self._f, self._strategy, self._t = f, strategy, float(t)
        self.dtype = f.dtype
        self.cdtype = np.dtype(np.complex64 if self.dtype == np.float32 else np.complex128)
        C, n = f.shape[0], f.shape[2]
        self.n, self.C, self.row = n, C, n + 1
        self.scale = np.array([n / c.tile for c in strategy.cascades])[:, None]  # cells per metre
        self.base = (np.arange(C) * (n + 1) ** 2)[:, None]
        self.with_velocity = bool(with_velocity)
        self.horizontal = strategy.choppiness > 0.0
        self.accuracy = 0.0
        # the strategy's horizontal_offset, on the grids of time t: sum over cascades of max |D| (cached
        # on the strategy for its cached grids of t: queries at the frame's time skip the pass)
        key = (float(t), id(strategy._grids(t)))
        cached = getattr(strategy, "_query_offset", None)
        if cached is None or cached[0] != key:
            dmax = [np.abs(f[:, q]).max(axis=(1, 2)) for q in (1, 2)]
            cached = strategy._query_offset = (key, float(np.sum(np.maximum(*dmax))))
        self.offset = cached[1]

    def _pair(self, a, b):
        """Fields a, b (C, N, N) as one complex table of the C grids, each padded periodically to
        (N + 1)^2 so that the corners (i + 1, j + 1) of a cell need no wrap-around."""
        C, n = self.C, self.n
        g = np.empty((C, n + 1, n + 1), self.cdtype)
        g.real[:, :n, :n] = a
        g.imag[:, :n, :n] = b
        g[:, n, :n] = g[:, 0, :n]
        g[:, :, n] = g[:, :, 0]
        return g.reshape(-1)

    # the tables are made on first use (the compiled backend, realtime/query_jit.py, reads the
    # strategy's own grids instead): (dx, dz) for the iterations; (eta, eta_x), (eta_z, dx_x),
    # (dz_z, dx_z) for the answer; the velocities (vy, vx), (vz, 0)
    @functools.cached_property
    def disp(self):
        return self._pair(self._f[:, 1], self._f[:, 2])

    @functools.cached_property
    def rest(self):
        f = self._f
        return [self._pair(f[:, 0], f[:, 3]), self._pair(f[:, 4], f[:, 5]), self._pair(f[:, 6], f[:, 7])]

    @functools.cached_property
    def vel(self):
        if not self.with_velocity:
            return None
        v = self._strategy.velocity_fields(self._t)
        return [self._pair(v[..., 0], v[..., 1]), self._pair(v[..., 2], v[..., 3])]

    def prepare(self, x, z):
        return np.stack([x, z])

    def _corners(self, ctx, u):
        """Flat indices (C, N) of the corner (i, j) of every point's cell in the padded tables and the
        cell fractions fu, fv (C, N), the cell coordinates formed in float64 (far points keep their
        sub-cell position)."""
        X = ctx[0] if u is None else ctx[0] + u[0]
        Z = ctx[1] if u is None else ctx[1] + u[1]
        gu, gv = X[None] * self.scale, Z[None] * self.scale
        cu, cv = np.floor(gu), np.floor(gv)
        fu, fv = (gu - cu).astype(self.dtype), (gv - cv).astype(self.dtype)
        i = cu.astype(np.intp)
        i &= self.n - 1  # n is a power of two: & wraps, negative cells too
        j = cv.astype(np.intp)
        j &= self.n - 1
        j *= self.row
        j += i
        j += self.base
        return j, fu, fv

    def _gather(self, table, corners, derivatives: bool):
        """Sum over cascades of the bilinear sample of a pair table (complex (N,)), and with
        ``derivatives`` the interpolant's x0 and z0 derivatives."""
        idx, fu, fv = corners
        r = self.row
        val = ddx = ddz = None
        for c in range(self.C):
            i, a, b = idx[c], fu[c], fv[c]
            f00, f10, f01, f11 = (np.take(table[o:], i, mode="wrap") for o in (0, 1, r, r + 1))
            d0 = f10 - f00  # along x at row j
            d1 = f11 - f01  # along x at row j + 1
            lo = f00 + d0 * a
            dv = f01 + d1 * a - lo  # hi - lo
            v = lo + dv * b
            val = v if val is None else val + v
            if derivatives:
                s = self.dtype.type(self.scale[c, 0])
                gx = (d0 + (d1 - d0) * b) * s
                gz = dv * s
                ddx, ddz = (gx, gz) if ddx is None else (ddx + gx, ddz + gz)
        return val, ddx, ddz

    def evaluate(self, ctx, u, ws=None) -> np.ndarray:
        """(3, N) complex rows: (Dx + i Dz), its x0 derivative, its z0 derivative (of the interpolant)."""
        return np.stack(self._gather(self.disp, self._corners(ctx, u), True))

    @staticmethod
    def displacement(rows):
        return rows[0].real, rows[0].imag

    @staticmethod
    def jacobian(rows):
        """(B.x, B.z, T.x, T.z) of the interpolated horizontal map."""
        return rows[1].real + 1, rows[1].imag, rows[2].real, rows[2].imag + 1

    def answer(self, x, z, u, rows):
        """(positions (N, 3), unnormalised normals (N, 3), velocity (N, 3) or None) in float64; the
        fields are combined in the grids' dtype, like the mesh's, the positions in float64."""
        corners = self._corners(self.prepare(x, z), u)
        (eta, ex), (ez, dxx), (dzz, dxz) = ((v.real, v.imag) for v in
                                            (self._gather(p, corners, False)[0] for p in self.rest))
        d = rows[0] if self.horizontal else self._gather(self.disp, corners, False)[0]
        one = self.dtype.type(1)
        bx, by, bz = dxx + one, ex, dxz  # B = dP/dx0 and T = dP/dz0 from the interpolated
        tx, ty, tz = dxz, ez, dzz + one  # derivative fields, as the mesh's normals are made
        nrm = np.stack([ty * bz - tz * by, tz * bx - tx * bz, tx * by - ty * bx], -1).astype(np.float64)
        pos = np.empty((len(x), 3))
        pos[:, 0] = d.real
        pos[:, 0] += x + u[0]
        pos[:, 1] = eta
        pos[:, 2] = d.imag
        pos[:, 2] += z + u[1]
        vel = None
        if self.vel is not None:
            v1, v2 = (self._gather(p, corners, False)[0] for p in self.vel)
            vel = np.stack([v1.imag, v1.real, v2.real], -1).astype(np.float64)
        return pos, nrm, vel


HEIGHT_FIELD_SPLIT = 32768  # points from which Perlin noise is evaluated in one part per thread
HEIGHT_FIELD_WORKERS = 2  # threads of the numpy Perlin octave sums (numpy releases the GIL in its loops)


def height_field(strategy, x, z, t: float, workers: int | None = None, *, jit: bool = False):
    """Positions and unit normals (N, 3) float64 of the height-field strategies without a wave set (flat
    water, Perlin noise) at the query points themselves (their rest points: nothing moves sideways),
    or None for any other strategy: the fast path of their queries.

    Perlin noise is the strategy's own octave sum (:meth:`~realtime.waves.perlin.PerlinNoise.heights`,
    in its dtype, float32 for a Frame's, as the mesh), its octaves' coordinates formed in float64
    (``coords``), so far points keep their sub-cell position; the error is then float32's in the
    noise arithmetic, a few ulp of each octave's amplitude. From :data:`HEIGHT_FIELD_SPLIT` points on
    the points go in ``workers`` (default :data:`HEIGHT_FIELD_WORKERS`) parts to as many threads (the
    same numbers: each point's sum is formed alone). ``jit``: by the compiled kernel
    (:func:`realtime.query_jit.perlin_field`, the same arithmetic) on Dr.Jit's pool of ``workers``
    threads (None: the pool as it is).
    """
    N = len(x)
    pos = np.zeros((N, 3))
    pos[:, 0], pos[:, 2] = x, z
    nrm = np.zeros((N, 3))
    if strategy.name == "flat":
        nrm[:, 1] = 1.0
        return pos, nrm
    if strategy.name != "perlin":
        return None
    dt = np.dtype(strategy.dtype)
    if jit and dt == np.float32 and N:
        from .query_jit import perlin_field

        return _height_field_answer(pos, nrm, *perlin_field(strategy, x, z, t, workers))
    H, Hx, Hz = (np.empty(N, dt) for _ in range(3))

    def octaves(sl):
        _, _, H[sl], Hx[sl], Hz[sl] = strategy.heights(x[sl], z[sl], t, coords=np.float64)

    threads = HEIGHT_FIELD_WORKERS if workers is None else int(workers)
    if threads > 1 and N >= HEIGHT_FIELD_SPLIT:
        from .query import worker_pool

        cut = np.linspace(0, N, threads + 1).astype(int)
        list(worker_pool(threads).map(octaves, [slice(a, b) for a, b in zip(cut[:-1], cut[1:], strict=True)]))
    else:
        octaves(slice(0, N))
    return _height_field_answer(pos, nrm, H, Hx, Hz)


def _height_field_answer(pos, nrm, H, Hx, Hz):
    """Positions and unit normals from the heights and their slopes (N = T x B, T = (0, H_z, 1),
    B = (1, H_x, 0))."""
    pos[:, 1] = H
    inv = 1.0 / np.sqrt(Hx.astype(np.float64) ** 2 + Hz.astype(np.float64) ** 2 + 1.0)
    nrm[:, 0], nrm[:, 1], nrm[:, 2] = -Hx * inv, inv, -Hz * inv
    return pos, nrm
