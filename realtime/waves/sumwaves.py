"""Shared evaluation of a sum of n waves over N rest points.

``theta_i = k_i D_i.(x0, z0) - omega_i t + phi_i``. The time part ``phi_i - omega_i t`` is formed in
float64 per wave and reduced mod 2 pi before it meets the per-vertex term, so a large t loses no
precision. The layout is wave-major, ``sin theta`` and ``cos theta`` as (n, N) arrays, and every
per-vertex sum of the strategies is a small product ``W_sin (m, n) @ sin + W_cos (m, n) @ cos``
evaluated with ``np.einsum`` rather than BLAS: OpenBLAS threads these thin products for some sizes
and, on a machine shared by several processes, the threaded GEMM was measured 20-50x slower than
the single-threaded loop. Work buffers are kept between frames (no page faults for fresh 2 MB
arrays).
"""

from __future__ import annotations

import math

import numpy as np


def as_points(x0, z0, dtype) -> tuple[np.ndarray, np.ndarray]:
    """Flattened rest coordinates in ``dtype`` (broadcast against each other)."""
    x0, z0 = np.broadcast_arrays(np.asarray(x0, dtype), np.asarray(z0, dtype))
    return np.ascontiguousarray(x0.reshape(-1)), np.ascontiguousarray(z0.reshape(-1))


class WaveSums:
    """Reusable buffers for ``[sin | cos]`` of n waves at N points and their weighted sums."""

    def __init__(self, dtype):
        self.dtype = np.dtype(dtype)
        self._key = None

    def _buffers(self, n: int, N: int, m: int):
        key = (n, N, m)
        if key != self._key:
            self._theta = np.empty((n, N), self.dtype)
            self._sin = np.empty((n, N), self.dtype)
            self._cos = np.empty((n, N), self.dtype)
            self._out = np.empty((m, N), self.dtype)
            self._out2 = np.empty((m, N), self.dtype)
            self._key = key
        return self._theta, self._sin, self._cos, self._out, self._out2

    def sums(self, x0, z0, t: float, k, direction, omega, phase, W: np.ndarray) -> np.ndarray:
        """``W @ [sin theta; cos theta]``: (m, N) per-vertex sums (a view into a reused buffer).

        ``W`` is (m, 2n): column i weights ``sin theta_i``, column n + i weights ``cos theta_i``.
        """
        n, N = len(k), len(x0)
        th, sn, cs, out, out2 = self._buffers(n, N, W.shape[0])
        dt = self.dtype
        kx = (k * direction[:, 0]).astype(dt)[:, None]
        kz = (k * direction[:, 1]).astype(dt)[:, None]
        c = np.mod(phase - omega * t, 2 * math.pi).astype(dt)[:, None]
        np.multiply(kx, x0[None, :], out=th)
        np.multiply(kz, z0[None, :], out=sn)  # sn as scratch before it holds the sines
        th += sn
        th += c
        np.sin(th, out=sn)
        np.cos(th, out=cs)
        W = W.astype(dt)
        out[:] = 0
        for Wh, trig in ((W[:, :n], sn), (W[:, n:], cs)):
            rows = np.flatnonzero(Wh.any(axis=1))  # each strategy sum uses sin or cos, rarely both
            if rows.size:
                part = out2[: rows.size]
                np.einsum("ij,jn->in", Wh[rows], trig, out=part)
                out[rows] += part
        return out
