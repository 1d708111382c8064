"""The judge's experiments: each prices one real-time shortcut against its exact or physical term.

``control`` (alignment, reported first), ``fresnel``, ``deep``, ``foam``, ``fog``, ``specular``,
``reflection``: one
module each, which registers itself (:mod:`.registry`: its name, the term it switches, its run, its
report tables and verdict). The modules are imported here in that order, which is the order of the
registry, the compare and the report. :func:`run_compare` runs them for ``ocean-ref compare SCENE``
(measure, judge, write: :mod:`.measure`, :mod:`.judge`, :mod:`.write`).
"""

# registration order = the compare's order: the control first
from . import control, fresnel, deep, foam, fog, specular, reflection  # noqa: I001, F401
from .base import BASE, Comparison, ExperimentResult, Renders, Timings, with_base
from .compare import CompareResult, parse_size, run_compare
from .registry import EXPERIMENTS, Experiment, Verdict, parse_experiments, register

ORDER = tuple(EXPERIMENTS)

__all__ = ["BASE", "Comparison", "ExperimentResult", "Renders", "Timings", "with_base", "EXPERIMENTS",
           "Experiment", "Verdict", "register", "ORDER", "CompareResult", "parse_experiments", "parse_size",
           "run_compare"]
