"""The Cox-Munk glint of the physical twin and the ``ocean-ref waves`` command."""

from __future__ import annotations

import json
import math
from pathlib import Path

import pytest
from typer.testing import CliRunner

from ocean_ref.cli import app
from ocean_ref.seastate import relations as rel
from ocean_ref.seastate.glint import GLINT_PLAN, glint_roughness
from ocean_ref.seastate.stats import measure
from ocean_ref.twin.physical import glint_alpha, phong_to_beckmann_alpha
from realtime.ocean import build_frame
from realtime.scene import load_scene

ROOT = Path(__file__).resolve().parents[1]
CALM = ROOT / "scenes" / "calm.toml"
SINES = ROOT / "scenes" / "sines.toml"


def test_glint_roughness_is_the_unresolved_cox_munk_slope_variance():
    sc = load_scene(CALM, ['reference.glint="cox_munk"'])
    g = glint_roughness(sc)
    st = measure(sc, plan=GLINT_PLAN, spectra=False)
    cm = rel.cox_munk(float(rel.u12p5(sc.waves.wind_speed)))
    resolved = st.resolved_slopes
    assert g.alpha == pytest.approx(math.sqrt(cm.total - resolved["total"].value), rel=1e-12)
    assert g.alpha_u == pytest.approx(math.sqrt(2 * (cm.upwind - resolved["upwind"].value)), rel=1e-12)
    assert g.alpha_v == pytest.approx(math.sqrt(2 * (cm.crosswind - resolved["crosswind"].value)), rel=1e-12)
    assert 0.0 < g.alpha < 0.2  # a calm Perlin sea leaves most of the 3 m/s slope variance to the BRDF
    # the twin takes it with reference.glint = cox_munk, and keeps the Phong mapping by default
    f = build_frame(sc, size=(32, 18))
    assert glint_alpha(f) == g.alpha
    f0 = build_frame(load_scene(CALM), size=(32, 18))
    assert glint_alpha(f0) == phong_to_beckmann_alpha(f0.shading.shininess)


def test_a_surface_steeper_than_cox_munk_leaves_a_smooth_glint():
    sc = load_scene(SINES, ['reference.glint="cox_munk"'])  # 8 sines with sum (ka)^2/2 > Cox-Munk at 6 m/s
    g = glint_roughness(sc)
    assert g.resolved_total.lo > rel.cox_munk_u10(6.0).total
    assert g.alpha == 0.0 and "smooth-surface limit" in g.note


@pytest.mark.gl
@pytest.mark.mitsuba
def test_specular_experiment_runs_with_the_cox_munk_glint(tmp_path):
    from ocean_ref.experiments import run_compare

    res = run_compare(CALM, out_dir=tmp_path / "c", spp=2, size=(64, 36), experiments="specular",
                      overrides=['reference.glint="cox_munk"'], progress=False, write_report=False)
    spec = res.metrics["experiments"]["specular"]
    sc = load_scene(CALM, ['reference.glint="cox_munk"'])
    assert spec["numbers"]["beckmann_alpha"] == pytest.approx(glint_roughness(sc).alpha)
    assert any("Cox-Munk glint" in n for n in spec["notes"])


# ----------------------------------------------------------------------------------------------------
# the command
SMALL = ["--frames", "8", "--grid", "32", "--extent", "64", "--quiet"]


def test_waves_command_writes_the_report_and_json(tmp_path):
    out = tmp_path / "w"
    r = CliRunner().invoke(app, ["waves", str(SINES), "--out", str(out), "--json", *SMALL])
    assert r.exit_code == 0, r.output
    data = json.loads(r.stdout)
    assert data["strategy"] == "sines" and data["references"]["pm_hs"] == pytest.approx(float(rel.hs_pm(6.0)))
    un = data["unresolved_slope_variance"]["total"]["value"]
    cm = rel.cox_munk_u10(6.0).total
    assert un == pytest.approx(max(cm - data["slope_variance"]["total"]["value"], 0.0))
    assert data["resolved_fraction"]["total"] == pytest.approx(data["slope_variance"]["total"]["value"] / cm)
    lo, hi = data["hs"]["interval"]
    assert lo <= data["hs"]["value"] <= hi
    for f in ("report.md", "report.html", "stats.json", "spectrum.png", "slopes.png", "whitecap.png"):
        assert (out / f).is_file(), f
    assert json.loads((out / "stats.json").read_text())["hs"] == data["hs"]
    # a second run replaces the folder whole (no temporary folders left beside it)
    r = CliRunner().invoke(app, ["waves", str(SINES), "--out", str(out), "--strategy", "perlin", *SMALL])
    assert r.exit_code == 0, r.output
    assert json.loads((out / "stats.json").read_text())["strategy"] == "perlin"
    assert [p.name for p in tmp_path.iterdir()] == ["w"]
    assert "Hs (m)" in r.stdout and r.stdout.strip().endswith("report.md")


@pytest.mark.parametrize("args, code, words", [
    (["--frames", "3"], 2, "--frames"),
    (["--strategy", "fft"], 2, "--strategy"),
    (["--interval", "0"], 2, "--interval"),
    (["--set", "waves.wind_speed=-1"], 2, "wind_speed"),
])
def test_waves_command_bad_input_is_one_line(tmp_path, args, code, words):
    r = CliRunner().invoke(app, ["waves", str(SINES), "--out", str(tmp_path / "o"), *SMALL, *args])
    assert r.exit_code == code
    err = r.stderr.strip().splitlines()
    assert len(err) == 1 and words in err[0] and "Traceback" not in r.output
    assert not (tmp_path / "o").exists()


def test_waves_command_unwritable_output_is_exit_4(tmp_path):
    blocker = tmp_path / "file"
    blocker.write_text("x")
    r = CliRunner().invoke(app, ["waves", str(SINES), "--out", str(blocker / "o"), *SMALL])
    assert r.exit_code == 4 and len(r.stderr.strip().splitlines()) == 1


def test_waves_command_never_replaces_a_foreign_folder(tmp_path):
    mine = tmp_path / "notes"
    mine.mkdir()
    (mine / "keep.txt").write_text("mine")
    r = CliRunner().invoke(app, ["waves", str(SINES), "--out", str(mine), *SMALL])
    assert r.exit_code == 4 and "not replacing it" in r.stderr
    assert [p.name for p in mine.iterdir()] == ["keep.txt"]
