"""GerstnerPerlin (spec §2.5): Gerstner waves displaced in the vertex shader + a Perlin normal map.

The CPU side manages the waves (the same life cycle and steepness limit as
:class:`~realtime.waves.gerstner.Gerstner`) and builds the tileable normal map
(:mod:`realtime.waves.normal_map`). The mesh stays flat on the CPU (``gpu_displacement = True``);
:meth:`GerstnerPerlin.surface` is the **numpy twin of the vertex shader**: float32 throughout, with
the shader's inputs and operation order, so GPU and numpy agree to ~1e-4 and the Frame holds the
displaced geometry. The shader is expected to compute, per vertex ``p0 = (x0, z0)`` and per wave i
with ``kapf[i] = (k, a, phi, omega)``, ``dirspeed[i] = (D.x, 0, D.z, c)`` and the float uniform
``time``::

    float th = kapf[i].x * dot(dirspeed[i].xz, p0) - kapf[i].w * time + kapf[i].z;
    float s = sin(th), c = cos(th);
    P  += vec3(-a * D.x * s, a * c, -a * D.z * s);            // P starts at (x0, 0, z0)
    B  += vec3(-a*k*D.x*D.x*c, -a*k*D.x*s, -a*k*D.x*D.z*c);  // B starts at (1, 0, 0)
    T  += vec3(-a*k*D.x*D.z*c, -a*k*D.z*s, -a*k*D.z*D.z*c);  // T starts at (0, 0, 1)
    // after the loop: N = normalize(cross(T, B))

Unlike the CPU Gerstner path, the time term ``omega * time`` is formed in float32 (as a shader
does), so precision degrades like the GPU's for very large t (~1e-3 rad at t = 1e4 s).
"""

from __future__ import annotations

import numpy as np

from .base import Surface, WaveSet, WaveStrategy
from .lifecycle import WaveLifeCycle
from .normal_map import normal_map, time_ms
from .sumwaves import as_points


class GerstnerPerlin(WaveStrategy):
    """Gerstner waves on the GPU (numpy twin here) plus the tileable Perlin normal map."""

    name = "gerstner_perlin"
    label = "Gerstner waves + Perlin normal map (GPU)"
    gpu_displacement = True

    def __init__(self, waves, *, dtype=np.float32):
        self.dtype = np.dtype(np.float32)  # the twin is float32 like the shader, whatever is asked
        self.cfg = waves
        self.life = WaveLifeCycle(waves, limit_steepness=True, label=self.name)
        self._map_key = None
        self._map = None

    def advance(self, t: float, dt: float) -> None:
        self.life.advance(t, dt)

    def surface(self, x0, z0, t: float) -> Surface:
        f32 = np.float32
        x0, z0 = as_points(x0, z0, f32)
        w = self.wave_set()
        kapf, ds = w.kapf(), w.dirspeed()  # exactly the uniforms the shader gets
        time = f32(t)
        px, py, pz = x0.copy(), np.zeros_like(x0), z0.copy()
        bx, by, bz = np.ones_like(x0), np.zeros_like(x0), np.zeros_like(x0)
        ty, tz = np.zeros_like(x0), np.ones_like(x0)
        for (k, a, phi, om), (dx, _, dz, _) in zip(kapf, ds, strict=True):
            th = k * (dx * x0 + dz * z0) - om * time + phi  # k * dot(D, p0) - omega * time + phi
            s, c = np.sin(th), np.cos(th)
            a_s, a_c = a * s, a * c
            px -= dx * a_s
            py += a_c
            pz -= dz * a_s
            kc, ks = k * a_c, k * a_s
            bx -= dx * dx * kc
            by -= dx * ks
            bz -= dx * dz * kc
            ty -= dz * ks
            tz -= dz * dz * kc
        tx = bz
        nx, ny, nz = ty * bz - tz * by, tz * bx - tx * bz, tx * by - ty * bx  # T x B
        inv = 1 / np.sqrt(nx * nx + ny * ny + nz * nz)
        return Surface(positions=np.stack([px, py, pz], -1),
                       normals=np.stack([nx * inv, ny * inv, nz * inv], -1),
                       tangents=np.stack([tx, ty, tz], -1), binormals=np.stack([bx, by, bz], -1),
                       jacobian=ny)

    @property
    def max_amp(self) -> float:
        return float(np.sum(self.life.amplitude))

    @property
    def horizontal_offset(self) -> float:
        return float(np.sum(self.life.amplitude))

    @property
    def limited(self) -> bool:
        return self.life.limited

    @property
    def notes(self) -> tuple[str, ...]:
        return (self.life.note,) if self.life.note else ()

    def wave_set(self) -> WaveSet:
        return self.life.wave_set()

    def normal_map(self, t: float) -> np.ndarray:
        """(S, S, 3) float32 normal map packed to [0, 1] (cached per integer millisecond)."""
        key = (int(self.cfg.normal_map_size), time_ms(t))
        if key != self._map_key:
            self._map = normal_map(key[0], t)
            self._map.flags.writeable = False
            self._map_key = key
        return self._map
