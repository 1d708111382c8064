"""Stage 2 of a compare: judge each experiment's headline against the tolerance file.

Each headline comparison's metrics are checked against the bounds in force for the scene and the
experiment (:meth:`ocean_ref.tolerances.Tolerances.check`: ``[compare.default]``, the
``[compare.<scene>.<experiment>]`` override, then the run's ``--tolerance``); the experiment's own
:attr:`~.registry.Experiment.verdict` turns them into one line. The gate experiments (the control)
decide whether the comparison can be trusted at all. Nothing here renders or writes.
"""

from __future__ import annotations

from dataclasses import dataclass

from .base import ExperimentResult
from .registry import EXPERIMENTS, Verdict


@dataclass
class Judgement:
    """The verdicts of one compare."""

    verdicts: dict[str, Verdict]  # experiment name -> its verdict
    violations: dict[str, list]  # experiment name -> its tolerance violations (ocean_ref.tolerances)
    trustworthy: bool  # every gate experiment passed
    gate_line: str  # the gates' verdict lines (the report's first sentence)

    def violation_lines(self) -> list[str]:
        """Every violation as ``"experiment: metric = ... outside ..."``, in experiment order."""
        return [f"{name}: {v}" for name, vs in self.violations.items() for v in vs]

    def within_tolerance(self, name: str) -> bool:
        return not self.violations[name]


def judge(results: list[ExperimentResult], tolerances, scene_key: str, extra=None) -> Judgement:
    """Judge every result's headline (``extra``: the run's ``{metric: bound}``, for every experiment).

    A verdict's ``numbers`` (e.g. the control's limit) are put in front of the experiment's own.
    """
    verdicts, violations = {}, {}
    for res in results:
        priced = not EXPERIMENTS[res.name].gate  # a user's scene: only the gates by the default bounds
        v = tolerances.check(res.headline.metrics, scene_key, res.name, extra, priced=priced)
        verdict = EXPERIMENTS[res.name].verdict(res, v, tolerances.bounds(scene_key, res.name, priced=priced))
        res.numbers = {**verdict.numbers, **res.numbers}
        verdicts[res.name], violations[res.name] = verdict, v
    gates = [verdicts[r.name] for r in results if EXPERIMENTS[r.name].gate]
    return Judgement(verdicts, violations, trustworthy=all(g.ok for g in gates),
                     gate_line="; ".join(g.line for g in gates))
