"""The judge's experiments and ``run_compare`` (scene mode of ``ocean-ref compare``), on small renders."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from ocean_ref.analysis import fresnel as fa
from ocean_ref.analysis import whitecap as wc
from ocean_ref.errors import UsageError
from ocean_ref.experiments import parse_experiments, parse_size, run_compare
from realtime.errors import ImageIOError
from realtime.exr import read_exr
from realtime.scene import SCHEMA, load_scene

ROOT = Path(__file__).resolve().parents[1]
DEFAULT_SCENE = ROOT / "scenes" / "gerstner_perlin.toml"
SIZE = (160, 90)


def test_parse_experiments_and_size():
    assert parse_experiments("all") == ["control", "fresnel", "deep", "foam", "fog", "specular", "reflection"]
    assert parse_experiments("fog,fresnel") == ["control", "fresnel", "fog"]  # control first, fixed order
    assert parse_experiments(["foam"]) == ["control", "foam"]
    with pytest.raises(UsageError, match="unknown experiment 'glare'.*allowed: all, control"):
        parse_experiments("fresnel,glare")
    assert parse_size("320x180") == (320, 180)
    assert parse_size(None) is None
    for bad in ("320", "0x10", "10x99999", "axb"):
        with pytest.raises(UsageError):
            parse_size(bad)


def test_bad_inputs_fail_before_rendering(tmp_path):
    blocker = tmp_path / "file"
    blocker.write_text("not a folder")
    with pytest.raises(ImageIOError, match="not writable"):
        run_compare(DEFAULT_SCENE, out_dir=blocker / "out", size=SIZE, experiments="control", progress=False)
    with pytest.raises(UsageError):
        run_compare(DEFAULT_SCENE, out_dir=tmp_path / "o", experiments="nope", progress=False)
    with pytest.raises(UsageError):
        run_compare(DEFAULT_SCENE, out_dir=tmp_path / "o", spp=0, progress=False)
    assert not (tmp_path / "o" / "metrics.json").exists()


@pytest.fixture(scope="module")
def fresnel_foam_run(tmp_path_factory):
    out = tmp_path_factory.mktemp("compare")
    res = run_compare(DEFAULT_SCENE, out_dir=out, spp=4, size=SIZE, experiments="fresnel,foam",
                      progress=False)
    return res, out


@pytest.mark.gl
@pytest.mark.mitsuba
def test_control_is_zero_on_the_default_scene(fresnel_foam_run):
    res, out = fresnel_foam_run
    ctrl = res.metrics["experiments"]["control"]
    m = ctrl["comparisons"][0]["metrics"]
    assert m["mae"] < 1e-3 and res.trustworthy and res.metrics["trustworthy"]
    assert ctrl["numbers"]["coverage_disagreement_fraction"] < 0.01
    # the control is reported first, in the JSON and in the report
    assert list(res.metrics["experiments"])[0] == "control"
    md = (out / "report.md").read_text()
    assert md.index("control") < md.index("fresnel")
    assert "can be trusted" in md
    for f in ("realtime.exr", "reference.exr", "error.exr", "metrics.json", "report.html", "report.md",
              "experiment_control.exr", "experiment_fresnel.exr", "experiment_foam.exr", "realtime.png"):
        assert (out / f).is_file(), f
    err = read_exr(out / "error.exr").layers
    assert {"absolute", "relative", "ciede2000", "flip", "zscore"} <= set(err)
    ref = read_exr(out / "reference.exr")
    assert "variance" in ref.layers and ref.metadata["scene"] == "gerstner_perlin"


@pytest.mark.gl
@pytest.mark.mitsuba
def test_compare_is_deterministic(fresnel_foam_run, tmp_path):
    res, out = fresnel_foam_run
    again = run_compare(DEFAULT_SCENE, out_dir=tmp_path, spp=4, size=SIZE, experiments="fresnel,foam",
                        progress=False, write_report=False)
    assert (tmp_path / "metrics.json").read_bytes() == (out / "metrics.json").read_bytes()
    assert again.metrics == res.metrics


@pytest.mark.gl
@pytest.mark.mitsuba
def test_fresnel_error_is_the_term_alone(fresnel_foam_run):
    """Per pixel, test - reference = (F_power - F_exact)(L_r - C) with L_r - C = (L_ref - C) / F_exact."""
    res, out = fresnel_foam_run
    body = load_scene(DEFAULT_SCENE).water
    sc_C = np.array(body.deep_colour)
    e = read_exr(out / "experiment_fresnel.exr").layers
    F_p, F_e = e["F_power"], e["F_exact"]
    water = e["incidence_deg"] > 0
    predicted = (F_p - F_e)[..., None] * (e["reference"] - sc_C) / np.maximum(F_e, 1e-6)[..., None]
    actual = e["RGB"] - e["reference"]
    rel = np.abs(actual - predicted)[water] / (1.0 + np.abs(e["reference"][water]))
    assert np.median(rel) < 1e-4 and np.mean(rel) < 2e-3

    nums = res.metrics["experiments"]["fresnel"]["numbers"]
    # the view fit, recomputed independently from the stored angles by a brute-force scan
    theta = np.radians(e["incidence_deg"][water].astype(np.float64))
    mu = np.cos(theta)
    ps = np.arange(1.0, 12.0, 0.002)
    Fe = fa.fresnel_exact(mu, float(body.ior))
    errs = [np.mean(((1 - mu) ** p - Fe) ** 2) for p in ps]
    assert nums["fit_view"]["p_best"] == pytest.approx(ps[int(np.argmin(errs))], abs=3e-3)
    # the image-optimal exponent renders with a smaller squared error than the scene's p = 5
    comps = res.metrics["experiments"]["fresnel"]["comparisons"]
    assert comps[2]["metrics"]["rmse"] <= comps[0]["metrics"]["rmse"]
    hemi = fa.fit_power_exponent(weighting="solid_angle")
    assert nums["fit_hemisphere_solid_angle"]["p_best"] == pytest.approx(hemi.p_best, rel=1e-6)


@pytest.mark.gl
@pytest.mark.mitsuba
def test_foam_numbers(fresnel_foam_run):
    res, out = fresnel_foam_run
    nums = res.metrics["experiments"]["foam"]["numbers"]
    u10 = float(load_scene(DEFAULT_SCENE).waves.wind_speed)
    assert nums["wind_speed_u10"] == u10
    assert nums["monahan_coverage"] == pytest.approx(3.84e-6 * u10 ** 3.41, rel=1e-6)  # Monahan 1980
    e = read_exr(out / "experiment_foam.exr").layers
    w_h, w_f = e["foam_heuristic"].astype(np.float64), e["foam_folding"].astype(np.float64)
    water = read_exr(out / "realtime.exr").layers["mask"] > 0.5
    assert nums["coverage_heuristic_weight"] == pytest.approx(wc.coverage(w_h, water), rel=1e-5)
    hard_h, hard_f = (w_h >= 0.5) & water, (w_f >= 0.5) & water
    if hard_h.any() and hard_f.any():
        assert nums["iou_masks"] == pytest.approx(wc.iou(hard_h, hard_f, water), abs=1e-9)
        assert nums["iou_masks_note"] is None
    else:
        assert nums["iou_masks"] is None  # a mask is empty: the overlap is undefined, neither 0 nor 1
        assert nums["iou_masks_note"].startswith("empty mask: ")
    # the heuristic foams every tilted normal: its weight is 1 - N.y of the (bumped) normal, > 0 on water
    assert 0.0 < nums["coverage_heuristic_weight"] < 0.5
    assert 0.0 <= nums["coverage_folding_weight"] <= 1.0
    js = json.loads((out / "metrics.json").read_text())
    assert js["experiments"]["foam"]["numbers"] == nums


def test_paired_variance_includes_the_covariance():
    from ocean_ref.experiments.base import paired_variance
    from ocean_ref.twin.render import combine_passes

    rng = np.random.default_rng(5)
    K, shape = 8, (4, 5, 3)
    common = [rng.normal(0.0, 1.0, shape) for _ in range(K)]  # noise both renders share (same seeds)
    a = [1.0 + c + rng.normal(0.0, 0.1, shape) for c in common]
    b = [0.5 + c + rng.normal(0.0, 0.1, shape) for c in common]
    counts = [4] * K
    v = paired_variance(a, b, counts)
    d = np.stack([x - y for x, y in zip(a, b, strict=True)])
    # by hand: between-pass variance of the differences / (K - 1) / N, N = sum of the counts
    by_hand = 4 * ((d - d.mean(0)) ** 2).sum(0) / (K - 1) / (4 * K)
    np.testing.assert_allclose(v, by_hand, rtol=1e-5)
    independent = combine_passes(a, counts)[1] + combine_passes(b, counts)[1]
    assert np.mean(v) < 0.05 * np.mean(independent)  # the shared noise cancels in the difference
    assert np.all(paired_variance(a, a, counts) == 0.0)


def test_noise_summary_is_the_compare_measure():
    """The fog experiment's stopping rule reads the same MAE and noise that the compare reports."""
    from ocean_ref.experiments.base import Comparison
    from ocean_ref.experiments.measure import measure_comparison
    from ocean_ref.metrics.noise import noise_below_error, noise_summary

    rng = np.random.default_rng(3)
    shape = (12, 16, 3)
    ref = rng.uniform(0.1, 1.0, shape)
    var = rng.uniform(1e-4, 4e-4, shape)
    var[2, 3] = 0.05  # a glint pixel: far beyond 3x the median sigma, left out of the resolved set
    test = ref + rng.normal(0.0, 0.05, shape)
    mask = np.ones(shape[:2], bool)
    mask[0] = False
    c = Comparison("synthetic", test, ref, var, mask)
    measure_comparison(c, None, None, full=False)
    s = noise_summary(test, ref, var, mask)
    assert s["mae"] == pytest.approx(c.metrics["mae"], rel=1e-12)
    assert s["noise_sigma"] == pytest.approx(c.noise_sigma, rel=1e-6)
    assert s["mae_resolved"] == pytest.approx(c.metrics["mae_resolved"], rel=1e-12)
    assert s["noise_sigma_resolved"] == pytest.approx(c.metrics["noise_sigma_resolved"], rel=1e-6)
    # sigma ~ 0.014 against |d| ~ 0.04: resolved over the ordinary pixels; the glint pixel (sigma 0.22)
    # and its 5x5 neighbourhood, which takes its pooled variance (>= 0.05 / 25), lift the mean noise to
    # ~0.02, still below the MAE
    assert noise_below_error(s) is True
    # the pooled variance: the glint's neighbours are no longer "resolved" by a variance they never saw
    assert s["resolved_fraction"] < (mask.sum() - 4) / mask.sum()
    assert noise_below_error(noise_summary(ref + 1e-4, ref, var, mask)) is False


@pytest.mark.gl
@pytest.mark.mitsuba
def test_more_passes_continue_the_pass_sequence():
    """4 spp, then 8 passes asked for: the 4 new passes (seeds pass_seed(seed, 4..7)) make it the 8 spp
    render bit for bit; asking for fewer passes again gives the first ones, and the cache keeps all."""
    from ocean_ref.experiments.base import BASE, Renders

    sc = load_scene(DEFAULT_SCENE)
    small = (40, 24)
    r4 = Renders(sc, small, float(sc.time.t), 4, progress=False)
    r8 = Renders(sc, small, float(sc.time.t), 8, progress=False)
    a = r4.reference("physical", **BASE)
    r4.passes = 8
    ext = r4.reference("physical", **BASE)
    full = r8.reference("physical", **BASE)
    assert ext.pass_counts == full.pass_counts == (1,) * 8 and r4.pass_counts(8) == (1,) * 8
    np.testing.assert_array_equal(ext.rgb, full.rgb)
    np.testing.assert_array_equal(ext.variance, full.variance)
    r4.passes = 4
    again = r4.reference("physical", **BASE)
    assert len(again.pass_counts) == 4 and len(a.pass_counts) == 4
    np.testing.assert_array_equal(again.rgb, a.rgb)


@pytest.mark.gl
@pytest.mark.mitsuba
def test_fog_pair_is_correlated_and_unbiased():
    """The un-fogged side (volpath, vanishing fog) shares the fogged render's random numbers: the
    paired noise of the difference is far below that of independent renders, and it renders the same
    image as the base ``path`` render in expectation (z-test of the mean over the water)."""
    from ocean_ref.experiments import fog
    from ocean_ref.experiments.base import BASE, Renders, paired_variance, with_base
    from ocean_ref.twin.render import combine_passes

    sc = load_scene(DEFAULT_SCENE)
    r = Renders(sc, SIZE, float(sc.time.t), 16, progress=False)
    res = fog.run(r)
    h = res.headline
    clear_values = with_base(shading__fog="exp2", shading__fog_density=fog.CLEAR_DENSITY)
    clear = r.reference("physical", **{**clear_values, **fog.SURFACE})
    fogged = r.reference("physical", **{**with_base(shading__fog="exp2"), **fog.SURFACE})
    w = h.mask
    paired = paired_variance(clear.pass_means, fogged.pass_means, clear.pass_counts)
    indep = (combine_passes(clear.pass_means, clear.pass_counts)[1]
             + combine_passes(fogged.pass_means, fogged.pass_counts)[1])
    assert np.mean(np.sqrt(paired[w])) < 0.4 * np.mean(np.sqrt(indep[w]))
    # both comparisons carry the pair's passes (the compare's convergence loop extends them together)
    assert all(c.passes is not None and c.passes.n == 16 for c in res.comparisons)
    assert res.numbers["spp"] == 16
    # the vanishing fog changes nothing but the random numbers: same mean as the path integrator
    base = r.reference("physical", **{**BASE, **fog.SURFACE})
    d = (np.asarray(clear.rgb, np.float64) - np.asarray(base.rgb, np.float64))[w]
    se = np.sqrt(np.sum((np.asarray(clear.variance, np.float64) + base.variance)[w])) / d.size
    assert abs(d.mean()) < 4.0 * se


def test_registry_prices_every_shading_switch_once():
    """Each switch of the base shading is the declared term of exactly one experiment; the control (the
    one gate, registered first) switches nothing; every declared term is a key of the scene schema."""
    from ocean_ref.experiments import EXPERIMENTS, ORDER
    from ocean_ref.experiments.base import BASE

    assert ORDER[0] == "control" and [n for n, e in EXPERIMENTS.items() if e.gate] == ["control"]
    assert EXPERIMENTS["control"].switches is None
    terms = [e.switches for e in EXPERIMENTS.values() if e.switches]
    assert len(terms) == len(set(terms)) == len(EXPERIMENTS) - 1
    for t in terms:
        section, key = t.split(".")
        assert key in SCHEMA[section], t
    assert {t for t in terms if t.startswith("shading.")} == {k.replace("__", ".") for k in BASE}
    # the report shows what an experiment gives it: fresnel's fit table comes from the fresnel module
    assert EXPERIMENTS["fresnel"].tables is not EXPERIMENTS["fog"].tables


@pytest.mark.gl
@pytest.mark.mitsuba
def test_each_experiment_switches_only_its_declared_term():
    """Every render an experiment asks for is the base shading with only its declared term (and that
    term's own parameters, named after it: fresnel_power, fog_density) changed, apart from the values
    it declares as shared by every physical render (``Experiment.shared``: then all of them have
    them). Sampling options (``clear_water``, ``without_sun``) are keywords of the render, not scene
    values."""
    from ocean_ref.experiments import EXPERIMENTS
    from ocean_ref.experiments.base import BASE, Renders

    class Recording(Renders):
        def __init__(self, *a, **kw):
            super().__init__(*a, **kw)
            self.asked = []

        def realtime(self, *, without_sun=False, **values):
            self.asked.append(("realtime", values))
            return super().realtime(without_sun=without_sun, **values)

        def reference(self, mode, *, clear_water=False, without_sun=False, **values):
            self.asked.append((mode, values))
            return super().reference(mode, clear_water=clear_water, without_sun=without_sun, **values)

    sc = load_scene(DEFAULT_SCENE)
    r = Recording(sc, (32, 18), float(sc.time.t), 2, progress=False)
    for name, exp in EXPERIMENTS.items():
        if exp.switches is None:
            continue
        r.asked.clear()
        exp.run(r)
        assert r.asked, name
        section, term = exp.switches.split(".")
        for mode, values in r.asked:
            assert set(BASE) <= set(values), (name, values)
            if mode == "physical":
                assert all(values.get(k) == v for k, v in exp.shared.items()), (name, values)
            changed = {k for k, v in values.items() if BASE.get(k, object()) != v and k not in exp.shared}
            assert all(k.startswith(f"{section}__{term}") for k in changed), (name, changed)
        assert any(values.get(f"{section}__{term}") not in (None, BASE.get(f"{section}__{term}"))
                   for _, values in r.asked), f"{name} never switches {exp.switches}"


def test_compare_stages_name_no_experiment():
    """The compare, its stages and the report read the registry only: none of them compares with an
    experiment's name or looks one up by name (a new experiment is a new module, and no special case
    creeps back in; ``metrics.json``'s fixed key "control", the gate's line, is a key, not a lookup)."""
    import inspect
    import re

    from ocean_ref.experiments import EXPERIMENTS, compare, judge, measure, report, write

    names = "|".join(EXPERIMENTS)
    special = re.compile(rf"""(==|!=|\bin|\[)\s*["']({names})["']|["']({names})["']\s*(==|!=|\bin\b)""")
    for module in (compare, judge, measure, report, write):
        hits = special.findall(inspect.getsource(module))
        assert not hits, (module.__name__, hits)
    assert special.search('if res.name == "fresnel":') and special.search("numbers['fog']")


@pytest.mark.gl
@pytest.mark.mitsuba
def test_specular_test_side_carries_no_mirrored_sun_samples():
    """The specular experiment's physical base is rendered under the sky without its sun: none of its
    samples can exceed what a smooth dielectric over the deep emitter returns from that sky (at most
    max(sky) + C eta^2 per path, F <= 1), while the sun-lit base has samples of the sun's size (the
    mirrored sun, reached by no emitter sampling). The real-time sun (its mirror image at the pixel
    centres plus Phong) is added without noise, so the headline's interval is narrow."""
    from ocean_ref.experiments import specular
    from ocean_ref.experiments.base import BASE, Renders
    from ocean_ref.twin.physical import relative_eta
    from realtime.sun import sky_without_sun, sun_of

    sc = load_scene(DEFAULT_SCENE)
    r = Renders(sc, SIZE, float(sc.time.t), 16, progress=False)
    res = specular.run(r)
    sunless = r.reference("physical", without_sun=True, **BASE)
    lit = r.reference("physical", **BASE)
    w = res.headline.mask
    sky, note = sky_without_sun(sc, r.frame.environment)
    assert "taken out" in note
    bound = float(np.max(sky.data)) + float(np.max(sc.water.deep_colour)) * relative_eta(r.frame) ** 2
    n = np.asarray(sunless.pass_counts, np.float64)[:, None]
    worst = max(float(np.max(np.asarray(m, np.float64)[w] * k))
                for m, k in zip(sunless.pass_means, n, strict=True))
    assert worst <= bound * 1.001, (worst, bound)  # a pass mean times its spp bounds every sample
    sun_L = float(np.max(sun_of(r.frame.environment).radiance))
    assert max(float(np.max(np.asarray(m, np.float64)[w])) for m in lit.pass_means) > 0.01 * sun_L / 16
    from ocean_ref.metrics.passes import error_intervals

    p = res.headline.passes
    h = error_intervals(p.test, res.headline.test, p.reference, p.counts, w)["rmse_unbiased"]
    assert h.half_width < 0.2 * h.value, h  # resolved at 16 spp, 64x36
    assert len(res.comparisons) == 2 and "alone" in res.comparisons[1].label


def _default_scene_under(tmp_path, sky) -> Path:
    """The default scene under another sky (the sun's direction taken as the scene gives it)."""
    from realtime.exr import write_exr

    write_exr(tmp_path / "sky.exr", {"RGB": np.asarray(sky, np.float32)})
    text = DEFAULT_SCENE.read_text().replace('file = "env/sky.exr"', 'file = "sky.exr"')
    p = tmp_path / "other_sky.toml"
    p.write_text(text)
    return p


@pytest.mark.gl
@pytest.mark.mitsuba
@pytest.mark.parametrize("sky", ["shipped", "rotated_scaled"])
def test_fits_are_optima_with_intervals(tmp_path, sky):
    """The best-fit fog and deep colour never lose to the scene's own values on their stated objectives,
    on the shipped sky and on it turned by 120 degrees and scaled by 3 (another sun position and
    brightness); a density on the edge of its search is reported, never passed off; each fitted value
    carries a finite 95 % interval from the passes."""
    if sky == "shipped":
        scene = DEFAULT_SCENE
    else:
        env = read_exr(ROOT / "scenes" / "env" / "sky.exr").layers["RGB"]
        scene = _default_scene_under(tmp_path, 3.0 * np.roll(env, env.shape[1] // 3, axis=1))
    res = run_compare(scene, out_dir=tmp_path / "o", spp=8, size=(64, 36), experiments="deep,fog",
                      progress=False, write_report=False)
    fog, deep = (res.metrics["experiments"][k]["numbers"] for k in ("fog", "deep"))
    f = fog["fit"]
    assert f["rms"] <= f["rms_given"] and fog["fit_beats_scene_fog"]
    lo, hi = f["searched"]
    if f["at_bound"] is None:
        assert lo < f["density"] < hi
    else:
        assert f["density"] == pytest.approx(lo if f["at_bound"] == "lower" else hi)
        assert any("bound" in n for n in res.metrics["experiments"]["fog"]["notes"])
    for iv, v in zip([*fog["fit_colour_interval"], fog["fit_density_interval"]], [*f["colour"], f["density"]],
                     strict=True):
        assert iv["value"] == pytest.approx(v, rel=1e-4) and 0 <= iv["half_width"] < np.inf and iv["n_passes"] >= 8
    d = deep["fit"]
    assert d["rms"] <= d["rms_given"]
    assert [iv["value"] for iv in deep["best_constant_colour_interval"]] == pytest.approx(d["colour"], rel=1e-4)
    assert all(0 <= iv["half_width"] < np.inf for iv in deep["best_constant_colour_interval"])
    print(sky, f, fog["fit_density_interval"], d, deep["best_constant_colour_interval"])


def test_reflection_rays_known_answers():
    from ocean_ref.experiments.reflection import reflection_rays

    eye = np.array([0.0, 2.0, 0.0])
    P = np.array([[0.0, 0.0, 2.0], [3.0, 0.0, 4.0]])
    R, I = reflection_rays(P, np.array([[0.0, 1.0, 0.0]] * 2), eye)
    np.testing.assert_allclose(R, I * [1.0, -1.0, 1.0], atol=1e-15)  # a flat mirror flips y only
    n = np.array([[0.0, 0.6, -0.8]] * 2)
    R, I = reflection_rays(P, n * 5.0, eye)  # normals need not be unit
    np.testing.assert_allclose(np.linalg.norm(R, axis=1), 1.0, atol=1e-15)
    np.testing.assert_allclose(np.sum(R * n, 1), -np.sum(I * n, 1), atol=1e-15)  # equal angles
    np.testing.assert_allclose(np.sum(np.cross(I, n) * R, 1), 0.0, atol=1e-15)


@pytest.fixture(scope="module")
def low_calm_reflection():
    """The issue's case: a low camera (1 m) over the Perlin waves of scenes/calm.toml, 64x36, 8 spp."""
    from ocean_ref.experiments import EXPERIMENTS
    from ocean_ref.experiments.base import Renders

    sc = load_scene(ROOT / "scenes" / "calm.toml", ["camera.eye=[0.0, 1.0, 0.0]"])
    r = Renders(sc, (64, 36), float(sc.time.t), 8, progress=False)
    return EXPERIMENTS["reflection"].run(r)


@pytest.mark.gl
@pytest.mark.mitsuba
def test_reflection_isolates_the_inter_reflection_term(low_calm_reflection):
    """Where every reflection of a pixel's footprint reaches the sky above the horizon the two sides are
    the same estimator with the same pass seeds (d = 0 on all but a few pixels); where a reflection meets a
    wave or the surface or points below the horizon, the single-bounce lookup's error is large, and
    the real-time lookup is brighter than what the traced reflection sees."""
    res = low_calm_reflection
    n = res.numbers
    head, shortcut, exact = res.comparisons
    assert n["occluded_pixels"] > 0 and n["below_horizon_pixels"] > 0 and n["shortcut_pixels"] > 0
    assert n["shortcut_pixels"] + int(exact.mask.sum()) == n["water_pixels"] == int(head.mask.sum())
    d = np.abs(np.asarray(exact.test) - np.asarray(exact.reference))[exact.mask].max(-1)
    # the same samples on both sides, but for the few pixels whose problem spots the footprint samples
    # of the lookup missed (the classes come from those samples, the renders' own samples differ)
    assert np.mean(d > 1e-6) < 0.05
    err = np.abs(np.asarray(shortcut.test) - np.asarray(shortcut.reference))[shortcut.mask]
    assert err.mean() > 30 * d.mean() and err.mean() > 0.05
    signed = (np.asarray(shortcut.test) - np.asarray(shortcut.reference))[shortcut.mask]
    stderr = np.sqrt(np.sum(np.asarray(shortcut.variance)[shortcut.mask])) / signed.size
    assert signed.mean() > 4.0 * stderr  # the sky lookup is brighter than the wave it stands for
    assert n["mae_occluded_pixels"] > 0.05 and n["traced_max_depth"] == 8


@pytest.mark.gl
@pytest.mark.mitsuba
@pytest.mark.parametrize("view", ["scene", "sun_mirror"])
def test_reflection_on_a_flat_sea_is_free(view):
    """A flat sea seen from above: no reflection is occluded, points into the surface or below the
    horizon, so the shortcut costs nothing (both sides the same samples). ``sun_mirror`` looks at the
    sun's mirror image: reflections that reach the separated sun's far sphere are sky, not an
    occluder (counted as one, the lookup would add the sun a second time)."""
    from ocean_ref.experiments import EXPERIMENTS
    from ocean_ref.experiments.base import Renders

    sets = ['waves.strategy="flat"']
    if view == "sun_mirror":  # the eye 5 m up, the target where the sun's reflection meets the sea
        s = np.array([-0.3726, 0.7473, 0.5503])  # scenes/calm.toml's sun.direction
        s /= np.linalg.norm(s)
        sets += ["camera.eye=[0.0, 5.0, 0.0]",
                 f"camera.target=[{5.0 * s[0] / s[1]:.4f}, 0.0, {5.0 * s[2] / s[1]:.4f}]"]
    sc = load_scene(ROOT / "scenes" / "calm.toml", sets)
    r = Renders(sc, (64, 36), float(sc.time.t), 4, progress=False)
    res = EXPERIMENTS["reflection"].run(r)
    assert res.numbers["shortcut_pixels"] == 0 and res.numbers["water_pixels"] > 1000
    h = res.headline
    ref = np.asarray(h.reference)[h.mask]
    if view == "sun_mirror":  # the sun's reflection is in the view, far above the sky's
        assert ref.max() > 20.0 * np.median(ref)
    assert np.abs(np.asarray(h.test) - np.asarray(h.reference))[h.mask].max() < 1e-5


@pytest.mark.gl
@pytest.mark.mitsuba
def test_reflection_takes_part_in_convergence():
    """The reflection headline is an rmse_unbiased interval from its paired passes (the test's passes
    carry their own footprint samples), and more passes extend both sides: the first passes of the test,
    footprint samples included, are the same at any pass count (what the convergence loop relies on)."""
    from ocean_ref.experiments import EXPERIMENTS
    from ocean_ref.experiments.base import Renders
    from ocean_ref.experiments.measure import headline_error

    sc = load_scene(ROOT / "scenes" / "calm.toml", ["camera.eye=[0.0, 1.0, 0.0]"])
    r = Renders(sc, (48, 27), float(sc.time.t), 4, progress=False)
    first = EXPERIMENTS["reflection"].run(r)
    h = first.headline
    assert h.passes is not None and h.passes.n == r.passes and h.passes.test is not None
    e = headline_error(h)
    assert e.method != "exact" and 0.0 < e.half_width < np.inf and e.value > 0.0
    n = r.passes
    r.passes = 2 * n
    more = EXPERIMENTS["reflection"].run(r)
    assert more.headline.passes.n == 2 * n
    for a, b in zip(h.passes.test, more.headline.passes.test[:n], strict=True):
        np.testing.assert_array_equal(a, b)
    assert more.numbers["footprint_samples_per_pixel"] == 2 * first.numbers["footprint_samples_per_pixel"]
