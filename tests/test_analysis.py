"""The judge's numeric analyses against independent computations and known answers (no GL, no Mitsuba)."""

from __future__ import annotations

import numpy as np
import pytest

from ocean_ref.analysis import deep, fog, fresnel, optimum, whitecap
from ocean_ref.errors import UsageError

N_WATER = 1.333


def fresnel_sin_tan(theta_i: np.ndarray, n: float) -> np.ndarray:
    """The thesis' form of the Fresnel equations (docs/design.md §3), with Snell for theta_t: an independent
    formula."""
    theta_t = np.arcsin(np.sin(theta_i) / n)
    rs = np.sin(theta_i - theta_t) / np.sin(theta_i + theta_t)
    rp = np.tan(theta_i - theta_t) / np.tan(theta_i + theta_t)
    return 0.5 * (rs ** 2 + rp ** 2)


def brute_force_fit(weighting: str, n: float):
    """Best p by exhaustive grid search, the hemisphere integrated by the midpoint rule in theta."""
    m = 20000
    th = (np.arange(m) + 0.5) * (np.pi / 2) / m  # midpoints in theta (not mu, not Gauss nodes)
    jac = np.sin(th)  # d omega = sin(theta) d theta d phi
    w = jac if weighting == "solid_angle" else jac * np.cos(th)
    w = w / w.sum()
    F = fresnel_sin_tan(th, n)
    ps = np.arange(4.0, 6.5, 0.0005)  # brackets both optima (~5.28, ~4.96)
    one_minus = 1.0 - np.cos(th)
    # sum_j w_j ((1-cos)^p - F)^2 for every p, in chunks to bound memory
    errs = np.concatenate([((one_minus[None, :] ** ps[i:i + 500, None] - F) ** 2 * w).sum(1)
                           for i in range(0, ps.size, 500)])
    k = int(np.argmin(errs))
    d_s = one_minus ** 5.0 - F
    return ps[k], np.sqrt(errs[k]), np.sqrt(np.sum(w * d_s ** 2)), float(np.sum(w * F))


def test_exact_fresnel_matches_sin_tan_form_and_limits():
    th = np.linspace(1e-3, np.pi / 2 - 1e-3, 500)
    np.testing.assert_allclose(fresnel.fresnel_exact(np.cos(th), N_WATER), fresnel_sin_tan(th, N_WATER),
                               rtol=1e-10, atol=1e-13)
    f0 = ((N_WATER - 1) / (N_WATER + 1)) ** 2
    assert fresnel.fresnel_exact(1.0, N_WATER) == pytest.approx(f0, rel=1e-12)
    assert fresnel.fresnel_exact(0.0, N_WATER) == pytest.approx(1.0, abs=1e-12)
    # the measured Mitsuba values of docs/renderer-notes.md §4 (mi.fresnel, eta = 1.333/1.000277)
    np.testing.assert_allclose(fresnel.fresnel_exact([1, .7, .4, .2, .05], 1.333 / 1.000277),
                               [0.020334, 0.028369, 0.097832, 0.298009, 0.732329], atol=1e-6)
    assert fresnel.fresnel_schlick(1.0, N_WATER) == pytest.approx(f0)
    assert fresnel.fresnel_schlick(0.0, N_WATER) == pytest.approx(1.0)
    assert fresnel.fresnel_power(0.5, 2.0) == pytest.approx(0.25)


@pytest.mark.parametrize("weighting", ["solid_angle", "cosine"])
def test_hemisphere_fit_agrees_with_brute_force(weighting):
    fit = fresnel.fit_power_exponent(weighting=weighting, n=N_WATER, p_scene=5.0)
    p_bf, rms_bf, rms5_bf, meanF_bf = brute_force_fit(weighting, N_WATER)
    assert fit.p_best == pytest.approx(p_bf, abs=1e-3)
    assert fit.rms_best == pytest.approx(rms_bf, rel=1e-4)
    assert fit.rms_scene == pytest.approx(rms5_bf, rel=1e-4)
    assert fit.mean_f_exact == pytest.approx(meanF_bf, rel=1e-5)
    # the optimum is not worse than the scene's p = 5, nor than its neighbours
    assert fit.rms_best <= fit.rms_scene
    for dp in (-0.01, 0.01):
        mu, w = fresnel.hemisphere_nodes(weighting)
        assert fresnel.power_error(mu, w, fit.p_best + dp, N_WATER) > fit.rms_best ** 2


def test_hemisphere_means_have_closed_forms():
    # E_solid_angle[mu^k] = 1/(k+1), E_cosine[mu^k] = 2/(k+2): Gauss-Legendre is exact for polynomials
    for wg, ref in (("solid_angle", lambda k: 1 / (k + 1)), ("cosine", lambda k: 2 / (k + 2))):
        mu, w = fresnel.hemisphere_nodes(wg)
        for k in range(6):
            assert np.sum(w * mu ** k) == pytest.approx(ref(k), rel=1e-12)


def test_view_fit_single_angle_has_exact_solution():
    # all pixels at one incidence angle: (1 - mu0)^p = F(mu0) exactly at p = log F / log(1 - mu0)
    mu0 = 0.3
    fit = fresnel.fit_power_exponent(np.full(1000, mu0), n=N_WATER)
    p_exact = np.log(fresnel.fresnel_exact(mu0, N_WATER)) / np.log(1 - mu0)
    assert fit.p_best == pytest.approx(p_exact, rel=1e-5)
    assert fit.rms_best < 1e-6


def test_view_fit_weights_equal_repeated_samples():
    rng = np.random.default_rng(3)
    mu = rng.uniform(0.02, 0.9, 50)
    counts = rng.integers(1, 6, 50)
    a = fresnel.fit_power_exponent(mu, counts, n=N_WATER)
    b = fresnel.fit_power_exponent(np.repeat(mu, counts), n=N_WATER)
    assert a.p_best == pytest.approx(b.p_best, rel=1e-6)
    assert a.rms_best == pytest.approx(b.rms_best, rel=1e-6)
    with pytest.raises(UsageError):
        fresnel.fit_power_exponent(mu, counts[:3])
    with pytest.raises(UsageError):
        fresnel.fit_power_exponent(weighting="uniform")


def test_incidence_cosines_on_a_flat_plane():
    h = 5.0
    x = np.linspace(0.0, 100.0, 12).reshape(3, 4)
    P = np.stack([x, np.zeros_like(x), np.zeros_like(x)], -1)
    N = np.zeros_like(P)
    N[..., 1] = 1.0
    c = fresnel.incidence_cosines(P, N, (0.0, h, 0.0))
    np.testing.assert_allclose(c, (h / np.hypot(h, x)).ravel(), rtol=1e-12)
    edges, counts = fresnel.angle_histogram(c, 1.0)
    assert counts.sum() == c.size and edges[-1] == 90.0


def test_monahan_coverage_values():
    # W = 3.84e-6 U^3.41 (Monahan & O'Muircheartaigh 1980), values worked out by hand
    assert whitecap.monahan_coverage(10.0) == pytest.approx(3.84e-6 * 2570.3958, rel=1e-6)  # 0.98 %
    assert whitecap.monahan_coverage(8.0) == pytest.approx(3.84e-6 * np.exp(3.41 * np.log(8.0)), rel=1e-12)
    assert float(whitecap.monahan_coverage(8.0)) == pytest.approx(0.004610, rel=1e-3)
    assert whitecap.monahan_coverage(0.0) == 0.0
    assert whitecap.monahan_coverage(60.0) == 1.0  # saturates near 38.7 m/s
    # doubling the wind multiplies the coverage by 2^3.41
    assert whitecap.monahan_coverage(14.0) / whitecap.monahan_coverage(7.0) == pytest.approx(2 ** 3.41)
    with pytest.raises(UsageError):
        whitecap.monahan_coverage(-1.0)


def test_mask_statistics():
    a = np.zeros((4, 5), bool)
    b = np.zeros((4, 5), bool)
    a[0, :4] = True  # 4 px
    b[0, 2:] = True  # 3 px, 2 shared
    assert whitecap.iou(a, b) == pytest.approx(2 / 5)
    assert whitecap.coverage(a) == pytest.approx(4 / 20)
    valid = np.zeros((4, 5), bool)
    valid[0] = True
    assert whitecap.coverage(a, valid) == pytest.approx(4 / 5)
    assert whitecap.iou(np.zeros_like(a), np.zeros_like(a)) == 1.0
    score = np.arange(20.0).reshape(4, 5)
    m, thr = whitecap.mask_at_coverage(score, 0.25)
    assert m.sum() == 5 and thr == 15.0 and m[3].all()
    m, thr = whitecap.mask_at_coverage(score, 0.0)
    assert not m.any() and thr == np.inf


def _synthetic_fog(c, rho, noise, seed=0):
    rng = np.random.default_rng(seed)
    d = rng.uniform(5.0, 3000.0, (60, 80))
    L = rng.uniform(0.0, 1.5, (60, 80, 3))
    obs = fog.apply_exp2_fog(L, d, c, rho) + rng.normal(0.0, noise, L.shape)
    return L, obs, d


def test_fog_fit_recovers_synthetic_parameters_exactly():
    c, rho = (0.71, 0.76, 0.83), 0.0009
    L, obs, d = _synthetic_fog(c, rho, 0.0)
    fit = fog.fit_exp2_fog(L, obs, d, given=((0.8, 0.8, 0.8), 0.0006))
    assert fit.density == pytest.approx(rho, rel=1e-6)
    np.testing.assert_allclose(fit.colour, c, rtol=1e-6)
    assert fit.rms < 1e-8 and fit.rms_given > 1e-2
    assert fit.identifiable and fit.n_pixels == d.size


def test_fog_fit_with_noise_and_mask():
    c, rho = (0.5, 0.6, 0.9), 0.002
    L, obs, d = _synthetic_fog(c, rho, 0.01, seed=1)
    mask = np.ones(d.shape, bool)
    mask[:, :10] = False
    obs[:, :10] = 100.0  # masked pixels must not count
    fit = fog.fit_exp2_fog(L, obs, d, mask=mask)
    assert fit.density == pytest.approx(rho, rel=0.02)
    np.testing.assert_allclose(fit.colour, c, atol=0.01)
    assert fit.rms == pytest.approx(0.01, rel=0.05)  # the residual is the noise
    # a fog toward a darker colour than the scene: the fitted colour stays >= 0 (clipped per channel)
    dark = fog.fit_exp2_fog(L, fog.apply_exp2_fog(L, d, (0.0, 0.0, 0.3), rho), d)
    assert min(dark.colour) >= 0.0 and dark.colour[2] == pytest.approx(0.3, rel=1e-6)
    assert dark.density == pytest.approx(rho, rel=1e-6)
    with pytest.raises(UsageError):
        fog.fit_exp2_fog(L, obs[..., :2], d)
    with pytest.raises(UsageError):
        fog.fit_exp2_fog(L, obs, d, mask=np.zeros(d.shape, bool))


# --- fits that are optima (issue 10, item 7) ---------------------------------------------------------------


def test_minimise_positive_global_minimum_widening_and_bound():
    # two valleys in log x (at x = 0.01, depth 1, and x = 100, depth 2): the deeper one wins wherever the
    # scan starts, and a minimum outside the first interval is reached by widening
    def two_valleys(x):
        t = np.log10(x)
        return -np.exp(-(t + 2) ** 2 / 0.1) - 2.0 * np.exp(-(t - 2) ** 2 / 0.1)

    m = optimum.minimise_positive(two_valleys, (1e-3, 1e3))
    assert m.x == pytest.approx(100.0, rel=1e-6) and m.at_bound is None
    m = optimum.minimise_positive(two_valleys, (1.0, 10.0), limits=(1e-3, 1e4))
    assert m.x == pytest.approx(100.0, rel=1e-6) and m.at_bound is None and m.searched[1] > 100.0
    # an interior minimum is not widened past (only an edge is), and is refined, not the grid point
    m = optimum.minimise_positive(two_valleys, (1e-3, 0.5), limits=(1e-3, 1e4))
    assert m.x == pytest.approx(0.01, rel=1e-6) and m.searched == (1e-3, 0.5)
    m = optimum.minimise_positive(lambda x: 1.0 / x, (1.0, 10.0), limits=(0.5, 300.0))
    assert m.at_bound == "upper" and m.x == pytest.approx(300.0) and m.searched == (1.0, 300.0)
    m = optimum.minimise_positive(lambda x: x, (1.0, 10.0), limits=(0.5, 300.0))
    assert m.at_bound == "lower" and m.x == pytest.approx(0.5)
    # a given value is a candidate: a spike the grid misses is still found when it is given
    spike = lambda x: -1.0 if abs(x - 3.14159) < 1e-9 else 0.0  # noqa: E731
    assert optimum.minimise_positive(spike, (1.0, 10.0), given=(3.14159,)).x == 3.14159


def test_fresnel_fit_widens_its_range_and_reports_a_bound():
    mu = np.linspace(0.05, 0.95, 50)
    ref = fresnel.fit_power_exponent(mu, weighting="view")
    assert 1.0 < ref.p_best < 20.0 and ref.at_bound is None
    # an interval below the optimum: widened until the optimum is inside it
    lo = fresnel.fit_power_exponent(mu, weighting="view", p_range=(0.1, 1.0))
    assert lo.p_best == pytest.approx(ref.p_best, rel=1e-5) and lo.at_bound is None
    # no room to widen: "at bound", never passed off as an optimum
    stuck = fresnel.fit_power_exponent(mu, weighting="view", p_range=(0.1, 1.0), p_limits=(0.1, 1.0))
    assert stuck.at_bound == "upper" and stuck.p_best == pytest.approx(1.0)
    # the scene's p is a candidate: the best p never loses to it, also when the scene's p is the optimum
    for p_scene in (ref.p_best, 5.0, 40.0, 0.2):
        f = fresnel.fit_power_exponent(mu, weighting="view", p_scene=p_scene)
        assert f.rms_best <= f.rms_scene + 1e-15


def test_fog_fit_is_never_worse_than_the_given_fog():
    c, rho = (0.5, 0.6, 0.9), 0.002
    L, obs, d = _synthetic_fog(c, rho, 0.02, seed=3)
    for given in (((0.5, 0.6, 0.9), 0.002), ((0.2, 0.2, 0.2), 0.0005), ((1.0, 1.0, 1.0), 0.01)):
        fit = fog.fit_exp2_fog(L, obs, d, given=given, density_range=(0.0015, 0.003))
        assert fit.rms <= fit.rms_given + 1e-15, given
    # the given fog is the optimum of the data: the fit finds it (noise-free) and is not worse
    exact = fog.fit_exp2_fog(L, fog.apply_exp2_fog(L, d, c, rho), d, given=(c, rho), density_range=(1e-3, 1e-2))
    assert exact.rms <= exact.rms_given and exact.density == pytest.approx(rho, rel=1e-6)


def test_fog_fit_outside_its_first_range_widens_or_reports_the_bound():
    c, rho = (0.71, 0.76, 0.83), 0.0009
    L, obs, d = _synthetic_fog(c, rho, 0.0)
    # the optimum 30x above the first interval: recovered by widening
    fit = fog.fit_exp2_fog(L, obs, d, density_range=(1e-6, 3e-5), density_limits=(1e-9, 1.0))
    assert fit.density == pytest.approx(rho, rel=1e-6) and fit.at_bound is None
    assert fit.searched[0] <= rho <= fit.searched[1]
    np.testing.assert_allclose(fit.colour, c, rtol=1e-6)
    # no room: reported at the bound
    stuck = fog.fit_exp2_fog(L, obs, d, density_range=(1e-6, 3e-5))
    assert stuck.at_bound == "upper" and stuck.density == pytest.approx(3e-5)
    # a fog too weak to be seen (distances << 1 / rho): the density runs to the lower limit, reported
    near = d / 1e4
    weak = fog.fit_exp2_fog(L, fog.apply_exp2_fog(L, near, c, 1e-4), near, density_range=(1e-5, 1e-3),
                            density_limits=(1e-8, 1e-3))
    assert weak.at_bound in ("lower", None) and weak.rms < 1e-6


def _deep_case(C_true, seed=0, n=4000):
    rng = np.random.default_rng(seed)
    C0 = np.array([0.02, 0.08, 0.12])
    T = rng.uniform(0.3, 0.98, n)
    A = rng.uniform(0.0, 0.5, (n, 3))  # the reflected part, the same in both renders
    sig = np.where(rng.random((n, 1)) < 0.02, 2.0, 0.005) * np.ones((1, 3))  # 2 % glint pixels, 400x noise
    E = A + T[:, None] * C0
    M = A + T[:, None] * np.asarray(C_true) + rng.normal(0.0, 1.0, (n, 3)) * sig
    return C0, T, E, M, sig ** 2


def test_deep_fit_recovers_a_known_colour_and_reports_the_bound():
    C_true = (0.105, 0.115, 0.150)
    C0, T, E, M, var = _deep_case(C_true)
    fit = deep.fit_constant_colour(C0, T, E, M, deep.variance_weights(var))
    np.testing.assert_allclose(fit.colour, C_true, atol=1e-3)  # the weighted mean ignores the glint noise
    assert fit.rms < fit.rms_given and fit.at_bound == (False, False, False)
    plain = deep.fit_constant_colour(C0, T, E, M)
    assert np.max(np.abs(np.subtract(plain.colour, C_true))) > 3e-3  # equal weights: the glints decide
    # noise-free: exact; the scene's own colour as the truth: the fit returns it
    exact = deep.fit_constant_colour(C0, T, E, E + T[:, None] * (np.asarray(C_true) - C0))
    np.testing.assert_allclose(exact.colour, C_true, rtol=1e-12)
    same = deep.fit_constant_colour(C0, T, E, E)
    np.testing.assert_allclose(same.colour, C0, rtol=1e-12)
    assert same.rms <= same.rms_given + 1e-15
    # a medium darker than any colour in one channel: clipped at 0 and reported
    dark = deep.fit_constant_colour(C0, T, E, E - T[:, None] * np.array([0.0, 0.0, 0.5]))
    assert dark.colour[2] == 0.0 and dark.at_bound == (False, False, True)
    with pytest.raises(UsageError):
        deep.fit_constant_colour(C0, T[:10], E, M)


def test_refit_intervals_of_a_linear_fit_are_its_standard_error():
    # the mean of K passes: the jackknife of a linear statistic is exactly the batch-means interval
    from ocean_ref.metrics.intervals import from_passes

    rng = np.random.default_rng(7)
    x = rng.normal(1.0, 0.1, (16, 2))
    iv = optimum.refit_intervals(lambda keep: x[keep].mean(0), 16)
    for k in range(2):
        ref = from_passes(x[:, k])
        assert iv[k].value == pytest.approx(ref.value) and iv[k].half_width == pytest.approx(ref.half_width)
