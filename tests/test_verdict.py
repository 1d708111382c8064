"""A judge you can quote: intervals that hold from seed to seed, an error free of the reference's noise,
convergence by target, and a control verdict that does not depend on the sky's scale.

Mitsuba at 64x36 (the suite's size for Monte Carlo tests)."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from ocean_ref.experiments import run_compare
from ocean_ref.metrics import intervals as I

ROOT = Path(__file__).resolve().parents[1]
DEFAULT_SCENE = ROOT / "scenes" / "gerstner_perlin.toml"
SMALL = (64, 36)
HEADLINES = ("rmse_unbiased", "mae", "ciede2000_mean", "hdr_flip")


def _interval(rec: dict) -> I.Interval:
    return I.Interval.from_dict(rec)


@pytest.mark.gl
@pytest.mark.mitsuba
def test_far_apart_seeds_agree_within_their_intervals(tmp_path):
    """Two compares of the default scene, seeds 0 and 1000003 (no pass in common: hashed pass seeds),
    16 spp: every headline of every path-traced experiment agrees within the interval of the
    difference. m headlines are compared at once, so each at the Bonferroni level 0.05 / m, with the
    Student t of the difference's Welch-Satterthwaite degrees of freedom (I.allowed_difference)."""
    runs = []
    for seed in (0, 1000003):
        res = run_compare(DEFAULT_SCENE, out_dir=tmp_path / str(seed), spp=16, size=SMALL,
                          experiments="deep,fog,specular", progress=False, write_report=False,
                          overrides=[f"reference.seed={seed}"])
        runs.append(res.metrics["experiments"])
    pairs = [(n, k, _interval(runs[0][n]["intervals"][k]), _interval(runs[1][n]["intervals"][k]))
             for n in ("deep", "fog", "specular") for k in HEADLINES]
    for n, k, a, b in pairs:
        assert a.n_passes == b.n_passes == 16 and a.half_width > 0 and b.half_width > 0, (n, k)
        assert abs(a.value - b.value) <= I.allowed_difference(a, b, len(pairs)), (n, k, a, b)
    # and the control and the matched-side experiments are exact: the same numbers for both seeds
    assert runs[0]["control"]["intervals"]["mae"] == runs[1]["control"]["intervals"]["mae"]
    assert runs[0]["control"]["intervals"]["mae"]["half_width"] == 0.0


@pytest.mark.gl
@pytest.mark.mitsuba
def test_headline_error_is_free_of_the_reference_noise():
    """The real-time image against the physical water medium (the deep experiment's second comparison,
    whose test side is exact, so all the noise is the reference's) at 4 spp (seed 0) and at 4x that,
    16 spp (seed 1, independent passes): the noise-free error rmse_unbiased agrees within the interval
    of the difference, while the plain MAE at 4 spp lies above the 16 spp one by more than that
    interval (its bias, E|d| > |e|, is shown). (The headline pair of deep, constant colour vs medium,
    shares its random numbers up to the surface, and its MAE barely moves with the spp any more.)
    The sky is clipped at 20 (environment.clamp) so that the sun, which only random paths through the
    smooth surface reach, leaves no single-sample outliers the intervals of 4 passes could miss."""
    from ocean_ref.experiments import deep
    from ocean_ref.experiments.base import Renders
    from ocean_ref.metrics.passes import error_intervals
    from realtime.scene import load_scene

    got, plain = {}, {}
    for seed, spp in ((0, 4), (1, 16)):
        sc = load_scene(DEFAULT_SCENE, [f"reference.seed={seed}", "environment.clamp=20"])
        r = Renders(sc, SMALL, float(sc.time.t), spp, progress=False)
        c = deep.run(r).comparisons[1]
        assert c.passes.test is None  # the real-time side: exact
        p = c.passes
        got[spp] = error_intervals(p.test, c.test, p.reference, p.counts, c.mask)
        dbar = np.asarray(c.test, np.float64)[c.mask] - np.asarray(c.reference, np.float64)[c.mask]
        plain[spp] = float(np.mean(dbar ** 2))  # the plain MSE: e^2 + Var(d)
    lo, hi = got[4], got[16]
    assert lo["rmse_unbiased"].agrees_with(hi["rmse_unbiased"]), (lo["rmse_unbiased"], hi["rmse_unbiased"])
    assert not lo["mae"].agrees_with(hi["mae"]) and lo["mae"].value > hi["mae"].value, (lo["mae"], hi["mae"])
    # the bias of the plain MSE is the variance of the mean difference: about 4x smaller at 4x the spp
    bias = {n: plain[n] - got[n]["mse_unbiased"].value for n in (4, 16)}
    assert bias[4] > 0 and bias[16] > 0 and 2.0 < bias[4] / bias[16] < 8.0, bias


def test_unbiased_mse_known_answer():
    """Synthetic passes: a known error e and noise far above it. The U-statistic averages to e^2 (within
    its own interval), the plain MSE of the mean to e^2 + sigma^2 / N."""
    from ocean_ref.metrics.passes import error_intervals

    rng = np.random.default_rng(11)
    e, sigma, K, n = 0.05, 0.5, 16, 2
    truth = rng.uniform(0.2, 1.0, (24, 32, 3))
    test = truth + e
    ref = [truth + rng.normal(0.0, sigma / np.sqrt(n), truth.shape) for _ in range(K)]
    iv = error_intervals(None, test, ref, [n] * K, np.ones(truth.shape[:2], bool))
    assert abs(iv["mse_unbiased"].value - e * e) <= iv["mse_unbiased"].half_width
    assert iv["rmse_unbiased"].lo <= e <= iv["rmse_unbiased"].hi
    plain = float(np.mean((test - np.mean(ref, 0)) ** 2))
    assert plain == pytest.approx(e * e + sigma ** 2 / (K * n), rel=0.05)  # the noise it includes
    assert plain > 3 * e * e


@pytest.mark.gl
@pytest.mark.mitsuba
def test_sky_scale_does_not_change_the_control_verdict(tmp_path):
    """The control judged relative to the water's mean radiance: the sky scaled by 0.5, 2 and 10 gives
    the same verdict (trustworthy), while the absolute MAE scales with the sky and at x10 crosses the
    1e-3 bound the absolute test used (that verdict would flip). The relative MAE is not exactly the same
    at every scale: the sky's clamp (environment.clamp, 65504) clips the sun by a scale-dependent share,
    and the sun's reflection carries most of the control's error (its 1-2 outlier pixels); measured
    1.6e-4 .. 2.2e-4, checked within 30 % of the unscaled one."""
    rel, absolute, ok = {}, {}, {}
    for s in (0.5, 1.0, 2.0, 10.0):
        res = run_compare(DEFAULT_SCENE, out_dir=tmp_path / str(s), size=SMALL, experiments="control",
                          progress=False, write_report=False, overrides=[f"environment.scale={s}"])
        c = res.metrics["experiments"]["control"]
        rel[s], absolute[s] = c["comparisons"][0]["metrics"]["mae"], c["numbers"]["mae_absolute"]
        ok[s] = res.trustworthy
    assert all(ok.values())
    for s in (0.5, 2.0, 10.0):
        assert rel[s] == pytest.approx(rel[1.0], rel=0.3)
        assert absolute[s] == pytest.approx(s * absolute[1.0], rel=0.05)
    assert absolute[10.0] > 1e-3 > max(rel.values())


@pytest.mark.gl
@pytest.mark.mitsuba
def test_convergence_gives_passes_to_the_widest_interval(tmp_path):
    """--target: the experiment with the widest relative interval gets passes until every path-traced
    headline is within the target or the budget is spent; the record says which, and the passes each
    experiment got. A target met by the first passes renders nothing more."""
    res = run_compare(DEFAULT_SCENE, out_dir=tmp_path / "a", spp=8, size=SMALL, experiments="fog,specular",
                      progress=False, write_report=False, target=0.06, budget_s=600,
                      overrides=["environment.clamp=20"])
    conv = res.metrics["convergence"]
    assert conv["stopped"] in ("resolved", "max passes") and conv["deterministic"]
    for n in ("fog", "specular"):
        iv = res.metrics["experiments"][n]["intervals"]["rmse_unbiased"]
        assert conv["passes"][n] >= 8 and iv["n_passes"] == conv["passes"][n]
        assert iv["relative"] <= 0.06 or conv["passes"][n] >= 128
    assert max(conv["passes"].values()) > 8  # something needed more passes at 8 spp
    loose = run_compare(DEFAULT_SCENE, out_dir=tmp_path / "b", spp=8, size=SMALL, experiments="fog",
                        progress=False, write_report=False, target=0.99, budget_s=600,
                        overrides=["environment.clamp=20"])
    assert loose.metrics["convergence"]["passes"]["fog"] == 8
    assert loose.metrics["convergence"]["stopped"] == "resolved"
    js = json.loads((tmp_path / "a" / "metrics.json").read_text())
    assert js["convergence"] == conv


def test_convergence_spends_no_passes_out_of_reach():
    """An experiment whose passes to the target (up to MAX_PASSES) cost more than the budget left, at
    its measured seconds per pass, gets none (a rare huge sample widens an interval that much): the
    others get the budget, and it stays unresolved. One within reach gets what it needs; one whose
    estimate is past MAX_PASSES but cheap still gets its doubling."""
    import time
    from types import SimpleNamespace

    from ocean_ref.experiments.measure import MAX_PASSES, Convergence, _converge

    said, runs = [], []
    errors = {"heavy": I.Interval(0.08, 0.08, 16, "j", dof=15),  # +-100 %: ~6400 passes; 56 s to 128
              "cheap": I.Interval(0.08, 0.08, 16, "j", dof=15),  # the same at 0.01 s a pass: 1.1 s
              "slow": I.Interval(1.0, 0.08, 16, "j", dof=15),  # 8 %: ~41 passes, 40 s at 1.6 s a pass
              "deep": I.Interval(1.0, 0.065, 16, "j", dof=15)}  # 6.5 %: 28 passes, 7.2 s at 0.6 s
    results = {n: SimpleNamespace(headline=SimpleNamespace(passes=True)) for n in errors}
    rate = {"heavy": 0.5, "cheap": 0.01, "slow": 1.6, "deep": 0.6}

    def run(name, passes):
        runs.append((name, passes))
        errors[name] = I.Interval(errors[name].value, 0.04 * errors[name].value, passes, "j", dof=passes - 1)
        conv.passes[name] = passes

    conv = Convergence(0.05, 30.0, {n: 16 for n in errors})
    _converge(SimpleNamespace(say=said.append), run, results, errors, rate, conv, time.perf_counter())
    assert runs == [("cheap", 32), ("deep", 28)]  # heavy: 56 s, slow: 40 s, more than the 30 s left
    assert 6400 > MAX_PASSES and conv.stopped == "budget"
    assert any("heavy stays at 16 passes" in m and "to 128" in m and "of the budget left" in m for m in said)
    assert any("slow stays at 16 passes" in m and "of the budget left" in m for m in said)
