"""PNG pictures for reports: tone-mapped previews, false-colour error maps with a colour bar, plots.

Plots use matplotlib's object API with the Agg canvas (no pyplot state, no display). PNG metadata is
fixed, so the same numbers give the same bytes.
"""

from __future__ import annotations

import io

import numpy as np

from realtime.exr import tonemap_srgb

NONFINITE_RGB = (0, 255, 0)  # NaN / inf pixels in a false-colour map are drawn bright green


def new_figure(width_in: float = 6.0, height_in: float = 3.5):
    """A matplotlib Figure on an Agg canvas (thread- and display-free)."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    fig = Figure(figsize=(width_in, height_in), dpi=100, layout="constrained")
    FigureCanvasAgg(fig)
    return fig


def figure_png(fig) -> bytes:
    """The figure as PNG bytes (deterministic metadata)."""
    buf = io.BytesIO()
    fig.savefig(buf, format="png", metadata={"Software": None})
    return buf.getvalue()


def array_png(img8: np.ndarray) -> bytes:
    """An 8-bit (H, W, 3) or (H, W) array as PNG bytes."""
    from PIL import Image

    buf = io.BytesIO()
    Image.fromarray(np.ascontiguousarray(img8)).save(buf, format="PNG")
    return buf.getvalue()


def preview_png(rgb: np.ndarray, exposure: float = 0.0) -> bytes:
    """Linear HDR radiance -> sRGB 8-bit preview PNG (``realtime.exr.tonemap_srgb``)."""
    return array_png(tonemap_srgb(np.asarray(rgb, np.float32), exposure))


def default_range(values: np.ndarray, percentile: float = 99.0) -> float:
    """Upper end of a false-colour scale: the given percentile of the finite values (1 if none > 0)."""
    v = np.asarray(values, np.float64)
    v = v[np.isfinite(v)]
    hi = float(np.percentile(v, percentile)) if v.size else 0.0
    return hi if hi > 0 else 1.0


def false_colour(values: np.ndarray, vmin: float, vmax: float, cmap: str = "magma") -> np.ndarray:
    """Scalar map (H, W) -> 8-bit RGB through a matplotlib colour map, linear from vmin to vmax."""
    import matplotlib

    v = np.asarray(values, np.float64)
    bad = ~np.isfinite(v)
    x = np.clip((np.where(bad, vmin, v) - vmin) / max(vmax - vmin, 1e-300), 0.0, 1.0)
    rgb = (matplotlib.colormaps[cmap](x)[..., :3] * 255.0 + 0.5).astype(np.uint8)
    rgb[bad] = NONFINITE_RGB
    return rgb


def error_map_png(values: np.ndarray, label: str, vmin: float = 0.0, vmax: float | None = None,
                  cmap: str = "magma") -> tuple[bytes, tuple[float, float]]:
    """A false-colour map with a colour bar legend labelled ``label``; returns (png, (vmin, vmax)).

    ``vmax`` defaults to the 99th percentile of the finite values (values above saturate).
    """
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.cm import ScalarMappable
    from matplotlib.colors import Normalize
    from matplotlib.figure import Figure

    v = np.asarray(values, np.float64)
    if vmax is None:
        vmax = default_range(v)
    h, w = v.shape
    scale = max(1.0, 480.0 / w)  # small images are enlarged so the legend stays readable
    iw, ih, bar = w * scale, max(h * scale, 120.0), 110.0  # pixels; the colour bar strip on the right
    fig = Figure(figsize=((iw + bar) / 100.0, ih / 100.0), dpi=100)  # fixed layout: one draw, no solver
    FigureCanvasAgg(fig)
    ax = fig.add_axes((0.0, 0.0, iw / (iw + bar), 1.0))
    ax.imshow(false_colour(v, vmin, vmax, cmap), interpolation="nearest", aspect="auto")
    ax.set_axis_off()
    cax = fig.add_axes(((iw + 12.0) / (iw + bar), 0.06, 14.0 / (iw + bar), 0.88))
    fig.colorbar(ScalarMappable(Normalize(vmin, vmax), cmap=cmap), cax=cax, label=label)
    return figure_png(fig), (float(vmin), float(vmax))
