"""The real-time benchmark's bookkeeping on a tiny run (speed itself is never asserted)."""

from __future__ import annotations

import math

import pytest

from realtime.errors import GLContextError

pytestmark = pytest.mark.gl


def test_measure_splits_the_frame_into_its_phases():
    from ocean_ref.bench import realtime as bench
    from realtime.capture import shared_renderer

    try:
        r = shared_renderer()
    except GLContextError as e:
        pytest.skip(f"no headless OpenGL context: {e}")
    bench_mesh = bench.MESH
    bench.MESH = 16  # a tiny mesh: this checks the arithmetic, not the speed
    try:
        row = bench.measure(r, "gerstner_perlin", (32, 18), frames=2, warmup=1)
    finally:
        bench.MESH = bench_mesh
    phases = [row[f"{p}_ms"] for p in bench.PHASES]
    assert all(v > 0 for v in phases) and row["bare_ms"] > 0
    assert row["frame_ms"] == pytest.approx(sum(phases))
    assert row["fps"] == pytest.approx(1e3 / row["frame_ms"])
    assert row["fps_best"] >= row["fps"] * (1 - 1e-9)
    assert row["cpu_share"] == pytest.approx(row["cpu_ms"] / row["frame_ms"])
    assert math.isclose(row["draw_over_bare"], row["draw_ms"] / row["bare_ms"])
    assert row["size"] == "32x18" and row["mesh"] == 16 and row["visible"]


def test_the_target_line_says_whether_the_run_met_it():
    from ocean_ref.bench.realtime import target_line

    def row(fps, share, size="1280x720", strategy="gerstner_perlin"):
        return {"strategy": strategy, "size": size, "fps": fps, "cpu_share": share}

    assert target_line([row(16.9, 0.057)]).endswith("16.9 fps, cpu 5.7 % -> met")
    assert target_line([row(14.99, 0.05)]).endswith("-> NOT met")
    assert target_line([row(20.0, 0.26)]).endswith("-> NOT met")  # fast but the CPU share is too high
    assert target_line([row(30.0, 0.05, size="640x360")]).endswith("(not measured in this run)")
