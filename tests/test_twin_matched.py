"""The Mitsuba twin's matched mode: Fresnel, a flat sea's known answer, variants, updates, GL cross-check."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from ocean_ref.twin import Twin, render_reference
from ocean_ref.twin.flat import flat_sea_frame, swell_frame
from ocean_ref.twin.shading import sample_bilinear_repeat, uses_bump_map, uses_cascade_maps
from realtime.envmap import smooth_env
from realtime.scene import SCHEMA, scene_from_dict
from realtime.shading_terms import fresnel, fresnel_exact

pytestmark = pytest.mark.mitsuba
ROOT = Path(__file__).resolve().parents[1]
SCENES = sorted(p.stem for p in (ROOT / "scenes").glob("*.toml"))
DEEP = np.array(SCHEMA["water"]["deep_colour"].default)  # the scenes here keep the default


def textbook_fresnel(theta_i: np.ndarray, n: float) -> np.ndarray:
    """Fresnel's sin/tan form (docs/design.md §3): r = [(sin(ti-tt)/sin(ti+tt))^2 + (tan(ti-tt)/tan(ti+tt))^2]
    / 2."""
    tt = np.arcsin(np.sin(theta_i) / n)
    with np.errstate(invalid="ignore", divide="ignore"):
        r = 0.5 * ((np.sin(theta_i - tt) / np.sin(theta_i + tt)) ** 2
                   + (np.tan(theta_i - tt) / np.tan(theta_i + tt)) ** 2)
    return np.where(theta_i == 0.0, ((n - 1) / (n + 1)) ** 2, r)  # normal incidence: the 0/0 limit


def flat_scene(**shading):
    sh = {"fresnel": "exact", "foam": "off", "fog": "off", "specular": "off", **shading}
    return scene_from_dict({"camera": {"eye": [0.0, 3.0, 0.0], "target": [0.0, 0.0, -6.0], "fov": 45.0,
                                       "resolution": [80, 45]},
                            "shading": sh, "reference": {"seed": 3}}, source="flat")


def expected_flat(frame, env_lookup) -> np.ndarray:
    """F(theta) L(reflect(d)) + (1 - F) C per pixel centre, from the camera's rays alone."""
    d = frame.camera.pixel_rays()
    theta = np.arccos(np.clip(-d[..., 1], 0, 1))
    F = textbook_fresnel(theta, 1.333)[..., None]
    R = d * np.array([1.0, -1.0, 1.0])
    return F * env_lookup(R) + (1 - F) * DEEP


def test_fresnel_matches_textbook_formula_0_to_89_degrees():
    import mitsuba as mi

    from ocean_ref.variant import set_variant

    set_variant("auto")
    theta = np.radians(np.arange(0, 90))
    ref = textbook_fresnel(theta, 1.333)
    assert ref[0] == pytest.approx(0.02037, abs=1e-5) and ref[-1] > 0.89  # the formula itself
    np.testing.assert_allclose(fresnel_exact(np.cos(theta), 1.333), ref, rtol=0, atol=1e-12)
    np.testing.assert_allclose(fresnel(np.cos(theta), "exact", p=5.0, eta=1.333), ref, atol=1e-12)
    F_mi = np.array(mi.fresnel(mi.Float(np.cos(theta).astype(np.float32)), 1.333)[0])
    np.testing.assert_allclose(F_mi, ref, rtol=0, atol=2e-6)  # float32


def test_fresnel_approximations():
    c = np.linspace(0, 1, 11)
    np.testing.assert_allclose(fresnel(c, "power", p=5.0, eta=1.333), (1 - c) ** 5)
    assert fresnel(c, "power", p=0.0)[-1] == 1.0  # p = 0: F = 1 even at normal incidence (0^0)
    f0 = (0.333 / 2.333) ** 2
    np.testing.assert_allclose(fresnel(c, "schlick", p=5.0, eta=1.333), f0 + (1 - f0) * (1 - c) ** 5)
    assert fresnel(np.array([1.0]), "schlick", eta=1.333)[0] == pytest.approx(fresnel_exact(1.0, 1.333))


def test_bilinear_repeat_texel_centres_and_wrap():
    tex = np.arange(12, dtype=np.float64).reshape(3, 4)
    centres = np.array([[(j + 0.5) / 4, (i + 0.5) / 3] for i in range(3) for j in range(4)])
    np.testing.assert_allclose(sample_bilinear_repeat(tex, centres), tex.ravel())
    # half-way between the last and first column (wrap): the mean of the two
    assert sample_bilinear_repeat(tex, np.array([[1.0, 0.5 / 3]]))[0] == pytest.approx((3 + 0) / 2)


@pytest.mark.parametrize("variant", ["llvm_ad_rgb", "scalar_rgb"])
def test_flat_sea_constant_sky_known_answer(variant):
    L = np.array([0.9, 1.0, 1.2])
    from realtime.envmap import constant_env

    fr = flat_sea_frame(flat_scene(), environment=constant_env(L))
    ref = render_reference(fr, "matched", variant=variant, progress=False)
    exp = expected_flat(fr, lambda R: np.broadcast_to(L, R.shape))
    assert ref.layers["mask"].all()  # the horizon is out of view: every pixel is water
    assert np.abs(ref.rgb - exp).max() <= 1e-5
    assert np.abs(ref.layers["fresnel"] - textbook_fresnel(
        np.arccos(-fr.camera.pixel_rays()[..., 1]), 1.333)).max() <= 1e-6
    assert (ref.variance == 0).all() and ref.variant == variant


def test_flat_sea_smooth_sky_reflects_the_mirrored_ray():
    env = smooth_env()
    fr = flat_sea_frame(flat_scene(), environment=env)
    ref = render_reference(fr, "matched", progress=False)
    assert np.abs(ref.rgb - expected_flat(fr, env.lookup)).max() <= 1e-5
    # P and distance: the ray's hit on y = 0
    d = fr.camera.pixel_rays()
    t = 3.0 / -d[..., 1]
    np.testing.assert_allclose(ref.layers["distance"], t, rtol=1e-5)
    np.testing.assert_allclose(ref.layers["P"], np.array([0, 3.0, 0]) + t[..., None] * d, atol=1e-3)


def wavy_frame(scene, t: float = 0.0):
    """A displaced 41x41 grid (sine swell) with analytic normals (foam and fog active with the scene)."""
    return swell_frame(scene, t)


def all_terms_scene():
    return flat_scene(foam="heuristic", fog="exp2", fog_density=0.01, specular="phong", fresnel="schlick")


def test_scalar_variant_matches_llvm_exactly_in_matched_mode():
    fr = wavy_frame(all_terms_scene())
    a = render_reference(fr, "matched", variant="llvm_ad_rgb", progress=False)
    b = render_reference(fr, "matched", variant="scalar_rgb", progress=False)
    assert 0.2 < a.layers["mask"].mean() < 1.0  # horizon and water both in view
    np.testing.assert_array_equal(a.layers["mask"], b.layers["mask"])
    for k in ("RGB", "P", "N", "foam", "fog", "fresnel"):
        assert np.abs(a.layers[k] - b.layers[k]).max() <= 1e-6, k


def test_matched_is_deterministic_and_updates_in_place():
    sc = all_terms_scene()
    twin = Twin("auto")
    first = twin.render(wavy_frame(sc, 0.0), "matched", progress=False)
    moved = twin.render(wavy_frame(sc, 1.0), "matched", progress=False)
    assert moved.metadata["scene_updated_in_place"] is True
    fresh = render_reference(wavy_frame(sc, 1.0), "matched", progress=False)
    np.testing.assert_array_equal(moved.rgb, fresh.rgb)
    assert np.abs(moved.rgb - first.rgb).max() > 1e-2  # the waves did move
    again = render_reference(wavy_frame(sc, 0.0), "matched", progress=False)
    np.testing.assert_array_equal(again.rgb, first.rgb)


def _silhouette_band(mask: np.ndarray) -> np.ndarray:
    """Pixels within one pixel of a water/sky boundary."""
    m = mask.astype(bool)
    band = np.zeros_like(m)
    for dy in (-1, 0, 1):
        for dx in (-1, 0, 1):
            band |= np.roll(np.roll(m, dy, 0), dx, 1) != m
    return band


@pytest.mark.gl
@pytest.mark.parametrize("name", SCENES)
def test_matched_agrees_with_realtime_exact_mode(name):
    from realtime.capture import capture
    from realtime.ocean import build_frame
    from realtime.scene import load_scene

    sc = load_scene(ROOT / "scenes" / f"{name}.toml", ['shading.fresnel="exact"'])
    fr = build_frame(sc, size=(160, 90))

    gl = capture(fr)
    ref = render_reference(fr, "matched", progress=False)
    m_gl, m_mi = gl.layers["mask"] > 0.5, ref.layers["mask"] > 0.5
    disagree = m_gl != m_mi
    assert not (disagree & ~_silhouette_band(m_mi)).any(), "water coverage differs away from silhouettes"
    d = np.abs(gl.rgb.astype(np.float64) - ref.rgb)
    assert d.mean() <= 1e-3
    both = m_gl & m_mi
    # beyond the mean: 99 % of the water pixels agree to 1e-4 (the rest are internal wave silhouettes and
    # the steep Phong glint, where a last-bit difference in the hit moves the value). With the
    # GerstnerPerlin normal map 1e-3: float32 texture coordinates (GL) against float64 (here) tilt the bump
    # normal by ~1e-4, and pixels reflecting the sun of the map (2e4) amplify that; measured p99 3.9e-4.
    # The spectrum's texture path is the same regime (normals per pixel from float32 rest points in GL,
    # float64 here; beyond ~300 m a pixel spans many texels of the smallest cascade): measured p99
    # 6.8e-4 (fft_8ms, its Phong glint on per-pixel normals) and 1.2e-4 (fft_storm).
    p99 = np.percentile(d.max(-1)[both], 99)
    assert p99 <= (1e-3 if uses_bump_map(fr) or uses_cascade_maps(fr) else 1e-4), p99
