"""The GL objects a Renderer owns: textures, vertex and index buffers, vertex arrays, render targets.

Each is made once and re-used: the environment texture is uploaded once per environment map, the foam
texture once per foam array, the normal map when the Frame's array changes, the index and grid-UV
buffers when the grid changes; per frame only the vertex buffers are rewritten (in place while their
size holds). The mesh goes to GL in its own order and layout (:mod:`realtime.gl.vertex_order`): vertex
buffers in rows padded to ``vertex_stride(cols)`` and the triangles quad by quad, near rows first.
"""

from __future__ import annotations

import numpy as np

from ..errors import OceanError
from .readback import N_ATTACHMENTS
from .uniforms import MAX_CASCADES, MAX_WAVES, TEXTURE_UNITS, f32
from .vertex_order import RowPadder, gl_indices

MAX_TARGETS = 4  # cached framebuffers (sizes x with/without layers); the oldest goes first

# The per-frame vertex buffers of each water program: (buffer slot, Frame field, format, shader input);
# the grid UVs ("guv", inGridUV) are uploaded only when the grid changes.
VERTEX_INPUTS = {
    "gp": (("rest", "rest_positions", "3f", "inRestPosition"),),
    "fft": (("rest", "rest_positions", "3f", "inRestPosition"),),
    "general": (("pos", "positions", "3f", "inPosition"), ("nrm", "normals", "3f", "inNormal"),
                ("fh", "foam_heuristic", "1f", "inFoamHeuristic"), ("jac", "jacobian", "1f", "inJacobian")),
}
GRID_UV_INPUT = ("guv", "grid_uvs", "2f", "inGridUV")


class DrawError(OceanError, RuntimeError):
    """The frame cannot be drawn (inconsistent arrays)."""


GPU_MODES = ("gp", "fft")  # the vertex shader displaces the rest grid


def water_mode(frame) -> str:
    """Which water program draws the Frame: ``"gp"`` (the vertex shader displaces with Gerstner waves),
    ``"fft"`` (it samples the spectrum's cascade maps) or ``"general"`` (the CPU displaced the mesh)."""
    if not frame.gpu_displacement:
        return "general"
    return "fft" if frame.cascade_maps is not None else "gp"


def check_frame(frame) -> None:
    """Raise :class:`DrawError` unless the Frame's arrays can be uploaded and drawn as they are."""
    V = int(np.prod(frame.grid_shape))
    mode = water_mode(frame)
    gp = mode == "gp"
    # the shapes the vertex buffers need: (V, c) for a "cf" input, (V,) for a scalar one
    need = {"grid_uvs": 2, **{name: (int(fmt[:-1]) if fmt != "1f" else 0)
                              for _, name, fmt, _ in VERTEX_INPUTS[mode]}}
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
    if mode == "fft":
        m = frame.cascade_maps
        a = m.atlas
        n = a.shape[1] // 2
        if (a.dtype != np.float32 or a.ndim != 3 or a.shape != (m.cascades * n, 2 * n, 4) or n & (n - 1)
                or not 1 <= m.cascades <= MAX_CASCADES):
            raise DrawError(f"Frame.cascade_maps.atlas has shape {a.shape} ({a.dtype}) for {m.cascades} "
                            f"cascades; expected (C N, 2 N, 4) float32, N a power of two, "
                            f"1 <= C <= {MAX_CASCADES}")
        if not np.isfinite(a).all():
            raise DrawError("Frame.cascade_maps holds NaN or infinite values; nothing was drawn")


class Resources:
    """The cached GL objects of one context, by slot name (see the module docs)."""

    def __init__(self, ctx):
        import moderngl

        self.ctx = ctx
        self._mgl = moderngl
        self.targets: dict[tuple, object] = {}  # ((W, H), layers) -> framebuffer
        self.tex: dict[str, tuple[object, object]] = {}  # slot -> (key array kept alive, texture)
        self.bufs: dict[str, object] = {}
        self.vaos: dict[str, object] = {}
        self.src: dict[str, tuple] = {}  # (Frame array, grid shape) behind the grid buffers (idx, guv)
        self.pad = RowPadder()  # reused host arrays of the row-padded vertex buffers
        self.vao_program: dict[str, object] = {}  # the program each water vertex array was built for
        self.trivial_key: tuple | None = None

    # ------------------------------------------------------------------------------------------------
    def target(self, size: tuple[int, int], layers: bool = True):
        """The cached float framebuffer of ``size`` (W, H) with a depth buffer: four RGBA32F attachments
        (``layers=True``, see ``LAYOUT``) or only attachment 0, RGB + mask (cheaper: the shaders' other
        outputs have no draw buffer and are dropped)."""
        size = (int(size[0]), int(size[1]))
        key = (size, bool(layers))
        fbo = self.targets.get(key)
        if fbo is None:
            while len(self.targets) >= MAX_TARGETS:  # a resizing window must not pile up targets
                self._release_target(self.targets.pop(next(iter(self.targets))))
            texs = [self.ctx.texture(size, 4, dtype="f4") for _ in range(N_ATTACHMENTS if layers else 1)]
            for t in texs:
                t.filter = (self._mgl.NEAREST, self._mgl.NEAREST)
            fbo = self.ctx.framebuffer(color_attachments=texs,
                                       depth_attachment=self.ctx.depth_renderbuffer(size))
            self.targets[key] = fbo
        return fbo

    @staticmethod
    def _release_target(fbo) -> None:
        for t in fbo.color_attachments:
            t.release()
        fbo.depth_attachment.release()
        fbo.release()

    # ------------------------------------------------------------------------------------------------
    def texture(self, slot: str, arr: np.ndarray, repeat_y: bool):
        """Upload ``arr`` (H, W[, C]) float32 once per array object (row 0 -> t = 0), LINEAR filtered."""
        old = self.tex.get(slot)
        if old is not None and old[0] is arr:
            return old[1]
        a = f32(arr)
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
        self.tex[slot] = (arr, tex)
        return tex

    def cube(self, env, cube_size: int | None):
        """The sky's cube map, built and uploaded once per environment map (``cubemap.cube_faces``)."""
        old = self.tex.get("cube")
        if old is not None and old[0] is env:
            return old[1]
        from .cubemap import cube_faces

        faces = cube_faces(env, cube_size)
        S = faces.shape[1]
        rgba = np.concatenate([faces, np.ones(faces.shape[:3] + (1,), np.float32)], axis=-1)
        if old is not None:
            old[1].release()
        tex = self.ctx.texture_cube((S, S), 4, rgba.tobytes(), dtype="f4")
        tex.filter = (self._mgl.LINEAR, self._mgl.LINEAR)
        self.ctx.enable_direct(0x884F)  # GL_TEXTURE_CUBE_MAP_SEAMLESS: filter across face edges
        self.tex["cube"] = (env, tex)
        return tex

    def bind_textures(self, env_lookup: str) -> None:
        """Units 0 (equirect sky) or 3 (cube sky), 1 (foam), 2 (normal map) and 4 (cascade maps), the
        last two once uploaded."""
        if env_lookup == "cube":
            self.tex["cube"][1].use(3)
        else:
            self.tex["env"][1].use(0)
        self.tex["foam"][1].use(1)
        for slot, unit in TEXTURE_UNITS.items():
            if slot in self.tex:
                self.tex[slot][1].use(unit)

    # ------------------------------------------------------------------------------------------------
    def buffer(self, name: str, arr: np.ndarray, dtype=np.float32) -> bool:
        """Write ``arr`` into the named buffer (in place if the size is unchanged); True if reallocated."""
        data = np.ascontiguousarray(arr, dtype=dtype)
        buf = self.bufs.get(name)
        if buf is not None and buf.size == data.nbytes:
            buf.write(data)
            return False
        if buf is not None:
            buf.release()
        self.bufs[name] = self.ctx.buffer(data)
        return True

    def upload_grid(self, frame) -> bool:
        """The index and grid-UV buffers, re-uploaded only when their content (or the grid's shape)
        changes; True if a buffer was reallocated."""
        # the triangles in draw order and the vertex rows padded (vertex_order.py: llvmpipe's cache)
        shape, pad = (int(frame.grid_shape[0]), int(frame.grid_shape[1])), self.pad
        realloc = False
        for slot, arr in (("idx", frame.indices), ("guv", frame.grid_uvs)):
            src = self.src.get(slot)
            if src is not None and src[0] is arr and src[1] == shape:
                continue
            if (src is None or src[1] != shape or src[0].shape != arr.shape
                    or not np.array_equal(src[0], arr)):
                if slot == "idx":
                    realloc |= self.buffer(slot, gl_indices(arr, shape), np.uint32)
                else:
                    realloc |= self.buffer(slot, pad(slot, arr, shape))
            self.src[slot] = (arr, shape)
        return realloc

    def upload_vertices(self, frame, mode: str, program) -> bool:
        """The per-frame vertex buffers ``program`` reads (a foam model compiled out reads no foam input);
        True if a buffer was reallocated."""
        shape = (int(frame.grid_shape[0]), int(frame.grid_shape[1]))
        realloc = False
        for slot, name, _, attr in VERTEX_INPUTS[mode]:
            if attr in program:
                realloc |= self.buffer(slot, self.pad(slot, getattr(frame, name), shape))
        return realloc

    def water_vao(self, mode: str, program, rebuild: bool):
        """The vertex array of ``mode`` for ``program``, rebuilt when ``rebuild`` (a buffer it reads was
        reallocated) or when it was built for another program."""
        if rebuild:  # a reallocated buffer may be shared with another mode's array (rest, idx, guv)
            for m in [m for m in self.vaos if m in VERTEX_INPUTS and m != mode]:
                self.vaos.pop(m).release()
                self.vao_program.pop(m, None)
        if rebuild or mode not in self.vaos or self.vao_program.get(mode) is not program:
            old = self.vaos.pop(mode, None)
            if old is not None:
                old.release()
            b = self.bufs
            # only what the program reads: a model compiled out leaves its inputs inactive (foam off: UVs)
            content = [(b[slot], fmt, attr) for slot, _, fmt, attr in VERTEX_INPUTS[mode] + (GRID_UV_INPUT,)
                       if attr in program]
            self.vaos[mode] = self.ctx.vertex_array(program, content, index_buffer=b["idx"],
                                                    index_element_size=4)
            self.vao_program[mode] = program
        return self.vaos[mode]

    def trivial_vao(self, mode: str, program):
        """The benchmark baseline's vertex array: the prepared positions (or rest grid) and indices."""
        src = self.bufs["rest" if mode in GPU_MODES else "pos"]
        key = (src, self.bufs["idx"])
        if self.trivial_key != key:  # rebuilt whenever a buffer it reads was reallocated
            old = self.vaos.pop("trivial", None)
            if old is not None:
                old.release()
            self.vaos["trivial"] = self.ctx.vertex_array(
                program, [(src, "3f", "inPosition")], index_buffer=self.bufs["idx"], index_element_size=4)
            self.trivial_key = key
        return self.vaos["trivial"]

    # ------------------------------------------------------------------------------------------------
    def release(self) -> None:
        """Free every object (the caches are emptied in place)."""
        for v in self.vaos.values():
            v.release()
        for b in self.bufs.values():
            b.release()
        for _, t in self.tex.values():
            t.release()
        for f in self.targets.values():
            self._release_target(f)
        for d in (self.vaos, self.bufs, self.tex, self.targets, self.src, self.vao_program):
            d.clear()
        self.pad = RowPadder()
        self.trivial_key = None
