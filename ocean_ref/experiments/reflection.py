"""Reflection: the real-time single-bounce environment lookup against traced inter-reflections.

The real-time shader reflects the view ray about the normal and reads the sky there,
``F env(reflect(I, N))``: a reflection that points below the horizon reads the sky map's lower
hemisphere, and one that runs into the next wave still reads the sky (wave-to-wave occlusion is
ignored). The physical twin traces the reflected ray: where it meets another wave it sees that wave
(its own reflection of the sky, its transmitted deep colour).

**Why both sides are physical renders.** The declared term is the path depth of the reference
(``reference.max_depth``). The reference is the physical twin in the base shading (exact Fresnel, the
deep-water emitter ``C eta^2`` that gives exactly ``(1 - F) C``, no foam, fog or highlight) traced
with the scene's ``max_depth`` (at least 3: one inter-reflection). The test is the same render limited
to ``max_depth = 2`` (camera -> water -> what the reflected or refracted ray meets: one bounce off
the water), plus what the real-time lookup has and that render lacks: where the reflected ray, spawned
from the surface as Mitsuba spawns it, meets something instead of the sky, the single-bounce render
gets ``F X`` (``X`` = 0 for another wave, which emits nothing, ``C eta^2`` for the deep emitter when
the reflection points into the surface itself, possible with interpolated or bump-mapped normals) and
the shader gets ``F env(R)``; so each pass of the test adds ``F (env(R) - X)`` averaged over
:data:`SUBSAMPLES_PER_PASS` jittered positions in each pixel (the box filter's footprint; ``R``, ``N``
and ``F`` from the shading contract, as the matched reference computes them at pixel centres). Both
sides are drawn with the same pass seeds (common random numbers), the same pixel footprint, normal
map and sky lookup, so their difference is the inter-reflection term alone and is 0 in expectation
wherever the reflection reaches the sky. Comparing the matched image (pixel centres) with the traced
one instead would add the footprint average to the price.

**Which pixels.** Per pixel, the share of its footprint samples whose reflection points below the
horizon (``R_y < 0``: the real-time lookup reads the sky map's lower hemisphere), whose spawned
reflection meets a wave (occluded) and whose reflection points into the surface (``R . N_g < 0``);
a pixel counts in a class when most of its samples do, and among the *shortcut* pixels when any
does (the others are *exact*: there the test is the reference's own estimator). A reflection below
the horizon that no wave occludes reads the lower hemisphere on *both* sides (the twin's sea ends at
the mesh edge), so only the occluded ones differ. The low camera over Perlin waves is where these
pixels matter.

**Passes.** Each pass of the test is the single-bounce render's pass plus that pass's own footprint
samples (drawn from ``(pass_seed(seed, k), FOOTPRINT_STREAM)`` and kept in ``Renders.memo``), paired
with the traced render's pass of the same seed: the headline ``rmse_unbiased`` and its interval come
from these passes, and the compare's convergence loop extends both sides as for every path-traced
experiment.
"""

from __future__ import annotations

import time
from dataclasses import dataclass

import numpy as np

from realtime.shading_terms import FRESNEL

from .base import BASE, Comparison, ExperimentResult, Passes, Renders, water_mask, with_base
from .registry import Experiment, register

SINGLE_BOUNCE_DEPTH = 2  # Mitsuba's max_depth of camera -> water -> what the next ray meets
MIN_TRACED_DEPTH = 3  # at least one wave-to-wave inter-reflection on the traced side
SUBSAMPLES_PER_PASS = 1  # jittered footprint positions of the lookup per reference pass (16 passes: 16)
FOOTPRINT_STREAM = 0x7EF1EC7  # the footprint samples' random stream beside the pass's sampler seed


def reflection_rays(P: np.ndarray, N: np.ndarray, eye) -> tuple[np.ndarray, np.ndarray]:
    """``R = I - 2 (N.I) N`` with ``I = normalize(P - eye)`` per point (the shader's reflect(I, N))."""
    I = np.asarray(P, np.float64) - np.asarray(eye, np.float64)
    I /= np.maximum(np.linalg.norm(I, axis=-1, keepdims=True), 1e-30)
    n = np.asarray(N, np.float64)
    n = n / np.maximum(np.linalg.norm(n, axis=-1, keepdims=True), 1e-30)
    return I - 2.0 * np.sum(n * I, -1, keepdims=True) * n, I


@dataclass
class Footprint:
    """Per pixel (H, W): the mean lookup correction ``F (env(R) - X)`` (H, W, 3) of one pass's samples
    and the counts of samples on water, below the horizon, occluded by a wave, into the surface."""

    correction: np.ndarray
    water: np.ndarray
    below: np.ndarray
    occluded: np.ndarray
    into_surface: np.ndarray


def footprint_samples(mi, scene, frame, n: int, rng) -> Footprint:
    """``n`` jittered camera rays per pixel through ``scene`` (the Mitsuba scene of the twin's physical
    mode for ``frame``: water, deep emitter and, with the sun separated, its far sphere, which counts as
    sky): the correction the real-time lookup adds, and the pixel classes. ``frame`` is the Frame in
    the base shading (its Fresnel term is the exact one the renders use).
    """
    from ..twin.physical import SUN_DISTANCE
    from ..twin.scene import barycentrics_on_rays
    from ..twin.shading import interpolate, shading_normals

    W, H = frame.camera.width, frame.camera.height
    E = np.asarray(frame.camera.eye, np.float64)
    C_emit = np.asarray(frame.water.deep_colour, np.float64) * float(frame.water.ior) ** 2
    out = Footprint(np.zeros((H * W, 3)), *(np.zeros(H * W) for _ in range(4)))
    yy, xx = (a.ravel() for a in np.mgrid[0:H, 0:W])
    sensor = scene.sensors()[0]
    for _ in range(int(n)):
        jx, jy = rng.random(H * W), rng.random(H * W)
        pos = mi.Point2f(((xx + jx) / W).astype(np.float32), ((yy + jy) / H).astype(np.float32))
        ray, _ = sensor.sample_ray(0.0, 0.5, pos, mi.Point2f(0.5, 0.5))
        si = scene.ray_intersect(ray)
        on = np.array(si.is_valid()) & ~np.array(si.shape.is_emitter())  # the camera ray meets the water
        if not on.any():
            continue
        view = np.array(ray.d, np.float64).reshape(3, -1).T
        view /= np.linalg.norm(view, axis=1, keepdims=True)
        prim = np.array(si.prim_index, np.int64)[on]
        bary = barycentrics_on_rays(E, view[on], prim, frame.positions, frame.indices)
        P = interpolate(frame.positions, frame.indices, prim, bary)
        Nsh = shading_normals(frame, prim, bary, interpolate(frame.uvs, frame.indices, prim, bary))
        R, I = reflection_rays(P, Nsh, E)
        F = FRESNEL.on(frame, np.maximum(-np.einsum("ij,ij->i", I, Nsh), 0.0))
        Rall = np.zeros((H * W, 3), np.float32)
        Rall[on] = R
        # spawned as the path tracer spawns it: offset along the geometric normal to R's side
        hit = scene.ray_intersect(si.spawn_ray(mi.Vector3f(Rall[:, 0], Rall[:, 1], Rall[:, 2])))
        # the separated sun's far sphere is the sky, seen alike by the lookup and the render
        met = (np.array(hit.is_valid()) & ~(np.array(hit.t) > 0.5 * SUN_DISTANCE))[on]
        emitter = np.array(hit.shape.is_emitter())[on] & met
        corr = np.zeros((len(R), 3))
        corr[met] = F[met, None] * (frame.environment.lookup(R[met]) - np.where(emitter[met, None], C_emit, 0.0))
        ng = np.array(si.n, np.float64).reshape(3, -1).T[on]
        out.correction[on] += corr / n
        out.water[on] += 1
        out.below[on] += R[:, 1] < 0.0
        out.occluded[on] += met & ~emitter
        out.into_surface[on] += np.einsum("ij,ij->i", R, ng) < 0.0
    return Footprint(*(a.reshape(H, W, *a.shape[1:]) for a in (out.correction, out.water, out.below,
                                                                 out.occluded, out.into_surface)))


def _g(x) -> str:
    return "-" if x is None else f"{x:.3g}"


def run(r: Renders) -> ExperimentResult:
    sc = r.scene
    depth = max(int(sc.reference.max_depth), MIN_TRACED_DEPTH)
    traced = r.reference("physical", **with_base(reference__max_depth=depth))
    single = r.reference("physical", **with_base(reference__max_depth=SINGLE_BOUNCE_DEPTH))
    matched = r.reference("matched", **BASE)
    water = water_mask(traced, single, matched)

    # per pass k of the single-bounce render, its own footprint samples of the lookup correction (so the
    # correction's sampling noise is in the paired passes' variance), drawn from (pass_seed(seed, k),
    # FOOTPRINT_STREAM): a pass's samples do not depend on how many passes the convergence loop asks
    # for, and those already drawn are kept with the renders
    from ..twin.physical import PhysicalScene
    from ..twin.render import combine_passes, pass_seed

    memo = r.memo.setdefault("reflection", {"samples": []})
    if "scene" not in memo:
        base_frame = r.frame_with(BASE)
        memo["frame"] = base_frame
        memo["scene"] = PhysicalScene(r.twin.mi, base_frame).scene  # the geometry of both renders (no fog)
    samples = memo["samples"]
    seed = int(sc.reference.seed)
    t0 = time.perf_counter()
    while len(samples) < len(single.pass_counts):
        rng = np.random.default_rng([pass_seed(seed, len(samples)), FOOTPRINT_STREAM])
        samples.append(footprint_samples(r.twin.mi, memo["scene"], memo["frame"], SUBSAMPLES_PER_PASS, rng))
    # the footprint rays are traced by the twin, pass by pass: their time is the renders' (so the
    # convergence loop's seconds per pass include them: 0.43 s a pass at 640x360, twice the renders')
    r.timings.reference += time.perf_counter() - t0
    samples = samples[:len(single.pass_counts)]
    test_passes = tuple(np.asarray(np.asarray(m, np.float64) + s_.correction, np.float32)
                        for m, s_ in zip(single.pass_means, samples, strict=True))
    test = combine_passes(list(test_passes), single.pass_counts)[0]  # as the twin combines the reference's
    passes = Passes(test_passes, tuple(traced.pass_means), tuple(single.pass_counts))
    n_on = sum(s_.water for s_ in samples)

    def share(name):  # the pixels most of whose footprint samples are in the class
        return water & (sum(getattr(s_, name) for s_ in samples) > 0.5 * np.maximum(n_on, 1))

    below, occ, into = share("below"), share("occluded"), share("into_surface")
    d = np.asarray(matched.layers["distance"], np.float64)
    # any footprint sample whose lookup is not the sky the reflection reaches (or reads below the horizon)
    shortcut = water & (sum(s_.below + s_.occluded + s_.into_surface for s_ in samples) > 0)
    exact = water & ~shortcut
    comps = [
        Comparison("single-bounce environment lookup vs traced inter-reflections", test, traced.rgb, None, water,
                   passes=passes),
    ]
    var = comps[0].variance  # of test - reference, from the paired passes
    comps += [
        Comparison("where some reflection of the footprint is occluded, into the surface or below the "
                   "horizon", test, traced.rgb, var, shortcut, passes=passes),
        Comparison("where the lookup is exact (every reflection of the footprint reaches the sky above the "
                   "horizon)", test, traced.rgb, var, exact, passes=passes),
    ]

    def mae(mask):
        return float(np.mean(np.abs(test - np.asarray(traced.rgb))[mask])) if mask.any() else None

    n_water = int(water.sum())
    numbers = {
        "traced_max_depth": depth, "single_bounce_max_depth": SINGLE_BOUNCE_DEPTH,
        "water_pixels": n_water,
        "below_horizon_pixels": int(below.sum()), "occluded_pixels": int(occ.sum()),
        "below_horizon_and_occluded_pixels": int((below & occ).sum()),
        "into_surface_pixels": int(into.sum()),
        "footprint_samples_per_pixel": int(SUBSAMPLES_PER_PASS * len(samples)),
        "shortcut_pixels": int(shortcut.sum()),
        "shortcut_fraction": float(shortcut.sum() / n_water) if n_water else None,
        "mae_shortcut_pixels": mae(shortcut), "mae_occluded_pixels": mae(occ),
        "mae_below_horizon_unoccluded_pixels": mae(below & ~occ), "mae_other_pixels": mae(exact),
        "mean_lookup_correction_occluded": (float(np.mean((test - np.asarray(single.rgb))[occ]))
                                            if occ.any() else None),
        "mean_traced_radiance_occluded": (float(np.mean(np.asarray(traced.rgb)[occ])) if occ.any() else None),
    }
    notes = [f"Of {n_water} water pixels, most of the footprint reflects into another wave in "
             f"{numbers['occluded_pixels']}, below the horizon in {numbers['below_horizon_pixels']} and into its "
             f"own surface in {numbers['into_surface_pixels']}; {numbers['shortcut_pixels']} have at least one "
             f"such sample. MAE there {_g(numbers['mae_shortcut_pixels'])} (occluded: "
             f"{_g(numbers['mae_occluded_pixels'])}), elsewhere {_g(numbers['mae_other_pixels'])} (0 in "
             "expectation: the same estimator on both sides, so that is noise).",
             f"Reference traced with max_depth {depth}; test: the same render at max_depth "
             f"{SINGLE_BOUNCE_DEPTH} (one bounce off the water) plus F (env(R) - X) where the reflected ray "
             f"meets something (X what it meets there), over {numbers['footprint_samples_per_pixel']} "
             "jittered samples per pixel; both drawn with the same pass seeds. A reflection below the horizon "
             "that no wave occludes reads the sky's lower hemisphere on both sides (the twin's sea ends at the "
             "mesh edge)."]
    if depth != int(sc.reference.max_depth):
        notes.append(f"The scene's reference.max_depth {sc.reference.max_depth} traces no inter-reflection; "
                     f"this experiment traces with {depth}.")
    return ExperimentResult(
        name="reflection",
        isolates="reflection: single-bounce environment lookup vs traced wave-to-wave inter-reflections",
        test_label=f"physical twin at max_depth {SINGLE_BOUNCE_DEPTH} + the real-time lookup F env(R) "
                   "where the reflected ray meets a wave",
        reference_label=f"physical twin, inter-reflections traced (max_depth {depth})",
        comparisons=comps, numbers=numbers, notes=notes,
        layers={"occluded": occ.astype(np.float32), "below_horizon": below.astype(np.float32),
                "into_surface": into.astype(np.float32),
                "reference_variance": np.asarray(var, np.float32)},
        distance=d)


EXPERIMENT = register(Experiment("reflection", switches="reference.max_depth", run=run))
