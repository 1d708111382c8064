"""The real-time shading contract in numpy: one evaluation per pixel from the hit's triangle and barycentrics.

This is the Mitsuba twin's *matched* mode (and is reusable by the judge): the GLSL of
``realtime/shaders/shading.glsl`` term by term, in float64, for the hits that Mitsuba's ray tracer
found at the exact pixel centres. Per water pixel, with E the eye, P the interpolated position,
I = normalize(P - E), N the shading normal and cos = max(-I.N, 0) (spec §3, the thesis' ch. 5.3):

* R = reflect(I, N), reflected = env(R) (Mitsuba's envmap mapping, :meth:`realtime.envmap.EnvMap.lookup`)
* F = fresnel(cos) of ``shading.fresnel``
* colourFresnel = mix(deep, reflected, F); colourFoam = mix(foam_tex(uv), colourFresnel, foamFactor)
* colour = colourFoam + the glint of ``shading.specular``
* colour = the fog of ``shading.fog`` on colour, from the interpolated fogExponent

Each switchable term (F, foamFactor, the glint, the fog) is the numpy reference of the shading contract
(:mod:`realtime.shading_terms`), evaluated with the Frame's mode and parameters; the same module gives
the GL programs their defines and uniforms.

Sky pixels take env(view ray). Per-vertex quantities (foam factor, fog exponent) are computed at the
vertices and interpolated with the barycentrics, exactly as GL's varyings (perspective-correct
interpolation equals barycentric interpolation on the 3D triangle).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from realtime.shading_terms import FOAM, FOG, FRESNEL, SPECULAR

LAYERS = ("RGB", "P", "N", "foam", "fresnel", "fog", "distance", "mask")


@dataclass(frozen=True, eq=False)
class Hits:
    """What the ray tracer found at the pixel centres of an (H, W) image.

    ``mask`` (H, W) bool: water; ``prim`` (M,) triangle index and ``bary`` (M, 3) barycentric weights
    (b0, b1, b2) of the M water pixels in row-major order; ``view`` (H, W, 3) unit ray directions.
    """

    mask: np.ndarray
    prim: np.ndarray
    bary: np.ndarray
    view: np.ndarray

    @property
    def shape(self) -> tuple[int, int]:
        return self.mask.shape


# ---------------------------------------------------------------------------------------------------
# textures and interpolation
def sample_bilinear_repeat(tex: np.ndarray, uv: np.ndarray) -> np.ndarray:
    """GL ``texture()`` with LINEAR filtering and REPEAT wrap; numpy row 0 is t = 0 (recipes §5).

    ``tex`` (H, W) or (H, W, C); ``uv`` (..., 2). Texel (i, j) sits at ((j + .5) / W, (i + .5) / H).
    """
    H, W = tex.shape[:2]
    x = np.asarray(uv[..., 0], np.float64) * W - 0.5
    y = np.asarray(uv[..., 1], np.float64) * H - 0.5
    x0 = np.floor(x)
    y0 = np.floor(y)
    fx, fy = x - x0, y - y0
    xa = x0.astype(np.int64) % W
    ya = y0.astype(np.int64) % H
    xb, yb = (xa + 1) % W, (ya + 1) % H
    t = tex.astype(np.float64)
    if t.ndim == 3:
        fx, fy = fx[..., None], fy[..., None]
    return ((1 - fx) * (1 - fy) * t[ya, xa] + fx * (1 - fy) * t[ya, xb]
            + (1 - fx) * fy * t[yb, xa] + fx * fy * t[yb, xb])


def interpolate(values: np.ndarray, indices: np.ndarray, prim: np.ndarray, bary: np.ndarray) -> np.ndarray:
    """Barycentric interpolation of per-vertex ``values`` (V, ...) on triangles ``prim`` -> (M, ...)."""
    tri = indices[prim].astype(np.int64)  # (M, 3)
    v = np.asarray(values, np.float64)
    b = bary if v.ndim == 1 else bary[..., None]
    return b[:, 0] * v[tri[:, 0]] + b[:, 1] * v[tri[:, 1]] + b[:, 2] * v[tri[:, 2]]


def barycentrics_on_rays(origin, dirs: np.ndarray, prim: np.ndarray, positions: np.ndarray,
                         indices: np.ndarray) -> np.ndarray:
    """Barycentric weights (M, 3) where rays ``origin + t dirs`` (M, 3) meet the planes of triangles ``prim``.

    Moller & Trumbore (1997) in float64: with e1 = p1 - p0, e2 = p2 - p0, s = o - p0, q = d x e2,
    b1 = (s.q) / (e1.q), b2 = (d.(s x e1)) / (e1.q). Given the triangle a ray tracer found, this removes
    the float32 rounding of its hit point, so every variant shades the same numbers.
    """
    tri = indices[prim].astype(np.int64)
    p = positions.astype(np.float64)
    p0 = p[tri[:, 0]]
    e1, e2 = p[tri[:, 1]] - p0, p[tri[:, 2]] - p0
    d = np.asarray(dirs, np.float64)
    s = np.asarray(origin, np.float64) - p0
    q = np.cross(d, e2)
    det = np.einsum("ij,ij->i", e1, q)
    det = np.where(np.abs(det) < 1e-300, 1e-300, det)  # a ray in the plane: never reported as a hit
    b1 = np.einsum("ij,ij->i", s, q) / det
    b2 = np.einsum("ij,ij->i", d, np.cross(s, e1)) / det
    return np.stack([1.0 - b1 - b2, b1, b2], -1)


def _normalize(v: np.ndarray) -> np.ndarray:
    n = np.linalg.norm(v, axis=-1, keepdims=True)
    return v / np.where(n == 0.0, 1.0, n)


def foam_factor_per_vertex(frame) -> np.ndarray:
    """The per-vertex foamFactor of ``shading.foam`` (1 = clear water, 0 = full foam; the contract's
    :data:`~realtime.shading_terms.FOAM` reference)."""
    return FOAM.on(frame, frame)


def uses_bump_map(frame) -> bool:
    """A GPU-displaced Frame (GerstnerPerlin) shades with its Perlin normal map, as its GL program does
    (spec §3, GerstnerPerlin shader pair)."""
    return frame.gpu_displacement and frame.normal_map is not None


def shading_normals(frame, prim: np.ndarray, bary: np.ndarray, uv: np.ndarray) -> np.ndarray:
    """N (M, 3): normalize(interpolated N), bump-mapped for GerstnerPerlin.

    GerstnerPerlin: n = normalize(normal_map(uv foam_tile / normal_map_tile) * 2 - 1) and
    N' = normalize(bumpyness (T n.x + B n.y) + N n.z) with T, B interpolated (not normalised).
    """
    N = _normalize(interpolate(frame.normals, frame.indices, prim, bary))
    if not uses_bump_map(frame):
        return N
    scale = frame.shading.foam_tile / frame.scene.waves.normal_map_tile
    n = _normalize(sample_bilinear_repeat(frame.normal_map, uv * scale) * 2.0 - 1.0)
    T = interpolate(frame.tangents, frame.indices, prim, bary)
    B = interpolate(frame.binormals, frame.indices, prim, bary)
    bump = frame.shading.bumpyness
    return _normalize(bump * (T * n[:, :1] + B * n[:, 1:2]) + N * n[:, 2:3])


# ---------------------------------------------------------------------------------------------------
# the contract
def shade(frame, hits: Hits) -> dict[str, np.ndarray]:
    """Evaluate the shading contract for every pixel; returns the float32 layers of :data:`LAYERS`.

    ``RGB`` (H, W, 3), ``P`` and ``N`` (H, W, 3), ``foam`` (1 - foamFactor), ``fresnel`` (F), ``fog``
    (fogFactor), ``distance`` (|P - E|) and ``mask`` (H, W); sky pixels hold 0 in all but ``RGB``.
    """
    H, W = hits.shape
    sh, water = frame.shading, frame.water
    E = np.asarray(frame.camera.eye, np.float64)
    m = hits.mask
    prim, bary = hits.prim, hits.bary
    out = {k: np.zeros((H, W, 3) if k in ("RGB", "P", "N") else (H, W), np.float64) for k in LAYERS}
    # sky pixels: env(view ray); the skybox is not fogged
    out["RGB"][~m] = frame.environment.lookup(hits.view[~m])
    if m.any():
        P = interpolate(frame.positions, frame.indices, prim, bary)
        uv = interpolate(frame.uvs, frame.indices, prim, bary)
        N = shading_normals(frame, prim, bary, uv)
        I = _normalize(P - E)
        IdotN = np.einsum("ij,ij->i", I, N)
        cos_i = -IdotN  # each Fresnel model clips it (but the unclamped power term, as the shader)
        # reflection of the sky, single bounce; transmission not traced (constant deep colour)
        R = I - 2.0 * IdotN[:, None] * N
        reflected = frame.environment.lookup(R)
        F = FRESNEL.on(frame, cos_i)
        deep = np.asarray(water.deep_colour, np.float64)
        colour = deep + (reflected - deep) * F[:, None]
        # foam: foamFactor per vertex, interpolated; the foam texture at uv
        ff = interpolate(foam_factor_per_vertex(frame), frame.indices, prim, bary)
        foam = sample_bilinear_repeat(frame.foam_texture, uv)
        colour = foam[:, None] + (colour - foam[:, None]) * ff[:, None]
        # the sun's glint
        colour = SPECULAR(sh.specular, colour, I, N, P=P, **SPECULAR.arguments(frame))
        # distance fog: fogExponent = |P_vertex - E| * density per vertex, interpolated
        fe = interpolate(np.linalg.norm(frame.positions.astype(np.float64) - E, axis=1) * sh.fog_density,
                         frame.indices, prim, bary)
        colour, fog = FOG.on(frame, colour, fe)
        out["RGB"][m] = colour
        out["P"][m] = P
        out["N"][m] = N
        out["foam"][m] = 1.0 - ff
        out["fresnel"][m] = F
        out["fog"][m] = fog
        out["distance"][m] = np.linalg.norm(P - E, axis=1)
        out["mask"][m] = 1.0
    return {k: v.astype(np.float32) for k, v in out.items()}
