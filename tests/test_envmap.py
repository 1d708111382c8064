"""Environment maps: validation of HDR pixels, and the numpy lookup against Mitsuba's envmap."""

from __future__ import annotations

import subprocess
import sys

import numpy as np
import pytest

from realtime.envmap import constant_env, direction_of_texel, env_lookup, load_env, smooth_env, validate_env
from realtime.errors import EnvMapError
from realtime.exr import write_exr


def test_texel_centres_return_their_own_value():
    # Mitsuba placement: column j at u=(j+.5)/W, row i at v=i/(H-1); a lookup at a texel's direction
    # returns exactly that texel (bilinear weights 1, 0).
    rng = np.random.default_rng(3)
    env = rng.random((16, 32, 3)).astype(np.float32)
    d = direction_of_texel(16, 32)[1:-1]  # skip the pole rows (all columns meet there)
    np.testing.assert_allclose(env_lookup(env, d), env[1:-1], atol=1e-9)


def test_axes_of_the_mapping():
    env = smooth_env((512, 256))  # texel = 0.5 + 0.5 d
    for d in ([0, 0, 1], [1, 0, 0], [0, 1, 0], [-1, 0, 0], [0, -1, 0]):
        got = env.lookup(np.array(d, float))
        np.testing.assert_allclose(got, 0.5 + 0.5 * np.array(d), atol=0.01)


def test_rotation_turns_the_sky_about_y():
    env = smooth_env((512, 256))
    rot = type(env)(env.data, 90.0)
    # rotating the sky by +90 deg about +Y brings its +Z texel to world +X
    np.testing.assert_allclose(rot.lookup(np.array([1.0, 0, 0])), [0.5, 0.5, 1.0], atol=0.01)


def test_validate_rejects_nan_and_inf():
    a = np.ones((4, 8, 3), np.float32)
    a[2, 3, 1] = np.nan
    with pytest.raises(EnvMapError, match="NaN or infinite.*row 2, column 3"):
        validate_env(a, "sky.exr")
    a[2, 3, 1] = np.inf
    with pytest.raises(EnvMapError, match="sky.exr"):
        validate_env(a, "sky.exr")


def test_validate_clips_negative_and_huge_with_notes():
    a = np.ones((4, 8, 3), np.float32)
    a[0, 0] = -5.0
    a[1, 1, 2] = 1e8
    out, notes = validate_env(a, "x", clamp=1000.0)
    assert out.min() == 0.0 and out.max() == 1000.0
    assert any("3 negative channel values (min -5) clipped to 0" in n for n in notes)
    assert any("1 channel values above 1000" in n for n in notes)


def test_validate_shapes():
    with pytest.raises(EnvMapError, match=r"expected an \(H, W, 3\)"):
        validate_env(np.ones((4, 8, 5)), "x")
    with pytest.raises(EnvMapError, match="too small"):
        validate_env(np.ones((1, 8, 3)), "x")
    grey, _ = validate_env(np.full((4, 8), 2.0), "x")
    assert grey.shape == (4, 8, 3) and np.all(grey == 2.0)


def test_shipped_sky_loads_with_its_negative_pixels_clipped(repo_root):
    with pytest.warns(UserWarning, match="33 negative channel values"):
        env = load_env(repo_root / "scenes/env/sky.exr")
    assert env.data.shape == (256, 512, 3) and env.data.dtype == np.float32
    assert env.data.min() == 0.0 and np.isfinite(env.data).all()
    assert env.data.max() > 2e4  # the sun is in the map


def test_load_env_errors(tmp_path):
    with pytest.raises(Exception, match="no such file"):
        load_env(tmp_path / "missing.exr")
    bad = tmp_path / "bad.exr"
    bad.write_bytes(b"not an exr")
    with pytest.raises(Exception, match="not a readable EXR"):
        load_env(bad)
    nan = tmp_path / "nan.exr"
    a = np.ones((8, 16, 3), np.float32)
    a[3, 4] = np.nan
    write_exr(nan, {"RGB": a})
    with pytest.raises(EnvMapError, match="NaN"):
        load_env(nan)


def test_constant_env():
    env = constant_env((0.2, 0.4, 0.6))
    d = np.random.default_rng(0).normal(size=(100, 3))
    np.testing.assert_allclose(env.lookup(d), np.tile([0.2, 0.4, 0.6], (100, 1)), atol=1e-7)


MITSUBA_CHECK = r"""
import sys, numpy as np
sys.path.insert(0, sys.argv[1])
from ocean_ref.variant import choose_variant
variant, _ = choose_variant('auto')
import mitsuba as mi, drjit as dr
mi.set_variant(variant)
from realtime.envmap import EnvMap, env_lookup
rng = np.random.default_rng(7)
env = (rng.random((64, 128, 3)) * 2).astype(np.float32)      # white noise: the worst case for filtering
worst = 0.0
for rot in (0.0, 90.0, -30.0):
    e = EnvMap(env, rot)
    em = mi.load_dict({'type': 'envmap', 'bitmap': mi.Bitmap(env),
                       'to_world': mi.ScalarTransform4f().rotate([0, 1, 0], rot)})
    d = rng.normal(size=(4000, 3)); d /= np.linalg.norm(d, axis=1, keepdims=True)
    if variant.startswith('scalar'):
        got = []
        for v in d:
            si = dr.zeros(mi.SurfaceInteraction3f); si.wi = mi.Vector3f(*(-v))
            got.append(np.array(em.eval(si)))
        got = np.array(got)
    else:
        si = dr.zeros(mi.SurfaceInteraction3f, len(d)); si.wi = mi.Vector3f(-d.T)
        got = np.array(em.eval(si)).T
    worst = max(worst, float(np.abs(got - e.lookup(d)).max()))
print(worst)
"""


@pytest.mark.mitsuba
def test_numpy_lookup_equals_mitsuba_envmap(repo_root):
    r = subprocess.run([sys.executable, "-c", MITSUBA_CHECK, str(repo_root)], capture_output=True, text=True,
                       timeout=300)
    assert r.returncode == 0, r.stderr[-2000:]
    # float32 in Mitsuba (direction -> u, v and the bilinear weights) on a white-noise map in [0, 2]:
    # ~1e-7 relative texel position x 2 per texel; measured 4.6e-5
    assert float(r.stdout.strip().splitlines()[-1]) < 1e-4
