"""Height queries (realtime/query.py): consistent with the rendered mesh, velocities, reported failures."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from realtime.ocean import Ocean
from realtime.query import QueryError, query
from realtime.scene import STRATEGIES, scene_from_dict
from realtime.waves import make_strategy

SCENES = Path(__file__).resolve().parents[1] / "scenes"
CHOPPY = {"fft_size": 64, "choppiness": 1.0, "wind_speed": 14.0, "tile_sizes": [300.0, 48.0, 8.0]}


def scene(name: str, **waves):
    extra = CHOPPY if name == "spectrum" else {}
    return scene_from_dict({"waves": {"strategy": name, "amplitude": 0.8, **extra, **waves},
                            "mesh": {"resolution": 64}, "projector": {"far": 100.0}}, base_dir=SCENES)


@pytest.mark.parametrize("name", STRATEGIES)
def test_query_equals_the_mesh_at_its_vertices(name):
    """The Frame holds float32 geometry, so the query runs on the Ocean's own (float32) strategy."""
    sc = scene(name)
    oc = Ocean(sc, size=(96, 54))
    t = 3.25
    fr = oc.step(t)
    xz = np.asarray(fr.positions, np.float64)[:, [0, 2]]
    q = query(oc.strategy, xz, t)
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


def test_non_convergence_is_reported_never_silent():
    sc = scene("spectrum")
    s = make_strategy("spectrum", sc.waves, dtype=np.float64)
    xz = np.random.default_rng(0).uniform(-100, 100, (500, 2))
    with pytest.raises(QueryError, match=r"did not converge at \d+ of 500 points within 1 iterations"):
        query(s, xz, 1.0, max_iter=1)
    q = query(s, xz, 1.0, max_iter=1, strict=False)
    assert not q.converged.all() and (q.residual[~q.converged] > q.tol[~q.converged]).all()


def test_bad_points_are_refused():
    s = make_strategy("flat", None)
    with pytest.raises(QueryError, match=r"\(N, 2\)"):
        query(s, np.zeros((3, 3)), 0.0)
    with pytest.raises(QueryError, match="finite"):
        query(s, [[0.0, np.nan]], 0.0)
    q = query(s, [1.0, 2.0], 0.0)
    assert q.height.shape == (1,) and q.height[0] == 0.0 and q.normal[0, 1] == 1.0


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
