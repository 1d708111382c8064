"""The Frame: the immutable, renderer-neutral hand-off between the real-time and the reference renderer.

Everything either renderer needs for one moment of the ocean, and nothing GL- or Mitsuba-specific
(architecture.md). Arrays are float32 (indices uint32) and read-only. Built by
:func:`realtime.ocean.Ocean.frame`; :meth:`Frame.save` writes it as ``.npz`` for inspection.

Deferred geometry: for a strategy whose vertex shader displaces the mesh (``Frame.gpu_displacement``,
GerstnerPerlin) the GL
renderer reads only ``rest_positions``, the waves and the normal map, so the numpy twin of the shader
(``GEOMETRY_FIELDS``: positions, normals, tangents, binormals, foam_heuristic, jacobian) may be handed
in as one :class:`Deferred`: it is computed on the first read of any of these fields, once, from inputs
frozen when the Frame was made (the same function and inputs as the eager path, so the arrays are
identical), and then stays. Readers see plain read-only arrays either way; a real-time frame that
nobody inspects never pays for the twin. An error of the twin (non-finite values) is raised by the
first read.
"""

from __future__ import annotations

import dataclasses
import json
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from .camera import CameraState
from .envmap import EnvMap
from .waves.base import WaveSet

GEOMETRY_FIELDS = ("positions", "normals", "tangents", "binormals", "foam_heuristic", "jacobian")


class Deferred:
    """The Frame's ``GEOMETRY_FIELDS``, computed on first use by ``compute() -> {field: array}``.

    ``compute`` must depend only on values frozen when the Frame was made (not on mutable strategy
    state), so that when it runs does not change what it returns. Thread-safe: computed at most once.
    """

    def __init__(self, compute):
        import threading

        self._compute = compute
        self._lock = threading.Lock()
        self._arrays: dict[str, np.ndarray] | None = None

    def get(self, name: str) -> np.ndarray:
        with self._lock:
            if self._arrays is None:
                arrays = self._compute()
                missing = set(GEOMETRY_FIELDS) - set(arrays)
                if missing:
                    raise ValueError(f"Deferred geometry lacks {', '.join(sorted(missing))}")
                self._arrays, self._compute = arrays, None
        return self._arrays[name]


class _GeometryField:
    """Data descriptor of one ``GEOMETRY_FIELDS`` entry: holds an array or a shared :class:`Deferred`,
    resolved (and then stored) on the first read. No class-level default, so the dataclass field stays
    required."""

    def __set_name__(self, owner, name):
        self.name, self.slot = name, "_" + name

    def __get__(self, obj, owner=None):
        if obj is None:
            raise AttributeError(self.name)  # dataclasses: no default value
        v = obj.__dict__[self.slot]
        if isinstance(v, Deferred):
            v = v.get(self.name)
            obj.__dict__[self.slot] = v
        return v

    def __set__(self, obj, value):
        # the frozen dataclass' __init__ assigns through object.__setattr__, which lands here; its own
        # __setattr__ still forbids assignment after construction
        obj.__dict__[self.slot] = value


@dataclass(frozen=True, eq=False)
class Frame:
    scene: Any  # realtime.scene.Scene
    time: float
    strategy: str
    visible: bool  # False: the projector sees no water (looking at the sky); the mesh arrays are empty
    camera: CameraState
    projector: CameraState
    environment: EnvMap
    # geometry (V = grid_shape[0] * grid_shape[1] vertices, T triangles wound counter-clockwise from +Y)
    grid_shape: tuple[int, int]
    rest_positions: np.ndarray  # (V, 3) undisplaced grid on y = 0
    positions: np.ndarray  # (V, 3) displaced world positions (the numpy twin for GPU strategies)
    normals: np.ndarray  # (V, 3) unit shading normals
    tangents: np.ndarray  # (V, 3) T = dP/dz0
    binormals: np.ndarray  # (V, 3) B = dP/dx0
    grid_uvs: np.ndarray  # (V, 2) the thesis' grid coordinates: (col, row) * initial_step / foam_tile
    indices: np.ndarray  # (T, 3) uint32
    # foam inputs
    foam_heuristic: np.ndarray  # (V,) dot(up, N) as the thesis' shader computes it per vertex
    jacobian: np.ndarray  # (V,) det of the horizontal displacement map (< 0: folded crest)
    # wave parameters for the GPU and the bump map
    waves: WaveSet | None
    normal_map: np.ndarray | None  # (S, S, 3) float32 in [0, 1]
    tex_coord_multi: tuple[float, float]  # ratio initial / current mesh step (x, z), spec §4
    uv_offset: tuple[float, float]  # (x_min, z_min) / foam_tile of the current mesh bounds
    foam_texture: np.ndarray  # (S, S) float32 in [0, 1], tileable; sampled at uvs with repeat
    max_amp: float
    offset: float
    notes: tuple[str, ...] = ()
    # True: the GL vertex shader displaces rest_positions with the waves and the shading is bump-mapped
    # with normal_map (the strategy's WaveStrategy.gpu_displacement; GerstnerPerlin); False: the mesh is
    # displaced on the CPU (positions, normals, ... as drawn)
    gpu_displacement: bool = False

    # the geometry may arrive as one Deferred (see the module docs); reads always give arrays
    positions = _GeometryField()  # the annotation above declares the field
    normals = _GeometryField()
    tangents = _GeometryField()
    binormals = _GeometryField()
    foam_heuristic = _GeometryField()
    jacobian = _GeometryField()

    @property
    def uvs(self) -> np.ndarray:
        """Texture coordinates as the shaders compute them: ``grid_uv / texCoordMulti + uv_offset``.

        This equals the rest position (x0, z0) / foam_tile: texture features keep their world size and
        place as the projected mesh moves (the purpose of the thesis' step-size ratio).
        """
        m = np.asarray(self.tex_coord_multi, np.float32)
        return (self.grid_uvs / m + np.asarray(self.uv_offset, np.float32)).astype(np.float32)

    @property
    def shading(self):
        return self.scene.shading

    @property
    def water(self):
        return self.scene.water

    @property
    def sun(self):
        return self.scene.sun

    @property
    def sun_direction(self) -> np.ndarray:
        """Unit vector towards the sun: ``sun.direction``, or the sky's sun for "auto" (realtime/sun.py)."""
        return self.sun_choice.direction

    @property
    def sun_choice(self):
        """:class:`realtime.sun.SunChoice` of this scene and sky (direction, notes, mismatch warning)."""
        from .sun import scene_sun

        return scene_sun(self.scene, self.environment)

    @property
    def light_colour(self) -> np.ndarray:
        s = self.scene.sun
        return np.asarray(s.colour, np.float64) * s.intensity * np.asarray(self.scene.shading.light_colour)

    @property
    def size(self) -> tuple[int, int]:
        return self.camera.width, self.camera.height

    def with_scene(self, scene) -> Frame:
        """The same geometry with other shading parameters (fidelity switches never move the mesh).

        A new ``shading.foam_tile`` rescales the texture coordinates so ``uvs`` stays rest xz / tile.
        """
        old, new = float(self.scene.shading.foam_tile), float(scene.shading.foam_tile)
        if old == new:
            return dataclasses.replace(self, scene=scene)
        r = old / new
        return dataclasses.replace(self, scene=scene, grid_uvs=freeze(self.grid_uvs.astype(np.float64) * r),
                                   uv_offset=(self.uv_offset[0] * r, self.uv_offset[1] * r))

    def save(self, path: str | Path) -> None:
        """Write every array and the scalar fields as ``.npz`` (atomically)."""
        from .exr import atomic_target

        arrays = {}
        meta: dict[str, Any] = {}
        for f in dataclasses.fields(self):
            v = getattr(self, f.name)
            if isinstance(v, np.ndarray):
                arrays[f.name] = v
            elif isinstance(v, WaveSet):
                for g in dataclasses.fields(v):
                    arrays[f"waves_{g.name}"] = getattr(v, g.name)
            elif isinstance(v, EnvMap):
                arrays["environment"] = v.data
                meta["environment_rotation"] = v.rotation
            elif isinstance(v, CameraState):
                meta[f.name] = dataclasses.asdict(v)
            elif f.name == "scene":
                meta["scene"] = v.to_dict()
            elif v is not None:
                meta[f.name] = v
        arrays["meta_json"] = np.frombuffer(json.dumps(meta, default=str).encode(), np.uint8)
        with atomic_target(Path(path).with_suffix(".npz")) as tmp:
            with open(tmp, "wb") as fh:
                np.savez_compressed(fh, **arrays)


def freeze(a: np.ndarray, dtype=np.float32) -> np.ndarray:
    """A contiguous read-only copy in ``dtype`` (Frames never change after they are made)."""
    out = np.ascontiguousarray(a, dtype=dtype).copy()
    out.setflags(write=False)
    return out
