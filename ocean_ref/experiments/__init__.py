"""The judge's experiments: each prices one real-time shortcut against its exact or physical term.

``control`` (alignment, reported first), ``fresnel``, ``deep``, ``foam``, ``fog``, ``specular``; one
module each, a ``run(renders) -> ExperimentResult``. :func:`run_compare` runs them for
``ocean-ref compare SCENE``.
"""

from .base import BASE, Comparison, ExperimentResult, Renders, Timings, with_base
from .compare import EXPERIMENTS, ORDER, CompareResult, parse_experiments, parse_size, run_compare

__all__ = ["BASE", "Comparison", "ExperimentResult", "Renders", "Timings", "with_base", "EXPERIMENTS",
           "ORDER", "CompareResult", "parse_experiments", "parse_size", "run_compare"]
