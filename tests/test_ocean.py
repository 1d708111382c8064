"""The ocean pipeline and the Frame: invariants, UVs vs rest positions, determinism, life-cycle
stepping, strategy switching, invisible frames, saving; and the foam texture."""

from __future__ import annotations

import dataclasses
import json
from pathlib import Path

import numpy as np
import pytest

from realtime.camera import CameraState
from realtime.envmap import smooth_env
from realtime.errors import OceanError
from realtime.frame import Frame
from realtime.mesh import band_points
from realtime.ocean import Ocean, build_frame
from realtime.scene import load_scene, scene_from_dict
from realtime.waves.base import Surface, WaveSet, WaveStrategy

ROOT = Path(__file__).resolve().parents[1]


# --- small strategies with known answers (independent of realtime.waves) ------------------------------
class Recording(WaveStrategy):
    """Records every advance(t, dt) call."""

    name = "recording"
    label = "recording"

    def __init__(self):
        self.calls: list[tuple[float, float]] = []

    def advance(self, t, dt):
        self.calls.append((t, dt))


class FlatTest(Recording):
    name = "flat_test"

    def surface(self, x0, z0, t):
        n = len(x0)
        P = np.stack([x0, np.zeros(n), z0], -1)
        return Surface(P, np.tile([0.0, 1.0, 0.0], (n, 1)), np.tile([0.0, 0.0, 1.0], (n, 1)),
                       np.tile([1.0, 0.0, 0.0], (n, 1)), np.ones(n))

    @property
    def max_amp(self):
        return 0.0


class SineTest(Recording):
    """y = a sin(k.x - w t): a height field with analytic tangent frame."""

    name = "sine_test"
    a, k, w = 0.3, np.array([0.4, 0.25]), 1.7

    def surface(self, x0, z0, t):
        th = self.k[0] * x0 + self.k[1] * z0 - self.w * t
        y = self.a * np.sin(th)
        dy = self.a * np.cos(th)
        n = len(x0)
        B = np.stack([np.ones(n), dy * self.k[0], np.zeros(n)], -1)  # dP/dx0
        T = np.stack([np.zeros(n), dy * self.k[1], np.ones(n)], -1)  # dP/dz0
        N = np.cross(T, B)
        return Surface(np.stack([x0, y, z0], -1), N / np.linalg.norm(N, axis=-1, keepdims=True), T, B,
                       np.ones(n))

    @property
    def max_amp(self):
        return self.a

    def wave_set(self):
        k = np.linalg.norm(self.k)
        return WaveSet(np.array([k]), np.array([self.a]), np.array([0.0]), np.array([self.w]),
                       (self.k / k)[None], np.array([self.w / k]))


class ShiftTest(SineTest):
    """Moves points horizontally: the mesh grows by the horizontal offset."""

    name = "shift_test"

    @property
    def horizontal_offset(self):
        return 1.25


def scene(**kw):
    d = {"camera": {"eye": [0.0, 7.0, 0.0], "target": [-14.0, 1.0, 22.0], "resolution": [160, 90]},
         "mesh": {"resolution": 24}, "shading": {"foam_tile": 8.0}}
    for k, v in kw.items():
        s, key = k.split("__")
        d.setdefault(s, {})[key] = v
    return scene_from_dict(d, source=str(ROOT / "scenes" / "test.toml"), base_dir=ROOT / "scenes")


SKY = smooth_env((64, 32))


def frame_of(strategy, t=0.0, sc=None, **kw) -> Frame:
    return build_frame(sc or scene(), t, strategy, environment=SKY, **kw)


# --- Frame invariants ---------------------------------------------------------------------------------
def test_frame_shapes_dtypes_read_only_and_winding():
    f = frame_of(FlatTest())
    n = 24
    V, T = n * n, 2 * (n - 1) ** 2
    assert f.visible and f.grid_shape == (n, n) and f.strategy == "flat_test"
    for name, shape in (("rest_positions", (V, 3)), ("positions", (V, 3)), ("normals", (V, 3)),
                        ("tangents", (V, 3)), ("binormals", (V, 3)), ("grid_uvs", (V, 2)),
                        ("foam_heuristic", (V,)), ("jacobian", (V,)), ("foam_texture", (256, 256))):
        a = getattr(f, name)
        assert a.shape == shape and a.dtype == np.float32, name
        assert not a.flags.writeable, name
        with pytest.raises(ValueError):
            a.flat[0] = 1.0
    assert f.indices.shape == (T, 3) and f.indices.dtype == np.uint32 and not f.indices.flags.writeable
    assert f.indices.max() == V - 1 and len(np.unique(f.indices)) == V
    # counter-clockwise seen from +Y on the flat sea: every triangle's edge cross product points up
    P = f.positions.astype(np.float64)
    a, c, b = P[f.indices[:, 0]], P[f.indices[:, 1]], P[f.indices[:, 2]]
    cr = np.cross(c - a, b - a)
    assert np.all(cr[:, 1] > 0)
    np.testing.assert_allclose(cr[:, [0, 2]], 0.0, atol=1e-9)
    np.testing.assert_array_equal(f.positions, f.rest_positions)
    assert f.waves is None and f.normal_map is None
    assert f.environment is SKY


def test_frame_normals_foam_heuristic_and_tangent_frame_of_a_sine():
    f = frame_of(SineTest(), t=0.4)
    s = SineTest()
    np.testing.assert_allclose(np.linalg.norm(f.normals, axis=1), 1.0, atol=1e-6)
    x0, z0 = f.rest_positions[:, 0].astype(np.float64), f.rest_positions[:, 2].astype(np.float64)
    ref = s.surface(x0, z0, 0.4)
    np.testing.assert_allclose(f.positions, ref.positions, atol=1e-4)
    np.testing.assert_allclose(f.normals, ref.normals, atol=1e-6)
    np.testing.assert_allclose(f.tangents, ref.tangents, atol=1e-6)
    np.testing.assert_allclose(f.binormals, ref.binormals, atol=1e-6)
    # foamFactor = dot((0,1,0), N); for y = a sin(theta): 1 / sqrt(1 + |grad y|^2)
    np.testing.assert_array_equal(f.foam_heuristic, f.normals[:, 1])
    grad = s.a * np.cos(s.k[0] * x0 + s.k[1] * z0 - s.w * 0.4)[:, None] * s.k
    np.testing.assert_allclose(f.foam_heuristic, 1 / np.sqrt(1 + (grad ** 2).sum(1)), atol=1e-6)
    assert f.max_amp == pytest.approx(0.3) and f.offset == 0.0
    assert isinstance(f.waves, WaveSet) and len(f.waves) == 1


def test_uvs_equal_rest_xz_over_tile_as_the_mesh_moves():
    sc = scene()
    oc = Ocean(sc, FlatTest(), environment=SKY)
    f0 = oc.step(0.0)
    assert f0.tex_coord_multi == (1.0, 1.0)
    np.testing.assert_allclose(f0.uvs, f0.rest_positions[:, [0, 2]] / 8.0, rtol=1e-6, atol=1e-5)
    # move the camera: the mesh is re-placed with another step; uvs still follow the world
    cam = CameraState.from_scene(sc.camera).with_(eye=(5.0, 20.0, -3.0), target=(30.0, 0.0, 40.0))
    oc.set_camera(cam)
    f1 = oc.step(0.1)
    m = f1.tex_coord_multi
    assert m[0] != pytest.approx(1.0, abs=1e-3) and m[1] != pytest.approx(1.0, abs=1e-3)
    init = np.asarray(oc.mesh.initial_step)
    np.testing.assert_allclose(m, init / np.asarray(oc.mesh.step), rtol=1e-12)
    np.testing.assert_allclose(f1.uvs, f1.rest_positions[:, [0, 2]] / 8.0, rtol=1e-6, atol=1e-5)
    # grid uvs are (col, row) * initial_step / tile
    n = f1.grid_shape[0]
    np.testing.assert_allclose(f1.grid_uvs[n + 2], np.array([2, 1]) * init / 8.0, rtol=1e-6)
    x_min, _, z_min, _ = oc.mesh.bounds
    assert f1.uv_offset == (x_min / 8.0, z_min / 8.0)


def test_camera_and_projector_of_the_frame():
    sc = scene(projector__far=250.0, camera__far=4000.0)
    f = frame_of(FlatTest(), sc=sc, size=(64, 36))
    assert (f.camera.width, f.camera.height) == (64, 36) and f.size == (64, 36)
    assert f.camera.far == 4000.0 and f.projector.far == 250.0
    assert f.projector.with_(far=4000.0) == f.camera
    assert f.camera == CameraState.from_scene(sc.camera, size=(64, 36))
    # the flat mesh is the box of the projector's footprint on y = 0, not of the camera's far frustum
    box = lambda c: (lambda q: np.r_[q.min(0), q.max(0)])(band_points(c.frustum_corners(), 0.0)[:, [0, 2]])
    r = f.rest_positions[:, [0, 2]].astype(np.float64)
    np.testing.assert_allclose(np.r_[r.min(0), r.max(0)], box(f.projector), rtol=1e-6, atol=1e-4)
    ext = lambda b: b[2] - b[0]
    assert ext(box(f.camera)) > 10 * ext(box(f.projector))


def test_camera_height_cap():
    sc = scene(camera__max_height=30.0)
    oc = Ocean(sc, FlatTest(), environment=SKY)
    oc.set_camera(CameraState.from_scene(sc.camera).with_(eye=(0.0, 80.0, 0.0), target=(0.0, 70.0, 20.0)))
    f = oc.step(0.0)
    assert f.camera.eye == (0.0, 30.0, 0.0) and f.camera.target == (0.0, 20.0, 20.0)
    assert any("capped" in n for n in f.notes)


def test_horizontal_offset_grows_the_mesh():
    a, b = frame_of(SineTest()), frame_of(ShiftTest())
    ra, rb = a.rest_positions, b.rest_positions
    np.testing.assert_allclose(rb[:, [0, 2]].min(0), ra[:, [0, 2]].min(0) - 1.25, atol=1e-4)
    np.testing.assert_allclose(rb[:, [0, 2]].max(0), ra[:, [0, 2]].max(0) + 1.25, atol=1e-4)
    assert b.offset == 1.25


def test_invisible_frame_when_looking_at_the_sky():
    sc = scene(camera__target=[0.0, 30.0, 20.0])
    f = frame_of(SineTest(), sc=sc)
    assert not f.visible and f.grid_shape == (0, 0)
    for name, shape, dt in (("positions", (0, 3), np.float32), ("normals", (0, 3), np.float32),
                            ("grid_uvs", (0, 2), np.float32), ("indices", (0, 3), np.uint32),
                            ("foam_heuristic", (0,), np.float32), ("jacobian", (0,), np.float32)):
        a = getattr(f, name)
        assert a.shape == shape and a.dtype == dt, name
    assert f.uvs.shape == (0, 2)
    assert any("not visible" in n for n in f.notes)


# --- time, life cycle, switching ----------------------------------------------------------------------
def test_build_frame_anchors_at_zero_and_evaluates_t_in_two_calls():
    # the life cycle is a function of t (issue 11 item 4): build_frame anchors it at 0 and evaluates it
    # at t, two advance calls whatever t (a bounded-iterations guard: t = 1e6 does not step from 0)
    for t in (1.1, 0.5, 1e6):
        s = FlatTest()
        f = build_frame(scene(time__dt=0.25), t, s, environment=SKY)
        assert [c for c, _ in s.calls] == [0.0, t] and [d for _, d in s.calls] == [0.0, t]
        assert f.time == t
    # t defaults to scene.time.t
    s3 = FlatTest()
    assert build_frame(scene(time__t=0.5, time__dt=0.25), None, s3, environment=SKY).time == 0.5


def test_build_frame_is_deterministic():
    a = frame_of(SineTest(), t=2.0)
    b = frame_of(SineTest(), t=2.0)
    for name in ("rest_positions", "positions", "normals", "tangents", "binormals", "grid_uvs",
                 "indices", "foam_heuristic", "jacobian", "foam_texture"):
        assert getattr(a, name).tobytes() == getattr(b, name).tobytes(), name
    assert (a.tex_coord_multi, a.uv_offset, a.camera) == (b.tex_coord_multi, b.uv_offset, b.camera)
    c = frame_of(SineTest(), t=2.5)
    assert c.positions.tobytes() != a.positions.tobytes()


def test_strategy_switch_keeps_time():
    oc = Ocean(scene(), SineTest(), environment=SKY)
    oc.step(0.0)
    oc.step(1.0)
    new = SineTest()
    oc.set_strategy(new)
    assert oc.time == 1.0
    f = oc.step(1.5)
    assert new.calls == [(1.5, 0.5)]  # continues from the last time, no restart at 0
    assert f.time == 1.5 and oc.strategy is new
    x0, z0 = f.rest_positions[:, 0].astype(float), f.rest_positions[:, 2].astype(float)
    np.testing.assert_allclose(f.positions[:, 1], 0.3 * np.sin(0.4 * x0 + 0.25 * z0 - 1.7 * 1.5),
                               atol=1e-5)
    # a switch at an unchanged time still gives the new strategy its first life-cycle step
    other = FlatTest()
    oc.set_strategy(other)
    oc.step(1.5)
    assert other.calls == [(1.5, 0.0)]


def test_time_runs_forward_only_and_bad_input():
    oc = Ocean(scene(), FlatTest(), environment=SKY)
    oc.step(2.0)
    with pytest.raises(OceanError, match="forward"):
        oc.step(1.0)
    with pytest.raises(OceanError, match="finite"):
        oc.step(float("nan"))
    with pytest.raises(OceanError, match="t must be"):
        build_frame(scene(), -1.0, FlatTest(), environment=SKY)
    with pytest.raises(OceanError, match="strategy"):
        Ocean(scene(), 42, environment=SKY)


class NaNTest(FlatTest):
    name = "nan_test"

    def surface(self, x0, z0, t):
        s = super().surface(x0, z0, t)
        p = s.positions.copy()
        p[3, 1] = np.nan
        return Surface(p, s.normals, s.tangents, s.binormals, s.jacobian)


class ZeroNormalTest(FlatTest):
    name = "zero_normal_test"

    def surface(self, x0, z0, t):
        s = super().surface(x0, z0, t)
        n = s.normals.copy()
        n[5] = 0.0
        return Surface(s.positions, n, s.tangents, s.binormals, s.jacobian)


def test_non_finite_surface_is_an_error_not_a_frame():
    with pytest.raises(OceanError, match="nan_test.*non-finite positions"):
        frame_of(NaNTest())
    with pytest.raises(OceanError, match="zero_normal_test.*1 zero-length normals"):
        frame_of(ZeroNormalTest())


def test_frame_save_round_trip(tmp_path):
    f = frame_of(SineTest(), t=0.3)
    f.save(tmp_path / "frame")
    z = np.load(tmp_path / "frame.npz")
    for name in ("positions", "normals", "indices", "grid_uvs", "foam_texture", "jacobian"):
        np.testing.assert_array_equal(z[name], getattr(f, name))
    np.testing.assert_array_equal(z["waves_k"], f.waves.k)
    meta = json.loads(z["meta_json"].tobytes())
    assert meta["time"] == 0.3 and meta["strategy"] == "sine_test" and meta["visible"] is True
    assert meta["camera"]["width"] == 160 and meta["projector"]["far"] == 400.0
    assert list(tmp_path.iterdir()) == [tmp_path / "frame.npz"]  # atomic: no temporary left behind


def test_environment_loaded_once_from_the_scene():
    sc = load_scene(ROOT / "scenes" / "gerstner_perlin.toml", ["mesh.resolution=8"])
    a = build_frame(sc, 0.0, FlatTest())
    b = build_frame(sc, 0.0, FlatTest())
    assert a.environment is b.environment  # cached per file
    assert a.environment.data.shape[2] == 3 and not a.environment.data.flags.writeable


# --- foam texture ---------------------------------------------------------------------------------------
def test_foam_texture_range_determinism_and_seed():
    from realtime.foam import FOAM_SIZE, _foam, foam_texture

    f = foam_texture(seed=1)
    assert f.shape == (FOAM_SIZE, FOAM_SIZE) and f.dtype == np.float32 and not f.flags.writeable
    assert f.min() >= 0.0 and f.max() == 1.0
    assert f.tobytes() == _foam.__wrapped__(FOAM_SIZE, 1).tobytes()  # recomputed, not only cached
    g = foam_texture(seed=2)
    assert np.abs(f - g).mean() > 0.05
    # foam-like: patches with clear water between; the clear share is set by FOAM_CLEAR for every seed
    from realtime.foam import FOAM_CLEAR

    for tex in (f, g):
        assert abs((tex < 0.02).mean() - FOAM_CLEAR) < 0.05
        assert 0.2 < tex.mean() < 0.45 and 0.15 < (tex > 0.5).mean() < 0.45
    # the Frame carries the texture of the scene's seed
    assert frame_of(FlatTest()).foam_texture.tobytes() == foam_texture(seed=1).tobytes()
    for bad in (4, 2.0, -1):
        with pytest.raises(OceanError):
            foam_texture(size=bad) if bad != -1 else foam_texture(seed=bad)


def test_foam_texture_tiles_without_a_seam():
    from realtime.foam import foam_texture

    f = foam_texture(seed=3).astype(np.float64)
    for a in (f, f.T):  # columns, then rows
        step = np.abs(np.diff(a, axis=1, append=a[:, :1])).mean(axis=0)  # last entry: the wrap seam
        interior = step[:-1]
        assert interior.min() <= step[-1] <= interior.max()
        assert step[-1] < 2.0 * np.median(interior)
    # a texture that does not wrap (the same pattern, half a tile cut off) shows a seam
    cut = f[:, : f.shape[1] * 3 // 4]
    s = np.abs(np.diff(cut, axis=1, append=cut[:, :1])).mean(axis=0)
    assert s[-1] > 2.0 * np.median(s[:-1])


def test_worley_distances_match_brute_force_on_the_torus():
    from realtime.foam import worley_f1_f2

    C, S = 6, 48
    f1, f2 = worley_f1_f2(S, C, np.random.default_rng(5))
    jit = np.random.default_rng(5).random((C, C, 2))
    fz, fx = np.meshgrid(np.arange(C), np.arange(C), indexing="ij")
    F = np.stack([fx + jit[..., 0], fz + jit[..., 1]], -1).reshape(-1, 2)
    u = (np.arange(S) + 0.5) * C / S
    X, Z = np.meshgrid(u, u)
    dx = np.abs(X[..., None] - F[:, 0])
    dz = np.abs(Z[..., None] - F[:, 1])
    d = np.sort(np.hypot(np.minimum(dx, C - dx), np.minimum(dz, C - dz)), axis=-1)
    np.testing.assert_allclose(f1, d[..., 0], atol=1e-12)
    np.testing.assert_allclose(f2, d[..., 1], atol=1e-12)
    # the 5 x 5 neighbourhood is exact where F2 < 2 cells: check it holds for the shipped parameters
    from realtime.foam import FOAM_BUBBLE_CELLS, FOAM_CELLS, FOAM_SIZE

    for cells in (FOAM_CELLS, FOAM_BUBBLE_CELLS):
        assert worley_f1_f2(FOAM_SIZE, cells, np.random.default_rng(1))[1].max() < 2.0


# --- the registry's strategies through the pipeline -----------------------------------------------------
def registered():
    from realtime.waves import STRATEGIES

    return sorted(STRATEGIES)


@pytest.mark.parametrize("name", ["flat", "sines", "gerstner", "perlin", "gerstner_perlin"])
def test_registry_strategies_give_consistent_frames(name):
    if name not in registered():
        pytest.fail(f"strategy '{name}' is not registered in realtime.waves.STRATEGIES")
    sc = load_scene(ROOT / "scenes" / "gerstner_perlin.toml", ["mesh.resolution=40", "time.dt=0.05"])
    f = build_frame(sc, 1.5, name, size=(96, 54))
    g = build_frame(sc, 1.5, name, size=(96, 54))
    assert f.visible and f.strategy == name
    for field in ("positions", "normals", "tangents", "binormals", "jacobian", "grid_uvs"):
        a = getattr(f, field)
        assert np.isfinite(a).all(), field
        assert a.tobytes() == getattr(g, field).tobytes(), field  # deterministic
    np.testing.assert_allclose(np.linalg.norm(f.normals, axis=1), 1.0, atol=1e-5)
    np.testing.assert_array_equal(f.foam_heuristic, f.normals[:, 1])
    P, P0 = f.positions.astype(np.float64), f.rest_positions.astype(np.float64)
    # the mesh's safety margins hold: |y| <= max_amp and horizontal moves <= the offset it grew by
    assert np.abs(P[:, 1]).max() <= f.max_amp * (1 + 1e-5) + 1e-6
    assert np.abs(P[:, [0, 2]] - P0[:, [0, 2]]).max() <= f.offset * (1 + 1e-5) + 1e-5
    # no triangle folds over: the displaced surface still faces up everywhere (Jacobian > 0)
    a, c, b = P[f.indices[:, 0]], P[f.indices[:, 1]], P[f.indices[:, 2]]
    assert np.all(np.cross(c - a, b - a)[:, 1] > 0)
    assert np.all(f.jacobian > 0)
    np.testing.assert_allclose(f.uvs, P0[:, [0, 2]] / sc.shading.foam_tile, rtol=1e-5, atol=1e-4)
    if name == "gerstner_perlin":
        S = sc.waves.normal_map_size
        assert f.normal_map.shape == (S, S, 3) and not f.normal_map.flags.writeable
    if name in ("sines", "gerstner", "gerstner_perlin"):
        assert len(f.waves) == sc.waves.wave_count


def test_registry_switch_keeps_the_clock():
    sc = load_scene(ROOT / "scenes" / "sines.toml", ["mesh.resolution=16"])
    oc = Ocean(sc, "sines")
    for i in range(31):
        oc.step(i / 60)
    oc.set_strategy("gerstner")
    f = oc.step(31 / 60)
    assert f.time == 31 / 60 and f.strategy == "gerstner" and oc.time == 31 / 60
    oc.set_strategy("flat")
    f = oc.step(32 / 60)
    assert f.time == 32 / 60 and f.max_amp == 0.0
    np.testing.assert_array_equal(f.positions, f.rest_positions)


def test_with_scene_keeps_the_geometry_and_rescales_uvs_for_a_new_foam_tile():
    f = frame_of(SineTest(), t=0.2)
    g = f.with_scene(f.scene.with_values(shading__fog="off"))
    assert g.positions is f.positions and g.grid_uvs is f.grid_uvs and g.scene.shading.fog == "off"
    h = f.with_scene(f.scene.with_values(shading__foam_tile=2.5))
    assert h.positions is f.positions and not h.grid_uvs.flags.writeable
    np.testing.assert_allclose(h.uvs, f.rest_positions[:, [0, 2]] / 2.5, rtol=1e-5, atol=1e-4)


def test_ocean_follows_a_replaced_scene():
    sc = load_scene(ROOT / "scenes" / "sines.toml", ["mesh.resolution=12"])
    oc = Ocean(sc, "sines")
    f0 = oc.step(0.0)
    assert f0.grid_shape == (12, 12)
    oc.scene = sc.with_values(mesh__resolution=20, waves__seed=9, environment__rotation=90.0)
    f1 = oc.step(1 / 60)
    assert f1.grid_shape == (20, 20) and f1.positions.shape == (400, 3)
    assert f1.environment.rotation == 90.0 and f0.environment.rotation == 0.0
    assert f1.foam_texture.tobytes() != f0.foam_texture.tobytes()
    np.testing.assert_allclose(f1.uvs, f1.rest_positions[:, [0, 2]] / sc.shading.foam_tile, rtol=1e-5,
                               atol=1e-4)



def test_strategy_notes_reach_the_frame():
    # amplitude 1 m at 20 m wavelength, 8 waves: sum of k*a = 2.5 > steepness, the cap engages
    sc = load_scene(ROOT / "scenes" / "gerstner.toml", ["mesh.resolution=8", "waves.amplitude=1.0"])
    oc = Ocean(sc, "gerstner")
    f = oc.step(0.0)
    assert oc.strategy.notes and set(oc.strategy.notes) <= set(f.notes)
    assert any("steepness" in n for n in f.notes)


class BadShapeTest(FlatTest):
    name = "bad_shape_test"

    def surface(self, x0, z0, t):
        s = super().surface(x0, z0, t)
        return Surface(s.positions, s.normals[:-1], s.tangents, s.binormals, s.jacobian)


class InPlaceWaves(SineTest):
    """Hands out its own arrays and re-draws them in place (as a life cycle may)."""

    name = "in_place_waves"

    def __init__(self):
        super().__init__()
        self.ws = super().wave_set()

    def wave_set(self):
        return self.ws

    def advance(self, t, dt):
        super().advance(t, dt)
        self.ws.k[:] += 1.0


def test_frame_waves_do_not_change_with_the_strategy():
    oc = Ocean(scene(), InPlaceWaves(), environment=SKY)
    f = oc.step(0.0)
    k0 = f.waves.k.copy()
    oc.step(0.5)
    np.testing.assert_array_equal(f.waves.k, k0)  # the old Frame kept its waves
    assert oc.strategy.ws.k[0] == k0[0] + 1.0
    assert not f.waves.k.flags.writeable and f.waves.k.dtype == oc.strategy.ws.k.dtype
    with pytest.raises(OceanError, match=r"bad_shape_test.*normals of shape \(575, 3\)"):
        frame_of(BadShapeTest())


# --- the deferred numpy twin of GPU-displaced strategies ---------------------------------------------------
def gp_scene():
    return load_scene(ROOT / "scenes" / "gerstner_perlin.toml", ["mesh.resolution=40", "time.dt=0.05"])


def test_gpu_twin_is_deferred_and_equals_the_twin_read_at_once():
    from realtime.frame import GEOMETRY_FIELDS, Deferred
    from realtime.waves.gerstner_perlin import GerstnerPerlin

    sc = gp_scene()
    late, now = Ocean(sc, size=(96, 54)), Ocean(sc, size=(96, 54))
    t = 0.0
    for _ in range(30):  # the life cycle runs: waves die and are re-drawn in place
        t += 0.05
        f, g = late.step(t), now.step(t)
        ref = {k: getattr(g, k) for k in GEOMETRY_FIELDS}  # read at once
    assert all(isinstance(f.__dict__["_" + k], Deferred) for k in GEOMETRY_FIELDS)  # not computed yet
    for _ in range(40):
        t += 0.05
        late.step(t)  # the strategy moves on before anyone reads f
    assert late.time > f.time + 1.9  # the ocean (and its life cycle) moved on: the twin uses f's own inputs
    for k in GEOMETRY_FIELDS:
        a = getattr(f, k)
        assert a.dtype == np.float32 and not a.flags.writeable, k
        assert a.tobytes() == ref[k].tobytes(), k  # identical to the eager read
        assert getattr(f, k) is a, k  # computed once, then stored
    # and it is the twin of the Frame's own waves at the Frame's time
    s = GerstnerPerlin.surface_of(f.waves, f.rest_positions[:, 0], f.rest_positions[:, 2], f.time)
    assert s.positions.astype(np.float32).tobytes() == f.positions.tobytes()
    np.testing.assert_array_equal(f.foam_heuristic, f.normals[:, 1])
    with pytest.raises(dataclasses.FrozenInstanceError):
        f.positions = f.rest_positions


def test_an_error_of_the_deferred_twin_is_raised_by_the_first_read():
    from realtime.waves.gerstner_perlin import GerstnerPerlin

    class NanTwin(GerstnerPerlin):
        @staticmethod
        def surface_of(w, x0, z0, t):
            s = GerstnerPerlin.surface_of(w, x0, z0, t)
            s.positions[0, 1] = np.nan
            return s

    sc = gp_scene()
    f = Ocean(sc, NanTwin(sc.waves), size=(96, 54)).step(0.0)  # the GL path needs no twin: no error yet
    assert f.visible and f.rest_positions.shape == (1600, 3)
    with pytest.raises(OceanError, match="non-finite positions"):
        _ = f.positions
