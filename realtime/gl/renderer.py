"""The ModernGL renderer of OceanApp: a skybox and the water, drawn from a Frame into float targets.

One :class:`Renderer` per ModernGL context. It owns every GL object it creates and caches them; per frame
it re-uploads only the vertex buffers and the uniforms. The jobs live in their own modules, the Renderer
puts them in order:

* :mod:`realtime.gl.switches` -- the fidelity switches as ``#define``s and the cache of programs;
* :mod:`realtime.gl.uniforms` -- every value the shaders read, from the Frame;
* :mod:`realtime.gl.resources` -- textures, vertex and index buffers, vertex arrays, render targets
  (and the Frame checks before an upload);
* :mod:`realtime.gl.readback` -- the layer layout of the target and its read into numpy.

Use with any context
--------------------
Headless (captures, tests, benchmarks)::

    from realtime.gl import Renderer, headless_context
    r = Renderer(headless_context())
    result = r.render(frame)              # RenderResult: rgb (H, W, 3) float32, row 0 = top, and layers

In a window (the viewer): make the window's context current, wrap it and draw into any framebuffer of
that context, e.g. the renderer's float target for a tone-mapping pass, or ``ctx.screen`` directly::

    ctx = realtime.gl.wrap_context()      # after glfw.make_context_current(window) (GLX/WGL/CGL)
    r = Renderer(ctx)
    r.prepare(frame)                      # uploads; once per frame
    r.draw(frame, layers=False)           # into r.target(frame.size, layers=False): RGBA32F, RGB + mask
    hdr = r.target(frame.size, layers=False).color_attachments[0]   # texture for a tone-map pass
    r.draw(frame, framebuffer=ctx.screen) # or straight into the window (values clip at 1 there)

The mesh goes to GL in its own order and layout (:mod:`realtime.gl.vertex_order`): vertex buffers in
rows padded to ``vertex_stride(cols)`` and the triangles quad by quad, near rows first, for the vertex
cache of Mesa's draw module; the mesh is the Frame's, only depth-buffer ties can change.
The fidelity switches are compiled into the water programs (one program per configuration, see
:meth:`Renderer.program`); everything else the shaders read is a uniform.

``layers=False`` skips the P/N/factor attachments (cheaper; the default ``layers=True`` target has all
four, as captures need). ``draw`` binds the framebuffer it draws into and sets the viewport to the
frame's camera size (match the camera size to the window, or blit); the caller owns a framebuffer it
passes. State the renderer changes: depth test/func/mask, blend and cull off, texture units 0-2.
A standalone EGL context cannot be wrapped (glcontext has no EGL "detect" mode): use the context that
:func:`~realtime.gl.headless_context` returns.

Targets and layers: :mod:`realtime.gl.readback` (``LAYOUT``; the shaders' ``outputs.glsl``); readbacks are
flipped once, in :meth:`Renderer.read`, so that row 0 is the top row.

Shading (the contract shared with the Mitsuba twin's matched mode; docs/design.md §3, the shaders say the
same): per pixel with E = eye, P = interpolated world position, I = normalize(P - E), N =
normalize(interpolated vertex normal) -- GerstnerPerlin: N' = normalize(bumpyness (T n.x + B n.y) + N n.z), T
= dP/dz0 and B = dP/dx0 interpolated unnormalised, n from the normal map at uv * foam_tile / normal_map_tile;
the spectrum's texture path: N and the Jacobian per pixel from the cascade maps at the interpolated rest
point (realtime/waves/cascade_maps.py) --, cos = max(-dot(I, N), 0): colour = mix(fog_colour,
mix(foam(uv), mix(deep, env(reflect(I, N)), F),
foamFactor) + spec, fogFactor). The switchable terms (F, foamFactor, spec, fog), their modes, defines,
uniforms and numpy references are declared once in :mod:`realtime.shading_terms`.

References
----------
Fournier & Reeves, "A simple model of ocean waves", SIGGRAPH 1986; Tessendorf, "Simulating ocean water",
2001; Schlick, "An inexpensive BRDF model for physically-based rendering", 1994; the OceanApp thesis
(docs/design.md).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from .context import gl_flush
from .readback import LAYER_NAMES, LAYOUT, N_ATTACHMENTS, Readback, RenderResult
from .resources import MAX_TARGETS, VERTEX_INPUTS, DrawError, Resources, check_frame, water_mode
from .switches import (
    DEFINES,
    Programs,
    fidelity_defines,
    frame_switches,
)
from .uniforms import (
    MAX_WAVES,
    SKY_FRACTION,
    cascade_defines,
    set_uniform,
    sky_uniforms,
    water_uniforms,
    wave_uniform_arrays,
    write_mat,
    write_wave_uniforms,
)

# the names callers import from here (the parts live in the modules above)
__all__ = ["DEFINES", "ENV_LOOKUPS", "FACE_ROTATIONS", "LAYER_NAMES", "LAYOUT", "MAX_TARGETS", "MAX_WAVES",
           "N_ATTACHMENTS", "SKY_FRACTION", "VERTEX_INPUTS", "WATER_BATCHES", "DrawError", "RenderResult",
           "Renderer", "fidelity_defines"]

ENV_LOOKUPS = ("equirect", "cube")
# The water is submitted in this many consecutive index ranges with a glFlush after each: llvmpipe then
# rasterises and shades one batch on its threads while the application thread runs the vertex shader
# and bins the next (one draw call is binned whole before any pixel is shaded). The triangles keep
# their order and the depth test sees them as before, so the image is bit-identical (tested); 8 was the
# fastest of 1-32 at 1280x720 (draw 67 -> 57 ms, best of 14; re-checked after the vertex_order change:
# 8-16 tie, 1 is 15 % slower); on a GPU the flushes cost next to nothing.
WATER_BATCHES = 8

# The six skybox faces as rotations of the shared +Z quad: +X, -X, +Y, -Y, +Z, -Z.
# Each entry: the images of the quad's x, y and z axes (the quad lies on z = 1, so the third is the face's
# outward direction); they become the columns of the face's rotation.
_FACES = {
    "+x": ((0, 0, -1), (0, 1, 0), (1, 0, 0)),
    "-x": ((0, 0, 1), (0, 1, 0), (-1, 0, 0)),
    "+y": ((1, 0, 0), (0, 0, -1), (0, 1, 0)),
    "-y": ((1, 0, 0), (0, 0, 1), (0, -1, 0)),
    "+z": ((1, 0, 0), (0, 1, 0), (0, 0, 1)),
    "-z": ((-1, 0, 0), (0, 1, 0), (0, 0, -1)),
}
FACE_ROTATIONS = {k: np.array(v, np.float64).T for k, v in _FACES.items()}


class Renderer:
    """Draws :class:`~realtime.frame.Frame` objects with one ModernGL context (see the module docs).

    Parameters
    ----------
    ctx : moderngl.Context
        A context of OpenGL >= 3.3 core (:func:`realtime.gl.headless_context` or
        :func:`realtime.gl.wrap_context`).
    shader_dir : Path, optional
        Folder of the ``.glsl`` files (default ``realtime/shaders``).
    env_lookup : {"equirect", "cube"}
        How the sky and the reflections read the environment: the equirect map in Mitsuba's mapping
        (default; what the comparison with the twin uses), or the thesis' cube map resampled from it
        (:mod:`realtime.gl.cubemap`) with ``cube_size`` texels per face edge (default: the map's height).
    """

    # GerstnerPerlin's uniform arrays (realtime.gl.uniforms), kept here for callers of the class
    wave_uniform_arrays = staticmethod(wave_uniform_arrays)
    write_wave_uniforms = staticmethod(write_wave_uniforms)

    def __init__(self, ctx, shader_dir: str | Path | None = None, env_lookup: str = "equirect",
                 cube_size: int | None = None):
        import moderngl

        if env_lookup not in ENV_LOOKUPS:
            raise ValueError(f"env_lookup must be one of {', '.join(ENV_LOOKUPS)} (got {env_lookup!r})")
        self.ctx = ctx
        self._mgl = moderngl
        self.env_lookup = env_lookup
        self.cube_size = cube_size
        self.make_current()
        self.shader_dir = Path(shader_dir) if shader_dir is not None else None
        self._programs = Programs(ctx, {**DEFINES, "ENV_CUBE": int(env_lookup == "cube")}, self.shader_dir)
        self._res = Resources(ctx)
        # the caches by slot, under the names the renderer's tests inspect
        self._targets, self._tex, self._bufs, self._vaos = (self._res.targets, self._res.tex, self._res.bufs,
                                                            self._res.vaos)
        self._readback = Readback()
        self.water_batches = WATER_BATCHES
        self._index_count = 0
        self._mode: str | None = None  # 'general' | 'gp' | 'fft'
        # the skybox: ONE quad geometry (+Z face, two triangles) shared by six faces
        quad = np.array([[-1, -1, 1], [1, -1, 1], [1, 1, 1], [-1, -1, 1], [1, 1, 1], [-1, 1, 1]], np.float32)
        self._sky_vbo = ctx.buffer(quad.tobytes())
        self._sky_vao = ctx.vertex_array(self.program("sky"), [(self._sky_vbo, "3f", "inCorner")])

    def make_current(self) -> None:
        """Make this renderer's context current in this thread. Every public method calls it first:
        with several contexts in one process (a test's own, a capture's, a window's), GL calls go to
        whichever context is current, and another one may have been made current since."""
        self.ctx.__enter__()

    # ------------------------------------------------------------------------------------------------
    def program(self, name: str, varyings: tuple[str, ...] = (), wave_count: int = 0,
                switches: dict[str, str] | None = None, defines: dict[str, int] | None = None):
        """The cached program ``<name>_vs.glsl`` + ``<name>_fs.glsl`` (vertex only with ``varyings``).

        ``wave_count`` is the GerstnerPerlin loop length, compiled in as ``WAVE_COUNT`` (one program per
        count; the life cycle keeps the count, so this compiles once per scene). ``switches`` are the
        fidelity switches (``{"fresnel": "exact", ...}``, missing ones at the scene defaults), compiled in
        as ``FRESNEL_MODEL``, ``FOAM_MODEL``, ``FOG_MODEL`` and ``SPECULAR_MODEL``: one program per
        configuration, built the first time it is drawn (:mod:`realtime.gl.switches`). ``defines`` are
        the program's own compile-time sizes (:func:`cascade_defines` for ``water_fft``).
        """
        self.make_current()
        return self._programs.get(name, varyings, wave_count, switches, defines)

    def _water_program(self, frame):
        sw = frame_switches(frame)
        if self._mode == "gp":
            return self.program("water_gp", wave_count=len(frame.waves), switches=sw)
        if self._mode == "fft":
            return self.program("water_fft", switches=sw, defines=cascade_defines(frame.cascade_maps))
        return self.program("water", switches=sw)

    def target(self, size: tuple[int, int], layers: bool = True):
        """The cached float framebuffer of ``size`` (W, H) with a depth buffer: four RGBA32F attachments
        (``layers=True``, see ``LAYOUT``) or only attachment 0, RGB + mask (cheaper: the shaders' other
        outputs have no draw buffer and are dropped)."""
        self.make_current()
        return self._res.target(size, layers)

    # ------------------------------------------------------------------------------------------------
    def prepare(self, frame) -> None:
        """Upload what changed since the last frame: vertex buffers, indices if the grid changed, textures.

        Raises
        ------
        DrawError
            The Frame's arrays are inconsistent (shapes, indices out of range, missing normal map).
        """
        self.make_current()
        res = self._res
        if self.env_lookup == "cube":
            res.cube(frame.environment, self.cube_size)
        else:
            res.texture("env", frame.environment.data, repeat_y=False)
        res.texture("foam", frame.foam_texture, repeat_y=True)
        if not frame.visible or frame.indices.size == 0:
            self._index_count = 0
            return
        check_frame(frame)
        mode = water_mode(frame)
        if mode == "gp":
            res.texture("normal", frame.normal_map, repeat_y=True)
        elif mode == "fft":
            res.texture("cascades", frame.cascade_maps.atlas, repeat_y=True)  # read by texelFetch
        realloc = res.upload_grid(frame)
        self._mode = mode
        prog = self._water_program(frame)
        realloc |= res.upload_vertices(frame, mode, prog)
        res.water_vao(mode, prog, rebuild=realloc)
        self._index_count = frame.indices.size

    # ------------------------------------------------------------------------------------------------
    def draw(self, frame, framebuffer=None, layers: bool = True) -> None:
        """Draw the prepared frame (call :meth:`prepare` first) into ``framebuffer`` (default: the cached
        float target of the camera's size, with or without the extra ``layers``).

        The water goes first with the depth test; the skybox follows at depth 1 (its vertex shader puts
        it on the far plane) with depth func <=, so it is shaded only where no water was drawn.
        """
        mgl = self._mgl
        fbo = self._begin(frame, framebuffer, layers)
        self.ctx.disable(mgl.BLEND | mgl.CULL_FACE)
        fbo.depth_mask = True
        fbo.clear(0.0, 0.0, 0.0, 0.0, depth=1.0)
        self._res.bind_textures(self.env_lookup)
        self.ctx.enable(mgl.DEPTH_TEST)
        self.ctx.depth_func = "<"
        if self._index_count:
            prog = self._water_program(frame)
            water_uniforms(prog, frame)
            vao, tri = self._res.vaos[self._mode], self._index_count // 3
            nb = max(1, min(int(self.water_batches), tri))
            edges = [3 * (tri * k // nb) for k in range(nb + 1)]
            for first, last in zip(edges[:-1], edges[1:], strict=True):
                vao.render(mgl.TRIANGLES, vertices=last - first, first=first)
                if nb > 1:
                    gl_flush()
        # skybox: six faces of one shared quad, each placed by its own rotation; no depth writes
        sky = self.program("sky")
        sky_uniforms(sky, frame)
        self.ctx.depth_func = "<="
        fbo.depth_mask = False
        for R in FACE_ROTATIONS.values():
            write_mat(sky, "faceModel", R)
            self._sky_vao.render(mgl.TRIANGLES)
        fbo.depth_mask = True
        self.ctx.depth_func = "<"
        self.ctx.disable(mgl.DEPTH_TEST)

    def _begin(self, frame, framebuffer, layers: bool):
        """Make the context current; bind ``framebuffer`` (default: the cached target) at the camera size."""
        self.make_current()
        cam = frame.camera
        fbo = framebuffer if framebuffer is not None else self.target((cam.width, cam.height), layers)
        fbo.use()
        self.ctx.viewport = (0, 0, cam.width, cam.height)
        return fbo

    def draw_trivial(self, frame, framebuffer=None, layers: bool = False) -> None:
        """The benchmark's baseline: the same (prepared) mesh with a trivial shader, no sky, no textures."""
        mgl = self._mgl
        self._begin(frame, framebuffer, layers).clear(0.0, 0.0, 0.0, 0.0, depth=1.0)
        if not self._index_count:
            return
        prog = self.program("trivial")
        vao = self._res.trivial_vao(self._mode, prog)
        write_mat(prog, "mvp", frame.camera.view_projection)
        set_uniform(prog, "colour", (0.5, 0.5, 0.5))
        self.ctx.enable(mgl.DEPTH_TEST)
        vao.render(mgl.TRIANGLES)
        self.ctx.disable(mgl.DEPTH_TEST)

    def read(self, size: tuple[int, int], layers: bool = True, framebuffer=None) -> RenderResult:
        """Read the float target back; the one place where GL's bottom-up rows are flipped (row 0 = top).

        ``layers=False`` reads attachment 0 only (RGB + mask) of the colour-only target (draw with
        ``layers=False`` too).
        """
        self.make_current()
        fbo = framebuffer if framebuffer is not None else self.target(size, layers)
        return self._readback.read(fbo, size, layers)

    def render(self, frame, layers: bool = True) -> RenderResult:
        """Prepare, draw and read back one frame at its camera's size."""
        self.prepare(frame)
        self.draw(frame, layers=layers)
        return self.read(frame.size, layers=layers)

    def release(self) -> None:
        """Free every GL object this renderer made (the context stays)."""
        self.make_current()
        self._res.release()
        self._programs.release()
        self._sky_vao.release()
        self._sky_vbo.release()
        self._readback.release()
