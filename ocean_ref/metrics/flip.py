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
"""

from __future__ import annotations

import numpy as np

from ..errors import MetricError

FLIP_PPD = 67.0  # FLIP's default: a 0.7 m viewing distance to a 0.7 m wide 3840-pixel monitor
FLIP_TONEMAPPER = "ACES"


def _prepare(a: np.ndarray) -> np.ndarray:
    a = np.asarray(a, dtype=np.float32)
    if a.shape[-1] == 1:
        a = np.repeat(a, 3, axis=-1)
    if a.shape[-1] != 3:
        raise MetricError(f"HDR-FLIP needs 3 colour channels (or 1), got shape {a.shape}")
    return np.ascontiguousarray(np.maximum(np.nan_to_num(a, nan=0.0, posinf=0.0, neginf=0.0), 0.0))


def hdr_flip_map(test: np.ndarray, ref: np.ndarray, exposure: tuple[float, float] | None = None,
                 ppd: float = FLIP_PPD, num_exposures: int | None = None) -> tuple[np.ndarray, dict]:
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

    Returns
    -------
    flip : ndarray, shape (H, W) or (N, H, W), float64 in [0, 1]
    params : dict
        ``start_exposure``, ``stop_exposure``, ``num_exposures``, ``ppd``, ``tonemapper``.
    """
    import flip_evaluator

    t, r = _prepare(test), _prepare(ref)
    if t.shape != r.shape or t.ndim not in (3, 4):
        raise MetricError(f"HDR-FLIP needs two images (H, W, 3) or stacks (N, H, W, 3) of one shape, "
                          f"got {t.shape} and {r.shape}")
    if exposure is not None and not (np.isfinite(exposure).all() and exposure[0] <= exposure[1]):
        raise MetricError(f"HDR-FLIP exposure range {exposure!r}: need finite start <= stop (stops)")
    stack_t, stack_r = (t[None], r[None]) if t.ndim == 3 else (t, r)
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
    return flip, {"start_exposure": float(used["startExposure"]),
                  "stop_exposure": float(used["stopExposure"]), "num_exposures": int(used["numExposures"]),
                  "ppd": float(used["ppd"]),
                  "tonemapper": str(used["tonemapper"])}
