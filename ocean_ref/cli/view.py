"""``ocean-ref view``: the interactive window (glfw + ModernGL), see :mod:`realtime.viewer`."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated

import typer

from realtime.scene import load_scene

from ..args import parse_size
from . import app, guarded
from .options import SetOption

DEFAULT_SCENE = Path(__file__).resolve().parents[2] / "scenes" / "gerstner_perlin.toml"


@app.command("view")
@guarded
def view_cmd(
    scene: Annotated[Path, typer.Argument(help="scene file (TOML)")] = DEFAULT_SCENE,
    size: Annotated[str, typer.Option("--size", help="window size WxH")] = "640x360",
    frames: Annotated[int | None, typer.Option("--frames", min=1, help="quit after N frames")] = None,
    screenshot_dir: Annotated[Path, typer.Option("--screenshot-dir", help="where the screenshot key "
                                                 "(p) writes EXR + PNG")] = Path("screenshots"),
    keys: Annotated[str | None, typer.Option("--keys", help="key script fed through the key handler, "
                                             "one key per frame: '2,p,3,p,w*20,esc' (h: key names)")] = None,
    dt: Annotated[float | None, typer.Option("--dt", help="fixed clock step per frame (s) instead of the "
                                             "wall clock: frame k shows t = k dt (reproducible)")] = None,
    set_: SetOption = None,
) -> None:
    """Open the interactive viewer on SCENE (default scenes/gerstner_perlin.toml); press h for the keys.

    Needs a display; without one it exits with code 4 and points to `ocean-ref capture`.
    """
    from realtime.viewer.keys import parse_key_script
    from realtime.viewer.window import run_viewer

    wh = parse_size(size)
    script = parse_key_script(keys) if keys else None
    sc = load_scene(scene, set_ or [])
    run_viewer(sc, size=wh, frames=frames, screenshot_dir=screenshot_dir, keys=script, fixed_dt=dt)
