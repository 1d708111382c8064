"""Deep water: the thesis' constant deep colour against light transmitted through a physical water body.

Both sides are the physical (path-traced) twin in the base shading; only the deep-water term
differs: ``reference.deep_model = "emitter"`` puts an emitter of radiance ``C eta^2`` under the
surface, which reproduces the real-time constant colour ``C`` exactly in the transmitted part, and
``"medium"`` fills the body with a homogeneous medium of the scene's absorption and scattering
coefficients, lit by the same sky and sun. A second comparison shows the real-time image itself
against the medium (it adds everything else the path tracer does, e.g. inter-reflections).

The constant colour that would fit the medium best is the inverse-variance weighted least-squares
mean of :func:`ocean_ref.analysis.deep.fit_constant_colour` (``L_emitter(C) = A + (1-F) C``, ``1 - F``
from the matched reference's exact Fresnel), never worse than the scene's colour on that objective
(both reported), each channel with its 95 % interval from refits with one group of paired passes
left out (:func:`ocean_ref.analysis.optimum.refit_intervals`).
"""

from __future__ import annotations

import numpy as np

from ..analysis.deep import fit_constant_colour, variance_weights
from ..analysis.optimum import refit_intervals
from ..metrics.intervals import combine, stack_passes
from .base import BASE, Comparison, ExperimentResult, Renders, against, paired, water_mask, with_base
from .registry import Experiment, register


def run(r: Renders) -> ExperimentResult:
    # through clear water by volpath like the medium render: the paths part only under the surface
    emit = r.reference("physical", clear_water=True, **with_base(reference__deep_model="emitter"))
    med = r.reference("physical", **with_base(reference__deep_model="medium"))
    matched = r.reference("matched", **BASE)
    g = r.realtime(**BASE)
    water = water_mask(emit, med, matched)
    comps = [
        Comparison("constant deep colour (emitter) vs water medium", emit.rgb, med.rgb, None, water,
                   passes=paired(emit, med)),
        Comparison("real-time (constant colour) vs physical water medium", g.rgb, med.rgb, None, water,
                   passes=against(med)),
    ]
    C = np.asarray(r.scene.water.deep_colour, np.float64)
    T = 1.0 - np.asarray(matched.layers["fresnel"], np.float64)[water]  # transmitted fraction 1 - F
    w = variance_weights(np.asarray(comps[0].variance, np.float64)[water])

    stacks = [(stack_passes(x.pass_means, water), x.pass_counts) for x in (emit, med)]  # water pixels only

    def fit(keep):  # the fit from the paired passes ``keep`` of both renders (weights held fixed)
        e, m = (combine(S, n, keep) for S, n in stacks)
        return fit_constant_colour(C, T, e, m, w)

    best = fit(None)
    iv = refit_intervals(lambda keep: fit(keep).colour, len(emit.pass_counts), spp=sum(emit.pass_counts))
    numbers = {
        "deep_colour": C.tolist(),
        "best_constant_colour": list(best.colour),
        "best_constant_colour_interval": [i.to_dict() for i in iv],
        "fit": best.to_dict(),
        "fit_objective": "sum w (L_emitter(C) - L_medium)^2 per channel over water pixels, w = 1 / variance "
                         "of the paired difference (floored at its median)",
        "absorption_per_m": list(r.scene.water.absorption),
        "scattering_per_m": list(r.scene.water.scattering),
        "mean_water_radiance_emitter": np.mean(np.asarray(emit.rgb)[water], axis=0).tolist(),
        "mean_water_radiance_medium": np.mean(np.asarray(med.rgb)[water], axis=0).tolist(),
    }
    clipped = [k for k, b in zip("RGB", best.at_bound, strict=True) if b]
    notes = [f"The constant colour closest to the medium for this view is ({', '.join(i.text() for i in iv)}) "
             f"against the scene's ({', '.join(f'{x:.3f}' for x in C)}): inverse-variance weighted least "
             f"squares over the water pixels (weighted RMS {best.rms:.4g} against {best.rms_given:.4g} for the "
             "scene's colour), 95 % intervals from refits with pass groups left out."
             + (f" Channel(s) {', '.join(clipped)} at bound 0 (the unconstrained minimum is negative)."
                if clipped else "")]
    return ExperimentResult(
        name="deep", isolates="deep-water term: constant colour vs light transmitted through a water body",
        test_label="physical twin, constant deep colour (emitter C eta^2 under the surface)",
        reference_label="physical twin, homogeneous water medium (absorption + scattering)",
        comparisons=comps, numbers=numbers, notes=notes,
        layers={"reference_variance": np.asarray(med.variance, np.float32)},
        distance=np.asarray(matched.layers["distance"]))


EXPERIMENT = register(Experiment("deep", switches="reference.deep_model", run=run))
