"""Benchmark of every wave strategy's per-frame update at 128² and 256² vertices, and of height queries.

Per frame: ``advance(t, dt)`` + ``surface(x0, z0, t)`` + ``normal_map(t)`` on a fixed grid of rest
points (a 400 m square, the scale of the projected mesh near the camera) with the default
``[waves]`` section (8 waves, 4 octaves, 256² normal map). For ``gerstner_perlin`` two more rows
split it: the CPU side the thesis runs each frame (``advance`` + ``normal_map``, independent of the
grid size) and the numpy vertex-shader twin (``surface``, needed for the Frame); for the spectrum
the CPU side of its texture path (the FFT step and the cascade maps' copy for GL, no sampling).

Figures are medians over frames and over rounds; the baseline, one ``np.sin`` over the same float32
grid, is timed in every round next to the strategies, and each row gives its ratio to it, so runs
on a busy or a different machine compare. The spectrum (default: 256² FFT, 3 cascades) is also
given as a ratio to Gerstner (8 waves) in CPU and wall time, split into its FFT step and its
sampling, and on a moving grid (new rest points every frame: the bilinear weights rebuilt; the
static grid reuses them, as a camera at rest does). The spectrum's default path is the texture path
(``waves.spectrum_path = "texture"``), whose CPU step is the FFT step and the atlas copy at any
camera motion; the ``spectrum`` rows without that name time the mesh path. The height queries
(:mod:`realtime.query`, 1e5 random points within 200 m: each kernel backend, the compiled Dr.Jit one
(:mod:`realtime.query_jit`, the default where usable) and the numpy kernels, on 1 and on 2 threads,
and the float64 reference ``exact=True``) as a ratio to one FFT step measured in the same rounds, in
CPU time (the threads' time summed) and in wall time; and the compiled backend's first call per
strategy (its kernel compiled, or loaded from Dr.Jit's disk cache), measured once. Run with
``ocean-ref bench strategies`` (``--quick``: fewer rounds and frames).
"""

from __future__ import annotations

import os
import time

import numpy as np

from realtime.scene import Waves
from realtime.waves import STRATEGIES, make_strategy

DT = 1.0 / 60.0


def _frames_ms(fn, frames: int) -> tuple[float, float]:
    """Median wall and process-CPU time (ms) of ``frames`` calls of ``fn(i)`` after a warm-up call.

    CPU time does not count the time slices other processes take, so on a shared machine it is the
    steadier of the two (it still carries their cache and memory-bandwidth contention).
    """
    fn(0)
    ts, cs = [], []
    for i in range(1, frames + 1):
        c0, t0 = time.process_time(), time.perf_counter()
        fn(i)
        ts.append(time.perf_counter() - t0)
        cs.append(time.process_time() - c0)
    return float(np.median(ts) * 1e3), float(np.median(cs) * 1e3)


def _jobs(n: int):
    """(row name, callable(i)) for an n x n grid."""
    u = np.linspace(-200.0, 200.0, n, dtype=np.float32)
    x0, z0 = (a.ravel().copy() for a in np.meshgrid(u, u))
    jobs = [("baseline np.sin", lambda i: np.sin(x0))]
    w = Waves()
    for name in STRATEGIES:
        s = make_strategy(name, w)
        s.advance(0.0, DT)

        def step(i, s=s):
            t = 10.0 + i * DT
            s.advance(t, DT)
            s.surface(x0, z0, t)
            s.normal_map(t)  # None at once for all but gerstner_perlin

        jobs.append((name, step))
        if s.gpu_displacement and name == "gerstner_perlin":
            def cpu_side(i, s=s):
                t = 20.0 + i * DT
                s.advance(t, DT)
                s.normal_map(t)

            jobs.append((f"{name} CPU side (advance + normal map)", cpu_side))
            jobs.append((f"{name} shader twin (surface)", lambda i, s=s: s.surface(x0, z0, 10.0 + i * DT)))
        if name == "spectrum":  # its two halves: the FFTs of a new time, the sampling at the grid
            jobs.append((f"{name} FFT step (fields at t)", lambda i, s=s: s.fields(30.0 + i * DT)))
            jobs.append((f"{name} sampling (surface)", lambda i, s=s: s.surface(x0, z0, s._now)))
            # the texture path's CPU side (the default): the FFTs and the atlas copy, no sampling
            jobs.append((f"{name} texture path (fields + cascade maps)",
                         lambda i, s=s: s.cascade_maps(40.0 + i * DT)))
            # a moving camera: the projected grid's rest points change every frame (weights rebuilt)
            x1 = x0 + np.float32(0.01)

            def moving(i, s=s, grids=(x0, x1)):
                t = 40.0 + i * DT
                s.advance(t, DT)
                s.surface(grids[i & 1], z0, t)

            jobs.append((f"{name} moving grid (weights rebuilt)", moving))
    return jobs


QUERY_POINTS = 100_000


def _query_jobs():
    """(row name, callable(i)): height queries at QUERY_POINTS random points within 200 m, next to
    one FFT step of the spectrum (the query's reference cost). Each kernel backend
    (:func:`realtime.query.backend_of`: the compiled ``drjit`` one where usable, and ``numpy``) on 1
    and on 2 threads (drjit: its pool's size; numpy: threads over the blocks), and the float64
    reference path (``exact=True``); the spectrum's queries at the time of its last FFT step (the
    frame's grids, as a game asks during a frame) and at a new time (which costs that FFT step first);
    GerstnerPerlin, Perlin noise and flat water at the defaults."""
    from realtime.query import query
    from realtime.query_jit import available

    xz = np.random.default_rng(0).uniform(-200.0, 200.0, (QUERY_POINTS, 2))
    w = Waves()
    backends = (("drjit",) if available() else ()) + ("numpy",)
    jobs = []
    for name in ("sines", "gerstner", "spectrum"):
        s = make_strategy(name, w)
        s.advance(10.0, DT)
        query(s, xz[:10], 10.0, exact=True)  # builds the float64 twin once
        t_of = (lambda i: 10.0) if name == "spectrum" else (lambda i: 10.0 + i * DT)
        for be in backends:
            for threads in (1, 2):
                jobs.append((f"query {QUERY_POINTS:.0e} points: {name} {be} {threads} thread"
                             + ("s" if threads > 1 else ""),
                             lambda i, s=s, t_of=t_of, be=be, th=threads: query(
                                 s, xz, t_of(i), with_velocity=False, workers=th, backend=be)))
            if name == "spectrum":
                jobs.append((f"query {QUERY_POINTS:.0e} points: {name} {be} (+ velocity)",
                             lambda i, s=s, be=be: query(s, xz, 10.0, backend=be)))
                jobs.append((f"query {QUERY_POINTS:.0e} points: {name} {be} (new time: + FFT step)",
                             lambda i, s=s, be=be: query(s, xz, 20.0 + i * DT, with_velocity=False,
                                                         backend=be)))
        jobs.append((f"query {QUERY_POINTS:.0e} points: {name} (exact=True, float64)",
                     lambda i, s=s: query(s, xz, 10.0 + i * DT, with_velocity=False, exact=True)))
        if name == "spectrum":
            jobs.append(("spectrum FFT step (fields at t)", lambda i, s=s: s.fields(30.0 + i * DT)))
    # the other strategies at the defaults: GerstnerPerlin's exact Gerstner sum (a wave-sum kernel),
    # flat water and Perlin noise (height fields: their own surface at the points, no inversion)
    for name in ("gerstner_perlin", "perlin", "flat"):
        s = make_strategy(name, w)
        s.advance(10.0, DT)
        jobs.append((f"query {QUERY_POINTS:.0e} points: {name} (default)",
                     lambda i, s=s: query(s, xz, 10.0 + i * DT, with_velocity=False)))
        if name == "perlin":
            jobs.append((f"query {QUERY_POINTS:.0e} points: {name} numpy (2 threads)",
                         lambda i, s=s: query(s, xz, 10.0 + i * DT, with_velocity=False, backend="numpy")))
    return jobs


def _query_first_calls() -> dict:
    """The compiled backend's first call per strategy in this process (Dr.Jit's in-memory kernel
    cache flushed first): wall ms, and whether its kernel was compiled (LLVM backend ms) or loaded
    from Dr.Jit's disk cache (~/.drjit); {} where the backend is not usable."""
    from realtime.query import query
    from realtime.query_jit import available

    if not available():
        return {}
    import drjit as dr

    xz = np.random.default_rng(1).uniform(-200.0, 200.0, (QUERY_POINTS, 2))
    out = {}
    for name in ("sines", "gerstner", "spectrum"):
        s = make_strategy(name, Waves())
        s.advance(10.0, DT)
        if name == "spectrum":
            s.fields(10.0)  # the FFT step is not the query's first call
        dr.flush_kernel_cache()
        t0 = time.perf_counter()
        with dr.scoped_set_flag(dr.JitFlag.KernelHistory):
            query(s, xz, 10.0, with_velocity=False, backend="drjit")
            h = [e for e in dr.kernel_history() if e["type"] == dr.KernelType.JIT]
        ms = (time.perf_counter() - t0) * 1e3
        t1 = time.perf_counter()
        query(s, xz, 10.0, with_velocity=False, backend="drjit")
        main = max(h, key=lambda e: e["operation_count"])  # the Newton kernel (the others copy outputs)
        out[name] = {"first_ms": ms, "second_ms": (time.perf_counter() - t1) * 1e3,
                     "compile_ms": float(main["backend_time"]), "from_disk_cache": bool(main["cache_disk"])}
    return out


def main(quick: bool = False) -> dict:
    """Run the benchmark, print a table, return ``{size: {row: {ms, cpu_ms, ns_per_vertex, ratio,
    cpu_ratio, rounds_ms}}, "loadavg_1min": {...}}``."""
    rounds, frames = (2, 8) if quick else (5, 30)
    load_before = os.getloadavg()[0]
    results: dict = {}
    for n in (128, 256):
        jobs = _jobs(n)
        per = {name: [] for name, _ in jobs}
        for _ in range(rounds):
            for name, fn in jobs:  # interleaved: every round times the baseline next to the rows
                per[name].append(_frames_ms(fn, frames))
        base = float(np.median([w for w, _ in per["baseline np.sin"]]))
        base_cpu = float(np.median([c for _, c in per["baseline np.sin"]]))
        rows = {}
        for name, vals in per.items():
            ms = float(np.median([w for w, _ in vals]))
            cpu = float(np.median([c for _, c in vals]))
            rows[name] = {"ms": ms, "cpu_ms": cpu, "ns_per_vertex": ms * 1e6 / (n * n),
                          "ratio": ms / base, "cpu_ratio": cpu / base_cpu if base_cpu > 0 else float("nan"),
                          "rounds_ms": [float(w) for w, _ in vals]}
        results[f"{n}x{n}"] = rows
    per: dict = {}
    for _ in range(rounds):  # the queries, interleaved with the FFT step they are priced against
        for name, fn in _query_jobs():
            per.setdefault(name, []).append(_frames_ms(fn, max(3, frames // 6)))
    fft = float(np.median([c for _, c in per["spectrum FFT step (fields at t)"]]))
    fft_wall = float(np.median([w for w, _ in per["spectrum FFT step (fields at t)"]]))
    results["query"] = {name: {"ms": float(np.median([w for w, _ in v])),
                               "cpu_ms": float(np.median([c for _, c in v])),
                               "x_fft_step": float(np.median([c for _, c in v])) / fft,
                               "x_fft_step_wall": float(np.median([w for w, _ in v])) / fft_wall}
                        for name, v in per.items()}
    results["query_first_call"] = _query_first_calls()
    load = (load_before, os.getloadavg()[0])
    results["loadavg_1min"] = {"before": load[0], "after": load[1], "cpus": os.cpu_count()}
    print(f"strategies: per-frame update, median of {rounds} rounds x {frames} frames "
          f"(default [waves]: 8 waves, 4 octaves, 256^2 normal map); load average "
          f"{load[0]:.1f} -> {load[1]:.1f} on {os.cpu_count()} CPUs")
    print(f"{'grid':>8} {'row':<48} {'ms/frame':>9} {'ns/vertex':>10} {'x baseline':>11} "
          f"{'cpu ms':>8}")
    for size, rows in results.items():
        if size in ("loadavg_1min", "query", "query_first_call"):
            continue
        for name, r in rows.items():
            print(f"{size:>8} {name:<48} {r['ms']:9.3f} {r['ns_per_vertex']:10.1f} {r['ratio']:11.1f} "
                  f"{r['cpu_ms']:8.3f}")
    for size in ("128x128", "256x256"):
        ge = results[size]["gerstner"]
        # the texture path (the default: GL samples the cascades) first, then the mesh path's rows
        for row in ("spectrum texture path (fields + cascade maps)", "spectrum",
                    "spectrum moving grid (weights rebuilt)"):
            sp = results[size][row]
            sp["x_gerstner_cpu"] = sp["cpu_ms"] / ge["cpu_ms"]
            sp["x_gerstner"] = sp["ms"] / ge["ms"]
            print(f"{size}: {row} ({Waves().fft_size}^2 FFT, {Waves().cascades} cascades) = "
                  f"{sp['x_gerstner_cpu']:.2f} x gerstner ({Waves().wave_count} waves) in CPU time, "
                  f"{sp['x_gerstner']:.2f} x in wall time; {sp['cpu_ms']:.1f} ms CPU, {sp['ms']:.1f} ms "
                  f"wall per step (target <= 12 ms)")
    print(f"{'query':>8} {'row':<56} {'ms':>9} {'cpu ms':>10} {'x FFT step':>11} {'(wall)':>7}")
    for name, r in results["query"].items():
        print(f"{'':>8} {name:<56} {r['ms']:9.3f} {r['cpu_ms']:10.3f} {r['x_fft_step']:11.2f} "
              f"{r['x_fft_step_wall']:7.2f}")
    for name, r in results["query_first_call"].items():
        how = ("loaded from Dr.Jit's disk cache" if r["from_disk_cache"]
               else f"compiled in {r['compile_ms']:.0f} ms")
        print(f"query first call (drjit, {name}): {r['first_ms']:.1f} ms ({how}), "
              f"then {r['second_ms']:.1f} ms")
    return results


if __name__ == "__main__":
    main()
