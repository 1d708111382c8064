"""Checking and normalising the arrays every metric takes (shapes, masks, variance, non-finite values).

Conventions shared by all metrics of :mod:`ocean_ref.metrics`:

* ``test`` and ``ref`` have the same shape. An array with ``ndim >= 3`` holds channels on its last axis
  (``(H, W, C)``, or ``(N, H, W, C)`` for a stack); an array with ``ndim <= 2`` is single-channel.
  The *pixel shape* is the shape without the channel axis.
* ``mask`` (optional) is a boolean array of the pixel shape; only pixels where it is True count.
* ``variance`` (optional) is the variance of the *reference pixel estimate* (the variance of the mean,
  i.e. the per-sample variance divided by the sample count), of the full shape or of the pixel shape.
* NaN / inf: with ``nan_policy="raise"`` (the default) a non-finite value in either image raises
  :class:`~ocean_ref.errors.MetricError` naming how many pixels and the first one; with ``"omit"`` such
  pixels (any channel non-finite in either image, or in the variance) are left out of every metric, in
  the manner of ``scipy.stats``' ``nan_policy``. A metric never returns NaN silently.
"""

from __future__ import annotations

import numpy as np

from ..errors import IncompatibleImagesError, MetricError

NAN_POLICIES = ("raise", "omit")


def as_channels(a: np.ndarray, name: str) -> np.ndarray:
    """``a`` as float64 with an explicit trailing channel axis."""
    arr = np.asarray(a)
    if arr.dtype.kind not in "fiub":
        raise MetricError(f"{name}: expected a numeric array, got dtype {arr.dtype}")
    if arr.size == 0:
        raise MetricError(f"{name}: the array is empty (shape {arr.shape})")
    arr = arr.astype(np.float64, copy=False)
    return arr if arr.ndim >= 3 else arr[..., None]


def check_pair(test: np.ndarray, ref: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Both images as float64 ``(..., C)``; raises :class:`IncompatibleImagesError` on a shape mismatch."""
    t, r = np.asarray(test), np.asarray(ref)
    if t.shape != r.shape:
        raise IncompatibleImagesError(f"test image has shape {t.shape}, reference {r.shape}: "
                                      "sizes and channel counts must match")
    return as_channels(t, "test"), as_channels(r, "reference")


def check_mask(mask, pixel_shape: tuple[int, ...]) -> np.ndarray | None:
    if mask is None:
        return None
    m = np.asarray(mask)
    if m.dtype != bool:
        raise MetricError(f"mask: expected a boolean array, got dtype {m.dtype}")
    if m.shape != pixel_shape:
        raise MetricError(f"mask: shape {m.shape} does not match the pixel shape {pixel_shape}")
    return m


def check_variance(variance, shape: tuple[int, ...]) -> np.ndarray | None:
    """The variance as float64 of the full (channel) shape; negative values are an error."""
    if variance is None:
        return None
    v = np.asarray(variance, dtype=np.float64)
    if v.shape == shape[:-1]:
        v = np.broadcast_to(v[..., None], shape)
    elif v.shape == shape[:-1] + (1,):
        v = np.broadcast_to(v, shape)
    elif v.shape != shape:
        raise MetricError(f"variance: shape {v.shape} matches neither the image {shape} nor its pixels "
                          f"{shape[:-1]}")
    with np.errstate(invalid="ignore"):
        neg = v < 0
    if neg.any():
        idx = tuple(int(i) for i in np.argwhere(neg)[0])
        raise MetricError(f"variance: {int(neg.sum())} negative values (first at index {idx}, "
                          f"{v[idx]:.4g}); a variance is >= 0")
    return v


def nonfinite_pixels(a: np.ndarray) -> np.ndarray:
    """Boolean pixel map: True where any channel of ``a`` (``(..., C)``) is NaN or +-inf."""
    return ~np.isfinite(a).all(axis=-1)


def describe_nonfinite(a: np.ndarray, name: str) -> str | None:
    """One line naming the NaN / inf pixels of ``a`` (``(..., C)``), or None if there are none."""
    bad = nonfinite_pixels(a)
    if not bad.any():
        return None
    nan = int(np.isnan(a).any(axis=-1).sum())
    inf = int(np.isinf(a).any(axis=-1).sum())
    first = tuple(int(i) for i in np.argwhere(bad)[0])
    return (f"{name}: {int(bad.sum())} of {bad.size} pixels are not finite "
            f"({nan} with NaN, {inf} with inf), first at pixel {first}")


def valid_pixels(t: np.ndarray, r: np.ndarray, v: np.ndarray | None, nan_policy: str) -> np.ndarray:
    """The pixels every metric may use, applying ``nan_policy`` (see the module docstring)."""
    if nan_policy not in NAN_POLICIES:
        raise MetricError(f"nan_policy: {nan_policy!r} is not allowed; allowed: {', '.join(NAN_POLICIES)}")
    bad = nonfinite_pixels(t) | nonfinite_pixels(r)
    if v is not None:
        bad |= nonfinite_pixels(v)
    if bad.any() and nan_policy == "raise":
        lines = [s for s in (describe_nonfinite(t, "test"), describe_nonfinite(r, "reference"),
                             None if v is None else describe_nonfinite(v, "variance")) if s]
        raise MetricError("; ".join(lines) + "; pass nan_policy='omit' to leave such pixels out")
    return ~bad
