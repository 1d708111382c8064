"""Intervals from independent passes (ocean_ref.metrics.intervals): known answers and coverage."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest
from scipy import stats

from ocean_ref.metrics import intervals as I


def test_batch_means_known_answer():
    x = np.array([1.0, 1.2, 0.9, 1.1, 1.0, 0.8, 1.05, 0.95])
    iv = I.from_passes(x)
    want = stats.t.ppf(0.975, 7) * np.std(x, ddof=1) / math.sqrt(8)
    assert iv.value == pytest.approx(1.0) and iv.half_width == pytest.approx(want, rel=1e-12)
    assert iv.n_passes == 8 and iv.resolved() and iv.lo < 1.0 < iv.hi


def test_weighted_batch_means_equal_pooled_samples_for_equal_weights():
    x = np.arange(6.0)
    a, b = I.from_passes(x), I.from_passes(x, weights=np.full(6, 4.0))
    assert a.value == b.value and a.half_width == pytest.approx(b.half_width, rel=1e-12)


def test_one_pass_has_no_interval():
    iv = I.from_passes([3.0])
    assert math.isinf(iv.half_width) and not iv.resolved()


def test_jackknife_of_a_mean_is_batch_means():
    """For the mean, leave-one-out jackknife variance equals s^2 / K exactly."""
    rng = np.random.default_rng(1)
    x = rng.normal(2.0, 0.5, 16)
    jk = I.jackknife_passes(lambda keep: float(np.mean(x[keep])), 16)
    bm = I.from_passes(x)
    assert jk.value == pytest.approx(bm.value) and jk.half_width == pytest.approx(bm.half_width, rel=1e-10)


@pytest.mark.parametrize("groups", [16, 8])
def test_jackknife_coverage_of_a_nonlinear_statistic(groups):
    """sqrt(mean of squares) of 16 Gaussian passes: the 95 % interval covers the truth ~95 % of the time
    (2000 repetitions: the binomial 99.9 % range of the coverage is 93.3 .. 96.5 %; the jackknife is
    slightly conservative or liberal for small G, so the band checked is 92 .. 98 %)."""
    rng = np.random.default_rng(7)
    mu, sd, K = 1.0, 0.3, 16
    truth = math.sqrt(mu ** 2 + sd ** 2)
    hits = 0
    for _ in range(2000):
        x = rng.normal(mu, sd, K)
        iv = I.jackknife_passes(lambda keep: float(np.sqrt(np.mean(x[keep] ** 2))), K, groups)
        hits += iv.lo <= truth <= iv.hi
    assert 0.92 <= hits / 2000 <= 0.98


def test_passes_to_resolve_scales_as_one_over_sqrt_passes():
    iv = I.Interval(1.0, 0.4, 16, "test", spp=64)  # relative 0.4: twice the 0.2 limit
    assert not iv.resolved() and iv.passes_to_resolve() == 64 and iv.spp_to_resolve() == 256
    assert iv.passes_to_resolve(0.05) == 16 * 64
    assert I.Interval(1.0, 0.1, 16, "test").passes_to_resolve() == 16  # resolved: as many as there are
    assert I.Interval(0.0, 0.1, 16, "test").passes_to_resolve() is None  # a noisy zero: no estimate
    assert I.Interval.exact(0.0).resolved() and I.Interval.exact(0.0).relative == 0.0


def test_text_marks_unresolved_numbers():
    assert I.Interval(0.5, 0.01, 16, "t").text() == "0.5 ± 0.01"
    t = I.Interval(0.5, 0.2, 16, "t", spp=64).text()
    assert "unresolved" in t and "256 spp" in t
    assert I.Interval.exact(0.25).text() == "0.25"


def test_sqrt_maps_endpoints():
    iv = I.Interval(4.0, 1.0, 8, "m").sqrt()
    assert iv.value == 2.0 and iv.half_width == pytest.approx(2.0 - math.sqrt(3.0))
    neg = I.Interval(0.01, 0.05, 8, "m").sqrt()  # the interval reaches below 0: lower end 0
    assert neg.value == pytest.approx(0.1) and neg.half_width == pytest.approx(math.sqrt(0.06) - 0.1)


def test_agreement_of_independent_intervals():
    """agrees_with is allowed_difference's bound: two half-widths of 0.3 from 8 passes (t_7 times the
    standard error) allow t_14(0.975) sqrt(2) 0.3 / t_7(0.975) = 0.385, and 0.534 for 5 comparisons."""
    a = I.Interval(1.0, 0.3, 8, "m")
    allowed = stats.t.ppf(0.975, 14) * math.sqrt(2) * 0.3 / stats.t.ppf(0.975, 7)
    assert I.allowed_difference(a, a) == pytest.approx(allowed, rel=1e-12)
    assert a.agrees_with(I.Interval(1.38, 0.3, 8, "m")) and not a.agrees_with(I.Interval(1.39, 0.3, 8, "m"))
    assert a.agrees_with(I.Interval(1.53, 0.3, 8, "m"), comparisons=5)
    assert not a.agrees_with(I.Interval(1.54, 0.3, 8, "m"), comparisons=5)


def test_pass_groups_partition():
    gs = I.pass_groups(10, 4)
    assert [g.size for g in gs] == [3, 3, 2, 2] and np.array_equal(np.concatenate(gs), np.arange(10))


def test_interval_record_round_trip_through_metrics_json():
    """An interval read back from metrics.json (non-finite numbers written as strings) is the same
    interval: the infinite half-width of a jackknife over 2 passes prints as unresolved, not a crash."""
    from ocean_ref.experiments.write import clean

    for iv in (I.Interval(0.044, math.inf, 2, "jackknife", spp=2), I.Interval(0.5, 0.01, 16, "m", spp=64),
               I.Interval.exact(0.25)):
        back = json.loads(json.dumps(clean(iv.to_dict())))  # as metrics.json is written
        again = I.Interval.from_dict(back, spp=iv.spp)
        assert again == iv and again.text() == iv.text()
    assert "unresolved" in I.Interval.from_dict({"value": 0.044, "half_width": "inf", "n_passes": 2,
                                                 "method": "j"}, spp=2).text()


def test_combine_of_a_stack_equals_combine_of_the_passes():
    rng = np.random.default_rng(3)
    means = [rng.random((12, 20, 3)).astype(np.float32) for _ in range(7)]
    counts = [1, 2, 1, 3, 1, 1, 2]
    mask = rng.random((12, 20)) < 0.6
    for keep in (None, [0, 2, 3, 6]):
        direct = I.combine(means, counts, keep)
        np.testing.assert_allclose(I.combine(I.stack_passes(means), counts, keep), direct, rtol=1e-14)
        np.testing.assert_allclose(I.combine(I.stack_passes(means, mask), counts, keep), direct[mask], rtol=1e-14)
    idx = [0, 2, 3, 6]  # by hand: sum n_k x_k / sum n_k over the kept passes
    n = np.array([counts[k] for k in idx], np.float64)
    hand = sum(n_k * means[k].astype(np.float64) for n_k, k in zip(n, idx, strict=True)) / n.sum()
    np.testing.assert_allclose(I.combine(means, counts, idx), hand, rtol=1e-14)


def test_leave_one_out_unbiased_mse_equals_the_u_statistic_without_that_pass():
    from ocean_ref.metrics.passes import _diffs, error_intervals, unbiased_mse
    rng = np.random.default_rng(4)
    K, shape = 9, (10, 14, 3)
    counts = [1, 2, 1, 1, 3, 1, 2, 1, 1]
    ref = [rng.normal(1.0, 0.3, shape).astype(np.float32) for _ in range(K)]
    test = [(r + 0.05 + rng.normal(0.0, 0.1, shape)).astype(np.float32) for r in ref]
    mask = rng.random(shape[:2]) < 0.7
    d = _diffs(test, None, ref, mask)
    loo = [unbiased_mse(np.delete(d, k, 0), [c for j, c in enumerate(counts) if j != k]) for k in range(K)]
    direct = I.jackknife(unbiased_mse(d, counts), loo, K)
    iv = error_intervals(test, None, ref, counts, mask)["mse_unbiased"]
    assert iv.value == pytest.approx(direct.value, rel=1e-12)
    assert iv.half_width == pytest.approx(direct.half_width, rel=1e-9)
    # the selection by flat index equals the boolean one, in float64
    np.testing.assert_array_equal(d, np.stack([t.astype(np.float64)[mask] for t in test])
                                  - np.stack([r.astype(np.float64)[mask] for r in ref]))


def test_allowed_difference_known_answers_and_coverage():
    # equal dof and widths: the difference's dof is 2 nu (Welch-Satterthwaite), standard error sqrt 2 s
    nu, s = 7, 0.01
    a = I.Interval(1.0, I.t_quantile(nu) * s, 16, "jackknife over 8 groups", dof=nu)
    b = I.Interval(1.0, I.t_quantile(nu) * s, 16, "jackknife over 8 groups", dof=nu)
    assert I.allowed_difference(a, b) == pytest.approx(stats.t.ppf(0.975, 2 * nu) * math.sqrt(2) * s)
    assert I.allowed_difference(a, b, 10) == pytest.approx(stats.t.ppf(1 - 0.025 / 10, 2 * nu) * math.sqrt(2) * s)
    # an exact number adds nothing: the bound is the other's t at its own dof
    e = I.Interval.exact(1.0)
    assert I.allowed_difference(a, e) == pytest.approx(a.half_width)
    assert I.allowed_difference(e, e) == 0.0
    assert I.allowed_difference(a, I.Interval(1.0, math.inf, 2, "one pass")) == math.inf
    # coverage: jackknife intervals over 8 groups of two independent estimates, 12 compared at once
    rng = np.random.default_rng(7)
    m, trials, misses = 12, 400, 0
    for _ in range(trials):
        ivs = []
        for _side in range(2):
            x = rng.standard_t(3, size=(m, 8))  # heavy-ish tails, as pass groups of a glinting sea
            ivs.append([I.from_passes(row, method="batch means") for row in x])
        misses += any(abs(p.value - q.value) > I.allowed_difference(p, q, m) for p, q in zip(*ivs, strict=True))
    assert misses / trials <= 0.05 + 3 * math.sqrt(0.05 * 0.95 / trials)  # the family-wise level


def _blurred_abs_error(radius):
    """A per-pixel map whose values share their inputs with the pixels within ``radius`` (as FLIP's
    filters make them), edges clamped."""
    from scipy import ndimage

    return lambda t, r: ndimage.uniform_filter(np.abs(np.asarray(t) - np.asarray(r)).mean(-1),
                                               size=2 * radius + 1, mode="nearest")


def _blur_case(rng, K=8, H=48, W=64):
    mask = np.ones((H, W), bool)
    mask[:10, :20] = False  # a hole: only the masked pixels count
    test = np.full((H, W, 3), 1.1)
    return mask, test, [1.0 + rng.normal(0.0, 0.05, (H, W, 3)) for _ in range(K)]


def test_tiled_jackknife_with_the_whole_image_as_neighbourhood_is_the_grouped_jackknife():
    """sum_t Cov(S_t, N_t) with N_t the whole image is Var(sum_t S_t): the grouped jackknife of the
    image mean, recomputed whole with each group of passes left out (every tile evaluated, context
    enough for the map's reach, clamped edges as the crops replicate them)."""
    from ocean_ref.metrics.passes import tiled_jackknife

    rng = np.random.default_rng(5)
    fmap = _blurred_abs_error(3)
    mask, test, ref = _blur_case(rng, K=16)
    counts = [1, 2] * 8
    full = float(np.mean(fmap(test, I.combine(ref, counts))[mask]))
    iv = tiled_jackknife(fmap, full, None, test, ref, counts, mask, np.ones(mask.shape), pad=3, neighbour=64)
    whole = I.jackknife_passes(lambda keep: float(np.mean(fmap(test, I.combine(ref, counts, keep))[mask])),
                               16, I.JACKKNIFE_GROUPS)
    assert iv.value == full and iv.dof == whole.dof == I.JACKKNIFE_GROUPS - 1
    assert iv.half_width == pytest.approx(whole.half_width, rel=1e-9)


def test_tiled_jackknife_counts_the_covariance_of_neighbouring_tiles():
    """A map that spreads each pixel's noise over 8 pixels around it: with the neighbourhoods its
    interval is calibrated (seed SD / rms stated standard error within 0.85 .. 1.15; 150 seeds put
    the ratio's own 95 % range at about 0.89 .. 1.11), while the tiles' variances alone state it too
    narrow (the ratio measured 1.33: above 1.15)."""
    from ocean_ref.metrics.passes import tiled_jackknife

    R, K = 8, 8
    fmap = _blurred_abs_error(R)
    rng = np.random.default_rng(11)
    values, se = [], {0: [], 2 * R: []}
    for _ in range(150):
        mask, test, ref = _blur_case(rng, K)
        full = float(np.mean(fmap(test, I.combine(ref, [1] * K))[mask]))
        values.append(full)
        for nb in se:
            se[nb].append(tiled_jackknife(fmap, full, None, test, ref, [1] * K, mask, np.ones(mask.shape),
                                          pad=R, neighbour=nb).standard_error)
    ratio = {nb: float(np.std(values, ddof=1) / np.sqrt(np.mean(np.square(s)))) for nb, s in se.items()}
    assert 0.85 <= ratio[2 * R] <= 1.15, ratio
    assert ratio[0] > 1.15, ratio


def test_tiled_jackknife_never_states_a_negative_variance():
    """Where the tiles' covariances with their neighbourhoods sum to a negative variance, the interval
    is the tiles' variances alone (conservative; never a NaN or a zero half-width), and says so. The
    map here sets each crop's neighbourhood ring to minus twice its tile's mean error (N = S - 2 S
    n_ring / n_tile < 0 for every tile, corners included), the tile itself to the error: the same
    tile sums as the map with no neighbourhood."""
    from ocean_ref.metrics.passes import TILE, tiled_jackknife

    nb = 4
    s = TILE + 2 * nb  # the crops' side (no context pad)

    def fmap(t, r):
        e = np.abs(np.asarray(t) - np.asarray(r)).mean(-1)
        if e.shape[0] % s or e.shape[1] % s:  # the crops of the run without a neighbourhood: the error
            return e
        blocks = e.reshape(e.shape[0] // s, s, e.shape[1] // s, s)
        centre = blocks[:, nb:nb + TILE, :, nb:nb + TILE].mean(axis=(1, 3), keepdims=True)
        out = np.broadcast_to(-2.0 * centre, blocks.shape).copy()
        out[:, nb:nb + TILE, :, nb:nb + TILE] = blocks[:, nb:nb + TILE, :, nb:nb + TILE]
        return out.reshape(e.shape)

    rng = np.random.default_rng(2)
    mask, test, ref = _blur_case(rng)
    args = (None, test, ref, [1] * len(ref), mask, np.ones(mask.shape))
    iv = tiled_jackknife(fmap, 0.1, *args, neighbour=nb)
    alone = tiled_jackknife(fmap, 0.1, *args)
    assert "not positive: tile variances alone" in iv.method
    assert np.isfinite(iv.half_width) and iv.half_width > 0
    assert iv.half_width == pytest.approx(alone.half_width, rel=1e-12)
