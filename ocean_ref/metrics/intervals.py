"""Confidence intervals of Monte Carlo results from independent passes: the one place they are made.

A path-traced number (an image error, a CIEDE2000 mean, a fitted parameter) is a function of the
reference's passes, which are independent (each pass has its own sampler seed,
:func:`ocean_ref.twin.render.pass_seed`). Its uncertainty therefore follows from the spread *between*
passes, without any model of the per-pixel noise:

* **batch means** (:func:`from_passes`): the quantity is a mean of per-pass values x_k (an image
  mean, a per-pass fit that is linear in the data): x = mean x_k, and the half-width of the 95 %
  interval is t(0.975, K - 1) s / sqrt(K), s the standard deviation of the x_k (Student's t, K - 1
  degrees of freedom);
* **jackknife** (:func:`jackknife`, :func:`jackknife_passes`): any smooth function theta of the pass
  means (an RMSE, a CIEDE2000 mean, a least-squares fit), recomputed with one group of passes left
  out at a time: with G groups and leave-one-out values theta_(g), var = (G - 1) / G sum (theta_(g)
  - mean theta_(g))^2 (Efron & Stein 1981; Efron & Tibshirani 1993, ch. 11), half-width
  t(0.975, G - 1) sqrt(var). Paired quantities (a difference of two renders drawn with the same pass
  seeds, e.g. the fog pair's common random numbers) leave out the same passes on both sides, so their
  covariance is in the interval.

A number is *resolved* when its half-width is at most :data:`RESOLVE_REL` (20 %) of its magnitude;
otherwise every output marks it unresolved and states the passes (hence spp, and seconds at the run's
rate) that would resolve it: the half-width falls as 1 / sqrt(passes), so
``passes_to_resolve(rel) = ceil(K (relative / rel)^2)``.

Examples
--------
>>> from ocean_ref.metrics.intervals import from_passes
>>> iv = from_passes([1.0, 1.2, 0.9, 1.1, 1.0, 0.8, 1.05, 0.95])
>>> round(iv.value, 4), round(iv.half_width, 4), iv.resolved()
(1.0, 0.1024, True)

References
----------
Efron, B., Stein, C. (1981). The jackknife estimate of variance. Ann. Statist. 9(3), 586-596.
Efron, B., Tibshirani, R. J. (1993). An Introduction to the Bootstrap. Chapman & Hall.
Welch, B. L. (1947). The generalization of 'Student's' problem when several different population
variances are involved. Biometrika 34(1-2), 28-35.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np

LEVEL = 0.95  # confidence level of every interval the judge reports
RESOLVE_REL = 0.20  # a number whose half-width exceeds this share of it is "unresolved"
JACKKNIFE_GROUPS = 8  # pass groups of the jackknife of costly statistics (CIEDE2000, HDR-FLIP)
# The default convergence of ``ocean-ref compare``: every path-traced headline error to a 5 % relative
# half-width ... or this many seconds of the whole compare spent (the target: a verdict in
# <= 120 s at 640x360 on 2 cores, report included)
CONVERGE_REL = 0.05
CONVERGE_BUDGET_S = 100.0


def t_quantile(dof: float, level: float = LEVEL) -> float:
    """Two-sided Student t quantile t((1 + level) / 2, dof) (the normal one for dof = inf)."""
    from scipy import stats

    q = 0.5 * (1.0 + float(level))
    return float(stats.norm.ppf(q) if not np.isfinite(dof) else stats.t.ppf(q, dof))


@dataclass(frozen=True)
class Interval:
    """A value with the half-width of its confidence interval, from ``n_passes`` independent passes.

    ``method`` names how it was made ("exact" for a deterministic number, half-width 0; "batch means
    over K passes"; "jackknife over G pass groups"; ...). ``spp``: the samples per pixel behind the
    value, when it comes from a render (then :meth:`spp_to_resolve` is defined). ``dof``: the degrees
    of freedom of the Student t behind the half-width (K - 1 for batch means, G - 1 for a jackknife
    over G groups; None: ``n_passes - 1``, inf for an exact number), which :func:`allowed_difference`
    needs.
    """

    value: float
    half_width: float
    n_passes: int
    method: str
    level: float = LEVEL
    spp: int | None = None
    dof: float | None = None

    @classmethod
    def exact(cls, value: float) -> Interval:
        """A deterministic number (no Monte Carlo noise): half-width 0."""
        return cls(float(value), 0.0, 0, "exact")

    def __post_init__(self):
        if self.dof is None:  # the default: n_passes - 1 (inf for an exact number or one pass)
            dof = math.inf if self.half_width == 0.0 or self.n_passes < 2 else float(self.n_passes - 1)
            object.__setattr__(self, "dof", dof)

    @property
    def standard_error(self) -> float:
        """half-width / t(dof): the standard error the interval states (0 exact, inf unresolvable)."""
        return self.half_width / t_quantile(self.dof, self.level) if self.half_width > 0 else 0.0

    @property
    def lo(self) -> float:
        return self.value - self.half_width

    @property
    def hi(self) -> float:
        return self.value + self.half_width

    @property
    def relative(self) -> float:
        """Half-width / |value| (0 for an exact 0, inf for a noisy 0)."""
        if self.half_width == 0.0:
            return 0.0
        return self.half_width / abs(self.value) if self.value != 0.0 else math.inf

    def resolved(self, rel: float = RESOLVE_REL) -> bool:
        """The half-width is at most ``rel`` of the value (an exact number always is)."""
        return self.relative <= rel

    def passes_to_resolve(self, rel: float = RESOLVE_REL) -> int | None:
        """Passes (of the same size) for a half-width of ``rel`` of the value: ``ceil(K (relative /
        rel)^2)``, at least the passes there are; None where it cannot be estimated (a 0 value, or no
        passes)."""
        r = self.relative
        if r <= rel:
            return self.n_passes
        if not np.isfinite(r) or self.n_passes < 1:
            return None
        return max(self.n_passes, math.ceil(self.n_passes * (r / rel) ** 2))

    def spp_to_resolve(self, rel: float = RESOLVE_REL) -> int | None:
        """Samples per pixel for a half-width of ``rel`` of the value (``spp`` scaled as the passes)."""
        k = self.passes_to_resolve(rel)
        if k is None or self.spp is None or self.n_passes < 1:
            return None
        return math.ceil(self.spp * k / self.n_passes)

    def agrees_with(self, other: Interval, comparisons: int = 1) -> bool:
        """|a - b| within :func:`allowed_difference` of two independent intervals (at this level,
        Bonferroni over ``comparisons``)."""
        return abs(self.value - other.value) <= allowed_difference(self, other, comparisons, self.level)

    def text(self, fmt: str = ".3g", rel: float = RESOLVE_REL) -> str:
        """``"0.619 ± 0.031"``; an unresolved number says so (and the spp it needs, when known)."""
        s = f"{self.value:{fmt}}" if self.half_width == 0.0 else \
            f"{self.value:{fmt}} ± {self.half_width:.2g}"
        if self.resolved(rel):
            return s
        need = self.spp_to_resolve(rel)
        return s + (" (unresolved" + (f": ~{need} spp to resolve)" if need else ")"))

    def to_dict(self, rel: float = RESOLVE_REL) -> dict:
        """JSON record: value, half_width, level, n_passes, method, relative, resolved, passes/spp to
        resolve at ``rel``."""
        r = self.relative
        dof = self.dof
        return {"value": self.value, "half_width": self.half_width, "level": self.level,
                "n_passes": self.n_passes, "method": self.method, "dof": dof if np.isfinite(dof) else None,
                "relative": r if np.isfinite(r) else None, "resolved": self.resolved(rel),
                "passes_to_resolve": self.passes_to_resolve(rel), "spp_to_resolve": self.spp_to_resolve(rel)}

    @classmethod
    def from_dict(cls, d: dict, spp: int | None = None) -> Interval:
        """The interval of a :meth:`to_dict` record (as metrics.json holds it: a non-finite number is
        written as a string, e.g. the "inf" half-width of a jackknife over 2 passes)."""
        dof = d.get("dof")
        return cls(float(d["value"]), float(d["half_width"]), int(d["n_passes"]), d["method"],
                   float(d.get("level", LEVEL)), spp, None if dof is None else float(dof))

    def sqrt(self) -> Interval:
        """The interval of sqrt(value), for a value >= 0 in expectation (e.g. an unbiased MSE -> RMSE).

        The endpoints are mapped (negative ones to 0) and the half-width is the larger distance of the
        value to them, so the interval stays symmetric and never narrower than the mapped one.
        """
        v = math.sqrt(max(self.value, 0.0))
        hi = math.sqrt(max(self.hi, 0.0))
        lo = math.sqrt(max(self.lo, 0.0))
        return Interval(v, max(hi - v, v - lo), self.n_passes, self.method + ", square root of",
                        self.level, self.spp, self.dof)


def allowed_difference(a: Interval, b: Interval, comparisons: int = 1, level: float = LEVEL) -> float:
    """The largest |a - b| two independent estimates of one quantity may show at ``level`` when
    ``comparisons`` such differences are judged at once (Bonferroni: each at 1 - (1 - level) / m).

    Each half-width is t(nu) x its standard error; the difference's standard error is their root sum
    of squares and its degrees of freedom Welch-Satterthwaite's, nu = (s_a^2 + s_b^2)^2 / (s_a^4 /
    nu_a + s_b^4 / nu_b), so the bound is t_nu(1 - (1 - level) / 2m) sqrt(s_a^2 + s_b^2) (Welch 1947).
    Normal quantiles there would under-cover for intervals from few pass groups: a jackknife over 8
    groups has 7 degrees of freedom, and t_7 at the 0.25 % tail is 4.03 against the normal's 3.02.
    """
    se = [(iv.standard_error, iv.dof) for iv in (a, b)]
    var = sum(s * s for s, _ in se)
    if var == 0.0 or not np.isfinite(var):
        return var  # two exact numbers must be equal; an unresolvable one allows anything
    # Welch-Satterthwaite; a side of infinite dof (or none) adds nothing to the denominator
    nu = var ** 2 / max(sum(s ** 4 / n for s, n in se if s > 0), 1e-300)
    return t_quantile(nu, 1.0 - (1.0 - float(level)) / max(int(comparisons), 1)) * math.sqrt(var)


def from_passes(values: Sequence[float], weights: Sequence[float] | None = None, *,
                level: float = LEVEL, spp: int | None = None, method: str | None = None) -> Interval:
    """Batch means: the (weighted) mean of per-pass values and its Student-t interval.

    ``weights`` (e.g. the samples of each pass) give the weighted mean and the between-pass estimate
    ``sum w_k (x_k - x)^2 / ((K - 1) sum w_k)`` of its variance (as the twin combines passes). One
    pass gives no interval: half-width inf (never a silent 0).
    """
    x = np.asarray(values, np.float64).ravel()
    K = x.size
    if K == 0:
        raise ValueError("from_passes: no values")
    w = np.ones(K) if weights is None else np.asarray(weights, np.float64).ravel()
    if w.shape != x.shape or np.any(w <= 0):
        raise ValueError("from_passes: one positive weight per value")
    mean = float(np.sum(w * x) / np.sum(w))
    if K < 2:
        return Interval(mean, math.inf, K, method or "one pass", level, spp)
    var = float(np.sum(w * (x - mean) ** 2) / ((K - 1) * np.sum(w)))
    return Interval(mean, t_quantile(K - 1, level) * math.sqrt(var), K,
                    method or f"batch means over {K} passes", level, spp, K - 1)


def jackknife(full: float, leave_out: Sequence[float], n_passes: int | None = None, *,
              level: float = LEVEL, spp: int | None = None, method: str | None = None) -> Interval:
    """The interval of ``full`` from its values with one group of passes left out at a time.

    var = (G - 1) / G sum (theta_(g) - mean)^2, half-width t(G - 1) sqrt(var); the value is ``full``
    (no bias correction: that is the estimator's business). A non-finite leave-out value makes the
    half-width inf.
    """
    th = np.asarray(leave_out, np.float64).ravel()
    G = th.size
    n = G if n_passes is None else int(n_passes)
    if G < 2 or not np.isfinite(th).all():
        return Interval(float(full), math.inf, n, method or "jackknife (too few groups)", level, spp)
    var = (G - 1) / G * float(np.sum((th - th.mean()) ** 2))
    return Interval(float(full), t_quantile(G - 1, level) * math.sqrt(var), n,
                    method or f"jackknife over {G} pass groups", level, spp, G - 1)


def pass_groups(n_passes: int, groups: int | None = None) -> list[np.ndarray]:
    """Indices of ``groups`` (default every pass alone) contiguous groups of passes, as equal as can be."""
    g = n_passes if groups is None else max(1, min(int(groups), n_passes))
    return [a for a in np.array_split(np.arange(n_passes), g) if a.size]


def jackknife_passes(stat: Callable[[np.ndarray], float], n_passes: int, groups: int | None = None, *,
                     level: float = LEVEL, spp: int | None = None, method: str | None = None) -> Interval:
    """Jackknife of ``stat(keep)``, ``keep`` the indices of the passes it may use (all, then all but one
    group at a time). ``stat`` recombines the kept passes itself (so paired sides keep the same ones)."""
    everything = np.arange(n_passes)
    full = stat(everything)
    gs = pass_groups(n_passes, groups)
    loo = [stat(np.setdiff1d(everything, g)) for g in gs] if len(gs) > 1 else []
    return jackknife(full, loo, n_passes, level=level, spp=spp,
                     method=method or f"jackknife over {len(gs)} groups of {n_passes} passes")


def combine(means: Sequence[np.ndarray] | np.ndarray, counts: Sequence[float], keep=None) -> np.ndarray:
    """Sample-weighted mean of the pass means ``keep`` (default all), float64.

    ``means``: the passes (a sequence of arrays), or a float64 stack (K, ...) of them made once by
    :func:`stack_passes`, which a jackknife recombining the same passes many times should pass."""
    idx = np.arange(len(means)) if keep is None else np.asarray(keep)
    n = np.asarray(counts, np.float64)[idx]
    if isinstance(means, np.ndarray):
        return np.tensordot(n, means[idx], axes=1) / n.sum()
    return np.tensordot(n, np.stack([np.asarray(means[k], np.float64) for k in idx]), axes=1) / n.sum()


def stack_passes(means: Sequence[np.ndarray], mask=None) -> np.ndarray:
    """(K, ...) float64 stack of the pass means (at the pixels ``mask`` only, when given: what the
    statistic reads, (K, M, ...)), for repeated :func:`combine` calls. The pixels are selected by
    flat index (the mask's nonzeros found once) before widening (float32 -> float64 is exact):
    converting whole images first took 4x the time."""
    if mask is None:
        return np.stack([np.asarray(m) for m in means]).astype(np.float64)
    mask = np.asarray(mask, bool)
    idx = np.flatnonzero(mask)

    def pick(x):
        x = np.asarray(x)
        return np.take(x.reshape(-1, *x.shape[mask.ndim:]), idx, axis=0)

    return np.stack([pick(m) for m in means]).astype(np.float64)
