"""Golden images of the real-time renderer: how they are made, stored and judged.

Regenerate (explicitly, never to make a test pass; say why in the commit)::

    .venv/bin/python -m tests.regen_realtime            # every scenes/*.toml
    .venv/bin/python -m tests.regen_realtime storm calm # some of them

Each reference is ``tests/references/realtime/<scene>.exr`` (160x90, layers RGB and mask, no
supersampling, t = the scene's time.t) with metadata: scene digest, GL renderer, date, command, versions.
``tests/test_gl_golden.py`` renders the same capture and judges it with :func:`judge` under the
``[golden.realtime]`` bounds of ``tolerances.toml``.
"""

from __future__ import annotations

import datetime
import sys
import tomllib
from dataclasses import dataclass
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
REF_DIR = ROOT / "tests" / "references" / "realtime"
FAIL_DIR = ROOT / "out" / "golden-failures" / "realtime"
TOLERANCES = ROOT / "tolerances.toml"
SIZE = (160, 90)
STORED = ("RGB", "mask")


def scene_files() -> list[Path]:
    return sorted((ROOT / "scenes").glob("*.toml"))


def render_scene(path: Path):
    """(scene, frame, RenderResult) of the golden capture of one scene file."""
    from realtime.capture import capture
    from realtime.ocean import build_frame
    from realtime.scene import load_scene

    sc = load_scene(path)
    frame = build_frame(sc, size=SIZE)
    return sc, frame, capture(frame, supersample=1)


@dataclass(frozen=True)
class Bounds:
    """The ``[golden.realtime]`` rule for one scene (see ``tolerances.toml``)."""

    mean_abs: float
    p99: float
    mask_mismatch: float
    reason: str = ""


def bounds(scene_name: str, path: Path = TOLERANCES) -> Bounds:
    """Default bounds with the scene's override (``[golden.realtime.<scene>]``, which needs a reason)."""
    sec = tomllib.loads(path.read_text())["golden"]["realtime"]
    vals = {k: float(sec[k]) for k in ("mean_abs", "p99", "mask_mismatch")}
    reason = ""
    over = sec.get(scene_name)
    if isinstance(over, dict):
        reason = str(over.get("reason", "")).strip()
        if not reason:
            raise ValueError(f"{path}: [golden.realtime.{scene_name}] overrides a bound without a reason")
        vals.update({k: float(v) for k, v in over.items() if k != "reason"})
    return Bounds(**vals, reason=reason)


def judge(rgb: np.ndarray, mask: np.ndarray, ref_rgb: np.ndarray, ref_mask: np.ndarray,
          b: Bounds) -> tuple[bool, dict[str, float]]:
    """Per pixel e = max over R, G, B of |test - ref|; pass when mean(e) <= mean_abs, the 99th percentile
    of e <= p99 and the water masks disagree on at most a fraction mask_mismatch of the pixels."""
    e = np.abs(rgb.astype(np.float64) - ref_rgb).max(axis=-1)
    stats = {
        "mean_abs": float(e.mean()),
        "p99": float(np.percentile(e, 99)),
        "mask_mismatch": float(np.mean((mask > 0.5) != (ref_mask > 0.5))),
        "max": float(e.max()),
    }
    ok = all(np.isfinite(list(stats.values()))) and all(stats[k] <= getattr(b, k)
                                                        for k in ("mean_abs", "p99", "mask_mismatch"))
    return ok, stats


def write_failure(name: str, rgb: np.ndarray, ref_rgb: np.ndarray) -> Path:
    """test / ref / diff (x10) PNGs and the test EXR into out/golden-failures/realtime/<scene>/."""
    from realtime.exr import tonemap_srgb, write_exr, write_png

    d = FAIL_DIR / name
    write_png(d / "test.png", tonemap_srgb(rgb))
    write_png(d / "ref.png", tonemap_srgb(ref_rgb))
    write_png(d / "diff_x10.png", tonemap_srgb(np.abs(rgb - ref_rgb) * 10.0))
    write_exr(d / "test.exr", {"RGB": rgb})
    return d


def main(argv: list[str]) -> int:
    from ocean_ref.cli.capture import package_versions
    from realtime.capture import shared_renderer
    from realtime.exr import write_exr
    from realtime.gl.context import renderer_string

    files = scene_files()
    if argv:
        files = [f for f in files if f.stem in argv]
        missing = set(argv) - {f.stem for f in files}
        if missing:
            print(f"regen_realtime: unknown scene(s): {', '.join(sorted(missing))}", file=sys.stderr)
            return 2
    gl = renderer_string(shared_renderer().ctx)
    for f in files:
        sc, frame, res = render_scene(f)
        meta = {"kind": "golden-realtime", "scene_file": f"scenes/{f.name}", "scene_digest": sc.digest(),
                "size": list(SIZE), "time": frame.time, "strategy": frame.strategy, "gl_renderer": gl,
                "date": datetime.datetime.now(datetime.UTC).isoformat(timespec="seconds"),
                "command": "python -m tests.regen_realtime " + " ".join(argv), "versions": package_versions()}
        layers = res.exr_layers()
        out = REF_DIR / f"{f.stem}.exr"
        write_exr(out, {k: layers[k] for k in STORED}, meta)
        print(out)
    return 0


if __name__ == "__main__":
    raise SystemExit(main(sys.argv[1:]))
