"""The order and layout in which the renderer hands the water mesh to GL (not the mesh itself).

The Frame's mesh (``Frame.indices`` over a row-major ``grid_shape`` grid) is what both renderers
draw; this module only changes how the GL side submits it, for the vertex cache of Mesa's draw module,
which llvmpipe runs on the application thread before any pixel is shaded:

* Vertex reuse is found by a direct-mapped cache of ``MAP_SIZE`` = 256 entries keyed by
  ``index % 256``, reset every ``SEGMENT_SIZE`` = 1024 indices (Mesa ``draw_pt_vsplit.c``). On the
  thesis' 256-wide grid, vertex (j, i) and its neighbour in the next row (j + 1, i) are 256 apart: the
  same slot. Every quad then evicts its own corners and each vertex runs the vertex shader ~4 times
  (:func:`vsplit_fetches` models it). Rows laid out with a stride of 258 put the two rows in different
  slots, and each vertex is shaded twice (once per row band it borders): ``vertex_stride``.
* ``Frame.indices`` lists all first triangles of the quads, then all second ones
  (:func:`realtime.mesh.grid_indices`), so the second pass re-fetches everything and draws over the
  first near-to-far pass. ``draw_order`` submits them quad by quad, row 0 (the projector's near edge)
  first, which also keeps the overdraw down for the early depth test. (Sorting by the lowest vertex
  index alone is not enough: it interleaves quad i's second triangle after quad i+1's first, and with
  the 258 stride those two fetch vertices that share a slot.)

Measured with ``ocean-ref bench realtime`` (llvmpipe, 2 cores, GerstnerPerlin 256^2 at 1280x720): the
water draw went from ~60 to ~48 ms. On a GPU the padding costs a strided copy per frame (< 0.2 ms).
The image is the same except where two surfaces meet within one step of the 24-bit depth buffer (a
handful of pixels on silhouettes and far water, 8 of 230400 at 640x360): the draw order decides those
ties (tested).
"""

from __future__ import annotations

import numpy as np

MAP_SIZE = 256  # Mesa draw module: vertex-cache slots (direct-mapped on index % MAP_SIZE)
SEGMENT_SIZE = 1024  # Mesa draw module: indices per segment (the cache is reset between segments)


def vertex_stride(cols: int) -> int:
    """The row stride (in vertices) of the GL vertex buffers for a grid ``cols`` vertices wide.

    The smallest stride >= ``cols`` whose residue modulo ``MAP_SIZE`` is neither 0 (vertically
    adjacent vertices in one slot) nor 1 (a vertex and the next row's left neighbour in one slot).
    """
    s = int(cols)
    while s % MAP_SIZE in (0, 1):
        s += 1
    return s


def draw_order(indices: np.ndarray, cols: int) -> np.ndarray:
    """The permutation of ``indices`` (T, 3) on a grid ``cols`` wide that submits the triangles quad by
    quad: sorted (stably) by the lowest row, then the lowest column, of their vertices -- both triangles
    of quad (j, i) share that corner, so they go out one after the other, row 0 first."""
    tri = np.asarray(indices, np.int64)
    key = (tri // cols).min(axis=1) * cols + (tri % cols).min(axis=1)
    return np.argsort(key, kind="stable")


def gl_indices(indices: np.ndarray, grid_shape: tuple[int, int]) -> np.ndarray:
    """``indices`` in draw order, renumbered for vertex buffers of row stride :func:`vertex_stride`."""
    cols = int(grid_shape[1])
    s = vertex_stride(cols)
    tri = np.asarray(indices, np.int64)[draw_order(indices, cols)]
    return ((tri // cols) * s + tri % cols).astype(np.uint32)


class RowPadder:
    """Copies row-major (rows * cols, C) vertex arrays into reused (rows, stride, C) host arrays.

    The padding vertices (columns ``cols..stride-1``) stay 0 and no index refers to them.
    """

    def __init__(self) -> None:
        self._host: dict[str, np.ndarray] = {}

    def __call__(self, name: str, arr: np.ndarray, grid_shape: tuple[int, int]) -> np.ndarray:
        rows, cols = int(grid_shape[0]), int(grid_shape[1])
        s = vertex_stride(cols)
        a = np.asarray(arr, np.float32)
        if s == cols:
            return np.ascontiguousarray(a)
        c = a.shape[1:]
        out = self._host.get(name)
        if out is None or out.shape != (rows, s, *c):
            out = self._host[name] = np.zeros((rows, s, *c), np.float32)
        out[:, :cols] = a.reshape(rows, cols, *c)
        return out.reshape(rows * s, *c)


def vsplit_fetches(indices: np.ndarray, map_size: int = MAP_SIZE, segment: int = SEGMENT_SIZE) -> int:
    """How many vertices Mesa's draw module fetches and shades for ``indices`` (a model of its cache).

    Per segment of ``segment`` indices (rounded down to whole triangles) the cache starts empty; an index
    ``v`` hits if slot ``v % map_size`` holds ``v``, otherwise it is fetched into that slot. A diagnostic
    (pure Python, ~1 s for a 256^2 grid), used by the tests and the benchmark notes.
    """
    idx = np.asarray(indices).ravel().tolist()
    step = segment - segment % 3
    total = 0
    for s in range(0, len(idx), step):
        slots: dict[int, int] = {}
        for v in idx[s:s + step]:
            h = v % map_size
            if slots.get(h) != v:
                slots[h] = v
                total += 1
    return total
