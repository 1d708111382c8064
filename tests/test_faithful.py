"""OceanApp's own behaviour (issue 14, issue 11 item 4): wind-driven waves, breaking instead of a cap,
run-time changes through the life cycle, closed-form time, the thesis preset, the unclamped Fresnel
term and the viewer's sun / mesh / wave-count keys."""

from __future__ import annotations

import math

import numpy as np
import pytest

from realtime.errors import SceneError
from realtime.ocean import Ocean, build_frame
from realtime.scene import load_scene, scene_from_dict
from realtime.shading_terms import FOAM, fresnel_power
from realtime.waves import make_strategy
from realtime.waves.lifecycle import FOLD, fold_measure
from realtime.waves.wind import pm_hs_u10, wind_amplitude

DT = 1 / 60
WIND_DRIVEN = ("sines", "gerstner", "gerstner_perlin")


def waves(**kw):
    return scene_from_dict({"waves": kw}).waves


def grid(n=200, extent=2000.0):
    x = np.linspace(-extent / 2, extent / 2, n)
    X, Z = np.meshgrid(x, x)
    return X.ravel(), Z.ravel()


def started(name, w, t=0.0):
    s = make_strategy(name, w, dtype=np.float64)
    s.advance(t, DT)
    return s


# --------------------------------------------------------------------------- 1. wind
def test_wind_amplitude_carries_the_pierson_moskowitz_hs():
    # Stewart (2008) eq. 16.33: Hs = 0.21 U19.5^2 / g with U19.5 = 1.026 U10 (alpha 8.1e-3, beta 0.74)
    for u in (1.0, 8.0, 20.0):
        assert pm_hs_u10(u) == pytest.approx(0.2092 * (1.026 * u) ** 2 / 9.81, rel=1e-3)
        w = waves(sea_state="wind", wind_speed=u, wave_count=5)
        life = started("sines", w).life
        # no amplitude spread: m0 = sum a^2 / 2 = (Hs / 4)^2 exactly
        assert 4 * math.sqrt(np.sum(life.target ** 2) / 2) == pytest.approx(pm_hs_u10(u), rel=1e-12)
    # with a spread the expectation holds: E[a^2] = a0^2 (1 + s^2 / 3)
    a0 = wind_amplitude(8.0, 4, 0.6)
    r = np.random.default_rng(0).random(200_000)
    a = a0 * (1 + 0.6 * (2 * r - 1))
    assert 4 * math.sqrt(4 * np.mean(a ** 2) / 2) == pytest.approx(pm_hs_u10(8.0), rel=5e-3)


@pytest.mark.parametrize("name", WIND_DRIVEN)
def test_wind_1_vs_20_changes_the_waves_as_documented(name):
    # sea_state = wind: the amplitudes scale with Hs ~ U^2, everything else (same seed) stays: the
    # surface's height variance over a large grid is the PM m0 of each wind, 400 times apart in height
    x0, z0 = grid()
    hs = {}
    for u in (1.0, 20.0):
        w = waves(sea_state="wind", wind_speed=u, wave_count=3, wavelength=40.0, lifetime=1e5)
        y = started(name, w, t=3.0).surface(x0, z0, 3.0).positions[:, 1]
        hs[u] = 4 * float(np.std(y))
        # the sampled sea has the Hs of its wind (3 waves over 50 wavelengths: to a few per cent)
        assert hs[u] == pytest.approx(pm_hs_u10(u), rel=0.05), (name, u)
    assert hs[20.0] / hs[1.0] == pytest.approx(400.0, rel=0.05)
    # the default sea_state = scene keeps the documented behaviour: the wind sets the heading only
    ys = [started(name, waves(wind_speed=u, wave_count=3)).surface(x0[:500], z0[:500], 3.0).positions
          for u in (1.0, 20.0)]
    np.testing.assert_array_equal(ys[0], ys[1])


def test_wave_speed_scales_the_time_term():
    a = started("gerstner", waves(wave_count=4)).wave_set()
    b = started("gerstner", waves(wave_count=4, wave_speed=2.5)).wave_set()
    np.testing.assert_allclose(b.omega, 2.5 * a.omega, rtol=1e-15)
    np.testing.assert_array_equal(a.k, b.k)


def test_perlin_is_not_wind_driven():
    # noise has no direction (thesis ch. 7.1): PerlinNoise reads neither wind key
    x0, z0 = grid(30, 100.0)
    ys = [started("perlin", waves(sea_state="wind", wind_speed=u)).surface(x0, z0, 2.0).positions
          for u in (1.0, 20.0)]
    np.testing.assert_array_equal(ys[0], ys[1])


# --------------------------------------------------------------------------- 2. breaking
def test_fold_measure_is_the_largest_eigenvalue():
    rng = np.random.default_rng(3)
    ka = rng.random(6)
    h = rng.random(6) * 2 * math.pi
    D = np.stack([np.cos(h), np.sin(h)], -1)
    M = np.einsum("i,ij,ik->jk", ka, D, D)
    lam, share = fold_measure(ka, D)
    assert lam == pytest.approx(np.linalg.eigvalsh(M).max(), rel=1e-12)
    assert share.sum() == pytest.approx(lam, rel=1e-12)
    # one direction: lambda = sum k a (the thesis' k a > 1)
    assert fold_measure(ka, np.tile([[0.6, 0.8]], (6, 1)))[0] == pytest.approx(ka.sum(), rel=1e-12)


def towering(**kw):
    """The thesis scene's towering view: wind 16 m/s, wavelength 14 m, Gerstner on the CPU."""
    keys = {"wind_speed": 16.0, "wavelength": 14.0, "strategy": '"gerstner"', **kw}
    return load_scene("thesis", [f"waves.{k}={v}" for k, v in keys.items()])


def test_towering_sea_breaks_instead_of_being_capped():
    sc = towering()
    f = build_frame(sc, 0.0, size=(160, 90))
    w = f.waves
    q = float(np.sum(w.k * w.amplitude))
    assert q > 0.9  # above the old cap: the amplitudes are drawn as asked
    lam, _ = fold_measure(w.k * w.amplitude, w.direction)
    assert lam > FOLD
    J = np.asarray(f.jacobian)
    assert (J <= 0).any()  # the crest folds ...
    foam = FOAM.on(f, f)  # the foam factor of the scene's mode (heuristic, with breaking)
    assert np.all(foam[J <= 0] == 0.0)  # ... and every folded vertex is full foam
    assert np.all(foam[J > 0] == np.asarray(f.foam_heuristic)[J > 0])
    assert any("breaking" in n for n in f.notes)
    # the same sea with the cap: never folds, and says so
    fc = build_frame(towering(steepness_mode='"cap"'), 0.0, size=(160, 90))
    assert np.asarray(fc.jacobian).min() >= 1 - sc.waves.steepness - 1e-5
    assert any("steepness limit" in n for n in fc.notes)
    assert float(np.sum(fc.waves.k * fc.waves.amplitude)) == pytest.approx(sc.waves.steepness, rel=1e-9)


def test_crests_never_loop_silently():
    # over two minutes of a breaking sea, whenever the sum folds (lambda_max > 1 of the amplitudes drawn)
    # a breaking wave is up and the notes say so; the sea keeps towering (folds happen)
    s = make_strategy("gerstner", towering(lifetime=4.0, fade_time=1.0).waves, dtype=np.float64)
    folded, breakers = 0, set()
    for t in np.arange(0.0, 120.0, 0.25):
        s.advance(float(t), 0.25)
        life = s.life
        lam = fold_measure(life.k * life.amplitude, life.direction)[0]
        breakers |= {w.key for w in life._waves if w.breaking and w.amp > 0}
        if lam > FOLD:
            folded += 1
            assert np.any(life.breaking & (life.amp > 0)), t
            assert any("breaking" in n for n in s.notes), t
    # the sea towers again and again: folds in several episodes, each a different breaking wave
    assert folded > 0 and len(breakers) >= 5


# --------------------------------------------------------------------------- 3. run-time changes
def run_with_change(cfg0, cfg1, t_change, t_end, dt=DT, name="gerstner"):
    s = make_strategy(name, cfg0, dtype=np.float64)
    amps = []
    for f in range(int(round(t_end / dt)) + 1):
        t = f * dt
        if abs(t - t_change) < dt / 2:
            s.retarget(cfg1, t)
        s.advance(t, dt)
        amps.append(s.life.amplitude.copy())
    return s, amps


@pytest.mark.parametrize("change", [{"wind_speed": 20.0}, {"wave_count": 5}, {"wave_count": 2},
                                    {"wavelength": 8.0, "amplitude_spread": 0.9}])
def test_a_run_time_change_moves_no_amplitude_by_more_than_one_fade_step(change):
    # break mode: no uniform cap scale (cap mode rescales every wave while a newcomer grows)
    base = dict(sea_state="wind", wind_speed=4.0, wave_count=3, lifetime=3.0, fade_time=0.5,
                steepness_mode="break")
    c0, c1 = waves(**base), waves(**{**base, **change})
    a_max = max(wind_amplitude(c.wind_speed, c.wave_count, c.amplitude_spread) * (1 + c.amplitude_spread)
                for c in (c0, c1))
    step = a_max * DT / base["fade_time"]
    s, amps = run_with_change(c0, c1, 2.0, 12.0)
    for a, b in zip(amps, amps[1:], strict=False):
        n = max(len(a), len(b))
        a, b = np.pad(a, (0, n - len(a))), np.pad(b, (0, n - len(b)))
        assert np.all(np.abs(b - a) <= step * (1 + 1e-9))
    # after the transition every wave comes from the new values
    assert len(s.life.amp) == c1.wave_count
    assert all(e.index == 1 for e in s.life.epochs)


def test_changes_faster_than_a_fade_still_fade():
    # three changes 0.1 s apart (held keys): each wave keeps fading out at its own rate, then the last
    # values come in; no amplitude moves by more than a fade step per frame
    base = dict(wave_count=4, lifetime=3.0, fade_time=0.5, steepness_mode="break")
    cfgs = [waves(**base, amplitude=a) for a in (0.4, 0.5, 0.6, 0.7)]
    s = make_strategy("gerstner", cfgs[0], dtype=np.float64)
    prev = None
    for f in range(0, 600):
        t = f * DT
        for c, tc in zip(cfgs[1:], (2.0, 2.1, 2.2), strict=True):
            if abs(t - tc) < DT / 2:
                s.retarget(c, t)
        s.advance(t, DT)
        a = s.life.amplitude.copy()
        if prev is not None and len(prev) == len(a):
            assert np.all(np.abs(a - prev) <= 0.7 * 1.5 * DT / 0.5 * (1 + 1e-9)), t
        prev = a
    assert all(e.cfg.amplitude == 0.7 for e in s.life.epochs)


def test_immediate_mode_redraws_at_once():
    sc = load_scene("sines")
    oc = Ocean(sc)
    oc.step(5.0)
    a = oc.strategy.wave_set().amplitude.copy()
    assert oc.retarget(sc.with_values(waves__amplitude=1.0)) == "fade"
    b = oc.step(5.0 + DT).waves.amplitude  # fading: one fade step at most
    assert np.all(np.abs(b - a) <= a * DT / sc.waves.fade_time * (1 + 1e-9))
    oc2 = Ocean(sc)
    oc2.step(5.0)
    assert oc2.retarget(sc.with_values(waves__amplitude=1.0, waves__transition="immediate")) == "immediate"
    b = oc2.step(5.0 + DT).waves.amplitude
    assert np.all(np.abs(b - a) > a * 0.5)  # every wave re-drawn at the new amplitude in one frame


# --------------------------------------------------------------------------- closed-form time (issue 11.4)
def test_stepping_equals_the_closed_form():
    w = waves(lifetime=2.0, fade_time=0.4, wave_count=6, steepness_mode="break", amplitude=1.2,
              wavelength=10.0)
    stepped = make_strategy("gerstner", w, dtype=np.float64)
    for f in range(0, 1801):
        stepped.advance(f * DT, DT)
    direct = make_strategy("gerstner", w, dtype=np.float64)
    direct.advance(0.0, 0.0)
    direct.advance(1800 * DT, 1800 * DT)
    for field in ("k", "amplitude", "phase", "omega", "direction"):
        np.testing.assert_array_equal(getattr(stepped.wave_set(), field), getattr(direct.wave_set(), field))


def test_closed_form_after_a_change_is_a_checkpoint():
    c0, c1 = waves(lifetime=2.0, fade_time=0.4), waves(lifetime=3.0, fade_time=0.3, wind_direction=90.0)
    s, _ = run_with_change(c0, c1, 2.0, 40.0)
    d = make_strategy("gerstner", c0, dtype=np.float64)
    d.advance(0.0, 0.0)
    d.advance(2.0, 2.0)
    d.retarget(c1, 2.0)
    d.advance(40.0, 38.0)
    for field in ("k", "amplitude", "phase"):
        np.testing.assert_allclose(getattr(s.wave_set(), field), getattr(d.wave_set(), field), rtol=1e-12)


def test_a_late_time_costs_no_more_operations_than_an_early_one():
    w = waves(lifetime=0.5, fade_time=0.1, wave_count=8, steepness_mode="break", amplitude=1.0,
              wavelength=10.0)
    counts = {}
    for t in (1.0, 1e6):
        s = make_strategy("gerstner", w, dtype=np.float64)
        s.advance(0.0, 0.0)
        s.advance(t, t)
        counts[t] = s.life.evaluations
    # at most one draw per wave and one per other wave of each breaking check: bounded by n (n + 1)
    assert counts[1e6] <= 8 * 9 and counts[1.0] <= 8 * 9


def test_time_is_bounded_where_the_phase_keeps_its_precision():
    sc = load_scene("gerstner")
    with pytest.raises(SceneError):
        sc.with_values(time__t=2e7)
    from realtime.errors import OceanError

    with pytest.raises(OceanError, match="1e\\+07"):
        build_frame(sc, 2e7, size=(32, 18))


# --------------------------------------------------------------------------- 4. the thesis preset
def test_thesis_preset_is_oceanapp_as_written():
    sc = load_scene("thesis")
    w, sh = sc.waves, sc.shading
    assert (w.wave_count, w.dispersion, w.normal_map_feature, w.strategy) == (3, "thesis", 1.0, "flat")
    assert sc.camera.exposure == 0.0 and sh.fresnel_clamp is False
    assert (w.sea_state, w.steepness_mode) == ("wind", "break")


def test_unclamped_fresnel_exceeds_one_only_on_back_facing_normals():
    c = np.linspace(-1, 1, 41)
    clamped, unclamped = fresnel_power(c, 5.0), fresnel_power(c, 5.0, clamp=0.0)
    np.testing.assert_array_equal(clamped[c >= 0], unclamped[c >= 0])
    np.testing.assert_allclose(unclamped[c < 0], (1 - c[c < 0]) ** 5)
    assert np.all(unclamped[c < 0] > 1) and clamped.max() == 1.0


@pytest.mark.gl
def test_gl_fresnel_clamp_switch(renderer):
    sc = load_scene("thesis", ['waves.strategy="gerstner_perlin"', "shading.bumpyness=0.5"])
    f = {clamp: build_frame(sc.with_values(shading__fresnel_clamp=clamp), 0.0, size=(160, 90))
         for clamp in (True, False)}
    F = {k: renderer.render(v).layers["fresnel"] for k, v in f.items()}
    m = renderer.render(f[True]).layers["mask"] > 0.5
    assert F[True][m].max() <= 1.0 + 1e-6
    over = F[False][m] > 1.0 + 1e-6
    assert 0.001 < over.mean() < 0.5  # the thesis' term overshoots on back-facing bumped normals
    same = F[False][m] <= 1.0
    np.testing.assert_allclose(F[False][m][same], F[True][m][same], atol=1e-6)


# --------------------------------------------------------------------------- 5. viewer keys
def test_sun_mesh_and_wave_count_keys_go_through_the_scene_validation():
    from realtime.viewer import keys as K
    from realtime.viewer.control import ViewerControl

    sc = load_scene("gerstner_perlin")
    names = ["flat", "perlin", "sines", "gerstner", "gerstner_perlin"]
    c = ViewerControl(sc, names, out=open("/dev/null", "w"))
    el0, az0 = K.elevation_azimuth(sc.sun.direction)
    c.press("o")
    el, az = K.elevation_azimuth(c.scene.sun.direction)
    assert el == pytest.approx(el0 + 5, abs=1e-9) and az == pytest.approx(az0, abs=1e-9)
    c.press("j")
    assert K.elevation_azimuth(c.scene.sun.direction)[1] == pytest.approx(az0 + 15, abs=1e-9)
    for _ in range(30):
        c.press("o")
    assert K.elevation_azimuth(c.scene.sun.direction)[0] == pytest.approx(89.0, abs=1e-9)
    assert "kept in" in c.note
    c.press("'")
    assert c.scene.mesh.resolution == 256
    for _ in range(5):
        c.press("'")
    assert c.scene.mesh.resolution == 2048 and "largest" in c.note
    c.waves_changed = False
    c.press("\\")
    assert c.scene.waves.wave_count == 9 and c.waves_changed
    for _ in range(70):
        c.press("\\")
    assert c.scene.waves.wave_count == 64
    lines = c.hud(30.0, "drawn: 3 waves")
    # the thesis' sun at a position turns with the direction, at its distance
    t = ViewerControl(load_scene("thesis"), names, out=open("/dev/null", "w"))
    r = np.linalg.norm(t.scene.sun.position)
    t.press("i")
    np.testing.assert_allclose(t.scene.sun.position, r * np.asarray(t.scene.sun.direction), rtol=1e-12)
    assert "drawn: 3 waves" in lines and any("sun elevation 89" in x for x in lines)


# --------------------------------------------------------------------------- the sun as a position
@pytest.mark.gl
def test_gl_glint_of_a_sun_at_a_position(renderer):
    # the thesis' L = normalize(sunPosition - P) per pixel, on a flat sea under a constant sky: the GL
    # glint equals the analytic one at every water pixel (the contract's numpy reference agrees too)
    from realtime.envmap import constant_env
    from realtime.shading_terms import specular_phong
    from tests.test_gl_shading import flat_frame, fresnel_exact, plane_hits, scene

    L = np.array([0.7, 0.8, 0.9])
    pos = np.array([-60.0, 12.0, 95.0])  # near: the light direction varies strongly over the view
    sc = scene(fresnel="exact", foam="off", fog="off", specular="phong", ks=2.0, shininess=20.0)
    sc = sc.with_values(sun__model="position", sun__position=[float(x) for x in pos])
    frame = flat_frame(sc, constant_env(tuple(L)))
    res = renderer.render(frame)
    d, P = plane_hits(frame.camera)
    water = res.layers["mask"] == 1
    F = fresnel_exact(-d[..., 1], sc.water.ior)[..., None]
    S = pos - P
    S /= np.linalg.norm(S, axis=-1, keepdims=True)
    Rl = 2 * S[..., 1:2] * np.array([0.0, 1.0, 0.0]) - S
    spec = 2.0 * frame.light_colour * np.maximum(-np.einsum("...i,...i", d, Rl), 0.0)[..., None] ** 20.0
    expect = F * L + (1 - F) * np.array(sc.water.deep_colour) + spec
    assert spec[water].max() > 1.0
    err = np.abs(res.rgb[water] - expect[water]).max()
    assert err <= 1e-3 * max(1.0, float(expect[water].max())), f"max err {err:.2e}"
    M = int(water.sum())
    ref = specular_phong(np.zeros((M, 3)), d[water], np.tile([0.0, 1.0, 0.0], (M, 1)), 2.0, 20.0,
                         frame.light_colour, frame.sun_direction, [*pos, 1.0], P=P[water])
    np.testing.assert_allclose(ref, spec[water], rtol=1e-9, atol=1e-12)
    # the same sun far away along its direction is the sun at infinity
    far = specular_phong(np.zeros((3, 3)), d[water][:3], np.tile([0.0, 1.0, 0.0], (3, 1)), 2.0, 20.0,
                         (1, 1, 1), pos / np.linalg.norm(pos), [*(pos / np.linalg.norm(pos) * 1e9), 1.0],
                         P=P[water][:3])
    near_inf = specular_phong(np.zeros((3, 3)), d[water][:3], np.tile([0.0, 1.0, 0.0], (3, 1)), 2.0, 20.0,
                              (1, 1, 1), pos / np.linalg.norm(pos))
    np.testing.assert_allclose(far, near_inf, rtol=1e-5, atol=1e-9)


@pytest.mark.gl
def test_capture_prints_the_amplitudes_drawn_and_every_break(tmp_path, repo_root, shared_gl):
    from tests.test_gl_capture_cli import run

    r = run("capture", "thesis", "--strategy", "gerstner_perlin", "--size", "64x36", "--set",
            "waves.wind_speed=16", "--set", "waves.wavelength=14", "--out", str(tmp_path / "t.exr"),
            cwd=repo_root)
    assert r.returncode == 0, r.stderr
    err = r.stderr.splitlines()
    assert any(x.startswith("capture: drawn: 3 waves a 0.828-1.03 m") for x in err), r.stderr
    assert any(x.startswith("capture: note: gerstner_perlin: breaking: wave(s) 0") for x in err), r.stderr
    assert r.stdout.split() == [str(tmp_path / "t.exr"), str(tmp_path / "t.png")]
    r = run("capture", "thesis", "--strategy", "gerstner", "--size", "64x36", "--set",
            'waves.steepness_mode="cap"', "--set", "waves.wind_speed=16", "--set", "waves.wavelength=14",
            "--out", str(tmp_path / "c.exr"), cwd=repo_root)
    assert r.returncode == 0 and "capture: note: gerstner: steepness limit engaged" in r.stderr, r.stderr
    r = run("capture", "thesis", "--time", "2e7", "--size", "64x36", "--out", str(tmp_path / "x.exr"),
            cwd=repo_root)
    assert r.returncode == 2 and "--time" in r.stderr and not (tmp_path / "x.exr").exists()
