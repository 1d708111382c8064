"""Tolerances of ``ocean-ref compare``: the ``[compare.*]`` sections of ``tolerances.toml``.

Rules (also in ``ocean-ref compare --help``):

* ``[compare.default]`` holds one bound per metric. ``metric = number`` is one-sided: a metric whose
  :data:`~ocean_ref.metrics.METRIC_INFO` says "lower is better" passes when ``value <= bound``;
  "higher is better" (``psnr``) passes when ``value >= bound``. ``metric = [lo, hi]`` is two-sided:
  the value passes when ``lo <= value <= hi``, so it fails when it moves out of its interval either
  way. A metric with no bound is reported, never judged. A metric that was not measured (None) is not
  judged either; NaN always fails.
* ``[compare.<scene>.<experiment>]`` overrides single bounds for one scene (the scene file's stem)
  and experiment. Every override must carry a non-empty ``reason = "..."``: a changed bound is a
  decision someone has to explain. The prices of the shipped scenes' shortcuts are two-sided
  intervals (see the rule in ``tolerances.toml``): a price that halves is as much a change to look at
  as one that doubles.
* ``--tolerance metric=value`` on the command line overrides both, for that run (one-sided).
* A scene the file has no ``[compare.<scene>.*]`` section for (a user's own scene) is judged by its
  gate experiment (the control, by ``[compare.default]``) and by the run's ``--tolerance`` only: the
  default bounds are the control's standard, not a price, so its experiments' prices are reported,
  not judged (:meth:`Tolerances.unjudged_note` says so). ``--tolerances FILE`` with sections for the
  scene judges its prices too. The shipped scenes keep their stored per-scene intervals.

Other top-level sections of the file (``[golden.*]``) belong to other parts and are not read here.
"""

from __future__ import annotations

import math
import tomllib
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path

from realtime.errors import OceanError

from .errors import ToleranceError
from .metrics import METRIC_INFO

DEFAULT_PATH = Path(__file__).resolve().parents[1] / "tolerances.toml"
SECTION = "compare"


@dataclass(frozen=True)
class Bound:
    """The bound of one metric: a number (one-sided, in the metric's direction) or an interval."""

    metric: str
    value: float | tuple[float, float]  # a maximum ("lower" better), a minimum ("higher"), or (lo, hi)
    better: str  # "lower" or "higher" (METRIC_INFO)
    source: str  # where it came from, e.g. "tolerances.toml [compare.default]"

    @property
    def two_sided(self) -> bool:
        return isinstance(self.value, tuple)

    @property
    def upper(self) -> float | None:
        """The largest value that passes (None: no upper limit)."""
        if self.two_sided:
            return self.value[1]
        return self.value if self.better == "lower" else None

    def passes(self, x: float) -> bool:
        if x is None:
            return True
        x = float(x)
        if math.isnan(x):
            return False
        if self.two_sided:
            return self.value[0] <= x <= self.value[1]
        return x <= self.value if self.better == "lower" else x >= self.value

    @property
    def relation(self) -> str:
        return "in" if self.two_sided else ("<=" if self.better == "lower" else ">=")

    def text(self, fmt=lambda x: f"{x:.6g}") -> str:
        """``<= 0.001``, ``>= 30`` or ``in [0.45, 1.2]``, each number written by ``fmt``."""
        if self.two_sided:
            return f"in [{fmt(self.value[0])}, {fmt(self.value[1])}]"
        return f"{self.relation} {fmt(self.value)}"


@dataclass(frozen=True)
class Violation:
    metric: str
    value: float
    bound: Bound

    def __str__(self) -> str:
        return (f"{self.metric} = {self.value:.6g} is outside its tolerance "
                f"(must be {self.bound.text()}; {self.bound.source})")


@dataclass(frozen=True)
class Override:
    bounds: dict[str, float | tuple[float, float]]
    reason: str


@dataclass(frozen=True)
class Tolerances:
    path: str
    default: dict[str, float | tuple[float, float]]
    overrides: dict[tuple[str, str], Override] = field(default_factory=dict)

    def knows(self, scene: str | None) -> bool:
        """The file has at least one ``[compare.<scene>.<experiment>]`` section for ``scene``."""
        return any(s == scene for s, _ in self.overrides)

    def unjudged_note(self, scene: str) -> str | None:
        """One line for a scene whose prices the file does not bound (None when it does)."""
        if self.knows(scene):
            return None
        return (f"scene '{scene}' has no [{SECTION}.{scene}.*] bounds in {Path(self.path).name}: only the "
                f"control is judged (by [{SECTION}.default]) and any --tolerance; the prices of the other "
                f"experiments are reported, not judged (give bounds with --tolerances FILE)")

    def bounds(self, scene: str | None = None, experiment: str | None = None,
               extra: Mapping[str, float] | None = None, *, priced: bool = False) -> dict[str, Bound]:
        """The effective bounds: default, then the scene/experiment override, then ``extra``.

        ``priced``: the experiment prices a shortcut (it is no gate). Its price is bounded by the
        default section only when the file knows the scene (:meth:`knows`); for a scene it does not
        know only ``extra`` bounds it.
        """
        name = Path(self.path).name
        out = {} if priced and scene and not self.knows(scene) else {
            m: Bound(m, v, METRIC_INFO[m].better, f"{name} [{SECTION}.default]") for m, v in self.default.items()}
        ov = self.overrides.get((scene, experiment)) if scene and experiment else None
        if ov:
            src = f"{name} [{SECTION}.{scene}.{experiment}]: {ov.reason}"
            out.update({m: Bound(m, v, METRIC_INFO[m].better, src) for m, v in ov.bounds.items()})
        for m, v in (extra or {}).items():
            _check_metric(m, v, "--tolerance", m)
            out[m] = Bound(m, float(v), METRIC_INFO[m].better, "--tolerance")
        return out

    def check(self, metrics: Mapping[str, float | None], scene: str | None = None,
              experiment: str | None = None, extra: Mapping[str, float] | None = None, *,
              priced: bool = False) -> list[Violation]:
        """Violations of the effective bounds by ``metrics`` (a bounded metric absent or None is skipped)."""
        out = []
        for m, b in self.bounds(scene, experiment, extra, priced=priced).items():
            x = metrics.get(m)
            if x is not None and not b.passes(x):
                out.append(Violation(m, float(x), b))
        return out


def _check_metric(metric: str, value, where: str, key: str) -> None:
    if metric not in METRIC_INFO:
        raise ToleranceError(f"{where}: '{key}': unknown metric; allowed: {', '.join(METRIC_INFO)}")
    if isinstance(value, bool) or not isinstance(value, int | float) or not math.isfinite(value):
        raise ToleranceError(f"{where}: '{key}': a bound must be a finite number (got {value!r})")
    if value < 0 and METRIC_INFO[metric].better == "lower":  # errors, fractions, counts are >= 0
        raise ToleranceError(f"{where}: '{key}': a bound of {metric} must be >= 0 (got {value!r}); "
                             "the metric is never negative, so no value could pass")


def _bound_value(v, where: str, key: str) -> float | tuple[float, float]:
    """A file's bound: a finite number, or ``[lo, hi]`` of two finite numbers with lo <= hi."""
    metric = key.rsplit(".", 1)[-1]
    if isinstance(v, list):
        if len(v) != 2:
            raise ToleranceError(f"{where}: '{key}': an interval is [lo, hi], two numbers (got {v!r})")
        for x in v:
            _check_metric(metric, x, where, key)
        if not v[0] <= v[1]:
            raise ToleranceError(f"{where}: '{key}': interval {v!r}: lo must not exceed hi")
        return (float(v[0]), float(v[1]))
    _check_metric(metric, v, where, key)
    return float(v)


def _bounds_of(table: Mapping, where: str, prefix: str, *, allow_reason: bool) -> dict:
    out = {}
    for k, v in table.items():
        if k == "reason" and allow_reason:
            continue
        if isinstance(v, dict):
            raise ToleranceError(f"{where}: '{prefix}.{k}': unexpected table; a bound is 'metric = number' "
                                 "or 'metric = [lo, hi]'")
        out[k] = _bound_value(v, where, f"{prefix}.{k}")
    return out


def load_tolerances(path: str | Path | None = None) -> Tolerances:
    """Read and validate the ``[compare.*]`` sections of a tolerance file (default: the repo's).

    Raises
    ------
    ToleranceError
        Missing or unreadable file, TOML syntax error, no ``[compare.default]``, an unknown metric, a
        bound that is not a finite number, an override without a ``reason`` (each naming file and key).
    """
    from realtime.limits import SCENE_MAX_BYTES, regular_file

    p = Path(path) if path is not None else DEFAULT_PATH
    try:
        regular_file(p, SCENE_MAX_BYTES, "tolerance file")  # a FIFO or device would hang the read
        data = tomllib.loads(p.read_text(encoding="utf-8-sig"))
    except FileNotFoundError:
        raise ToleranceError(f"{p}: tolerance file not found") from None
    except (OSError, UnicodeDecodeError, OceanError) as e:
        why = str(e).removeprefix(f"{p}: ")
        raise ToleranceError(f"{p}: cannot read the tolerance file: {why}") from None
    except tomllib.TOMLDecodeError as e:
        raise ToleranceError(f"{p}: not valid TOML: {e}") from None
    sec = data.get(SECTION)
    if not isinstance(sec, dict) or not isinstance(sec.get("default"), dict):
        raise ToleranceError(f"{p}: '{SECTION}.default': missing; the file needs a [{SECTION}.default] table")
    default = _bounds_of(sec["default"], str(p), f"{SECTION}.default", allow_reason=False)
    overrides = {}
    for scene, exps in sec.items():
        if scene == "default":
            continue
        key = f"{SECTION}.{scene}"
        if not isinstance(exps, dict):
            raise ToleranceError(f"{p}: '{key}': expected tables [{key}.<experiment>], got {exps!r}")
        for exp, table in exps.items():
            k = f"{key}.{exp}"
            if not isinstance(table, dict):
                raise ToleranceError(f"{p}: '{k}': expected a table [{k}] of bounds with a reason, "
                                     f"got {table!r}")
            reason = table.get("reason")
            if not isinstance(reason, str) or not reason.strip():
                raise ToleranceError(f"{p}: '{k}.reason': every override needs a non-empty reason string")
            bounds = _bounds_of(table, str(p), k, allow_reason=True)
            overrides[(scene, exp)] = Override(bounds, reason.strip())
    return Tolerances(str(p), default, overrides)


def parse_tolerance_options(items: list[str] | None) -> dict[str, float]:
    """``["mae=0.01", "psnr=30"]`` -> ``{"mae": 0.01, "psnr": 30.0}``; raises ToleranceError (exit 2)."""
    out: dict[str, float] = {}
    for item in items or []:
        name, sep, val = item.partition("=")
        name = name.strip()
        try:
            value = float(val)
        except ValueError:
            value = None
        if not sep or value is None or not math.isfinite(value):
            raise ToleranceError(f"--tolerance {item!r}: expected metric=number, e.g. mae=0.01")
        _check_metric(name, value, "--tolerance", name)
        out[name] = value
    return out


def check(metrics: Mapping[str, float | None], scene: str | None = None, experiment: str | None = None,
          *, path: str | Path | None = None, extra: Mapping[str, float] | None = None) -> list[Violation]:
    """Load the tolerance file and return the violations of ``metrics`` (see :meth:`Tolerances.check`)."""
    return load_tolerances(path).check(metrics, scene, experiment, extra)
