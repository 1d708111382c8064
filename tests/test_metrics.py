"""Image metrics against known answers, published test data and an independent tool (OpenImageIO idiff)."""

from __future__ import annotations

import math
import re
import shutil
import subprocess

import numpy as np
import pytest

from ocean_ref import metrics as M
from ocean_ref.errors import IncompatibleImagesError, MetricError
from realtime.exr import write_exr

RNG = np.random.default_rng(20260213)


def _pair(shape=(24, 32, 3), sigma=0.05, scale=1.0):
    ref = (RNG.random(shape) * scale).astype(np.float32)
    test = (ref + RNG.normal(0.0, sigma, shape)).astype(np.float32)
    return test, ref


# --- known answers --------------------------------------------------------------------------------------

def test_constant_offset_known_answers():
    ref = np.full((4, 5, 3), 0.5)
    test = ref + 0.1
    assert M.compute("mae", test, ref) == pytest.approx(0.1, rel=1e-12)
    assert M.compute("rmse", test, ref) == pytest.approx(0.1, rel=1e-12)
    assert M.compute("max_abs_error", test, ref) == pytest.approx(0.1, rel=1e-12)
    assert M.compute("psnr", test, ref) == pytest.approx(20.0, rel=1e-12)  # 10 log10(1 / 0.01)
    assert M.compute("psnr", test, ref, peak=2.0) == pytest.approx(20.0 + 20 * np.log10(2.0), rel=1e-12)
    # relMSE: 0.1^2 / (0.5^2 + 0.01) = 0.01 / 0.26
    assert M.compute("relative_mse", test, ref) == pytest.approx(0.01 / 0.26, rel=1e-12)


def test_mixed_errors_hand_computed():
    ref = np.zeros((1, 2, 3))
    test = np.array([[[0.1, -0.2, 0.3], [0.0, 0.0, 0.6]]])
    assert M.mae(test, ref) == pytest.approx(1.2 / 6)
    assert M.rmse(test, ref) == pytest.approx(np.sqrt((0.01 + 0.04 + 0.09 + 0.36) / 6))
    assert M.max_abs_error(test, ref) == pytest.approx(0.6)
    assert M.relative_mse(test, ref) == pytest.approx((0.01 + 0.04 + 0.09 + 0.36) / 0.01 / 6)


def test_identical_images():
    t, r = _pair()
    assert M.psnr(r, r) == float("inf")
    for name in ("mae", "rmse", "relative_mse", "ciede2000_mean", "ciede2000_max", "hdr_flip"):
        assert M.compute(name, r.copy(), r) == 0.0, name


def test_unknown_metric_lists_allowed():
    t, r = _pair()
    with pytest.raises(MetricError, match="unknown metric 'ssim'.*mae.*hdr_flip"):
        M.compute("ssim", t, r)


def test_registry_complete_and_dispatch_equals_function():
    t, r = _pair()
    assert set(M.METRICS) == set(M.METRIC_INFO)
    assert all(getattr(M, n) is M.METRICS[n] for n in M.METRICS)
    assert M.compute("rmse", t, r) == M.METRICS["rmse"](t, r) == M.rmse(t, r)
    assert M.METRIC_INFO["psnr"].better == "higher" and M.METRIC_INFO["mae"].better == "lower"


# --- OpenImageIO idiff: an independent implementation of mean / RMS / PSNR / max ------------------------

@pytest.mark.skipif(shutil.which("idiff") is None, reason="OpenImageIO idiff not installed")
def test_agrees_with_idiff(tmp_path):
    t, r = _pair((30, 40, 3), sigma=0.08, scale=1.5)  # values above 1: idiff's peak is max(1, max)
    write_exr(tmp_path / "a.exr", {"RGB": t})
    write_exr(tmp_path / "b.exr", {"RGB": r})
    out = subprocess.run(["idiff", "-v", "-a", str(tmp_path / "a.exr"), str(tmp_path / "b.exr")],
                         capture_output=True, text=True, timeout=60).stdout
    num = r"([-+0-9.eE]+|inf)"
    mean = float(re.search(r"Mean error = " + num, out).group(1))
    rms = float(re.search(r"RMS error = " + num, out).group(1))
    psnr = float(re.search(r"Peak SNR = " + num, out).group(1))
    mx = float(re.search(r"Max error\s+= " + num, out).group(1))
    peak = max(1.0, float(t.max()), float(r.max()))  # OIIO ImageBufAlgo::compare: maxval starts at 1
    assert M.mae(t, r) == pytest.approx(mean, rel=2e-6)
    assert M.rmse(t, r) == pytest.approx(rms, rel=2e-6)
    assert M.max_abs_error(t, r) == pytest.approx(mx, rel=2e-6)
    assert M.psnr(t, r, peak=peak) == pytest.approx(psnr, abs=1e-4)
    assert abs(M.psnr(t, r) - psnr) > 0.5  # the peak matters here: the test does compare it


# --- CIEDE2000: Sharma, Wu, Dalal (2005), Table 1 -------------------------------------------------------

SHARMA = [  # L1, a1, b1, L2, a2, b2, dE00
    (50.0000, 2.6772, -79.7751, 50.0000, 0.0000, -82.7485, 2.0425),
    (50.0000, 3.1571, -77.2803, 50.0000, 0.0000, -82.7485, 2.8615),
    (50.0000, 2.8361, -74.0200, 50.0000, 0.0000, -82.7485, 3.4412),
    (50.0000, 0.0000, 0.0000, 50.0000, -1.0000, 2.0000, 2.3669),
    (50.0000, 2.4900, -0.0010, 50.0000, -2.4900, 0.0009, 7.1792),
    (50.0000, 2.4900, -0.0010, 50.0000, -2.4900, 0.0011, 7.2195),  # hue-angle discontinuity
    (50.0000, 2.5000, 0.0000, 73.0000, 25.0000, -18.0000, 27.1492),
    (50.0000, 2.5000, 0.0000, 61.0000, -5.0000, 29.0000, 22.8977),
    (60.2574, -34.0099, 36.2677, 60.4626, -34.1751, 39.4387, 1.2644),
    (2.0776, 0.0795, -1.1350, 0.9033, -0.0636, -0.5514, 0.9082),
]


def test_ciede2000_sharma_pairs():
    data = np.array(SHARMA)
    lab1, lab2, want = data[:, :3], data[:, 3:6], data[:, 6]
    np.testing.assert_allclose(M.delta_e_2000(lab1, lab2), want, atol=5e-5)
    np.testing.assert_allclose(M.delta_e_2000(lab2, lab1), want, atol=5e-5)  # symmetric
    # n-d: the same pairs as a (2, 5, 3) image
    np.testing.assert_allclose(M.delta_e_2000(lab1.reshape(2, 5, 3), lab2.reshape(2, 5, 3)),
                               want.reshape(2, 5), atol=5e-5)


def _lab_by_hand(rgb):
    # IEC 61966-2-1 matrix, D65 white from its chromaticity (0.3127, 0.3290), CIE 1976 L*a*b*.
    m = np.array([[0.4124, 0.3576, 0.1805], [0.2126, 0.7152, 0.0722], [0.0193, 0.1192, 0.9505]])
    x, y = 0.3127, 0.3290
    white = np.array([x / y, 1.0, (1 - x - y) / y])
    t = (rgb @ m.T) / white
    f = np.where(t > (6 / 29) ** 3, np.cbrt(t), t / (3 * (6 / 29) ** 2) + 4 / 29)
    return np.stack([116 * f[..., 1] - 16, 500 * (f[..., 0] - f[..., 1]), 200 * (f[..., 1] - f[..., 2])], -1)


def test_lab_from_linear_rec709_matches_hand_conversion():
    rgb = np.concatenate([RNG.random((50, 3)) * 2.0, [[1, 1, 1], [0, 0, 0], [0.001, 0.002, 0.0005]]])
    np.testing.assert_allclose(M.lab_from_linear_rec709(rgb), _lab_by_hand(rgb), atol=2e-3)
    np.testing.assert_allclose(M.lab_from_linear_rec709(np.ones(3))[0], 100.0, atol=1e-6)
    # negative radiance is clamped to 0 first
    np.testing.assert_allclose(M.lab_from_linear_rec709(np.array([-0.5, 0.2, 0.3])),
                               M.lab_from_linear_rec709(np.array([0.0, 0.2, 0.3])))


def test_ciede2000_reductions():
    t, r = _pair((20, 30, 3), sigma=0.03)
    de = M.ciede2000_map(t, r)
    assert de.shape == (20, 30)
    assert M.ciede2000_mean(t, r) == pytest.approx(de.mean())
    assert M.ciede2000_p95(t, r) == pytest.approx(np.percentile(de, 95))
    assert M.ciede2000_max(t, r) == pytest.approx(de.max())
    assert M.ciede2000_mean(t, r) < M.ciede2000_p95(t, r) < M.ciede2000_max(t, r)
    with pytest.raises(MetricError, match="3 colour channels"):
        M.ciede2000_mean(t[..., :2], r[..., :2])


# --- HDR-FLIP -------------------------------------------------------------------------------------------

def test_flip_identical_is_zero_and_returns_parameters():
    _, r = _pair((32, 48, 3), scale=4.0)
    m, params = M.hdr_flip_map(r, r)
    assert m.shape == (32, 48) and float(m.max()) == 0.0
    assert params["start_exposure"] <= params["stop_exposure"] and params["num_exposures"] >= 1


def test_flip_fixed_exposure_passed_and_returned():
    t, r = _pair((32, 48, 3), sigma=0.1, scale=4.0)
    m, params = M.hdr_flip_map(t, r, exposure=(-3.0, 1.0))
    assert (params["start_exposure"], params["stop_exposure"]) == (-3.0, 1.0)
    assert 0.0 < float(m.mean()) < 1.0 and float(m.min()) >= 0.0
    p = M.PairErrors(t, r, flip_exposure=(-3.0, 1.0))
    assert p.metric("hdr_flip") == pytest.approx(float(m.mean()))
    assert p.flip_parameters == params
    # more noise, more error at a fixed range
    t2 = (r + RNG.normal(0.0, 0.4, r.shape)).astype(np.float32)
    assert M.hdr_flip(t2, r, flip_exposure=(-3.0, 1.0)) > float(m.mean())
    with pytest.raises(MetricError, match="start <= stop"):
        M.hdr_flip_map(t, r, exposure=(1.0, -1.0))


def test_flip_support_radius_is_flips_own():
    # FLIP's radii at its default 67 ppd: spatial ceil(3 sqrt(0.04 / (2 pi^2)) 67) = ceil(9.05) = 10,
    # feature ceil(3 x 0.5 x 0.082 x 67) = ceil(8.24) = 9
    from ocean_ref.metrics.flip import support_radius
    assert support_radius(67.0) == 10
    assert support_radius(30.0) == max(math.ceil(3 * math.sqrt(0.04 / (2 * math.pi ** 2)) * 30), math.ceil(3 * 0.5 * 0.082 * 30))


def test_flip_on_a_region_equals_the_whole_image_there_and_needs_the_whole_support(monkeypatch):
    import ocean_ref.metrics.flip as F
    t, r = _pair((96, 160, 3), sigma=0.2, scale=4.0)
    r[40, 70] = 300.0  # a glint: the tone mapping's range and the filters' context matter
    ex = (-6.0, 2.0)
    whole, params = M.hdr_flip_map(t, r, exposure=ex)
    region = np.zeros((96, 160), bool)
    region[30:70, 50:120] = True
    region[35, 130] = True
    part, params_part = M.hdr_flip_map(t, r, exposure=ex, region=region)
    assert params_part == params
    np.testing.assert_array_equal(part[region], whole[region])  # bit for bit
    assert np.isnan(part).sum() > 0.5 * part.size  # FLIP ran on the window only
    assert (part.shape, np.isfinite(part).sum()) == ((96, 160), (40 + 20) * (81 + 20))
    # one pixel less of context changes the values at the region's edge: the radius is not too large
    monkeypatch.setattr(F, "support_radius", lambda ppd=F.FLIP_PPD: 9)
    short, _ = M.hdr_flip_map(t, r, exposure=ex, region=region)
    assert np.abs(short[region] - whole[region]).max() > 1e-6
    monkeypatch.undo()
    # the pair: a reduction over the region is exact; one that selects outside it raises
    p = M.PairErrors(t, r, flip_exposure=ex, flip_region=region)
    assert p.metric("hdr_flip", region) == float(np.mean(whole[region]))
    with pytest.raises(MetricError, match="outside the region"):
        p.metric("hdr_flip")
    # each way a region cannot be used: no fixed range, a mask of another shape, a stack of images
    for args, kw in (((t, r), {"region": region}),
                     ((t, r), {"exposure": ex, "region": region[:-1]}),
                     ((np.stack([t, t]), np.stack([r, r])), {"exposure": ex, "region": region})):
        with pytest.raises(MetricError, match="HDR-FLIP on a region needs one image"):
            M.hdr_flip_map(*args, **kw)
    from ocean_ref.metrics.flip import exposure_range
    with pytest.raises(MetricError, match="exposure range needs one image"):
        exposure_range(np.stack([r, r]))


@pytest.mark.parametrize("peak", [300.0, 1e12, 0.0])
def test_flip_exposure_range_equals_the_full_calls(peak):
    from ocean_ref.metrics.flip import exposure_range
    t, r = _pair((48, 80, 3), sigma=0.1, scale=4.0)
    if peak == 0.0:
        r[:] = 0.0  # no luminance: the guarded range (automatic_exposure), with its note
    else:
        r[10, 10] = peak  # 1e12: a range wider than FLIP_MAX_STOPS, guarded too
    _, full = M.hdr_flip_map(t, r)
    assert exposure_range(r) == full
    assert ("note" in full) == (peak != 300.0)


def test_flip_stack_uses_one_exposure_range():
    t, r = _pair((2, 16, 24, 3), sigma=0.1, scale=2.0)
    stack, params = M.hdr_flip_map(t, r, exposure=(-2.0, 0.5))
    for i in range(2):
        single, _ = M.hdr_flip_map(t[i], r[i], exposure=(-2.0, 0.5))
        np.testing.assert_allclose(stack[i], single)
    assert stack.shape == (2, 16, 24)


# HDR-FLIP of two constant images, computed independently from the published definition: the
# spatial filters sum to 1 and the edge and point detectors to 0 (FLIP pads by repeating the border),
# so on constant images the feature term vanishes and each exposure's LDR-FLIP is the colour term
# alone [Andersson et al. 2020, "FLIP: A Difference Evaluator for Alternating Images", HPG, sec. 3]:
# linear RGB -> CIE L*a*b*, Hunt-adjusted a*, b* (x 0.01 L*), HyAB distance, raised to q_c = 0.7 and
# mapped to [0, 1] with p_c = 0.4, p_t = 0.95 against the distance of green and blue, c_max. HDR-FLIP
# is the largest LDR-FLIP over exposures 2^e, each tone-mapped by ACES (Narkowicz's fit with the 0.6
# pre-exposure FLIP cancels) and clamped to [0, 1] [Andersson et al. 2021, Eurographics, sec. 3].
FLIP_WHITE = np.array([0.950428545, 1.0, 1.088900371])  # FLIP's D65 white of the L*a*b* conversion
SRGB_TO_XYZ = np.array([[0.4123908, 0.3575843, 0.1804808],  # IEC 61966-2-1 primaries, D65
                        [0.2126390, 0.7151687, 0.0721923],
                        [0.0193308, 0.1191948, 0.9505322]])
ACES = (0.6 * 0.6 * 2.51, 0.6 * 0.03, 0.0, 0.6 * 0.6 * 2.43, 0.6 * 0.59, 0.14)


def _flip_lab_hunt(rgb):
    xyz = SRGB_TO_XYZ @ rgb / FLIP_WHITE
    d = 6.0 / 29.0
    f = np.where(xyz > d ** 3, np.cbrt(xyz), xyz / (3 * d * d) + 4.0 / 29.0)
    L, a, b = 116.0 * f[1] - 16.0, 500.0 * (f[0] - f[1]), 200.0 * (f[1] - f[2])
    return np.array([L, 0.01 * L * a, 0.01 * L * b])


def _flip_colour_term(ref_rgb, test_rgb):
    def hyab(x, y):
        return abs(x[0] - y[0]) + np.hypot(x[1] - y[1], x[2] - y[2])

    cmax = hyab(_flip_lab_hunt(np.array([0.0, 1.0, 0.0])), _flip_lab_hunt(np.array([0.0, 0.0, 1.0]))) ** 0.7
    e = hyab(_flip_lab_hunt(ref_rgb), _flip_lab_hunt(test_rgb)) ** 0.7
    pc, pt = 0.4 * cmax, 0.95
    return e * pt / pc if e < pc else pt + (e - pc) / (cmax - pc) * (1.0 - pt)


def _constant_hdr_flip(ref_rgb, test_rgb, start, stop, n):
    a, b, c, d, e, f = ACES

    def tone(x):
        return np.clip((a * x * x + b * x + c) / (d * x * x + e * x + f), 0.0, 1.0)

    return max(_flip_colour_term(tone(np.asarray(ref_rgb) * 2.0 ** x), tone(np.asarray(test_rgb) * 2.0 ** x))
               for x in np.linspace(start, stop, n))


@pytest.mark.parametrize("ref_rgb, test_rgb", [
    ((0.5, 0.3, 0.2), (0.4, 0.35, 0.25)),  # a small colour shift within one exposure's range
    ((4.0, 2.0, 1.0), (3.0, 2.5, 1.5)),  # HDR values: the shortest exposure decides
    ((0.18, 0.18, 0.18), (0.2, 0.2, 0.2)),  # a grey 11 % brighter: luminance only
    ((0.05, 0.1, 0.3), (0.3, 0.1, 0.05)),  # blue against orange: the upper, compressed branch
])
def test_flip_of_constant_images_equals_the_published_colour_term(ref_rgb, test_rgb):
    shape = (40, 48, 3)
    ref = np.broadcast_to(np.asarray(ref_rgb, np.float32), shape)
    test = np.broadcast_to(np.asarray(test_rgb, np.float32), shape)
    m, params = M.hdr_flip_map(test, ref, exposure=(-3.0, 2.0), num_exposures=6)
    assert params["num_exposures"] == 6 and params["tonemapper"].lower() == "aces"
    expected = _constant_hdr_flip(ref_rgb, test_rgb, -3.0, 2.0, 6)
    assert 0.0 < expected < 1.0
    assert float(m.max() - m.min()) < 1e-5  # constant images: one value everywhere, borders included
    # FLIP runs in float32: its zero-sum edge and point filters leave a residue of ~1e-7 of the grey
    # level, which the feature exponent q_f = 1/2 lifts to ~3e-4, so E^(1 - f) differs from E by up to
    # 3e-4 |ln E| (measured: 2e-6 .. 3e-4 relative); a wrong tone mapper, exposure or constant moves it
    # by percents
    assert float(m.mean()) == pytest.approx(expected, rel=1e-3)


# --- n-d inputs, masks, NaN policy ----------------------------------------------------------------------

def test_nd_stack_equals_flattened_images():
    t, r = _pair((3, 8, 10, 3))
    flat_t, flat_r = t.reshape(1, -1, 3), r.reshape(1, -1, 3)
    for name in ("mae", "rmse", "relative_mse", "psnr", "ciede2000_mean", "ciede2000_p95"):
        assert M.compute(name, t, r) == pytest.approx(M.compute(name, flat_t, flat_r), rel=1e-12), name


def test_single_channel_and_1d():
    r = np.linspace(0.0, 1.0, 11)
    t = r + 0.05
    assert M.mae(t, r) == pytest.approx(0.05)
    assert M.mae(t.reshape(1, 11), r.reshape(1, 11)) == pytest.approx(0.05)
    with pytest.raises(MetricError, match="3 colour channels"):
        M.ciede2000_mean(t.reshape(1, 11), r.reshape(1, 11))


def test_mask_equals_subset():
    t, r = _pair((10, 12, 3))
    mask = np.zeros((10, 12), bool)
    mask[2:7, 3:9] = True
    sub_t, sub_r = t[2:7, 3:9], r[2:7, 3:9]
    for name in ("mae", "rmse", "max_abs_error", "relative_mse", "ciede2000_mean"):
        assert M.compute(name, t, r, mask=mask) == pytest.approx(M.compute(name, sub_t, sub_r)), name
    with pytest.raises(MetricError, match="selects no finite pixels"):
        M.mae(t, r, mask=np.zeros((10, 12), bool))
    with pytest.raises(MetricError, match="does not match the pixel shape"):
        M.mae(t, r, mask=np.ones((10, 11), bool))
    with pytest.raises(MetricError, match="boolean"):
        M.mae(t, r, mask=np.ones((10, 12)))


def test_shape_mismatch_is_incompatible():
    t, r = _pair((10, 12, 3))
    with pytest.raises(IncompatibleImagesError, match=r"\(10, 11, 3\)"):
        M.mae(t[:, :11], r)


def test_nan_raise_and_omit():
    t, r = _pair((10, 12, 3))
    t = t.copy()
    t[1, 2, 0] = np.nan
    t[4, 5, :] = np.inf
    r = r.copy()
    r[9, 9, 2] = -np.inf
    with pytest.raises(MetricError, match=r"test: 2 of 120 pixels are not finite \(1 with NaN, 1 with inf\), "
                                          r"first at pixel \(1, 2\)"):
        M.mae(t, r)
    good = np.ones((10, 12), bool)
    good[1, 2] = good[4, 5] = good[9, 9] = False
    for name in ("mae", "rmse", "relative_mse", "ciede2000_mean", "hdr_flip"):
        v = M.compute(name, t, r, nan_policy="omit")
        assert np.isfinite(v), name
        if name != "hdr_flip":  # FLIP filters across pixels, so only the reductions match exactly
            assert v == pytest.approx(M.compute(name, t[good][None], r[good][None])), name
    assert M.nonfinite_pixels(t, r, nan_policy="omit") == 3
    with pytest.raises(MetricError, match="nan_policy"):
        M.mae(t, r, nan_policy="ignore")


# --- noise: outside fraction and z-score ----------------------------------------------------------------

def test_outside_noise_fraction_exact_count():
    r = np.zeros((2, 5, 3))
    var = np.full(r.shape, 0.01)  # sigma 0.1, 3 sigma = 0.3
    t = r.copy()
    t[0, 0, 1] = 0.31   # outside
    t[0, 1, 2] = -0.5   # outside
    t[1, 4, 0] = 0.29   # inside
    assert M.outside_noise_fraction(t, r, variance=var) == pytest.approx(2 / 10)
    # variance of the pixel shape is broadcast over channels
    assert M.outside_noise_fraction(t, r, variance=var[..., 0]) == pytest.approx(2 / 10)
    with pytest.raises(MetricError, match="needs the variance"):
        M.outside_noise_fraction(t, r)
    with pytest.raises(MetricError, match="negative"):
        M.outside_noise_fraction(t, r, variance=-var)


def test_outside_noise_fraction_of_pure_noise():
    n = 200_000
    r = np.full((n, 1, 3), 0.5)
    sigma = 0.02
    t = r + RNG.normal(0.0, sigma, r.shape)
    expect = 1.0 - (1.0 - 0.0026998) ** 3  # P(|z| > 3) per channel, three independent channels
    got = M.outside_noise_fraction(t, r, variance=np.full(r.shape, sigma**2))
    assert got == pytest.approx(expect, abs=4 * np.sqrt(expect * (1 - expect) / n))


def test_zscore_and_relative_maps():
    t, r = _pair((6, 7, 3), sigma=0.1)
    var = RNG.uniform(0.001, 0.02, r.shape)
    var[0, 0, :] = 0.0
    t[0, 0, :] = r[0, 0, :] + np.array([0.0, 0.5, -0.5])
    p = M.PairErrors(t, r, var)
    z = p.zscore
    d = t.astype(np.float64) - r
    np.testing.assert_allclose(z[1:], d[1:] / np.sqrt(var[1:]))
    np.testing.assert_array_equal(z[0, 0], [0.0, M.ZSCORE_CLIP, -M.ZSCORE_CLIP])
    assert np.mean(p.relative**2) == pytest.approx(p.metric("relative_mse"))
    maps = p.maps()
    assert set(maps) == {"absolute", "relative", "ciede2000", "flip", "zscore"}
    assert all(m.dtype == np.float32 for m in maps.values())
    assert "zscore" not in M.PairErrors(t, r).maps()


# --- bands ----------------------------------------------------------------------------------------------

def test_incidence_angle_and_distance():
    n = np.array([[[0.0, 1.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 0.0]]])
    p = np.array([[[0.0, 0.0, 0.0], [3.0, 0.0, 0.0], [0.0, 0.0, 0.0]]])
    eye = np.array([0.0, 3.0, 3.0])
    ang = M.incidence_angle_deg(n, p, eye)
    np.testing.assert_allclose(ang[0, :2], [45.0, np.degrees(np.arccos(3 / np.sqrt(27)))])
    assert np.isnan(ang[0, 2])  # zero normal: no angle, in no band
    np.testing.assert_allclose(M.distance_from_eye(p, eye)[0], [np.sqrt(18), np.sqrt(27), np.sqrt(18)])
    # a normal facing away from the eye is at 90 degrees, as the shader's clamped cosine max(-I.N, 0)
    # treats it (|N.V| would mirror it to the front, 45 degrees)
    assert M.incidence_angle_deg(-n[:, :1], p[:, :1], eye)[0, 0] == pytest.approx(90.0)
    assert M.incidence_angle_deg(np.array([[[0.0, -0.1, 1.0]]]), np.zeros((1, 1, 3)), [0.0, 0.0, 5.0])[0, 0] \
        == pytest.approx(np.degrees(np.arccos(1.0 / np.sqrt(1.01))))  # facing the eye: the plain angle


def test_band_table_known_errors():
    h, w = 4, 10
    ref = np.full((h, w, 3), 0.25)
    dist = np.tile(np.arange(w, dtype=float), (h, 1))  # columns 0..9 m
    err = np.where(dist < 5, 0.01, 0.1)[..., None]     # near: 0.01, far: 0.1
    test = ref + err
    ang = np.full((h, w), 80.0)
    ang[0, 0] = np.nan
    pair = M.PairErrors(test, ref)
    rows = M.band_table(pair, {"distance_m": (dist, [0, 5, 9]), "incidence_deg": (ang, [0, 45, 90])},
                        metrics=("mae", "rmse"))
    near, far, low, high = rows
    assert (near["pixels"], far["pixels"]) == (20, 20)  # last band includes its upper edge (9)
    assert near["mae"] == pytest.approx(0.01) and far["mae"] == pytest.approx(0.1)
    assert near["fraction"] == pytest.approx(0.5)
    assert low["pixels"] == 0 and low["mae"] is None  # empty band: None, not NaN
    assert high["pixels"] == 39
    mask = dist >= 5
    rows = M.band_table(pair, {"distance_m": (dist, [0, 5, 9])}, metrics=("mae",), mask=mask)
    assert rows[0]["pixels"] == 0 and rows[1]["mae"] == pytest.approx(0.1)
    with pytest.raises(MetricError, match="strictly increasing"):
        M.band_table(pair, {"d": (dist, [0, 5, 5])})
    with pytest.raises(MetricError, match="does not match the pixel shape"):
        M.band_table(pair, {"d": (dist[:, :5], [0, 5])})


def test_compute_all_applicable_and_deterministic():
    t, r = _pair((16, 20, 3))
    a = M.compute_all(M.PairErrors(t, r, np.full(r.shape, 1e-3)))
    b = M.compute_all(M.PairErrors(t, r, np.full(r.shape, 1e-3)))
    assert a == b and set(a) == set(M.METRIC_NAMES)
    assert "outside_noise_fraction" not in M.compute_all(M.PairErrors(t, r))
    assert set(M.compute_all(M.PairErrors(t[..., 0], r[..., 0]))) == {
        "mae", "rmse", "max_abs_error", "relative_mse", "psnr", "nonfinite_pixels"}
