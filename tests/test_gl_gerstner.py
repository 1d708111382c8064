"""GerstnerPerlin on the GPU: the vertex shader's displacement, frame and Jacobian equal the numpy twin.

The real ``water_gp_vs.glsl`` runs under transform feedback on a 64² grid; its outputs (world position,
unit normal, T = dP/dz0, B = dP/dx0, J) are read back and compared with (a) the docs/design.md §2.4 formulas
in float64 written out here, for random wave sets, and (b) the strategy's numpy twin
``make_strategy('gerstner_perlin', ...).surface`` at several times of its life cycle.
"""

from __future__ import annotations

import numpy as np
import pytest

from realtime.waves.base import WaveSet

pytestmark = pytest.mark.gl

N = 64
VARYINGS = ("vPositionW", "vNormal", "vTangent", "vBinormal", "vJacobian")


def rest_grid(extent=120.0, centre=(-20.0, 35.0)):
    xs = np.linspace(-extent / 2, extent / 2, N)
    X, Z = np.meshgrid(xs + centre[0], xs + centre[1], indexing="xy")
    # the Frame holds float32 rest positions: both sides start from the same rounded points
    return (X.ravel().astype(np.float32).astype(np.float64), Z.ravel().astype(np.float32).astype(np.float64))


def transform_feedback(ctx, prog, x0, z0, floats: int) -> np.ndarray:
    """Run the vertex shader of ``prog`` (a varyings-only program) over the rest points (x0, 0, z0) and
    read back its ``floats`` captured outputs per point, (M, floats) float64."""
    import moderngl

    rest = np.stack([x0, np.zeros_like(x0), z0], -1).astype(np.float32)
    vbo = ctx.buffer(rest.tobytes())
    # only the captured outputs stay active: the grid UVs are compiled out of this program
    vao = ctx.vertex_array(prog, [(vbo, "3f", "inRestPosition")])
    out = ctx.buffer(reserve=len(x0) * floats * 4)
    ctx.simple_framebuffer((1, 1)).use()  # transform feedback needs a bound framebuffer
                                          # (docs/renderer-notes.md §10)
    vao.transform(out, mode=moderngl.POINTS, vertices=len(x0))
    a = np.frombuffer(out.read(), np.float32).reshape(len(x0), floats).astype(np.float64)
    for o in (vao, vbo, out):
        o.release()
    return a


def gpu_surface(renderer, waves: WaveSet, t: float, x0, z0) -> dict[str, np.ndarray]:
    """Run the GerstnerPerlin vertex shader over the rest points and read its outputs back."""
    prog = renderer.program("water_gp", varyings=VARYINGS, wave_count=len(waves))
    renderer.write_wave_uniforms(prog, waves, t)
    a = transform_feedback(renderer.ctx, prog, x0, z0, 13)
    return {"P": a[:, 0:3], "N": a[:, 3:6], "T": a[:, 6:9], "B": a[:, 9:12], "J": a[:, 12]}


def spec_surface(w: WaveSet, t, x0, z0):
    """docs/design.md §2.4 in float64 (an independent transcription, not the strategy code)."""
    th = (w.k[None] * (w.direction[None, :, 0] * x0[:, None] + w.direction[None, :, 1] * z0[:, None])
          - w.omega[None] * t + w.phase[None])
    s, c = np.sin(th), np.cos(th)
    a, k, Dx, Dz = w.amplitude[None], w.k[None], w.direction[None, :, 0], w.direction[None, :, 1]
    P = np.stack([x0 - (a * Dx * s).sum(1), (a * c).sum(1), z0 - (a * Dz * s).sum(1)], -1)
    akc, aks = a * k * c, a * k * s
    B = np.stack([1 - (akc * Dx * Dx).sum(1), -(aks * Dx).sum(1), -(akc * Dx * Dz).sum(1)], -1)
    T = np.stack([-(akc * Dx * Dz).sum(1), -(aks * Dz).sum(1), 1 - (akc * Dz * Dz).sum(1)], -1)
    Nn = np.cross(T, B)
    Nn /= np.linalg.norm(Nn, axis=-1, keepdims=True)
    return {"P": P, "N": Nn, "T": T, "B": B, "J": B[:, 0] * T[:, 2] - T[:, 0] * B[:, 2]}


def random_waves(n, seed, steep=0.8) -> WaveSet:
    rng = np.random.default_rng(seed)
    lam = rng.uniform(4.0, 40.0, n)
    k = 2 * np.pi / lam
    ang = np.radians(rng.uniform(0, 360, n))
    a = rng.uniform(0.2, 1.0, n) / k
    a *= steep / (k * a).sum()  # sum k a = steep < 1: no loops
    omega = np.sqrt(9.81 * k)
    return WaveSet(k=k, amplitude=a, phase=rng.uniform(0, 2 * np.pi, n), omega=omega,
                   direction=np.stack([np.cos(ang), np.sin(ang)], -1), speed=omega / k)


def max_err(g, e):
    return {q: float(np.abs(g[q] - e[q]).max()) for q in g}


@pytest.mark.parametrize("n_waves,seed", [(1, 0), (3, 1), (8, 2), (64, 3)])
@pytest.mark.parametrize("t", [0.0, 7.3, 1234.5])
def test_vertex_shader_equals_spec_formulas(renderer, n_waves, seed, t):
    w = random_waves(n_waves, seed)
    x0, z0 = rest_grid()
    errs = max_err(gpu_surface(renderer, w, t, x0, z0), spec_surface(w, t, x0, z0))
    assert max(errs.values()) <= 1e-4, errs


def test_a_long_time_keeps_the_precision(renderer):
    # the time term is reduced mod 2 pi in float64 on the CPU, so a day-long run stays exact
    w = random_waves(8, 5)
    x0, z0 = rest_grid()
    errs = max_err(gpu_surface(renderer, w, 86400.25, x0, z0), spec_surface(w, 86400.25, x0, z0))
    assert max(errs.values()) <= 1e-4, errs


def test_zero_waves_is_the_flat_sea(renderer):
    w = random_waves(4, 9)
    w0 = WaveSet(w.k, np.zeros(4), w.phase, w.omega, w.direction, w.speed)
    x0, z0 = rest_grid()
    g = gpu_surface(renderer, w0, 3.0, x0, z0)
    assert np.abs(g["P"] - np.stack([x0, 0 * x0, z0], -1)).max() <= 1e-5
    assert np.abs(g["N"] - [0, 1, 0]).max() == 0 and np.abs(g["J"] - 1).max() == 0


def _gp_strategy(scene_waves):
    from realtime.waves import make_strategy

    return make_strategy("gerstner_perlin", scene_waves)


@pytest.mark.parametrize("scene_file", ["gerstner_perlin.toml", "storm.toml"])
def test_vertex_shader_equals_the_numpy_twin(renderer, repo_root, scene_file):
    from realtime.scene import load_scene

    sc = load_scene(repo_root / "scenes" / scene_file)
    s = _gp_strategy(sc.waves)
    x0, z0 = rest_grid()
    dt = sc.time.dt
    checked = 0
    t = 0.0
    for step in range(int(40.0 / dt) + 1):  # 40 s of life cycle: waves fade and are re-drawn
        t = step * dt
        s.advance(t, dt)
        if step % int(10.0 / dt) == 0:
            w = s.wave_set()
            twin = s.surface(x0, z0, t)
            e = {"P": twin.positions, "N": twin.normals, "T": twin.tangents, "B": twin.binormals,
                 "J": twin.jacobian}
            errs = max_err(gpu_surface(renderer, w, t, x0, z0), {q: np.asarray(v, np.float64)
                                                                 for q, v in e.items()})
            assert max(errs.values()) <= 1e-4, (t, errs)
            checked += 1
    assert checked >= 4


@pytest.mark.parametrize("t", [0.0, 3.0])
def test_gpu_displaced_image_equals_the_general_pair_fed_the_numpy_twin(renderer, repo_root, t):
    # End to end: the GerstnerPerlin pair (GPU displacement, bumpyness 0 so N' = N) and the general pair
    # drawing the Frame's numpy-twin positions and normals must give the same picture. Pixels on internal
    # wave silhouettes may see another triangle (a 1e-5 shift of a crest), hence p99 and mean.
    import dataclasses

    from realtime.ocean import build_frame
    from realtime.scene import load_scene

    sc = load_scene(repo_root / "scenes" / "gerstner_perlin.toml", ["shading.bumpyness=0.0"])
    f = build_frame(sc, t=t, size=(160, 90))
    gp = renderer.render(f)
    assert f.gpu_displacement
    gen = renderer.render(dataclasses.replace(f, gpu_displacement=False))  # the CPU mesh: the numpy twin
    ma, mg = gp.layers["mask"] > 0.5, gen.layers["mask"] > 0.5
    assert ma.mean() > 0.3
    assert np.mean(ma != mg) <= 1e-3
    both = ma & mg
    d = np.abs(gp.rgb - gen.rgb).max(-1)[both]
    assert np.percentile(d, 99) <= 1e-4 and d.mean() <= 1e-5, (np.percentile(d, 99), d.mean())
    for k in ("fresnel", "foam", "fog"):
        e = np.abs(gp.layers[k] - gen.layers[k])[both]
        assert np.percentile(e, 99) <= 1e-4, k


def test_the_frame_carries_the_strategys_gpu_displacement_and_the_renderer_follows_it(repo_root):
    # Frame.gpu_displacement is the strategy's flag (set where the Frame is built), and the flag and the
    # Frame's inputs -- not the strategy's name -- pick the GL program and the twin's per-pixel normals:
    # the Gerstner waves and normal map (GerstnerPerlin), the cascade maps (the spectrum's texture path,
    # waves.spectrum_path = "texture", the default) or the CPU mesh
    from ocean_ref.twin.shading import uses_bump_map, uses_cascade_maps
    from realtime.gl.resources import water_mode
    from realtime.ocean import build_frame
    from realtime.scene import load_scene
    from realtime.waves import STRATEGIES, make_strategy

    for path in ("texture", "mesh"):
        sc = load_scene(repo_root / "scenes" / "gerstner_perlin.toml",
                        ["mesh.resolution=8", f'waves.spectrum_path="{path}"'])
        for name in STRATEGIES:
            gpu = make_strategy(name, sc.waves).gpu_displacement
            f = build_frame(sc, strategy=name, size=(32, 18))
            assert f.gpu_displacement is gpu, name
            fft = name == "spectrum" and path == "texture"
            assert gpu == (name == "gerstner_perlin" or fft), name
            assert water_mode(f) == ("fft" if fft else "gp" if gpu else "general")
            assert uses_bump_map(f) == (name == "gerstner_perlin")
            assert uses_cascade_maps(f) == fft and (f.cascade_maps is not None) == fft
