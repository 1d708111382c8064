"""PerlinNoise (docs/design.md §2.2, thesis §5.2.2): a height field of octave-summed Improved Noise.

``H(x, z, t) = A sum_{i<octaves} p^i noise(x f_i s, z f_i s, t v)`` with ``f_i = 2^i``, ``a_i = p^i``
(persistence p), ``s = noise_scale`` (1/m), ``v = noise_speed`` (1/s) and ``A = amplitude`` (m):
:func:`realtime.noise.fbm` scaled. The time coordinate is shared by every vertex, so each octave
uses the fast z-slice evaluation :func:`realtime.noise.perlin3_slice`, which returns the value and
its **analytic** gradient together; normals are ``N ~ (-H_x, 1, -H_z)`` with
``H_x = A sum p^i f_i s dn/dx`` (no finite differences).

``max_amp = A * NOISE_BOUND * sum p^i``: a proven bound on |H| (see ``realtime.noise``); the thesis
tracked the running maximum of |y| instead, which lags one frame behind the mesh.
"""

from __future__ import annotations

import numpy as np

from realtime.noise import NOISE_BOUND, perlin3_slice

from .base import Surface, WaveStrategy
from .sumwaves import as_points


class PerlinNoise(WaveStrategy):
    """Octave sum of Improved Perlin noise with time as the third coordinate."""

    name = "perlin"
    label = "Perlin noise"

    def __init__(self, waves, *, dtype=np.float32):
        self.dtype = np.dtype(dtype)
        self.cfg = waves
        self.octaves = int(waves.octaves)
        self.amplitudes = waves.amplitude * waves.persistence ** np.arange(self.octaves)
        self.frequencies = waves.noise_scale * 2.0 ** np.arange(self.octaves)

    def advance(self, t: float, dt: float) -> None:
        pass  # no life cycle: the noise is a function of (x, z, t)

    def heights(self, x0, z0, t: float, gradient: bool = True, coords=None):
        """``H`` and (if asked) ``H_x``, ``H_z`` at the points (flattened arrays), in the strategy's
        dtype. ``coords``: the dtype the octaves' coordinates ``x f`` are formed (and split into cell
        and fraction, :class:`realtime.noise.SlicePoints`) in; default the strategy's, as the mesh
        does; float64 keeps far points' sub-cell position (the height queries,
        :func:`realtime.query_kernels.height_field`)."""
        cd = self.dtype if coords is None else np.dtype(coords)
        x0, z0 = as_points(x0, z0, cd)
        tau = float(t) * self.cfg.noise_speed
        H = np.zeros(x0.shape, self.dtype)
        Hx = np.zeros(x0.shape, self.dtype)
        Hz = np.zeros(x0.shape, self.dtype)
        for a, f in zip(self.amplitudes, self.frequencies, strict=True):
            fd = cd.type(f)
            res = perlin3_slice(x0 * fd, z0 * fd, tau, dtype=self.dtype, gradient=gradient)
            if not gradient:
                H += self.dtype.type(a) * res
                continue
            n, gx, gy = res
            H += self.dtype.type(a) * n
            af = self.dtype.type(a * f)  # chain rule: d/dx noise(x f) = f dn/dx
            Hx += af * gx
            Hz += af * gy
        return x0, z0, H, Hx, Hz

    def surface(self, x0, z0, t: float) -> Surface:
        x0, z0, H, Hx, Hz = self.heights(x0, z0, t)
        one = np.ones_like(H)
        zero = np.zeros_like(H)
        inv = 1 / np.sqrt(Hx * Hx + Hz * Hz + one)
        return Surface(positions=np.stack([x0, H, z0], -1),
                       normals=np.stack([-Hx * inv, inv, -Hz * inv], -1),
                       tangents=np.stack([zero, Hz, one], -1),
                       binormals=np.stack([one, Hx, zero], -1), jacobian=one)

    @property
    def max_amp(self) -> float:
        return float(NOISE_BOUND * np.sum(self.amplitudes))
