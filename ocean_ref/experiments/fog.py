"""Fog: the thesis' exp2 fog toward a constant colour against a participating medium.

The reference is the physical twin in the base shading with the physical fog: a homogeneous medium
of extinction ``sigma_t = fog_density ln 2`` (so its transmittance equals ``exp2(-d rho)``) lit by the
same sky and sun (volpath). The test applies the real-time fog, ``mix(fog_colour, L, fogFactor)`` with
the fog factor the real-time renderer computed per pixel, to the un-fogged physical render, so only the
fog model differs.

The un-fogged render is made by the same integrator in the same scene with a vanishing fog
(:data:`CLEAR_DENSITY`: its transmittance is 1 to float32 precision over the whole fog sphere), not by
the ``path`` integrator of the base render: volpath draws a free-flight distance on every segment
inside the medium, so only with the medium present in both scenes does pass ``k`` of the two renders
consume the same random numbers (common random numbers; the paths part only where the real fog
scatters). The noise of the *difference*, estimated between the paired passes
(:func:`~.base.paired_variance`), then drops about five-fold against independent renders (sun
glints, a per-sample choice between reflection and transmission, are drawn alike on both sides); it
is what decides whether the fog's error is resolved: the compare's convergence loop gives both renders
more passes (:mod:`.measure`) while the headline's interval is wider than its target. Metrics count water pixels
only (the thesis fogs the water, not the skybox). The fog colour and density that would fit the
medium best come from :func:`ocean_ref.analysis.fog.fit_exp2_fog`, least squares over the water
pixels averaged in bins of distance (the fog factor depends on distance alone, and the averages are
free of most of the path tracer's noise). That fit is a real minimum of its objective (the scene's
fog is one of its candidates, so it never loses to it; a density on the edge of the widest search is
reported as "at bound"), and its colour and density carry 95 % intervals from refits with one group of
paired passes left out (:func:`ocean_ref.analysis.optimum.refit_intervals`).
"""

from __future__ import annotations

import numpy as np

from ..analysis.fog import apply_exp2_fog, fit_exp2_fog
from ..analysis.optimum import refit_intervals
from ..metrics.intervals import combine, stack_passes
from . import plots
from .base import Comparison, ExperimentResult, Figure, Passes, Renders, water_mask, with_base
from .registry import Experiment, register

FIT_BINS = 64
FIT_RANGE = 30.0  # the density is searched within [rho / 30, 30 rho] first,
FIT_LIMIT = 1e4  # widened up to [rho / 1e4, 1e4 rho] where the minimum is on an edge
# Fog density (per m) of the un-fogged side: 2^(-CLEAR_DENSITY d) = 1 - 7e-10 d/km, 1 in float32 over
# any fog sphere below 80 km, while volpath still samples the medium as in the fogged scene
CLEAR_DENSITY = 1e-12
# The surface both physical sides share: the specular term in its physical form (the rough glint,
# :mod:`.specular`'s reference) instead of the smooth base. A smooth surface mirrors the sun into
# single-sample glints that no emitter sampling reaches; where the fog scatters a path on one side
# only, those glints decided the noise of the difference (at 320x180 32 spp: 4 pixels held 99.8 % of
# its variance, relative half-width of the headline 0.78). The rough lobe is reached by next-event
# estimation through the fog on both sides, and the fog term stays the only difference.
SURFACE = {"shading__specular": "phong"}


def realtime_fog(L, colour, f, water):
    """The real-time fog ``mix(colour, L, f)`` (``f`` the shader's fogFactor, (H, W, 1)) applied to the
    water pixels of an un-fogged image ``L``; the sky stays clear, as in the thesis."""
    return np.where(water[..., None], colour * (1.0 - f) + np.asarray(L, np.float64) * f, L)


def _fit_binned(L0, Lobs, d, water, given):
    """Fit on distance-binned means: the fog factor depends on d alone, so within a narrow bin
    mean(L_obs) = c (1 - f) + f mean(L_0), and averaging removes the path tracer's per-pixel noise
    (bright glint samples would otherwise decide a per-pixel least-squares fit). Quantile bins, weights
    = pixel counts."""
    dw = d[water]
    rho = given[1]
    # a search around the scene's density: a fog too weak to see in this view otherwise drifts to
    # rho -> 0 with an unbounded colour (the product c (1 - f) is all the data determine)
    rng, lim = ((rho / FIT_RANGE, rho * FIT_RANGE), (rho / FIT_LIMIT, rho * FIT_LIMIT)) if rho > 0 else \
        ((1e-7, 10.0), (1e-9, 1e3))
    if dw.size < 2 * FIT_BINS:
        return fit_exp2_fog(L0, Lobs, d, mask=water, given=given, density_range=rng, density_limits=lim)
    edges = np.unique(np.quantile(dw, np.linspace(0.0, 1.0, FIT_BINS + 1)))
    idx = np.clip(np.searchsorted(edges, dw, side="right") - 1, 0, edges.size - 2)
    cnt = np.bincount(idx, minlength=edges.size - 1).astype(np.float64)
    keep = cnt > 0

    def means(a):
        return np.bincount(idx, weights=a, minlength=edges.size - 1)[keep] / cnt[keep]

    Lb = np.stack([means(L0[water][:, k]) for k in range(3)], -1)
    Ob = np.stack([means(Lobs[water][:, k]) for k in range(3)], -1)
    return fit_exp2_fog(Lb, Ob, means(dw), weights=cnt[keep], given=given, density_range=rng,
                        density_limits=lim)


def run(r: Renders) -> ExperimentResult:
    sh = r.scene.shading
    c, rho = np.asarray(sh.fog_colour, np.float64), float(sh.fog_density)
    clear_values = with_base(shading__fog="exp2", shading__fog_density=CLEAR_DENSITY)
    fog_values = with_base(shading__fog="exp2")
    clear = r.reference("physical", **{**clear_values, **SURFACE})
    fogged = r.reference("physical", **{**fog_values, **SURFACE})
    g = r.realtime(**fog_values)
    water = water_mask(clear, fogged, g)
    f = np.asarray(g.layers["fog"], np.float64)[..., None]  # the shader's fogFactor per pixel
    d = np.asarray(clear.layers["distance"], np.float64)

    def shortcut(L):
        return realtime_fog(L, c, f, water)

    L0 = np.asarray(clear.rgb, np.float64)
    fit = _fit_binned(L0, np.asarray(fogged.rgb, np.float64), d, water, (tuple(c), rho))

    def fitted_fog(L):
        return np.where(water[..., None], apply_exp2_fog(L, d, fit.colour, fit.density), L)

    def pair(op):  # the test from each un-fogged pass, paired with the fogged pass of the same seed
        return Passes(tuple(np.asarray(op(m), np.float32) for m in clear.pass_means), tuple(fogged.pass_means),
                      tuple(fogged.pass_counts))

    test, fitted = shortcut(L0), fitted_fog(L0)
    comps = [
        Comparison(f"exp2 fog (colour ({', '.join(f'{x:.3g}' for x in c)}), density {rho:g}) vs medium",
                   test, fogged.rgb, None, water, passes=pair(shortcut)),
        Comparison(f"best-fit exp2 fog (density {fit.density:.3g}) vs medium", fitted, fogged.rgb,
                   None, water, passes=pair(fitted_fog)),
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
    spp = int(sum(fogged.pass_counts))

    # the fit reads the water pixels only: the passes stacked there once, the refits recombine them
    S0, S1, everywhere = (stack_passes(clear.pass_means, water), stack_passes(fogged.pass_means, water),
                          np.ones(int(water.sum()), bool))

    def refit(keep):  # colour and density from the paired passes ``keep`` of both renders
        f_ = _fit_binned(combine(S0, clear.pass_counts, keep), combine(S1, fogged.pass_counts, keep),
                         d[water], everywhere, (tuple(c), rho))
        return (*f_.colour, f_.density)

    iv = refit_intervals(refit, len(clear.pass_counts), spp=spp)
    numbers = {"fog_colour": c.tolist(), "fog_density": rho, "fit": fit.to_dict(), "spp": spp,
               "fit_colour_interval": [i.to_dict() for i in iv[:3]], "fit_density_interval": iv[3].to_dict(),
               "fit_objective": "sum over distance bins of pixel count x (binned exp2 model - binned medium)^2",
               "fit_beats_scene_fog": bool(fit.rms <= fit.rms_given),
               "sigma_t_per_m": rho * float(np.log(2.0)),
               "max_water_distance_m": float(dw.max()) if dw.size else None}
    bound = {"lower": "at the lower bound", "upper": "at the upper bound"}.get(fit.at_bound, "")
    notes = [f"Best fit: colour ({', '.join(i.text() for i in iv[:3])}), density {iv[3].text()} per m"
             + (f" ({bound} {fit.density:.3g} of the widest search [{fit.searched[0]:.3g}, "
                f"{fit.searched[1]:.3g}]: not determined)" if bound else "")
             + f"; RMS of the distance-binned means {fit.rms:.4g} against {fit.rms_given:.4g} for the scene's "
             "fog (the fit's objective; the scene's fog is one of its candidates), 95 % intervals from refits "
             "with pass groups left out.",
             "Water pixels only: the real-time fog leaves the skybox clear.",
             f"Both sides rendered with {spp} spp in {len(clear.pass_counts)} paired passes (common "
             f"random numbers: the un-fogged side is the same volpath scene with a vanishing fog, density "
             f"{CLEAR_DENSITY:g}/m); the noise is that of the difference test - reference, estimated "
             "between the paired passes."]
    numbers["fit_density_at_search_bound"] = fit.at_bound
    if not fit.identifiable or fit.at_bound:
        notes.append("The fog is too weak in this view (fog factor near 1) for its colour and density to be "
                     "determined separately: only the product c (1 - f) is measured."
                     if fit.at_bound == "lower" or not fit.identifiable else
                     "The fog is saturated in this view (fog factor near 0 over the water): the density is "
                     "only bounded from below.")
    return ExperimentResult(
        name="fog", isolates="fog: exp2 toward a constant colour vs a participating medium",
        test_label="physical twin without fog (volpath, vanishing fog medium; rough glint) "
                   "+ the real-time exp2 fog",
        reference_label="physical twin, homogeneous fog medium lit by sky and sun (volpath; rough glint)",
        comparisons=comps, numbers=numbers, notes=notes, figures=figures,
        layers={"fog_factor": f[..., 0].astype(np.float32)}, distance=d)


EXPERIMENT = register(Experiment("fog", switches="shading.fog", run=run, shared=SURFACE))
