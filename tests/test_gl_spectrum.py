"""The spectrum's GL texture path: the shaders' sampling of the cascade maps equals its numpy twin.

``water_fft_vs.glsl`` runs under transform feedback over a rest grid that reaches past several tiles
(both signs): its displaced positions, per-vertex normals and Jacobians (the same ``cascades.glsl``
functions the fragment shader calls per pixel) are compared with
:meth:`realtime.waves.cascade_maps.CascadeMaps.surface` for 1 and 3 cascades at several times. The twin
itself is checked against GL's texture convention written independently (LINEAR + REPEAT at texel
centres, :func:`ocean_ref.twin.shading.sample_bilinear_repeat`) and against the strategy's CPU
sampling; per pixel, the GL normal layer equals the twin at the pixel's rest point.
"""

from __future__ import annotations

import numpy as np
import pytest

from realtime.scene import load_scene
from realtime.waves import make_strategy

pytestmark = pytest.mark.gl

VARYINGS = ("vPositionW", "vVertexNormal", "vVertexJacobian")
TIMES = (0.0, 3.7, 1234.5)
# a steep, choppy sea (the storm's lambda = 2, 20 m/s) on small grids
STORM = ["waves.fft_size=64", "waves.choppiness=2.0", "waves.wind_speed=20.0",
         "waves.tile_sizes=[300.0, 48.0, 8.0]"]


def strategy(repo_root, cascades: int, extra=()):
    sc = load_scene(repo_root / "scenes" / "fft_storm.toml", [*STORM, f"waves.cascades={cascades}", *extra])
    return make_strategy("spectrum", sc.waves)


def rest_grid(n=64, extent=700.0, centre=(-130.0, 260.0)):
    """n^2 float32 rest points over several tiles of the largest cascade, on both sides of 0."""
    xs = np.linspace(-extent / 2, extent / 2, n)
    X, Z = np.meshgrid(xs + centre[0], xs + centre[1] + 0.37, indexing="xy")
    return X.ravel().astype(np.float32), Z.ravel().astype(np.float32)


def gpu_surface(renderer, maps, x0, z0) -> dict[str, np.ndarray]:
    """Run the texture path's vertex shader over the rest points and read P, N, J back."""
    from realtime.gl.uniforms import TEXTURE_UNITS, cascade_defines
    from tests.test_gl_gerstner import transform_feedback

    prog = renderer.program("water_fft", varyings=VARYINGS, defines=cascade_defines(maps))
    renderer._res.texture("cascades", maps.atlas, repeat_y=True).use(TEXTURE_UNITS["cascades"])
    prog["cascadeMaps"].value = TEXTURE_UNITS["cascades"]
    prog["cascade"].write(maps.uniforms().tobytes())
    a = transform_feedback(renderer.ctx, prog, x0, z0, 7)
    return {"P": a[:, 0:3], "N": a[:, 3:6], "J": a[:, 6]}


def twin_surface(maps, x0, z0) -> dict[str, np.ndarray]:
    s = maps.surface(x0, z0)
    return {"P": s.positions, "N": s.normals, "J": s.jacobian}


@pytest.mark.parametrize("cascades", [1, 3])
def test_vertex_shader_equals_the_numpy_twin(renderer, repo_root, cascades):
    s = strategy(repo_root, cascades)
    x0, z0 = rest_grid()
    j_min = np.inf
    for t in TIMES:
        s.advance(t, 0.0)
        maps = s.cascade_maps(t)
        g, e = gpu_surface(renderer, maps, x0, z0), twin_surface(maps, x0, z0)
        errs = {q: float(np.abs(g[q] - np.asarray(e[q], np.float64)).max()) for q in g}
        assert max(errs.values()) <= 1e-4, (t, errs)
        # the surface moves: metres of height and of horizontal displacement, tilted normals
        assert np.ptp(g["P"][:, 1]) > 1.0 and np.abs(g["P"][:, [0, 2]] - np.stack([x0, z0], -1)).max() > 0.5
        assert g["N"][:, 1].min() < 0.99
        j_min = min(j_min, float(g["J"].min()))
    if cascades == 3:
        assert j_min < 0.5  # lambda = 2 at 20 m/s: strongly compressed crests (measured 0.13 at t = 3.7)


def test_the_twin_is_gls_linear_repeat_filter_at_texel_centres(repo_root):
    """Independent transcription: per cascade and field, ``texture()`` with LINEAR + REPEAT of the N x N
    grid at ``uv = x0 / L + 0.5 / N`` (texel centres at (i + 0.5) / N), in float64, summed."""
    from ocean_ref.twin.shading import sample_bilinear_repeat

    s = strategy(repo_root, 3)
    x0, z0 = rest_grid(n=40)
    t = 3.7
    s.advance(t, 0.0)
    maps, grids = s.cascade_maps(t), s.fields(t)  # (C, 8, N, N), row j = z, column i = x
    want = np.zeros((len(x0), 8))
    for c, L in enumerate(maps.tiles):
        n = grids.shape[-1]
        uv = np.stack([x0 / L + 0.5 / n, z0 / L + 0.5 / n], -1)
        want += sample_bilinear_repeat(np.moveaxis(np.asarray(grids[c], np.float64), 0, -1), uv)
    got = maps.sample(x0, z0).astype(np.float64)
    scale = np.abs(want).max(axis=0)
    assert (scale > 0.01).all()  # every field carries signal
    assert (np.abs(got - want).max(axis=0) <= 2e-5 * np.maximum(scale, 1.0)).all(), np.abs(got - want).max(0)
    # the CPU mesh path samples the same interpolant (float64 cell coordinates there)
    cpu = s.surface(x0, z0, t)
    tw = maps.surface(x0, z0)
    assert np.abs(np.asarray(cpu.positions, np.float64) - tw.positions).max() <= 1e-4
    assert np.abs(np.asarray(cpu.normals, np.float64) - tw.normals).max() <= 1e-5


def test_the_frame_geometry_is_the_twin_of_its_own_maps(repo_root):
    from realtime.ocean import build_frame

    sc = load_scene(repo_root / "scenes" / "fft_storm.toml", [*STORM, "mesh.resolution=24"])
    f = build_frame(sc, t=2.0, size=(64, 36))
    assert f.gpu_displacement and f.cascade_maps is not None and not f.cascade_maps.atlas.flags.writeable
    tw = f.cascade_maps.surface(f.rest_positions[:, 0], f.rest_positions[:, 2])
    np.testing.assert_array_equal(f.positions, tw.positions)
    np.testing.assert_allclose(f.normals, tw.normals, atol=1e-6)
    np.testing.assert_array_equal(f.jacobian, tw.jacobian)
    np.testing.assert_array_equal(f.rest_positions[:, 1], 0.0)  # GL gets the flat grid


def test_per_pixel_normals_are_the_maps_at_the_pixels_rest_point(renderer, repo_root):
    """A height field (lambda = 0) on a coarse mesh: the rest point of a pixel is its P.xz, so the GL
    normal layer can be checked against the twin pixel by pixel; the CPU mesh path, whose normals are
    interpolated between vertices 32 to a side, misses the detail the textures carry."""
    import dataclasses

    from realtime.ocean import build_frame

    over = ["waves.choppiness=0.0", "mesh.resolution=32", "shading.fog=\"off\""]
    sc = load_scene(repo_root / "scenes" / "fft_8ms.toml", over)
    f = build_frame(sc, t=1.5, size=(160, 90))
    gl = renderer.render(f)
    m = gl.layers["mask"] > 0.5
    assert m.mean() > 0.3
    P, N = gl.layers["P"][m].astype(np.float64), gl.layers["N"][m].astype(np.float64)
    tw = f.cascade_maps.surface(P[:, 0], P[:, 2])
    err = np.linalg.norm(N - tw.normals, axis=1)
    assert np.percentile(err, 99) <= 1e-4 and np.median(err) <= 1e-5, (np.percentile(err, 99), np.median(err))
    cpu = renderer.render(dataclasses.replace(f, gpu_displacement=False, cascade_maps=None))
    mc = m & (cpu.layers["mask"] > 0.5)
    err_cpu = np.linalg.norm(cpu.layers["N"][mc].astype(np.float64) - gl.layers["N"][mc], axis=1)
    assert np.median(err_cpu) >= 100 * np.median(err), (np.median(err_cpu), np.median(err))


def test_the_mesh_path_stays_available(repo_root):
    s = strategy(repo_root, 2, ['waves.spectrum_path="mesh"'])
    assert not s.gpu_displacement
    from realtime.ocean import build_frame

    sc = load_scene(repo_root / "scenes" / "fft_storm.toml", [*STORM, 'waves.spectrum_path="mesh"',
                                                              "mesh.resolution=16"])
    f = build_frame(sc, t=1.0, size=(32, 18))
    assert not f.gpu_displacement and f.cascade_maps is None


def test_switching_programs_on_one_renderer_keeps_every_image(renderer, repo_root):
    """The GerstnerPerlin and texture-path programs share the rest-grid buffer and all water programs
    the index and UV buffers: a buffer reallocated by one mode must not leave another mode's vertex
    array pointing at the old one (the sequence the bench and the golden tests ran in)."""
    from realtime.gl import Renderer
    from realtime.ocean import build_frame

    def frame(strategy, res):
        sc = load_scene(repo_root / "scenes" / "gerstner_perlin.toml",
                        [f'waves.strategy="{strategy}"', f"mesh.resolution={res}", "waves.fft_size=32"])
        return build_frame(sc, t=1.0, size=(64, 36))

    seq = [("gerstner_perlin", 48), ("spectrum", 48), ("gerstner", 32), ("spectrum", 32),
           ("gerstner_perlin", 32), ("gerstner", 48), ("spectrum", 48)]
    frames = {k: frame(*k) for k in dict.fromkeys(seq)}
    got = [renderer.render(frames[k]).rgb for k in seq]
    for k, img in zip(seq, got, strict=True):
        fresh = Renderer(renderer.ctx)
        want = fresh.render(frames[k]).rgb
        fresh.release()
        np.testing.assert_array_equal(img, want, err_msg=str(k))
