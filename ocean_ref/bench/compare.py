"""Benchmark of the whole ``ocean-ref compare`` on the default scene: total time and where it goes.

One compare of ``scenes/gerstner_perlin.toml`` at 640x360 (``--quick``: 320x180) with every
experiment, at the default spp, timed per stage: building the Frame, real-time rendering, reference
rendering (matched + physical), metrics, report (EXRs, PNGs, HTML/MD). Each stage is given as a share
of the total measured in the same run (the issue's target: the total under 2 minutes on 2 cores).

It also checks the issue's noise requirement: for every comparison against a noisy (path-traced)
reference, the noise of what is compared (mean per-pixel standard deviation of the mean of
``test - reference``; from paired passes where both sides are path traced) against the error it
reports (MAE), the noise-corrected RMSE (``sqrt(MSE - mean variance)``), and the same over the
"resolved" pixels (reference sigma at most 3x its median: the path tracer's noise is heavy-tailed,
sun glints carry most of it).

Run: ``ocean-ref bench compare`` (or ``python -m ocean_ref.bench.compare [--quick] [--spp N]``).
"""

from __future__ import annotations

import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
SCENE = ROOT / "scenes" / "gerstner_perlin.toml"
TARGET_S = 120.0


def main(quick: bool = False, spp: int | None = None) -> dict:
    from ..experiments import run_compare
    from ..experiments.compare import default_spp

    size = (320, 180) if quick else (640, 360)
    with tempfile.TemporaryDirectory(prefix="ocean-ref-bench-compare-") as tmp:
        t0 = time.perf_counter()
        res = run_compare(SCENE, out_dir=tmp, spp=spp, size=size, experiments="all", progress=False)
        wall = time.perf_counter() - t0
    tm = res.timings.to_dict()
    used_spp = res.metrics["spp"]
    stages = ("frame", "realtime", "reference", "metrics", "report")
    print(f"ocean-ref compare {SCENE.name} at {size[0]}x{size[1]}, {used_spp} spp "
          f"(default {default_spp(None)}), every experiment")
    print(f"{'stage':<12} {'seconds':>8} {'share':>7}")
    for s in stages:
        print(f"{s:<12} {tm[s]:8.2f} {tm[s] / tm['total']:7.1%}")
    print(f"{'total':<12} {tm['total']:8.2f} {1:7.1%}   (wall {wall:.1f} s incl. imports; target "
          f"< {TARGET_S:.0f} s: {'met' if wall < TARGET_S else 'NOT met'})")
    print(f"renders: {tm['realtime_renders']} real-time, {tm['reference_renders']} reference")
    ctrl = res.metrics["experiments"]["control"]["comparisons"][0]["metrics"]["mae"]
    print(f"control MAE {ctrl:.3g} (must be < 1e-3: {'yes' if ctrl < 1e-3 else 'NO'})")
    fog_spp = res.metrics["experiments"]["fog"]["numbers"]["spp_rounds"]
    print(f"fog pair (common random numbers): {fog_spp[-1]} spp (rounds {fog_spp})")

    print(f"\n{'comparison':<44} {'MAE':>7} {'noise':>7} {'median':>7} {'ok':>3} {'RMSE-n':>7} "
          f"{'resolved: px':>12} {'MAE':>7} {'noise':>7} {'ok':>3}")
    noise_rows = []
    for name, e in res.metrics["experiments"].items():
        for c in e["comparisons"]:
            if c["noise_sigma"] is None:
                continue
            m = c["metrics"]
            ok = c["noise_sigma"] < m["mae"]
            ok_r = m["noise_sigma_resolved"] is not None and m["noise_sigma_resolved"] < m["mae_resolved"]
            noise_rows.append({"experiment": name, "comparison": c["label"], "mae": m["mae"],
                               "noise_sigma": c["noise_sigma"], "noise_below_mae": ok,
                               "noise_sigma_median": m.get("noise_sigma_median"),
                               "rmse_noise_corrected": m.get("rmse_noise_corrected"),
                               "resolved_fraction": m.get("resolved_fraction"),
                               "mae_resolved": m.get("mae_resolved"),
                               "noise_sigma_resolved": m.get("noise_sigma_resolved"),
                               "resolved_noise_below_mae": ok_r})
            print(f"{(name + ': ' + c['label'])[:44]:<44} {m['mae']:7.4f} {c['noise_sigma']:7.4f} "
                  f"{m['noise_sigma_median']:7.4f} {'yes' if ok else 'NO':>3} "
                  f"{m['rmse_noise_corrected']:7.4f} "
                  f"{m['resolved_fraction']:12.1%} {m['mae_resolved']:7.4f} {m['noise_sigma_resolved']:7.4f} "
                  f"{'yes' if ok_r else 'NO':>3}")
    smallest = min((r["mae"] for r in noise_rows), default=None)
    out = {"control_mae": ctrl, "fog_spp": fog_spp[-1], "scene": SCENE.stem, "size": list(size),
           "spp": used_spp, "wall_s": wall,
           **tm,
           "shares": {s: tm[s] / tm["total"] for s in stages}, "target_s": TARGET_S,
           "target_met": wall < TARGET_S, "noise": noise_rows, "smallest_noisy_mae": smallest,
           "all_noise_below_mae": all(r["noise_below_mae"] for r in noise_rows),
           "all_resolved_noise_below_mae": all(r["resolved_noise_below_mae"] for r in noise_rows)}
    return out


if __name__ == "__main__":
    args = sys.argv[1:]
    n = int(args[args.index("--spp") + 1]) if "--spp" in args else None
    main(quick="--quick" in args, spp=n)
