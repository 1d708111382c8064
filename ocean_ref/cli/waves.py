"""``ocean-ref waves``: the statistics of a strategy's surface over N frames against oceanography.

The measurement lives in :mod:`ocean_ref.seastate` (imported inside the command, so ``ocean-ref
--help`` stays fast); no Mitsuba and no GL on this path.
"""

from __future__ import annotations

import json
import sys
from pathlib import Path
from typing import Annotated

import typer

from realtime.scene import STRATEGIES, load_scene

from . import app, guarded
from .options import SetOption, strategy_override

HELP = ("Measure the sea state a wave strategy produces over N frames and judge it against "
        "oceanographic ground truth: Hs = 4 std(eta) against Pierson-Moskowitz for the scene's wind "
        "(waves.wind_speed, at 10 m), the peak period, the recovered wavenumber and frequency spectra "
        "(log-log against PM), slope variance upwind/crosswind of the surface (and with the "
        "GerstnerPerlin normal map) against Cox & Munk 1954, whitecap coverage J < threshold against "
        "Monahan & O'Muircheartaigh 1980, and the phase speed of the dominant waves against the "
        "dispersion relation; every number with its 95 % interval. Writes report.md, report.html, "
        "spectrum/slopes/whitecap/directions PNGs and stats.json into DIR (default "
        "reports/waves-SCENE-STRATEGY/) atomically. Results on stdout (a table, or JSON with --json), "
        "progress on stderr. Exit codes: 0 success, 2 usage error or bad scene, 4 I/O error.")


@app.command("waves", help=HELP,
             short_help="Sea-state statistics of a wave strategy against PM, Cox-Munk and Monahan.")
@guarded
def waves_cmd(
    scene: Annotated[Path, typer.Argument(help="scene file (TOML)")],
    strategy: Annotated[str | None, typer.Option("--strategy", help="wave strategy: " + " | ".join(STRATEGIES)
                                                 + " (default: the scene's waves.strategy)")] = None,
    frames: Annotated[int, typer.Option("--frames", help="frames to sample (>= 8)")] = 128,
    interval: Annotated[float, typer.Option("--interval", help="seconds between frames")] = 0.5,
    grid: Annotated[int, typer.Option("--grid", help="grid points per side of the sampled square")] = 256,
    extent: Annotated[float, typer.Option("--extent", help="side of the sampled square (m)")] = 256.0,
    start: Annotated[float, typer.Option("--start", help="time of the first frame (s)")] = 0.0,
    out: Annotated[Path | None, typer.Option("--out", "-o", help="report folder")] = None,
    json_: Annotated[bool, typer.Option("--json", help="print the statistics as JSON on stdout")] = False,
    quiet: Annotated[bool, typer.Option("--quiet", "-q", help="no progress on stderr")] = False,
    set_: SetOption = None,
) -> None:
    from ..seastate.report import finite, summary_rows, write_report_dir
    from ..seastate.stats import SamplingPlan, measure

    overrides = list(set_ or []) + strategy_override(strategy)
    sc = load_scene(scene, overrides)
    plan = SamplingPlan(frames=frames, interval=interval, grid=grid, extent=extent, start=start)
    plan.check()
    say = (lambda m: None) if quiet else (lambda m: print(f"ocean-ref {m}", file=sys.stderr))
    say(f"waves: {sc.name}: strategy {sc.waves.strategy}, {frames} frames x {grid}^2 points")
    st = measure(sc, plan=plan, progress=say)
    folder = out if out is not None else Path("reports") / f"waves-{sc.name}-{st.strategy}"
    files = write_report_dir(st, folder, command=" ".join(["ocean-ref"] + sys.argv[1:]))
    say(f"waves: report in {folder}/ ({', '.join(sorted(files))})")
    if json_:
        print(json.dumps(finite(st.to_dict()), indent=1, allow_nan=False))
        return
    rows = summary_rows(st)
    w0 = max(len(r[0]) for r in rows)
    w1 = max(len(r[1]) for r in rows)
    print(f"{sc.name} ({st.strategy}), U10 = {st.wind_u10:g} m/s")
    for q, v, ref, src in rows:
        print(f"  {q:<{w0}}  {v:<{w1}}  {ref}  {src}".rstrip())
    for n in st.notes:
        print(f"  note: {n}")
    print(str(folder / "report.md"))
