"""``ocean-ref compare SCENE``: render what the experiments need, measure, write EXRs, JSON and a report.

:func:`run_compare` is the scene mode of the CLI command (``ocean_ref/cli/compare.py``). It builds one
Frame, renders the scene as configured on both sides (``realtime.exr``, ``reference.exr`` with its
variance, ``error.exr`` with the error maps), runs the chosen experiments (``control`` always, first),
each into its own ``experiment_<name>.exr``, measures every comparison (:mod:`ocean_ref.metrics`,
overall and per band of distance and incidence angle), judges the headline metrics against
``tolerances.toml`` and writes ``metrics.json`` (deterministic: the same inputs give the same bytes),
``timings.json``, PNG previews, false-colour maps and ``report.html`` / ``report.md``.
"""

from __future__ import annotations

import json as _json
import re
import time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from realtime.exr import atomic_write_bytes, write_exr
from realtime.scene import Scene, apply_overrides, load_scene

from .. import metrics as M
from ..args import parse_size
from ..errors import UsageError
from . import control, deep, foam, fog, fresnel, specular
from .base import BASE, RESOLVED_K, Comparison, ExperimentResult, Renders, Timings

EXPERIMENTS = {"control": control.run, "fresnel": fresnel.run, "deep": deep.run, "foam": foam.run,
               "fog": fog.run, "specular": specular.run}
ORDER = tuple(EXPERIMENTS)
# headline metrics of every comparison (the list; outside_noise_fraction where there is noise)
HEADLINE_METRICS = ("mae", "rmse", "relative_mse", "psnr", "ciede2000_mean", "ciede2000_p95",
                    "ciede2000_max", "hdr_flip", "max_abs_error", "nonfinite_pixels")
DISTANCE_EDGES_M = (0.0, 15.0, 30.0, 60.0, 120.0, 240.0, 1e7)
INCIDENCE_EDGES_DEG = (0.0, 30.0, 60.0, 75.0, 85.0, 90.0)
METRICS_JSON_VERSION = 1
_clock = time.perf_counter  # run_compare's ``time`` parameter shadows the module
# Samples per pixel of the physical reference when --spp is not given: chosen with
# `ocean-ref bench compare` so the whole compare of the default scene at 640x360 stays under two
# minutes on 2 cores (see the benchmark's noise table for what that buys).
COMPARE_DEFAULT_SPP = 64


def default_spp(spp: int | None) -> int:
    """``spp`` or :data:`COMPARE_DEFAULT_SPP` (``reference.spp`` of a scene is ``ocean-ref render``'s)."""
    return COMPARE_DEFAULT_SPP if spp is None else int(spp)


def parse_experiments(spec) -> list[str]:
    """``"all"``, ``"fresnel,fog"`` or a list -> the ordered names, ``control`` always first.

    Raises
    ------
    UsageError
        An unknown experiment (the message lists the allowed names).
    """
    if spec is None or spec == "all" or spec == ["all"]:
        return list(ORDER)
    names = [s.strip() for s in (spec.split(",") if isinstance(spec, str) else spec) if s.strip()]
    if "all" in names:
        return list(ORDER)
    bad = [n for n in names if n not in EXPERIMENTS]
    if bad:
        raise UsageError(f"unknown experiment {bad[0]!r}; allowed: all, " + ", ".join(ORDER))
    return [n for n in ORDER if n == "control" or n in names]


@dataclass
class CompareResult:
    """What a compare produced: the metrics (as in ``metrics.json``), tolerance violations, files."""

    scene: str
    out_dir: Path
    metrics: dict
    violations: list[str] = field(default_factory=list)  # "experiment: metric = ... outside ..."
    files: dict[str, Path] = field(default_factory=dict)
    timings: Timings = field(default_factory=Timings)
    trustworthy: bool = True

    @property
    def ok(self) -> bool:
        """Every judged metric within its tolerance (the CLI's exit 0)."""
        return not self.violations

    def to_json(self) -> str:
        return _json.dumps(self.metrics, indent=2, sort_keys=True, default=_jsonable)

    def table(self) -> str:
        """A readable summary for stdout: one line per experiment."""
        lines = [f"{'experiment':<10} {'MAE':>10} {'CIEDE2000':>10} {'HDR-FLIP':>9} {'noise':>9}  verdict"]
        for name, e in self.metrics["experiments"].items():
            h = e["comparisons"][0]
            m = h["metrics"]
            noise = "-" if h["noise_sigma"] is None else f"{h['noise_sigma']:.2e}"
            lines.append(f"{name:<10} {m['mae']:>10.3e} {m['ciede2000_mean']:>10.3f} {m['hdr_flip']:>9.4f} "
                         f"{noise:>9}  {e['verdict']}")
        lines.append(f"output: {self.out_dir}")
        return "\n".join(lines)


def _jsonable(x):
    if isinstance(x, np.generic):
        return x.item()
    if isinstance(x, np.ndarray):
        return x.tolist()
    if isinstance(x, Path):
        return str(x)
    raise TypeError(type(x))


def _clean(x):
    """JSON-safe, rounded to 9 significant digits (stable text across platforms), no NaN/inf."""
    if isinstance(x, dict):
        return {str(k): _clean(v) for k, v in x.items()}
    if isinstance(x, list | tuple):
        return [_clean(v) for v in x]
    if isinstance(x, np.generic):
        x = x.item()
    if isinstance(x, bool) or x is None or isinstance(x, int | str):
        return x
    if isinstance(x, float):
        if not np.isfinite(x):
            return M.finite_or_none(x)
        return float(f"{x:.9g}")
    if isinstance(x, np.ndarray):
        return _clean(x.tolist())
    return str(x)


def _measure(c: Comparison, distance, incidence, full: bool = True, flip_exposure=None) -> M.PairErrors:
    """Fill ``c.metrics``, ``c.bands`` and ``c.noise_sigma``; returns the pair (its maps).

    ``full=False`` (secondary comparisons) leaves out HDR-FLIP and the band tables, the costly parts
    (about 1.5 s per 640x360 pair on 2 cores).
    """
    var = None if c.variance is None else np.maximum(np.asarray(c.variance, np.float64), 0.0)
    pair = M.PairErrors(np.asarray(c.test, np.float64), np.asarray(c.reference, np.float64), var,
                        nan_policy="raise", flip_exposure=flip_exposure)
    names = [n for n in HEADLINE_METRICS if full or n != "hdr_flip"]
    names += ["outside_noise_fraction"] if var is not None else []
    c.metrics = {n: pair.metric(n, c.mask, empty="none") for n in names}
    bands = {}
    if not full:
        distance = incidence = None
    if distance is not None:
        bands["distance_m"] = (np.nan_to_num(np.asarray(distance, np.float64), nan=-1.0), DISTANCE_EDGES_M)
    if incidence is not None:
        bands["incidence_deg"] = (np.asarray(incidence, np.float64), INCIDENCE_EDGES_DEG)
    if bands and c.mask.any():
        band_mask = c.mask & (np.asarray(distance) > 0 if distance is not None else True)
        c.bands = M.band_table(pair, bands, mask=band_mask)
    if var is not None and c.mask.any():
        sig = np.sqrt(var[c.mask])
        c.noise_sigma = float(np.mean(sig))
        # the path tracer's noise is heavy-tailed (sun glints: a lobe choice between the sun and the
        # deep water): the median pixel says what most of the image carries
        c.metrics["noise_sigma_median"] = float(np.median(sig))
        # the pixels the reference resolves: per-pixel sigma (largest channel) at most RESOLVED_K times
        # the median; glint pixels beyond it carry most of the noise and are reported apart
        s_px = np.sqrt(var.max(-1))
        keep = c.mask & (s_px <= RESOLVED_K * float(np.median(s_px[c.mask])))
        c.metrics["resolved_fraction"] = float(keep.sum() / c.mask.sum())
        c.metrics["mae_resolved"] = pair.metric("mae", keep, empty="none")
        c.metrics["noise_sigma_resolved"] = float(np.mean(np.sqrt(var[keep]))) if keep.any() else None
        # E[(t - r)^2] = e^2 + var per pixel and channel: the mean squared error less the mean variance
        # estimates the error of the term itself, free of the reference noise; the mean signed error
        # (bias) averages the noise out (its standard error is sqrt(sum var) / n)
        d = np.asarray(c.test, np.float64)[c.mask] - np.asarray(c.reference, np.float64)[c.mask]
        v = var[c.mask]
        c.metrics["rmse_noise_corrected"] = float(np.sqrt(max(np.mean(d * d) - np.mean(v), 0.0)))
        c.metrics["mean_signed_error"] = float(np.mean(d))
        c.metrics["mean_signed_error_stderr"] = float(np.sqrt(np.sum(v)) / v.size)
    return pair


def run_compare(scene, out_dir=None, spp: int | None = None, size=None, time: float | None = None,
                experiments="all", overrides: list[str] | None = None, json: bool = False,
                progress: bool = True, *, variant: str = "auto", tolerances=None,
                extra_tolerances: dict | None = None, write_report: bool = True) -> CompareResult:
    """Run ``ocean-ref compare`` on a scene and write everything into ``out_dir``.

    Parameters
    ----------
    scene : str, Path or realtime.scene.Scene
        A scene file or a loaded scene.
    out_dir : str or Path, optional
        Output folder (default ``reports/<scene>/``).
    spp : int, optional
        Samples per pixel of the physical reference (default :data:`COMPARE_DEFAULT_SPP`).
    size : "WxH" or (W, H), optional
        Image size (default the scene's camera resolution).
    time : float, optional
        Simulation time (default the scene's ``time.t``).
    experiments : "all", comma-separated names or a list
        Which experiments to run; ``control`` always runs, first.
    overrides : list of str
        ``section.key=value`` scene overrides (``--set``).
    json : bool
        The CLI's ``--json``. ``run_compare`` itself prints nothing on stdout (only progress on
        stderr); the caller prints :meth:`CompareResult.to_json` or :meth:`CompareResult.table`.
    progress : bool
        Progress lines on stderr.
    variant : str
        Mitsuba variant request.
    tolerances : ocean_ref.tolerances.Tolerances, optional
        Default: ``tolerances.toml`` of the repository.
    extra_tolerances : dict, optional
        ``{metric: bound}`` overriding every experiment's bounds (the CLI's ``--tolerance``).
    write_report : bool
        Write ``report.html``/``report.md`` and the PNGs (the EXRs and JSON are always written).

    Returns
    -------
    CompareResult

    Raises
    ------
    realtime.errors.SceneError, UsageError
        Bad scene, override, size, spp or experiment name (exit 2).
    realtime.errors.ImageIOError
        The output folder cannot be written (exit 4).
    """
    from ..tolerances import load_tolerances

    clock = _clock
    if isinstance(scene, str | Path):
        sc = load_scene(scene, overrides or [])
    elif isinstance(scene, Scene):
        sc = apply_overrides(scene, overrides or [])
    else:
        raise UsageError(f"compare: expected a scene file or Scene, got {type(scene).__name__}")
    names = parse_experiments(experiments)
    wh = parse_size(size) or tuple(sc.camera.resolution)
    spp = default_spp(spp)
    if not 2 <= spp <= 1 << 20:
        # the reference's noise is estimated between passes: one sample gives no variance to judge by
        raise UsageError(f"--spp {spp}: must lie in [2, {1 << 20}] (the reference noise is estimated "
                         "between passes, so it needs at least 2 samples per pixel)")
    t = float(sc.time.t if time is None else time)
    if not (np.isfinite(t) and t >= 0):
        raise UsageError(f"--time {t!r}: must be a finite number >= 0")
    scene_key = Path(sc.source).stem if sc.source else sc.name
    out = Path(out_dir) if out_dir is not None else Path("reports") / scene_key
    _check_writable(out)
    tol = tolerances if tolerances is not None else load_tolerances()

    timings = Timings()
    renders = Renders(sc, wh, t, spp, progress=progress, variant=variant, timings=timings)
    # the scene as configured, both sides (realtime.exr / reference.exr / error.exr), first: its
    # HDR-FLIP exposure range (FLIP's automatic one) is then fixed for every comparison of the run, so
    # FLIP values are comparable across experiments (and a glint does not add exposures per pair)
    g = renders.realtime()
    ref = renders.reference(sc.reference.mode)
    t0 = clock()
    everywhere = np.ones(g.rgb.shape[:2], bool)
    overall = Comparison(f"real-time as configured vs reference {sc.reference.mode}", g.rgb, ref.rgb,
                         None if sc.reference.mode == "matched" else ref.variance, everywhere)
    base_ref = renders.reference("matched", **BASE)
    base_inc = M.incidence_angle_deg(base_ref.layers["N"], base_ref.layers["P"], renders.frame.camera.eye)
    overall_pair = _measure(overall, base_ref.layers["distance"], base_inc)
    fp = overall_pair.flip_parameters or {}
    flip_exposure = (fp["start_exposure"], fp["stop_exposure"]) if "start_exposure" in fp else None
    timings.metrics += clock() - t0

    results: list[ExperimentResult] = []
    pairs: dict[str, M.PairErrors] = {}
    for name in names:
        renders.say(f"experiment {name}")
        res = EXPERIMENTS[name](renders)
        t0 = clock()
        inc = res.incidence_deg if res.incidence_deg is not None else base_inc
        for i, c in enumerate(res.comparisons):
            p = _measure(c, res.distance, inc, full=i == 0, flip_exposure=flip_exposure)
            if i == 0:
                pairs[name] = p
        timings.metrics += clock() - t0
        results.append(res)

    # verdicts and tolerances
    violations: list[str] = []
    trustworthy, control_line = control.verdict(results[0])
    exp_json = {}
    for res in results:
        h = res.headline
        v = tol.check(h.metrics, scene_key, res.name, extra_tolerances)
        violations += [f"{res.name}: {x}" for x in v]
        if res.name == "control":
            verdict = control_line
        else:
            verdict = (f"MAE {h.metrics['mae']:.3g}, CIEDE2000 {h.metrics['ciede2000_mean']:.3g}"
                       + ("" if not v else f"; {len(v)} metric(s) outside tolerance"))
        if h.noise_sigma is not None:
            m = h.metrics
            res.notes.append(
                f"Reference noise: mean sigma {h.noise_sigma:.3g} (median {m['noise_sigma_median']:.3g}) "
                f"against MAE {m['mae']:.3g}; over the {100 * m['resolved_fraction']:.1f} % of pixels the "
                f"reference resolves (sigma <= {RESOLVED_K:g}x median) MAE {m['mae_resolved']:.3g}, noise "
                f"{m['noise_sigma_resolved']:.3g}" + ("" if m["noise_sigma_resolved"] < m["mae_resolved"] else
                                                      ": the error is below the noise, raise --spp"))
        exp_json[res.name] = {
            "isolates": res.isolates, "test": res.test_label, "reference": res.reference_label,
            "verdict": verdict, "within_tolerance": not v, "violations": [str(x) for x in v],
            "comparisons": [{"label": c.label, "metrics": c.metrics, "noise_sigma": c.noise_sigma,
                             "noise_below_error": c.noise_ok, "pixels": int(c.mask.sum()), "bands": c.bands}
                            for c in res.comparisons],
            "numbers": res.numbers, "notes": res.notes,
        }
    metrics = _clean({
        "version": METRICS_JSON_VERSION,
        "scene": scene_key, "scene_file": sc.source, "scene_digest": sc.digest(),
        "size": list(wh), "spp": spp, "time": t, "seed": int(sc.reference.seed),
        "reference_mode": sc.reference.mode, "trustworthy": trustworthy, "control": control_line,
        "scene_notes": list(renders.frame.notes),  # e.g. sky pixels clipped, amplitudes capped
        "within_tolerance": not violations, "violations": violations,
        "overall": {"label": overall.label, "metrics": overall.metrics, "noise_sigma": overall.noise_sigma,
                    "bands": overall.bands},
        "experiments": exp_json,
        "band_edges": {"distance_m": list(DISTANCE_EDGES_M), "incidence_deg": list(INCIDENCE_EDGES_DEG)},
        "hdr_flip_exposure": list(flip_exposure) if flip_exposure else None,
    })

    # files
    t0 = clock()
    meta = {"scene": scene_key, "scene_digest": sc.digest(), "size": list(wh), "time": t, "spp": spp,
            "seed": int(sc.reference.seed), "tool": "ocean-ref compare"}
    files: dict[str, Path] = {}
    files["realtime.exr"] = _exr(out / "realtime.exr", g.rgb, g.layers, {**meta, "renderer": "realtime"})
    rl = dict(ref.layers)
    rl["variance"] = ref.variance
    files["reference.exr"] = _exr(out / "reference.exr", ref.rgb, rl,
                                  {**meta, "renderer": "mitsuba", "mode": sc.reference.mode})
    emaps = overall_pair.maps()
    files["error.exr"] = _exr(out / "error.exr", np.abs(np.asarray(g.rgb) - np.asarray(ref.rgb)), emaps,
                              {**meta, "what": overall.label})
    for res in results:
        layers = {"reference": res.headline.reference,
                  "absolute": pairs[res.name].absolute}
        for i, c in enumerate(res.comparisons[1:], start=1):
            layers[f"test{i}"] = c.test
        if res.headline.variance is not None:
            layers["variance"] = res.headline.variance
        layers.update(res.layers)
        files[f"experiment_{res.name}.exr"] = _exr(out / f"experiment_{res.name}.exr", res.headline.test,
                                                   layers, {**meta, "experiment": res.name,
                                                            "test": res.test_label,
                                                            "reference": res.reference_label})
    text = _json.dumps(metrics, indent=2, sort_keys=True) + "\n"
    atomic_write_bytes(out / "metrics.json", text.encode())
    files["metrics.json"] = out / "metrics.json"
    if write_report:
        from ..report import write_report as _write
        from .report import build_report

        rep = build_report(metrics, results, renders, g, ref, overall, overall_pair)
        files.update(_write(rep, out))
    timings.report += clock() - t0
    atomic_write_bytes(out / "timings.json", (_json.dumps(timings.to_dict(), indent=2) + "\n").encode())
    files["timings.json"] = out / "timings.json"
    renders.say(f"done in {timings.to_dict()['total']:.1f} s -> {out}")
    return CompareResult(scene=scene_key, out_dir=out, metrics=metrics, violations=violations, files=files,
                         timings=timings, trustworthy=trustworthy)


def _exr(path: Path, rgb, layers: dict, meta: dict) -> Path:
    ls = {"RGB": np.asarray(rgb, np.float32)}
    for k, v in layers.items():
        if k in ("RGB", "RGBA"):
            continue
        ls[re.sub(r"[^A-Za-z0-9_]", "_", k)] = np.asarray(v, np.float32)
    write_exr(path, ls, meta)
    return path


def _check_writable(out: Path) -> None:
    """Fail early (before minutes of rendering) when the output folder cannot be written."""
    from realtime.errors import ImageIOError

    try:
        out.mkdir(parents=True, exist_ok=True)
        probe = out / ".ocean-ref-write-test"
        probe.write_bytes(b"")
        probe.unlink()
    except OSError as e:
        raise ImageIOError(f"{out}: output folder is not writable ({e.strerror or e})") from None
