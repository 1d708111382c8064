"""Fresnel: the thesis' power term ``(1 - cos)^p`` (and Schlick's) against the exact Fresnel reflectance.

Only the Fresnel switch differs from the base shading: the real-time image uses the scene's power
term (then Schlick's, then the power that fits this view best), the matched reference the exact
term, so the image error is that of the term alone. The numeric part fits the exponent ``p`` to the
exact curve (:mod:`ocean_ref.analysis.fresnel`) weighted by the histogram of incidence angles this
view actually contains (from the reference's P and N layers), and over the whole hemisphere, uniform
in solid angle and cosine-weighted.
"""

from __future__ import annotations

import numpy as np

from ..analysis import fresnel as fa
from ..metrics import incidence_angle_deg
from ..report.model import Table
from . import plots
from .base import BASE, Comparison, ExperimentResult, Figure, Renders, water_mask, with_base
from .registry import Experiment, register

# the fits of the exponent the report tabulates: key of ``numbers`` -> what the fit weights
FITS = (("fit_view", "this view (pixel histogram)"),
        ("fit_view_radiance_weighted", "this view, weighted by |L_r - C|^2 (image error)"),
        ("fit_hemisphere_solid_angle", "hemisphere, uniform in solid angle"),
        ("fit_hemisphere_cosine", "hemisphere, cosine-weighted"))


def run(r: Renders) -> ExperimentResult:
    sc = r.scene
    n = float(sc.water.ior)
    p_scene = float(sc.shading.fresnel_power)
    ref = r.reference("matched", **BASE)
    g_pow = r.realtime(**with_base(shading__fresnel="power"))
    g_sch = r.realtime(**with_base(shading__fresnel="schlick"))
    water = water_mask(ref, g_pow)

    # incidence angles of this view: theta = angle(N, eye - P) per water pixel of the reference
    theta = incidence_angle_deg(ref.layers["N"], ref.layers["P"], r.frame.camera.eye)
    mu = np.cos(np.radians(theta[water]))
    edges, counts = fa.angle_histogram(mu, 1.0)
    fit_view = fa.fit_power_exponent(mu, weighting="view", n=n, p_scene=p_scene)
    # image-optimal p: the error of a pixel is (F_p - F)(L_r - C) with L_r - C = (L_ref - C) / F from the
    # exact reference L_ref = F L_r + (1 - F) C, so weighting each pixel by |L_r - C|^2 makes the fit
    # minimise the squared radiance error of the term itself
    C = np.asarray(sc.water.deep_colour, np.float64)
    F_ref = np.asarray(ref.layers["fresnel"], np.float64)[water]
    w_img = np.sum(((np.asarray(ref.rgb, np.float64)[water] - C) / np.maximum(F_ref, 1e-6)[:, None]) ** 2, -1)
    fit_img = fa.fit_power_exponent(mu, w_img, weighting="view", n=n, p_scene=p_scene)
    fit_solid = fa.fit_power_exponent(weighting="solid_angle", n=n, p_scene=p_scene)
    fit_cos = fa.fit_power_exponent(weighting="cosine", n=n, p_scene=p_scene)

    g_best = r.realtime(**with_base(shading__fresnel="power",
                                    shading__fresnel_power=round(fit_img.p_best, 4)))
    comps = [
        Comparison(f"power p={p_scene:g} vs exact", g_pow.rgb, ref.rgb, None, water),
        Comparison("Schlick vs exact", g_sch.rgb, ref.rgb, None, water),
        Comparison(f"power p={round(fit_img.p_best, 4):.4g} (image-optimal for this view) vs exact",
                   g_best.rgb, ref.rgb, None, water),
    ]
    png = plots.fresnel_curves(n, p_scene, fit_view.p_best, fit_solid.p_best, edges, counts)
    numbers = {
        "ior": n,
        "p_scene": p_scene,
        "fit_view": fit_view.to_dict(),
        "fit_view_radiance_weighted": fit_img.to_dict(),
        "fit_hemisphere_solid_angle": fit_solid.to_dict(),
        "fit_hemisphere_cosine": fit_cos.to_dict(),
        "angle_histogram": {"edges_deg": edges.tolist(), "counts": counts.astype(int).tolist()},
        "view_mean_incidence_deg": float(np.mean(theta[water])) if water.any() else None,
        "fit_view_samples": "one sample of cos(theta) per water pixel (the histogram is for display)",
        "fit_interval": "exact: the fits read the matched reference (pixel centres, no Monte Carlo noise)",
    }
    notes = [
        "Hemisphere fits: 'solid_angle' weights every direction of the hemisphere equally "
        "(d omega = d mu d phi, w(mu) = 1); 'cosine' weights by the projected solid angle (w(mu) = 2 mu).",
        f"Best p for this view's angles {fit_view.p_best:.3f} (RMS residual of F {fit_view.rms_best:.4f}); "
        f"scene p = {p_scene:g} has RMS {fit_view.rms_scene:.4f}, Schlick {fit_view.rms_schlick:.4f}.",
        f"Weighting each pixel by |L_reflected - C|^2 (the radiance the term scales) gives the image-optimal "
        f"p = {fit_img.p_best:.3f}; the third comparison renders it (what it changes is measured below).",
        f"Over the hemisphere (uniform in solid angle) the best p is {fit_solid.p_best:.3f} (RMS "
        f"{fit_solid.rms_best:.4f}); cosine-weighted {fit_cos.p_best:.3f} (RMS {fit_cos.rms_best:.4f}). "
        "No power term reaches F0 = 0.02 at normal incidence, so part of the residual is irreducible.",
    ]
    notes += [f"The best p of '{label}' is at the {f.at_bound} bound {f.p_best:.4g} of the widest search "
              f"[{f.searched[0]:g}, {f.searched[1]:g}]: the error keeps falling beyond it."
              for f, label in zip((fit_view, fit_img, fit_solid, fit_cos), (lb for _, lb in FITS), strict=True)
              if f.at_bound]
    layers = {"incidence_deg": np.where(water, theta, 0.0).astype(np.float32),
              "F_exact": np.asarray(ref.layers["fresnel"], np.float32),
              "F_power": np.asarray(g_pow.layers["fresnel"], np.float32)}
    return ExperimentResult(
        name="fresnel", isolates="Fresnel term: (1 - cos)^p and Schlick vs the exact dielectric Fresnel",
        test_label=f"real-time, Fresnel power p={p_scene:g} (base shading otherwise)",
        reference_label="matched reference, exact Fresnel",
        comparisons=comps, numbers=numbers,
        figures=[Figure("fresnel_curves", png, "F(theta): exact, Schlick and power terms over the "
                        "incidence angle; grey: the angles this view contains")],
        layers=layers, notes=notes, distance=np.asarray(ref.layers["distance"]), incidence_deg=theta)


def conclude(res: ExperimentResult) -> list[str]:
    """What the image-optimal p measurably does: each headline metric of the third comparison against
    the scene's p (the first), lower or not; nothing is claimed beyond these numbers."""
    a, b = res.comparisons[0].metrics, res.comparisons[2].metrics
    said = []
    for k, name in (("rmse", "RMSE"), ("mae", "MAE"), ("ciede2000_mean", "CIEDE2000 mean")):
        if a.get(k) is None or b.get(k) is None:
            continue
        verb = "lowers" if b[k] < a[k] else ("leaves" if b[k] == a[k] else "raises")
        said.append(f"{verb} the {name} from {a[k]:.4g} to {b[k]:.4g}" if verb != "leaves"
                    else f"leaves the {name} at {a[k]:.4g}")
    return ["The image-optimal p (fitted to the squared radiance error of this view) " + ", ".join(said)
            + " against the scene's p."] if said else []


def tables(numbers: dict) -> list[Table]:
    """The report's table of the exponent fits: best p and its residuals against the exact term."""
    rows = [[label, f["p_best"], f.get("at_bound") or "-", f["rms_best"], f["max_abs_best"], f["rms_scene"],
             f["rms_schlick"], f["mean_f_exact"]] for f, label in ((numbers[k], label) for k, label in FITS)]
    cols = ["weighting", "best p", "at bound", "RMS(F) best p", "max|dF| best p",
            f"RMS(F) p={numbers['p_scene']:g}", "RMS(F) Schlick", "mean exact F"]
    return [Table(cols, rows, "best exponent of (1 - cos)^p against the exact Fresnel term")]


EXPERIMENT = register(Experiment("fresnel", switches="shading.fresnel", run=run, tables=tables,
                                 conclude=conclude))
