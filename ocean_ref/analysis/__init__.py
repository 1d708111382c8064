"""Numeric analyses of the judge, independent of any renderer (pure numpy / scipy).

* :mod:`.fresnel` - exact, Schlick and power-term Fresnel reflectance, and the best power exponent
  for a distribution of incidence angles (this view's histogram or the whole hemisphere).
* :mod:`.whitecap` - whitecap coverage of Monahan & O'Muircheartaigh (1980), mask coverage and overlap.
* :mod:`.fog` - least-squares fit of the exp2 fog colour and density to observed radiance.
"""

from .fog import FogFit, apply_exp2_fog, fit_exp2_fog
from .fresnel import (
    FresnelFit,
    fit_power_exponent,
    fresnel_exact,
    fresnel_power,
    fresnel_schlick,
    hemisphere_nodes,
    incidence_cosines,
)
from .whitecap import coverage, iou, mask_at_coverage, monahan_coverage

__all__ = [
    "FogFit", "apply_exp2_fog", "fit_exp2_fog",
    "FresnelFit", "fit_power_exponent", "fresnel_exact", "fresnel_power", "fresnel_schlick",
    "hemisphere_nodes", "incidence_cosines",
    "coverage", "iou", "mask_at_coverage", "monahan_coverage",
]
