"""Height queries (realtime/query.py): consistent with the rendered mesh, velocities, reported failures."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from realtime.ocean import Ocean
from realtime.query import QueryError, query
from realtime.query_jit import available
from realtime.scene import STRATEGIES, scene_from_dict
from realtime.waves import make_strategy

SCENES = Path(__file__).resolve().parents[1] / "scenes"
CHOPPY = {"fft_size": 64, "choppiness": 1.0, "wind_speed": 14.0, "tile_sizes": [300.0, 48.0, 8.0]}
# the kernel backends (realtime/query.py backend_of): the compiled one where Dr.Jit's LLVM backend works
NO_JIT = pytest.mark.skipif(not available(), reason="Dr.Jit's LLVM backend (libLLVM >= 16) is not usable")
BACKENDS = [pytest.param("drjit", marks=NO_JIT), "numpy"]


def scene(name: str, **waves):
    extra = CHOPPY if name == "spectrum" else {}
    return scene_from_dict({"waves": {"strategy": name, "amplitude": 0.8, **extra, **waves},
                            "mesh": {"resolution": 64}, "projector": {"far": 100.0}}, base_dir=SCENES)


@pytest.mark.parametrize("backend", BACKENDS)
@pytest.mark.parametrize("name", STRATEGIES)
def test_query_equals_the_mesh_at_its_vertices(name, backend):
    """The Frame holds float32 geometry, so the query runs on the Ocean's own (float32) strategy."""
    sc = scene(name)
    oc = Ocean(sc, size=(96, 54))
    t = 3.25
    fr = oc.step(t)
    xz = np.asarray(fr.positions, np.float64)[:, [0, 2]]
    q = query(oc.strategy, xz, t, backend=backend)
    assert q.converged.all()
    err = np.abs(q.height - fr.positions[:, 1])
    assert err.max() <= 1e-5, (name, err.max())
    np.testing.assert_allclose(q.position[:, [0, 2]], xz, atol=float(q.tol.max()))
    cos = np.einsum("ij,ij->i", q.normal, np.asarray(fr.normals, np.float64))
    assert cos.min() > 1 - 1e-6
    if name in ("gerstner", "gerstner_perlin", "spectrum"):
        assert q.iterations >= 2 and np.abs(q.rest - xz).max() > 0.05  # the inversion did work


@pytest.mark.parametrize("name", STRATEGIES)
def test_velocity_is_the_time_derivative_at_the_rest_point(name):
    sc = scene(name)
    s = make_strategy(name, sc.waves, dtype=np.float64)
    s.advance(0.0, 0.0)
    s.advance(2.0, 2.0)
    xz = np.random.default_rng(4).uniform(-120, 120, (200, 2))
    q = query(s, xz, 2.0)
    h = 1e-4 if name != "gerstner_perlin" else 1e-2  # the shader twin is float32
    p1 = np.asarray(s.surface(q.rest[:, 0], q.rest[:, 1], 2.0 + h).positions, np.float64)
    p0 = np.asarray(s.surface(q.rest[:, 0], q.rest[:, 1], 2.0 - h).positions, np.float64)
    fd = (p1 - p0) / (2 * h)
    scale = max(np.abs(fd).max(), 1e-3)
    atol = 2e-3 * scale if name == "gerstner_perlin" else 1e-6 * scale
    np.testing.assert_allclose(q.velocity, fd, atol=atol)
    if name != "flat":
        assert np.abs(q.velocity).max() > 0.01


@pytest.mark.parametrize("backend", BACKENDS)
def test_non_convergence_is_reported_never_silent(backend):
    sc = scene("spectrum")
    s = make_strategy("spectrum", sc.waves, dtype=np.float64)
    xz = np.random.default_rng(0).uniform(-100, 100, (500, 2))
    with pytest.raises(QueryError, match=r"did not converge at \d+ of 500 points within 1 iterations"):
        query(s, xz, 1.0, max_iter=1, backend=backend)
    q = query(s, xz, 1.0, max_iter=1, strict=False, backend=backend)
    assert not q.converged.all() and (q.residual[~q.converged] > q.tol[~q.converged]).all()


def test_bad_points_are_refused():
    s = make_strategy("flat", None)
    with pytest.raises(QueryError, match=r"\(N, 2\)"):
        query(s, np.zeros((3, 3)), 0.0)
    with pytest.raises(QueryError, match="finite"):
        query(s, [[0.0, np.nan]], 0.0)
    q = query(s, [1.0, 2.0], 0.0)
    assert q.height.shape == (1,) and q.height[0] == 0.0 and q.normal[0, 1] == 1.0
    g = make_strategy("gerstner", scene("gerstner").waves)
    with pytest.raises(QueryError, match="unknown query backend 'cuda'; allowed: auto, drjit, numpy"):
        query(g, [1.0, 2.0], 0.0, backend="cuda")
    with pytest.raises(QueryError, match="workers must be >= 1; got 0"):
        query(g, [1.0, 2.0], 0.0, workers=0)


def test_ocean_query_uses_the_ocean_strategy():
    sc = scene("gerstner")
    oc = Ocean(sc, size=(96, 54))
    oc.step(1.0)
    q = oc.query([[3.0, -4.0], [10.0, 2.0]])
    q2 = query(oc.strategy, [[3.0, -4.0], [10.0, 2.0]], 1.0)
    np.testing.assert_array_equal(q.height, q2.height)


def test_query_command():
    import json

    from typer.testing import CliRunner

    from ocean_ref.cli import app

    r = CliRunner().invoke(app, ["query", str(SCENES / "gerstner.toml"), "--at", "1,2", "--at", "-5.5, 3",
                                 "--time", "4", "--json"])
    assert r.exit_code == 0, r.output
    out = json.loads(r.stdout)
    assert [p["x"] for p in out["points"]] == [1.0, -5.5] and out["time"] == 4.0
    # the same numbers as the library at the same time (a fresh ocean run to t = 4 s)
    from realtime.envmap import constant_env
    from realtime.ocean import run_to
    from realtime.scene import load_scene

    oc = run_to(Ocean(load_scene(SCENES / "gerstner.toml"), environment=constant_env()), 4.0)
    q = oc.query([[1.0, 2.0], [-5.5, 3.0]])
    assert [p["height"] for p in out["points"]] == pytest.approx(list(q.height), abs=1e-12)
    r = CliRunner().invoke(app, ["query", str(SCENES / "gerstner.toml"), "--at", "1;2"])
    assert r.exit_code == 2 and "--at: expected x,z" in r.output
    r = CliRunner().invoke(app, ["query", str(SCENES / "gerstner.toml"), "--at", "1,2", "--time", "-1"])
    assert r.exit_code == 2


# ---------------------------------------------------------------------------------------------------
# The fast kernels (realtime/query_kernels.py) against the float64 reference path (exact=True)

FAR = 5000.0  # m: points this far out keep their phase (float64 reduction) and sub-cell position


def _points(n, seed=7):
    xz = np.random.default_rng(seed).uniform(-150.0, 150.0, (n, 2))
    xz[: n // 10] += FAR
    return xz


@pytest.mark.parametrize("backend", BACKENDS)
@pytest.mark.parametrize("name", ["sines", "gerstner", "gerstner_perlin", "spectrum"])
def test_fast_kernels_equal_the_float64_reference(name, backend):
    """Heights within the float32 error budget of the kernels, the same rest points (the same root of
    x0 + D(x0) = x), normals and velocities alike; and the fast path really is another computation."""
    from realtime.query import kernel

    sc = scene(name)
    s = make_strategy(name, sc.waves)
    s.advance(0.0, 0.0)
    s.advance(4.0, 4.0)
    xz = _points(3000)
    q = query(s, xz, 4.0, backend=backend)
    r = query(s, xz, 4.0, exact=True)
    assert q.converged.all() and r.converged.all()
    k = kernel(s, 4.0)
    slope = float(np.max(np.hypot(r.normal[:, 0], r.normal[:, 2]) / r.normal[:, 1]))
    if name == "spectrum":
        # complex64 vs complex128 FFT of the same modes: <= 16 eps32 (max|eta| + offset) per field
        budget = 16 * np.finfo(np.float32).eps * (s.max_amp + s.horizontal_offset)
    else:
        budget = k.accuracy  # (4 + n) eps32 sum a (query_kernels.py)
    budget += slope * (q.tol.max() + r.tol.max())  # where each inversion stopped
    dh = np.abs(q.height - r.height)
    assert 0.0 < dh.max() <= budget, (dh.max(), budget)
    assert np.abs(q.rest - r.rest).max() <= 1e-4
    assert np.einsum("ij,ij->i", q.normal, r.normal).min() > 1 - 1e-9
    vscale = np.abs(r.velocity).max()
    assert np.abs(q.velocity - r.velocity).max() <= 1e-5 * vscale


def _folding(name, sets):
    sc = scene_from_dict({"waves": {"strategy": name, **sets}, "mesh": {"resolution": 64}}, base_dir=SCENES)
    s = make_strategy(name, sc.waves)
    s.advance(0.0, 0.0)
    s.advance(5.0, 5.0)
    twin = make_strategy(name, sc.waves, dtype=np.float64)
    twin.advance(0.0, 0.0)
    twin.advance(5.0, 5.0)
    rng = np.random.default_rng(3)
    x0, z0 = rng.uniform(-100.0, 100.0, (2, 40000))
    surf = twin.surface(x0, z0, 5.0)
    J = np.asarray(surf.jacobian)
    return s, twin, np.asarray(surf.positions)[:, [0, 2]], J


@pytest.mark.parametrize("name, sets", [
    ("gerstner", {"steepness_mode": "break", "amplitude": 1.5}),  # sum k a = 2.4: loops over 3 %
    # a young storm sea (20 m/s, 50 km of fetch), lambda = 2, small tiles: J < 0 at ~1e-4 of the points
    ("spectrum", {"spectrum": "jonswap", "wind_speed": 20.0, "fetch": 50.0, "choppiness": 2.0,
                  "fft_size": 64, "tile_sizes": [20.0, 4.0, 1.0]}),
])
@pytest.mark.parametrize("backend", BACKENDS)
def test_inversion_converges_on_steep_seas_and_at_folds(name, sets, backend):
    """Points above folds (J < 0: several rest points land on x) and around them: damped Newton
    finds a rest point whose float64 image is x to the tolerance (checked independently on the
    float64 twin) and the surface there is the query's answer."""
    s, twin, P, J = _folding(name, sets)
    from realtime.query import STALL_ITER, kernel

    fold = J < 0
    assert fold.sum() >= 2, "the scene must fold somewhere"
    xz = np.concatenate([P[fold], P[J < 0.2][:3000], P[:2000]])  # at, near and away from folds
    q = query(s, xz, 5.0, backend=backend)
    assert q.converged.all() and q.iterations <= STALL_ITER  # from u = 0 or from a restart
    img = np.asarray(twin.surface(q.rest[:, 0], q.rest[:, 1], 5.0).positions)
    # float32 grids / waves against the float64 twin (the budgets of test_fast_kernels_...)
    slack = 16 * np.finfo(np.float32).eps * (s.max_amp + s.horizontal_offset) + kernel(s, 5.0).accuracy
    assert np.abs(img[:, [0, 2]] - xz).max() <= q.tol.max() + slack
    assert np.abs(img[:, 1] - q.height).max() <= slack + 1e-6


def test_query_points_in_blocks_and_threads_agree():
    """Blocks of CHUNK points on 2 threads give the answers of one thread, point for point."""
    import realtime.query as Q

    s = make_strategy("gerstner", scene("gerstner").waves)
    s.advance(0.0, 0.0)
    xz = _points(Q.CHUNK + 1234)
    a = query(s, xz, 1.5, workers=2, backend="numpy")
    b = query(s, xz, 1.5, workers=1, backend="numpy")
    np.testing.assert_array_equal(a.height, b.height)
    np.testing.assert_array_equal(a.rest, b.rest)
    e = query(s, np.zeros((0, 2)), 1.5)
    assert e.height.shape == (0,) and e.converged.all()


# ---------------------------------------------------------------------------------------------------
# The compiled backend (realtime/query_jit.py) against the numpy kernels


def _sea(name, t=4.0, **waves):
    s = make_strategy(name, scene(name, **waves).waves)
    s.advance(0.0, 0.0)
    s.advance(t, t)
    return s


@NO_JIT
@pytest.mark.parametrize("name", ["sines", "gerstner", "gerstner_perlin", "spectrum"])
def test_compiled_kernels_equal_the_numpy_kernels(name):
    """Point for point: the same rest points (the same root, within the tolerance each stopped at),
    heights within the float32 budget (both evaluate the same float32 waves or grids, with other sin,
    cos and fma roundings), the same normals and velocities; the same Newton step counts."""
    from realtime.query import kernel

    s = _sea(name)
    xz = _points(4000, seed=11)
    a = query(s, xz, 4.0, backend="drjit")
    b = query(s, xz, 4.0, backend="numpy")
    assert a.converged.all() and b.converged.all()
    assert a.iterations == b.iterations
    slope = float(np.max(np.hypot(b.normal[:, 0], b.normal[:, 2]) / b.normal[:, 1]))
    k = kernel(s, 4.0)
    # wave sums: twice the (4 + n) eps32 sum a bound (each backend's own error); the spectrum: the
    # bilinear sums of <= 8 float32 terms per cascade, 4 eps32 (max|eta| + offset) for the two
    budget = 2 * k.accuracy if name != "spectrum" else 4 * np.finfo(np.float32).eps * (s.max_amp + k.offset)
    budget += slope * (a.tol.max() + b.tol.max())
    dh = np.abs(a.height - b.height)
    assert dh.max() <= budget, (dh.max(), budget)
    assert np.abs(a.rest - b.rest).max() <= a.tol.max() + b.tol.max() + 1e-6
    np.testing.assert_allclose(a.position[:, [0, 2]], xz, atol=float(a.tol.max()))
    assert np.einsum("ij,ij->i", a.normal, b.normal).min() > 1 - 1e-9
    np.testing.assert_allclose(np.linalg.norm(a.normal, axis=1), 1.0, atol=1e-12)
    assert np.abs(a.velocity - b.velocity).max() <= 1e-5 * np.abs(b.velocity).max()


@NO_JIT
@pytest.mark.parametrize("name", ["gerstner", "spectrum"])
def test_compiled_query_is_one_kernel_compiled_once(name):
    """One fused kernel launch per query, and a query at another time (other phases, other grids,
    another tolerance) replays the compiled kernel: the time and the wave parameters are inputs."""
    import drjit as dr

    s = _sea(name, t=2.0)
    xz = _points(2000)

    def launches(t):
        s.advance(t, 0.5)
        with dr.scoped_set_flag(dr.JitFlag.KernelHistory):
            q = query(s, xz, t, backend="drjit")
            h = [e for e in dr.kernel_history() if e["type"] == dr.KernelType.JIT]
        assert q.converged.all()
        return q, h

    launches(2.0)  # compiles (or loads from Dr.Jit's disk cache)
    q1, h1 = launches(2.5)
    q2, h2 = launches(3.0)
    # the whole Newton and the answer in one kernel; the others copy its vector outputs into (3, N)
    # blocks for numpy (a handful of IR operations each)
    big1, big2 = ([e for e in h if e["operation_count"] > 100] for h in (h1, h2))
    assert len(big1) == len(big2) == 1
    assert all(e["operation_count"] <= 20 for e in h1 + h2 if e not in big1 + big2)
    assert len(h1) <= 5  # positions, normals, velocities, rest points
    assert all(e["cache_hit"] for e in h1 + h2)  # nothing compiled at the new times
    assert [e["hash"] for e in h1] == [e["hash"] for e in h2]
    assert np.abs(q1.height - q2.height).max() > 1e-3  # really another time


@NO_JIT
def test_compiled_path_hands_stalled_points_to_the_numpy_restarts():
    """On a breaking Gerstner sea the compiled Newton from u = 0 stalls at some points above loops;
    those go to the numpy path with its restarts (realtime.query.solve_jit), whose answers they get."""
    from realtime.query import DAMPING_HALVINGS, STALL_ITER, fast_tol, kernel
    from realtime.query_jit import compiled

    s, twin, P, J = _folding("gerstner", {"steepness_mode": "break", "amplitude": 1.5})
    xz = np.concatenate([P[J < 0], P[:1000]])
    k = kernel(s, 5.0)
    tol = fast_tol(k, xz)
    rest, pos, nrm, vel, res, steps = compiled(k, s, 5.0).run(xz, tol, STALL_ITER, DAMPING_HALVINGS)
    stalled = res > tol
    assert 0 < stalled.sum() < 0.2 * len(xz), stalled.sum()  # a few, not none (else nothing is tested)
    assert (steps[stalled] == STALL_ITER).all()
    a = query(s, xz, 5.0, backend="drjit")
    b = query(s, xz, 5.0, backend="numpy")
    assert a.converged.all()
    # the stalled points: the numpy path's answers, the others the kernel's own
    np.testing.assert_allclose(a.height[stalled], b.height[stalled], rtol=0, atol=k.accuracy)
    np.testing.assert_allclose(a.rest[stalled], b.rest[stalled], rtol=0, atol=float(tol.max()) * 4)
    np.testing.assert_array_equal(a.height[~stalled], pos[~stalled, 1])
    img = np.asarray(twin.surface(a.rest[:, 0], a.rest[:, 1], 5.0).positions)
    slack = 16 * np.finfo(np.float32).eps * (s.max_amp + s.horizontal_offset) + k.accuracy
    assert np.abs(img[:, [0, 2]] - xz).max() <= a.tol.max() + slack


@NO_JIT
def test_compiled_threads_agree_and_backend_choice():
    """Dr.Jit's pool at 1 and 2 threads gives the same answers, point for point, and is restored;
    'auto' takes the compiled backend where it is usable, 'drjit' is refused where it is not."""
    import drjit as dr

    import realtime.query_jit as QJ
    from realtime.query import backend_of

    s = _sea("spectrum", t=1.5)
    xz = _points(5000)
    before = dr.thread_count()
    a = query(s, xz, 1.5, workers=1)
    assert dr.thread_count() == before
    b = query(s, xz, 1.5, workers=2)
    np.testing.assert_array_equal(a.height, b.height)
    np.testing.assert_array_equal(a.rest, b.rest)
    assert backend_of("auto") == "drjit" and backend_of("numpy") == "numpy"
    g = _sea("gerstner", t=1.5)

    def jit_launches(strategy, pts, **kw):
        with dr.scoped_set_flag(dr.JitFlag.KernelHistory):
            query(strategy, pts, 1.5, **kw)
            return [e for e in dr.kernel_history() if e["type"] == dr.KernelType.JIT]

    from realtime.query import AUTO_MIN_POINTS

    few = xz[: AUTO_MIN_POINTS - 1]
    assert jit_launches(g, few) == []  # few points on a wave sum: auto takes the numpy kernels
    assert jit_launches(g, few, backend="drjit") != []  # unless asked
    assert jit_launches(g, _points(AUTO_MIN_POINTS)) != []
    assert jit_launches(s, xz[:10]) != []  # the spectrum: compiled at any count
    saved = dict(QJ._STATE)
    try:
        QJ._STATE["ok"] = False  # as where libLLVM < 16 is all there is
        assert backend_of("auto") == "numpy"
        with pytest.raises(QueryError, match="backend 'drjit' is not usable here"):
            query(s, xz[:3], 1.5, backend="drjit")
        c = query(s, xz, 1.5)  # auto: the numpy kernels
        np.testing.assert_allclose(c.height, a.height, atol=1e-5)
    finally:
        QJ._STATE.clear()
        QJ._STATE.update(saved)


@pytest.mark.parametrize("backend", BACKENDS)
@pytest.mark.parametrize("far", [0.0, 2.0e4])
def test_height_fields_answer_from_their_own_surface_near_and_far(far, backend):
    """Flat water and Perlin noise need no inversion: the fast path evaluates their surface at the
    points, Perlin in its own float32 with the octaves' cells split in float64, so it agrees with the
    float64 twin to float32's rounding of the noise arithmetic, 20 km from the origin too (a float32
    split there would be off by the cell fraction's ulp, ~1e-3 of a cell)."""
    from realtime.query_kernels import height_field

    xz = np.random.default_rng(5).uniform(-150, 150, (4000, 2)) + far
    sc = scene("perlin")
    s = make_strategy("perlin", sc.waves)  # float32, as an Ocean's
    fast = query(s, xz, 2.5, with_velocity=False, backend=backend)
    ref = query(s, xz, 2.5, with_velocity=False, exact=True)
    if backend == "drjit":  # the compiled kernel does the numpy path's arithmetic (equal here, bit for bit;
        # a few ulp of the amplitude where a compiler contracts a multiply-add)
        np.testing.assert_allclose(fast.height, query(s, xz, 2.5, with_velocity=False, backend="numpy").height,
                                   rtol=0, atol=4 * np.finfo(np.float32).eps * float(np.sum(np.abs(s.amplitudes))))
    amp = float(np.sum(np.abs(s.amplitudes)))
    err = np.abs(fast.height - ref.height).max()
    assert err <= 64 * np.finfo(np.float32).eps * amp, (err, amp)
    assert err > 0.0  # float32 arithmetic: not the float64 path under another name
    assert np.einsum("ij,ij->i", fast.normal, ref.normal).min() > 1 - 1e-6
    np.testing.assert_array_equal(fast.position[:, [0, 2]], xz)
    assert fast.converged.all() and fast.iterations == 0
    flat = query(make_strategy("flat", None), xz, 2.5)
    assert (flat.height == 0).all() and (flat.normal == [0.0, 1.0, 0.0]).all() and (flat.velocity == 0).all()
    assert height_field(make_strategy("gerstner", scene("gerstner").waves), xz[:, 0], xz[:, 1], 0.0) is None
