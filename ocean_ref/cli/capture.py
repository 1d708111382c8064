"""``ocean-ref capture``: one headless real-time frame as a multi-layer linear EXR and an sRGB PNG preview."""

from __future__ import annotations

import math
import sys
import time
from pathlib import Path
from typing import Annotated

import typer

from realtime.scene import SCHEMA, STRATEGIES, load_scene

from ..args import parse_size
from ..errors import UsageError
from ..provenance import package_versions as _versions
from . import app, guarded
from .options import (
    SetOption,
    SizeOption,
    StrictOption,
    TimeOption,
    check_sun,
    print_notes,
    strategy_override,
)

TIME_MAX = float(SCHEMA["time"]["t"].hi)  # the bound of time.t, whose note says why
EXR_LAYERS = ("RGB", "P", "N", "foam", "fresnel", "fog", "distance", "mask")


CAPTURE_PACKAGES = ("numpy", "moderngl", "glcontext", "OpenEXR")  # what determines a capture


def package_versions() -> dict[str, str]:
    """Versions of the packages that determine a capture."""
    return _versions(CAPTURE_PACKAGES)


def capture_metadata(scene, frame, *, supersample: int, renderer: str, command: str) -> dict:
    """The EXR metadata of a capture: scene (to_dict + digest), time, strategy, GL renderer, versions."""
    import datetime

    return {
        "kind": "realtime-capture",
        "scene": scene.to_dict(),
        "scene_digest": scene.digest(),
        "scene_file": scene.source,
        "time": frame.time,
        "strategy": frame.strategy,
        "size": [frame.camera.width, frame.camera.height],
        "supersample": supersample,
        "visible": frame.visible,
        "notes": list(frame.notes),
        "gl_renderer": renderer,
        "versions": package_versions(),
        "date": datetime.datetime.now(datetime.UTC).isoformat(timespec="seconds"),
        "command": command,
    }


@app.command("capture")
@guarded
def capture_cmd(
    scene: Annotated[Path, typer.Argument(help="scene file (TOML)")],
    out: Annotated[Path, typer.Option("--out", "-o", help="output EXR; the PNG preview goes beside it")],
    time_: TimeOption = None,
    strategy: Annotated[str | None, typer.Option("--strategy", help="wave strategy: "
                                                 + " | ".join(STRATEGIES))] = None,
    size: SizeOption = None,
    supersample: Annotated[int | None, typer.Option("--supersample", help="samples per pixel per axis "
                                                    "(default: the scene's shading.supersample)")] = None,
    set_: SetOption = None,
    env_lookup: Annotated[str, typer.Option("--env-lookup", help="sky lookup: equirect (Mitsuba's "
                                            "mapping, as the comparison uses) | cube (the thesis' cube "
                                            "map resampled from it)")] = "equirect",
    strict: StrictOption = False,
) -> None:
    """Render SCENE headless and write a linear EXR (layers RGB, P, N, foam, fresnel, fog, distance,
    mask) and a tone-mapped sRGB PNG preview. Paths written go to stdout, progress to stderr."""
    from realtime.capture import capture, shared_renderer
    from realtime.exr import tonemap_srgb, write_exr, write_png
    from realtime.gl.context import renderer_string
    from realtime.gl.renderer import ENV_LOOKUPS
    from realtime.ocean import build_frame

    wh = parse_size(size)
    if time_ is not None and not (math.isfinite(time_) and 0.0 <= time_ <= TIME_MAX):
        raise UsageError(f"--time must be a finite number of seconds in [0, {TIME_MAX:g}] (got {time_!r}; "
                         "the float32 shaders keep ~1e-6 rad of phase up to there, see time.t)")
    overrides = list(set_ or []) + strategy_override(strategy)
    sc = load_scene(scene, overrides)
    check_sun(sc, strict)
    k = int(sc.shading.supersample if supersample is None else supersample)
    if not 1 <= k <= 16:
        raise UsageError(f"--supersample must be in [1, 16] (got {k})")
    if out.suffix.lower() != ".exr":
        raise UsageError(f"--out must name an .exr file (got {str(out)!r})")
    if env_lookup not in ENV_LOOKUPS:
        raise UsageError(f"--env-lookup must be one of {' | '.join(ENV_LOOKUPS)} (got {env_lookup!r})")
    r = shared_renderer(env_lookup)  # first: no EGL fails before any work
    t0 = time.perf_counter()
    frame = build_frame(sc, t=time_, size=wh)
    print_notes("capture", frame.notes)
    t1 = time.perf_counter()
    res = capture(frame, supersample=k, renderer=r)
    t2 = time.perf_counter()
    print(f"capture: {sc.name} t={frame.time:g}s strategy={frame.strategy} {frame.camera.width}x"
          f"{frame.camera.height} supersample={k} env={env_lookup}: frame {t1 - t0:.2f}s, "
          f"render {t2 - t1:.2f}s ({renderer_string(r.ctx)})", file=sys.stderr)
    if frame.waves is not None:  # the amplitudes actually drawn (after a cap), then every cap or break
        print(f"capture: {frame.waves.describe()}", file=sys.stderr)
    for note in frame.notes:
        print(f"capture: note: {note}", file=sys.stderr)
    meta = capture_metadata(sc, frame, supersample=k, renderer=renderer_string(r.ctx),
                            command=" ".join(["ocean-ref"] + sys.argv[1:]))
    meta["env_lookup"] = env_lookup
    layers = res.exr_layers()
    write_exr(out, {n: layers[n] for n in EXR_LAYERS}, meta)
    png = out.with_suffix(".png")
    write_png(png, tonemap_srgb(res.rgb, sc.camera.exposure))
    print(str(out))
    print(str(png))
