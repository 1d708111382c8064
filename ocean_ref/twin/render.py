"""Rendering the reference of a Frame: matched (deterministic) or physical (passes with variance).

``physical`` runs ``K`` passes with sampler seeds ``pass_seed(seed, k)`` (:func:`pass_seed`: a hash of the
scene's seed and the pass number, so two seeds share no pass) and keeps the per-pixel mean and the
variance *of the mean*, estimated between passes (one-way ANOVA: with pass means x_k of n_k samples,
s^2 = sum n_k (x_k - x)^2 / (K - 1) estimates the per-sample variance, s^2 / N that of the mean, with
K - 1 degrees of freedom). That is what a per-pixel z/t-test needs (the Mitsuba 3 render tests' z-test,
``src/render/tests/test_render.py``). Mitsuba's ``moment`` integrator was not used: its second moments
come in XYZ, from which the RGB variance cannot be recovered.

``matched`` evaluates the real-time shading contract (:mod:`ocean_ref.twin.shading`) once at the exact
pixel centres: variance 0, bit-identical across runs.
"""

from __future__ import annotations

import sys
import time
from dataclasses import dataclass, field

import numpy as np

from ..errors import RenderError, UsageError
from ..variant import set_variant
from . import shading
from .physical import PhysicalScene
from .scene import GeometryScene

MODES = ("matched", "physical")
DEFAULT_PASS_COUNT = 16


@dataclass(frozen=True, eq=False)
class Reference:
    """A reference image with its layers (float32, row 0 = top).

    ``layers``: ``RGB`` and ``variance`` (H, W, 3; the variance of the mean per channel), ``P``, ``N``
    (H, W, 3), ``distance`` (|P - E|), ``foam`` (the foam weight), ``mask`` (1 water, 0 sky) and, in
    matched mode, ``fresnel`` and ``fog``. The geometric layers are pixel-centre values in both modes.
    """

    layers: dict[str, np.ndarray]
    mode: str
    spp: int
    seed: int
    variant: str
    passes: int
    dof: int  # degrees of freedom of the variance estimate (passes - 1; 0 = exact/unknown)
    metadata: dict = field(default_factory=dict)
    timings: dict = field(default_factory=dict)
    pass_means: tuple = ()  # per-pass (H, W, 3) means, with ``keep_passes=True`` (physical mode)
    pass_counts: tuple = ()  # samples of each pass

    @property
    def rgb(self) -> np.ndarray:
        return self.layers["RGB"]

    @property
    def variance(self) -> np.ndarray:
        return self.layers["variance"]


def _versions() -> dict:
    from ..provenance import package_versions

    return package_versions(("mitsuba", "drjit", "numpy"))


def pass_seed(seed: int, k: int) -> int:
    """The sampler seed of pass ``k`` of a render with base seed ``seed``: a 32-bit hash of both.

    ``seed + k`` would make seed 1's pass k seed 0's pass k + 1 (renders with "different" seeds sharing
    all but one pass, so their errors are not independent). The pair (seed, k) is packed into 64 bits
    and mixed with the SplitMix64 finaliser (Steele, Lea & Flood 2014), whose output bits depend on
    every input bit; the top 32 bits are the seed. Passes of seeds 0 and 1 (and of any two seeds the
    tests check) do not collide.
    """
    m = (1 << 64) - 1
    x = ((int(seed) & 0xFFFFFFFF) << 32 | (int(k) & 0xFFFFFFFF)) & m
    x = (x + 0x9E3779B97F4A7C15) & m
    x = ((x ^ (x >> 30)) * 0xBF58476D1CE4E5B9) & m
    x = ((x ^ (x >> 27)) * 0x94D049BB133111EB) & m
    x ^= x >> 31
    return int(x >> 32)


def pass_plan(spp: int, passes: int | None = None) -> list[int]:
    """Samples per pass: ``passes`` (default min(spp, 16)) passes, as equal as possible, summing to spp."""
    if spp < 1:
        raise UsageError(f"spp must be >= 1 (got {spp})")
    k = min(spp, DEFAULT_PASS_COUNT if passes is None else int(passes))
    if k < 1:
        raise UsageError(f"passes must be >= 1 (got {passes})")
    base, extra = divmod(spp, k)
    return [base + (1 if i < extra else 0) for i in range(k)]


class PassStats:
    """Running sample-weighted mean of pass means and their weighted sum of squared deviations.

    West's update (1979, Commun. ACM 22(9) 532): with the pass mean x of n samples, N <- N + n,
    delta = x - mean, mean <- mean + (n / N) delta, S <- S + n delta (x - mean), so S = sum n_k (x_k -
    mean)^2 without keeping the passes: two float64 images whatever the number of passes.
    """

    def __init__(self) -> None:
        self.n, self.k = 0.0, 0
        self.mean: np.ndarray | None = None
        self.s: np.ndarray | None = None

    def add(self, x: np.ndarray, n: int) -> None:
        x = np.asarray(x, np.float64)
        self.k += 1
        self.n += float(n)
        if self.mean is None:
            self.mean, self.s = x.copy(), np.zeros_like(x)
            return
        delta = x - self.mean
        self.mean += delta * (float(n) / self.n)
        x -= self.mean  # x - new mean, in place (x is a float64 copy or the caller's float64 array)
        delta *= x
        delta *= float(n)
        self.s += delta

    def result(self) -> tuple[np.ndarray, np.ndarray]:
        """The mean and the between-pass variance of that mean (+inf with one pass), float32."""
        mean = self.mean.astype(np.float32)
        if self.k < 2:
            return mean, np.full(mean.shape, np.inf, np.float32)
        return mean, (self.s / ((self.k - 1) * self.n)).astype(np.float32)


def combine_passes(means: list[np.ndarray], counts: list[int]) -> tuple[np.ndarray, np.ndarray]:
    """Sample-weighted mean and the between-pass estimate of the variance of that mean (see module doc).

    One pass gives no estimate: the variance is +inf there (never a silent 0 or NaN). Accumulated pass
    by pass (:class:`PassStats`), never stacked.
    """
    acc = PassStats()
    for m, n in zip(means, counts, strict=True):
        acc.add(np.array(m, np.float64), n)
    return acc.result()


class Twin:
    """The Mitsuba twin of a sequence of Frames: scenes are built once and updated in place."""

    def __init__(self, variant: str = "auto", sampler: str = "independent"):
        self.mi, self.variant, self.variant_message = set_variant(variant)
        self.sampler = sampler  # Mitsuba sampler plugin of the physical passes (each pass: its own seed)
        self.geometry: GeometryScene | None = None
        self.physical: PhysicalScene | None = None

    def _activate(self):
        if self.mi.variant() != self.variant:
            self.mi.set_variant(self.variant)

    def _geometry(self, frame) -> tuple[GeometryScene, bool]:
        if self.geometry is None:
            self.geometry = GeometryScene(self.mi, frame)
            return self.geometry, False
        return self.geometry, self.geometry.update(frame)

    def render(self, frame, mode: str | None = None, spp: int | None = None, seed: int | None = None,
               progress: bool = True, passes: int | None = None, keep_passes: bool = False,
               first_pass: int = 0, clear_water: bool = False, without_sun: bool = False) -> Reference:
        """Render ``frame``; ``mode``/``spp``/``seed`` default to ``frame.scene.reference``.

        ``keep_passes`` keeps the per-pass means (pass k drawn with ``pass_seed(seed, k)``), e.g. for
        paired comparisons of two configurations rendered with common random numbers.
        ``first_pass``: the number of the first pass (more passes of an earlier render continue its
        sequence: ``first_pass`` = the passes it has).
        ``clear_water``: with ``deep_model = 'emitter'``, render through a clear water medium by
        ``volpath`` (same expectation; pairs with a ``medium`` render by common random numbers, see
        :data:`~ocean_ref.twin.physical.CLEAR_WATER_SIGMA_T`). ``without_sun``: the sky without its
        sun and no sun emitter (:func:`realtime.sun.sky_without_sun`).
        """
        ref = frame.scene.reference
        mode = ref.mode if mode is None else mode
        if mode not in MODES:
            raise UsageError(f"unknown reference mode {mode!r}; allowed: {', '.join(MODES)}")
        spp = int(ref.spp if spp is None else spp)
        seed = int(ref.seed if seed is None else seed)
        self._activate()
        timings: dict[str, float] = {}
        t0 = time.perf_counter()
        geo, reused = self._geometry(frame)
        hits = geo.hits()
        timings["geometry_s"] = time.perf_counter() - t0
        # the contract layers at the pixel centres (the matched image, and the AOVs of both modes)
        t1 = time.perf_counter()
        layers = shading.shade(frame, hits)
        timings["shade_s"] = time.perf_counter() - t1
        H, W = hits.shape
        if mode == "matched":
            layers["variance"] = np.zeros((H, W, 3), np.float32)
            plan, dof = [1], 0
            timings["build_s"], timings["render_s"] = 0.0, timings["shade_s"]
        else:
            plan = pass_plan(spp, passes)
            t2 = time.perf_counter()
            opts = {"clear_water": bool(clear_water), "without_sun": bool(without_sun)}
            if self.physical is None or any(getattr(self.physical, k) != v for k, v in opts.items()):
                self.physical = PhysicalScene(self.mi, frame, sampler=self.sampler, **opts)
            else:
                reused = self.physical.update(frame)
            timings["build_s"] = time.perf_counter() - t2
            t3 = time.perf_counter()
            means, acc = [], PassStats()  # the passes are kept only on request (keep_passes)
            bar = _progress(progress, len(plan), f"physical {W}x{H} {spp} spp")
            try:
                for k, n in enumerate(plan):
                    m = self.physical.render_pass(n, pass_seed(seed, first_pass + k))
                    acc.add(np.array(m, np.float64), n)
                    if keep_passes:
                        means.append(m)
                    bar.advance()
            finally:
                bar.close()
            timings["render_s"] = time.perf_counter() - t3
            rgb, var = acc.result()
            if not np.isfinite(rgb).all():
                bad = int((~np.isfinite(rgb)).any(-1).sum())
                raise RenderError(f"physical render produced {bad} non-finite pixels")
            layers["RGB"] = rgb
            layers["variance"] = var
            for k in ("fresnel", "fog"):
                layers.pop(k, None)  # properties of the real-time model only
            layers["foam"] = _physical_foam_layer(frame, hits)
            dof = len(plan) - 1
        meta = {"scene": frame.scene.name, "scene_digest": frame.scene.digest(), "mode": mode,
                "spp": spp if mode == "physical" else 1, "seed": seed, "passes": len(plan),
                "variant": self.variant, "time": frame.time, "strategy": frame.strategy,
                "size": [W, H], "scene_updated_in_place": bool(reused), "versions": _versions()}
        if mode == "physical":
            meta["deep_model"] = frame.scene.reference.deep_model
            meta["max_depth"] = frame.scene.reference.max_depth
        kept = (tuple(means), tuple(plan)) if keep_passes and mode == "physical" else ((), ())
        return Reference(layers=layers, mode=mode, spp=meta["spp"], seed=seed, variant=self.variant,
                         passes=len(plan), dof=dof, metadata=meta, timings=timings, pass_means=kept[0],
                         pass_counts=kept[1])


def _physical_foam_layer(frame, hits) -> np.ndarray:
    """The physical foam weight at the pixel centres: foam_tex(uv) * (1 - foamFactor), clipped."""
    out = np.zeros(hits.shape, np.float32)
    if frame.shading.foam == "off" or not hits.mask.any():
        return out
    ff = shading.interpolate(shading.foam_factor_per_vertex(frame), frame.indices, hits.prim, hits.bary)
    uv = shading.interpolate(frame.uvs, frame.indices, hits.prim, hits.bary)
    tex = shading.sample_bilinear_repeat(frame.foam_texture, uv)
    out[hits.mask] = np.clip(tex * np.clip(1.0 - ff, 0.0, 1.0), 0.0, 1.0)
    return out


class _progress:
    """A rich progress bar on stderr (or nothing)."""

    def __init__(self, enabled: bool, total: int, label: str):
        self.p = None
        if enabled and total > 1:
            from rich.console import Console
            from rich.progress import BarColumn, Progress, TextColumn, TimeElapsedColumn

            self.p = Progress(TextColumn(label), BarColumn(),
                              TextColumn("{task.completed}/{task.total} passes"), TimeElapsedColumn(),
                              console=Console(file=sys.stderr), transient=True)
            self.p.start()
            self.task = self.p.add_task(label, total=total)

    def advance(self) -> None:
        if self.p is not None:
            self.p.advance(self.task)

    def close(self) -> None:
        if self.p is not None:
            self.p.stop()


def render_reference(frame, mode: str | None = None, spp: int | None = None, seed: int | None = None,
                     variant: str = "auto", progress: bool = True, passes: int | None = None,
                     keep_passes: bool = False) -> Reference:
    """Render the Mitsuba reference of ``frame``.

    Parameters
    ----------
    frame : realtime.frame.Frame
    mode : {'matched', 'physical'}, optional
        Default ``frame.scene.reference.mode``.
    spp, seed : int, optional
        Samples per pixel and base sampler seed (pass k uses ``pass_seed(seed, k)``); default from the
        scene.
    variant : str
        'auto' or a Mitsuba variant name (:func:`ocean_ref.variant.choose_variant`).
    progress : bool
        Show a progress bar on stderr.
    passes : int, optional
        Number of passes for the variance estimate (default min(spp, 16)).
    keep_passes : bool
        Keep the per-pass means in ``Reference.pass_means`` (physical mode).

    Raises
    ------
    VariantError, RenderError, UsageError
    """
    return Twin(variant).render(frame, mode, spp, seed, progress=progress, passes=passes,
                                keep_passes=keep_passes)
