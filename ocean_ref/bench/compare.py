"""Benchmark of the whole ``ocean-ref compare`` on the default scene: time to a resolved verdict, and
what the samplers buy.

1. **The compare** of ``scenes/gerstner_perlin.toml`` at 640x360 (``--quick``: 320x180), every
   experiment, as ``ocean-ref compare`` runs it by default: converging by target (every path-traced
   headline error to a 5 % half-width of its 95 % interval) within the default budget. Timed per stage
   (Frame, real-time, reference, metrics, report) as shares of the total measured in the same run; the
   benchmark figure is the **time to a fully resolved verdict**: the wall time when the loop ended if
   every experiment resolved, otherwise that time plus the seconds the unresolved ones would still
   need at the rate their passes took (half-width ~ 1/sqrt(passes)). Per experiment: its spp, the
   headline error and its relative half-width, the CIEDE2000 mean with its interval, and the noise
   (mean sigma of test - reference per pixel, paired passes) against the MAE.
   A second compare with a far-apart seed (:data:`SEEDS`: no pass in common, hashed pass seeds)
   follows, and every path-traced headline (rmse_unbiased, MAE, CIEDE2000, HDR-FLIP) of the two is
   checked for agreement within the interval of their difference, each at the Bonferroni level
   0.05 / m for the m headlines compared, with the Student t of the difference's Welch-Satterthwaite
   degrees of freedom (:func:`~ocean_ref.metrics.intervals.allowed_difference`; as
   ``tests/test_verdict.py`` does at 64x36).
2. **Samplers at equal time**: the physical pairs of deep, fog and specular at 160x90 (``--quick``:
   80x45), 16 passes of 4 spp, with each Mitsuba sampler (``independent``, ``stratified``,
   ``multijitter``, ``orthogonal``, ``ldsampler``; each pass has its own seed, so the scrambles of
   the low-discrepancy samplers are independent between passes and the between-pass variance stays
   valid), under the default sky and under the same sky clipped at 20 (``environment.clamp``, no
   sun-sized single samples): the median and mean per-pixel sigma of the difference over the water,
   scaled to the independent sampler's render time (sigma x sqrt(t / t_independent): noise at equal
   time), with the sampler's render time as a ratio to the independent one's.

3. **The pairings, before and after** (160x90, ``--quick``: 80x45; 16 passes of 4 spp; default sky):
   each path-traced experiment's headline pair as built now against the construction it replaced,
   by the relative half-width of the headline (rmse_unbiased) at the same spp and at equal time
   (x sqrt(t / t_before)), with the render time ratio. deep: the constant-colour side by ``path``
   (before) or through clear water by ``volpath`` (after: common random numbers with the medium);
   fog: both sides on the smooth surface (before) or on the rough glint (after); specular: the test
   on the sun-lit smooth base plus Phong (before) or on the sunless base plus the real-time sun
   (after).

4. **Calibration of the intervals over seeds**: fog and specular at 320x180 (``--quick``: 160x90),
   16 spp, at :data:`CALIBRATION_SEEDS` seeds (``--quick``: 8), each a whole ``ocean-ref compare``
   of those two experiments: per headline, the seed-to-seed standard deviation of its value divided by
   the root mean square of the standard errors its intervals state (half-width / t). Calibrated
   intervals give 1; with K seeds the ratio's own 95 % range is sqrt(chi2(K - 1) / (K - 1)) at its
   2.5 and 97.5 % points, printed with it. ``--calibration-size 640x360`` measures it at the default
   compare's size (about 35 s a seed).

Run: ``ocean-ref bench compare`` (or ``python -m ocean_ref.bench.compare [--quick] [--spp N]
[--no-samplers] [--no-calibration] [--calibration-only] [--calibration-size WxH]
[--calibration-seeds N]``).
"""

from __future__ import annotations

import sys
import tempfile
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[2]
SCENE = ROOT / "scenes" / "gerstner_perlin.toml"
TARGET_S = 120.0
SAMPLERS = ("independent", "stratified", "multijitter", "orthogonal", "ldsampler")
NOISY = ("deep", "fog", "specular")
SEEDS = (0, 1000003)  # the second compare's seed is far from the first (and shares no pass with it)
HEADLINES = ("rmse_unbiased", "mae", "ciede2000_mean", "hdr_flip")
CALIBRATION_SEEDS = 24  # seeds of the interval calibration (from CALIBRATION_SEED0 on; --quick: 8)
CALIBRATION_SEED0 = 100
CALIBRATION_SIZE = (320, 180)  # --quick: half of it
CALIBRATION_EXPERIMENTS = ("fog", "specular")


def agreement(a: dict, b: dict) -> list[dict]:
    """Rows (experiment, metric, a, b, |a - b|, allowed, agrees) of two compares' path-traced headlines.

    The noise-free error (rmse_unbiased) must agree at any spp; the metrics that include the noise
    (MAE, CIEDE2000, HDR-FLIP) rise with it, so two compares that converged to different spp are
    expected to differ by that bias: there ``agrees`` is None (not comparable) unless the spp match."""
    from ..metrics.intervals import Interval, allowed_difference

    pairs = [(n, k, a[n]["intervals"][k], b[n]["intervals"][k]) for n in a
             if n in b and a[n].get("spp") for k in HEADLINES if k in a[n]["intervals"]]
    rows = []
    for n, k, x, y in pairs:
        allowed = allowed_difference(Interval.from_dict(x), Interval.from_dict(y), len(pairs))
        diff = abs(x["value"] - y["value"])
        same_spp = a[n]["spp"] == b[n]["spp"]
        rows.append({"experiment": n, "metric": k, "a": x["value"], "b": y["value"], "difference": diff,
                     "allowed": allowed, "spp": [a[n]["spp"], b[n]["spp"]],
                     "agrees": bool(diff <= allowed) if (k == "rmse_unbiased" or same_spp) else None})
    return rows


def samplers(quick: bool = False) -> list[dict]:
    """Noise at equal time of the path-traced pairs per sampler (see the module doc)."""
    from realtime.scene import load_scene

    from ..experiments import EXPERIMENTS
    from ..experiments.base import Renders

    size = (80, 45) if quick else (160, 90)
    rows = []
    for sky, overrides in (("default sky", []), ("sky clipped at 20", ["environment.clamp=20"])):
        sc = load_scene(SCENE, overrides)
        base_t: dict = {}
        for name in SAMPLERS:
            r = Renders(sc, size, float(sc.time.t), 64, progress=False, sampler=name)
            for exp in NOISY:
                t0 = r.timings.reference
                c = EXPERIMENTS[exp].run(r).headline
                dt = r.timings.reference - t0
                base_t.setdefault(exp, dt)
                sig = np.sqrt(np.max(np.asarray(c.variance, np.float64), -1))[c.mask]
                k = float(np.sqrt(dt / base_t[exp]))
                rows.append({"sky": sky, "sampler": name, "experiment": exp, "seconds": dt,
                             "time_ratio": dt / base_t[exp], "median_sigma": float(np.median(sig)),
                             "mean_sigma": float(np.mean(sig)), "median_sigma_equal_time": float(np.median(sig)) * k,
                             "mean_sigma_equal_time": float(np.mean(sig)) * k})
    ref = {(r["sky"], r["experiment"]): r for r in rows if r["sampler"] == "independent"}
    print(f"\nsamplers at equal time ({size[0]}x{size[1]}, 16 passes of 4 spp; sigma of test - reference per "
          "water pixel, largest channel, x sqrt(t / t_independent))")
    print(f"{'sky':<18} {'sampler':<12} {'experiment':<9} {'time':>6} {'median':>8} {'vs indep':>8} "
          f"{'mean':>8} {'vs indep':>8}")
    for r in rows:
        b = ref[(r["sky"], r["experiment"])]
        r["median_vs_independent"] = r["median_sigma_equal_time"] / b["median_sigma_equal_time"]
        r["mean_vs_independent"] = r["mean_sigma_equal_time"] / b["mean_sigma_equal_time"]
        print(f"{r['sky']:<18} {r['sampler']:<12} {r['experiment']:<9} {r['time_ratio']:6.2f} "
              f"{r['median_sigma_equal_time']:8.4f} {r['median_vs_independent']:8.2f} "
              f"{r['mean_sigma_equal_time']:8.4f} {r['mean_vs_independent']:8.2f}")
    return rows


def _before(r, name: str):
    """The headline pair of experiment ``name`` as it was built before its pairing (module doc, 3)."""
    from ..experiments import fog
    from ..experiments.base import BASE, Comparison, Passes, paired, water_mask, with_base

    if name == "deep":
        emit = r.reference("physical", **with_base(reference__deep_model="emitter"))
        med = r.reference("physical", **with_base(reference__deep_model="medium"))
        return Comparison("before", emit.rgb, med.rgb, None, water_mask(emit, med), passes=paired(emit, med))
    if name == "specular":
        base = r.reference("physical", **BASE)
        glint = r.reference("physical", **with_base(shading__specular="phong"))
        phong = (np.asarray(r.realtime(**with_base(shading__specular="phong")).rgb, np.float64)
                 - np.asarray(r.realtime(**BASE).rgb, np.float64))
        return Comparison("before", np.asarray(base.rgb, np.float64) + phong, glint.rgb, None,
                          water_mask(base, glint),
                          passes=paired(base, glint, lambda b: np.asarray(b, np.float64) + phong))
    # fog on the smooth surface
    clear = r.reference("physical", **with_base(shading__fog="exp2", shading__fog_density=fog.CLEAR_DENSITY))
    fogged = r.reference("physical", **with_base(shading__fog="exp2"))
    f = np.asarray(r.realtime(**with_base(shading__fog="exp2")).layers["fog"], np.float64)[..., None]
    c = np.asarray(r.scene.shading.fog_colour, np.float64)
    w = water_mask(clear, fogged)

    def shortcut(L):
        return fog.realtime_fog(L, c, f, w)

    return Comparison("before", shortcut(clear.rgb), fogged.rgb, None, w,
                      passes=Passes(tuple(np.asarray(shortcut(m), np.float32) for m in clear.pass_means),
                                    tuple(fogged.pass_means), tuple(fogged.pass_counts)))


def pairings(quick: bool = False) -> list[dict]:
    """Relative half-width of each noisy headline, before and after its pairing (module doc, 3)."""
    from realtime.scene import load_scene

    from ..experiments import EXPERIMENTS
    from ..experiments.base import Renders
    from ..metrics.passes import error_intervals

    size = (80, 45) if quick else (160, 90)
    sc = load_scene(SCENE)
    rows = []
    for name in NOISY:
        out = {}
        for when in ("before", "after"):
            r = Renders(sc, size, float(sc.time.t), 64, progress=False)  # a fresh cache: each side's own time
            t0 = r.timings.reference
            c = _before(r, name) if when == "before" else EXPERIMENTS[name].run(r).headline
            p = c.passes
            iv = error_intervals(p.test, c.test, p.reference, p.counts, c.mask)["rmse_unbiased"]
            out[when] = (iv, r.timings.reference - t0)
        (b, tb), (a, ta) = out["before"], out["after"]
        rel_b = b.half_width / b.value if b.value > 0 else float("inf")
        rel_a = a.half_width / a.value if a.value > 0 else float("inf")
        rows.append({"experiment": name, "before": b.to_dict(),
                     "after": a.to_dict(),
                     "relative_before": rel_b, "relative_after": rel_a, "time_ratio": ta / tb,
                     "relative_after_equal_time": rel_a * float(np.sqrt(ta / tb))})
    print(f"\npairings before -> after ({size[0]}x{size[1]}, 16 passes of 4 spp): relative half-width of the "
          "headline rmse_unbiased")
    print(f"{'experiment':<10} {'before':>18} {'after':>18} {'rel before':>10} {'rel after':>9} "
          f"{'time x':>6} {'after, equal time':>17} {'gain':>7}")
    for r_ in rows:
        b, a = r_["before"], r_["after"]
        gain = r_["relative_before"] / r_["relative_after_equal_time"]
        r_["gain_equal_time"] = gain
        print(f"{r_['experiment']:<10} {b['value']:>9.4g} ± {b['half_width']:<6.3g} {a['value']:>9.4g} ± "
              f"{a['half_width']:<6.3g} {r_['relative_before']:10.3f} {r_['relative_after']:9.3f} "
              f"{r_['time_ratio']:6.2f} {r_['relative_after_equal_time']:17.3f} {gain:7.1f}")
    return rows


def calibration(quick: bool = False, size: tuple[int, int] | None = None, seeds: int | None = None) -> list[dict]:
    """Seed-to-seed spread of each headline against the standard errors its intervals state (module
    doc, section 4); ``size`` and ``seeds`` override the defaults (:data:`CALIBRATION_SIZE`,
    :data:`CALIBRATION_SEEDS`; ``quick``: half the size, 8 seeds)."""
    from scipy import stats

    from ..experiments import run_compare
    from ..metrics.intervals import Interval

    n = seeds or (8 if quick else CALIBRATION_SEEDS)
    size = tuple(size) if size else tuple(d // 2 for d in CALIBRATION_SIZE) if quick else CALIBRATION_SIZE
    got = {e: {k: ([], []) for k in HEADLINES} for e in CALIBRATION_EXPERIMENTS}
    with tempfile.TemporaryDirectory(prefix="ocean-ref-bench-calibration-") as tmp:
        t0 = time.perf_counter()
        for i, seed in enumerate(range(CALIBRATION_SEED0, CALIBRATION_SEED0 + n)):
            res = run_compare(SCENE, out_dir=Path(tmp) / str(i), spp=16, size=size,
                              experiments=",".join(CALIBRATION_EXPERIMENTS), progress=False,
                              write_report=False, overrides=[f"reference.seed={seed}"])
            print(f"calibration: seed {seed} ({i + 1} of {n}), {time.perf_counter() - t0:.0f} s",
                  file=sys.stderr, flush=True)
            for e in CALIBRATION_EXPERIMENTS:
                for k in HEADLINES:
                    iv = Interval.from_dict(res.metrics["experiments"][e]["intervals"][k])
                    got[e][k][0].append(iv.value)
                    got[e][k][1].append(iv.standard_error)
    lo, hi = (float(np.sqrt(stats.chi2.ppf(q, n - 1) / (n - 1))) for q in (0.025, 0.975))
    rows = []
    print(f"\ninterval calibration ({size[0]}x{size[1]}, 16 spp, seeds "
          f"{CALIBRATION_SEED0}..{CALIBRATION_SEED0 + n - 1}): seed SD / rms stated SE (1 when calibrated; "
          f"95 % range for {n} seeds {lo:.2f}..{hi:.2f})")
    print(f"{'experiment':<10} {'metric':<15} {'seed SD':>10} {'stated SE':>10} {'ratio':>7}")
    for e in CALIBRATION_EXPERIMENTS:
        for k in HEADLINES:
            v, se = (np.asarray(x, np.float64) for x in got[e][k])
            sd, rms = float(np.std(v, ddof=1)), float(np.sqrt(np.mean(se ** 2)))
            ratio = sd / rms if rms > 0 else float("inf")
            flag = "" if lo <= ratio <= hi else ("  (too narrow)" if ratio > hi else "  (conservative)")
            rows.append({"experiment": e, "metric": k, "seed_sd": sd, "stated_se": rms, "ratio": ratio,
                         "range": [lo, hi], "seeds": n, "size": list(size)})
            print(f"{e:<10} {k:<15} {sd:10.3g} {rms:10.3g} {ratio:7.2f}" + flag)
    return rows


def main(quick: bool = False, spp: int | None = None, with_samplers: bool = True,
         with_calibration: bool = True, calibration_size: tuple[int, int] | None = None,
         calibration_seeds: int | None = None) -> dict:
    from ..experiments import run_compare
    from ..experiments.compare import DEFAULT_BUDGET_S, DEFAULT_TARGET, default_spp

    size = (320, 180) if quick else (640, 360)
    with tempfile.TemporaryDirectory(prefix="ocean-ref-bench-compare-") as tmp:
        t0 = time.perf_counter()
        res = run_compare(SCENE, out_dir=Path(tmp) / "a", spp=spp, size=size, experiments="all",
                          progress=False,
                          target=DEFAULT_TARGET, budget_s=DEFAULT_BUDGET_S,
                          overrides=[f"reference.seed={SEEDS[0]}"])
        wall = time.perf_counter() - t0
        t1 = time.perf_counter()
        other = run_compare(SCENE, out_dir=Path(tmp) / "b", spp=spp, size=size, experiments="all",
                            progress=False, target=DEFAULT_TARGET, budget_s=DEFAULT_BUDGET_S,
                            overrides=[f"reference.seed={SEEDS[1]}"])
        wall_other = time.perf_counter() - t1
    tm = res.timings.to_dict()
    conv = res.convergence
    stages = ("frame", "realtime", "reference", "metrics", "report")
    print(f"ocean-ref compare {SCENE.name} at {size[0]}x{size[1]}, every experiment, first passes "
          f"{default_spp(spp)} spp, target {100 * DEFAULT_TARGET:g} % half-width, budget {DEFAULT_BUDGET_S:g} s")
    print(f"{'stage':<12} {'seconds':>8} {'share':>7}")
    for s_ in stages:
        print(f"{s_:<12} {tm[s_]:8.2f} {tm[s_] / tm['total']:7.1%}")
    print(f"{'total':<12} {tm['total']:8.2f} {1:7.1%}   (wall {wall:.1f} s incl. imports)")
    print(f"renders: {tm['realtime_renders']} real-time, {tm['reference_renders']} reference")
    ctrl = res.metrics["experiments"]["control"]
    print(f"control: {ctrl['verdict']}")
    more = conv.seconds_to_resolve()
    resolved = conv.stopped == "resolved"
    to_verdict = wall if resolved else (None if more is None else wall + more)
    print(f"convergence: {conv.stopped} after {conv.seconds:.1f} s; time to a fully resolved verdict: "
          + (f"{to_verdict:.1f} s" if to_verdict is not None else "not estimable")
          + ("" if resolved else " (estimated: the unresolved experiments at their measured rates)")
          + f"; target <= {TARGET_S:.0f} s: " + ("met" if to_verdict is not None and to_verdict <= TARGET_S
                                                 else "NOT met"))
    print(f"\n{'experiment':<10} {'spp':>5} {'error (RMSE, noise-free)':>34} {'rel':>7} "
          f"{'CIEDE2000 (incl. noise)':>24} {'noise':>8} {'MAE':>8} {'s/pass':>7}")
    rows = []
    for name, e in res.metrics["experiments"].items():
        iv = e["intervals"]
        err, ci = iv["rmse_unbiased"], iv.get("ciede2000_mean", {})
        c = e["comparisons"][0]
        row = {"experiment": name, "spp": e["spp"], "rmse_unbiased": err, "ciede2000_mean": ci,
               "noise_sigma": c["noise_sigma"], "mae": c["metrics"]["mae"],
               "seconds_per_pass": (conv.rate or {}).get(name)}
        rows.append(row)
        rel = "-" if err["relative"] is None else f"{100 * err['relative']:.1f}%"
        print(f"{name:<10} {str(e['spp'] or 'exact'):>5} "
              f"{err['value']:>14.4g} ± {err['half_width']:<10.3g} {rel:>7} "
              f"{ci.get('value', float('nan')):>12.4g} ± {ci.get('half_width', 0.0):<8.2g} "
              f"{'-' if c['noise_sigma'] is None else format(c['noise_sigma'], '8.4f'):>8} "
              f"{c['metrics']['mae']:8.4f} "
              f"{'-' if row['seconds_per_pass'] is None else format(row['seconds_per_pass'], '7.2f'):>7}")
    agree = agreement(res.metrics["experiments"], other.metrics["experiments"])
    judged = [r_ for r_ in agree if r_["agrees"] is not None]
    print(f"\nseeds {SEEDS[0]} and {SEEDS[1]} (second compare {wall_other:.1f} s, "
          f"{other.convergence.stopped}): {sum(r_['agrees'] for r_ in judged)} of {len(judged)} comparable "
          "path-traced headlines agree within the interval of their difference (Bonferroni; the metrics "
          "that include the noise only at equal spp)")
    print(f"{'experiment':<10} {'metric':<15} {'spp':>9} {'seed a':>10} {'seed b':>10} {'|a - b|':>9} "
          f"{'allowed':>9}")
    for r_ in agree:
        flag = {True: "", False: "  DISAGREE", None: "  (other spp: not comparable)"}[r_["agrees"]]
        print(f"{r_['experiment']:<10} {r_['metric']:<15} {'/'.join(map(str, r_['spp'])):>9} {r_['a']:10.4g} "
              f"{r_['b']:10.4g} {r_['difference']:9.3g} {r_['allowed']:9.3g}" + flag)
    out = {"scene": SCENE.stem, "size": list(size), "first_spp": default_spp(spp), "wall_s": wall, **tm,
           "seeds": list(SEEDS), "second_wall_s": wall_other, "second_stopped": other.convergence.stopped,
           "seed_agreement": agree,
           "shares": {s_: tm[s_] / tm["total"] for s_ in stages}, "target_s": TARGET_S,
           "convergence": res.metrics["convergence"], "converged_s": conv.seconds,
           "seconds_to_resolve_more": more, "time_to_resolved_verdict_s": to_verdict,
           "target_met": to_verdict is not None and to_verdict <= TARGET_S, "experiments": rows}
    out["pairings"] = pairings(quick)
    if with_samplers:
        out["samplers"] = samplers(quick)
    if with_calibration:
        out["calibration"] = calibration(quick, calibration_size, calibration_seeds)
    return out


def _option(args: list[str], name: str):
    """The value after ``name`` in ``args`` (None when absent; ValueError when it has none)."""
    if name not in args:
        return None
    i = args.index(name)
    if i + 1 >= len(args):
        raise ValueError(f"{name} needs a value")
    return args[i + 1]


if __name__ == "__main__":
    args = sys.argv[1:]
    try:
        n = _option(args, "--spp")
        n = None if n is None else int(n)
        cal_size = _option(args, "--calibration-size")
        cal_size = None if cal_size is None else tuple(int(v) for v in cal_size.lower().split("x"))
        cal_seeds = _option(args, "--calibration-seeds")
        cal_seeds = None if cal_seeds is None else int(cal_seeds)
        if (cal_size is not None and (len(cal_size) != 2 or min(cal_size) < 16 or max(cal_size) > 4096)) \
                or (cal_seeds is not None and not 3 <= cal_seeds <= 1000):
            raise ValueError
    except ValueError as e:
        said = str(e) if "needs a value" in str(e) else ""
        print(f"bench compare: {said + '; ' if said else ''}--spp N (an integer), --calibration-size WxH (16..4096 each), "
              "--calibration-seeds N (3..1000)", file=sys.stderr)
        raise SystemExit(2) from None
    if "--calibration-only" in args:
        calibration("--quick" in args, cal_size, cal_seeds)
    else:
        main(quick="--quick" in args, spp=n, with_samplers="--no-samplers" not in args,
             with_calibration="--no-calibration" not in args, calibration_size=cal_size,
             calibration_seeds=cal_seeds)
