"""Fog: the thesis' exp2 fog toward a constant colour against a participating medium.

Both sides start from the same physical (path-traced) render in the base shading. The reference
adds the physical fog: a homogeneous medium of extinction ``sigma_t = fog_density ln 2`` (so its
transmittance equals ``exp2(-d rho)``) lit by the same sky and sun (volpath). The test applies the
real-time fog to the un-fogged physical render, ``mix(fog_colour, L, fogFactor)`` with the fog factor
the real-time renderer computed per pixel, so only the fog model differs. Metrics count water pixels
only (the thesis fogs the water, not the skybox). The fog colour and density that would fit the
medium best come from :func:`ocean_ref.analysis.fog.fit_exp2_fog` (least squares over water pixels,
weighted by the inverse noise variance).
"""

from __future__ import annotations

import numpy as np

from ..analysis.fog import apply_exp2_fog, fit_exp2_fog
from . import plots
from .base import BASE, Comparison, ExperimentResult, Figure, Renders, water_mask, with_base


def run(r: Renders) -> ExperimentResult:
    sh = r.scene.shading
    c, rho = np.asarray(sh.fog_colour, np.float64), float(sh.fog_density)
    clear = r.reference("physical", **BASE)
    fogged = r.reference("physical", **with_base(shading__fog="exp2"))
    g = r.realtime(**with_base(shading__fog="exp2"))
    water = water_mask(clear, fogged, g)
    f = np.asarray(g.layers["fog"], np.float64)[..., None]  # the shader's fogFactor per pixel
    L0 = np.asarray(clear.rgb, np.float64)
    test = np.where(water[..., None], c * (1.0 - f) + L0 * f, L0)
    var = np.asarray(clear.variance, np.float64) * f * f + np.asarray(fogged.variance, np.float64)
    d = np.asarray(clear.layers["distance"], np.float64)

    wts = 1.0 / (np.mean(np.asarray(clear.variance) + np.asarray(fogged.variance), -1) + 1e-8)
    fit = fit_exp2_fog(L0, fogged.rgb, d, mask=water, weights=wts, given=(tuple(c), rho))
    fitted = np.where(water[..., None], apply_exp2_fog(L0, d, fit.colour, fit.density), L0)
    comps = [
        Comparison(f"exp2 fog (colour {tuple(round(x, 3) for x in c)}, density {rho:g}) vs medium",
                   test, fogged.rgb, var, water),
        Comparison(f"best-fit exp2 fog (density {fit.density:.3g}) vs medium", fitted, fogged.rgb,
                   np.asarray(fogged.variance, np.float64), water),
    ]
    dw = d[water]
    if dw.size:
        edges = np.geomspace(max(dw.min(), 1e-3), dw.max() * 1.0001, 13)
        err = np.mean(np.abs(test - fogged.rgb), -1)[water]
        err_fit = np.mean(np.abs(fitted - fogged.rgb), -1)[water]
        png = plots.error_vs("distance from the eye (m)",
                             {"exp2 fog (scene)": plots.binned(dw, err, edges),
                              "exp2 fog (best fit)": plots.binned(dw, err_fit, edges)},
                             "MAE of the fog term")
        figures = [Figure("fog_error_vs_distance", png, "Error of the fog term against distance")]
    else:
        figures = []
    numbers = {"fog_colour": c.tolist(), "fog_density": rho, "fit": fit.to_dict(),
               "sigma_t_per_m": rho * float(np.log(2.0)),
               "max_water_distance_m": float(dw.max()) if dw.size else None}
    notes = [f"Best fit: colour ({', '.join(f'{x:.3f}' for x in fit.colour)}), density {fit.density:.3g} "
             f"per m (RMS {fit.rms:.4f}; the scene's fog: RMS {fit.rms_given:.4f}).",
             "Water pixels only: the real-time fog leaves the skybox clear."]
    if not fit.identifiable:
        notes.append("The view is too short for the fog to be seen: the fitted colour is not determined.")
    return ExperimentResult(
        name="fog", isolates="fog: exp2 toward a constant colour vs a participating medium",
        test_label="physical twin without fog + the real-time exp2 fog",
        reference_label="physical twin, homogeneous fog medium lit by sky and sun (volpath)",
        comparisons=comps, numbers=numbers, notes=notes, figures=figures,
        layers={"fog_factor": f[..., 0].astype(np.float32)}, distance=d)
