"""Specular: the thesis' Phong sun highlight against a rough dielectric sun glint.

Both sides start from the physical render in the base shading (smooth water, the sky's sun reflected
as a mirror). The reference switches the specular term to its physical form: a ``roughdielectric``
surface whose Beckmann roughness the twin maps from the Phong exponent
(:func:`ocean_ref.twin.physical.phong_to_beckmann_alpha`: the thesis' lobe ``(R_l.V)^n`` is a
Blinn-Phong lobe of exponent ``4n``, and Walter et al. 2007 give ``alpha = sqrt(2 / (4n + 2))``), or,
with ``reference.glint = cox_munk``, takes from the slope variance the surface does not resolve
(:mod:`ocean_ref.seastate.glint`), lit by the same sky and sun. The test adds the real-time highlight
alone, ``L_physical,base + (L_rt,phong - L_rt,base)``, so only the specular model differs.
"""

from __future__ import annotations

import numpy as np

from ..twin.physical import glint_alpha
from .base import BASE, Comparison, ExperimentResult, Renders, paired_variance, water_mask, with_base
from .registry import Experiment, register


def run(r: Renders) -> ExperimentResult:
    sh = r.scene.shading
    base = r.reference("physical", **BASE)
    glint = r.reference("physical", **with_base(shading__specular="phong"))
    g_on = r.realtime(**with_base(shading__specular="phong"))
    g_off = r.realtime(**BASE)
    water = water_mask(base, glint, g_on)
    phong = np.asarray(g_on.rgb, np.float64) - np.asarray(g_off.rgb, np.float64)
    test = np.asarray(base.rgb, np.float64) + phong
    var = paired_variance([np.asarray(b, np.float64) + phong for b in base.pass_means], glint.pass_means,
                          base.pass_counts)
    comps = [Comparison(f"Phong n={sh.shininess:g} vs rough dielectric glint", test, glint.rgb, var, water)]
    dphys = np.asarray(glint.rgb, np.float64) - np.asarray(base.rgb, np.float64)
    numbers = {
        "shininess": float(sh.shininess), "ks": float(sh.ks),
        "beckmann_alpha": glint_alpha(r.frame),
        "highlight_energy_phong": float(np.sum(phong[water])),
        "glint_energy_change_physical": float(np.sum(dphys[water])),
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
        test_label="physical twin, smooth water + the real-time Phong highlight",
        reference_label=f"physical twin, rough dielectric ({source})",
        comparisons=comps, numbers=numbers, notes=notes,
        distance=np.asarray(base.layers["distance"]))


EXPERIMENT = register(Experiment("specular", switches="shading.specular", run=run))
