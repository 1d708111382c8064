"""Ken Perlin's Improved Noise (2002), vectorised, with tileable 2D noise and octave sums.

``perlin3`` is a numpy transcription of Perlin's reference Java ``ImprovedNoise``: the same
permutation table, the same hash ``p[p[p[X]+Y]+Z]``, the same 16 gradients of ``grad(hash, x, y, z)``
and the fade curve ``6t^5 - 15t^4 + 10t^3``. The gradient is looked up from a (16, 3) table instead
of Perlin's branches; every entry is one of ``±u ± v`` with the same operands, so the float64 result
is the reference value (to rounding, which the tests bound by 1e-12).

``perlin3_slice`` is the per-frame fast path for the case the strategies use: one scalar third
coordinate (time) for the whole array. With z fixed, the z-lerp of each lattice column is a linear
function of (x, y) that can be folded into a per-cell table once per frame (exact algebra, no
approximation), leaving a 2D gradient-noise evaluation with one gather per point and, on request,
the analytic gradient computed with the value.

Non-finite inputs give NaN (as ``np.sin`` does); coordinates must stay below 2^31 in magnitude, the
range of Java's ``(int) Math.floor``.

References
----------
K. Perlin, "Improving Noise", ACM Trans. Graph. 21(3) (SIGGRAPH 2002), 681-682;
reference code https://mrl.cs.nyu.edu/~perlin/noise/.
OceanApp thesis §3.1 eq. 4 (tileable noise from four shifted calls; the thesis cites its ref. [13]),
restored in docs/design.md §2.5.
"""

from __future__ import annotations

import math
import threading
from functools import lru_cache

import numpy as np

from realtime.errors import SceneError

PERMUTATION = np.array([
    151, 160, 137, 91, 90, 15, 131, 13, 201, 95, 96, 53, 194, 233, 7, 225, 140, 36, 103, 30, 69, 142,
    8, 99, 37, 240, 21, 10, 23, 190, 6, 148, 247, 120, 234, 75, 0, 26, 197, 62, 94, 252, 219, 203, 117,
    35, 11, 32, 57, 177, 33, 88, 237, 149, 56, 87, 174, 20, 125, 136, 171, 168, 68, 175, 74, 165, 71,
    134, 139, 48, 27, 166, 77, 146, 158, 231, 83, 111, 229, 122, 60, 211, 133, 230, 220, 105, 92, 41,
    55, 46, 245, 40, 244, 102, 143, 54, 65, 25, 63, 161, 1, 216, 80, 73, 209, 76, 132, 187, 208, 89,
    18, 169, 200, 196, 135, 130, 116, 188, 159, 86, 164, 100, 109, 198, 173, 186, 3, 64, 52, 217, 226,
    250, 124, 123, 5, 202, 38, 147, 118, 126, 255, 82, 85, 212, 207, 206, 59, 227, 47, 16, 58, 17, 182,
    189, 28, 42, 223, 183, 170, 213, 119, 248, 152, 2, 44, 154, 163, 70, 221, 153, 101, 155, 167, 43,
    172, 9, 129, 22, 39, 253, 19, 98, 108, 110, 79, 113, 224, 232, 178, 185, 112, 104, 218, 246, 97,
    228, 251, 34, 242, 193, 238, 210, 144, 12, 191, 179, 162, 241, 81, 51, 145, 235, 249, 14, 239,
    107, 49, 192, 214, 31, 181, 199, 106, 157, 184, 84, 204, 176, 115, 121, 50, 45, 127, 4, 150, 254,
    138, 236, 205, 93, 222, 114, 67, 29, 24, 72, 243, 141, 128, 195, 78, 66, 215, 61, 156, 180,
], dtype=np.int64)
PERMUTATION.flags.writeable = False

# p[512]: the permutation twice, so p[A + 1] and p[AA + 1] never need a wrap (Perlin's layout).
_P = np.concatenate([PERMUTATION, PERMUTATION])


def _grad_table() -> np.ndarray:
    """(16, 3) gradients g_h such that g_h . (x, y, z) == Perlin's grad(h, x, y, z)."""
    g = np.zeros((16, 3))
    for h in range(16):
        u = 0 if h < 8 else 1  # u = h<8 ? x : y
        v = 1 if h < 4 else (0 if h in (12, 14) else 2)  # v = h<4 ? y : h==12||h==14 ? x : z
        g[h, u] += -1.0 if h & 1 else 1.0
        g[h, v] += -1.0 if h & 2 else 1.0
    return g


GRADIENTS = _grad_table()
GRADIENTS.flags.writeable = False

# Bound on |noise|: n = sum_c w_c g_c.(f - c) with |g_c| = sqrt(2) and convex weights w_c, so by
# Cauchy-Schwarz and Jensen |n| <= sqrt(2) * sqrt(sum_c w_c |f - c|^2); per axis
# (1 - fade(f)) f^2 + fade(f) (1 - f)^2 <= 1/4 (maximum at f = 1/2), hence |n| <= sqrt(2 * 3/4).
NOISE_BOUND = float(np.sqrt(1.5))


def fade(t: np.ndarray) -> np.ndarray:
    """Perlin's quintic fade ``6t^5 - 15t^4 + 10t^3`` (zero first and second derivative at 0, 1)."""
    return t * t * t * (t * (t * 6 - 15) + 10)


def perlin3(x, y, z, dtype=np.float64) -> np.ndarray:
    """Improved Perlin noise at the broadcast points (x, y, z).

    Parameters
    ----------
    x, y, z : array_like
        Coordinates; broadcast against each other.
    dtype : numpy dtype, optional
        float64 (default, equals the Java reference to rounding) or float32 (faster, ~1e-6).

    Returns
    -------
    ndarray
        Noise values in [-NOISE_BOUND, NOISE_BOUND] (in practice about [-1, 1]), shape of the
        broadcast inputs; exactly 0 at integer lattice points.

    References
    ----------
    K. Perlin, "Improving Noise", SIGGRAPH 2002.
    """
    dtype = np.dtype(dtype)
    pts = np.stack(np.broadcast_arrays(*(np.asarray(a, dtype) for a in (x, y, z))))
    # Unit cube that contains the point, and the point's position inside it.
    cell = np.floor(pts)
    f = pts - cell
    with np.errstate(invalid="ignore"):  # NaN/inf inputs: any index, the NaN fraction propagates
        X, Y, Z = cell.astype(np.int64) & 255
    fx, fy, fz = f
    u, v, w = fade(f)
    # Hash coordinates of the 8 cube corners (Perlin's A, AA, AB, B, BA, BB).
    A = _P[X] + Y
    AA, AB = _P[A] + Z, _P[A + 1] + Z
    B = _P[X + 1] + Y
    BA, BB = _P[B] + Z, _P[B + 1] + Z
    g = GRADIENTS.astype(dtype)

    def grad(hash_, gx, gy, gz):
        gv = g[hash_ & 15]
        return gv[..., 0] * gx + gv[..., 1] * gy + gv[..., 2] * gz

    def lerp(t, a, b):
        return a + t * (b - a)

    fx1, fy1, fz1 = fx - 1, fy - 1, fz - 1
    # Blend the corner contributions: x first, then y, then z (reference order).
    return lerp(w, lerp(v, lerp(u, grad(_P[AA], fx, fy, fz), grad(_P[BA], fx1, fy, fz)),
                        lerp(u, grad(_P[AB], fx, fy1, fz), grad(_P[BB], fx1, fy1, fz))),
                lerp(v, lerp(u, grad(_P[AA + 1], fx, fy, fz1), grad(_P[BA + 1], fx1, fy, fz1)),
                        lerp(u, grad(_P[AB + 1], fx, fy1, fz1), grad(_P[BB + 1], fx1, fy1, fz1))))


# ---------------------------------------------------------------------------------------------
# Fast path: one scalar z for every point (time as the third coordinate).
# ---------------------------------------------------------------------------------------------

# p[p[X'] + Y'] for the lattice X', Y' in 0..256 (cells 0..255 and their +1 corners).
_L = np.arange(257)
_HXY = _P[_P[_L][:, None] + _L[None, :]]


def lattice_gradients(layer: int, dtype=np.float32) -> np.ndarray:
    """Gradient vectors g(X, Y, Z) of the integer lattice layer ``Z = layer & 255``, X, Y in 0..255.

    (256, 256, 3): the vector field Perlin's ``grad(p[p[p[X]+Y]+Z], ...)`` dots with the offsets; it
    repeats with period 256 in X and Y (the permutation is applied mod 256). Noise on the plane
    z = Z is linear in this field, which the normal map exploits.
    """
    return GRADIENTS.astype(dtype)[_P[_HXY[:256, :256] + (int(layer) & 255)] & 15]


@lru_cache(maxsize=4)
def _layer_table(layer: int, dtype_str: str) -> tuple[np.ndarray, np.ndarray]:
    """Per-cell corner table of one lattice layer (0..255), see ``_slice_table``.

    Returns ``(T, S)``: T (12, 65536) holds the (x, y) parts, S (4, 65536) the gradients' z
    components that multiply fz (layer Z) or fz - 1 (layer Z+1) in the K rows (4, 5, 10, 11).
    """
    g = GRADIENTS.astype(dtype_str)[_P[_HXY + layer] & 15]  # (257, 257, 3) lattice gradients
    gx, gy, gz = (np.ascontiguousarray(g[..., k]) for k in range(3))

    def c(a, dx, dy):  # a at corner (dx, dy) of every cell (X, Y): lattice point (X+dx, Y+dy)
        return a[dx:256 + dx, dy:256 + dy]

    T = np.empty((12, 256, 256), dtype_str)
    # rows 0-5: Ax, Ay, K of the dx = 0 corners (dy = 0, 1); K_c = -Ax dx - Ay dy
    T[0], T[1], T[2], T[3] = c(gx, 0, 0), c(gx, 0, 1), c(gy, 0, 0), c(gy, 0, 1)
    T[4] = 0
    np.negative(c(gy, 0, 1), out=T[5])
    # rows 6-11: the same for dx = 1 minus dx = 0
    np.subtract(c(gx, 1, 0), c(gx, 0, 0), out=T[6])
    np.subtract(c(gx, 1, 1), c(gx, 0, 1), out=T[7])
    np.subtract(c(gy, 1, 0), c(gy, 0, 0), out=T[8])
    np.subtract(c(gy, 1, 1), c(gy, 0, 1), out=T[9])
    np.negative(c(gx, 1, 0), out=T[10])  # K10 - K00 = -gx10
    np.subtract(c(gy, 0, 1), c(gx, 1, 1), out=T[11])  # K11 - K01 = -gx11 - gy11 + gy01
    T[11] -= c(gy, 1, 1)
    S = np.empty((4, 256, 256), dtype_str)
    S[0], S[1] = c(gz, 0, 0), c(gz, 0, 1)
    np.subtract(c(gz, 1, 0), c(gz, 0, 0), out=S[2])
    np.subtract(c(gz, 1, 1), c(gz, 0, 1), out=S[3])
    T, S = T.reshape(12, -1), S.reshape(4, -1)
    T.flags.writeable = False
    S.flags.writeable = False
    return T, S


@lru_cache(maxsize=2)
def _layer_step(Z: int, dtype_str: str) -> tuple[np.ndarray, np.ndarray]:
    """``T(Z+1) - T(Z)`` and ``S(Z+1)``: the z-lerp of a frame is then one multiply-add per entry."""
    T0, _ = _layer_table(Z, dtype_str)
    T1, S1 = _layer_table((Z + 1) & 255, dtype_str)  # layer 256 hashes like layer 0 (p repeats)
    D = T1 - T0
    D.flags.writeable = False
    return D, S1


_LAST_TABLE: dict[str, tuple[float, np.ndarray]] = {}  # dtype -> (z, table in a reused buffer)
_TABLE_LOCK = threading.Lock()  # threads asking for one plane get the same table, built once


def _slice_table(z: float, dtype_str: str) -> np.ndarray:
    """(12, 65536) per-cell table of the z-folded corner functions for the plane z = const.

    For corner c = (dx, dy) of cell (X, Y) the reference's z-lerp of the two lattice points
    (X+dx, Y+dy, Z) and (..., Z+1) is ``(1-w) g0.(fx-dx, fy-dy, fz) + w g1.(fx-dx, fy-dy, fz-1)``
    with w = fade(fz): linear in (fx, fy), so it is stored as ``d_c = Ax fx + Ay fy + K``.
    Rows: Ax, Ay, K of corners (dx=0, dy=0|1), then their differences to the dx=1 corners
    (``dAx = Ax(1, dy) - Ax(0, dy)`` ...), so the x-lerp needs no subtraction per point.
    The layer parts are cached per layer; a new fz only re-weights them, and an integer z
    (fz = 0, w = 0) is layer Z itself. The weighted table of the last z (all octaves of a frame
    share it) lives in one buffer per dtype that the next z overwrites (fresh multi-MB arrays every
    frame cost page faults), so callers use it at once and do not keep it; threads may ask for one
    plane at a time (the build is locked), not for different planes at once.
    """
    with _TABLE_LOCK:
        return _slice_table_locked(z, dtype_str)


def _slice_table_locked(z: float, dtype_str: str) -> np.ndarray:
    Zf = math.floor(z)
    fz = z - Zf  # a Python float: scalars must not promote the float32 tables to float64
    Z = Zf & 255
    T0, S0 = _layer_table(Z, dtype_str)
    if fz == 0.0:
        return T0  # w = fade(0) = 0 and the z offsets vanish
    last = _LAST_TABLE.get(dtype_str)
    if last is not None and last[0] == z:
        return last[1]
    w = float(fade(fz))
    D, S1 = _layer_step(Z, dtype_str)
    table = last[1] if last is not None else np.empty_like(T0)
    table.flags.writeable = True
    np.multiply(D, np.asarray(w, dtype_str), out=table)
    table += T0  # (1 - w) T0 + w T1
    kz = (1 - w) * fz * S0 + w * (fz - 1) * S1  # the gz terms of C
    table[4:6] += kz[0:2]
    table[10:12] += kz[2:4]
    table.flags.writeable = False
    _LAST_TABLE[dtype_str] = (z, table)
    return table


CHUNK = 16384  # points per block of the fast path (fits the gathered table rows in L2)


class SlicePoints:
    """Points prepared once for repeated ``perlin3_slice`` evaluations at different z.

    Holds what does not depend on z: the cell index into the per-cell table, the fractions (fx, fy)
    and their fades (and fade derivatives). The normal map evaluates the same texel inputs every
    frame, so it keeps one of these per map size.
    """

    def __init__(self, x, y, dtype=np.float32):
        self.dtype = np.dtype(dtype)
        # the split into cell and fraction in the inputs' own precision (float64 coordinates far from
        # the origin keep their sub-cell position), the fraction then in ``dtype``: for inputs of that
        # dtype the same numbers as splitting in it (x - floor(x) is exact)
        x, y = np.asarray(x), np.asarray(y)
        work = np.result_type(x.dtype, y.dtype, self.dtype) if x.dtype.kind == y.dtype.kind == "f" else self.dtype
        xy = np.stack(np.broadcast_arrays(x.astype(work, copy=False), y.astype(work, copy=False)))
        self.shape = xy.shape[1:]
        xy = xy.reshape(2, -1)
        cell = np.floor(xy)
        self.f = (xy - cell).astype(self.dtype, copy=False)  # (fx, fy)
        with np.errstate(invalid="ignore"):  # NaN inputs: any cell, the NaN fraction propagates
            ci = cell.astype(np.int32)
        ci &= 255
        self.idx = ci[0] * 256 + ci[1]
        self.uv = fade(self.f)
        self._duv = None

    @property
    def duv(self) -> np.ndarray:
        """fade'(f) = 30 f^2 (f - 1)^2, for the gradient."""
        if self._duv is None:
            t = self.f * (self.f - 1)
            self._duv = 30 * t * t
        return self._duv

    def evaluate(self, z: float, gradient: bool = False):
        """Noise (and gradient) at the prepared points in the plane ``z``."""
        table = _slice_table(float(z), self.dtype.str)
        N = self.idx.size
        outs = [np.empty(N, self.dtype) for _ in range(3 if gradient else 1)]
        # blocks of CHUNK points keep the (12, CHUNK) gather and its temporaries in cache
        for lo in range(0, N, CHUNK):
            sl = slice(lo, min(lo + CHUNK, N))
            res = self._block(table, sl, gradient)
            for o, r in zip(outs, res, strict=True):
                o[sl] = r
        outs = [o.reshape(self.shape) for o in outs]
        return tuple(outs) if gradient else outs[0]

    def _block(self, table, sl, gradient):
        T = table.take(self.idx[sl], axis=1)  # (12, n): one gather per point
        f, uv = self.f[:, sl], self.uv[:, sl]
        fx, fy = f[0:1], f[1:2]
        u, v = uv[0:1], uv[1]
        # d0: the dx = 0 corner functions (dy = 0 | 1); dd: their x-differences to the dx = 1 corners
        d0 = T[0:2] * fx
        d0 += T[2:4] * fy
        d0 += T[4:6]
        dd = T[6:8] * fx
        dd += T[8:10] * fy
        dd += T[10:12]
        ab = u * dd
        ab += d0  # x-lerp: (a, b) at dy = 0 and dy = 1
        a, b = ab[0], ab[1]
        ba = b - a
        n = v * ba
        n += a  # y-lerp
        if not gradient:
            return (n,)
        # product rule on n = lerp(v, lerp(u, d00, d10), lerp(u, d01, d11)), du = fade'(fx)
        duv = self.duv[:, sl]
        gx2 = T[0:2] + u * T[6:8] + duv[0:1] * dd
        gy2 = T[2:4] + u * T[8:10]
        gx = gx2[0] + v * (gx2[1] - gx2[0])
        gy = gy2[0] + v * (gy2[1] - gy2[0]) + duv[1] * ba
        return n, gx, gy


def perlin3_slice(x, y, z: float, *, dtype=np.float32, gradient: bool = False):
    """``perlin3(x, y, z)`` for one scalar ``z``: the per-frame fast path (optionally with gradient).

    Parameters
    ----------
    x, y : array_like
        Coordinates (broadcast).
    z : float
        The third coordinate, common to all points (time).
    dtype : numpy dtype, optional
        float32 (default, per-frame) or float64 (equals ``perlin3`` to ~1e-15).
    gradient : bool, optional
        Also return the analytic partial derivatives dn/dx and dn/dy.

    Returns
    -------
    n or (n, dn_dx, dn_dy) : ndarray
    """
    return SlicePoints(x, y, dtype).evaluate(z, gradient)


# ---------------------------------------------------------------------------------------------
# Derived noises
# ---------------------------------------------------------------------------------------------

def tile_blend(n00, n10, n11, n01, x, y, w, h):
    """Blend four noise values into noise that repeats every ``w`` in x and ``h`` in y (thesis eq. 4).

    ``n00 = n(x, y)``, ``n10 = n(x - w, y)``, ``n11 = n(x - w, y - h)``, ``n01 = n(x, y - h)``.
    """
    return (n00 * (w - x) * (h - y) + n10 * x * (h - y) + n11 * x * y + n01 * (w - x) * y) / (w * h)


def tileable2d(x, y, w: float, h: float, z: float = 0.0, dtype=np.float64) -> np.ndarray:
    """Seamless 2D noise with period ``w`` in x and ``h`` in y (docs/design.md §2.5, thesis eq. 4).

    ``[n(x,y)(w-x)(h-y) + n(x-w,y) x (h-y) + n(x-w,y-h) x y + n(x,y-h)(w-x) y] / (w h)`` with
    ``n = perlin3(., ., z)``; for x in [0, w], y in [0, h] the values at opposite edges agree.
    Four noise calls per point.

    References
    ----------
    OceanApp thesis §3.1, eq. 4 (blend of four shifted noise calls); docs/design.md §2.5.
    """
    x = np.asarray(x, dtype)
    y = np.asarray(y, dtype)
    return tile_blend(perlin3(x, y, z, dtype), perlin3(x - w, y, z, dtype),
                      perlin3(x - w, y - h, z, dtype), perlin3(x, y - h, z, dtype), x, y, w, h)


def fbm(x, y, z, octaves: int, persistence: float, dtype=np.float64) -> np.ndarray:
    """Octave sum ``sum_{i<octaves} p^i noise(2^i x, 2^i y, z)`` (thesis §5.2.2).

    As in the thesis' PerlinNoise strategy, only the two spatial coordinates are scaled by the
    octave frequency ``f_i = 2^i``; ``z`` is the time axis and is shared by all octaves. The
    amplitude of octave i is ``a_i = p^i``.
    """
    if int(octaves) != octaves or octaves < 1:
        raise SceneError("fbm needs a whole number of octaves", key="octaves", value=octaves,
                         allowed="integers >= 1")
    x = np.asarray(x, dtype)
    y = np.asarray(y, dtype)
    total = np.zeros(np.broadcast_shapes(x.shape, y.shape, np.shape(z)), dtype)
    for i in range(int(octaves)):
        f = 2.0 ** i
        total += persistence ** i * perlin3(x * f, y * f, z, dtype)
    return total
