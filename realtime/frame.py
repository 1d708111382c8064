"""The Frame: the immutable, renderer-neutral hand-off between the real-time and the reference renderer.

Everything either renderer needs for one moment of the ocean, and nothing GL- or Mitsuba-specific
(architecture.md). Arrays are float32 (indices uint32) and read-only. Built by
:func:`realtime.ocean.Ocean.frame`; :meth:`Frame.save` writes it as ``.npz`` for inspection.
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
        return np.asarray(self.scene.sun.direction, np.float64)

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
