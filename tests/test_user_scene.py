"""A user's own scene (no [compare.<scene>.*] section in the tolerance file): judged by the control only."""

from __future__ import annotations

import json
import re
from pathlib import Path

import pytest
from typer.testing import CliRunner

from ocean_ref.cli import app
from ocean_ref.tolerances import load_tolerances

ROOT = Path(__file__).resolve().parents[1]
SIZE = "64x36"


def _user_scene(tmp_path: Path) -> Path:
    """scenes/calm.toml under another name, with another camera and the sky by absolute path."""
    text = (ROOT / "scenes" / "calm.toml").read_text()
    text = text.replace('name = "calm"', 'name = "my_bay"')
    text, n = re.subn(r"eye = \[[^\]]*\]", "eye = [3.0, 3.5, -2.0]", text)
    assert n == 1
    text = text.replace('file = "env/sky.exr"', f'file = "{ROOT / "scenes" / "env" / "sky.exr"}"')
    p = tmp_path / "my_bay.toml"
    p.write_text(text)
    return p


def _run(*args):
    return CliRunner().invoke(app, ["compare", *map(str, args)])


def test_unknown_scene_prices_are_not_bounded_by_the_control_standard():
    tol = load_tolerances()
    assert tol.knows("calm") and not tol.knows("my_bay")
    # the shipped scene keeps its two-sided price intervals; the control keeps the default bounds
    calm = tol.bounds("calm", "fog", priced=True)
    assert calm["mae"].two_sided and "[compare.calm.fog]" in calm["mae"].source
    assert tol.bounds("my_bay", "control") == tol.bounds("calm", "control")
    assert tol.bounds("my_bay", "control")["mae"].value == tol.default["mae"]
    # a user's scene: a price is bounded only by the run's --tolerance
    assert tol.bounds("my_bay", "fog", priced=True) == {}
    assert tol.check({"mae": 0.5, "ciede2000_mean": 20.0}, "my_bay", "fog", priced=True) == []
    assert tol.check({"mae": 0.5}, "my_bay", "fog", {"mae": 0.1}, priced=True)
    assert tol.unjudged_note("calm") is None
    assert "my_bay" in tol.unjudged_note("my_bay") and "not judged" in tol.unjudged_note("my_bay")


@pytest.mark.gl
@pytest.mark.mitsuba
def test_user_scene_compares_with_exit_0_and_a_note(tmp_path):
    scene = _user_scene(tmp_path)
    out = tmp_path / "o"
    r = _run(scene, "--experiments", "fresnel,deep", "--size", SIZE, "--spp", "2", "--out", out)
    assert r.exit_code == 0, r.output
    assert "ocean-ref compare: note: scene 'my_bay' has no [compare.my_bay.*] bounds" in r.stderr
    m = json.loads((out / "metrics.json").read_text())
    assert m["within_tolerance"] and m["trustworthy"]
    assert any("my_bay" in n and "not judged" in n for n in m["scene_notes"])
    assert "my_bay" in (out / "report.md").read_text()
    # the prices are far above the control's 1e-3 (what used to fail every user's compare)
    assert m["experiments"]["fresnel"]["comparisons"][0]["metrics"]["mae"] > 1e-3
    assert m["experiments"]["deep"]["comparisons"][0]["metrics"]["mae"] > 1e-3

    # the user's own bounds judge the prices: --tolerances FILE with a section for the scene ...
    tol = tmp_path / "mine.toml"
    tol.write_text("[compare.default]\nmae = 1e-3\n\n[compare.my_bay.fresnel]\n"
                   'reason = "my own bound"\nmae = [0.0, 1e-6]\n')
    r = _run(scene, "--experiments", "fresnel", "--size", SIZE, "--spp", "2", "--out", tmp_path / "o2",
             "--tolerances", tol, "--quiet")
    assert r.exit_code == 1 and "fresnel: mae" in r.stdout and "my own bound" in r.stdout
    assert "no [compare.my_bay.*] bounds" not in r.stderr
    # ... or --tolerance for the run
    r = _run(scene, "--experiments", "fresnel", "--size", SIZE, "--spp", "2", "--out", tmp_path / "o3",
             "--tolerance", "ciede2000_mean=1e-6", "--quiet")
    assert r.exit_code == 1 and "fresnel: ciede2000_mean" in r.stdout
