"""How the renderer submits the mesh to GL (realtime.gl.vertex_order): row-padded vertex buffers and
triangles in draw order. The mesh must stay the same mesh; only the order and the numbering change."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from realtime.gl import vertex_order as vo
from realtime.mesh import grid_indices

ROOT = Path(__file__).resolve().parents[1]


def canonical(tri: np.ndarray) -> set[tuple[int, int, int]]:
    """Triangles as rotation-normalised tuples (winding kept, starting vertex forgotten)."""
    out = set()
    for a, b, c in tri.tolist():
        r = min((a, b, c), (b, c, a), (c, a, b))
        out.add(r)
    return out


@pytest.mark.parametrize(("cols", "want"), [(256, 258), (257, 258), (255, 255), (100, 100), (2, 2),
                                            (512, 514), (513, 514), (258, 258)])
def test_vertex_stride_avoids_the_cache_slot_collisions(cols, want):
    s = vo.vertex_stride(cols)
    assert s == want and s >= cols and s % vo.MAP_SIZE not in (0, 1)


@pytest.mark.parametrize("shape", [(16, 16), (9, 23), (30, 256), (5, 257)])
def test_gl_indices_are_the_same_triangles_with_the_same_winding(shape):
    rows, cols = shape
    idx = grid_indices(cols) if rows == cols else _grid(rows, cols)
    gl = vo.gl_indices(idx, shape)
    s = vo.vertex_stride(cols)
    assert gl.dtype == np.uint32 and gl.shape == idx.shape
    assert (gl % s < cols).all()  # no index points at a padding vertex
    back = (gl // s) * cols + gl % s
    assert canonical(back) == canonical(idx)
    # draw order: quad by quad (both triangles of a quad in a row), row 0 (the near edge) first
    quad = (back // cols).min(axis=1) * cols + (back % cols).min(axis=1)
    assert (np.diff(quad) >= 0).all()
    assert (quad[0::2] == quad[1::2]).all()


def _grid(rows: int, cols: int) -> np.ndarray:
    """grid_indices' layout for a rows x cols grid (first triangles of all quads, then the second ones)."""
    col, row = np.meshgrid(np.arange(cols - 1), np.arange(rows - 1), indexing="xy")
    a = (row * cols + col).ravel()
    b, c = a + 1, a + cols
    d = c + 1
    return np.concatenate([np.stack([a, c, b], 1), np.stack([b, c, d], 1)]).astype(np.uint32)


def test_row_padder_copies_rows_and_keeps_the_padding_zero():
    pad = vo.RowPadder()
    a = np.arange(3 * 256 * 2, dtype=np.float32).reshape(3 * 256, 2)
    p = pad("x", a, (3, 256))
    assert p.shape == (3 * 258, 2)
    q = p.reshape(3, 258, 2)
    assert np.array_equal(q[:, :256], a.reshape(3, 256, 2)) and not q[:, 256:].any()
    again = pad("x", a + 1, (3, 256))
    assert np.shares_memory(again, p)  # the host array is reused frame after frame
    assert np.array_equal(again.reshape(3, 258, 2)[:, :256], (a + 1).reshape(3, 256, 2))
    flat = pad("y", np.ones(10 * 100, np.float32), (10, 100))  # no padding needed: the array itself
    assert flat.shape == (1000,)


def test_the_vertex_cache_model_shows_the_reuse_this_order_buys():
    # Mesa's draw module (a direct-mapped 256-slot cache, reset every 1024 indices): the Frame's order on
    # the thesis' 256^2 grid shades every vertex ~3.5 times, the GL order twice (once per row band)
    n = 256
    idx = grid_indices(n)
    before = vo.vsplit_fetches(idx) / n**2
    after = vo.vsplit_fetches(vo.gl_indices(idx, (n, n))) / n**2
    assert before > 3.4 and 1.9 < after < 2.05
    # unpadded but reordered: adjacent rows share slots, still no reuse
    assert vo.vsplit_fetches(idx[vo.draw_order(idx, n)]) / n**2 > 3.4


@pytest.mark.gl
def test_the_reordered_mesh_draws_the_same_image_but_for_depth_ties(gl_ctx, monkeypatch):
    # the same Frame drawn in the Frame's own order (no padding) and in the GL order: identical except
    # where two surfaces meet within one step of the 24-bit depth buffer (silhouettes, far water), where
    # the draw order decides which one wins the depth test
    from realtime.gl import Renderer
    from realtime.ocean import build_frame
    from realtime.scene import load_scene

    sc = load_scene(ROOT / "scenes" / "gerstner_perlin.toml", ["mesh.resolution=256"])
    frame = build_frame(sc, 2.0, size=(640, 360))
    r = Renderer(gl_ctx)
    new = r.render(frame, layers=True)
    r.release()
    monkeypatch.setattr(vo, "vertex_stride", lambda cols: int(cols))
    monkeypatch.setattr(vo, "draw_order", lambda idx, cols: np.arange(len(idx)))
    r = Renderer(gl_ctx)
    old = r.render(frame, layers=True)
    r.release()
    assert np.array_equal(new.layers["mask"], old.layers["mask"])
    diff = np.abs(new.rgb - old.rgb).max(-1) > 0
    assert diff.mean() < 1e-4, diff.sum()  # measured: 8 of 230400 pixels
    d_old, d_new = old.layers["distance"][diff], new.layers["distance"][diff]
    # window depth ~ 1 - near/d: one 2^-24 step is d^2 / (near 2^24) metres at distance d
    step = d_old.astype(np.float64) ** 2 / (frame.camera.near * 2.0**24)
    assert (np.abs(d_new - d_old) <= 2.0 * step).all(), np.abs(d_new - d_old) / step  # measured <= 1.5
