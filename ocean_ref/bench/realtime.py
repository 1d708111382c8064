"""Benchmark of the real-time renderer on this machine (llvmpipe here, the GPU driver elsewhere).

For each wave strategy at 640x360 and 1280x720 (mesh 256², the default scene's view) one frame is
split into four phases, separated by ``ctx.finish()`` so each is timed on its own:

* ``cpu``: ``Ocean.step(t)`` -- life cycle, projected mesh, surface, normal map, Frame (GerstnerPerlin:
  the numpy twin of the vertex shader is deferred to the first read of the Frame's geometry, which the
  GL path never does; the smooth normal map recomputes its per-layer parts once per lattice layer,
  every 1/noise_speed s, a ~20 ms frame the medians do not show);
* ``upload``: ``Renderer.prepare`` -- vertex buffers, normal map, (cached) textures;
* ``draw``: ``Renderer.draw(layers=False)`` -- water and skybox shaders into the RGB + mask target (the
  viewer's path; captures also write the P/N/factor layers);
* ``readback``: ``Renderer.read(layers=False)`` -- the RGB + mask attachment as numpy.

The baseline, measured in the same run on the same prepared mesh, is a bare draw with a trivial shader
(``trivial_vs/fs.glsl``: transform only, constant colour, no sky): ``draw / bare`` is the cost of the
OceanApp shading relative to just rasterising the mesh. Medians over the timed frames; ``fps_best``
sums the fastest time of each phase (the machine is shared: the median carries other people's load).
``*_cpu_ms`` are the same phases in process CPU time (every thread of this process, llvmpipe's
rasteriser threads included), a figure other processes' load changes much less than wall time.

Run: ``ocean-ref bench realtime`` (``--quick`` for fewer frames and one size).
"""

from __future__ import annotations

import statistics
import time

PHASES = ("cpu", "upload", "draw", "readback")
SIZES = ((640, 360), (1280, 720))
MESH = 256
SCENE = "gerstner_perlin.toml"


# extra rows: (label, strategy, overrides) -- the spectrum's CPU mesh path beside its texture path (the
# default), so their ratio is measured in the same run
VARIANTS = (("spectrum/mesh", "spectrum", ('waves.spectrum_path="mesh"',)),)


def _scene(strategy: str, overrides: tuple[str, ...] = ()):
    from pathlib import Path

    from realtime.scene import load_scene

    root = Path(__file__).resolve().parents[2]
    return load_scene(root / "scenes" / SCENE, [f'waves.strategy="{strategy}"', f"mesh.resolution={MESH}",
                                                *overrides])


def measure(renderer, strategy: str, size: tuple[int, int], frames: int, warmup: int = 2,
            overrides: tuple[str, ...] = (), label: str | None = None) -> dict:
    """Median seconds per phase (and the bare baseline) over ``frames`` frames after ``warmup``."""
    from realtime.ocean import Ocean

    ctx = renderer.ctx
    sc = _scene(strategy, overrides)
    ocean = Ocean(sc, size=size)
    dt = float(sc.time.dt)
    t = 0.0
    names = PHASES + ("bare",)
    rec: dict[str, list[float]] = {p: [] for p in names}
    cpu: dict[str, list[float]] = {p: [] for p in names}  # process CPU time (all threads, llvmpipe's too)
    for i in range(warmup + frames):
        t += dt
        w, c = [time.perf_counter()], [time.process_time()]
        frame = ocean.step(t)
        w.append(time.perf_counter()), c.append(time.process_time())
        renderer.prepare(frame)
        ctx.finish()
        w.append(time.perf_counter()), c.append(time.process_time())
        renderer.draw(frame, layers=False)
        ctx.finish()
        w.append(time.perf_counter()), c.append(time.process_time())
        renderer.read(size, layers=False)
        w.append(time.perf_counter()), c.append(time.process_time())
        renderer.draw_trivial(frame)
        ctx.finish()
        w.append(time.perf_counter()), c.append(time.process_time())
        if i >= warmup:
            for j, p in enumerate(names):
                rec[p].append(w[j + 1] - w[j])
                cpu[p].append(c[j + 1] - c[j])
    med = {p: statistics.median(v) for p, v in rec.items()}
    total = sum(med[p] for p in PHASES)
    best = sum(min(rec[p]) for p in PHASES)
    return {
        "strategy": label or strategy, "size": f"{size[0]}x{size[1]}", "mesh": MESH, "frames": frames,
        **{f"{p}_ms": 1e3 * med[p] for p in PHASES + ("bare",)},
        "frame_ms": 1e3 * total, "fps": 1.0 / total, "fps_best": 1.0 / best, "cpu_share": med["cpu"] / total,
        "draw_over_bare": med["draw"] / med["bare"] if med["bare"] > 0 else float("nan"),
        **{f"{p}_cpu_ms": 1e3 * statistics.median(cpu[p]) for p in names},
        "frame_cpu_ms": 1e3 * sum(statistics.median(cpu[p]) for p in PHASES),
        "visible": bool(frame.visible),
    }


def main(quick: bool = False) -> dict:
    """Run the benchmark, print a table, return ``{"renderer": ..., "rows": [...]}``."""
    from realtime.capture import shared_renderer
    from realtime.gl.context import renderer_string
    from realtime.waves import STRATEGIES

    r = shared_renderer()
    frames = 4 if quick else 15
    sizes = SIZES[:1] if quick else SIZES
    rows = [row for size in sizes
            for row in [measure(r, s, size, frames) for s in STRATEGIES]
            + [measure(r, s, size, frames, overrides=o, label=lab) for lab, s, o in VARIANTS]]
    gl = renderer_string(r.ctx)
    print(f"real-time renderer, {gl}; mesh {MESH}^2, median of {frames} frames; "
          "bare = same mesh, trivial shader")
    head = (f"{'strategy':<16} {'size':>9} {'cpu':>7} {'upload':>7} {'draw':>7} {'read':>7} {'frame':>7} "
            f"{'fps':>6} {'best':>6} {'cpu%':>5} {'bare':>7} {'draw/bare':>9}")
    print(head)
    print("-" * len(head))
    for w in rows:
        print(f"{w['strategy']:<16} {w['size']:>9} {w['cpu_ms']:7.2f} {w['upload_ms']:7.2f} "
              f"{w['draw_ms']:7.2f} {w['readback_ms']:7.2f} {w['frame_ms']:7.2f} {w['fps']:6.1f} "
              f"{w['fps_best']:6.1f} {100 * w['cpu_share']:5.1f} {w['bare_ms']:7.2f} "
              f"{w['draw_over_bare']:9.2f}")
    print("(wall ms per phase, medians; cpu = Ocean.step, read = RGB+mask readback; best = fps from the "
          "fastest frame of each phase)")
    print(f"\n{'process CPU ms':<16} {'size':>9} {'cpu':>7} {'upload':>7} {'draw':>7} {'read':>7} "
          f"{'frame':>7} {'bare':>7} {'draw/bare':>9}")
    for w in rows:
        print(f"{w['strategy']:<16} {w['size']:>9} {w['cpu_cpu_ms']:7.2f} {w['upload_cpu_ms']:7.2f} "
              f"{w['draw_cpu_ms']:7.2f} {w['readback_cpu_ms']:7.2f} {w['frame_cpu_ms']:7.2f} "
              f"{w['bare_cpu_ms']:7.2f} {w['draw_cpu_ms'] / max(w['bare_cpu_ms'], 1e-9):9.2f}")
    print(target_line(rows))
    for line in spectrum_lines(rows):
        print(line)
    return {"renderer": gl, "mesh": MESH, "frames": frames, "rows": rows}


def spectrum_lines(rows: list[dict]) -> list[str]:
    """Per size: the spectrum's texture path against its CPU mesh path, measured in this run."""
    out = []
    for size in dict.fromkeys(w["size"] for w in rows):
        tex = next((w for w in rows if w["strategy"] == "spectrum" and w["size"] == size), None)
        mesh = next((w for w in rows if w["strategy"] == "spectrum/mesh" and w["size"] == size), None)
        if tex and mesh:
            r = {p: tex[f"{p}_ms"] / mesh[f"{p}_ms"] for p in ("draw", "cpu", "upload", "frame")}
            out.append(f"spectrum {size}: texture path / mesh path: draw {r['draw']:.2f}, "
                       f"cpu {r['cpu']:.2f}, "
                       f"upload {r['upload']:.2f}, frame {r['frame']:.2f}")
    return out


TARGET_FPS, TARGET_CPU_SHARE = 15.0, 0.25  # the target for GerstnerPerlin 256^2 at 1280x720


def target_line(rows: list[dict]) -> str:
    """The target and, when the run measured it, whether this machine met it (median frame)."""
    head = (f"target: gerstner_perlin at 1280x720 >= {TARGET_FPS:g} fps with cpu <= "
            f"{100 * TARGET_CPU_SHARE:g} % of the frame")
    row = next((w for w in rows if w["strategy"] == "gerstner_perlin" and w["size"] == "1280x720"), None)
    if row is None:
        return head + " (not measured in this run)"
    met = row["fps"] >= TARGET_FPS and row["cpu_share"] <= TARGET_CPU_SHARE
    return (f"{head}: {row['fps']:.1f} fps, cpu {100 * row['cpu_share']:.1f} % -> "
            f"{'met' if met else 'NOT met'}")


if __name__ == "__main__":
    main()
