"""The ocean pipeline: scene -> strategy life cycle -> projected mesh -> immutable :class:`Frame`.

:class:`Ocean` is OceanApp's application object (spec §5) without the window: it owns the scene, the
active water strategy (switchable at run time, spec §2), the projected mesh (spec §4), the sky and the
foam texture, and keeps the clock. Each :meth:`Ocean.step` advances the strategy's wave life cycle by
``dt = t - last``, re-places the mesh over the water the projector sees and returns a :class:`Frame`,
the renderer-neutral hand-off both the GL renderer and the Mitsuba twin consume (architecture.md).

:func:`build_frame` is the deterministic one-shot version used by captures, tests and the twin: a fresh
ocean anchored at 0 and evaluated at ``t``. The life cycle is a function of time
(:mod:`realtime.waves.lifecycle`), so that is the state a viewer reaches after running from 0 to t,
whatever its frame rate, and ``t = 1e6`` costs what ``t = 1`` does.
"""

from __future__ import annotations

import dataclasses
import math
from functools import lru_cache

import numpy as np

from .camera import CameraState
from .envmap import EnvMap, load_env
from .errors import OceanError
from .foam import foam_texture
from .frame import GEOMETRY_FIELDS, Deferred, Frame, freeze
from .mesh import MeshData, grid_indices
from .scene import SCHEMA
from .sun import scene_sun
from .waves.base import WaveSet, WaveStrategy

UP = np.array([0.0, 1.0, 0.0])
TIME_MAX = float(SCHEMA["time"]["t"].hi)  # s: the phase terms stay precise up to here (time.t's note)


def _make_strategy(strategy, scene) -> WaveStrategy:
    """A strategy instance from a registry name (``realtime.waves.make_strategy``) or an instance."""
    if isinstance(strategy, WaveStrategy):
        return strategy
    if not isinstance(strategy, str):
        raise OceanError(f"strategy must be a strategy name or a WaveStrategy (got {strategy!r})")
    from .waves import make_strategy  # the registry imports every strategy module

    return make_strategy(strategy, scene.waves)


@lru_cache(maxsize=4)
def _cached_env(path: str, mtime_ns: int, rotation: float, clamp: float, scale: float) -> EnvMap:
    env = load_env(path, rotation=rotation, clamp=clamp, scale=scale, quiet=True)
    env.data.setflags(write=False)  # shared between frames, which never change
    return env


def load_environment(scene) -> EnvMap:
    """The scene's sky, read once per (file, modification time, rotation, clamp, scale)."""
    p = scene.env_path
    try:
        mtime = p.stat().st_mtime_ns
    except OSError:
        mtime = -1  # load_env raises the typed error for the missing file
    e = scene.environment
    return _cached_env(str(p), mtime, float(e.rotation), float(e.clamp), float(e.scale))


@lru_cache(maxsize=8)
def _indices(resolution: int) -> np.ndarray:
    return freeze(grid_indices(resolution), np.uint32)


def _empty(*shape, dtype=np.float32) -> np.ndarray:
    return freeze(np.zeros(shape, dtype), dtype)


class Ocean:
    """OceanApp's state: scene, clock, active strategy, projected mesh, sky and foam texture.

    Parameters
    ----------
    scene : realtime.scene.Scene
        The validated scene.
    strategy : str or WaveStrategy, optional
        The wave strategy (a name of ``realtime.waves.STRATEGIES`` or an instance); default
        ``scene.waves.strategy``.
    size : (int, int), optional
        Overrides the camera resolution (W, H).
    environment : EnvMap, optional
        A sky to use instead of loading ``scene.environment.file`` (tests, synthetic skies).

    Notes
    -----
    The clock belongs to the ocean, not to the strategy: :meth:`set_strategy` swaps the wave model at
    the current time, and the new strategy's first :meth:`~WaveStrategy.advance` continues from there
    (no jump in time, spec §2). A newly selected strategy starts its own life cycle at that moment.
    """

    def __init__(self, scene, strategy=None, *, size: tuple[int, int] | None = None,
                 environment: EnvMap | None = None):
        self.scene = scene
        self.size = size
        self.time = 0.0
        self._advanced = False  # has the strategy run its first life-cycle step at self.time?
        self._own_environment = environment is None
        self.environment = environment if environment is not None else load_environment(scene)
        self.foam_texture = foam_texture(seed=int(scene.waves.seed))
        self.mesh = MeshData(int(scene.mesh.resolution))
        self.strategy = _make_strategy(strategy if strategy is not None else scene.waves.strategy, scene)
        self.camera = self.scene_camera()

    # ------------------------------------------------------------------------------------------------
    def scene_camera(self) -> CameraState:
        """The scene's camera at this ocean's image size."""
        return CameraState.from_scene(self.scene.camera, size=self.size)

    def _follow_scene(self) -> None:
        """Keep the derived state in step with ``self.scene``, which the viewer may replace any frame:
        a new mesh resolution gets a new grid, a new sky file / rotation / scale a (cached) reload, a
        new seed its foam texture. The strategy is the caller's (:meth:`set_strategy`)."""
        sc = self.scene
        if int(sc.mesh.resolution) != self.mesh.resolution:
            self.mesh = MeshData(int(sc.mesh.resolution))
        if self._own_environment:
            self.environment = load_environment(sc)
        self.foam_texture = foam_texture(seed=int(sc.waves.seed))

    def set_camera(self, camera: CameraState) -> None:
        """Move the camera (the viewer does this every frame); the height cap applies in :meth:`frame`."""
        self.camera = camera

    def set_strategy(self, strategy) -> None:
        """Switch the wave model at run time, keeping the clock (spec §2)."""
        self.strategy = _make_strategy(strategy, self.scene)
        self._advanced = False

    def retarget(self, scene) -> str:
        """Take new ``[waves]`` values at the current time; returns how: ``"fade"`` (the strategy's life
        cycle fades its waves to the new targets, ``waves.transition = "fade"``) or ``"immediate"``
        (the strategy is rebuilt: every wave re-drawn at once; also for strategies without a life
        cycle, whose surface is a function of the parameters)."""
        self.scene = scene
        s = self.strategy
        if scene.waves.transition == "fade" and hasattr(s, "retarget") and self._advanced:
            s.retarget(scene.waves, self.time)
            return "fade"
        self.set_strategy(s.name)
        return "immediate"

    def advance(self, t: float) -> None:
        """Run the strategy's life cycle from the last time to ``t`` in one step (``dt = t - last``)."""
        t = float(t)
        if not math.isfinite(t):
            raise OceanError(f"time must be finite (got {t!r})")
        if t < self.time:
            raise OceanError(f"time runs forward only: asked for t={t:g} s after t={self.time:g} s")
        dt = t - self.time
        if dt > 0.0 or not self._advanced:
            self.strategy.advance(t, dt)
            self._advanced = True
        self.time = t

    def step(self, t: float) -> Frame:
        """Advance to ``t`` (see :meth:`advance`) and return the Frame of that moment."""
        self.advance(t)
        return self.frame()

    def query(self, xz, t: float | None = None, **kw):
        """Height, normal and velocity of the active strategy above the points ``xz`` (N, 2) at ``t``
        (default: the ocean's time); see :func:`realtime.query.query`."""
        from .query import query

        return query(self.strategy, xz, self.time if t is None else float(t), **kw)

    # ------------------------------------------------------------------------------------------------
    def frame(self) -> Frame:
        """The immutable Frame of the current time, camera and strategy (the strategy is not advanced).

        Steps: cap the camera height (``camera.max_height``); the projector is the capped camera with
        ``far = projector.far``; place the mesh for the strategy's ``max_amp`` and
        ``horizontal_offset``; displace the rest grid with the strategy's ``surface``; fill the Frame.
        """
        self._follow_scene()
        sc = self.scene
        cam = self.camera.capped(float(sc.camera.max_height))
        proj = cam.with_(far=float(sc.projector.far))
        s = self.strategy
        max_amp, offset = float(s.max_amp), float(s.horizontal_offset)
        notes = list(self.environment.notes) + list(getattr(s, "notes", ()))  # e.g. the steepness cap
        notes += scene_sun(sc, self.environment).notes  # the sky's sun: flags, "auto" fallback, mismatch
        if cam is not self.camera:
            notes.append(f"camera height capped to camera.max_height={sc.camera.max_height:g} m")
        visible = self.mesh.update_mesh_position(proj, max_amp, offset)
        normal_map = s.normal_map(self.time)
        common = dict(scene=sc, time=self.time, strategy=s.name, gpu_displacement=bool(s.gpu_displacement),
                      camera=cam, projector=proj,
                      environment=self.environment, waves=_frozen_waves(s.wave_set()),
                      normal_map=None if normal_map is None else freeze(normal_map),
                      foam_texture=self.foam_texture, max_amp=max_amp, offset=offset)
        if not visible:
            notes.append(f"water not visible: the projector frustum misses the band |y| <= {max_amp:g} m")
            return Frame(visible=False, grid_shape=(0, 0), rest_positions=_empty(0, 3),
                         positions=_empty(0, 3), normals=_empty(0, 3), tangents=_empty(0, 3),
                         binormals=_empty(0, 3), grid_uvs=_empty(0, 2),
                         indices=_empty(0, 3, dtype=np.uint32), foam_heuristic=_empty(0),
                         jacobian=_empty(0), tex_coord_multi=(1.0, 1.0), uv_offset=(0.0, 0.0),
                         notes=tuple(notes), **common)
        m = self.mesh
        x0, z0 = m.x.ravel(), m.z.ravel()
        rest = freeze(np.stack([x0, np.zeros_like(x0), z0], axis=-1))
        name, t = s.name, self.time
        if s.gpu_displacement and hasattr(s, "surface_of"):
            # the vertex shader displaces the mesh: the numpy twin is deferred until someone reads it,
            # from the Frame's frozen waves and rest grid (the twin rounds x0, z0 to float32 first, so
            # the float32 rest positions are the same input); see realtime.frame.Deferred
            waves, twin = common["waves"], s.surface_of
            geometry = Deferred(lambda: _geometry(twin(waves, rest[:, 0], rest[:, 2], t), name, t, len(rest)))
        else:
            geometry = _geometry(s.surface(x0, z0, t), name, t, len(x0))
        tile = float(sc.shading.foam_tile)
        x_min, _, z_min, _ = m.bounds
        return Frame(visible=True, grid_shape=m.shape, rest_positions=rest,
                     **{k: geometry for k in GEOMETRY_FIELDS} if isinstance(geometry, Deferred) else geometry,
                     grid_uvs=self._grid_uvs(tile), indices=_indices(m.resolution),
                     tex_coord_multi=m.tex_coord_multi,
                     uv_offset=(x_min / tile, z_min / tile), notes=tuple(notes), **common)

    def _grid_uvs(self, tile: float) -> np.ndarray:
        """(col, row) * initial_step / tile: fixed once the mesh has its initial step, so cached."""
        key = (self.mesh.resolution, self.mesh.initial_step, tile)
        if getattr(self, "_uv_key", None) != key:
            self._uv_key = key
            self._uv = freeze(self.mesh.grid_coords() * (np.asarray(self.mesh.initial_step) / tile))
        return self._uv


def _frozen_waves(w: WaveSet | None) -> WaveSet | None:
    """A read-only copy: the strategy re-draws its waves in place, the Frame must not change with it."""
    if w is None:
        return None
    return WaveSet(**{f.name: freeze(getattr(w, f.name), np.asarray(getattr(w, f.name)).dtype)
                      for f in dataclasses.fields(w)})


def _geometry(surf, name: str, t: float, n: int) -> dict[str, np.ndarray]:
    """The Frame's ``GEOMETRY_FIELDS`` from a strategy's Surface: checked, unit normals, frozen."""
    _check_surface(surf, name, t, n)
    N = np.asarray(surf.normals, np.float64)
    length = np.sqrt(np.einsum("ij,ij->i", N, N))
    if not np.all(length > 0.0):
        raise OceanError(f"strategy '{name}' produced {int((~(length > 0)).sum())} zero-length normals "
                         f"at t={t:g} s")
    N = N / length[:, None]
    return dict(positions=freeze(surf.positions), normals=freeze(N), tangents=freeze(surf.tangents),
                binormals=freeze(surf.binormals),
                foam_heuristic=freeze(N @ UP),  # foamFactor = dot((0, 1, 0), N) per vertex
                jacobian=freeze(surf.jacobian))


def _check_surface(surf, name: str, t: float, n: int) -> None:
    """A strategy's Surface must hold n finite entries per field (else a typed error, not a bad Frame)."""
    for field in ("positions", "normals", "tangents", "binormals", "jacobian"):
        a = np.asarray(getattr(surf, field))
        shape = (n,) if field == "jacobian" else (n, 3)
        if a.shape != shape:
            raise OceanError(f"strategy '{name}' returned {field} of shape {a.shape}; expected {shape}")
        if not np.isfinite(a).all():
            raise OceanError(f"strategy '{name}' produced non-finite {field} at t={t:g} s "
                             f"({int((~np.isfinite(a)).sum())} values)")


def build_frame(scene, t: float | None = None, strategy=None, size: tuple[int, int] | None = None,
                *, environment: EnvMap | None = None) -> Frame:
    """The Frame of ``scene`` at time ``t``, deterministic for a given scene and ``t``.

    A fresh :class:`Ocean` anchors its strategy's life cycle at 0 and evaluates it at ``t`` in closed
    form (two calls, whatever ``t``), so a capture at ``t`` sees the same waves the viewer would after
    running for ``t`` seconds from 0.

    Parameters
    ----------
    scene : realtime.scene.Scene
    t : float, optional
        Simulation time (s); default ``scene.time.t``.
    strategy : str or WaveStrategy, optional
        Default ``scene.waves.strategy``.
    size : (int, int), optional
        Image size (W, H) overriding ``scene.camera.resolution``.
    environment : EnvMap, optional
        A sky instead of the scene's file.
    """
    t = float(scene.time.t if t is None else t)
    if not (math.isfinite(t) and 0.0 <= t <= TIME_MAX):
        raise OceanError(f"build_frame: t must be finite and in [0, {TIME_MAX:g}] s (got {t!r}; see the "
                         "note of time.t)")
    ocean = Ocean(scene, strategy, size=size, environment=environment)
    run_to(ocean, t)
    return ocean.frame()


def run_to(ocean: Ocean, t: float) -> Ocean:
    """Bring a fresh ``ocean`` to ``t``: the life cycle is anchored at 0 and then evaluated at ``t`` in
    closed form (no stepping, so ``t = 1e6`` costs what ``t = 1`` does)."""
    ocean.advance(0.0)  # the anchor of the life cycle
    ocean.advance(t)
    return ocean
