"""The physical twin's sun-glint roughness from the slope variance the surface does not resolve.

Bruneton, Neyret & Holzschuch (2010) hand the slope variance that the geometry does not carry to the
BRDF: ``sigma^2_unresolved = sigma^2_Cox-Munk(U) - sigma^2_resolved``. Here ``sigma^2_resolved`` is the
mean-square slope of the strategy's surface measured by :func:`ocean_ref.seastate.stats.measure`
(with the GerstnerPerlin normal map where the strategy has one: what mesh and normal map resolve)
and ``sigma^2_Cox-Munk`` the clean-surface total of Cox & Munk (1954) at ``U12.5`` from the scene's
``waves.wind_speed`` (U10). The remainder is floored at 0: a surface that already carries more slope
than the sea of its wind leaves nothing to the BRDF, and the glint is then the smooth-surface limit.

Beckmann convention (Walter et al. 2007, eq. 25; Beckmann & Spizzichino 1963): the slope
distribution ``P(s) = exp(-|s|^2 / alpha^2) / (pi alpha^2)`` has a mean-square slope (sum of both
components) of ``alpha^2``, each component ``alpha^2 / 2``. So the isotropic roughness is
``alpha = sqrt(sigma^2_unresolved,total)`` and the anisotropic one
``alpha_u = sqrt(2 sigma^2_u)``, ``alpha_v = sqrt(2 sigma^2_c)`` upwind and crosswind. The twin uses the
isotropic ``alpha``: Mitsuba's ``roughdielectric`` takes ``alpha_u``/``alpha_v`` along the mesh's
``dp/du``, which follows +x (the texture coordinates that also carry the foam), not the wind; the
anisotropic pair is reported beside it.

The sampling budget (:data:`GLINT_PLAN`) is fixed and small so a render pays ~1 s once per scene
(cached); the number is an ensemble property of the scene's sea state, like Cox & Munk's own.

References
----------
E. Bruneton, F. Neyret, N. Holzschuch, "Real-time realistic ocean lighting using seamless transitions
from geometry to BRDF", Computer Graphics Forum 29(2), 487-496, 2010; C. Cox, W. Munk, J. Opt. Soc.
Am. 44(11), 838-850, 1954; B. Walter, S. Marschner, H. Li, K. Torrance, "Microfacet models for
refraction through rough surfaces", EGSR 2007.
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass

from . import relations as rel
from .stats import Estimate, SamplingPlan, measure, unresolved

GLINT_PLAN = SamplingPlan(frames=16, interval=2.0, grid=128, extent=256.0, points=4096, batches=4)


@dataclass(frozen=True)
class GlintRoughness:
    """Beckmann roughness of the unresolved slopes and what it came from."""

    alpha: float  # isotropic: alpha^2 = unresolved total mean-square slope
    alpha_u: float  # upwind: alpha_u^2 = 2 x unresolved upwind variance
    alpha_v: float  # crosswind
    cox_munk_total: float
    resolved_total: Estimate
    unresolved_total: Estimate
    strategy: str

    @property
    def note(self) -> str:
        s = (f"Cox-Munk glint: slope variance {self.cox_munk_total:.4g} (Cox & Munk 1954, clean) minus "
             f"{self.resolved_total.value:.4g} resolved by the {self.strategy} surface leaves "
             f"{self.unresolved_total.value:.4g}: Beckmann alpha {self.alpha:.4g}")
        if self.alpha == 0.0:
            s += " (the surface resolves all of it: the glint is the smooth-surface limit)"
        return s


_CACHE: dict[tuple, GlintRoughness] = {}
CACHE_SIZE = 16


def glint_roughness(scene, strategy: str | None = None, plan: SamplingPlan = GLINT_PLAN) -> GlintRoughness:
    """The glint roughness of ``scene`` with ``strategy`` (default ``scene.waves.strategy``), cached by
    what determines it (the ``[waves]`` section, bumpyness, foam threshold, frame step, the plan)."""
    name = strategy or scene.waves.strategy
    key = (json.dumps({"waves": scene.to_dict()["waves"], "bump": scene.shading.bumpyness,
                       "dt": scene.time.dt}, sort_keys=True), name, plan)
    hit = _CACHE.get(key)
    if hit is None:
        st = measure(scene, name, plan, spectra=False)
        un = unresolved(st)
        hit = GlintRoughness(alpha=math.sqrt(un["total"].value), alpha_u=math.sqrt(2.0 * un["upwind"].value),
                             alpha_v=math.sqrt(2.0 * un["crosswind"].value),
                             cox_munk_total=rel.cox_munk_u10(st.wind_u10).total,
                             resolved_total=st.resolved_slopes["total"], unresolved_total=un["total"],
                             strategy=st.strategy)
        while len(_CACHE) >= CACHE_SIZE:
            _CACHE.pop(next(iter(_CACHE)))
        _CACHE[key] = hit
    return hit
