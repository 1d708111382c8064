"""The compare report: headline verdict table, then one section per experiment (via ocean_ref.report)."""

from __future__ import annotations

import numpy as np

from ..report import HeadlineRow, Image, Report, Section, Table, error_map_png, preview_png

BAND_COLUMNS = ["quantity", "lo", "hi", "pixels", "fraction", "mae", "rmse", "ciede2000_mean", "hdr_flip"]
SHOWN = ("mae", "rmse", "relative_mse", "psnr", "ciede2000_mean", "ciede2000_p95", "ciede2000_max",
         "hdr_flip", "outside_noise_fraction")


def _exposure(rgb) -> float:
    """Preview exposure (stops) that puts the 90th percentile of luminance near 0.8."""
    y = np.asarray(rgb, np.float64)[..., :3].mean(-1)
    p = float(np.percentile(y, 90)) if y.size else 1.0
    return float(np.clip(np.log2(0.8 / p), -6, 6)) if p > 0 else 0.0


def build_report(metrics: dict, results, renders, g, ref, overall, overall_pair) -> Report:
    exp = _exposure(ref.rgb)
    w, h = metrics["size"]
    summary = (f"{metrics['control']}. Scene {metrics['scene']} at {w}x{h}, "
               f"t = {metrics['time']:g} s, physical reference {metrics['spp']} spp.")
    if metrics.get("scene_notes"):
        summary += " Scene notes: " + "; ".join(metrics["scene_notes"]) + "."
    head = []
    for res in results:
        e = metrics["experiments"][res.name]
        m = e["comparisons"][0]["metrics"]
        ok = metrics["trustworthy"] if res.name == "control" else (e["within_tolerance"] or None)
        head.append(HeadlineRow(res.name, res.isolates, m["mae"], m["ciede2000_mean"], m["hdr_flip"],
                                e["verdict"], ok if e["within_tolerance"] else False))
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
        rows = [[c["label"], c["metrics"].get("mae"), c["metrics"].get("rmse"), c["metrics"].get("psnr"),
                 c["metrics"].get("ciede2000_mean"), c["metrics"].get("ciede2000_p95"),
                 c["metrics"].get("hdr_flip"), c["metrics"].get("outside_noise_fraction"), c["noise_sigma"],
                 c["metrics"].get("rmse_noise_corrected")]
                for c in e["comparisons"]]
        tables = [Table(["comparison", "MAE", "RMSE", "PSNR dB", "CIEDE2000 mean", "CIEDE2000 p95",
                         "HDR-FLIP", "outside noise", "noise sigma", "RMSE less noise"], rows,
                        "each comparison (noise sigma: mean std of test - reference per pixel from the noisy "
                        "side(s), paired passes where both are path traced; RMSE less noise: "
                        "sqrt(MSE - mean variance), the error of the term itself), over "
                        f"{e['comparisons'][0]['pixels']} pixels")]
        bands = e["comparisons"][0]["bands"]
        if bands:
            tables.append(Table.from_dicts(bands, BAND_COLUMNS, "headline comparison per band"))
        tables += _numbers_tables(res.name, e["numbers"])
        h = res.headline
        absmap = np.where(h.mask, np.abs(np.asarray(h.test) - np.asarray(h.reference)).mean(-1), 0.0)
        png, _ = error_map_png(absmap, "|test - reference|")
        images = [Image(f"{res.name}_test.png", preview_png(h.test, exp), res.test_label),
                  Image(f"{res.name}_reference.png", preview_png(h.reference, exp), res.reference_label),
                  Image(f"{res.name}_error.png", png, "absolute error (mean of RGB), compared pixels")]
        images += [Image(f"{f.name}.png", f.png, f.caption) for f in res.figures]
        ok = metrics["trustworthy"] if res.name == "control" else (None if e["within_tolerance"] else False)
        sections.append(Section(res.name, verdict=e["verdict"], ok=ok, isolates=res.isolates,
                                tables=tables, images=images,
                                notes=list(e["notes"]) + [f"test: {res.test_label}",
                                                          f"reference: {res.reference_label}"]))
    meta = {k: metrics[k] for k in ("scene", "scene_file", "scene_digest", "size", "spp", "time", "seed",
                                    "reference_mode")}
    return Report(f"ocean-ref compare: {metrics['scene']}", summary=summary, headline=head,
                  sections=sections, meta=meta)


def _numbers_tables(name: str, numbers: dict) -> list[Table]:
    if name == "fresnel":
        rows = []
        for key, label in (("fit_view", "this view (pixel histogram)"),
                           ("fit_view_radiance_weighted", "this view, weighted by |L_r - C|^2 (image error)"),
                           ("fit_hemisphere_solid_angle", "hemisphere, uniform in solid angle"),
                           ("fit_hemisphere_cosine", "hemisphere, cosine-weighted")):
            f = numbers[key]
            rows.append([label, f["p_best"], f["rms_best"], f["max_abs_best"], f["rms_scene"],
                         f["rms_schlick"], f["mean_f_exact"]])
        cols = ["weighting", "best p", "RMS(F) best p", "max|dF| best p", f"RMS(F) p={numbers['p_scene']:g}",
                "RMS(F) Schlick", "mean exact F"]
        return [Table(cols, rows, "best exponent of (1 - cos)^p against the exact Fresnel term")]
    flat = {k: v for k, v in numbers.items() if isinstance(v, int | float | str | bool) or v is None}
    return [Table(["quantity", "value"], [[k, v] for k, v in flat.items()], "numbers")] if flat else []
