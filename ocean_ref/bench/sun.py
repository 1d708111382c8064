"""Benchmark of the sun separation: noise of the physical twin at equal time, map sun vs analytic emitter.

For the physical references of the experiments that path-trace the sun's light (``specular``: the
Beckmann glint; ``deep``: the homogeneous water medium; ``fog``: the fog medium, each in the compare's
base shading, :mod:`ocean_ref.experiments`) the default scene is rendered with
``reference.separate_sun = false`` (the sun stays in the envmap, importance-sampled with it) and
``true`` (the sun as a disk emitter, :mod:`ocean_ref.twin.physical`), in ``K`` independent passes of
``n`` spp after an untimed warm-up pass (kernel compilation).

Per pixel the per-sample variance is s^2 = n var_k(pass means) (unbiased, K - 1 dof); with t the render
seconds per spp of the whole image, a render of T seconds has the variance s^2 t / T. The figure is the
noise at equal time, sigma_1s = sqrt(s^2 t) (the standard deviation of a pixel after one second of
rendering; lower is better) over the water pixels: its mean (what the brief asks; dominated by the
few pixels where a smooth surface mirrors the sun, which no emitter sampling reaches), its median and
its 99th percentile, each as the ratio after / before (< 1: separation pays) with the half-width of
its 95 % interval, 1.96 times the delete-one jackknife standard error over the passes (the timings,
medians of interleaved passes, are taken as exact).

Run: ``ocean-ref bench sun`` (``--quick``: 80x45 and fewer passes).
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

SCENE = "gerstner_perlin.toml"
EXPERIMENTS = {  # the experiment's physical reference whose noise the sun dominates
    "specular": {"shading__specular": "phong"},
    "deep": {"reference__deep_model": "medium"},
    "fog": {"shading__fog": "exp2"},
}


def _frame(size):
    from realtime.ocean import build_frame
    from realtime.scene import load_scene

    root = Path(__file__).resolve().parents[2]
    return build_frame(load_scene(root / "scenes" / SCENE), size=size)


def noise_per_second(means: np.ndarray, n: int, t_spp: float, water: np.ndarray) -> dict:
    """sqrt(s^2 t) over ``water`` (s^2 = n var(pass means) per pixel, largest channel): its mean, its
    median and its 99th percentile (the pixels whose rare paths the sun makes)."""
    s = np.sqrt(n * means.var(axis=0, ddof=1).max(axis=-1)[water] * t_spp)
    return {"mean": float(s.mean()), "median": float(np.median(s)), "p99": float(np.quantile(s, 0.99))}


def measure(frame, values: dict, n: int, K: int, seed: int) -> dict:
    """K passes of n spp of ``frame`` with ``values``, with the sun in the map and separated, the
    passes of the two interleaved (so other work on shared cores slows both alike); the time per pass
    is the median of its K passes."""
    import time

    from ocean_ref.experiments.base import with_base
    from ocean_ref.twin.render import Twin

    twins, masks = {}, {}
    for sep in (False, True):
        fr = frame.with_scene(frame.scene.with_values(**with_base(**values, reference__separate_sun=sep)))
        twins[sep] = Twin("auto")
        # build the scene and compile its kernel (the same spp as the timed passes), untimed
        masks[sep] = twins[sep].render(fr, "physical", spp=n, passes=1, seed=10 ** 6, progress=False
                                       ).layers["mask"] > 0.5
    means = {sep: [] for sep in twins}
    times = {sep: [] for sep in twins}
    for k in range(K):
        for sep, twin in twins.items():
            t0 = time.perf_counter()
            means[sep].append(np.asarray(twin.physical.render_pass(n, seed + k), np.float64))
            times[sep].append(time.perf_counter() - t0)
    return {sep: {"means": np.stack(means[sep]), "s_per_spp": float(np.median(times[sep])) / n,
                  "water": masks[False], "separated": twins[sep].physical.sun_emitter is not None,
                  "variant": twins[sep].variant} for sep in twins}


def main(quick: bool = False) -> dict:
    """Run the benchmark, print a table, return ``{"rows": [...]}``."""
    size, n, K = ((80, 45), 4, 8) if quick else ((160, 90), 8, 16)
    frame = _frame(size)
    rows = []
    def sig(res, idx=slice(None)):
        return {sep: noise_per_second(r["means"][idx], n, r["s_per_spp"], res[False]["water"])
                for sep, r in res.items()}

    for name, values in EXPERIMENTS.items():
        res = measure(frame, values, n, K, seed=7)
        full = sig(res)
        ratios = {q: [] for q in ("mean", "median", "p99")}
        for k in range(K):  # delete-one jackknife over the passes
            b = sig(res, np.delete(np.arange(K), k))
            for q in ratios:
                ratios[q].append(b[True][q] / b[False][q])
        row = {"experiment": name, "size": f"{size[0]}x{size[1]}", "spp": n * K, "passes": K,
               "variant": res[True]["variant"], "separated": res[True]["separated"],
               "s_per_spp_before": res[False]["s_per_spp"], "s_per_spp_after": res[True]["s_per_spp"]}
        for q, v in ratios.items():
            ratio = full[True][q] / full[False][q]
            half = 1.96 * math.sqrt((K - 1) / K * float(np.sum((np.asarray(v) - np.mean(v)) ** 2)))
            row.update({f"{q}_before": full[False][q], f"{q}_after": full[True][q], f"{q}_ratio": ratio,
                        f"{q}_half_width": half})
        rows.append(row)
    print(f"sun separation, scene {SCENE} at {size[0]}x{size[1]}, {n * K} spp in {K} passes, "
          f"{rows[0]['variant']}: noise at equal time, sigma_1s = the pixel sigma after 1 s of rendering, "
          "over the water pixels")
    head = (f"{'experiment':<10} {'s/spp before':>12} {'after':>7}  {'mean sigma_1s before':>20} "
            f"{'after':>8} {'after/before':>22}  {'median a/b':>22}  {'p99 a/b':>22}")
    print(head)
    print("-" * len(head))

    def q(r, k):
        return f"{r[k + '_ratio']:.3f} ± {r[k + '_half_width']:.3f}"

    for r in rows:
        print(f"{r['experiment']:<10} {r['s_per_spp_before']:12.4f} {r['s_per_spp_after']:7.4f}  "
              f"{r['mean_before']:20.4g} {r['mean_after']:8.4g} {q(r, 'mean'):>22}  {q(r, 'median'):>22}  "
              f"{q(r, 'p99'):>22}")
    print("(before: the sun in the envmap; after: reference.separate_sun = true, the sun as a disk emitter; "
          "a/b < 1: the separation lowers the noise at equal time; ± 95 % from a jackknife over the passes)")
    return {"scene": SCENE, "size": list(size), "rows": rows}


if __name__ == "__main__":
    main()
