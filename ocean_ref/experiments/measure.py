"""Stage 1 of a compare: render and measure. The scene as configured, then each experiment's comparisons.

:func:`measure` renders the scene as configured on both sides and runs the chosen experiments
(:mod:`.registry`). With a ``target`` it then **converges by target**: while some path-traced
experiment's headline error (``rmse_unbiased``, :mod:`ocean_ref.metrics.passes`) has a relative
half-width above the target and the ``budget`` (seconds of the whole compare) allows, the experiment
with the widest relative interval gets more passes (:attr:`.base.Renders.passes`: its renders are
extended, paired pass by pass, and the experiment runs again), as many as its interval says it needs
(half-width ~ 1/sqrt(passes)), at most twice as many per round and no more than the budget's time at
the rate its passes took so far. The rule reads only the renders, except for the budget: a compare
that the budget did not stop is deterministic, and ``metrics.json`` records which one it was.

:func:`measure_comparison` fills every comparison's metrics
(:mod:`ocean_ref.metrics`, overall and per band of distance and incidence angle,
:data:`~ocean_ref.metrics.bands.DISTANCE_EDGES_M` and
:data:`~ocean_ref.metrics.bands.INCIDENCE_EDGES_DEG`) and the statistics of the reference noise
(:func:`~ocean_ref.metrics.noise.noise_summary`). Nothing here reads a tolerance: judging is
:mod:`.judge`, files :mod:`.write`.
"""

from __future__ import annotations

import time
from dataclasses import dataclass

import numpy as np

from .. import metrics as M
from ..metrics import intervals as I
from ..metrics.bands import DISTANCE_EDGES_M, INCIDENCE_EDGES_DEG
from ..metrics.flip import exposure_range
from ..metrics.noise import RESOLVED_K, noise_summary, pooled_variance
from ..metrics.passes import FLIP_NEIGHBOUR, FLIP_PAD, error_intervals, tiled_jackknife
from .base import BASE, Comparison, ExperimentResult, Renders, against
from .registry import EXPERIMENTS

# the headline quantities of every experiment that carry an interval (metrics.json "intervals")
INTERVAL_METRICS = ("rmse_unbiased", "mae", "ciede2000_mean", "hdr_flip")
MAX_PASSES = 128  # passes of one render at most (memory: 2.8 MB per pass at 640x360)

# headline metrics of every comparison (the list; outside_noise_fraction where there is noise)
HEADLINE_METRICS = ("mae", "rmse", "relative_mse", "psnr", "ciede2000_mean", "ciede2000_p95",
                    "ciede2000_max", "hdr_flip", "max_abs_error", "nonfinite_pixels")


def measure_comparison(c: Comparison, distance, incidence, full: bool = True,
                       flip_exposure=None) -> M.PairErrors:
    """Fill ``c.metrics``, ``c.bands`` and ``c.noise_sigma``; returns the pair (its maps).

    ``full=False`` (secondary comparisons) leaves out HDR-FLIP and the band tables, the costly parts
    (about 1.5 s per 640x360 pair on 2 cores). With a variance, the metrics gain the noise statistics of
    :func:`~ocean_ref.metrics.noise.noise_summary` (its ``noise_sigma`` is ``c.noise_sigma``).
    """
    var = None if c.variance is None else pooled_variance(c.variance, c.mask)
    pair = M.PairErrors(np.asarray(c.test, np.float64), np.asarray(c.reference, np.float64), var,
                        nan_policy="raise", flip_exposure=flip_exposure, flip_region=c.mask)
    names = [n for n in HEADLINE_METRICS if full or n != "hdr_flip"]
    names += ["outside_noise_fraction"] if var is not None else []
    c.metrics = {n: pair.metric(n, c.mask, empty="none") for n in names}
    bands = {}
    if not full:
        distance = incidence = None
    if distance is not None:
        bands["distance_m"] = (np.nan_to_num(np.asarray(distance, np.float64), nan=-1.0), DISTANCE_EDGES_M)
    if incidence is not None:
        bands["incidence_deg"] = (np.asarray(incidence, np.float64), INCIDENCE_EDGES_DEG)
    if bands and c.mask.any():
        band_mask = c.mask & (np.asarray(distance) > 0 if distance is not None else True)
        c.bands = M.band_table(pair, bands, mask=band_mask)
    if var is not None and c.mask.any():
        s = noise_summary(c.test, c.reference, c.variance, c.mask)  # pools the variance itself
        c.noise_sigma = s.pop("noise_sigma")
        s.pop("mae")  # the metric itself, above
        c.metrics.update(s)
    if c.mask.any():
        c.intervals = comparison_intervals(c, pair, full)
        c.metrics["rmse_unbiased"] = c.intervals["rmse_unbiased"].value
    return pair


def headline_error(c: Comparison) -> I.Interval:
    """The headline error of a comparison: ``rmse_unbiased`` with its interval (exact without passes);
    the one :func:`measure_comparison` computed, where it did (a comparison is never re-measured with
    other passes: more passes make new comparisons)."""
    if "rmse_unbiased" in (c.intervals or {}):
        return c.intervals["rmse_unbiased"]
    if c.passes is None:
        d = (np.asarray(c.test, np.float64) - np.asarray(c.reference, np.float64))[c.mask]
        return I.Interval.exact(float(np.sqrt(np.mean(d * d))) if d.size else 0.0)
    p = c.passes
    return error_intervals(p.test, c.test, p.reference, p.counts, c.mask)["rmse_unbiased"]


def comparison_intervals(c: Comparison, pair: M.PairErrors, full: bool) -> dict[str, I.Interval]:
    """The intervals of a comparison's headline quantities (:data:`INTERVAL_METRICS`, and the mean signed
    error) from its passes; exact ones where both sides are deterministic. ``full=False``: the error
    measures only (CIEDE2000 and HDR-FLIP cost seconds, and secondary comparisons report no FLIP)."""
    m = c.metrics
    if c.passes is None:
        ivs = {k: I.Interval.exact(m[k]) for k in ("mae", "ciede2000_mean", "hdr_flip") if m.get(k) is not None}
        ivs["rmse_unbiased"] = I.Interval.exact(m["rmse"])
        return ivs
    p = c.passes
    ivs = error_intervals(p.test, c.test, p.reference, p.counts, c.mask)
    if not full:
        return ivs
    score = np.sum(np.asarray(c.variance, np.float64), -1)
    args = (p.test, c.test, p.reference, p.counts, c.mask, score)
    ivs["ciede2000_mean"] = tiled_jackknife(M.ciede2000_map, m["ciede2000_mean"], *args)
    fp = pair.flip_parameters
    if m.get("hdr_flip") is not None and fp:
        ex = (fp["start_exposure"], fp["stop_exposure"])
        ivs["hdr_flip"] = tiled_jackknife(lambda t, r: M.hdr_flip_map(t, r, ex, fp["ppd"])[0], m["hdr_flip"],
                                          *args, pad=FLIP_PAD, neighbour=FLIP_NEIGHBOUR)
    return ivs


def noise_note(c: Comparison) -> str | None:
    """One line comparing a comparison's error with its reference noise (None without noise)."""
    if c.noise_sigma is None:
        return None
    m = c.metrics
    return (f"Reference noise: mean sigma {c.noise_sigma:.3g} (median {m['noise_sigma_median']:.3g}) "
            f"against MAE {m['mae']:.3g}; over the {100 * m['resolved_fraction']:.1f} % of pixels the "
            f"reference resolves (sigma <= {RESOLVED_K:g}x median) MAE {m['mae_resolved']:.3g}, noise "
            f"{m['noise_sigma_resolved']:.3g}" + ("" if m["noise_sigma_resolved"] < m["mae_resolved"] else
                                                  ": the error is below the noise, raise --spp"))


@dataclass
class Measurement:
    """What stage 1 found: the scene as configured on both sides, and every experiment, measured."""

    realtime: object  # realtime.capture result of the scene as configured
    reference: object  # the twin's render of it (reference.mode of the scene)
    overall: Comparison
    overall_pair: M.PairErrors
    flip_exposure: tuple[float, float] | None  # the HDR-FLIP range every comparison of the run shares
    results: list[ExperimentResult]
    pairs: dict  # experiment name -> PairErrors of its headline comparison
    convergence: object = None  # Convergence


def measure(renders: Renders, names: list[str], target: float | None = None,
            budget_s: float | None = None, start: float | None = None) -> Measurement:
    """Render the scene as configured, run the experiments ``names`` and measure every comparison.

    ``target``: converge every path-traced headline to this relative half-width (None: the passes of
    ``renders`` as they are); ``budget_s``: seconds of the whole compare, counted from ``start``
    (default: now), after which no more passes are rendered.
    """
    sc, timings, clock = renders.scene, renders.timings, time.perf_counter
    start = clock() if start is None else start
    # the scene as configured, both sides (realtime.exr / reference.exr / error.exr), first: its
    # HDR-FLIP exposure range (FLIP's automatic one, of a deterministic image) is then fixed for every
    # comparison of the run, so
    # FLIP values are comparable across experiments (and a glint does not add exposures per pair)
    g = renders.realtime()
    ref = renders.reference(sc.reference.mode)
    t0 = clock()
    everywhere = np.ones(g.rgb.shape[:2], bool)
    overall = Comparison(f"real-time as configured vs reference {sc.reference.mode}", g.rgb, ref.rgb,
                         None, everywhere, passes=None if sc.reference.mode == "matched" else against(ref))
    base_ref = renders.reference("matched", **BASE)
    base_inc = M.incidence_angle_deg(base_ref.layers["N"], base_ref.layers["P"], renders.frame.camera.eye)
    flip_exposure = None
    if sc.reference.mode != "matched":
        # FLIP's automatic range from the *matched* reference of the scene as configured: from the
        # path-traced one it would move with the seed, and with it every FLIP value, exact ones too
        fp = exposure_range(renders.reference("matched").rgb)
        flip_exposure = (fp["start_exposure"], fp["stop_exposure"])
    overall_pair = measure_comparison(overall, base_ref.layers["distance"], base_inc, flip_exposure=flip_exposure)
    fp = overall_pair.flip_parameters or {}
    flip_exposure = (fp["start_exposure"], fp["stop_exposure"]) if "start_exposure" in fp else None
    timings.metrics += clock() - t0

    results: dict[str, ExperimentResult] = {}
    errors: dict[str, I.Interval] = {}
    rate: dict[str, float] = {}  # seconds per pass of an experiment's physical renders (all of them)
    initial = renders.passes

    def run(name: str, passes: int) -> None:
        renders.passes = passes
        t0 = timings.reference
        results[name] = EXPERIMENTS[name].run(renders)
        errors[name] = headline_error(results[name].headline)
        spent, added = timings.reference - t0, passes - conv.passes.get(name, 0)
        if results[name].headline.passes is not None and added > 0:
            rate[name] = spent / added
        conv.passes[name] = passes

    conv = Convergence(target, budget_s, {})
    for name in names:
        renders.say(f"experiment {name}")
        run(name, initial)
    if target is not None:
        _converge(renders, run, results, errors, rate, conv, start)
    renders.passes = initial
    conv.headline, conv.rate = dict(errors), dict(rate)

    t0 = clock()
    pairs: dict[str, M.PairErrors] = {}
    for name, res in results.items():
        inc = res.incidence_deg if res.incidence_deg is not None else base_inc
        for i, c in enumerate(res.comparisons):
            p = measure_comparison(c, res.distance, inc, full=i == 0, flip_exposure=flip_exposure)
            if i == 0:
                pairs[name] = p
        note = noise_note(res.headline)
        if note:
            res.notes.append(note)
        if EXPERIMENTS[name].conclude is not None:
            res.notes += EXPERIMENTS[name].conclude(res)
    timings.metrics += clock() - t0
    return Measurement(g, ref, overall, overall_pair, flip_exposure, list(results.values()), pairs, conv)


@dataclass
class Convergence:
    """What the convergence loop did: its target and budget, the passes each experiment got, and why
    it stopped (``"resolved"``, ``"budget"``, ``"max passes"``, or ``"fixed spp"`` without a target)."""

    target: float | None
    budget_s: float | None
    passes: dict  # experiment -> passes of its physical renders
    stopped: str = "fixed spp"
    seconds: float = 0.0  # wall time of the compare when the loop ended
    headline: dict = None  # experiment -> Interval of rmse_unbiased at the end
    rate: dict = None  # experiment -> seconds per pass of its physical renders, as measured

    def seconds_to_resolve(self, rel: float | None = None) -> float | None:
        """Estimated further seconds until every path-traced headline is within ``rel`` (default the
        target) at the measured rates (half-width ~ 1/sqrt(passes)); None where one cannot be
        estimated (a noisy zero)."""
        rel = self.target if rel is None else rel
        if rel is None:
            return None
        total = 0.0
        for n, e in (self.headline or {}).items():
            if e.half_width == 0.0 or e.resolved(rel):
                continue
            k = e.passes_to_resolve(rel)
            if k is None or n not in (self.rate or {}):
                return None
            total += (k - e.n_passes) * self.rate[n]
        return total

    def to_dict(self, counts) -> dict:
        # (the loop's seconds go to timings.json: metrics.json holds no clock reading)
        noisy = {n: k for n, k in self.passes.items()  # the exact experiments render no passes
                 if self.headline is None or self.headline[n].method != "exact"}
        return {"target_relative_half_width": self.target, "budget_s": self.budget_s, "stopped": self.stopped,
                "spp": {n: int(sum(counts(k))) for n, k in noisy.items()},
                "passes": noisy,
                "deterministic": self.stopped != "budget"}


def _converge(renders: Renders, run, results, errors, rate, conv: Convergence, start: float) -> None:
    """Passes to the path-traced experiment with the widest relative interval until every one is within
    the target, the budget is spent, or an experiment reaches :data:`MAX_PASSES`. The passes an
    experiment needs are estimated as the half-width falls, 1/sqrt(passes); one for which the passes
    it needs (up to :data:`MAX_PASSES`) cost more than the budget left, at its measured seconds per
    pass, gets none (it stays unresolved, and says what it needs), so the budget goes where it can
    resolve."""
    clock = time.perf_counter
    target, budget = conv.target, conv.budget_s
    given_up: set[str] = set()
    while True:
        left = np.inf if budget is None else budget - (clock() - start)
        wide = [n for n, e in errors.items() if results[n].headline.passes is not None
                and e.relative > target and n not in given_up]
        if not wide:
            conv.stopped = "resolved" if not given_up else conv.stopped
            break
        name = max(wide, key=lambda n: errors[n].relative)
        have = conv.passes[name]
        need = errors[name].passes_to_resolve(target) or 2 * have
        per = rate.get(name, 0.0)
        # passes that cannot resolve it within the budget are not spent (the budget goes to the
        # others): the passes it needs, up to MAX_PASSES, at its measured seconds per pass, beyond the
        # budget left. (A rare huge sample, e.g. a path that finds the sun through two mirror
        # bounces, widens an interval that far; its weight then falls as 1 / passes, faster than the
        # 1 / sqrt(passes) of the estimate, so an affordable doubling is still tried.)
        reach = min(need, MAX_PASSES)
        if per > 0 and np.isfinite(left) and reach > have and (reach - have) * per > left:
            given_up.add(name)
            conv.stopped = "budget"
            renders.say(f"converge: {name} stays at {have} passes (±{100 * errors[name].relative:.1f} %): "
                        f"±{100 * target:g} % needs ~{need} passes, ~{(reach - have) * per:.0f} s more to "
                        f"{reach}, with {max(left, 0):.0f} s of the budget left")
            continue
        want = min(need, 2 * have, MAX_PASSES)
        if per > 0 and np.isfinite(left):
            want = min(want, have + int(left // per))
        if want <= have:
            given_up.add(name)
            conv.stopped = "max passes" if have >= MAX_PASSES else "budget"
            renders.say(f"converge: {name} stays at {have} passes (±{100 * errors[name].relative:.1f} %): "
                        + ("the budget is spent" if conv.stopped == "budget" else f"{MAX_PASSES} passes reached"))
            continue
        renders.say(f"converge: {name} rmse_unbiased {errors[name].text('.3g')} (±{100 * errors[name].relative:.1f} "
                    f"%, target {100 * target:g} %): {have} -> {want} passes"
                    + ("" if not np.isfinite(left) else f", {left:.0f} s of the budget left"))
        run(name, want)
    conv.seconds = clock() - start
