"""The ModernGL renderer of OceanApp: a skybox and the water, drawn from a Frame into float targets.

One :class:`Renderer` per ModernGL context. It owns every GL object it creates (programs, buffers,
vertex arrays, textures, render targets) and caches them: per frame it re-uploads only the vertex
buffers and the uniforms; the environment texture is uploaded once per environment map, the foam texture
once per foam array, the normal map when the Frame's array changes, the index and grid-UV buffers when
the grid changes.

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

Targets and layers (``LAYOUT``; the shaders' ``outputs.glsl``): attachment 0 = RGB + mask, 1 = world
position P + distance |P - E|, 2 = shading normal N + foam weight (1 - foamFactor), 3 = Fresnel factor F
+ fog factor. Sky pixels hold 0 in every layer but RGB. Readbacks are flipped once, in
:meth:`Renderer.read`, so that row 0 is the top row.

Shading (the contract shared with the Mitsuba twin's matched mode; spec §3, the shaders say the same):
per pixel with E = eye, P = interpolated world position, I = normalize(P - E), N = normalize(interpolated
vertex normal) -- GerstnerPerlin: N' = normalize(bumpyness (T n.x + B n.y) + N n.z), T = dP/dz0 and
B = dP/dx0 interpolated unnormalised, n from the normal map at uv * foam_tile / normal_map_tile --,
cos = max(-dot(I, N), 0): colour = mix(fog_colour, mix(foam(uv), mix(deep, env(reflect(I, N)), F),
foamFactor) + spec, fogFactor).

References
----------
Fournier & Reeves, "A simple model of ocean waves", SIGGRAPH 1986; Tessendorf, "Simulating ocean water",
2001; Schlick, "An inexpensive BRDF model for physically-based rendering", 1994; the OceanApp thesis
(docs: oceanapp-spec.md).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from ..errors import OceanError
from .context import gl_flush
from .program import build_program
from .vertex_order import RowPadder, gl_indices

# Fidelity switches -> the integers the shaders compare against (passed as #defines, never literals).
FRESNEL_MODES = {"power": 0, "schlick": 1, "exact": 2}
FOAM_MODES = {"heuristic": 0, "off": 1, "folding": 2}
FOG_MODES = {"off": 0, "exp2": 1}
SPECULAR_MODES = {"off": 0, "phong": 1}
MAX_WAVES = 64  # the scene's waves.wave_count upper bound
ENV_LOOKUPS = ("equirect", "cube")
MAX_TARGETS = 4  # cached framebuffers (sizes x with/without layers); the oldest goes first
SKY_FRACTION = 0.5  # half the cube edge = this * far: the corners (0.87 far) stay inside the far plane
# The water is submitted in this many consecutive index ranges with a glFlush after each: llvmpipe then
# rasterises and shades one batch on its threads while the application thread runs the vertex shader
# and bins the next (one draw call is binned whole before any pixel is shaded). The triangles keep
# their order and the depth test sees them as before, so the image is bit-identical (tested); 8 was the
# fastest of 1-32 at 1280x720 (draw 67 -> 57 ms, best of 14; re-checked after the vertex_order change:
# 8-16 tie, 1 is 15 % slower); on a GPU the flushes cost next to nothing.
WATER_BATCHES = 8

DEFINES = {
    "PI": math.pi,
    "MAX_WAVES": MAX_WAVES,
    **{f"FRESNEL_{k.upper()}": v for k, v in FRESNEL_MODES.items()},
    **{f"FOAM_{k.upper()}": v for k, v in FOAM_MODES.items()},
    **{f"FOG_{k.upper()}": v for k, v in FOG_MODES.items()},
    **{f"SPECULAR_{k.upper()}": v for k, v in SPECULAR_MODES.items()},
}

# The fidelity switches as compile-time defines: scene key -> (define, the mode table).
SWITCHES = {"fresnel": ("FRESNEL_MODEL", FRESNEL_MODES), "foam": ("FOAM_MODEL", FOAM_MODES),
            "fog": ("FOG_MODEL", FOG_MODES), "specular": ("SPECULAR_MODEL", SPECULAR_MODES)}


def fidelity_defines(switches: dict[str, str] | None = None) -> dict[str, int]:
    """``{"FRESNEL_MODEL": 0, ...}`` for the given switches; missing ones take the scene defaults."""
    from ..scene import SCHEMA

    sw = dict(switches or {})
    unknown = set(sw) - set(SWITCHES)
    if unknown:
        raise ValueError(f"unknown fidelity switch {sorted(unknown)[0]!r}; known: {', '.join(SWITCHES)}")
    out = {}
    for key, (define, modes) in SWITCHES.items():
        mode = sw.get(key, SCHEMA["shading"][key].default)
        if mode not in modes:
            raise ValueError(f"shading.{key} = {mode!r} is not one of {', '.join(modes)}")
        out[define] = modes[mode]
    return out


# The per-frame vertex buffers of each water program: (buffer slot, Frame field, format, shader input);
# the grid UVs ("guv", inGridUV) are uploaded only when the grid changes.
VERTEX_INPUTS = {
    "gp": (("rest", "rest_positions", "3f", "inRestPosition"),),
    "general": (("pos", "positions", "3f", "inPosition"), ("nrm", "normals", "3f", "inNormal"),
                ("fh", "foam_heuristic", "1f", "inFoamHeuristic"), ("jac", "jacobian", "1f", "inJacobian")),
}

# layer name -> (attachment, channels)
LAYOUT: dict[str, tuple[int, slice]] = {
    "RGB": (0, slice(0, 3)),
    "mask": (0, slice(3, 4)),
    "P": (1, slice(0, 3)),
    "distance": (1, slice(3, 4)),
    "N": (2, slice(0, 3)),
    "foam": (2, slice(3, 4)),
    "fresnel": (3, slice(0, 1)),
    "fog": (3, slice(1, 2)),
}
N_ATTACHMENTS = 4
LAYER_NAMES = ("P", "N", "foam", "fresnel", "fog", "distance", "mask")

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


class DrawError(OceanError, RuntimeError):
    """The frame cannot be drawn (inconsistent arrays)."""


@dataclass
class RenderResult:
    """A rendered image: ``rgb`` (H, W, 3) float32 linear, row 0 = top, and named per-pixel layers.

    ``layers``: P (H, W, 3), N (H, W, 3), foam, fresnel, fog, distance, mask (H, W); water pixels only
    (0 on sky pixels); ``mask`` is 1 on water, 0 on sky (the coverage fraction when supersampled).
    """

    rgb: np.ndarray
    layers: dict[str, np.ndarray] = field(default_factory=dict)

    def exr_layers(self) -> dict[str, np.ndarray]:
        """All layers as named arrays for :func:`realtime.exr.write_exr` (RGB first)."""
        return {"RGB": self.rgb, **self.layers}


def _f32(a) -> np.ndarray:
    return np.ascontiguousarray(a, dtype=np.float32)


def _write_mat(prog, name: str, M: np.ndarray) -> None:
    """Write a numpy (row-major) matrix into a GLSL (column-major) uniform, if the uniform is active."""
    u = prog.get(name, None)
    if u is not None:
        u.write(_f32(np.asarray(M).T).tobytes())


def _set(prog, name: str, value) -> None:
    """Set a uniform if the program uses it (the GLSL compiler drops unused ones)."""
    u = prog.get(name, None)
    if u is None:
        return
    if isinstance(value, np.ndarray):
        value = tuple(float(x) for x in value.ravel()) if value.size > 1 else float(value)
    u.value = value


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

    def __init__(self, ctx, shader_dir: str | Path | None = None, env_lookup: str = "equirect",
                 cube_size: int | None = None):
        import moderngl

        if env_lookup not in ENV_LOOKUPS:
            raise ValueError(f"env_lookup must be one of {', '.join(ENV_LOOKUPS)} (got {env_lookup!r})")
        self.ctx = ctx
        self._mgl = moderngl
        self.env_lookup = env_lookup
        self.cube_size = cube_size
        self._defines = {**DEFINES, "ENV_CUBE": int(env_lookup == "cube")}
        self.make_current()
        self.shader_dir = Path(shader_dir) if shader_dir is not None else None
        self._programs: dict[str, object] = {}
        self._targets: dict[tuple[int, int], object] = {}
        self._tex: dict[str, tuple[object, object]] = {}  # slot -> (key array kept alive, texture)
        self._bufs: dict[str, object] = {}
        self._vaos: dict[str, object] = {}
        self._src: dict[str, tuple] = {}  # (Frame array, grid shape) behind the grid buffers (idx, guv)
        self._pad = RowPadder()  # reused host arrays of the row-padded vertex buffers
        self._trivial_key: tuple | None = None
        self.water_batches = WATER_BATCHES
        self._staging: dict[str, np.ndarray] = {}  # host buffers of read(), reused between frames
        self._vao_program: dict[str, object] = {}  # the program each water vertex array was built for
        self._index_count = 0
        self._mode: str | None = None  # 'general' | 'gp'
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
                switches: dict[str, str] | None = None):
        """The cached program ``<name>_vs.glsl`` + ``<name>_fs.glsl`` (vertex only with ``varyings``).

        ``wave_count`` is the GerstnerPerlin loop length, compiled in as ``WAVE_COUNT`` (one program per
        count; the life cycle keeps the count, so this compiles once per scene). ``switches`` are the
        fidelity switches (``{"fresnel": "exact", ...}``, missing ones at the scene defaults), compiled in
        as ``FRESNEL_MODEL``, ``FOAM_MODEL``, ``FOG_MODEL`` and ``SPECULAR_MODEL``: one program per
        configuration, built the first time it is drawn (as uniform-int branches the unused models
        cost ~4 % of the GerstnerPerlin draw on llvmpipe; compiled out they cost nothing).
        """
        self.make_current()
        sw = fidelity_defines(switches)
        key = (name, tuple(varyings), int(wave_count), tuple(sorted(sw.items())))
        if key not in self._programs:
            fs = None if varyings else f"{name}_fs.glsl"
            defines = {**self._defines, "WAVE_COUNT": int(wave_count), **sw}
            self._programs[key] = build_program(self.ctx, f"{name}_vs.glsl", fs, defines=defines,
                                                varyings=varyings, search=self.shader_dir)
        return self._programs[key]

    def _water_program(self, frame):
        sw = {k: getattr(frame.shading, k) for k in SWITCHES}
        if self._mode == "gp":
            return self.program("water_gp", wave_count=len(frame.waves), switches=sw)
        return self.program("water", switches=sw)

    def target(self, size: tuple[int, int], layers: bool = True):
        """The cached float framebuffer of ``size`` (W, H) with a depth buffer: four RGBA32F attachments
        (``layers=True``, see ``LAYOUT``) or only attachment 0, RGB + mask (cheaper: the shaders' other
        outputs have no draw buffer and are dropped)."""
        self.make_current()
        size = (int(size[0]), int(size[1]))
        key = (size, bool(layers))
        fbo = self._targets.get(key)
        if fbo is None:
            while len(self._targets) >= MAX_TARGETS:  # a resizing window must not pile up targets
                self._release_target(self._targets.pop(next(iter(self._targets))))
            texs = [self.ctx.texture(size, 4, dtype="f4") for _ in range(N_ATTACHMENTS if layers else 1)]
            for t in texs:
                t.filter = (self._mgl.NEAREST, self._mgl.NEAREST)
            fbo = self.ctx.framebuffer(color_attachments=texs,
                                       depth_attachment=self.ctx.depth_renderbuffer(size))
            self._targets[key] = fbo
        return fbo

    @staticmethod
    def _release_target(fbo) -> None:
        for t in fbo.color_attachments:
            t.release()
        fbo.depth_attachment.release()
        fbo.release()

    # ------------------------------------------------------------------------------------------------
    def _texture(self, slot: str, arr: np.ndarray, repeat_y: bool):
        """Upload ``arr`` (H, W[, C]) float32 once per array object (row 0 -> t = 0), LINEAR filtered."""
        old = self._tex.get(slot)
        if old is not None and old[0] is arr:
            return old[1]
        a = _f32(arr)
        if a.ndim == 3 and a.shape[2] == 3:
            # stored as RGBA32F (alpha 1, never read): 3-component float formats are not native on GPUs
            # or in llvmpipe's fast texel fetch; the sampled RGB values are identical
            a = np.concatenate([a, np.ones(a.shape[:2] + (1,), np.float32)], axis=-1)
        comps = 1 if a.ndim == 2 else a.shape[2]
        H, W = a.shape[:2]
        if old is not None and old[1].size == (W, H) and old[1].components == comps:
            tex = old[1]
            tex.write(a.tobytes())
        else:
            if old is not None:
                old[1].release()
            tex = self.ctx.texture((W, H), comps, a.tobytes(), dtype="f4")
            tex.filter = (self._mgl.LINEAR, self._mgl.LINEAR)
            tex.repeat_x = True
            tex.repeat_y = repeat_y
        self._tex[slot] = (arr, tex)
        return tex

    def _cube(self, env):
        """The sky's cube map, built and uploaded once per environment map (``cubemap.cube_faces``)."""
        old = self._tex.get("cube")
        if old is not None and old[0] is env:
            return old[1]
        from .cubemap import cube_faces

        faces = cube_faces(env, self.cube_size)
        S = faces.shape[1]
        rgba = np.concatenate([faces, np.ones(faces.shape[:3] + (1,), np.float32)], axis=-1)
        if old is not None:
            old[1].release()
        tex = self.ctx.texture_cube((S, S), 4, rgba.tobytes(), dtype="f4")
        tex.filter = (self._mgl.LINEAR, self._mgl.LINEAR)
        self.ctx.enable_direct(0x884F)  # GL_TEXTURE_CUBE_MAP_SEAMLESS: filter across face edges
        self._tex["cube"] = (env, tex)
        return tex

    def _buffer(self, name: str, arr: np.ndarray, dtype=np.float32) -> bool:
        """Write ``arr`` into the named buffer (in place if the size is unchanged); True if reallocated."""
        data = np.ascontiguousarray(arr, dtype=dtype)
        buf = self._bufs.get(name)
        if buf is not None and buf.size == data.nbytes:
            buf.write(data)
            return False
        if buf is not None:
            buf.release()
        self._bufs[name] = self.ctx.buffer(data)
        return True

    def _check_frame(self, frame) -> None:
        V = int(np.prod(frame.grid_shape))
        gp = _gpu(frame)
        # the shapes the vertex buffers need: (V, c) for a "cf" input, (V,) for a scalar one
        need = {"grid_uvs": 2, **{name: (int(fmt[:-1]) if fmt != "1f" else 0)
                                  for _, name, fmt, _ in VERTEX_INPUTS["gp" if gp else "general"]}}
        for k, c in need.items():
            a = getattr(frame, k)
            shape = (V, c) if c else (V,)
            if a is None or a.shape != shape:
                raise DrawError(f"Frame.{k} has shape {None if a is None else a.shape}, expected {shape} "
                                f"for grid {frame.grid_shape}")
            if not np.isfinite(a).all():
                bad = int((~np.isfinite(a)).sum())
                raise DrawError(f"Frame.{k} holds {bad} NaN or infinite values; nothing was drawn")
        if frame.indices.ndim != 2 or frame.indices.shape[1] != 3:
            raise DrawError(f"Frame.indices has shape {frame.indices.shape}, expected (T, 3)")
        if frame.indices.size and int(frame.indices.max()) >= V:
            raise DrawError(f"Frame.indices refers to vertex {int(frame.indices.max())} of {V}")
        if gp and frame.waves is None:
            raise DrawError("a GerstnerPerlin Frame needs its waves (Frame.waves is None)")
        if gp and frame.normal_map is None:
            raise DrawError("a GerstnerPerlin Frame needs a normal_map")
        if gp and len(frame.waves) > MAX_WAVES:
            raise DrawError(f"{len(frame.waves)} waves; the shader holds at most {MAX_WAVES}")

    def prepare(self, frame) -> None:
        """Upload what changed since the last frame: vertex buffers, indices if the grid changed, textures.

        Raises
        ------
        DrawError
            The Frame's arrays are inconsistent (shapes, indices out of range, missing normal map).
        """
        self.make_current()
        if self.env_lookup == "cube":
            self._cube(frame.environment)
        else:
            self._texture("env", frame.environment.data, repeat_y=False)
        self._texture("foam", frame.foam_texture, repeat_y=True)
        if not frame.visible or frame.indices.size == 0:
            self._index_count = 0
            return
        self._check_frame(frame)
        gp = _gpu(frame)
        mode = "gp" if gp else "general"
        if gp:
            self._texture("normal", frame.normal_map, repeat_y=True)
        realloc = False
        # vertex buffers in rows of vertex_stride(cols) and the triangles in draw order (vertex_order.py:
        # llvmpipe's vertex cache); indices and grid UVs depend only on the grid: re-uploaded only when
        # their content (or the grid's shape) changes
        shape, pad = (int(frame.grid_shape[0]), int(frame.grid_shape[1])), self._pad
        for slot, arr in (("idx", frame.indices), ("guv", frame.grid_uvs)):
            src = self._src.get(slot)
            if src is not None and src[0] is arr and src[1] == shape:
                continue
            if (src is None or src[1] != shape or src[0].shape != arr.shape
                    or not np.array_equal(src[0], arr)):
                if slot == "idx":
                    realloc |= self._buffer(slot, gl_indices(arr, shape), np.uint32)
                else:
                    realloc |= self._buffer(slot, pad(slot, arr, shape))
            self._src[slot] = (arr, shape)
        self._mode = mode
        prog = self._water_program(frame)
        # the per-frame vertex buffers this program reads (a foam model compiled out reads no foam input)
        for slot, name, _, attr in VERTEX_INPUTS[mode]:
            if attr in prog:
                realloc |= self._buffer(slot, pad(slot, getattr(frame, name), shape))
        if realloc or mode not in self._vaos or self._vao_program.get(mode) is not prog:
            old = self._vaos.pop(mode, None)
            if old is not None:
                old.release()
            self._vaos[mode] = self._water_vao(mode, prog)
            self._vao_program[mode] = prog
        self._index_count = frame.indices.size

    def _water_vao(self, mode: str, program):
        b = self._bufs
        inputs = VERTEX_INPUTS[mode] + (("guv", "grid_uvs", "2f", "inGridUV"),)
        # only what the program reads: a model compiled out leaves its inputs inactive (foam off: the UVs)
        content = [(b[slot], fmt, attr) for slot, _, fmt, attr in inputs if attr in program]
        return self.ctx.vertex_array(program, content, index_buffer=b["idx"], index_element_size=4)

    # ------------------------------------------------------------------------------------------------
    def _uniforms(self, prog, frame) -> None:
        """Every scene / Frame value the water shaders read (nothing is hard-coded in GLSL)."""
        cam = frame.camera
        sh, water = frame.shading, frame.water
        eye = np.asarray(cam.eye, np.float64)
        _write_mat(prog, "mvp", cam.view_projection)
        _set(prog, "eyePositionW", tuple(eye))
        _set(prog, "texCoordMulti", tuple(map(float, frame.tex_coord_multi)))
        _set(prog, "uvOffset", tuple(map(float, frame.uv_offset)))
        _set(prog, "fogDensity", float(sh.fog_density))
        _set(prog, "foamThreshold", float(sh.foam_threshold))
        _set(prog, "deepColour", tuple(map(float, water.deep_colour)))
        _set(prog, "fresnelPower", float(sh.fresnel_power))
        _set(prog, "eta", float(water.ior))
        _set(prog, "ks", float(sh.ks))
        _set(prog, "lightColour", tuple(map(float, frame.light_colour)))
        _set(prog, "shininess", float(sh.shininess))
        d = frame.sun_direction
        _set(prog, "sunDirection", tuple(map(float, d / np.linalg.norm(d))))
        _set(prog, "fogColour", tuple(map(float, sh.fog_colour)))
        self._env_uniforms(prog, frame)
        _set(prog, "foamTex", 1)
        if frame.waves is not None and "kapf" in prog:
            self._wave_uniforms(prog, frame)
        if "normalMap" in prog:
            _set(prog, "normalMap", 2)
            _set(prog, "normalMapScale", float(sh.foam_tile) / float(frame.scene.waves.normal_map_tile))
            _set(prog, "bumpyness", float(sh.bumpyness))

    def _env_uniforms(self, prog, frame) -> None:
        env = frame.environment
        H, W = env.data.shape[:2]
        _set(prog, "envEq", 0)
        _set(prog, "envCube", 3)
        _set(prog, "envSize", (float(W), float(H)))
        _write_mat(prog, "envToLocal", env.to_world.T)  # local = to_world^T d

    @staticmethod
    def wave_uniform_arrays(waves, t: float) -> dict[str, np.ndarray]:
        """The GerstnerPerlin uniform arrays, padded to ``MAX_WAVES``: kapf, dirspeed, wavePhase.

        ``wavePhase = (phase - omega t) mod 2pi`` is reduced in float64 (see ``gerstner.glsl``).
        """
        n = len(waves)
        kapf = np.zeros((MAX_WAVES, 4), np.float32)
        dirs = np.zeros((MAX_WAVES, 4), np.float32)
        ph = np.zeros(MAX_WAVES, np.float32)
        kapf[:n] = waves.kapf()
        dirs[:n] = waves.dirspeed()
        ph[:n] = np.mod(np.asarray(waves.phase, np.float64) - np.asarray(waves.omega, np.float64) * t,
                        2.0 * np.pi)
        return {"kapf": kapf, "dirspeed": dirs, "wavePhase": ph}

    def _wave_uniforms(self, prog, frame) -> None:
        self.write_wave_uniforms(prog, frame.waves, float(frame.time))

    @classmethod
    def write_wave_uniforms(cls, prog, waves, t: float) -> None:
        """Write kapf, dirspeed and wavePhase into a GerstnerPerlin program (its active array prefix: the
        compiler trims the arrays to the WAVE_COUNT entries the unrolled loop reads)."""
        for k, a in cls.wave_uniform_arrays(waves, t).items():
            u = prog.get(k, None)
            if u is not None:
                u.write(a[: u.array_length].tobytes())

    def _bind_textures(self) -> None:
        if self.env_lookup == "cube":
            self._tex["cube"][1].use(3)
        else:
            self._tex["env"][1].use(0)
        self._tex["foam"][1].use(1)
        if "normal" in self._tex:
            self._tex["normal"][1].use(2)

    # ------------------------------------------------------------------------------------------------
    def draw(self, frame, framebuffer=None, layers: bool = True) -> None:
        """Draw the prepared frame (call :meth:`prepare` first) into ``framebuffer`` (default: the cached
        float target of the camera's size, with or without the extra ``layers``).

        The water goes first with the depth test; the skybox follows at depth 1 (its vertex shader puts
        it on the far plane) with depth func <=, so it is shaded only where no water was drawn.
        """
        mgl = self._mgl
        cam = frame.camera
        fbo = self._begin(frame, framebuffer, layers)
        self.ctx.disable(mgl.BLEND | mgl.CULL_FACE)
        fbo.depth_mask = True
        fbo.clear(0.0, 0.0, 0.0, 0.0, depth=1.0)
        self._bind_textures()
        self.ctx.enable(mgl.DEPTH_TEST)
        self.ctx.depth_func = "<"
        if self._index_count:
            prog = self._water_program(frame)
            self._uniforms(prog, frame)
            vao, tri = self._vaos[self._mode], self._index_count // 3
            nb = max(1, min(int(self.water_batches), tri))
            edges = [3 * (tri * k // nb) for k in range(nb + 1)]
            for first, last in zip(edges[:-1], edges[1:], strict=True):
                vao.render(mgl.TRIANGLES, vertices=last - first, first=first)
                if nb > 1:
                    gl_flush()
        # skybox: six faces of one shared quad, each placed by its own rotation; no depth writes
        sky = self.program("sky")
        _write_mat(sky, "mvp", cam.view_projection)
        _set(sky, "eyePositionW", tuple(map(float, cam.eye)))
        _set(sky, "skyHalfSize", SKY_FRACTION * float(cam.far))
        self._env_uniforms(sky, frame)
        self.ctx.depth_func = "<="
        fbo.depth_mask = False
        for R in FACE_ROTATIONS.values():
            _write_mat(sky, "faceModel", R)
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
        cam = frame.camera
        self._begin(frame, framebuffer, layers).clear(0.0, 0.0, 0.0, 0.0, depth=1.0)
        if not self._index_count:
            return
        prog = self.program("trivial")
        src = self._bufs["rest" if self._mode == "gp" else "pos"]
        key = (src, self._bufs["idx"])
        if self._trivial_key != key:  # rebuilt whenever a buffer it reads was reallocated
            old = self._vaos.pop("trivial", None)
            if old is not None:
                old.release()
            self._vaos["trivial"] = self.ctx.vertex_array(
                prog, [(src, "3f", "inPosition")], index_buffer=self._bufs["idx"], index_element_size=4)
            self._trivial_key = key
        _write_mat(prog, "mvp", cam.view_projection)
        _set(prog, "colour", (0.5, 0.5, 0.5))
        self.ctx.enable(mgl.DEPTH_TEST)
        self._vaos["trivial"].render(mgl.TRIANGLES)
        self.ctx.disable(mgl.DEPTH_TEST)

    def read(self, size: tuple[int, int], layers: bool = True, framebuffer=None) -> RenderResult:
        """Read the float target back; the one place where GL's bottom-up rows are flipped (row 0 = top).

        ``layers=False`` reads attachment 0 only (RGB + mask) of the colour-only target (draw with
        ``layers=False`` too).
        """
        self.make_current()
        W, H = int(size[0]), int(size[1])
        fbo = framebuffer if framebuffer is not None else self.target((W, H), layers)
        atts = range(N_ATTACHMENTS) if layers else range(1)
        # One reused host staging array: glReadPixels into memory that is already mapped costs ~1 ms at
        # 1280x720 where a fresh 14.7 MB buffer costs ~5 ms of page faults. Each layer is then copied
        # (flipped) once into its own new array, so results never share memory with the staging array
        # or with each other; a 3-channel layer is copied as 12-byte items (one void item per pixel),
        # ~1.2 ms where numpy's 3-of-4 float gather takes ~4.5 ms.
        out: dict[str, np.ndarray] = {}
        st = self._staging_array("rgba", H, W, 4)
        for a in atts:
            fbo.read_into(st, viewport=(0, 0, W, H), components=4, attachment=a, dtype="f4")
            flipped = st[::-1]
            for n, (att, sl) in LAYOUT.items():
                if att != a or not (layers or n in ("RGB", "mask")):
                    continue
                c = sl.stop - sl.start
                if c == 1:
                    out[n] = np.ascontiguousarray(flipped[..., sl.start])
                    continue
                items = np.dtype({"names": ["v"], "formats": [f"V{4 * c}"], "offsets": [4 * sl.start],
                                  "itemsize": 16})
                v = np.empty((H, W, c), np.float32)
                v.view(f"V{4 * c}").reshape(H, W)[...] = flipped.view(items).reshape(H, W)["v"]
                out[n] = v
        rgb = out.pop("RGB")
        return RenderResult(rgb, {k: out[k] for k in LAYER_NAMES if k in out})

    def _staging_array(self, kind: str, H: int, W: int, C: int) -> np.ndarray:
        """A reused (H, W, C) float32 readback buffer (reallocated when the size changes)."""
        st = self._staging.get(kind)
        if st is None or st.shape != (H, W, C):
            st = self._staging[kind] = np.empty((H, W, C), np.float32)
        return st

    def render(self, frame, layers: bool = True) -> RenderResult:
        """Prepare, draw and read back one frame at its camera's size."""
        self.prepare(frame)
        self.draw(frame, layers=layers)
        return self.read(frame.size, layers=layers)

    def release(self) -> None:
        """Free every GL object this renderer made (the context stays)."""
        self.make_current()
        for v in self._vaos.values():
            v.release()
        for b in self._bufs.values():
            b.release()
        for _, t in self._tex.values():
            t.release()
        for f in self._targets.values():
            self._release_target(f)
        for p in self._programs.values():
            p.release()
        self._sky_vao.release()
        self._sky_vbo.release()
        self._vaos, self._bufs, self._tex, self._targets, self._programs, self._src = {}, {}, {}, {}, {}, {}
        self._pad = RowPadder()
        self._vao_program, self._trivial_key, self._staging = {}, None, {}


def _gpu(frame) -> bool:
    """Whether the vertex shader displaces this Frame's mesh (GerstnerPerlin)."""
    return frame.strategy == "gerstner_perlin"
