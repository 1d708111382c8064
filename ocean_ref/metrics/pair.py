"""Per-pixel error maps of one test/reference pair, computed once, and the scalar metrics as reductions.

Every scalar metric of :mod:`ocean_ref.metrics` is a reduction of one per-pixel map over the selected
pixels (``mask`` and finite, see :mod:`ocean_ref.metrics.inputs`), so a table over bands of distance or
angle costs one evaluation of CIEDE2000 and FLIP, not one per band. With d = test - ref per channel:

=========================  =====================================================================
``mae``                    mean |d| over pixels and channels
``rmse``                   sqrt(mean d^2) over pixels and channels
``max_abs_error``          max |d| over pixels and channels
``relative_mse``           mean d^2 / (ref^2 + eps), eps = 1e-2, over pixels and channels [1]_
``psnr``                   10 log10(peak^2 / mean d^2) in dB, peak = 1 unless given (idiff uses
                           max(1, max of both images)); +inf for identical images
``ciede2000_mean/p95/max`` mean / 95th percentile (linear interpolation) / max of the per-pixel
                           CIEDE2000 (:mod:`.colour_difference`)
``hdr_flip``               mean of the per-pixel HDR-FLIP (:mod:`.flip`)
``outside_noise_fraction`` fraction of pixels where some channel has |d| > k sqrt(variance), k = 3
                           (pure Gaussian noise of independent channels: 1 - 0.9973^3 = 0.8 %)
``nonfinite_pixels``       pixels with NaN or inf in either image (counted over the mask only)
=========================  =====================================================================

Maps for ``error.exr``: ``absolute`` |d|, ``relative`` |d| / sqrt(ref^2 + eps) (so the mean of its
square is ``relative_mse``), ``ciede2000``, ``flip``, and ``zscore`` d / sqrt(variance) (clipped to
+-``ZSCORE_CLIP``; a pixel of zero variance that differs gets the clip value).

References
----------
.. [1] Rousselle, F., Knaus, C., Zwicker, M. (2011). Adaptive sampling and reconstruction using greedy
   error minimization. ACM TOG 30(6) (relative MSE with eps = 0.01; also tev's and Mitsuba's relMSE).
"""

from __future__ import annotations

import numpy as np

from ..errors import MetricError
from . import inputs
from .colour_difference import ciede2000_map
from .flip import FLIP_PPD, hdr_flip_map

RELMSE_EPSILON = 1e-2
NOISE_K = 3.0
PSNR_PEAK = 1.0
ZSCORE_CLIP = 1e3
CIEDE2000_PERCENTILE = 95.0


class PairErrors:
    """Error maps of ``test`` against ``ref`` (lazily computed, cached) and reductions over masks.

    Parameters
    ----------
    test, ref : array_like
        Images of one shape (see :mod:`ocean_ref.metrics.inputs` for the conventions).
    variance : array_like, optional
        Variance of the reference pixel estimate (needed by ``outside_noise_fraction`` and ``zscore``).
    nan_policy : {"raise", "omit"}
    flip_exposure : (float, float), optional
        Fixed HDR-FLIP exposure range; the range used is in :attr:`flip_parameters` afterwards.
    flip_ppd : float
    flip_region : array_like of bool, optional
        The pixels the ``hdr_flip`` reductions will select (with a fixed ``flip_exposure``): FLIP runs
        on the window around them only (:func:`~.flip.region_window`), which gives their values
        exactly; the ``flip`` map is NaN outside it, and a reduction that selects such a pixel raises.
    """

    def __init__(self, test, ref, variance=None, *, nan_policy: str = "raise",
                 flip_exposure: tuple[float, float] | None = None, flip_ppd: float = FLIP_PPD,
                 flip_region=None):
        self.test, self.ref = inputs.check_pair(test, ref)
        self.variance = inputs.check_variance(variance, self.test.shape)
        self.valid = inputs.valid_pixels(self.test, self.ref, self.variance, nan_policy)
        self.flip_exposure, self.flip_ppd = flip_exposure, flip_ppd
        self.flip_region = None if flip_region is None else inputs.check_mask(flip_region, self.pixel_shape)
        self.flip_parameters: dict | None = None
        self._cache: dict[str, np.ndarray] = {}

    @property
    def pixel_shape(self) -> tuple[int, ...]:
        return self.test.shape[:-1]

    @property
    def channels(self) -> int:
        return self.test.shape[-1]

    # --- per-pixel maps -------------------------------------------------------------------------------
    def _get(self, key, fn):
        if key not in self._cache:
            with np.errstate(invalid="ignore", over="ignore"):
                self._cache[key] = fn()
        return self._cache[key]

    @property
    def diff(self) -> np.ndarray:
        """d = test - ref, (..., C); zero at non-finite pixels (which every reduction leaves out)."""
        return self._get("diff", lambda: np.where(self.valid[..., None], self.test - self.ref, 0.0))

    @property
    def absolute(self) -> np.ndarray:
        return self._get("absolute", lambda: np.abs(self.diff))

    @property
    def relative_squared(self) -> np.ndarray:
        """d^2 / (ref^2 + eps) per channel (Rousselle et al. 2011)."""
        r = np.where(self.valid[..., None], self.ref, 0.0)
        return self._get("relsq", lambda: self.diff**2 / (r**2 + RELMSE_EPSILON))

    @property
    def relative(self) -> np.ndarray:
        return self._get("relative", lambda: np.sqrt(self.relative_squared))

    @property
    def ciede2000(self) -> np.ndarray:
        def fn():
            t = np.where(self.valid[..., None], self.test, 0.0)
            r = np.where(self.valid[..., None], self.ref, 0.0)
            return ciede2000_map(t, r)

        return self._get("ciede2000", fn)

    @property
    def flip(self) -> np.ndarray:
        def fn():
            if len(self.pixel_shape) not in (2, 3):
                raise MetricError(f"HDR-FLIP needs images (H, W, 3) or stacks (N, H, W, 3), "
                                  f"got shape {self.test.shape}")
            region = self.flip_region if self.flip_exposure is not None else None
            m, self.flip_parameters = hdr_flip_map(self.test, self.ref, self.flip_exposure, self.flip_ppd,
                                                   region=region)
            return m

        return self._get("flip", fn)

    def _need_variance(self, what: str) -> np.ndarray:
        if self.variance is None:
            raise MetricError(f"{what} needs the variance of the reference (none was given)")
        return self.variance

    @property
    def outside_noise(self) -> np.ndarray:
        """Pixel map: some channel with |d| > k sqrt(variance), k = NOISE_K."""
        v = self._need_variance("outside_noise_fraction")
        return self._get("outside", lambda: (self.absolute > NOISE_K * np.sqrt(v)).any(axis=-1)
                         & self.valid)

    @property
    def zscore(self) -> np.ndarray:
        """d / sqrt(variance) per channel, clipped to +-ZSCORE_CLIP (zero variance and d != 0 -> clip)."""
        v = self._need_variance("the z-score map")

        def fn():
            s = np.sqrt(np.where(self.valid[..., None], v, 0.0))
            z = np.where(s > 0, self.diff / np.where(s > 0, s, 1.0), np.sign(self.diff) * ZSCORE_CLIP)
            return np.clip(z, -ZSCORE_CLIP, ZSCORE_CLIP)

        return self._get("zscore", fn)

    def maps(self, names=("absolute", "relative", "ciede2000", "flip", "zscore")) -> dict[str, np.ndarray]:
        """float32 maps for ``error.exr`` (``zscore`` only when a variance was given)."""
        out = {}
        for n in names:
            if n == "zscore" and self.variance is None:
                continue
            if n in ("ciede2000", "flip") and self.channels != 3:
                continue
            out[n] = np.asarray(getattr(self, n), dtype=np.float32)
        return out

    # --- reductions -----------------------------------------------------------------------------------
    def selection(self, mask=None) -> np.ndarray:
        """Pixels a reduction uses: ``mask`` (pixel shape, bool) and finite."""
        m = inputs.check_mask(mask, self.pixel_shape)
        return self.valid if m is None else (self.valid & m)

    def metric(self, name: str, mask=None, *, peak: float | None = None, empty: str = "raise"):
        """The scalar metric ``name`` over ``mask`` (see the module table). ``empty``: "raise" or "none"."""
        if name == "nonfinite_pixels":
            m = inputs.check_mask(mask, self.pixel_shape)
            bad = ~self.valid
            return int((bad if m is None else bad & m).sum())
        if name not in REDUCTIONS:
            raise MetricError(f"unknown metric {name!r}; allowed: {', '.join(METRIC_NAMES)}")
        sel = self.selection(mask)
        if not sel.any():
            if empty == "none":
                return None
            raise MetricError(f"metric {name}: the mask selects no finite pixels")
        return REDUCTIONS[name](self, sel, peak)


def _mean_channels(a: np.ndarray, sel: np.ndarray) -> float:
    return float(np.mean(a[sel]))


def _flip_mean(p: PairErrors, sel) -> float:
    v = p.flip[sel]
    if np.isnan(v).any():  # the map was computed around ``flip_region`` only
        raise MetricError("hdr_flip: the mask selects pixels outside the region HDR-FLIP was computed for "
                          "(flip_region)")
    return float(np.mean(v))


def _psnr(p: PairErrors, sel, peak) -> float:
    mse = _mean_channels(p.diff**2, sel)
    pk = PSNR_PEAK if peak is None else float(peak)
    if not (np.isfinite(pk) and pk > 0):
        raise MetricError(f"psnr: the peak must be a positive number, got {peak!r}")
    return float("inf") if mse == 0.0 else float(10.0 * np.log10(pk * pk / mse))


REDUCTIONS = {
    "mae": lambda p, sel, _: _mean_channels(p.absolute, sel),
    "rmse": lambda p, sel, _: float(np.sqrt(_mean_channels(p.diff**2, sel))),
    "max_abs_error": lambda p, sel, _: float(np.max(p.absolute[sel])),
    "relative_mse": lambda p, sel, _: _mean_channels(p.relative_squared, sel),
    "psnr": _psnr,
    "ciede2000_mean": lambda p, sel, _: float(np.mean(p.ciede2000[sel])),
    "ciede2000_p95": lambda p, sel, _: float(np.percentile(p.ciede2000[sel], CIEDE2000_PERCENTILE)),
    "ciede2000_max": lambda p, sel, _: float(np.max(p.ciede2000[sel])),
    "hdr_flip": lambda p, sel, _: _flip_mean(p, sel),
    "outside_noise_fraction": lambda p, sel, _: float(np.mean(p.outside_noise[sel])),
}
METRIC_NAMES = (*REDUCTIONS, "nonfinite_pixels")
