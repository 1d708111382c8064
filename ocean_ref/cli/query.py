"""``ocean-ref query``: height, normal and surface velocity of a scene's sea at given points."""

from __future__ import annotations

import json
import math
from pathlib import Path
from typing import Annotated

import typer

from ..errors import UsageError
from . import app, guarded
from .options import SetOption, TimeOption


def parse_point(text: str) -> tuple[float, float]:
    """``"x,z"`` -> (x, z) in metres; a :class:`UsageError` naming the value otherwise."""
    parts = text.replace(" ", "").split(",")
    try:
        x, z = (float(p) for p in parts)
    except ValueError:
        raise UsageError(f"--at: expected x,z in metres (e.g. --at 10,-3.5); got {text!r}") from None
    if not (math.isfinite(x) and math.isfinite(z)):
        raise UsageError(f"--at: x and z must be finite; got {text!r}")
    return x, z


@app.command("query")
@guarded
def query_cmd(
    scene: Annotated[Path, typer.Argument(help="scene file (TOML)")],
    at: Annotated[list[str], typer.Option("--at", help="horizontal point x,z in metres (repeatable)")],
    time_: TimeOption = None,
    strategy: Annotated[str | None, typer.Option("--strategy", help="wave strategy (default: the "
                                                 "scene's waves.strategy)")] = None,
    set_: SetOption = None,
    as_json: Annotated[bool, typer.Option("--json", help="print JSON instead of a table")] = False,
) -> None:
    """Print the water's height (m), unit normal and surface velocity (m/s) above each --at x,z at
    --time (the waves a capture at that time sees; horizontal displacement inverted, see
    realtime/query.py). A point where the inversion does not converge is an error (exit 4)."""
    from realtime.envmap import constant_env
    from realtime.ocean import Ocean, run_to
    from realtime.scene import load_scene

    pts = [parse_point(a) for a in at]
    sc = load_scene(scene, set_ or [])
    t = float(sc.time.t if time_ is None else time_)
    if not (math.isfinite(t) and t >= 0.0):
        raise UsageError(f"--time must be a finite number of seconds >= 0 (got {time_!r})")
    ocean = run_to(Ocean(sc, strategy, environment=constant_env()), t)  # no sky: nothing is drawn
    q = ocean.query(pts)
    rows = [{"x": x, "z": z, "height": float(q.height[i]), "normal": [float(v) for v in q.normal[i]],
             "velocity": [float(v) for v in q.velocity[i]], "rest": [float(v) for v in q.rest[i]],
             "residual": float(q.residual[i])} for i, (x, z) in enumerate(pts)]
    if as_json:
        print(json.dumps({"scene": sc.name, "strategy": ocean.strategy.name, "time": t,
                          "iterations": q.iterations, "points": rows}, indent=2))
        return
    print(f"# {sc.name}: strategy {ocean.strategy.name}, t = {t:g} s")
    print(f"{'x':>10} {'z':>10} {'height':>10} {'nx':>8} {'ny':>8} {'nz':>8} {'vx':>8} {'vy':>8} {'vz':>8}")
    for r in rows:
        n, v = r["normal"], r["velocity"]
        print(f"{r['x']:10.3f} {r['z']:10.3f} {r['height']:10.4f} {n[0]:8.4f} {n[1]:8.4f} {n[2]:8.4f} "
              f"{v[0]:8.4f} {v[1]:8.4f} {v[2]:8.4f}")
