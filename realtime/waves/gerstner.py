"""Gerstner waves (spec §2.4; Fournier & Reeves 1986, Tessendorf 2001) with analytic frames.

With ``theta_i = k_i D_i.(x0, z0) - omega_i t + phi_i`` the rest point (x0, 0, z0) moves to::

    x = x0 - sum a_i D_i.x sin(theta_i)
    y =      sum a_i cos(theta_i)
    z = z0 - sum a_i D_i.z sin(theta_i)

and the analytic derivatives are ``B = dP/dx0``, ``T = dP/dz0``::

    B = (1 - sum a k D.x^2 cos, -sum a k D.x sin, -sum a k D.x D.z cos)
    T = (-sum a k D.x D.z cos, -sum a k D.z sin, 1 - sum a k D.z^2 cos)

``N = T x B`` normalised (points up for a flat sea), and the Jacobian of the horizontal map
``J = det d(x, z)/d(x0, z0) = B.x T.z - T.x B.z``.

**Breaking (k a > 1).** Where ``sum k_i a_i > 1`` a crest can fold over (J < 0, a loop). We never
let that happen silently: the life cycle caps ``sum k_i a_i`` at the scene's ``steepness`` Q <= 1
(all amplitudes scaled uniformly), so J >= 1 - Q > 0 everywhere for Q < 1 and the surface never
self-intersects; when the cap engages, ``limited`` is True and ``notes`` carries a sentence the
Frame shows. Folding foam then reads the *small* Jacobian (J -> 1 - Q at the sharpest crests).
"""

from __future__ import annotations

import numpy as np

from .base import Surface, WaveSet
from .lifecycle_strategy import LifeCycleStrategy
from .sumwaves import WaveSums, as_points


def gerstner_frame(x0, z0, sums) -> Surface:
    """Assemble the Surface from the eight wave sums (rows of ``sums``, see :func:`gerstner_weights`)."""
    dx, y, dz, bx, by, bz, ty, tz = sums
    one = np.ones_like(x0)
    bx = bx + one
    tz = tz + one
    tx = bz  # d x/d z0 == d z/d x0 (both are -sum a k D.x D.z cos)
    # N = T x B
    nx = ty * bz - tz * by
    ny = tz * bx - tx * bz
    nz = tx * by - ty * bx
    inv = 1 / np.sqrt(nx * nx + ny * ny + nz * nz)
    return Surface(positions=np.stack([x0 + dx, y, z0 + dz], -1),
                   normals=np.stack([nx * inv, ny * inv, nz * inv], -1),
                   tangents=np.stack([tx, ty, tz], -1), binormals=np.stack([bx, by, bz], -1),
                   jacobian=ny)  # det d(x,z)/d(x0,z0) = B.x T.z - T.x B.z = (T x B).y


def gerstner_weights(w: WaveSet) -> np.ndarray:
    """(8, 2n) weights turning ``[sin; cos]`` into dx, y, dz, B.x-1, B.y, B.z, T.y, T.z-1."""
    n = len(w)
    a, ak = w.amplitude, w.amplitude * w.k
    Dx, Dz = w.direction[:, 0], w.direction[:, 1]
    W = np.zeros((8, 2 * n))
    s, c = slice(0, n), slice(n, 2 * n)
    W[0, s] = -a * Dx  # x - x0
    W[1, c] = a  # y
    W[2, s] = -a * Dz  # z - z0
    W[3, c] = -ak * Dx * Dx  # B.x - 1
    W[4, s] = -ak * Dx  # B.y
    W[5, c] = -ak * Dx * Dz  # B.z (= T.x)
    W[6, s] = -ak * Dz  # T.y
    W[7, c] = -ak * Dz * Dz  # T.z - 1
    return W


class Gerstner(LifeCycleStrategy):
    """Gerstner (trochoidal) waves on the CPU with the steepness limit of the module docstring."""

    name = "gerstner"
    label = "Gerstner waves"
    limit_steepness = moves_horizontally = True

    def __init__(self, waves, *, dtype=np.float32):
        super().__init__(waves, dtype=dtype)
        self._sums = WaveSums(self.dtype)

    def surface(self, x0, z0, t: float) -> Surface:
        x0, z0 = as_points(x0, z0, self.dtype)
        w = self.wave_set()
        sums = self._sums.sums(x0, z0, t, w.k, w.direction, w.omega, w.phase, gerstner_weights(w))
        return gerstner_frame(x0, z0, sums)
