"""``ocean-ref render``: the Mitsuba 3 reference of a scene as a multi-layer linear EXR plus a PNG preview."""

from __future__ import annotations

import sys
import time
from pathlib import Path
from typing import Annotated

import typer

from realtime.scene import load_scene

from ..errors import UsageError
from . import app, guarded
from .options import SetOption, SizeOption, StrictOption, TimeOption, check_sun, print_notes

VARIANT_CHOICES = ("auto", "cuda_ad_rgb", "llvm_ad_rgb", "scalar_rgb")


def reference_metadata(scene, ref, *, command: str) -> dict:
    """EXR metadata of a reference: the twin's own (digest, mode, spp, seed, variant, versions) + scene."""
    import datetime

    return {"kind": "mitsuba-reference", **ref.metadata, "scene": scene.to_dict(),
            "scene_file": scene.source, "dof": ref.dof, "timings": ref.timings,
            "date": datetime.datetime.now(datetime.UTC).isoformat(timespec="seconds"), "command": command}


@app.command("render")
@guarded
def render_cmd(
    scene: Annotated[Path, typer.Argument(help="scene file (TOML)")],
    out: Annotated[Path, typer.Option("--out", "-o", help="output EXR; the PNG preview goes beside it")],
    mode: Annotated[str | None, typer.Option("--mode", help="matched | physical (default: the scene's "
                                             "reference.mode)")] = None,
    spp: Annotated[int | None, typer.Option("--spp", help="samples per pixel, physical mode (default: "
                                            "the scene's reference.spp)")] = None,
    variant: Annotated[str, typer.Option("--variant", help="Mitsuba variant: "
                                         + " | ".join(VARIANT_CHOICES))] = "auto",
    time_: TimeOption = None,
    size: SizeOption = None,
    seed: Annotated[int | None, typer.Option("--seed", help="base sampler seed (default: the scene's "
                                             "reference.seed); pass k uses seed + k")] = None,
    set_: SetOption = None,
    quiet: Annotated[bool, typer.Option("--quiet", "-q", help="no progress bar")] = False,
    strict: StrictOption = False,
) -> None:
    """Render SCENE with the Mitsuba twin and write a linear EXR (layers RGB, variance, P, N, distance,
    foam, mask; matched mode also fresnel, fog) and a tone-mapped sRGB PNG preview. The written paths go
    to stdout; the variant choice and timings to stderr."""
    from realtime.exr import tonemap_srgb, write_exr, write_png
    from realtime.ocean import build_frame

    from ..args import parse_size
    from ..twin import MODES, Twin

    if mode is not None and mode not in MODES:
        raise UsageError(f"--mode {mode!r} is unknown; allowed: {' | '.join(MODES)}")
    if variant not in VARIANT_CHOICES:
        raise UsageError(f"--variant {variant!r} is unknown; allowed: {' | '.join(VARIANT_CHOICES)}")
    if spp is not None and spp < 1:
        raise UsageError(f"--spp must be >= 1 (got {spp})")
    if seed is not None and seed < 0:
        raise UsageError(f"--seed must be >= 0 (got {seed})")
    if out.suffix.lower() != ".exr":
        raise UsageError(f"--out must name an .exr file (got {str(out)!r})")
    wh = parse_size(size)
    sc = load_scene(scene, list(set_ or []))
    check_sun(sc, strict)
    t0 = time.perf_counter()
    frame = build_frame(sc, t=time_, size=wh)
    print_notes("render", frame.notes)
    t1 = time.perf_counter()
    twin = Twin(variant)
    print(f"render: variant {twin.variant_message}", file=sys.stderr)
    ref = twin.render(frame, mode, spp, seed, progress=not quiet)
    t2 = time.perf_counter()
    print(f"render: {sc.name} t={frame.time:g}s {ref.mode} {frame.camera.width}x{frame.camera.height} "
          f"spp={ref.spp} passes={ref.passes} seed={ref.seed}: frame {t1 - t0:.2f}s, reference "
          f"{t2 - t1:.2f}s", file=sys.stderr)
    meta = reference_metadata(sc, ref, command=" ".join(["ocean-ref"] + sys.argv[1:]))
    write_exr(out, ref.layers, meta)
    png = out.with_suffix(".png")
    write_png(png, tonemap_srgb(ref.rgb, sc.camera.exposure))
    print(str(out))
    print(str(png))
