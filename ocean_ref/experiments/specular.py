"""Specular: the thesis' sun highlight against a rough dielectric sun glint.

The reference is the physical twin in the base shading with the specular term in its physical form:
a ``roughdielectric`` surface whose Beckmann roughness the twin maps from the Phong exponent
(:func:`ocean_ref.twin.physical.phong_to_beckmann_alpha`: the thesis' lobe ``(R_l.V)^n`` is a
Blinn-Phong lobe of exponent ``4n``, and Walter et al. 2007 give ``alpha = sqrt(2 / (4n + 2))``), or,
with ``reference.glint = cox_munk``, takes from the slope variance the surface does not resolve
(:mod:`ocean_ref.seastate.glint`), lit by the same sky and sun; next-event estimation reaches the sun
through the rough lobe.

The test is the real-time renderer's sun on the physical rest: the physical render of the smooth
base under the sky *without its sun* (:func:`realtime.sun.sky_without_sun`), plus what the real-time
renderer adds for the sun, ``L_rt,phong - L_rt,base,without sun``: its mirror image of the map's sun at
the pixel centres and the Phong lobe. So only the sun's treatment differs, and the test carries no
mirrored-sun samples: a smooth surface's mirror image of the sun is reached by no emitter sampling,
and under a normal map it scatters into single-sample glints over a third of the water, whose noise
no affordable number of passes resolves (at 320x180 the sun-lit smooth base needed about 50x the
passes of this one for the same interval of the headline).
"""

from __future__ import annotations

import numpy as np

from ..twin.physical import glint_alpha
from .base import BASE, Comparison, ExperimentResult, Renders, paired, water_mask, with_base
from .registry import Experiment, register


def run(r: Renders) -> ExperimentResult:
    sh = r.scene.shading
    base = r.reference("physical", without_sun=True, **BASE)
    glint = r.reference("physical", **with_base(shading__specular="phong"))
    g_on = r.realtime(**with_base(shading__specular="phong"))
    g_off = r.realtime(**BASE)
    g_sunless = r.realtime(without_sun=True, **BASE)
    water = water_mask(base, glint, g_on)
    sun_rt = np.asarray(g_on.rgb, np.float64) - np.asarray(g_sunless.rgb, np.float64)  # mirrored sun + Phong
    phong = np.asarray(g_on.rgb, np.float64) - np.asarray(g_off.rgb, np.float64)
    test = np.asarray(base.rgb, np.float64) + sun_rt
    comps = [Comparison(f"Phong n={sh.shininess:g} (real-time sun) vs rough dielectric glint", test,
                        glint.rgb, None, water,
                        passes=paired(base, glint, lambda b: np.asarray(b, np.float64) + sun_rt)),
             # the Phong lobe alone as the sun's glint (the real-time mirror image of the sun left out)
             Comparison(f"Phong n={sh.shininess:g} alone vs rough dielectric glint",
                        np.asarray(base.rgb, np.float64) + phong, glint.rgb,
                        None, water, passes=paired(base, glint, lambda b: np.asarray(b, np.float64) + phong))]
    dphys = np.asarray(glint.rgb, np.float64) - np.asarray(base.rgb, np.float64)
    numbers = {
        "shininess": float(sh.shininess), "ks": float(sh.ks),
        "beckmann_alpha": glint_alpha(r.frame),
        "highlight_energy_phong": float(np.sum(phong[water])),
        "sun_energy_realtime": float(np.sum(sun_rt[water])),
        "sun_energy_physical": float(np.sum(dphys[water])),  # glint - the sunless smooth base
        "phong_pixels_above_1e-3": int(np.count_nonzero(phong.max(-1)[water] > 1e-3)),
    }
    if r.scene.reference.glint == "cox_munk":
        from ..seastate.glint import glint_roughness

        notes = [glint_roughness(r.scene, r.frame.strategy).note + " (reference.glint = cox_munk)."]
        source = "roughness from the slope variance the surface does not resolve (Cox-Munk)"
    else:
        notes = [f"Phong exponent {sh.shininess:g} maps to Beckmann alpha {numbers['beckmann_alpha']:.4f} "
                 "(Walter et al. 2007, the Phong lobe taken as Blinn-Phong of exponent 4n); the rough "
                 "surface spreads the sky's own sun into a glint instead of adding a second highlight on "
                 "top of the mirrored sun."]
        source = "roughness mapped from the Phong exponent"
    return ExperimentResult(
        name="specular", isolates="sun highlight: Phong vs a rough dielectric glint",
        test_label="physical twin, smooth water under the sky without its sun + the real-time sun "
                   "(mirrored at pixel centres, plus the Phong highlight)",
        reference_label=f"physical twin, rough dielectric ({source})",
        comparisons=comps, numbers=numbers, notes=notes,
        distance=np.asarray(base.layers["distance"]))


EXPERIMENT = register(Experiment("specular", switches="shading.specular", run=run))
