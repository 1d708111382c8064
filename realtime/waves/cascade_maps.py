"""The spectral ocean's cascades as the GL texture path reads them, and the numpy twin of that read.

The ``spectrum`` strategy's texture path (``waves.spectrum_path = "texture"``, the default): the CPU
runs the FFTs (:class:`realtime.waves.spectrum.SpectralOcean`) and hands the eight fields of every
cascade to GL as one RGBA32F texture, the **atlas**; the vertex shader displaces the flat projected grid
by the sum of the cascades, the fragment shader builds the normal and the Jacobian per pixel from the
derivative fields (``realtime/shaders/cascades.glsl``), so detail finer than the mesh shows.

**Atlas layout.** (C N) rows x (2 N) columns x 4 channels, float32: texel (row ``c N + j``, column
``2 i + h``) holds the fields ``FIELDS[4 h : 4 h + 4]`` of grid node (row j, column i) of cascade c,
i.e. ``h = 0``: (eta, Dx, Dz, deta/dx), ``h = 1``: (deta/dz, dDx/dx, dDz/dz, dDx/dz). This is the
strategy's point-major (C, N, N, 8) grid array viewed as it is (no repacking). Node (j, i) of cascade
c sits at ``x = i L_c / N``, ``z = j L_c / N`` (the strategy's convention).

**Sampling** (the GLSL and :meth:`CascadeMaps.sample`, op for op in float32). Per cascade c, with
the uniform ``cascade[c] = (L, 1 / L, N / L, 0)`` (:meth:`CascadeMaps.uniforms`) and a rest point x0::

    k = floor(x0 * (1 / L));  r = x0 - k * L          // x0 wrapped into the tile
    u = r * (N / L);  i0 = int(floor(u)) & (N - 1);  i1 = (i0 + 1) & (N - 1);  f = u - floor(u)
    value_c = (1-fx)(1-fz) a[j0, i0] + fx (1-fz) a[j0, i1] + (1-fx) fz a[j1, i0] + fx fz a[j1, i1]

summed over the cascades in order. This is bilinear filtering with wrap-around (GL_REPEAT) in GL's
texel-centre convention: it equals ``texture()`` with LINEAR filtering of the cascade's N x N field at
``uv = x0 / L + 0.5 / N`` (texel centres at (i + 0.5) / N; tested against
:func:`ocean_ref.twin.shading.sample_bilinear_repeat`), and the same interpolant as the strategy's CPU
sampling (:meth:`SpectralOcean.surface`). The filter is written out with ``texelFetch`` instead of the
hardware's LINEAR filter because GPUs blend with 8-bit fixed-point weights (1/256 of a texel; CUDA
Programming Guide, "Linear Filtering"), which would move a 1 m wave by up to ~1e-3 m and break the
twin's 1e-4 agreement; written out, every GL implementation computes what this numpy code computes.
The wrap is taken before the scaling so that the float32 texel coordinate keeps its sub-texel
precision far from the origin (``k L`` is exact for tile sizes of few binary digits, e.g. 400, 64, 10).

The normal and Jacobian come from the sampled derivative fields (not from differentiating the
interpolant), like a normal texture: ``B = (1 + dDx/dx, deta/dx, dDx/dz)``, ``T = (dDx/dz, deta/dz,
1 + dDz/dz)``, ``N = normalize(T x B)``, ``J = B.x T.z - T.x B.z`` (:func:`surface_from_fields`).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .base import Surface


def surface_from_fields(x0, z0, eta, dx, dz, ex, ez, dxx, dzz, dxz) -> Surface:
    """The displaced point, frame and Jacobian from the sampled fields (module docstring), in the
    fields' dtype: P = (x0 + Dx, eta, z0 + Dz), B = dP/dx0, T = dP/dz0, N = T x B normalised."""
    one = eta.dtype.type(1)
    bx, by, bz = dxx + one, ex, dxz  # B = dP/dx0
    tx, ty, tz = dxz, ez, dzz + one  # T = dP/dz0
    nx, ny, nz = ty * bz - tz * by, tz * bx - tx * bz, tx * by - ty * bx  # T x B
    inv = 1 / np.sqrt(nx * nx + ny * ny + nz * nz)
    return Surface(positions=np.stack([x0 + dx, eta, z0 + dz], -1),
                   normals=np.stack([nx * inv, ny * inv, nz * inv], -1),
                   tangents=np.stack([tx, ty, tz], -1), binormals=np.stack([bx, by, bz], -1),
                   jacobian=bx * tz - tx * bz)


@dataclass(frozen=True, eq=False)
class CascadeMaps:
    """The atlas of one moment (read-only float32, see the module docs) and the cascades' tile sizes."""

    atlas: np.ndarray  # (C N, 2 N, 4) float32
    tiles: tuple[float, ...]  # L_c (m)

    @property
    def n(self) -> int:
        """FFT grid points per side (a power of two)."""
        return self.atlas.shape[1] // 2

    @property
    def cascades(self) -> int:
        return len(self.tiles)

    def uniforms(self) -> np.ndarray:
        """(C, 4) float32 ``(L, 1 / L, N / L, 0)``: the shader's ``cascade[c]`` (and the twin's values)."""
        L = np.asarray(self.tiles, np.float64)
        return np.stack([L, 1.0 / L, self.n / L, np.zeros_like(L)], -1).astype(np.float32)

    def sample(self, x0, z0, half: int | None = None) -> np.ndarray:
        """(M, 8) float32 fields summed over the cascades at the rest points (or (M, 4) of ``half``
        0 or 1 only): the shader's ``cascade_sum``, op for op (module docstring)."""
        f32 = np.float32
        x = np.ascontiguousarray(np.asarray(x0, f32).reshape(-1))
        z = np.ascontiguousarray(np.asarray(z0, f32).reshape(-1))
        n, mask = self.n, self.n - 1
        halves = (0, 1) if half is None else (int(half),)
        out = np.zeros((len(x), 4 * len(halves)), f32)
        for c, (L, inv_l, scale, _) in enumerate(self.uniforms()):
            cells = []
            for p in (x, z):
                r = p - np.floor(p * inv_l) * L  # wrapped into the tile (float32, as the shader)
                u = r * scale
                fl = np.floor(u)
                i0 = fl.astype(np.int64) & mask
                cells.append((i0, (i0 + 1) & mask, u - fl))
            (i0, i1, fx), (j0, j1, fz) = cells
            gx, gz = f32(1) - fx, f32(1) - fz
            w = [(gx * gz)[:, None], (fx * gz)[:, None], (gx * fz)[:, None], (fx * fz)[:, None]]
            rows0, rows1 = c * n + j0, c * n + j1
            for o, h in enumerate(halves):
                a = self.atlas
                v = (w[0] * a[rows0, 2 * i0 + h] + w[1] * a[rows0, 2 * i1 + h]
                     + w[2] * a[rows1, 2 * i0 + h] + w[3] * a[rows1, 2 * i1 + h])
                out[:, 4 * o: 4 * o + 4] += v
        return out

    def surface(self, x0, z0) -> Surface:
        """The texture path's displaced surface at the rest points (float32): what the vertex shader
        draws and the fragment shader shades with, for the Frame's (deferred) geometry and the twin."""
        x = np.asarray(x0, np.float32).reshape(-1)
        z = np.asarray(z0, np.float32).reshape(-1)
        s = self.sample(x, z)
        return surface_from_fields(x, z, *(s[:, i] for i in range(8)))
