"""Benchmark of the Mitsuba twin: seconds per sample per megapixel, llvm vs scalar, build vs render.

For the default scene (``gerstner_perlin.toml``: GerstnerPerlin bump map, heuristic foam through the
``foamblend`` Python BSDF, Beckmann glint, exp2 fog as a ``volpath`` medium) one Frame is rendered in
each available variant:

* ``build``: making the Mitsuba scenes (geometry + physical: meshes, BVH, sky, media) for the Frame;
* ``first``: the first physical pass (in the JIT variants it includes tracing and compiling the kernel,
  or fetching it from Dr.Jit's on-disk cache);
* ``render``: the median of the following passes, reported as seconds per sample per megapixel
  (s / (spp * W * H / 1e6));
* ``update``: moving the mesh of the next Frame in place (``mi.traverse``), to compare with ``build``;
* ``matched``: one deterministic matched-mode image (rays at the pixel centres + numpy shading).

The baseline measured in the same run is ``llvm_ad_rgb``: ``scalar / llvm`` is the slowdown of the
fallback variant. ``build share`` is build / (build + one full spp render).

Run: ``ocean-ref bench reference`` (``--quick``: smaller image, fewer samples and passes).
"""

from __future__ import annotations

import statistics
import time
from pathlib import Path

SCENE = "gerstner_perlin.toml"


def _frames(size):
    from realtime.ocean import build_frame
    from realtime.scene import load_scene

    root = Path(__file__).resolve().parents[2]
    sc = load_scene(root / "scenes" / SCENE)
    return build_frame(sc, size=size), build_frame(sc, t=0.5, size=size)


def measure(variant: str, frames, spp: int, passes: int) -> dict:
    """Timings of one variant on (frame, next frame); spp samples per pass."""
    from ocean_ref.twin.physical import PhysicalScene
    from ocean_ref.twin.render import Twin
    from ocean_ref.twin.scene import GeometryScene

    fr, nxt = frames
    twin = Twin(variant)
    mi = twin.mi
    W, H = fr.camera.width, fr.camera.height
    t0 = time.perf_counter()
    geo = GeometryScene(mi, fr)
    phys = PhysicalScene(mi, fr)
    build = time.perf_counter() - t0
    t0 = time.perf_counter()
    phys.render_pass(spp, 0)
    first = time.perf_counter() - t0
    times = []
    for k in range(passes):
        t0 = time.perf_counter()
        phys.render_pass(spp, k + 1)
        times.append(time.perf_counter() - t0)
    t0 = time.perf_counter()
    in_place = phys.update(nxt) and geo.update(nxt)
    update = time.perf_counter() - t0
    t0 = time.perf_counter()
    twin.render(fr, "matched", progress=False)
    twin.render(nxt, "matched", progress=False)  # second call: updated in place
    matched = (time.perf_counter() - t0) / 2
    per = statistics.median(times)
    mp = W * H / 1e6
    return {"variant": variant, "size": f"{W}x{H}", "spp": spp, "passes": passes, "build_s": build,
            "first_s": first, "pass_s": per, "s_per_sample_per_mp": per / (spp * mp), "update_s": update,
            "updated_in_place": bool(in_place), "matched_s": matched,
            "build_share": build / (build + per)}


def main(quick: bool = False) -> dict:
    """Run the benchmark, print a table, return ``{"rows": [...], "scalar_over_llvm": ...}``."""
    from ocean_ref.variant import probe

    size = (80, 45) if quick else (160, 90)
    frames = _frames(size)
    variants = ["llvm_ad_rgb"] if probe().llvm else []
    if probe().cuda:
        variants.insert(0, "cuda_ad_rgb")
    variants.append("scalar_rgb")
    rows = []
    for v in variants:
        spp, passes = (4, 2) if v == "scalar_rgb" or quick else (16, 4)
        rows.append(measure(v, frames, spp, passes))
    base = next((r for r in rows if r["variant"] == "llvm_ad_rgb"), None)
    print(f"Mitsuba twin, scene {SCENE} at {size[0]}x{size[1]} (physical: foamblend + normalmap + "
          "roughdielectric + fog volpath); medians")
    head = (f"{'variant':<12} {'spp':>4} {'build s':>8} {'first s':>8} {'pass s':>8} {'s/spp/MP':>9} "
            f"{'update s':>9} {'matched s':>9} {'build%':>7} {'vs llvm':>8}")
    print(head)
    print("-" * len(head))
    for r in rows:
        ratio = r["s_per_sample_per_mp"] / base["s_per_sample_per_mp"] if base else float("nan")
        r["over_llvm"] = ratio
        print(f"{r['variant']:<12} {r['spp']:>4} {r['build_s']:8.3f} {r['first_s']:8.3f} {r['pass_s']:8.3f} "
              f"{r['s_per_sample_per_mp']:9.3f} {r['update_s']:9.4f} {r['matched_s']:9.3f} "
              f"{100 * r['build_share']:6.1f}% {ratio:8.2f}")
    print("(s/spp/MP = seconds per sample per megapixel of a physical pass; build% = scene build / (build + "
          "one pass); update = in-place mi.traverse move to the next frame; vs llvm = s/spp/MP ratio)")
    return {"scene": SCENE, "size": list(size), "rows": rows,
            "scalar_over_llvm": next((r["over_llvm"] for r in rows if r["variant"] == "scalar_rgb"), None)}


if __name__ == "__main__":
    main()
