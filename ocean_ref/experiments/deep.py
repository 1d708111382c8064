"""Deep water: the thesis' constant deep colour against light transmitted through a physical water body.

Both sides are the physical (path-traced) twin in the base shading; only the deep-water term
differs: ``reference.deep_model = "emitter"`` puts an emitter of radiance ``C eta^2`` under the
surface, which reproduces the real-time constant colour ``C`` exactly in the transmitted part, and
``"medium"`` fills the body with a homogeneous medium of the scene's absorption and scattering
coefficients, lit by the same sky and sun. A second comparison shows the real-time image itself
against the medium (it adds everything else the path tracer does, e.g. inter-reflections).

The constant colour that would fit the medium best follows in least squares from the per-pixel
transmittance ``1 - F`` (exact Fresnel of the matched reference): with ``L_emitter(C) = A + (1-F) C``,
``C* = C + sum (1-F)(L_medium - L_emitter) / sum (1-F)^2`` per channel.
"""

from __future__ import annotations

import numpy as np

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
    dL = (np.asarray(med.rgb, np.float64) - np.asarray(emit.rgb, np.float64))[water]
    den = float(np.sum(T * T))
    c_fit = C + (np.sum(T[:, None] * dL, axis=0) / den if den > 0 else 0.0)
    numbers = {
        "deep_colour": C.tolist(),
        "best_constant_colour": np.maximum(c_fit, 0.0).tolist(),
        "absorption_per_m": list(r.scene.water.absorption),
        "scattering_per_m": list(r.scene.water.scattering),
        "mean_water_radiance_emitter": np.mean(np.asarray(emit.rgb)[water], axis=0).tolist(),
        "mean_water_radiance_medium": np.mean(np.asarray(med.rgb)[water], axis=0).tolist(),
    }
    notes = [f"The constant colour closest to the medium for this view is "
             f"({', '.join(f'{x:.3f}' for x in np.maximum(c_fit, 0))}) against the scene's "
             f"({', '.join(f'{x:.3f}' for x in C)}) (least squares over water pixels, weights 1 - F)."]
    return ExperimentResult(
        name="deep", isolates="deep-water term: constant colour vs light transmitted through a water body",
        test_label="physical twin, constant deep colour (emitter C eta^2 under the surface)",
        reference_label="physical twin, homogeneous water medium (absorption + scattering)",
        comparisons=comps, numbers=numbers, notes=notes,
        layers={"reference_variance": np.asarray(med.variance, np.float32)},
        distance=np.asarray(matched.layers["distance"]))


EXPERIMENT = register(Experiment("deep", switches="reference.deep_model", run=run))
