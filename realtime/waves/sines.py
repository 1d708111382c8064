"""SumSinus (spec §2.3, thesis §3.2/§5.2.3): a height field of n sine waves with a life cycle.

``H(x, z, t) = sum_i a_i sin(k_i D_i.(x, z) - omega_i t + phi_i)``; the normal is analytic:
``N = T x B`` normalised with ``B = dP/dx = (1, H_x, 0)`` and ``T = dP/dz = (0, H_z, 1)``, i.e.
``N ~ (-H_x, 1, -H_z)``. Wave parameters and their life cycle: :mod:`realtime.waves.lifecycle`.
``max_amp`` is the sum of the current amplitudes (a bound on |H|).
"""

from __future__ import annotations

import numpy as np

from .base import Surface
from .lifecycle_strategy import LifeCycleStrategy
from .sumwaves import WaveSums, as_points


class SumSinus(LifeCycleStrategy):
    """Sum of sine waves (height field)."""

    name = "sines"
    label = "Sum of sines"

    def __init__(self, waves, *, dtype=np.float32):
        super().__init__(waves, dtype=dtype)
        self._sums = WaveSums(self.dtype)

    def surface(self, x0, z0, t: float) -> Surface:
        x0, z0 = as_points(x0, z0, self.dtype)
        w = self.wave_set()
        n = len(w)
        a, ak = w.amplitude, w.amplitude * w.k
        # rows: H = sum a sin, H_x = sum a k D.x cos, H_z = sum a k D.z cos
        W = np.zeros((3, 2 * n))
        W[0, :n] = a
        W[1, n:] = ak * w.direction[:, 0]
        W[2, n:] = ak * w.direction[:, 1]
        H, Hx, Hz = self._sums.sums(x0, z0, t, w.k, w.direction, w.omega, w.phase, W)
        one = np.ones_like(H)
        zero = np.zeros_like(H)
        inv = 1 / np.sqrt(Hx * Hx + Hz * Hz + one)
        nrm = np.stack([-Hx * inv, inv, -Hz * inv], -1)
        return Surface(positions=np.stack([x0, H, z0], -1), normals=nrm,
                       tangents=np.stack([zero, Hz, one], -1),
                       binormals=np.stack([one, Hx, zero], -1), jacobian=one)
