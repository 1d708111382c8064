"""``ocean-ref compare``: the judge, on a scene (experiments) or on two EXR images (idiff style).

The image-pair mode is implemented here and in :mod:`ocean_ref.report.image_pair`; the scene mode calls
``ocean_ref.experiments.run_compare`` (owned by the experiments part), imported lazily.
"""

from __future__ import annotations

import json
import sys
from pathlib import Path
from typing import Annotated

import typer

from ..args import check_option, range_text
from ..errors import RenderError, UsageError
from ..metrics.intervals import CONVERGE_BUDGET_S, CONVERGE_REL
from ..metrics.pair import NOISE_K, PSNR_PEAK, RELMSE_EPSILON
from . import EXIT_OK, EXIT_TOLERANCE, app, guarded
from .options import MaxMemoryOption, StrictOption, check_sun, memory_budget


def _paragraphs(text: str) -> str:
    """Re-flow hand-wrapped help text: blank lines separate paragraphs (Typer re-wraps each)."""
    return "\n\n".join(" ".join(p.split()) for p in text.split("\n\n"))


HELP = _paragraphs(rf"""Compare a real-time render against its reference and judge the result by tolerances.

Two modes, chosen by the first argument:

* ocean-ref compare SCENE.toml [--spp N] [--target REL] [--budget SECONDS] [--size WxH] [--time T]
[--experiments LIST] [--set k=v]: renders the scene with both renderers and runs the experiments
(control, fresnel, deep, foam, fog, specular,
reflection) into DIR (default reports/SCENE/). Every Monte Carlo
number carries a 95 % interval from independent passes (value ± half-width; "unresolved" when the
half-width exceeds 20 % of it, with the spp that would resolve it). Without --spp the compare converges
by target: passes go to the path-traced experiment with the widest relative interval of its
noise-free error until each is within --target (default {CONVERGE_REL:g}) or --budget seconds (default
{CONVERGE_BUDGET_S:g}) are spent; --spp N alone renders exactly N spp (reproducible).

* ocean-ref compare TEST.exr REFERENCE.exr: compares any two EXR images of one size and the same colour
channels. A variance (or reference_variance) layer of REFERENCE enables outside_noise_fraction and the
z-score map. Writes into DIR (default reports/compare-TEST-vs-REFERENCE/): error.exr (layers absolute,
relative, ciede2000, flip, zscore), test.png and reference.png previews, error_*.png false-colour maps
with a colour bar, metrics.json, report.md and a self-contained report.html.

Metrics (d = test - reference): mae, rmse, max_abs_error, relative_mse = mean
d^2/(ref^2 + {RELMSE_EPSILON:g}), psnr (peak {PSNR_PEAK:g}, dB), ciede2000_mean/p95/max (linear Rec.709 ->
Lab D65), hdr_flip (mean HDR-FLIP), outside_noise_fraction (|d| > {NOISE_K:g} sigma of the reference in
some channel), nonfinite_pixels (NaN/inf in either image; such pixels are left out of the other
metrics).

Tolerance rules: bounds come from the \[compare.default] section of tolerances.toml (--tolerances FILE
to use another), then \[compare.SCENE.EXPERIMENT] overrides (scene mode; each must give a reason), then
--tolerance metric=value options. A bound metric = number passes when value <= bound, psnr when value >=
bound; an interval metric = \[lo, hi] passes when lo <= value <= hi (the shipped scenes' prices are
intervals: a price that moves out of its interval either way fails); a metric without a bound is
reported, not judged. A scene without \[compare.SCENE.*] sections in the file (your own scene) is
judged by the control and by --tolerance only (a note says so): its prices are reported, not judged,
unless --tolerances FILE bounds them.

Exit codes: 0 every metric within tolerance; 1 some metric outside its tolerance; 2 usage error (bad
option, unknown metric or experiment, malformed scene or tolerance file); 3 incompatible images (size or
channels differ); 4 read, write or render error (missing or corrupt EXR, unwritable output folder).
Results go to stdout (a table, or JSON with --json); progress and diagnostics to stderr.""")

SCENE_ONLY = ("--spp", "--size", "--time", "--experiments", "--set", "--strict", "--target", "--budget")


def _parse_pair(text: str | None, option: str) -> tuple[float, float] | None:
    if text is None:
        return None
    parts = text.split(",")
    try:
        lo, hi = (float(p) for p in parts)
    except ValueError:
        raise UsageError(f"{option} {text!r}: expected START,STOP (two numbers, stops)") from None
    from ..errors import MetricError
    from ..metrics.flip import check_exposure_range

    try:
        check_exposure_range((lo, hi), option)
    except MetricError as e:
        raise UsageError(str(e)) from None
    return lo, hi


def _fmt(v) -> str:
    from ..report import format_value

    return format_value(v)


def print_results(metrics: dict, bounds: dict, violations: list, *, title: str) -> None:
    """The results table (metric | value | tolerance | status) and a PASS/FAIL line on stdout."""
    failed = {v.metric for v in violations}
    rows = []
    for k, val in metrics.items():
        b = bounds.get(k)
        status = "-" if b is None or val is None else ("FAIL" if k in failed else "ok")
        rows.append((k, _fmt(val), b.text(_fmt) if b else "", status))
    w = [max(len(h), *(len(r[i]) for r in rows)) for i, h in enumerate(("metric", "value", "tolerance"))]
    print(title)
    print(f"  {'metric':<{w[0]}}  {'value':>{w[1]}}  {'tolerance':<{w[2]}}  status")
    for r in rows:
        print(f"  {r[0]:<{w[0]}}  {r[1]:>{w[1]}}  {r[2]:<{w[2]}}  {r[3]}")
    if violations:
        print("FAIL: " + "; ".join(str(v) for v in violations))
    else:
        print("PASS: every bounded metric is within its tolerance")


def _default_out(test: Path, ref: Path) -> Path:
    return Path("reports") / f"compare-{test.stem}-vs-{ref.stem}"


@app.command("compare", help=HELP)
@guarded
def compare_cmd(
    first: Annotated[Path, typer.Argument(metavar="SCENE.toml|TEST.exr",
                                          help="a scene file (TOML), or the test image (EXR)")],
    second: Annotated[Path | None, typer.Argument(metavar="[REFERENCE.exr]",
                                                  help="the reference image (image-pair mode)")] = None,
    out: Annotated[Path | None, typer.Option("--out", help="output folder")] = None,
    json_: Annotated[bool, typer.Option("--json", help="print the results as JSON on stdout")] = False,
    tolerance: Annotated[list[str] | None, typer.Option(
        "--tolerance", help="bound for this run, metric=value (repeatable)")] = None,
    tolerances: Annotated[Path | None, typer.Option(
        "--tolerances", help="tolerance file (default: the repository's tolerances.toml)")] = None,
    exposure: Annotated[float | None, typer.Option(
        "--exposure", help=f"image-pair mode: PNG preview exposure in stops, in {range_text('--exposure')} "
        "(default 0)")] = None,
    flip_exposure: Annotated[str | None, typer.Option(
        "--flip-exposure", help="image-pair mode: fixed HDR-FLIP exposure range START,STOP in stops "
        "(default: FLIP's automatic range from the reference; the range used is in metrics.json)")] = None,
    spp: Annotated[int | None, typer.Option("--spp", help="scene mode: reference samples per pixel, in "
                                            f"{range_text('compare --spp')}")] = None,
    target: Annotated[float | None, typer.Option(
        "--target", help="scene mode: converge each path-traced headline to this relative 95 % half-width")] = None,
    budget_s: Annotated[float | None, typer.Option(
        "--budget", help="scene mode: seconds the convergence may spend")] = None,
    size: Annotated[str | None, typer.Option("--size", help="scene mode: image size WxH")] = None,
    time_: Annotated[float | None, typer.Option("--time", help="scene mode: simulation time (s), in "
                                                f"{range_text('--time')}")] = None,
    experiments: Annotated[str | None, typer.Option(
        "--experiments", help="scene mode: fresnel,deep,foam,fog,specular,reflection or all")] = None,
    set_: Annotated[list[str] | None, typer.Option(
        "--set", help="scene mode: override, section.key=value (repeatable)")] = None,
    quiet: Annotated[bool, typer.Option("--quiet", "-q", help="no progress on stderr")] = False,
    strict: StrictOption = False,
    max_memory: MaxMemoryOption = None,
) -> None:
    from ..tolerances import load_tolerances, parse_tolerance_options  # loads the metrics (colour-science)

    check_option("--exposure", exposure)
    budget = memory_budget(max_memory)
    flip_range = _parse_pair(flip_exposure, "--flip-exposure")
    extra = parse_tolerance_options(tolerance)
    tol = load_tolerances(tolerances)
    say = (lambda m: None) if quiet else (lambda m: print(f"ocean-ref compare: {m}", file=sys.stderr))
    kind = first.suffix.lower()
    if kind == ".exr":
        if second is None:
            raise UsageError(f"{first}: image-pair mode needs two images: ocean-ref compare TEST.exr "
                             "REFERENCE.exr")
        given = [o for o, v in zip(SCENE_ONLY, (spp, size, time_, experiments, set_, strict, target, budget_s),
                                   strict=True) if v is not None and v is not False and v != []]
        if given:
            raise UsageError(f"{', '.join(given)}: only for a scene; image-pair mode compares the files as "
                             "they are")
        from ..report.image_pair import compare_exr_files

        res = compare_exr_files(first, second, out or _default_out(first, second), tol, extra,
                                exposure=0.0 if exposure is None else exposure,
                                flip_exposure=flip_range, say=say, max_bytes=budget // 2)
        if json_:
            print(json.dumps(res.record, indent=2))
        else:
            print_results(res.metrics, tol.bounds(None, None, extra), res.violations,
                          title=f"{first} vs {second} (reference)")
            print(f"report: {res.written['report.html']}")
        raise typer.Exit(EXIT_OK if res.passed else EXIT_TOLERANCE)
    if kind != ".toml":
        raise UsageError(f"{first}: the first argument must be a scene (.toml) or an image (.exr)")
    if second is not None:
        raise UsageError(f"{second}: a scene takes no second argument (image-pair mode is TEST.exr "
                         "REFERENCE.exr)")
    pair_only = [o for o, v in (("--exposure", exposure), ("--flip-exposure", flip_exposure))
                 if v is not None]
    if pair_only:
        raise UsageError(f"{', '.join(pair_only)}: only in image-pair mode (TEST.exr REFERENCE.exr)")
    if strict:
        from realtime.scene import load_scene

        check_sun(load_scene(first, list(set_ or [])), strict)
    try:
        from ..experiments import run_compare
        from ..experiments.compare import NO_WATER
    except ImportError as e:  # the experiments part is missing or cannot load (e.g. no Mitsuba)
        raise RenderError(f"scene mode needs ocean_ref.experiments.run_compare, which cannot be imported "
                          f"here: {e}") from None
    res = run_compare(first, out_dir=out, spp=spp, size=size, time=time_, experiments=experiments or "all",
                      overrides=list(set_ or []), json=json_, progress=not quiet, tolerances=tol,
                      extra_tolerances=extra, max_memory=budget, target=target, budget_s=budget_s)
    for note in res.metrics.get("scene_notes", []):  # diagnostics: shown even with --quiet
        print(f"ocean-ref compare: note: {note}", file=sys.stderr)
    print(res.to_json() if json_ else res.table())
    if not json_ and res.metrics.get("no_water_in_view"):
        print(f"{NO_WATER}: only the control was judged")
    if not json_:
        print("FAIL: " + "; ".join(map(str, res.violations)) if res.violations
              else "PASS: every bounded metric is within its tolerance")
    raise typer.Exit(EXIT_OK if res.ok else EXIT_TOLERANCE)
