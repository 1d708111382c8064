"""The compare report: headline verdict table, then one section per experiment (via ocean_ref.report).

Generic over the experiments: each section shows the experiment's comparisons, its band table, the
tables it makes of its own numbers (:attr:`~.registry.Experiment.tables`), its figures and notes, and
its verdict (:mod:`.judge`).
"""

from __future__ import annotations

import numpy as np

from ..metrics.bands import BAND_COLUMNS
from ..report import HeadlineRow, Image, Report, Section, Table, error_map_png, preview_png
from .judge import Judgement
from .measure import Measurement
from .registry import EXPERIMENTS

# which error is the headline, and why (the report says it once, in its summary)
ESTIMATOR = ("Headline error: rmse_unbiased, the square root of the U-statistic over pairs of independent "
             "passes, mean over k != j of (t_k - r_k)(t_j - r_j), which is unbiased for the squared error of "
             "the term (the plain MSE adds the reference's noise variance); values are shown ± the "
             "half-width of their 95 % interval from the passes (jackknife), and a number with a half-width "
             "above 20 % of it is marked unresolved. MAE, CIEDE2000 and HDR-FLIP include the noise")
SHOWN = ("mae", "rmse", "relative_mse", "psnr", "ciede2000_mean", "ciede2000_p95", "ciede2000_max",
         "hdr_flip", "outside_noise_fraction")


def _exposure(rgb) -> float:
    """Preview exposure (stops) that puts the 90th percentile of luminance near 0.8."""
    y = np.asarray(rgb, np.float64)[..., :3].mean(-1)
    p = float(np.percentile(y, 90)) if y.size else 1.0
    return float(np.clip(np.log2(0.8 / p), -6, 6)) if p > 0 else 0.0


def _iv(c: dict, k: str):
    """A comparison's ``k`` as ``value ± half-width`` (its interval record), else its plain value."""
    iv = c.get("intervals", {}).get(k)
    if iv is None:
        return c["metrics"].get(k)
    from ..metrics.intervals import Interval

    return Interval.from_dict(iv, spp=c.get("spp")).text()


def build_report(metrics: dict, m: Measurement, j: Judgement) -> Report:
    """The report of a compare from its ``metrics.json`` content, measurement and judgement."""
    results, g, ref, overall, overall_pair = m.results, m.realtime, m.reference, m.overall, m.overall_pair
    exp = _exposure(ref.rgb)
    w, h = metrics["size"]
    conv = metrics.get("convergence") or {}
    spp = conv.get("spp") or {}
    noisy = sorted(set(spp.values()))
    summary = (f"{j.gate_line}. Scene {metrics['scene']} at {w}x{h}, "
               f"t = {metrics['time']:g} s, physical reference "
               + (f"{metrics['spp']} spp" if len(noisy) <= 1 else f"{noisy[0]}..{noisy[-1]} spp per experiment")
               + ("" if not conv.get("target_relative_half_width") else
                  f" (converged to a {100 * conv['target_relative_half_width']:g} % half-width within "
                  f"{conv['budget_s']:g} s: {conv['stopped']})") + ". " + ESTIMATOR + ".")
    if metrics.get("scene_notes"):
        summary += " Scene notes: " + "; ".join(metrics["scene_notes"]) + "."
    head = []
    for res in results:
        e = metrics["experiments"][res.name]
        hm = e["comparisons"][0]["metrics"]
        # the headline says pass/fail: within its tolerance, an information-only verdict passes
        ok = j.verdicts[res.name].ok
        iv = res.headline.intervals
        noisy = res.headline.passes is not None

        def shown(k, label=""):
            return iv[k].text() + (label if noisy else "") if k in iv else hm.get(k)

        head.append(HeadlineRow(res.name, res.isolates, shown("mae", " (incl. noise)"),
                                shown("ciede2000_mean", " (incl. noise)"), shown("hdr_flip", " (incl. noise)"),
                                e["verdict"], (ok is not False) if e["within_tolerance"] else False,
                                error=shown("rmse_unbiased")))
    sections = []
    # the scene as configured
    om = metrics["overall"]["metrics"]
    png_err, _ = error_map_png(np.asarray(overall_pair.absolute).mean(-1), "|real-time - reference|")
    sections.append(Section(
        "The scene as configured", verdict=f"{overall.label}: MAE {om['mae']:.3g}, CIEDE2000 mean "
        f"{om['ciede2000_mean']:.3g}", ok=None, isolates="all shortcuts together",
        tables=[Table.from_metrics({k: om.get(k) for k in SHOWN if k in om}, "metrics over all pixels")],
        images=[Image("realtime.png", preview_png(g.rgb, exp), "real-time (OceanApp shading)"),
                Image("reference.png", preview_png(ref.rgb, exp),
                      f"reference ({metrics['reference_mode']})"),
                Image("error.png", png_err, "absolute error, mean of RGB")]))
    for res in results:
        e = metrics["experiments"][res.name]
        rows = [[c["label"], _iv(c, "rmse_unbiased"), _iv(c, "mae"), c["metrics"].get("rmse"),
                 c["metrics"].get("psnr"), _iv(c, "ciede2000_mean"), c["metrics"].get("ciede2000_p95"),
                 _iv(c, "hdr_flip"), c["metrics"].get("outside_noise_fraction"), c["noise_sigma"]]
                for c in e["comparisons"]]
        tables = [Table(["comparison", "error (RMSE, noise-free)", "MAE (incl. noise)", "RMSE (incl. noise)",
                         "PSNR dB", "CIEDE2000 mean (incl. noise)", "CIEDE2000 p95", "HDR-FLIP (incl. noise)",
                         "outside noise", "noise sigma"], rows,
                        "each comparison (error: rmse_unbiased from pairs of independent passes, unbiased for "
                        "the squared error of the term; '± h': 95 % interval from the passes; noise sigma: "
                        "mean std of test - reference per pixel from the noisy side(s), paired passes where "
                        "both are path traced), over "
                        f"{e['comparisons'][0]['pixels']} pixels")]
        bands = e["comparisons"][0]["bands"]
        if bands:
            tables.append(Table.from_dicts(bands, list(BAND_COLUMNS), "headline comparison per band"))
        tables += EXPERIMENTS[res.name].tables(e["numbers"])
        h = res.headline
        absmap = np.where(h.mask, np.abs(np.asarray(h.test) - np.asarray(h.reference)).mean(-1), 0.0)
        png, _ = error_map_png(absmap, "|test - reference|")
        images = [Image(f"{res.name}_test.png", preview_png(h.test, exp), res.test_label),
                  Image(f"{res.name}_reference.png", preview_png(h.reference, exp), res.reference_label),
                  Image(f"{res.name}_error.png", png, "absolute error (mean of RGB), compared pixels")]
        images += [Image(f"{f.name}.png", f.png, f.caption) for f in res.figures]
        sections.append(Section(res.name, verdict=e["verdict"], ok=j.verdicts[res.name].ok,
                                isolates=res.isolates, tables=tables, images=images,
                                notes=list(e["notes"]) + [f"test: {res.test_label}",
                                                          f"reference: {res.reference_label}"]))
    meta = {k: metrics[k] for k in ("scene", "scene_file", "scene_digest", "size", "spp", "time", "seed",
                                    "reference_mode", "variant") if k in metrics}
    return Report(f"ocean-ref compare: {metrics['scene']}", summary=summary, headline=head,
                  sections=sections, meta=meta)
