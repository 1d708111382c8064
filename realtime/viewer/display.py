"""The viewer's display passes (any ModernGL context): HDR tone map to the window, HUD overlay.

The renderer draws the frame into a float (HDR) target; :class:`DisplayPasses` maps it to display
sRGB with the same curve as :func:`realtime.exr.tonemap_srgb` (exposure in stops, clip, the sRGB
OETF of IEC 61966-2-1), then blends the HUD raster over it. Both passes draw one rectangle generated
in the vertex shader, so they need no vertex buffer; they work on a window's default framebuffer
and on an offscreen one alike (the tests use a headless EGL context).
"""

from __future__ import annotations

import numpy as np

from ..gl.program import build_program

# sRGB OETF (IEC 61966-2-1): V = SLOPE * L for L <= CUT, else SCALE * L^(1/GAMMA) - OFFSET.
SRGB_OETF = {"SRGB_CUT": 0.0031308, "SRGB_SLOPE": 12.92, "SRGB_SCALE": 1.055, "SRGB_OFFSET": 0.055,
             "SRGB_GAMMA": 2.4}
HUD_MARGIN = 8  # px between the HUD box and the window's top-left corner


class DisplayPasses:
    """Tone map (HDR texture -> current framebuffer) and HUD overlay, on one ModernGL context."""

    def __init__(self, ctx):
        self.ctx = ctx
        self.tonemap_prog = build_program(ctx, "viewer_quad_vs.glsl", "viewer_tonemap_fs.glsl",
                                          defines=SRGB_OETF)
        self.hud_prog = build_program(ctx, "viewer_quad_vs.glsl", "viewer_hud_fs.glsl")
        self.tonemap_vao = ctx.vertex_array(self.tonemap_prog, [])
        self.hud_vao = ctx.vertex_array(self.hud_prog, [])
        self.hud_tex = None
        self._upload = None  # texture for HDR images handed over as numpy arrays

    def upload_hdr(self, rgb: np.ndarray):
        """A float texture holding ``rgb`` (H, W, 3|4), row 0 = top; reused while the size stays."""
        import moderngl

        rgb = np.ascontiguousarray(rgb[..., :3], np.float32)
        H, W = rgb.shape[:2]
        if self._upload is None or self._upload.size != (W, H):
            if self._upload is not None:
                self._upload.release()
            self._upload = self.ctx.texture((W, H), 3, dtype="f4")
            self._upload.filter = (moderngl.LINEAR, moderngl.LINEAR)
        self._upload.write(rgb.tobytes())
        return self._upload

    def tonemap(self, hdr, exposure: float, *, flip_y: bool = False) -> None:
        """Draw ``hdr`` (a texture) over the whole viewport of the bound framebuffer.

        ``flip_y``: the texture's row 0 is the image's top row (an :meth:`upload_hdr` texture); a
        texture rendered by GL has row 0 at the bottom and needs no flip.
        """
        import moderngl

        self.ctx.disable(moderngl.DEPTH_TEST | moderngl.BLEND)
        hdr.use(location=0)
        p = self.tonemap_prog
        p["hdr"].value = 0
        p["exposure_scale"].value = float(2.0 ** exposure)
        p["flip_y"].value = bool(flip_y)
        p["rect"].value = (-1.0, -1.0, 1.0, 1.0)
        self.tonemap_vao.render(moderngl.TRIANGLE_STRIP, vertices=4)

    def set_hud(self, image: np.ndarray) -> None:
        """Upload a new HUD raster (H, W, 4) uint8, row 0 = top."""
        import moderngl

        H, W = image.shape[:2]
        if self.hud_tex is None or self.hud_tex.size != (W, H):
            if self.hud_tex is not None:
                self.hud_tex.release()
            self.hud_tex = self.ctx.texture((W, H), 4)
            self.hud_tex.filter = (moderngl.NEAREST, moderngl.NEAREST)
        self.hud_tex.write(np.ascontiguousarray(image, np.uint8).tobytes())

    def draw_hud(self, viewport: tuple[int, int]) -> None:
        """Blend the HUD box, pixel for pixel, at the top-left corner of a ``(W, H)`` framebuffer."""
        import moderngl

        if self.hud_tex is None:
            return
        W, H = viewport
        w, h = self.hud_tex.size
        # pixel rectangle -> NDC, y up: the box's top edge sits HUD_MARGIN below the window's top
        x0, x1 = -1.0 + 2.0 * HUD_MARGIN / W, -1.0 + 2.0 * (HUD_MARGIN + w) / W
        y1, y0 = 1.0 - 2.0 * HUD_MARGIN / H, 1.0 - 2.0 * (HUD_MARGIN + h) / H
        self.ctx.enable(moderngl.BLEND)
        self.ctx.blend_func = moderngl.SRC_ALPHA, moderngl.ONE_MINUS_SRC_ALPHA
        self.hud_tex.use(location=0)
        self.hud_prog["hud"].value = 0
        self.hud_prog["rect"].value = (x0, y0, x1, y1)
        self.hud_vao.render(moderngl.TRIANGLE_STRIP, vertices=4)
        self.ctx.disable(moderngl.BLEND)

    def release(self) -> None:
        for obj in (self.tonemap_vao, self.hud_vao, self.tonemap_prog, self.hud_prog, self.hud_tex,
                    self._upload):
            if obj is not None:
                obj.release()
