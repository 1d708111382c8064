"""A flat sea as a :class:`realtime.frame.Frame`, for analytic checks of both twin modes.

On the plane y = 0 every interpolated quantity is exact (linear on a flat grid), so a render of it
under a constant sky must equal F(theta) L + (1 - F(theta)) C per pixel, theta the angle of incidence
of the pixel's ray: a known answer independent of any renderer.
"""

from __future__ import annotations

import numpy as np

from realtime.camera import CameraState
from realtime.envmap import EnvMap
from realtime.frame import Frame, freeze


def grid(n: int, size: float) -> tuple[np.ndarray, np.ndarray]:
    """An n x n grid on y = 0 of side ``size`` centred at the origin, and its triangles (a, c, b) (+Y)."""
    xs = np.linspace(-size / 2, size / 2, n)
    X, Z = np.meshgrid(xs, xs, indexing="xy")
    P = np.stack([X, np.zeros_like(X), Z], -1).reshape(-1, 3)
    i = np.arange(n - 1)
    II, JJ = np.meshgrid(i, i, indexing="xy")
    a = (JJ * n + II).ravel()
    b, c = a + 1, a + n
    d = c + 1
    F = np.concatenate([np.stack([a, c, b], 1), np.stack([b, c, d], 1)])
    return P, F


def flat_sea_frame(scene, size: tuple[int, int] | None = None, environment: EnvMap | None = None,
                   extent: float = 800.0, n: int = 9) -> Frame:
    """A Frame of a calm, flat sea of side ``extent`` (m) under ``environment`` seen by the scene's camera.

    The foam texture is constant 0.5 and the Jacobian 1 (no folding); T, B, N are the flat frame.
    """
    cam = CameraState.from_scene(scene.camera, size=size)
    P, F = grid(n, extent)
    V = len(P)
    N = np.tile([0.0, 1.0, 0.0], (V, 1))
    rest = P.copy()
    tile = float(scene.shading.foam_tile)
    uv = rest[:, [0, 2]] / tile
    if environment is None:
        environment = EnvMap(np.full((4, 8, 3), 1.0, np.float32), 0.0, "constant")
    return Frame(
        scene=scene, time=0.0, strategy="flat", visible=True, camera=cam, projector=cam,
        environment=environment, grid_shape=(n, n), rest_positions=freeze(rest), positions=freeze(P),
        normals=freeze(N), tangents=freeze(np.tile([0.0, 0.0, 1.0], (V, 1))),
        binormals=freeze(np.tile([1.0, 0.0, 0.0], (V, 1))), grid_uvs=freeze(uv),
        indices=freeze(F, np.uint32), foam_heuristic=freeze(N[:, 1]), jacobian=freeze(np.ones(V)),
        waves=None, normal_map=None, tex_coord_multi=(1.0, 1.0), uv_offset=(0.0, 0.0),
        foam_texture=freeze(np.full((8, 8), 0.5)), max_amp=0.0, offset=0.0)


def swell_frame(scene, t: float = 0.0, amp: float = 0.4, extent: float = 60.0, n: int = 41,
                environment: EnvMap | None = None) -> Frame:
    """A sine swell y = amp sin(k x + 0.6 k z + t) (wavelength 9 m) on an n x n grid, analytic normals.

    Independent of the wave strategies, so stored twin references change only when the twin does. The
    foam texture is a fixed smooth pattern and the per-vertex heuristic foam factor is N.y.
    """
    import dataclasses

    fr = flat_sea_frame(scene, extent=extent, n=n, environment=environment)
    P = np.array(fr.positions, np.float64)
    k = 2 * np.pi / 9.0
    ph = k * P[:, 0] + 0.6 * k * P[:, 2] + t
    P[:, 1] = amp * np.sin(ph)
    N = np.stack([-amp * k * np.cos(ph), np.ones(len(P)), -0.6 * amp * k * np.cos(ph)], -1)
    N /= np.linalg.norm(N, axis=1, keepdims=True)
    foam = 0.5 + 0.5 * np.sin(np.arange(64)[:, None] * 0.7 + np.arange(64)[None, :] * 0.3)
    return dataclasses.replace(fr, positions=freeze(P), normals=freeze(N), foam_heuristic=freeze(N[:, 1]),
                               foam_texture=freeze(foam), time=float(t), strategy="swell",
                               max_amp=float(amp))
