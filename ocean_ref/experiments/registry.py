"""The experiments of the judge, registered by name (as Mitsuba registers its plugins).

An experiment module declares itself once, at its end, with :func:`register`: its name, the scene
key of the term it switches (``shading.fresnel``, ... ; ``None`` for the control, which switches
nothing), the function that runs it, and what the report shows of it (:attr:`Experiment.tables`)
and how its headline is judged (:attr:`Experiment.verdict`). :data:`EXPERIMENTS` holds them in the
order they were registered, which is the order of the compare and of the report (the package's
``__init__`` imports the modules in that order: ``control`` first).

The compare and the report read only these records: a new experiment is one new module, no edit of
the compare, the report or the CLI.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field

from ..errors import UsageError
from ..report.model import Table


@dataclass(frozen=True)
class Verdict:
    """How the judge rates one experiment's headline comparison.

    ``ok``: True passed, False failed, None information only (a price within its bounds is neither
    good nor bad: it is the price). ``line``: one line for stdout, ``metrics.json`` and the report.
    ``numbers``: what the judge adds in front of the experiment's own numbers (e.g. the limit it
    judged by).
    """

    ok: bool | None
    line: str
    numbers: dict = field(default_factory=dict)


def headline_text(result) -> str:
    """The headline numbers of an experiment with their intervals: the noise-free error first, then
    the CIEDE2000 mean (which includes the reference's noise); an unresolved one says so."""
    h = result.headline
    iv = h.intervals
    parts = []
    if "rmse_unbiased" in iv:
        parts.append(f"error (RMSE, noise-free) {iv['rmse_unbiased'].text()}")
    if "ciede2000_mean" in iv:
        parts.append(f"CIEDE2000 {iv['ciede2000_mean'].text()}" + ("" if h.passes is None else " (incl. noise)"))
    return ", ".join(parts) or f"MAE {h.metrics['mae']:.3g}"


def price_verdict(result, violations: list, bounds: dict) -> Verdict:
    """The verdict of a priced shortcut: its headline numbers with their intervals, and how many
    metrics left their bounds."""
    return Verdict(None if not violations else False, headline_text(result)
                   + ("" if not violations else f"; {len(violations)} metric(s) outside tolerance"))


def numbers_table(numbers: dict) -> list[Table]:
    """The scalar entries of an experiment's ``numbers`` as one quantity | value table (none if empty)."""
    flat = {k: v for k, v in numbers.items() if isinstance(v, int | float | str | bool) or v is None}
    return [Table(["quantity", "value"], [[k, v] for k, v in flat.items()], "numbers")] if flat else []


@dataclass(frozen=True)
class Experiment:
    """One registered experiment.

    Attributes
    ----------
    name : str
        The name of ``--experiments`` and of the report section.
    switches : str or None
        The scene key (``section.key``) of the one term the experiment switches away from the base
        shading (:data:`~.base.BASE`); None for an experiment that switches nothing (the control).
    run : callable
        ``run(renders: Renders) -> ExperimentResult``.
    tables : callable
        ``tables(numbers: dict) -> list[Table]``: the report's tables of the experiment's own numbers
        (as written to ``metrics.json``, so a report can be rebuilt from that file).
    verdict : callable
        ``verdict(result, violations, bounds) -> Verdict`` of the headline comparison, given its
        tolerance violations and the bounds in force (``bounds`` from the tolerance file alone,
        without a run's ``--tolerance``).
    gate : bool
        The experiment decides whether the whole comparison can be trusted (the control): the
        report's summary line is its verdict, ``trustworthy`` its ``ok``.
    conclude : callable, optional
        ``conclude(result) -> list[str]``: notes drawn from the *measured* metrics of its comparisons
        (called after the measurement), so a note claims only what the numbers show.
    shared : dict
        Scene values other than the base that *every* physical render of the experiment shares (both
        sides of each pair), e.g. the fog's rough glint surface (``fog.SURFACE``); the term stays the
        only difference between the sides.
    """

    name: str
    switches: str | None
    run: Callable
    tables: Callable[[dict], list[Table]] = numbers_table
    verdict: Callable = price_verdict
    gate: bool = False
    conclude: Callable | None = None
    shared: dict = field(default_factory=dict)


EXPERIMENTS: dict[str, Experiment] = {}


def register(experiment: Experiment) -> Experiment:
    """Add ``experiment`` to :data:`EXPERIMENTS` (once per name) and return it."""
    if experiment.name in EXPERIMENTS:
        raise ValueError(f"experiment {experiment.name!r} is registered twice")
    EXPERIMENTS[experiment.name] = experiment
    return experiment


def parse_experiments(spec) -> list[str]:
    """``"all"``, ``"fresnel,fog"`` or a list -> the names in registry order, the gates always first.

    Raises
    ------
    UsageError
        An unknown experiment (the message lists the allowed names).
    """
    order = list(EXPERIMENTS)
    if spec is None or spec == "all" or spec == ["all"]:
        return order
    names = [s.strip() for s in (spec.split(",") if isinstance(spec, str) else spec) if s.strip()]
    if "all" in names:
        return order
    bad = [n for n in names if n not in EXPERIMENTS]
    if bad:
        raise UsageError(f"unknown experiment {bad[0]!r}; allowed: all, " + ", ".join(order))
    return [n for n in order if EXPERIMENTS[n].gate or n in names]
