"""``ocean-ref render``: outputs, metadata, exit codes and one-line errors."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from realtime.exr import read_exr

pytestmark = pytest.mark.mitsuba
ROOT = Path(__file__).resolve().parents[1]
SCENE = ROOT / "scenes" / "gerstner.toml"


def ocean_ref(*args):
    """Run the CLI in this process (one Mitsuba import for all tests); stdout and stderr apart."""
    from typer.testing import CliRunner

    from ocean_ref.cli import app

    return CliRunner().invoke(app, [str(a) for a in args])


def test_render_matched_writes_exr_png_and_metadata(tmp_path):
    out = tmp_path / "ref.exr"
    r = ocean_ref("render", SCENE, "--out", out, "--mode", "matched", "--size", "80x45", "--set",
                  'shading.fresnel="exact"', "--quiet")
    assert r.exit_code == 0, r.stderr
    assert r.stdout.split() == [str(out), str(out.with_suffix(".png"))]
    img = read_exr(out)
    assert set(img.layers) >= {"RGB", "variance", "P", "N", "distance", "foam", "mask", "fresnel", "fog"}
    assert img.rgb.shape == (45, 80, 3) and np.isfinite(img.rgb).all()
    m = img.metadata
    assert m["mode"] == "matched" and m["spp"] == 1 and m["variant"] in ("llvm_ad_rgb", "scalar_rgb",
                                                                          "cuda_ad_rgb")
    assert m["scene"]["shading"]["fresnel"] == "exact" and len(m["scene_digest"]) == 16
    assert m["versions"]["mitsuba"] == "3.9.1"
    assert (img.layers["variance"] == 0).all()
    assert out.with_suffix(".png").stat().st_size > 1000


def test_render_physical_in_scalar_with_seed(tmp_path):
    out = tmp_path / "p.exr"
    r = ocean_ref("render", SCENE, "--out", out, "--mode", "physical", "--spp", "4", "--size", "40x24",
                  "--variant", "scalar_rgb", "--seed", "7", "--time", "1.5", "--quiet")
    assert r.exit_code == 0, r.stderr
    m = read_exr(out).metadata
    assert (m["mode"], m["spp"], m["seed"], m["variant"], m["passes"], m["time"]) == \
        ("physical", 4, 7, "scalar_rgb", 4, 1.5)
    v = read_exr(out).layers["variance"]
    assert np.isfinite(v).all() and (v >= 0).all() and v.max() > 0


@pytest.mark.parametrize("args, code, text", [
    (["--mode", "exactish"], 2, "--mode 'exactish' is unknown; allowed: matched | physical"),
    (["--variant", "llvm_rgb"], 2, "--variant 'llvm_rgb' is unknown"),
    (["--spp", "0"], 2, "--spp must be >= 1"),
    (["--size", "80by45"], 2, "--size must look like WIDTHxHEIGHT"),
    (["--set", "shading.fresnel=wrong"], 2, "'shading.fresnel': unknown value"),
])
def test_render_usage_errors(tmp_path, args, code, text):
    r = ocean_ref("render", SCENE, "--out", tmp_path / "x.exr", *args)
    assert r.exit_code == code
    assert text in r.stderr and len(r.stderr.strip().splitlines()) == 1 and "Traceback" not in r.stderr
    assert not (tmp_path / "x.exr").exists()


def test_render_bad_output_and_missing_scene(tmp_path):
    r = ocean_ref("render", SCENE, "--out", tmp_path / "x.png")
    assert r.exit_code == 2 and "--out must name an .exr file" in r.stderr
    r = ocean_ref("render", tmp_path / "nope.toml", "--out", tmp_path / "x.exr")
    assert r.exit_code == 2 and "scene file not found" in r.stderr
    blocker = tmp_path / "file"
    blocker.write_text("")
    r = ocean_ref("render", SCENE, "--out", blocker / "x.exr", "--mode", "matched", "--size", "16x9")
    assert r.exit_code == 4 and "cannot write" in r.stderr and "Traceback" not in r.stderr
