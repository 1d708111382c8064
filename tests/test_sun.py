"""The sun of a sky (realtime/sun.py): found on synthetic maps with a known sun, flagged when it is not
physical, resolved for ``sun.direction = "auto"``, and separated into the physical twin's emitter with
its power kept and the image unchanged in expectation."""

from __future__ import annotations

import math

import numpy as np
import pytest

from realtime.envmap import (
    EnvMap,
    direction_of_texel,
    env_lookup,
    radiant_power,
    texel_solid_angle,
    validate_env_keeping_negatives,
)
from realtime.scene import AUTO_FALLBACK_DIRECTION, scene_from_dict
from realtime.sun import (
    MISMATCH_DEG,
    add_sun_disk,
    angle_deg,
    choose_sun,
    clipping_energy,
    find_sun,
    separate_sun,
)

H, W = 256, 512
SUN_L = np.array([3.0e4, 2.8e4, 2.5e4])  # a 0.53 deg sun of this radiance: E = 2.0 (about the sky's)


def base_sky(h=H, w=W) -> np.ndarray:
    """A smooth sky brighter towards the zenith, bluish, and a darker ground: no sun."""
    y = direction_of_texel(h, w)[..., 1:2]
    return (np.where(y > 0, 0.25 + 0.3 * y, 0.08) * np.array([0.9, 1.0, 1.3])).astype(np.float32)


def world_on_seam(y: float, rotation: float) -> np.ndarray:
    """A world direction whose local direction lies on the map's longitude seam (u = 0: local -Z)."""
    d = np.array([0.0, y, -math.sqrt(1 - y * y)])
    return EnvMap(np.zeros((2, 2, 3), np.float32), rotation).to_world @ d


def cap(r_deg: float) -> float:
    return 2 * math.pi * (1 - math.cos(math.radians(r_deg)))


# direction (world), disk radius (deg), map rotation (deg)
CASES = [
    ((0.3, 0.5, -0.8), 0.265, 0.0),  # a real sun's size, below the texel size (0.7 deg)
    ((0.3, 0.5, -0.8), 3.0, 30.0),
    ((-0.6, 0.2, 0.4), 8.0, -75.0),  # a broad disk
    ((0.0, 1.0, 0.01), 0.5, 0.0),  # on the zenith pole row
    ((0.02, 0.9995, 0.0), 1.0, 0.0),  # across the pole
    ((0.0, -0.999, 0.01), 0.4, 10.0),  # at the nadir
    (tuple(world_on_seam(0.3, 0.0)), 0.265, 0.0),  # on the seam
    (tuple(world_on_seam(0.4, 90.0)), 2.0, 90.0),  # on the seam of a rotated map
    ((0.1, 0.05, 1.0), 0.1, 0.0),  # a tiny sun near the horizon
]


@pytest.mark.parametrize("direction, radius, rotation", CASES)
def test_sun_found_on_synthetic_maps(direction, radius, rotation):
    L = SUN_L * (0.265 / radius) ** 2
    env = EnvMap(add_sun_disk(base_sky(), direction, radius, L, rotation=rotation), rotation)
    s = find_sun(env)
    assert s.found, s.reason
    assert angle_deg(s.direction, direction) < 0.2
    np.testing.assert_allclose(s.power, L * cap(radius), rtol=0.01)
    np.testing.assert_allclose(s.colour, L / L.max(), rtol=0.01)
    if radius >= 2.0:  # resolved: the equivalent disk is the disk
        assert s.solid_angle == pytest.approx(cap(radius), rel=0.05)
        assert "unresolved" not in s.flags
    elif radius <= 0.3:
        assert "unresolved" in s.flags and s.solid_angle > cap(radius)
    assert s.separable and not {"one_channel", "ringing"} & set(s.flags)


def test_broad_clipped_blob():
    """A broad blob (raised cosine to 5 deg) clipped at a plateau, as an HDR capture that saturated:
    found, its power kept."""
    sky = base_sky()
    d = direction_of_texel(H, W)
    c = np.array([0.5, 0.6, -0.6])
    c /= np.linalg.norm(c)
    ang = np.degrees(np.arccos(np.clip(d @ c, -1, 1)))
    prof = np.where(ang < 5.0, 400.0 * np.cos(np.radians(ang) * 18.0) ** 2, 0.0)  # cos^2(pi ang / 10 deg)
    blob = np.minimum(prof, 150.0)[..., None] * np.array([1.0, 0.9, 0.7])
    env = EnvMap((sky + blob).astype(np.float32), 0.0)
    s = find_sun(env)
    assert s.found and angle_deg(s.direction, c) < 0.2
    w = texel_solid_angle(H, W)[:, None, None]
    np.testing.assert_allclose(s.power, (blob * w).sum((0, 1)), rtol=0.01)


def test_no_clear_sun_is_said_not_invented():
    overcast = base_sky()  # brightest / median about 1.5
    s = find_sun(EnvMap(overcast, 0.0))
    assert not s.found and "median" in s.reason and not s.separable
    # a bright cloud: 40x the sky over a cap of 20 deg radius is no sun
    d = direction_of_texel(H, W)
    inside = d @ np.array([0.0, 0.7071, -0.7071]) > math.cos(math.radians(20))
    cloud = np.where(inside[..., None], 40.0, 0.0)
    s = find_sun(EnvMap((overcast + cloud).astype(np.float32), 0.0))
    assert not s.found and "cloud" in s.reason
    assert not find_sun(EnvMap(np.zeros((8, 16, 3), np.float32), 0.0)).found  # black


def test_one_channel_sun_is_flagged_and_not_separated():
    L = SUN_L * np.array([1.0, 0.0, 0.0])
    env = EnvMap(add_sun_disk(base_sky(), (0.3, 0.5, -0.8), 1.0, L), 0.0)
    s = find_sun(env)
    assert s.found and "one_channel" in s.flags and not s.separable
    assert any("one channel" in n for n in s.notes)
    with pytest.raises(ValueError, match="no separable sun"):
        separate_sun(env, s)


def test_ringing_sun_is_flagged_with_the_clipping_energy():
    """Negative lobes around the sun (a resampling filter's ringing): flagged, and what clipping them
    to 0 adds is the analytic sum of the clipped values times their solid angles."""
    direction = np.array([0.3, 0.5, -0.8]) / np.linalg.norm([0.3, 0.5, -0.8])
    raw = add_sun_disk(base_sky(), direction, 0.265, SUN_L).astype(np.float64)
    d = direction_of_texel(H, W)
    ang = np.degrees(np.arccos(np.clip(d @ direction, -1, 1)))
    ring = (ang > 1.2) & (ang < 2.2)
    raw[ring] -= np.array([40.0, 35.0, 30.0])  # negative lobe
    data, notes, neg = validate_env_keeping_negatives(raw, "ringing.exr")
    env = EnvMap(data, 0.0, "ringing.exr", notes, neg)
    s = find_sun(env)
    assert s.found and "ringing" in s.flags
    w = texel_solid_angle(H, W)[:, None]
    added = np.array([(np.maximum(-raw[..., c], 0) * w).sum() for c in range(3)])
    expect = 100 * added / radiant_power(data)
    np.testing.assert_allclose(clipping_energy(env), expect, rtol=1e-6)
    assert (expect > 1).all()  # a real share, so the check above is not 0 == 0
    assert any("rings" in n for n in s.notes)
    note = next(n for n in env.notes if "negative channel values" in n)  # the loader's note says how much
    assert f"{expect[0]:.3g}%, {expect[1]:.3g}%, {expect[2]:.3g}%" in note
    # the same sun without the lobes is not flagged
    assert "ringing" not in find_sun(EnvMap(add_sun_disk(base_sky(), direction, 0.265, SUN_L), 0.0)).flags


def test_shipped_sky_sun_and_the_scenes_direction(repo_root):
    from realtime.envmap import load_env

    env = load_env(repo_root / "scenes/env/sky.exr", quiet=True)
    s = find_sun(env)
    assert s.found and {"ringing", "unresolved"} <= set(s.flags)
    # the hand-set direction of the shipped scenes is the peak texel: within 1 deg of the sun's mean
    sc = scene_from_dict({"sun": {"direction": [-0.3726, 0.7473, 0.5503]}})
    ch = choose_sun(sc.sun, env, AUTO_FALLBACK_DIRECTION)
    assert ch.mismatch is None and 0.1 < ch.off_deg < MISMATCH_DEG


def test_auto_direction_fallback_and_mismatch_warning():
    direction = np.array([0.3, 0.5, -0.8]) / np.linalg.norm([0.3, 0.5, -0.8])
    env = EnvMap(add_sun_disk(base_sky(), direction, 1.0, SUN_L / 4), 0.0, "synthetic.exr")
    auto = scene_from_dict({})
    assert auto.sun.direction == "auto"
    ch = choose_sun(auto.sun, env, AUTO_FALLBACK_DIRECTION)
    assert ch.auto and angle_deg(ch.direction, direction) < 0.2 and ch.mismatch is None
    # no sun in the sky: the default direction, with a note
    ch = choose_sun(auto.sun, EnvMap(base_sky(), 0.0, "overcast.exr"), AUTO_FALLBACK_DIRECTION)
    np.testing.assert_allclose(ch.direction, np.array(AUTO_FALLBACK_DIRECTION) / np.linalg.norm(
        AUTO_FALLBACK_DIRECTION))
    assert any("no clear sun in overcast.exr" in n for n in ch.notes)
    # hand-set: 0.5 deg off is fine, 2 deg off is warned about
    axis = np.cross(direction, [0.0, 1.0, 0.0])
    axis /= np.linalg.norm(axis)
    for off, warned in ((0.5, False), (2.0, True)):
        a = math.radians(off)
        d = direction * math.cos(a) + np.cross(axis, direction) * math.sin(a)
        ch = choose_sun(scene_from_dict({"sun": {"direction": list(d)}}).sun, env, AUTO_FALLBACK_DIRECTION)
        assert ch.off_deg == pytest.approx(off, abs=0.2)
        assert (ch.mismatch is not None) == warned
        if warned:
            assert "synthetic.exr" in ch.mismatch and ch.mismatch in ch.notes
    # a scene that adds its own sun (sun.radiance > 0) is not checked against the map
    sc = scene_from_dict({"sun": {"direction": [0.0, 0.35, -1.0], "radiance": 10.0}})
    assert choose_sun(sc.sun, env, AUTO_FALLBACK_DIRECTION).mismatch is None


def test_frame_uses_the_found_sun_and_notes_the_mismatch():
    from realtime.ocean import Ocean

    direction = np.array([-0.3, 0.6, -0.75]) / np.linalg.norm([-0.3, 0.6, -0.75])
    env = EnvMap(add_sun_disk(base_sky(), direction, 1.0, SUN_L / 4), 0.0, "synthetic.exr")
    sc = scene_from_dict({"waves": {"strategy": "flat"}, "mesh": {"resolution": 8}})
    fr = Ocean(sc, size=(32, 18), environment=env).step(0.0)
    assert angle_deg(fr.sun_direction, direction) < 0.2
    hand = sc.with_values(sun__direction=[0.0, 0.35, -1.0])
    off = Ocean(hand, size=(32, 18), environment=env).step(0.0)
    np.testing.assert_allclose(off.sun_direction, np.array([0.0, 0.35, -1.0]) / math.hypot(0.35, 1.0))
    assert off.sun_choice.mismatch is not None and off.sun_choice.mismatch in off.notes


def test_separation_conserves_the_radiant_power():
    """map minus sun + emitter = the original map, within 0.1 %, with the emitter as the physical twin
    builds it (a far sphere that hides the sky behind it, radiance = sun + that sky)."""
    from ocean_ref.twin.physical import cap_solid_angle, sun_sphere_radius

    for direction, radius, rotation in CASES[:3] + CASES[6:7]:
        env = EnvMap(add_sun_disk(base_sky(), direction, radius, SUN_L * (0.265 / radius) ** 2,
                                  rotation=rotation), rotation)
        sep, em = separate_sun(env)
        total = radiant_power(env.data)
        np.testing.assert_allclose(radiant_power(sep) + em.power, total, rtol=1e-6)
        # the twin's sphere: the sky it hides, integrated over its cap, and its own power
        half = math.acos(1 - em.solid_angle / (2 * math.pi))
        r = sun_sphere_radius(half)
        om = cap_solid_angle(r)
        assert om == pytest.approx(em.solid_angle, rel=0.02)
        d = em.direction / np.linalg.norm(em.direction)
        hidden_L = env_lookup(sep, d, env.to_world)
        L_sphere = em.power / om + hidden_L
        # the hidden sky by quadrature over the cap (uniform in solid angle)
        k = np.arange(4000) + 0.5
        ct = 1 - (1 - math.cos(half)) * k / 4000
        ph = k * math.pi * (3 - math.sqrt(5))
        st = np.sqrt(1 - ct ** 2)
        a = np.cross(d, [1.0, 0, 0] if abs(d[0]) < 0.9 else [0, 1.0, 0])
        a /= np.linalg.norm(a)
        b = np.cross(d, a)
        dirs = (st * np.cos(ph))[:, None] * a + (st * np.sin(ph))[:, None] * b + ct[:, None] * d
        hidden = env_lookup(sep, dirs, env.to_world).mean(0) * om
        scene_power = radiant_power(sep) - hidden + L_sphere * om
        np.testing.assert_allclose(scene_power, total, rtol=1e-3)


def test_cone_radius_matches_float32_cone():
    """The sphere radius makes Mitsuba's float32 cos(alpha) the geometric one (module docs of physical)."""
    from ocean_ref.twin.physical import SUN_DISTANCE, sun_sphere_radius

    for deg in (0.265, 0.3, 1.0, 4.0):
        a = math.radians(deg)
        r = sun_sphere_radius(a)
        assert r == pytest.approx(SUN_DISTANCE * math.sin(a), rel=2e-3)
        x = np.float32(r) * (np.float32(1) / np.float32(SUN_DISTANCE))
        c32 = float(np.sqrt(np.float32(1) - x * x))
        exact = math.sqrt(1 - (r / SUN_DISTANCE) ** 2)
        assert abs(c32 - exact) < 1.1e-4 * (1 - exact)
        # without the nudge a real sun's cone is off by far more (the reason for it)
        x0 = np.float32(SUN_DISTANCE * math.sin(a)) * (np.float32(1) / np.float32(SUN_DISTANCE))
        if deg == 0.265:
            assert abs(float(np.sqrt(np.float32(1) - x0 * x0)) - math.cos(a)) > 1e-3 * (1 - math.cos(a))


# ----------------------------------------------------------------------------------------------------
# the separated scene renders the original map's image in expectation
SEP_H, SEP_W = 512, 1024  # texels of 0.35 deg: the map resolves the 3 deg disk
SUN_DIR = np.array([0.0, 0.25, -1.0]) / np.linalg.norm([0.0, 0.25, -1.0])


@pytest.fixture(scope="module")
def sun_sky():
    sky = base_sky(SEP_H, SEP_W)
    return EnvMap(add_sun_disk(sky, SUN_DIR, 3.0, np.array([200.0, 180.0, 150.0])), 0.0, "synthetic")


def _flat_scene(specular: str, separate: bool, target):
    return scene_from_dict({
        "camera": {"eye": [0.0, 3.0, 0.0], "target": target, "fov": 45.0, "resolution": [48, 27]},
        "shading": {"fresnel": "exact", "foam": "off", "fog": "off", "specular": specular, "shininess": 50.0},
        "reference": {"seed": 11, "max_depth": 6, "separate_sun": separate}}, source="sun-test")


def _render(sky, specular, separate, target, seed, emitter_scale=1.0):
    from ocean_ref.twin import render_reference
    from ocean_ref.twin.flat import flat_sea_frame

    fr = flat_sea_frame(_flat_scene(specular, separate, target), environment=sky)
    if emitter_scale != 1.0:
        import ocean_ref.twin.physical as ph

        orig = ph.separated_sky

        def scaled(frame):
            data, em = orig(frame)
            return data, type(em)(em.direction, em.solid_angle, em.radiance * emitter_scale,
                                  em.power * emitter_scale)

        ph.separated_sky, restore = scaled, orig
        try:
            return render_reference(fr, "physical", spp=64, seed=seed, progress=False)
        finally:
            ph.separated_sky = restore
    return render_reference(fr, "physical", spp=64, seed=seed, progress=False)


def _same(a, b):
    """Welch t-test per pixel (the twin's regression bounds); pixels wholly inside the disk have no
    noise in either render, so they get a relative floor of 1e-4 (the equivalent disk's radiance meets
    the map's plateau to 6e-5)."""
    from ocean_ref.twin.stats import welch_t_test

    rel = (1e-4 * np.asarray(a.rgb, np.float64)) ** 2
    return welch_t_test(a.rgb, a.variance + rel, a.dof, b.rgb, b.variance, b.dof, level=0.01,
                        variance_floor=1e-4 / 64)


def _mean_z(a, b) -> np.ndarray:
    """z of the difference of the image means per channel (pixels independent, variances of the means
    from the passes): a bias spread thinly over many pixels shows here before any one pixel's test."""
    n = a.rgb.shape[0] * a.rgb.shape[1]
    d = (a.rgb.astype(np.float64) - b.rgb).reshape(n, 3).mean(0)
    v = (a.variance.astype(np.float64) + b.variance).reshape(n, 3).sum(0) / n ** 2
    return d / np.sqrt(v)


@pytest.mark.mitsuba
@pytest.mark.parametrize("specular, target", [
    ("off", [0.0, -0.5, -12.0]),  # a flat mirror: the sun's reflection, sun above the view
    ("phong", [0.0, -0.5, -12.0]),  # the Beckmann glint: next-event estimation reaches the disk
    ("off", [0.0, 6.0, -12.0]),  # the sky with the whole sun disk in view, and its reflection
])
def test_separated_scene_renders_the_same_image(sun_sky, specular, target):
    orig = _render(sun_sky, specular, False, target, seed=0)
    sep = _render(sun_sky, specular, True, target, seed=1000)
    # the sun, seen directly or in the water, is in the picture
    part = orig.layers["mask"] > (0.5 if target[1] < 0 else -1.0)
    assert orig.rgb[part].max() > 10 * np.median(orig.rgb[part])
    r = _same(orig, sep)
    assert r.passed and r.mean_t2 <= 1.3 * r.expected_t2, r
    assert np.all(np.abs(_mean_z(orig, sep)) < 4.0), _mean_z(orig, sep)


@pytest.mark.mitsuba
def test_separated_scene_test_detects_a_wrong_emitter(sun_sky):
    """Not vacuous: the image-mean test catches an emitter 30 % too bright (a glint that is 30 % too
    bright spreads over too many noisy pixels for the per-pixel test at this spp)."""
    target = [0.0, -0.5, -12.0]
    orig = _render(sun_sky, "phong", False, target, seed=0)
    bad = _render(sun_sky, "phong", True, target, seed=1000, emitter_scale=1.3)
    assert np.all(np.abs(_mean_z(orig, bad)) > 4.0), _mean_z(orig, bad)


# ----------------------------------------------------------------------------------------------------
def _cli(*args):
    from typer.testing import CliRunner

    from ocean_ref.cli import app

    return CliRunner().invoke(app, [str(a) for a in args])


@pytest.mark.mitsuba
def test_cli_warns_about_a_far_hand_set_sun_and_strict_refuses_it(repo_root, tmp_path):
    """The shipped sky's sun is at [-0.377, 0.744, 0.552]; a scene whose sun points elsewhere gets the
    note on stderr (render, matched mode: cheap), and with --strict exit 2 and one line, for render,
    capture and compare alike (refused before any rendering)."""
    scene = tmp_path / "far_sun.toml"
    sky = repo_root / "scenes/env/sky.exr"
    scene.write_text(f'[sun]\ndirection = [0.0, 0.35, -1.0]\n[environment]\nfile = "{sky}"\n')
    r = _cli("render", scene, "--out", tmp_path / "r.exr", "--mode", "matched", "--size", "32x18", "--quiet")
    assert r.exit_code == 0, r.stderr
    assert "note: sun.direction [0, 0.33, -0.944] is 106 deg off the sun of" in r.stderr
    assert "the clipping adds 12.3%, 12%, 9.82% of the map's radiant power" in r.stderr
    for cmd in (["render", scene, "--out", tmp_path / "s.exr"],
                ["capture", scene, "--out", tmp_path / "c.exr"], ["compare", scene]):
        r = _cli(*cmd, "--strict")
        assert r.exit_code == 2, (cmd, r.stderr)
        lines = r.stderr.strip().splitlines()
        assert len(lines) == 1 and "106 deg off the sun" in lines[0] and "(--strict)" in lines[0]
        assert not (tmp_path / "s.exr").exists() and not (tmp_path / "c.exr").exists()
    # the shipped scene's hand-set sun is within 1 deg: --strict passes it (matched render, cheap)
    r = _cli("render", repo_root / "scenes/gerstner.toml", "--out", tmp_path / "g.exr", "--mode", "matched",
             "--size", "32x18", "--quiet", "--strict")
    assert r.exit_code == 0 and "deg off the sun" not in r.stderr, r.stderr
