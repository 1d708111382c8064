"""HDR-FLIP error maps (flip-evaluator), with the exposure range passed in and returned.

HDR-FLIP [1]_ tone-maps both images at several exposures between ``start`` and ``stop`` (in stops) and
takes the per-pixel maximum of LDR-FLIP over them. When the range is not given, FLIP derives it from
the reference; for a sequence or a set of experiments that must be comparable, fix it (the range
used is always returned, FLIP style). Inputs are linear Rec.709 radiance; HDR-FLIP needs values
>= 0, so negatives are clamped to 0 and non-finite values set to 0 (such pixels are left out of the
means anyway, see :mod:`ocean_ref.metrics.inputs`, but FLIP's spatial filters see their neighbours).

References
----------
.. [1] Andersson, P., Nilsson, J., Shirley, P., Akenine-Moeller, T. (2021). Visualizing Errors in
   Rendered High Dynamic Range Images. Eurographics Short Papers.
.. [2] Andersson, P., Nilsson, J., Akenine-Moeller, T., Oskarsson, M., Astrom, K., Fairchild, M. D.
   (2020). FLIP: A Difference Evaluator for Alternating Images. Proc. ACM Comput. Graph. Interact.
   Tech. 3(2) (HPG).
"""

from __future__ import annotations

import numpy as np

from ..errors import MetricError

FLIP_PPD = 67.0  # FLIP's default: a 0.7 m viewing distance to a 0.7 m wide 3840-pixel monitor
FLIP_TONEMAPPER = "ACES"
# FLIP's automatic range [1]_ (Sec. 3): c_start = log2(x_max / L_max), c_stop = log2(x_max / L_median)
# of the reference luminance L, x_max the ACES input that maps to 0.85 (2^1.0833 as flip-evaluator
# computes it). FLIP floors L_median at 2^-23 and aborts the process (exit 255, its message on stdout)
# when c_start > c_stop, i.e. for L_max below that floor: such a range is computed here instead, with
# L floored at FLIP_LUMINANCE_FLOOR, and a range wider than FLIP_MAX_STOPS (one exposure per stop, so
# the time grows with it) is cut to its FLIP_MAX_STOPS brightest stops.
FLIP_XMAX_LOG2 = 1.0832972526550293
FLIP_LUMINANCE_FLOOR = 2.0 ** -20  # 8x FLIP's own floor: the guard acts before FLIP's edge
FLIP_MAX_STOPS = 32.0
FLIP_EXPOSURE_LIMIT = 128.0  # |start|, |stop| of a range given by hand (stops)
REC709_Y = (0.2126, 0.7152, 0.0722)
# FLIP's filters ([2]_, Sec. 3, as flip-evaluator implements them): the spatial (CSF) filter's radius is ceil(3 sqrt(b_max /
# (2 pi^2)) ppd) pixels with b_max the largest scale parameter of its Gaussians (0.04 deg^2), the
# feature (edge, point) filter's ceil(3 sigma), sigma = 0.5 g_w ppd, g_w = 0.082 deg; both clamp to the
# edge. A pixel's HDR-FLIP therefore depends on the pixels within the larger radius (10 at 67 ppd), and
# a crop that holds them gives the same value (tests/test_metrics.py checks it bit for bit).
FLIP_CSF_B_MAX = 0.04
FLIP_FEATURE_GW = 0.082


def automatic_exposure(ref: np.ndarray) -> tuple[tuple[float, float] | None, str | None]:
    """FLIP's automatic exposure range of ``ref`` where FLIP can compute it safely, else a guarded one.

    Returns ``(None, None)`` when FLIP's own automatic range is safe (FLIP then computes it, unchanged),
    or ``((start, stop), note)`` with the range to pass and a note saying why.
    """
    Y = np.tensordot(np.asarray(ref, np.float64)[..., :3], np.asarray(REC709_Y), axes=1)
    y_max, y_med = float(Y.max()), float(np.median(Y))
    if y_max >= FLIP_LUMINANCE_FLOOR and np.log2(y_max / max(y_med, 2.0 ** -23)) <= FLIP_MAX_STOPS:
        return None, None
    start = FLIP_XMAX_LOG2 - np.log2(max(y_max, FLIP_LUMINANCE_FLOOR))
    stop = FLIP_XMAX_LOG2 - np.log2(max(y_med, FLIP_LUMINANCE_FLOOR))
    stop = min(stop, start + FLIP_MAX_STOPS)
    if y_max < FLIP_LUMINANCE_FLOOR:
        why = (f"the reference has no positive luminance (max {y_max:.3g} < {FLIP_LUMINANCE_FLOOR:.3g}), "
               "where FLIP's automatic exposure is undefined")
    else:
        why = (f"the reference's luminance spans {np.log2(y_max / max(y_med, 2.0 ** -23)):.0f} stops "
               f"from median to max, more than {FLIP_MAX_STOPS:g}")
    return (float(start), float(stop)), (f"HDR-FLIP exposure {start:.3f} .. {stop:.3f} stops chosen by "
                                         f"ocean-ref: {why}")


def support_radius(ppd: float = FLIP_PPD) -> int:
    """Pixels around a pixel that its HDR-FLIP value depends on (the larger of FLIP's two filter radii,
    computed as FLIP computes them, in float32)."""
    f = np.float32
    spatial = int(np.ceil(f(3.0) * np.sqrt(f(FLIP_CSF_B_MAX) / (f(2.0) * f(np.pi) ** 2)) * f(ppd)))
    feature = int(np.ceil(f(3.0) * (f(0.5) * f(FLIP_FEATURE_GW) * f(ppd))))
    return max(spatial, feature)


def region_window(region: np.ndarray, ppd: float = FLIP_PPD) -> tuple[slice, slice] | None:
    """The rows and columns of the bounding box of ``region`` (H, W bool) grown by
    :func:`support_radius` (clipped to the image): where FLIP must run for the values at ``region``
    to be those of the whole image. None for an empty region."""
    rows, cols = np.flatnonzero(region.any(axis=1)), np.flatnonzero(region.any(axis=0))
    if rows.size == 0:
        return None
    r = support_radius(ppd)
    H, W = region.shape
    return (slice(max(rows[0] - r, 0), min(rows[-1] + r + 1, H)),
            slice(max(cols[0] - r, 0), min(cols[-1] + r + 1, W)))


def exposure_range(ref: np.ndarray, ppd: float = FLIP_PPD) -> dict:
    """FLIP's automatic exposure range of ``ref`` without its full cost: the parameters FLIP returns
    (``start_exposure``, ``stop_exposure``, ``num_exposures``, ... as :func:`hdr_flip_map` does) for
    the range it derives from the reference, which do not depend on the test image or on the number
    of exposures evaluated, so one exposure step is run (about 1/9 of a call at 9 exposures). Guarded
    like :func:`hdr_flip_map` (``note`` where :func:`automatic_exposure` chose the range)."""
    r = _prepare(ref)
    if r.ndim != 3:
        raise MetricError(f"HDR-FLIP's exposure range needs one image (H, W, 3), got shape {r.shape}")
    exposure, note = automatic_exposure(r)
    if exposure is None:  # FLIP's own range: one exposure step of it
        import flip_evaluator

        _, _, used = flip_evaluator.evaluate(r, r, "HDR", applyMagma=False,
                                             parameters={"ppd": float(ppd), "tonemapper": FLIP_TONEMAPPER,
                                                         "numExposures": 1})
        exposure = (float(used["startExposure"]), float(used["stopExposure"]))
    _, params = hdr_flip_map(r[:1, :1], r[:1, :1], exposure, ppd)  # FLIP's step count for the range
    if note:
        params["note"] = note
    return params


def check_exposure_range(exposure, what: str = "HDR-FLIP exposure range") -> None:
    """A hand-given range: finite, start <= stop, within +-FLIP_EXPOSURE_LIMIT and FLIP_MAX_STOPS wide."""
    if exposure is None:
        return
    lo, hi = exposure
    if not (np.isfinite([lo, hi]).all() and lo <= hi):
        raise MetricError(f"{what} {lo!r},{hi!r}: need finite start <= stop (stops)")
    if max(abs(lo), abs(hi)) > FLIP_EXPOSURE_LIMIT or hi - lo > FLIP_MAX_STOPS:
        raise MetricError(f"{what} {lo:g},{hi:g}: allowed start, stop in [-{FLIP_EXPOSURE_LIMIT:g}, "
                          f"{FLIP_EXPOSURE_LIMIT:g}] stops, at most {FLIP_MAX_STOPS:g} stops apart")


def _prepare(a: np.ndarray) -> np.ndarray:
    a = np.asarray(a, dtype=np.float32)
    if a.shape[-1] == 1:
        a = np.repeat(a, 3, axis=-1)
    if a.shape[-1] != 3:
        raise MetricError(f"HDR-FLIP needs 3 colour channels (or 1), got shape {a.shape}")
    return np.ascontiguousarray(np.maximum(np.nan_to_num(a, nan=0.0, posinf=0.0, neginf=0.0), 0.0))


def hdr_flip_map(test: np.ndarray, ref: np.ndarray, exposure: tuple[float, float] | None = None,
                 ppd: float = FLIP_PPD, num_exposures: int | None = None,
                 region: np.ndarray | None = None) -> tuple[np.ndarray, dict]:
    """Per-pixel HDR-FLIP of ``test`` against ``ref`` and the parameters FLIP used.

    Parameters
    ----------
    test, ref : array_like, shape (H, W, 3) or (N, H, W, 3)
        Linear Rec.709 radiance (a stack is evaluated image by image with one exposure range).
    exposure : (float, float), optional
        ``(startExposure, stopExposure)`` in stops. None: FLIP's automatic range from the reference
        (of the first image of a stack, then kept for the rest).
    ppd : float
        Pixels per degree of visual angle.
    num_exposures : int, optional
        Exposure steps; None lets FLIP choose from the range.
    region : array_like of bool, shape (H, W), optional
        The pixels whose values are needed (one image, with ``exposure`` given): FLIP runs on the
        :func:`region_window` around them only, which gives their values exactly (FLIP's cost is
        proportional to the pixels); the map is NaN outside the window.

    Returns
    -------
    flip : ndarray, shape (H, W) or (N, H, W), float64 in [0, 1]
    params : dict
        ``start_exposure``, ``stop_exposure``, ``num_exposures``, ``ppd``, ``tonemapper``; and
        ``note`` where :func:`automatic_exposure` chose the range instead of FLIP.
    """
    import flip_evaluator

    t, r = _prepare(test), _prepare(ref)
    if t.shape != r.shape or t.ndim not in (3, 4):
        raise MetricError(f"HDR-FLIP needs two images (H, W, 3) or stacks (N, H, W, 3) of one shape, "
                          f"got {t.shape} and {r.shape}")
    check_exposure_range(exposure)
    if region is not None:
        region = np.asarray(region, bool)
        if t.ndim != 3 or region.shape != t.shape[:2] or exposure is None:
            raise MetricError(f"HDR-FLIP on a region needs one image, a mask of its shape {t.shape[:2]} "
                              f"and a fixed exposure range (got mask {region.shape}, exposure {exposure})")
        win = region_window(region, ppd)
        if win is not None and (win[0].stop - win[0].start) * (win[1].stop - win[1].start) < region.size:
            m, params = hdr_flip_map(t[win], r[win], exposure, ppd, num_exposures)
            flip = np.full(region.shape, np.nan)
            flip[win] = m
            return flip, params
    stack_t, stack_r = (t[None], r[None]) if t.ndim == 3 else (t, r)
    note = None
    if exposure is None:  # FLIP's own range where it is safe (bit-identical), else the guarded one
        exposure, note = automatic_exposure(stack_r[0])
    out, used = [], None
    for ti, ri in zip(stack_t, stack_r, strict=True):
        params: dict = {"ppd": float(ppd), "tonemapper": FLIP_TONEMAPPER}
        if used is not None:
            params.update(startExposure=used["startExposure"], stopExposure=used["stopExposure"],
                          numExposures=used["numExposures"])
        elif exposure is not None:
            params.update(startExposure=float(exposure[0]), stopExposure=float(exposure[1]))
            if num_exposures is not None:
                params["numExposures"] = int(num_exposures)
        m, _, used = flip_evaluator.evaluate(ri, ti, "HDR", applyMagma=False, parameters=params)
        out.append(np.asarray(m, dtype=np.float64).reshape(ti.shape[:2]))
    flip = out[0] if t.ndim == 3 else np.stack(out)
    params = {"start_exposure": float(used["startExposure"]), "stop_exposure": float(used["stopExposure"]),
              "num_exposures": int(used["numExposures"]), "ppd": float(used["ppd"]),
              "tonemapper": str(used["tonemapper"])}
    if note:
        params["note"] = note
    return flip, params
