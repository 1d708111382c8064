"""Shared evaluation of a sum of n waves over N rest points.

``theta_i = k_i D_i.(x0, z0) - omega_i t + phi_i``. The time part ``phi_i - omega_i t`` is formed in
float64 per wave and reduced mod 2 pi before it meets the per-vertex term, so a large t loses no
precision. The layout is wave-major, ``[sin theta | cos theta]`` as a (2n, N) array, so that every
per-vertex sum of the strategies is one small matrix product ``W (m, 2n) @ SC (2n, N)`` (a shape
BLAS runs on one thread: the (N, 2n) @ (2n, m) orientation spreads over threads and is ~50x slower
on a busy machine). Work buffers are kept between frames (no page faults for fresh 2 MB arrays).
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
            self._tmp = np.empty((n, N), self.dtype)
            self._sc = np.empty((2 * n, N), self.dtype)
            self._out = np.empty((m, N), self.dtype)
            self._key = key
        return self._theta, self._tmp, self._sc, self._out

    def sums(self, x0, z0, t: float, k, direction, omega, phase, W: np.ndarray) -> np.ndarray:
        """``W @ [sin theta; cos theta]``: (m, N) per-vertex sums (a view into a reused buffer).

        ``W`` is (m, 2n): column i weights ``sin theta_i``, column n + i weights ``cos theta_i``.
        """
        n, N = len(k), len(x0)
        th, tmp, sc, out = self._buffers(n, N, W.shape[0])
        dt = self.dtype
        kx = (k * direction[:, 0]).astype(dt)[:, None]
        kz = (k * direction[:, 1]).astype(dt)[:, None]
        c = np.mod(phase - omega * t, 2 * math.pi).astype(dt)[:, None]
        np.multiply(kx, x0[None, :], out=th)
        np.multiply(kz, z0[None, :], out=tmp)
        th += tmp
        th += c
        np.sin(th, out=sc[:n])
        np.cos(th, out=sc[n:])
        np.matmul(W.astype(dt), sc, out=out)
        return out
