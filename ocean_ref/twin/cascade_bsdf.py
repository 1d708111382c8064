"""``cascadenormal``: a BSDF that shades its nested BSDF with the spectrum's per-pixel normal.

The physical twin of the spectrum's texture path (``realtime/waves/cascade_maps.py``): GL takes the
normal per pixel from the cascade maps at the interpolated rest point, so the path tracer must too,
or the judge would price the missing detail with the shortcuts. At a hit the mesh's UV is the rest
point over the foam tile (``Frame.uvs``), so ``x0 = uv * uv_scale`` (``uv_scale = shading.foam_tile``);
the cascades are sampled there exactly as ``cascades.glsl`` and :meth:`CascadeMaps.sample` do
(wrapped texel coordinate, four texels, bilinear weights, summed over the cascades), giving
``B = (1 + dDx/dx, deta/dx, dDx/dz)``, ``T = (dDx/dz, deta/dz, 1 + dDz/dz)`` and the world normal
``N = normalize(T x B)``. The nested BSDF then sees the shading frame (s, t, N) with
``s = normalize(dp/du - N (N . dp/du))`` (Gram-Schmidt, as Mitsuba's ``normalmap``), and directions are
carried between the frames like ``normalmap`` does (a sampled direction on the wrong side of the
geometric surface is dropped).

Properties: ``bsdf`` (nested), ``bitmap`` (an ``mi.Bitmap``) or ``filename`` (an EXR) holding the
(C N) x (2 N) x 4 atlas, ``tiles`` (the tile sizes, comma-separated, metres) and ``uv_scale``.

``cascadefoam`` (a texture, :func:`foam_weight`): the per-hit foam weight 1 - foamFactor from the
same N and J, for ``foamblend``'s ``vertex_weight`` (GL's fragment shader takes the foam factor per
pixel too): the contract's modes written once more in Dr.Jit, as ``foam.glsl`` writes them in GLSL.
"""

from __future__ import annotations

import numpy as np

PLUGIN_NAME = "cascadenormal"
FOAM_PLUGIN_NAME = "cascadefoam"  # the foam weight 1 - foamFactor per hit (a texture)
_registered: set[str] = set()


def properties(frame) -> dict:
    """The plugin's dictionary for ``frame`` (nested BSDF added by the caller as ``bsdf``)."""
    import mitsuba as mi

    m = frame.cascade_maps
    return {"type": PLUGIN_NAME, "bitmap": mi.Bitmap(np.array(m.atlas, np.float32)),  # a writable copy
            "tiles": ",".join(repr(float(L)) for L in m.tiles), "uv_scale": float(frame.shading.foam_tile)}


def foam_weight(frame) -> dict:
    """The ``cascadefoam`` texture of ``frame``: foamblend's per-hit weight factor 1 - foamFactor from
    the maps (the mode and parameters of the Frame's ``shading.foam``, not ``off``)."""
    from realtime.shading_terms import FOAM

    a = FOAM.arguments(frame)
    return {**properties(frame), "type": FOAM_PLUGIN_NAME, "mode": str(frame.shading.foam),
            "threshold": float(a["threshold"]), "breaking": bool(a["breaking"])}


def register(mi) -> None:
    """Register :data:`PLUGIN_NAME` for the active variant (once per variant)."""
    variant = mi.variant()
    if variant in _registered:
        return
    import drjit as dr

    from realtime.waves.cascade_maps import CascadeMaps

    class Maps:
        """The atlas as Dr.Jit data and the shader's sampling (module docstring), from plugin props."""

        def __init__(self, props):
            if "bitmap" in props:
                bmp = props["bitmap"]
            else:  # an export's scene.xml: the EXR beside it
                bmp = mi.Bitmap(str(mi.file_resolver().resolve(props["filename"])))
            atlas = np.array(bmp, np.float32)
            tiles = tuple(float(x) for x in str(props["tiles"]).split(","))
            if atlas.ndim != 3 or atlas.shape[2] != 4 or atlas.shape[0] != len(tiles) * atlas.shape[1] // 2:
                raise ValueError(f"{PLUGIN_NAME}: atlas of shape {atlas.shape} for {len(tiles)} cascades; "
                                 "expected (C N, 2 N, 4)")
            maps = CascadeMaps(atlas=atlas, tiles=tiles)
            self.n, self.width = maps.n, 2 * maps.n
            self.cascade = [tuple(float(v) for v in row[:3]) for row in maps.uniforms()]
            # JIT variants gather from a device array; scalar variants index the numpy array
            self.jit = dr.is_jit_v(mi.Float)
            self.atlas = mi.Float(atlas.ravel()) if self.jit else atlas.ravel()
            self.uv_scale = float(props["uv_scale"])

        def _texel(self, c, h, i, j, ch, active):
            idx = ((c * self.n + j) * self.width + 2 * i + h) * 4 + ch
            if not self.jit:
                return float(self.atlas[int(idx)])
            return dr.gather(mi.Float, self.atlas, idx, active)

        def frame(self, si, active):
            """(world normal N, Jacobian J) of the cascade maps at the hit's rest point."""
            x0 = [si.uv.x * self.uv_scale, si.uv.y * self.uv_scale]
            mask = self.n - 1
            ex = mi.Float(0.0)
            d = [mi.Float(0.0) for _ in range(4)]
            for c, (L, inv_l, scale) in enumerate(self.cascade):
                cell = []
                for p in x0:
                    u = (p - dr.floor(p * inv_l) * L) * scale
                    fl = dr.floor(u)
                    i0 = mi.Int32(fl) & mask
                    cell.append((i0, (i0 + 1) & mask, u - fl))
                (i0, i1, fx), (j0, j1, fz) = cell
                gx, gz = 1.0 - fx, 1.0 - fz
                corners = ((gx * gz, i0, j0), (fx * gz, i1, j0), (gx * fz, i0, j1), (fx * fz, i1, j1))
                for w, i, j in corners:
                    ex += w * self._texel(c, 0, i, j, 3, active)
                    for k in range(4):
                        d[k] += w * self._texel(c, 1, i, j, k, active)
            B = mi.Vector3f(d[1] + 1.0, ex, d[3])
            T = mi.Vector3f(d[3], d[0], d[2] + 1.0)
            return dr.normalize(dr.cross(T, B)), B.x * T.z - T.x * B.z

    class CascadeNormal(mi.BSDF):
        def __init__(self, props):
            mi.BSDF.__init__(self, props)
            self.nested = props["bsdf"]
            self.maps = Maps(props)
            self.m_components = [self.nested.flags()]
            self.m_flags = self.nested.flags()

        def normal(self, si, active):
            """The world normal of the cascade maps at the hit's rest point (module docstring)."""
            return self.maps.frame(si, active)[0]

        def perturbed(self, si, active):
            n = self.normal(si, active)
            s = dr.normalize(si.dp_du - n * dr.dot(n, si.dp_du))
            psi = mi.SurfaceInteraction3f(si)
            psi.sh_frame = mi.Frame3f(s, dr.cross(n, s), n)
            psi.wi = psi.to_local(si.to_world(si.wi))
            return psi

        def sample(self, ctx, si, sample1, sample2, active):
            psi = self.perturbed(si, active)
            bs, w = self.nested.sample(ctx, psi, sample1, sample2, active)
            wo = psi.to_world(bs.wo)
            ok = active & (mi.Frame3f.cos_theta(bs.wo) * dr.dot(wo, si.n) > 0.0)
            bs.wo = si.to_local(wo)
            return bs, dr.select(ok, w, 0.0)

        def _wo(self, si, psi, wo, active):
            pwo = psi.to_local(si.to_world(wo))
            return pwo, active & (mi.Frame3f.cos_theta(wo) * mi.Frame3f.cos_theta(pwo) > 0.0)

        def eval(self, ctx, si, wo, active):
            psi = self.perturbed(si, active)
            pwo, ok = self._wo(si, psi, wo, active)
            return dr.select(ok, self.nested.eval(ctx, psi, pwo, ok), 0.0)

        def pdf(self, ctx, si, wo, active):
            psi = self.perturbed(si, active)
            pwo, ok = self._wo(si, psi, wo, active)
            return dr.select(ok, self.nested.pdf(ctx, psi, pwo, ok), 0.0)

        def eval_pdf(self, ctx, si, wo, active):
            psi = self.perturbed(si, active)
            pwo, ok = self._wo(si, psi, wo, active)
            e, p = self.nested.eval_pdf(ctx, psi, pwo, ok)
            return dr.select(ok, e, 0.0), dr.select(ok, p, 0.0)

        def traverse(self, cb):
            pass

        def to_string(self):
            return f"CascadeNormal[{len(self.maps.cascade)} cascades, N = {self.maps.n}]"

    class CascadeFoam(mi.Texture):
        """1 - foamFactor per hit from the maps' N and J: the contract's FOAM modes
        (realtime/shading_terms.py, foam.glsl) -- heuristic N.y (0 where J <= 0 with ``breaking``),
        folding clamp(J / threshold, 0, 1)."""

        def __init__(self, props):
            mi.Texture.__init__(self, props)
            self.maps = Maps(props)
            self.mode = str(props["mode"])
            self.threshold = float(props["threshold"])
            self.breaking = bool(props["breaking"])

        def eval_1(self, si, active=True):
            N, J = self.maps.frame(si, active)
            if self.mode == "folding":
                ff = dr.clip(J / self.threshold, 0.0, 1.0)
            else:
                ff = dr.select(J <= 0.0, 0.0, N.y) if self.breaking else N.y
            return dr.clip(1.0 - ff, 0.0, 1.0)

        def eval(self, si, active=True):
            return mi.Color3f(self.eval_1(si, active))

        def mean(self):
            return 0.5

        def traverse(self, cb):
            pass

        def to_string(self):
            return f"CascadeFoam[{self.mode}]"

    mi.register_bsdf(PLUGIN_NAME, lambda props: CascadeNormal(props))
    mi.register_texture(FOAM_PLUGIN_NAME, lambda props: CascadeFoam(props))
    _registered.add(variant)
