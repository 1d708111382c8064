"""The spectral FFT ocean (strategy ``spectrum``): Tessendorf 2001 with the spectra of Horvath 2015.

The sea is the directional wavenumber spectrum ``Psi(kx, kz)`` of :class:`realtime.waves.spectra.SeaSpectrum`
(keys ``waves.spectrum``, ``spreading``, ``wind_speed``, ``wind_direction``, ``fetch``, ``gamma``,
``depth``, ``swell``), sampled on 1-3 periodic FFT grids (cascades) and evaluated in closed form in t.

**Modes.** Cascade i has N x N points (``waves.fft_size``) on a tile of side L_i (``waves.tile_sizes``),
wavenumbers ``k = (2 pi / L_i) (m_x, m_z)``, ``m = -N/2 .. N/2 - 1``. It keeps the modes of its band
only, ``k_c(i-1) <= |k| < k_c(i)`` with ``k_c(i) = pi N / (4 L_i)`` (a quarter of its Nyquist
wavenumber) and ``k_c(-1) = 0``: the bands never overlap, and every kept mode has at least 8 samples
per wavelength along each axis (see *Interpolation*). The Nyquist row and column (|m| = N/2, which
have no partner -k on the grid) and k = 0 are left out. A band below the next tile's fundamental
``2 pi / L_(i+1)`` holds no modes of that tile: :attr:`SpectralOcean.resolved_fraction` says how much
of the continuous m0 the kept modes carry.

**Amplitudes** [Tessendorf2001, eq. 25 and 26]. With xi_r, xi_i independent standard normal
(seeded: ``waves.seed`` and the cascade index), ``h0(k) = (xi_r + i xi_i) / sqrt(2) sqrt(Psi(k) dk^2 / 2)``,
``dk = 2 pi / L_i``, and::

    h(k, t) = h0(k) e^{-i omega t} + conj(h0(-k)) e^{+i omega t},   eta(x, t) = sum_k h(k, t) e^{i k.x}

(Tessendorf's form with t -> -t, so that a mode travels along +k, with the wind, as
``theta = k D.x - omega t`` does in the Gerstner strategy). Derivation of the factor: h(-k, t) =
conj(h(k, t)), so eta is real; E|h0|^2 = Psi dk^2 / 2 and h0(k), h0(-k) are independent, so
``E|h(k, t)|^2 = (Psi(k) + Psi(-k)) dk^2 / 2`` and by Parseval ``E[eta^2] = sum_k E|h(k, t)|^2
= sum_k Psi(k) dk^2`` = :attr:`SpectralOcean.m0_discrete`, the m0 of the discretised spectrum. The
same mode written as a real cosine has amplitude ``sqrt(2 Psi dk^2)``
(:func:`realtime.waves.spectra.mode_amplitude`). omega(k) is the deep (``omega^2 = g k``) or
finite-depth (``omega^2 = g k tanh(k D)``) dispersion of ``waves.depth``.

**Choppy displacement** [Tessendorf2001, eq. 29], lambda = ``waves.choppiness``: the rest point x0
moves to ``x0 + D(x0, t)`` with ``D = lambda sum_k i (k / |k|) h(k, t) e^{i k.x}``; for one mode
``eta = a cos(theta)`` this is ``-lambda a k^ sin(theta)``, the Gerstner (trochoid) motion of
:mod:`realtime.waves.gerstner` (particles gather under the crests; lambda = 1 is its first-order
Lagrangian amplitude; the sign is the opposite of the paper's ``x + lambda D`` with its ``-i``,
which sharpens the troughs instead). Derivatives by the spectral factors ``i kx``, ``i kz``:
``B = dP/dx0 = (1 + dDx/dx, deta/dx, dDz/dx)``, ``T = dP/dz0 = (dDx/dz, deta/dz, 1 + dDz/dz)``
with ``dDx/dz = dDz/dx = -lambda kx kz / k h``, ``N = T x B`` normalised and the Jacobian of the
horizontal map ``J = (1 + dDx/dx)(1 + dDz/dz) - (dDx/dz)^2`` [Tessendorf2001, eq. 30] (< 0 where
the surface folds: foam by folding).

**FFT.** The eight real fields (eta, Dx, Dz, deta/dx, deta/dz, dDx/dx, dDz/dz, dDx/dz) of every
cascade go two to a complex transform (a real field's Hermitian spectrum times 1, the other's times
i: the real and imaginary parts of the inverse transform are the two fields), one batched
``scipy.fft.ifft2(..., workers=2)`` of 4 x cascades grids, complex64 on the per-frame path
(complex128 with ``dtype=np.float64``). Measured on the 2-core machine for 12 transforms of 256^2:
numpy.fft 22 ms CPU, scipy.fft 1 worker 5.7 ms, 2 workers 4.1 ms (pyfftw is not installed).

**Interpolation.** The projected grid's rest points are not the FFT grid, so each cascade's periodic
fields are sampled at (x0, z0) by bilinear interpolation with wrap-around (what a GPU's linear
texture filter does). For a mode of wavenumber k along a grid axis (spacing dx = L / N) the sampled
amplitude is ``cos(k dx / 2)`` of the true one at a cell centre, 1 at the nodes: the error is at
most ``1 - cos(k dx / 2) ~ (k dx)^2 / 8``, <= 1 - cos(pi / 8) = 7.6 % at the band edge
``k dx = pi / 4`` of every cascade (bilinear is the product of two linear interpolants, so a
oblique mode is off by at most the sum of its two axes' errors). The
interpolated normals come from the interpolated derivative fields (not from differentiating the
interpolant), like a normal texture. The four weights of every point and cascade form one sparse
matrix (12 entries per row), whose product with the stacked fields of all cascades sums them in one
pass. ``max_amp`` is exact for the interpolant: a convex combination never exceeds the grid's
maximum, so ``sum_i max |eta_i|`` on the grids of the current time bounds |y| (and likewise the
horizontal offset).

Tileable: each cascade is periodic in its tile L_i. Seeded and deterministic; no time stepping.

References
----------
.. [Tessendorf2001] J. Tessendorf, "Simulating Ocean Water", SIGGRAPH 2001 course notes.
.. [Horvath2015] C. J. Horvath, "Empirical directional wave spectra for computer graphics", DigiPro 2015.
"""

from __future__ import annotations

import math

import numpy as np
import scipy.fft
import scipy.sparse

from realtime.errors import SceneError

from .base import Surface, WaveStrategy
from .spectra import SeaSpectrum

FFT_WORKERS = 2  # the machine's cores (see the module docstring for the measurement)
BAND_FRACTION = 0.25  # each cascade keeps |k| < BAND_FRACTION x its Nyquist wavenumber pi N / L
FIELDS = ("eta", "dx", "dz", "eta_x", "eta_z", "dx_x", "dz_z", "dx_z")


class Cascade:
    """One FFT grid: its kept modes, their h0 and omega, and the packed spectral factors."""

    def __init__(self, sea: SeaSpectrum, n: int, tile: float, k_lo: float, k_hi: float, rng,
                 choppiness: float, cdtype):
        self.n, self.tile = n, float(tile)
        self.dk = 2.0 * math.pi / self.tile
        m = np.fft.fftfreq(n, 1.0 / n)  # 0, 1, .., N/2 - 1, -N/2, .., -1
        mz, mx = np.meshgrid(m, m, indexing="ij")  # rows: z, columns: x
        kx, kz = mx * self.dk, mz * self.dk
        k = np.hypot(kx, kz)
        keep = (k >= k_lo) & (k < k_hi) & (k > 0) & (np.abs(mx) < n // 2) & (np.abs(mz) < n // 2)
        psi = np.where(keep, sea.S_k(kx, kz), 0.0)
        self.keep = keep
        self.m0 = float(psi.sum() * self.dk ** 2)  # sum_k Psi dk^2 over the kept modes
        self.k_lo, self.k_hi = k_lo, k_hi
        # h0 = (xi_r + i xi_i) / sqrt(2) sqrt(Psi dk^2 / 2), drawn for every cell (deterministic layout)
        xi = rng.standard_normal((2, n, n))
        h0 = (xi[0] + 1j * xi[1]) / math.sqrt(2.0) * np.sqrt(psi * self.dk ** 2 / 2.0)
        minus = (-np.arange(n)) % n  # index of -m
        A = h0.astype(cdtype)
        B = np.conj(h0[np.ix_(minus, minus)]).astype(cdtype)  # conj(h0(-k))
        omega = sea.dispersion(k) * keep  # float64: omega t is reduced mod 2 pi in float64
        with np.errstate(divide="ignore", invalid="ignore"):
            ux, uz = np.where(k > 0, kx / k, 0.0), np.where(k > 0, kz / k, 0.0)
        lam = float(choppiness)
        f = {"eta": np.ones_like(k), "dx": 1j * lam * ux, "dz": 1j * lam * uz,
             "eta_x": 1j * kx, "eta_z": 1j * kz, "dx_x": -lam * kx * ux, "dz_z": -lam * kz * uz,
             "dx_z": -lam * kx * uz}
        # pairs (a, b): spectrum a + i b -> ifft real part a, imaginary part b
        f_dz = (f["dz"] * keep).astype(cdtype)
        packed = np.stack([(f[a] + 1j * f[b]) * keep for a, b in zip(FIELDS[0::2], FIELDS[1::2],
                                                                      strict=True)]).astype(cdtype)

        # only the kept modes evolve (a band is a few % of the grid): flat indices and their values
        self.cdtype = np.dtype(cdtype)
        self.sel = np.flatnonzero(keep.reshape(-1))
        self.A_sel, self.B_sel = A.reshape(-1)[self.sel], B.reshape(-1)[self.sel]
        self.omega_sel = omega.reshape(-1)[self.sel]
        self.kx_sel, self.kz_sel = kx.reshape(-1)[self.sel], kz.reshape(-1)[self.sel]
        self.packed_sel = packed.reshape(len(packed), -1)[:, self.sel]
        self.f_dz_sel = f_dz.reshape(-1)[self.sel]

    def phases(self, t: float):
        """``e^{-i omega t}`` of the kept modes (cdtype), omega t reduced mod 2 pi in float64 first."""
        ph = np.mod(self.omega_sel * float(t), 2.0 * math.pi).astype(self.A_sel.real.dtype)
        e = np.empty(ph.shape, self.cdtype)
        e.real = np.cos(ph)
        e.imag = -np.sin(ph)
        return e

    def h(self, t: float):
        """``h(k, t) = h0(k) e^{-i omega t} + conj(h0(-k)) e^{i omega t}`` of the kept modes."""
        e = self.phases(t)
        return self.A_sel * e + self.B_sel * np.conj(e)

    def dh_dt(self, t: float):
        """``dh/dt = -i omega (h0 e^{-i omega t} - conj(h0(-k)) e^{i omega t})`` of the kept modes."""
        e = self.phases(t)
        return (-1j * self.omega_sel).astype(self.cdtype) * (self.A_sel * e - self.B_sel * np.conj(e))


class SpectralOcean(WaveStrategy):
    """Tessendorf's FFT ocean with empirical directional spectra (module docstring)."""

    name = "spectrum"
    label = "Spectral FFT ocean (Tessendorf 2001, Horvath 2015)"

    def __init__(self, waves, *, dtype=np.float32):
        self.dtype = np.dtype(dtype)
        self.cdtype = np.complex64 if self.dtype == np.float32 else np.complex128
        self.cfg = waves
        if not float(waves.wind_speed) > 0:
            raise SceneError("the spectral ocean needs wind", key="waves.wind_speed", value=waves.wind_speed,
                             allowed="a wind speed > 0 (m/s) with waves.strategy = \"spectrum\"")
        try:
            self.sea = SeaSpectrum.from_waves(waves)
        except ValueError as e:
            raise SceneError(str(e), key="waves.spectrum", value=waves.spectrum) from None
        n = int(waves.fft_size)
        tiles = [float(L) for L in waves.tile_sizes[: int(waves.cascades)]]
        self.choppiness = float(waves.choppiness)
        edges = [0.0] + [BAND_FRACTION * math.pi * n / L for L in tiles]  # k_c(-1) = 0, k_c(i)
        self.cascades = [Cascade(self.sea, n, L, edges[i], edges[i + 1],
                                 np.random.default_rng([int(waves.seed), i]), self.choppiness, self.cdtype)
                         for i, L in enumerate(tiles)]
        self.n = n
        m = np.fft.fftfreq(n, 1.0 / n)
        inside = np.abs(m) < BAND_FRACTION * n / 2  # |k| < BAND_FRACTION pi N / L <=> |m| < BAND_FRACTION N / 2
        self.rows = np.flatnonzero(inside)  # the rows m_z that can hold modes
        for c in self.cascades:
            assert not c.keep[~inside].any() and not c.keep[:, ~inside].any()
            r, col = np.divmod(c.sel, n)
            c.sel_rows = np.searchsorted(self.rows, r) * n + col  # the kept modes in the (R, N) layout
        self._fields = self._velocities = (None, None)  # (t, grids) of the last time asked
        self._buffers: dict = {}

    # ------------------------------------------------------------------------------------------------
    @property
    def m0_discrete(self) -> float:
        """``sum_k Psi(k) dk^2`` over the kept modes of all cascades: E[eta^2] of this surface (m^2)."""
        return float(sum(c.m0 for c in self.cascades))

    @property
    def resolved_fraction(self) -> float:
        """m0_discrete / m0 of the continuous spectrum."""
        return self.m0_discrete / self.sea.m0

    @property
    def bands(self) -> list[tuple[float, float]]:
        """The (k_lo, k_hi) band (rad/m) each cascade keeps."""
        return [(c.k_lo, c.k_hi) for c in self.cascades]

    def fields(self, t: float) -> np.ndarray:
        """(cascades, 8, N, N) real fields :data:`FIELDS` on the grids at time t (a view; cached for the
        last t). Grid point (row j, column i) of cascade c sits at ``x = i L_c / N``, ``z = j L_c / N``."""
        return self._grids(t).transpose(0, 3, 1, 2)

    def _grids(self, t: float) -> np.ndarray:
        """(cascades, N, N, 8): the fields point-major, as the sampling reads them."""
        if self._fields[0] != float(t):
            spec = self._spectra(len(FIELDS) // 2, lambda c: c.packed_sel * c.h(t)[None])
            self._fields = (float(t), self._real_pairs(spec))
        return self._fields[1]

    def velocity_fields(self, t: float) -> np.ndarray:
        """(cascades, N, N, 4): dP/dt at fixed rest points as (vy, vx, vz, 0), analytic in k (cached)."""
        if self._velocities[0] != float(t):
            def pairs(c):
                d = c.dh_dt(t)
                return np.stack([c.packed_sel[0] * d, c.f_dz_sel * d])  # (vy + i vx), (vz + i 0)

            self._velocities = (float(t), self._real_pairs(self._spectra(2, pairs)))
        return self._velocities[1]

    def _spectra(self, pairs: int, values) -> np.ndarray:
        """(cascades, R, N, pairs) packed spectra on the R rows that can hold modes (every band lies
        within |m| < BAND_FRACTION N / 2): ``values(cascade)`` (pairs, kept modes) scattered into zero
        buffers kept between calls (only the kept modes are ever written)."""
        key = ("spec", pairs)
        buf = self._buffers.get(key)
        if buf is None:
            buf = self._buffers[key] = np.zeros((len(self.cascades), len(self.rows) * self.n, pairs),
                                                self.cdtype)
        for i, c in enumerate(self.cascades):
            buf[i][c.sel_rows] = values(c).T
        return buf.reshape(len(self.cascades), len(self.rows), self.n, pairs)

    def _real_pairs(self, spec: np.ndarray) -> np.ndarray:
        """Inverse transforms of the packed pairs (C, R, N, P) -> (C, N, N, 2P) real fields in self.dtype.

        Pruned 2D transform: along x for the R rows that hold modes, then along z for every column
        (the other rows are zero), ~(R/N + 1)/2 of the full transform's work. The pairs stay the last
        axis, so the complex result viewed as reals is already (re, im) per pair, point-major."""
        C, _, n, P = spec.shape
        part = scipy.fft.ifft(spec, axis=2, norm="forward", workers=FFT_WORKERS)
        key = ("rows", P)
        full = self._buffers.get(key)
        if full is None:
            full = self._buffers[key] = np.zeros((C, n, n, P), self.cdtype)
        full[:, self.rows] = part
        out = scipy.fft.ifft(full, axis=1, norm="forward", workers=FFT_WORKERS)
        return out.view(self.dtype).reshape(C, n, n, 2 * P)

    # ------------------------------------------------------------------------------------------------
    def _weights(self, x0: np.ndarray, z0: np.ndarray) -> scipy.sparse.csr_matrix:
        """Sparse (M, cascades N^2) bilinear weights with wrap-around (module docstring); the cell
        coordinates are formed in float64, so far-away rest points keep their sub-cell position.
        Work buffers are kept per M (fresh multi-megabyte arrays every frame cost page faults)."""
        n, C, M = self.n, len(self.cascades), len(x0)
        itype = np.int64 if C * n * n >= 2**31 or 4 * C * M >= 2**31 else np.int32
        key = ("weights", M)
        if key not in self._buffers:
            self._buffers = {k: v for k, v in self._buffers.items() if k[0] != "weights"}
            self._buffers[key] = dict(
                u=np.empty(M), fu=np.empty(M), cell=[np.empty(M, itype) for _ in range(4)],
                frac=[np.empty(M, self.dtype) for _ in range(4)],
                idx=np.empty((4 * C, M), itype), data=np.empty((4 * C, M), self.dtype),
                idx_t=np.empty((M, 4 * C), itype), data_t=np.empty((M, 4 * C), self.dtype),
                indptr=np.arange(0, 4 * C * M + 1, 4 * C, dtype=itype))
        b = self._buffers[key]
        u, fu = b["u"], b["fu"]
        i0, i1, j0, j1 = b["cell"]
        au, av, bu, bv = b["frac"]
        x, z = np.asarray(x0, np.float64), np.asarray(z0, np.float64)
        mask = itype(n - 1)  # n is a power of two: & mask wraps (also negative cells)
        for ci, c in enumerate(self.cascades):
            for coord, lo, hi, w, wc in ((x, i0, i1, au, bu), (z, j0, j1, av, bv)):
                np.multiply(coord, n / c.tile, out=u)  # cell coordinate
                np.floor(u, out=fu)
                np.subtract(u, fu, out=u)
                w[:] = u  # fractional position in the cell, in the strategy's dtype
                np.subtract(1, w, out=wc)
                if np.abs(fu).max(initial=0.0) >= 2.0 ** 31:  # beyond int32: wrap in int64 first
                    lo[:] = fu.astype(np.int64) & (n - 1)
                else:
                    lo[:] = fu
                    np.bitwise_and(lo, mask, out=lo)
                np.add(lo, 1, out=hi)
                np.bitwise_and(hi, mask, out=hi)
            base = itype(ci * n * n)
            np.multiply(j0, itype(n), out=j0)
            np.add(j0, base, out=j0)
            np.multiply(j1, itype(n), out=j1)
            np.add(j1, base, out=j1)
            r = 4 * ci
            idx, data = b["idx"], b["data"]
            np.add(j0, i0, out=idx[r])
            np.add(j0, i1, out=idx[r + 1])
            np.add(j1, i0, out=idx[r + 2])
            np.add(j1, i1, out=idx[r + 3])
            np.multiply(bu, bv, out=data[r])
            np.multiply(au, bv, out=data[r + 1])
            np.multiply(bu, av, out=data[r + 2])
            np.multiply(au, av, out=data[r + 3])
        b["idx_t"][:] = b["idx"].T  # CSR rows: per point, per cascade its four corners
        b["data_t"][:] = b["data"].T
        return scipy.sparse.csr_matrix((b["data_t"].reshape(-1), b["idx_t"].reshape(-1), b["indptr"]),
                                       shape=(M, C * n * n))

    def _sample(self, grids: np.ndarray, W) -> np.ndarray:
        """(M, F) sum over cascades of the bilinear samples of grids (cascades, N, N, F)."""
        C, n, _, F = grids.shape
        return np.asarray(W @ grids.reshape(C * n * n, F))

    def advance(self, t: float, dt: float) -> None:
        self._now = float(t)
        self.fields(t)  # max_amp and horizontal_offset of this time come from these grids

    def surface(self, x0, z0, t: float) -> Surface:
        x0 = np.ascontiguousarray(np.asarray(x0, self.dtype).reshape(-1))
        z0 = np.ascontiguousarray(np.asarray(z0, self.dtype).reshape(-1))
        s = self._sample(self._grids(t), self._weights(x0, z0))
        eta, dx, dz, ex, ez, dxx, dzz, dxz = (s[:, i] for i in range(8))
        one = self.dtype.type(1)
        bx, by, bz = dxx + one, ex, dxz  # B = dP/dx0
        tx, ty, tz = dxz, ez, dzz + one  # T = dP/dz0
        nx, ny, nz = ty * bz - tz * by, tz * bx - tx * bz, tx * by - ty * bx  # T x B
        inv = 1 / np.sqrt(nx * nx + ny * ny + nz * nz)
        return Surface(positions=np.stack([x0 + dx, eta, z0 + dz], -1),
                       normals=np.stack([nx * inv, ny * inv, nz * inv], -1),
                       tangents=np.stack([tx, ty, tz], -1), binormals=np.stack([bx, by, bz], -1),
                       jacobian=bx * tz - tx * bz)

    def velocity(self, x0, z0, t: float) -> np.ndarray:
        """(M, 3) dP/dt at the rest points (x0, z0): the interpolated analytic velocity fields."""
        x0 = np.asarray(x0, self.dtype).reshape(-1)
        z0 = np.asarray(z0, self.dtype).reshape(-1)
        return self._sample(self.velocity_fields(t), self._weights(x0, z0))[:, [1, 0, 2]]

    def _bound(self, *rows) -> float:
        """sum over cascades of max |field| over the grid and the given field rows, at the last advance."""
        f = self.fields(getattr(self, "_now", 0.0))
        return float(sum(max(np.abs(f[c, r]).max() for r in rows) for c in range(len(self.cascades))))

    @property
    def moves_horizontally(self) -> bool:
        """True for a choppy sea (lambda > 0): the query inverts the horizontal displacement."""
        return self.choppiness > 0.0

    @property
    def max_amp(self) -> float:
        return self._bound(0)  # sum_c max |eta_c| on the grids bounds the interpolant

    @property
    def horizontal_offset(self) -> float:
        return self._bound(1, 2)  # per axis: sum_c max(|Dx_c|, |Dz_c|)

    @property
    def notes(self) -> tuple[str, ...]:
        frac = self.resolved_fraction
        if frac < 0.9:
            return (f"spectrum: the cascades resolve {100 * frac:.0f} % of the spectrum's m0 "
                    f"(tile sizes {', '.join(f'{c.tile:g}' for c in self.cascades)} m)",)
        return ()
