"""Matplotlib figures of the experiments (the report's Agg figures, PNG bytes with fixed metadata)."""

from __future__ import annotations

import numpy as np

from ..report.figures import figure_png, new_figure


def _fig(w=6.4, h=3.4):
    fig = new_figure(w, h)
    return None, fig, fig.add_subplot()


def _png(_plt, fig) -> bytes:
    return figure_png(fig)


def fresnel_curves(n: float, p_scene: float, p_view: float, p_hemi: float, hist_edges, hist_counts) -> bytes:
    """F(theta) exact / Schlick / power terms over incidence angle, with this view's angle histogram."""
    from ..analysis.fresnel import fresnel_exact, fresnel_power, fresnel_schlick

    plt, fig, ax = _fig()
    th = np.linspace(0.0, 90.0, 361)
    mu = np.cos(np.radians(th))
    centres = 0.5 * (np.asarray(hist_edges[1:]) + np.asarray(hist_edges[:-1]))
    ax2 = ax.twinx()
    counts = np.asarray(hist_counts, float)
    ax2.bar(centres, counts / max(counts.sum(), 1.0), width=np.diff(hist_edges), color="0.85",
            label="pixels of this view")
    ax2.set_ylabel("fraction of water pixels")
    ax.set_zorder(ax2.get_zorder() + 1)
    ax.patch.set_visible(False)
    ax.plot(th, fresnel_exact(mu, n), "k-", lw=2, label=f"exact (n={n:g})")
    ax.plot(th, fresnel_schlick(mu, n), "C0--", label="Schlick")
    ax.plot(th, fresnel_power(mu, p_scene), "C3-", label=f"(1-cos)^{p_scene:g} (scene)")
    ax.plot(th, fresnel_power(mu, p_view), "C2:", lw=2, label=f"(1-cos)^{p_view:.2f} (best, this view)")
    ax.plot(th, fresnel_power(mu, p_hemi), "C1-.", label=f"(1-cos)^{p_hemi:.2f} (best, hemisphere)")
    ax.set_xlabel("incidence angle theta (degrees)")
    ax.set_ylabel("reflectance F")
    ax.set_xlim(0, 90)
    ax.set_ylim(0, 1)
    ax.legend(loc="upper left", fontsize=7)
    return _png(plt, fig)


def error_vs(x_label: str, series: dict[str, tuple[np.ndarray, np.ndarray]], y_label: str = "MAE") -> bytes:
    """Line plot of binned errors: ``series = {label: (bin centres, values)}``."""
    plt, fig, ax = _fig()
    for i, (label, (x, y)) in enumerate(series.items()):
        ax.plot(x, y, f"C{i}o-", ms=3, label=label)
    ax.set_xlabel(x_label)
    ax.set_ylabel(y_label)
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8)
    return _png(plt, fig)


def masks(panels: dict[str, np.ndarray]) -> bytes:
    """Side-by-side grey images of masks or weights in [0, 1]."""
    k = len(panels)
    first = next(iter(panels.values()))
    h, w = first.shape[:2]
    fig = new_figure(3.2 * k, 3.2 * h / w + 0.5)
    axes = fig.subplots(1, k)
    for ax, (title, img) in zip(np.atleast_1d(axes), panels.items(), strict=True):
        ax.imshow(img, cmap="gray" if np.ndim(img) == 2 else None, vmin=0, vmax=1, interpolation="nearest")
        ax.set_title(title, fontsize=8)
        ax.axis("off")
    return figure_png(fig)


def binned(x: np.ndarray, y: np.ndarray, edges) -> tuple[np.ndarray, np.ndarray]:
    """Mean of ``y`` per bin of ``x`` (bins without samples left out)."""
    e = np.asarray(edges, float)
    idx = np.digitize(x, e) - 1
    ok = (idx >= 0) & (idx < e.size - 1)
    s = np.bincount(idx[ok], weights=y[ok], minlength=e.size - 1)
    c = np.bincount(idx[ok], minlength=e.size - 1)
    keep = c > 0
    return (0.5 * (e[1:] + e[:-1]))[keep], s[keep] / c[keep]
