"""Benchmark of the ocean pipeline: ``Ocean.step`` per frame, split into the strategy's own work, the
mesh placement and the Frame assembly, at 128² and 256²; plus the share of the projected grid that
lands inside the view for each shipped scene (the cost of the thesis' bounding-box placement); and
``build_frame`` at t = 1e6 s against t = 1 s (closed-form time: the ratio is about 1).

Times are medians over repeated frames (on a shared machine repeat the run: the parts are separate
medians and carry the machine's noise). Each row also gives the ratio to a baseline measured in the
same run (``np.sin`` over the same number of float32 values), so figures from different machines
compare. Run with ``ocean-ref bench frame`` (``--quick`` for fewer frames).
"""

from __future__ import annotations

import time
from pathlib import Path

import numpy as np

from realtime.camera import CameraState
from realtime.mesh import MeshData
from realtime.ocean import Ocean
from realtime.scene import load_scene

SCENES = Path(__file__).resolve().parents[2] / "scenes"


def _median_ms(fn, reps: int) -> float:
    """Median wall time (ms) of ``reps`` calls after one warm-up call."""
    fn()  # warm-up (caches, first allocation)
    ts = []
    for _ in range(reps):
        t0 = time.perf_counter()
        fn()
        ts.append(time.perf_counter() - t0)
    return float(np.median(ts) * 1e3)


def _bench_strategy(sc, name: str, n: int, reps: int) -> tuple[float, float, float]:
    """(Ocean.step, strategy alone, mesh placement alone) median ms for one strategy on an n² grid."""
    oc = Ocean(sc, name)
    oc.step(0.0)
    clock = iter(np.arange(1, 10 * reps + 10) / 60.0)
    step = _median_ms(lambda: oc.step(next(clock)), reps)
    s, m = oc.strategy, oc.mesh
    proj = oc.frame().projector
    x0, z0 = m.x.ravel().copy(), m.z.ravel().copy()

    def strat():
        t = next(clock)
        s.advance(t, 1 / 60)
        s.surface(x0, z0, t)
        s.normal_map(t)

    st = _median_ms(strat, reps)
    mesh = MeshData(n)
    place = _median_ms(lambda: mesh.update_mesh_position(proj, s.max_amp, s.horizontal_offset), reps)
    return step, st, place


TIMES = (1.0, 1e3, 1e6)  # s: build_frame at these times, as ratios to the first (closed-form time)


def _bench_time(reps: int) -> dict:
    """``build_frame`` (life cycle, mesh, Frame; no GL) of every wave strategy at :data:`TIMES`, as
    ratios to ``t = 1 s``: the life cycle is a function of t, so ``t = 1e6`` costs what ``t = 1`` does
    (it stepped from 0 once: about 6e7 steps at 60 fps)."""
    from realtime.ocean import build_frame

    sc = load_scene(SCENES / "thesis.toml").with_values(mesh__resolution=64, waves__lifetime=2.0,
                                                        waves__fade_time=0.5)
    rows = {}
    print(f"\nbuild_frame at time t vs t = {TIMES[0]:g} s (thesis scene, 64², life 2 s: many re-draws):")
    print(f"{'strategy':16} " + " ".join(f"{'t=' + format(t, 'g'):>10}" for t in TIMES) + "   ratio")
    for name in ("sines", "gerstner", "gerstner_perlin"):
        build_frame(sc, TIMES[0], name).positions  # warm-up
        runs = np.empty((reps, len(TIMES)))
        for r in range(reps):  # interleaved, so that a change of the machine's load hits every t alike
            for c, t in enumerate(TIMES):
                t0 = time.perf_counter()
                build_frame(sc, t, name).positions
                runs[r, c] = (time.perf_counter() - t0) * 1e3
        ms = list(np.median(runs, axis=0))
        rows[name] = {"ms": dict(zip(map(str, TIMES), ms, strict=True)), "ratio_max_to_first": ms[-1] / ms[0]}
        print(f"{name:16} " + " ".join(f"{m:8.2f}ms" for m in ms) + f"  {ms[-1] / ms[0]:6.2f}")
    return rows


def main(quick: bool = False) -> dict:
    from realtime.waves import STRATEGIES

    reps = 5 if quick else 25
    sizes = (128,) if quick else (128, 256)
    base_scene = load_scene(SCENES / "gerstner_perlin.toml")
    out: dict = {"frames": [], "fraction_in_view": {}}
    print(f"{'strategy':16} {'grid':>6} {'step ms':>8} {'strategy ms':>12} {'mesh ms':>8} "
          f"{'frame ms':>9} {'ns/vertex':>10} {'x sin':>7}")
    for n in sizes:
        sc = base_scene.with_values(mesh__resolution=n)
        x = np.random.default_rng(0).random(n * n, dtype=np.float32)
        base = _median_ms(lambda x=x: np.sin(x), reps)
        for name in sorted(STRATEGIES):
            step, st, mesh = _bench_strategy(sc, name, n, reps)
            row = dict(strategy=name, grid=n, step_ms=step, strategy_ms=st, mesh_ms=mesh,
                       frame_ms=max(step - st, 0.0), ns_per_vertex=step * 1e6 / (n * n), baseline_sin_ms=base,
                       ratio_to_sin=step / base)
            out["frames"].append(row)
            print(f"{name:16} {n:>4}² {step:8.2f} {st:12.2f} {mesh:8.2f} {row['frame_ms']:9.2f} "
                  f"{row['ns_per_vertex']:10.1f} {row['ratio_to_sin']:7.1f}")
        print(f"{'(np.sin baseline)':16} {n:>4}² {base:8.3f}")
    out["time"] = _bench_time(reps)
    print("\nshare of grid points inside the view (thesis' bounding-box placement):")
    for p in sorted(SCENES.glob("*.toml")):
        sc = load_scene(p)
        oc = Ocean(sc, "flat")  # the placement depends on the band, not on the waves: flat is cheapest
        f = oc.frame()
        frac = oc.mesh.fraction_in_view(CameraState.from_scene(sc.camera)) if f.visible else 0.0
        out["fraction_in_view"][p.stem] = frac
        print(f"  {p.stem:18} {frac:6.1%}")
    return out


if __name__ == "__main__":
    main()
