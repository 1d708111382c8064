"""What every experiment shares: the all-exact base shading, the render cache, and the result records.

An experiment isolates one real-time shortcut. It starts from the **base** shading, in which every
switchable term is exact or absent (Fresnel exact, no foam, no fog, no Phong highlight), and switches
only the term under study on both sides: the real-time renderer gets the shortcut, the reference gets
the exact or physical term. Everything else is the same Frame (one mesh, one sky, one camera:
:meth:`realtime.frame.Frame.with_scene` never moves the geometry), so the difference is the price of
that one term. The ``control`` experiment compares the two renderers in the base shading itself: it
must be ~0, or no other number of the report can be trusted.
"""

from __future__ import annotations

import dataclasses
import sys
import time
from dataclasses import dataclass, field

import numpy as np

from realtime.shading_terms import BASE

# BASE: every switch of the shading contract in its exact (or absent) state, the common starting point
# (declared with the terms, in realtime.shading_terms).


def with_base(**changes) -> dict:
    """The base shading with ``changes`` (``section__key=value``) on top: one term switched."""
    return {**BASE, **changes}


def _key(values: dict) -> tuple:
    return tuple(sorted(values.items()))


@dataclass
class Timings:
    """Wall-clock seconds of each stage of a compare (the benchmark reports these)."""

    frame: float = 0.0
    realtime: float = 0.0
    reference: float = 0.0
    metrics: float = 0.0
    report: float = 0.0
    realtime_renders: int = 0
    reference_renders: int = 0
    converged: float = 0.0  # seconds from the start of the compare to the end of its convergence loop
    wall: float = 0.0  # seconds of the whole compare

    def to_dict(self) -> dict:
        d = dict(self.__dict__)
        d["total"] = self.frame + self.realtime + self.reference + self.metrics + self.report
        return d


class Renders:
    """One Frame and every render an experiment asks for, each made once and cached.

    Physical renders come in passes: the first :attr:`plan` (``pass_plan(spp)``, 16 passes for spp >=
    16), then passes of ``plan[0]`` samples each. :attr:`passes` says how many of them
    :meth:`reference` returns; the compare's convergence loop (:mod:`.measure`) raises it for the
    experiment it refines, and the cached render is extended by the missing passes (pass ``k`` of every
    configuration drawn with the same sampler seed ``pass_seed(seed, k)``, so two configurations stay
    paired pass by pass at any count).

    Parameters
    ----------
    scene : realtime.scene.Scene
        The scene as the user gave it (its own switches are the "as configured" renders).
    size : (int, int)
        Image size (W, H).
    time : float
        Simulation time of the Frame (s).
    spp : int
        Samples per pixel of the physical reference's first passes.
    progress : bool
        Progress lines on stderr.
    variant : str
        Mitsuba variant request (``ocean_ref.variant.choose_variant``).
    sampler : str
        Mitsuba sampler plugin of the physical passes (``independent``; ``ocean-ref bench compare``
        measures the others).
    """

    def __init__(self, scene, size: tuple[int, int], time_s: float, spp: int, *, progress: bool = True,
                 variant: str = "auto", timings: Timings | None = None, sampler: str = "independent"):
        from realtime.ocean import build_frame

        from ..twin.render import pass_plan

        self.scene = scene
        self.size = (int(size[0]), int(size[1]))
        self.spp = int(spp)
        self.plan = tuple(pass_plan(self.spp))
        self.passes = len(self.plan)
        self.seed = int(scene.reference.seed)
        self.progress = progress
        self.variant = variant
        self.sampler = sampler
        self.timings = timings or Timings()
        t0 = time.perf_counter()
        self.frame = build_frame(scene, t=time_s, size=self.size)
        self.timings.frame += time.perf_counter() - t0
        self._gl: dict = {}
        self._ref: dict = {}
        self._twin = None
        # what an experiment derives from these renders and keeps across the convergence loop's runs
        # (e.g. the reflection lookup's per-pass footprint samples), by experiment name
        self.memo: dict = {}

    def pass_counts(self, passes: int) -> tuple[int, ...]:
        """Samples of each of the first ``passes`` passes (the plan, then passes of ``plan[0]``)."""
        n = int(passes)
        return self.plan[:n] + (self.plan[0],) * max(0, n - len(self.plan))

    @property
    def twin(self):
        """The Mitsuba twin behind the reference renders (its geometry holds the current Frame's mesh
        once a reference was rendered), e.g. for ray tests against the water."""
        if self._twin is None:
            from ..twin.render import Twin

            self._twin = Twin(self.variant, sampler=self.sampler)
        return self._twin

    def say(self, msg: str) -> None:
        if self.progress:
            print(f"ocean-ref compare: {msg}", file=sys.stderr, flush=True)

    def _normal(self, values: dict) -> dict:
        """``values`` without the entries the scene already has (so equal renders share one cache slot)."""
        out = {}
        for k, v in values.items():
            section, key = k.split("__", 1)
            cur = getattr(getattr(self.scene, section), key)
            if cur != v and not (isinstance(v, list) and tuple(v) == cur):
                out[k] = v
        return out

    def frame_with(self, values: dict):
        """The Frame with other scene values (validated by the scene model)."""
        return self.frame.with_scene(self.scene.with_values(**values)) if values else self.frame

    def realtime(self, *, without_sun: bool = False, **values):
        """The real-time (GL) render with the scene's values changed by ``values`` (``section__key``);
        ``without_sun``: under the sky without its sun (:func:`realtime.sun.sky_without_sun`)."""
        values = self._normal(values)
        k = _key(values) + ((("without_sun", True),) if without_sun else ())
        if k not in self._gl:
            from realtime.capture import capture

            what = ", ".join(f"{a.split('__')[-1]}={b}" for a, b in k) or "as configured"
            self.say(f"real-time render {what}")
            t0 = time.perf_counter()
            frame = self.frame_with(values)
            if without_sun:
                from realtime.sun import sky_without_sun

                sky = sky_without_sun(frame.scene, frame.environment)[0]
                frame = dataclasses.replace(frame, environment=sky)
            self._gl[k] = capture(frame, supersample=1)
            self.timings.realtime += time.perf_counter() - t0
            self.timings.realtime_renders += 1
        return self._gl[k]

    def reference(self, mode: str, *, clear_water: bool = False, without_sun: bool = False, **values):
        """The Mitsuba twin's render in ``mode`` (matched: pixel centres, deterministic; physical: passes).

        A physical render has exactly :attr:`passes` passes (``Reference.pass_means`` and
        ``pass_counts``); pass ``k`` of every configuration is drawn with the same sampler seed
        (common random numbers), so the variance of a *difference* of two renders is estimated from
        the paired passes (:func:`paired_variance`), which includes their covariance, instead of
        summing two variances as if the renders were independent. ``clear_water`` (physical, deep
        model emitter): rendered through a clear water medium so that it pairs with a medium render;
        ``without_sun`` (physical): under the sky without its sun, with no sun emitter
        (:meth:`ocean_ref.twin.render.Twin.render`).
        """
        values = self._normal(values)
        opts = {"clear_water": bool(clear_water), "without_sun": bool(without_sun)}
        k = (mode, *_key(values)) + tuple((o, True) for o, on in opts.items() if on)
        what = ", ".join(f"{a.split('__')[1]}={b}" for a, b in _key(values)) or "as configured"
        if mode == "matched":
            if k not in self._ref:
                self.say(f"reference render (matched) {what}")
                t0 = time.perf_counter()
                self._ref[k] = self.twin.render(self.frame_with(values), mode="matched", progress=False)
                self.timings.reference += time.perf_counter() - t0
                self.timings.reference_renders += 1
            return self._ref[k]
        have = self._ref.get(k)
        k0 = 0 if have is None else len(have.pass_counts)
        if k0 < self.passes:
            counts = self.pass_counts(self.passes)[k0:]
            self.say(f"reference render (physical, {sum(counts)} spp in passes {k0}..{self.passes - 1}) "
                     f"{what}")
            t0 = time.perf_counter()
            # passes of one size are rendered together (the plan's first passes may differ by one sample)
            for n in sorted(set(counts), reverse=True):
                m = sum(1 for c in counts if c == n)
                r = self.twin.render(self.frame_with(values), mode="physical", spp=n * m, passes=m,
                                         seed=self.seed, progress=False, keep_passes=True,
                                         first_pass=k0, **opts)
                have = r if have is None else _with_passes(have, (*have.pass_means, *r.pass_means),
                                                            (*have.pass_counts, *r.pass_counts))
                k0 += m
            self._ref[k] = have
            self.timings.reference += time.perf_counter() - t0
            self.timings.reference_renders += 1
        return have if len(have.pass_counts) == self.passes else _with_passes(
            have, have.pass_means[:self.passes], have.pass_counts[:self.passes])


def _with_passes(ref, means: tuple, counts: tuple):
    """``ref`` (a physical Reference) made of the passes ``means`` with ``counts`` samples each."""
    from ..twin.render import combine_passes

    rgb, var = combine_passes(list(means), list(counts))
    return dataclasses.replace(ref, layers={**ref.layers, "RGB": rgb, "variance": var}, spp=sum(counts),
                               passes=len(counts), dof=len(counts) - 1, pass_means=tuple(means),
                               pass_counts=tuple(counts))


@dataclass(frozen=True, eq=False)
class Passes:
    """The independent passes behind a comparison: per-pass test and reference images, paired by seed.

    ``test`` is None when the test image is deterministic (a GL render); otherwise pass ``k`` of both
    sides was drawn with the same sampler seed (common random numbers), and every statistic of the
    comparison is recomputed from the same passes on both sides (:mod:`ocean_ref.metrics.passes`).
    """

    test: tuple | None  # per-pass (H, W, 3) test images, or None (deterministic test)
    reference: tuple  # per-pass (H, W, 3) reference images
    counts: tuple  # samples of each pass

    def __post_init__(self):
        if self.test is not None and len(self.test) != len(self.reference):
            raise ValueError(f"paired passes: {len(self.test)} test passes, {len(self.reference)} reference")
        if len(self.counts) != len(self.reference):
            raise ValueError("one sample count per pass")

    @property
    def n(self) -> int:
        return len(self.counts)

    @property
    def spp(self) -> int:
        return int(sum(self.counts))

    def variance(self) -> np.ndarray:
        """Variance of the mean of test - reference (paired passes; the reference's alone for a
        deterministic test)."""
        from ..twin.render import combine_passes

        if self.test is None:
            return combine_passes(list(self.reference), list(self.counts))[1]
        return paired_variance(self.test, self.reference, self.counts)


def paired(test_ref, ref, op=None) -> Passes:
    """The :class:`Passes` of a comparison of two physical renders (``op`` maps each test pass)."""
    # float32 like the passes themselves (128 passes of a 640x360 image: 350 MB per side)
    t = test_ref.pass_means if op is None else tuple(np.asarray(op(m), np.float32) for m in test_ref.pass_means)
    if test_ref.pass_counts != ref.pass_counts:
        raise ValueError(f"unpaired renders: passes {test_ref.pass_counts} vs {ref.pass_counts}")
    return Passes(tuple(t), tuple(ref.pass_means), tuple(ref.pass_counts))


def against(ref) -> Passes:
    """The :class:`Passes` of a deterministic test image against the physical render ``ref``."""
    return Passes(None, tuple(ref.pass_means), tuple(ref.pass_counts))


def paired_variance(test_passes, ref_passes, counts) -> np.ndarray:
    """Variance of the mean of ``test - reference`` from paired passes (same seed per pass on both sides).

    With pass means ``d_k = t_k - r_k`` of ``n_k`` samples, the between-pass estimate
    ``sum n_k (d_k - d)^2 / ((K - 1) N)`` (as the twin's :func:`~ocean_ref.twin.render.combine_passes`)
    includes the covariance of the two sides (positive where common random numbers make the two
    renders take the same paths).
    """
    from ..twin.render import combine_passes

    d = [np.asarray(t, np.float64) - np.asarray(r, np.float64) for t, r in zip(test_passes, ref_passes,
                                                                                strict=True)]
    return combine_passes(d, counts)[1]


def water_mask(*results) -> np.ndarray:
    """Pixels that show water in every given render (their ``mask`` layers > 0.5)."""
    m = None
    for r in results:
        w = np.asarray(r.layers["mask"]) > 0.5
        m = w if m is None else (m & w)
    return m


@dataclass
class Comparison:
    """One test image against one reference image over a set of pixels."""

    label: str  # e.g. "power p=5 vs exact"
    test: np.ndarray  # (H, W, 3) linear radiance
    reference: np.ndarray  # (H, W, 3)
    variance: np.ndarray | None  # variance of (test - reference) from the noisy side(s), or None
    mask: np.ndarray  # (H, W) bool: the pixels the metrics count
    metrics: dict = field(default_factory=dict)
    bands: list = field(default_factory=list)
    noise_sigma: float | None = None  # mean sqrt(variance) over the mask: the noise floor of the MAE
    passes: Passes | None = None  # the independent passes behind test and reference (None: exact)
    intervals: dict = field(default_factory=dict)  # metric -> metrics.intervals.Interval (headline)

    def __post_init__(self):
        if self.variance is None and self.passes is not None:
            self.variance = self.passes.variance()

    @property
    def noise_ok(self) -> bool | None:
        """True when the reference noise is below the error this comparison reports (None: no noise)."""
        if self.noise_sigma is None or "mae" not in self.metrics:
            return None
        return bool(self.noise_sigma < self.metrics["mae"])


@dataclass
class Figure:
    name: str  # file stem, e.g. "fresnel_curves"
    png: bytes
    caption: str


@dataclass
class ExperimentResult:
    """What one experiment found: its comparisons (the first is the headline) and its own numbers."""

    name: str
    isolates: str  # one line: which term, what against what
    test_label: str
    reference_label: str
    comparisons: list[Comparison]
    numbers: dict = field(default_factory=dict)  # experiment-specific analyses (JSON-able)
    figures: list[Figure] = field(default_factory=list)
    layers: dict = field(default_factory=dict)  # extra per-pixel layers for the experiment's EXR
    notes: list[str] = field(default_factory=list)
    distance: np.ndarray | None = None  # (H, W) per-pixel distance for band tables
    incidence_deg: np.ndarray | None = None  # (H, W) incidence angle for band tables

    @property
    def headline(self) -> Comparison:
        return self.comparisons[0]
