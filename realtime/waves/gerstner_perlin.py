"""GerstnerPerlin (spec §2.5): Gerstner waves displaced in the vertex shader + a Perlin normal map.

The CPU side manages the waves (the same life cycle and steepness limit as
:class:`~realtime.waves.gerstner.Gerstner`) and builds the tileable normal map
(:mod:`realtime.waves.normal_map`). The mesh stays flat on the CPU (``gpu_displacement = True``);
:meth:`GerstnerPerlin.surface` is the **numpy twin of the vertex shader**: float32 throughout, with
the shader's inputs and operation order, so GPU and numpy agree to ~1e-4 and the Frame holds the
displaced geometry. It mirrors ``realtime/shaders/gerstner.glsl``: per vertex ``x0 = (x0, z0)`` and
per wave i, with the uniforms ``kapf[i] = (k, a, phi, omega)``, ``dirspeed[i] = (D.x, 0, D.z, c)``
and ``wavePhase[i] = (phi - omega t) mod 2 pi`` (reduced in float64 on the CPU, so float32 keeps
~1e-6 rad at any t)::

    float theta = k * dot(D, x0) + wavePhase[i];
    float s = sin(theta), c = cos(theta);
    dP += vec3(-a * D.x * s, a * c, -a * D.y * s);             // dP starts at 0
    float akc = a * k * c, aks = a * k * s;
    B += vec3(-akc * D.x * D.x, -aks * D.x, -akc * D.x * D.y);  // B starts at (1, 0, 0)
    T += vec3(-akc * D.x * D.y, -aks * D.y, -akc * D.y * D.y);  // T starts at (0, 0, 1)
    // after the loop: P = (x0, 0, z0) + dP, N = normalize(cross(T, B)), J = B.x T.z - T.x B.z

(the displacement is summed on its own and added to x0 once, as the shader does, so the small
terms are not rounded to the ulp of a ~100 m coordinate).
"""

from __future__ import annotations

import numpy as np

from .base import Surface, WaveSet
from .lifecycle_strategy import LifeCycleStrategy
from .normal_map import normal_map, time_ms
from .sumwaves import as_points


class GerstnerPerlin(LifeCycleStrategy):
    """Gerstner waves on the GPU (numpy twin here) plus the tileable Perlin normal map."""

    name = "gerstner_perlin"
    label = "Gerstner waves + Perlin normal map (GPU)"
    gpu_displacement = True
    limit_steepness = moves_horizontally = True

    def __init__(self, waves, *, dtype=np.float32):
        super().__init__(waves, dtype=np.float32)  # the twin is float32 like the shader, whatever is asked
        self._map_key = None
        self._map = None

    def surface(self, x0, z0, t: float) -> Surface:
        return self.surface_of(self.wave_set(), x0, z0, t)

    @staticmethod
    def surface_of(w: WaveSet, x0, z0, t: float) -> Surface:
        """The numpy twin for the wave set ``w`` (not the strategy's current one): what a Frame defers
        (:class:`realtime.frame.Deferred`) with the waves it froze."""
        f32 = np.float32
        x0, z0 = as_points(x0, z0, f32)
        kapf, ds = w.kapf(), w.dirspeed()  # exactly the uniforms the shader gets
        wave_phase = np.mod(np.asarray(w.phase, np.float64) - np.asarray(w.omega, np.float64) * t,
                            2.0 * np.pi).astype(f32)
        zero = np.zeros_like(x0)
        dpx, dpy, dpz = zero.copy(), zero.copy(), zero.copy()
        bx, by, bz = np.ones_like(x0), zero.copy(), zero.copy()
        tx, ty, tz = zero.copy(), zero.copy(), np.ones_like(x0)
        for (k, a, _, _), (dx, _, dz, _), ph in zip(kapf, ds, wave_phase, strict=True):
            theta = k * (dx * x0 + dz * z0) + ph  # k * dot(D, x0) + wavePhase[i]
            s, c = np.sin(theta), np.cos(theta)
            dpx += (-a * dx) * s
            dpy += a * c
            dpz += (-a * dz) * s
            akc, aks = (a * k) * c, (a * k) * s
            nakc_dx = -akc * dx
            bx += nakc_dx * dx
            by += -aks * dx
            bz += nakc_dx * dz
            tx += nakc_dx * dz
            ty += -aks * dz
            tz += (-akc * dz) * dz
        nx, ny, nz = ty * bz - tz * by, tz * bx - tx * bz, tx * by - ty * bx  # cross(T, B)
        inv = 1 / np.sqrt(nx * nx + ny * ny + nz * nz)
        return Surface(positions=np.stack([x0 + dpx, dpy, z0 + dpz], -1),
                       normals=np.stack([nx * inv, ny * inv, nz * inv], -1),
                       tangents=np.stack([tx, ty, tz], -1), binormals=np.stack([bx, by, bz], -1),
                       jacobian=bx * tz - tx * bz)

    def normal_map(self, t: float) -> np.ndarray:
        """(S, S, 3) float32 normal map packed to [0, 1] (cached per integer millisecond)."""
        feature = float(getattr(self.cfg, "normal_map_feature", 1.0))
        key = (int(self.cfg.normal_map_size), time_ms(t), feature)
        if key != self._map_key:
            self._map = normal_map(key[0], t, feature, float(self.cfg.noise_speed))
            self._map.flags.writeable = False
            self._map_key = key
        return self._map
