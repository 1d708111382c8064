"""Benchmark of the judge's metrics, error maps and report at the compare size (640x360).

Each stage is timed (median of repeats) and reported as a ratio to the baseline measured in the same
run: one vectorised numpy pass over the image pair (``mae``). The last row is the whole image-pair
mode (read two EXRs, every metric, bands, error.exr, PNGs, report, metrics.json).
"""

from __future__ import annotations

import statistics
import tempfile
import time
from pathlib import Path

import numpy as np


def _time(fn, repeats: int) -> float:
    fn()  # warm-up (imports, caches)
    out = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        fn()
        out.append(time.perf_counter() - t0)
    return statistics.median(out)


def _images(w: int, h: int):
    rng = np.random.default_rng(1)
    y, x = np.mgrid[0:h, 0:w] / max(w, h)
    base = 0.2 + 0.15 * np.sin(12 * x + 3 * y)[..., None] * np.array([0.6, 0.8, 1.0])
    ref = (base + 2.0 * (rng.random((h, w, 1)) > 0.995)).astype(np.float32)  # a few HDR glints
    test = np.clip(ref + rng.normal(0.0, 0.02, ref.shape), 0.0, None).astype(np.float32)
    var = np.full(ref.shape, 0.02**2, np.float32)
    dist = np.broadcast_to(np.linspace(1.0, 1000.0, h)[:, None], (h, w)).astype(np.float32)
    return test, ref, var, dist


def main(quick: bool = False) -> dict:
    from realtime.exr import write_exr

    from .. import metrics as M
    from ..report import error_map_png
    from ..report.image_pair import compare_exr_files
    from ..tolerances import load_tolerances

    w, h = (320, 180) if quick else (640, 360)
    repeats = 2 if quick else 5
    test, ref, var, dist = _images(w, h)

    def fresh():
        return M.PairErrors(test, ref, var)

    def bands():
        p = fresh()
        p.ciede2000, p.flip  # noqa: B018  (maps computed once, as in compare)
        M.band_table(p, {"distance_m": (dist, [0, 10, 30, 100, 300, 1000])})

    stages = {
        "mae (baseline: one numpy pass)": lambda: M.mae(test, ref),
        "rmse": lambda: M.rmse(test, ref),
        "relative_mse": lambda: M.relative_mse(test, ref),
        "ciede2000 map": lambda: M.ciede2000_map(test, ref),
        "hdr_flip map": lambda: M.hdr_flip_map(test, ref),
        "every metric (PairErrors)": lambda: M.compute_all(fresh()),
        "every metric + band table": bands,
        "false-colour map PNG": lambda: error_map_png(np.abs(test - ref).mean(-1), "abs"),
    }
    with tempfile.TemporaryDirectory() as d:
        dd = Path(d)
        write_exr(dd / "t.exr", {"RGB": test})
        write_exr(dd / "r.exr", {"RGB": ref, "variance": var, "distance": dist})
        tol = load_tolerances()
        stages["whole image-pair compare"] = lambda: compare_exr_files(dd / "t.exr", dd / "r.exr", dd / "out",
                                                                       tol, say=lambda m: None)
        times = {k: _time(fn, repeats) for k, fn in stages.items()}
    base = times["mae (baseline: one numpy pass)"]
    print(f"metrics benchmark, {w}x{h}, median of {repeats}")
    print(f"  {'stage':<34} {'seconds':>9} {'x baseline':>11}")
    for k, t in times.items():
        print(f"  {k:<34} {t:>9.4f} {t / base:>11.1f}")
    return {"size": [w, h], "repeats": repeats, "seconds": times,
            "ratio_to_baseline": {k: t / base for k, t in times.items()}}


if __name__ == "__main__":
    main()
