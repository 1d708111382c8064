"""``ocean-ref compare A.exr B.exr``: exit codes, outputs, atomicity, determinism; the tolerance file."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from typer.testing import CliRunner

from ocean_ref.cli import app
from ocean_ref.errors import ToleranceError
from ocean_ref.tolerances import DEFAULT_PATH, load_tolerances, parse_tolerance_options
from realtime.exr import read_exr, write_exr
from tests import regen_compare as rc

ROOT = Path(__file__).resolve().parents[1]
RNG = np.random.default_rng(5)
H, W = 24, 40


def _run(*args):
    return CliRunner().invoke(app, ["compare", *map(str, args), "--quiet"])


@pytest.fixture()
def images(tmp_path):
    """ref.exr (with variance and capture-like layers), close.exr (within tolerance), far.exr (outside)."""
    ref = (RNG.random((H, W, 3)) * 0.8 + 0.1).astype(np.float32)
    var = np.full((H, W, 3), 1e-6, np.float32)
    dist = np.tile(np.linspace(1.0, 500.0, W, dtype=np.float32), (H, 1))
    mask = np.ones((H, W), np.float32)
    mask[:4] = 0.0  # top rows are sky
    write_exr(tmp_path / "ref.exr", {"RGB": ref, "variance": var, "distance": dist, "mask": mask})
    write_exr(tmp_path / "close.exr", {"RGB": ref + np.float32(1e-5)})
    write_exr(tmp_path / "far.exr", {"RGB": ref + np.float32(0.05)})
    return tmp_path


def test_within_tolerance_exit_0_and_outputs(images):
    out = images / "out"
    r = _run(images / "close.exr", images / "ref.exr", "--out", out)
    assert r.exit_code == 0, r.output
    assert "PASS" in r.stdout
    names = {p.name for p in out.iterdir()}
    assert {"error.exr", "metrics.json", "report.md", "report.html", "test.png", "reference.png",
            "error_absolute.png", "error_relative.png", "error_ciede2000.png", "error_flip.png",
            "error_zscore.png"} <= names
    assert not [n for n in names if n.startswith(".")]  # no temporary files
    assert "manifest.json" in names
    err = read_exr(out / "error.exr")
    assert {"absolute", "relative", "ciede2000", "flip", "zscore"} <= set(err.layers)
    np.testing.assert_allclose(err.layers["absolute"], 1e-5, rtol=0.1)
    np.testing.assert_allclose(err.layers["zscore"], 1e-5 / 1e-3, rtol=0.1)
    rec = json.loads((out / "metrics.json").read_text())
    assert rec["passed"] is True and rec["violations"] == []
    assert rec["metrics"]["mae"] == pytest.approx(1e-5, rel=0.1)
    assert rec["metrics"]["outside_noise_fraction"] == 0.0
    assert rec["hdr_flip_parameters"]["start_exposure"] <= rec["hdr_flip_parameters"]["stop_exposure"]
    # bands from the distance layer, over the water mask (20 of 24 rows)
    dist_rows = [b for b in rec["bands"] if b["quantity"] == "distance_m"]
    assert sum(b["pixels"] for b in dist_rows) == 20 * W
    html = (out / "report.html").read_text()
    assert 'src="data:image/png;base64,' in html and "src=\"error" not in html


def test_outside_tolerance_exit_1_and_override(images):
    r = _run(images / "far.exr", images / "ref.exr", "--out", images / "o1")
    assert r.exit_code == 1, r.output
    assert "FAIL: mae = 0.05" in r.stdout and "tolerances.toml [compare.default]" in r.stdout
    rec = json.loads((images / "o1" / "metrics.json").read_text())
    assert [v["metric"] for v in rec["violations"]][0] == "mae" and rec["passed"] is False
    assert rec["metrics"]["outside_noise_fraction"] == 1.0  # 0.05 >> 3 sigma = 3e-3
    # loosen by option: --tolerance wins over the file (ciede2000 too; psnr is a minimum)
    r = _run(images / "far.exr", images / "ref.exr", "--out", images / "o2", "--tolerance", "mae=0.06",
             "--tolerance", "ciede2000_mean=100", "--tolerance", "psnr=25")
    assert r.exit_code == 0, r.output
    r = _run(images / "far.exr", images / "ref.exr", "--out", images / "o3", "--tolerance", "mae=0.06",
             "--tolerance", "ciede2000_mean=100", "--tolerance", "psnr=27")  # 20 log10(1/0.05) = 26.02
    assert r.exit_code == 1 and "psnr = 26.02" in r.stdout and "must be >= 27" in r.stdout


def test_json_output_equals_metrics_json_and_rerun_identical(images):
    out = images / "j"
    r = _run(images / "far.exr", images / "ref.exr", "--out", out, "--json")
    assert r.exit_code == 1
    first = (out / "metrics.json").read_bytes()
    assert json.loads(r.stdout) == json.loads(first)
    r2 = _run(images / "far.exr", images / "ref.exr", "--out", out, "--json")
    assert r2.exit_code == 1 and (out / "metrics.json").read_bytes() == first


def test_size_mismatch_exit_3(images):
    write_exr(images / "small.exr", {"RGB": np.zeros((H, W - 1, 3), np.float32)})
    r = _run(images / "small.exr", images / "ref.exr", "--out", images / "o")
    assert r.exit_code == 3
    assert "is 39x24 but" in r.stderr and "is 40x24 pixels" in r.stderr
    assert len(r.stderr.strip().splitlines()) == 1
    assert not (images / "o").exists()  # nothing written after a failure


def test_channel_mismatch_exit_3(images):
    write_exr(images / "rgba.exr", {"RGBA": np.ones((H, W, 4), np.float32)})
    r = _run(images / "rgba.exr", images / "ref.exr", "--out", images / "o")
    assert r.exit_code == 3 and "channels R,G,B,A" in r.stderr


def test_missing_and_corrupt_exit_4(images):
    r = _run(images / "nope.exr", images / "ref.exr", "--out", images / "o")
    assert r.exit_code == 4 and "nope.exr: no such file" in r.stderr
    (images / "bad.exr").write_bytes(b"\x76\x2f\x31\x01" + b"garbage" * 20)
    r = _run(images / "bad.exr", images / "ref.exr", "--out", images / "o")
    assert r.exit_code == 4 and "not a readable EXR" in r.stderr
    assert len(r.stderr.strip().splitlines()) == 1 and "Traceback" not in r.output


def test_unwritable_out_exit_4(images):
    (images / "blocker").write_text("a file, not a folder")
    r = _run(images / "close.exr", images / "ref.exr", "--out", images / "blocker" / "sub")
    assert r.exit_code == 4 and "cannot write here" in r.stderr
    assert (images / "blocker").read_text() == "a file, not a folder"


def test_usage_errors_exit_2(images):
    r = CliRunner().invoke(app, ["compare", str(images / "close.exr"), str(images / "ref.exr"), "--bogus"])
    assert r.exit_code == 2
    r = _run(images / "close.exr", images / "ref.exr", "--tolerance", "ssim=0.9")
    assert r.exit_code == 2 and "unknown metric" in r.stderr
    r = _run(images / "close.exr", images / "ref.exr", "--tolerance", "mae")
    assert r.exit_code == 2 and "expected metric=number" in r.stderr
    r = _run(images / "close.exr", images / "ref.exr", "--spp", "4")
    assert r.exit_code == 2 and "only for a scene" in r.stderr
    r = _run(images / "close.exr")
    assert r.exit_code == 2 and "needs two images" in r.stderr
    r = _run(images / "close.png", images / "ref.exr")
    assert r.exit_code == 2 and "scene (.toml) or an image (.exr)" in r.stderr
    (images / "bad.toml").write_text("[compare.default]\nmae = 'small'\n")
    r = _run(images / "close.exr", images / "ref.exr", "--tolerances", images / "bad.toml")
    assert r.exit_code == 2 and "bad.toml: 'compare.default.mae': a bound must be a finite number" in r.stderr


def test_nonfinite_pixels_reported_and_fail(images):
    t = read_exr(images / "close.exr").rgb.copy()
    t[3, 5, 1] = np.nan
    t[7, 9, :] = np.inf
    write_exr(images / "nan.exr", {"RGB": t})
    r = _run(images / "nan.exr", images / "ref.exr", "--out", images / "o")
    assert r.exit_code == 1
    assert "nonfinite_pixels = 2 is outside its tolerance" in r.stdout
    rec = json.loads((images / "o" / "metrics.json").read_text())
    assert rec["metrics"]["nonfinite_pixels"] == 2
    assert rec["metrics"]["mae"] == pytest.approx(1e-5, rel=0.1)  # finite pixels still measured
    assert any("2 of 960 pixels are not finite (1 with NaN, 1 with inf), first at pixel (3, 5)" in d
               for d in rec["diagnostics"])


def test_console_script_streams(images):
    """The installed entry point: results on stdout, progress on stderr, real exit status."""
    exe = Path(sys.executable).with_name("ocean-ref")
    p = subprocess.run([str(exe), "compare", str(images / "far.exr"), str(images / "ref.exr"), "--out",
                        str(images / "cs")], capture_output=True, text=True, timeout=120,
                       env={**os.environ, "PYTHONWARNINGS": "ignore"})
    assert p.returncode == 1
    assert p.stdout.splitlines()[1].split() == ["metric", "value", "tolerance", "status"]
    assert "ocean-ref compare: metrics of far.exr against ref.exr" in p.stderr
    assert "metric" not in p.stderr.split("ocean-ref compare:")[0]


def test_help_documents_rules_and_exit_codes():
    r = CliRunner().invoke(app, ["compare", "--help"], terminal_width=200)
    text = " ".join(r.stdout.split())
    assert r.exit_code == 0
    assert "[compare.default]" in text and "value <= bound" in text
    assert "3 incompatible images" in text and "4 read, write or render error" in text


# --- tolerance file ------------------------------------------------------------------------------------

def _tol(tmp_path, text) -> Path:
    p = tmp_path / "tolerances.toml"
    p.write_text(text)
    return p


def test_repository_tolerance_file_loads():
    t = load_tolerances()
    assert Path(t.path) == DEFAULT_PATH == ROOT / "tolerances.toml"
    assert t.default["mae"] == 1e-3 and t.default["nonfinite_pixels"] == 0
    for ov in t.overrides.values():
        assert ov.reason


def test_override_needs_reason(tmp_path):
    p = _tol(tmp_path, "[compare.default]\nmae = 1e-3\n[compare.ocean.fresnel]\nmae = 0.05\n")
    with pytest.raises(ToleranceError,
                       match=r"tolerances.toml: 'compare.ocean.fresnel.reason': every override"):
        load_tolerances(p)
    p = _tol(tmp_path, "[compare.default]\n[compare.ocean.fresnel]\nreason = '  '\nmae = 0.05\n")
    with pytest.raises(ToleranceError, match="non-empty reason"):
        load_tolerances(p)


@pytest.mark.parametrize(("text", "match"), [
    ("[golden.realtime]\n", r"'compare.default': missing"),
    ("[compare.default]\nssim = 0.9\n", r"'compare.default.ssim': unknown metric; allowed: mae"),
    ("[compare.default]\nmae = true\n", "finite number"),
    ("[compare.default]\nmae = nan\n", "finite number"),
    ("[compare.default]\n[compare.ocean]\nfresnel = 3\n", r"'compare.ocean.fresnel': expected a table"),
    ("[compare.default]\ncompare = [\n", "not valid TOML"),
    ("[compare.default]\nmae = [0.1]\n", r"'compare.default.mae': an interval is \[lo, hi\]"),
    ("[compare.default]\nmae = [0.2, 0.1]\n", "lo must not exceed hi"),
    ("[compare.default]\nmae = [0.1, inf]\n", "finite number"),
    ("[compare.default]\n[compare.o.fog]\nreason = 'r'\nmse = [0, 1]\n", r"'compare.o.fog.mse': unknown"),
])
def test_tolerance_file_errors(tmp_path, text, match):
    with pytest.raises(ToleranceError, match=match):
        load_tolerances(_tol(tmp_path, text))


def test_missing_tolerance_file(tmp_path):
    with pytest.raises(ToleranceError, match="tolerance file not found"):
        load_tolerances(tmp_path / "none.toml")


def test_check_directions_overrides_and_sources(tmp_path):
    p = _tol(tmp_path, "[compare.default]\nmae = 1e-3\npsnr = 40\n"
                       "[compare.ocean.fresnel]\nreason = 'the power term is the point'\nmae = 0.05\n")
    t = load_tolerances(p)
    m = {"mae": 0.01, "psnr": 45.0, "rmse": 9.0, "ciede2000_mean": None}
    v = t.check(m)
    assert [x.metric for x in v] == ["mae"] and "[compare.default]" in str(v[0])
    assert t.check(m, "ocean", "fresnel") == []  # override applies to that scene and experiment only
    assert [x.metric for x in t.check(m, "ocean", "fog")] == ["mae"]
    b = t.bounds("ocean", "fresnel")["mae"]
    assert b.value == 0.05 and "the power term is the point" in b.source
    assert [x.metric for x in t.check({"psnr": 39.9})] == ["psnr"]  # higher is better: a minimum
    assert [x.metric for x in t.check({"mae": float("nan")})] == ["mae"]  # NaN never passes
    assert t.check({"mae": 0.01}, extra={"mae": 0.02}) == []
    assert parse_tolerance_options(["mae=0.5", "psnr = 30"]) == {"mae": 0.5, "psnr": 30.0}
    with pytest.raises(ToleranceError, match="metric=number"):
        parse_tolerance_options(["mae=inf"])


def test_interval_bounds_fail_either_way(tmp_path):
    """``metric = [lo, hi]``: a price that halves fails as a price that doubles does, both sides inclusive."""
    p = _tol(tmp_path, "[compare.default]\nmae = 1e-3\n[compare.ocean.fog]\nreason = 'measured 0.2'\n"
                       "mae = [0.16, 0.25]\npsnr = [20, 30]\n")
    t = load_tolerances(p)
    b = t.bounds("ocean", "fog")["mae"]
    assert b.two_sided and b.value == (0.16, 0.25) and b.upper == 0.25 and b.text() == "in [0.16, 0.25]"
    for x, failed in ((0.2, []), (0.16, []), (0.25, []), (0.1, ["mae"]), (0.4, ["mae"]),
                      (float("nan"), ["mae"])):
        assert [v.metric for v in t.check({"mae": x}, "ocean", "fog")] == failed, x
    # an interval ignores the metric's direction: psnr (higher is better) fails above it too
    assert [v.metric for v in t.check({"psnr": 35.0}, "ocean", "fog")] == ["psnr"]
    v = t.check({"mae": 0.1}, "ocean", "fog")[0]
    assert "must be in [0.16, 0.25]" in str(v) and "measured 0.2" in str(v)
    assert t.bounds()["mae"].upper == 1e-3 and t.bounds()["mae"].text() == "<= 0.001"


def test_scene_mode_argument_errors(images):
    scene = ROOT / "scenes" / "calm.toml"
    r = _run(scene, images / "ref.exr")
    assert r.exit_code == 2 and "a scene takes no second argument" in r.stderr
    r = _run(scene, "--flip-exposure", "-1,1")
    assert r.exit_code == 2 and "--flip-exposure: only in image-pair mode" in r.stderr
    r = _run(scene, "--experiments", "sharpness", "--out", images / "s")
    assert r.exit_code == 2 and "unknown experiment 'sharpness'" in r.stderr
    assert not (images / "s").exists()


def test_eye_recovered_from_position_and_distance_layers():
    from ocean_ref.report.image_pair import eye_from_layers

    eye = np.array([3.0, 12.0, -40.0])
    p = np.stack(np.meshgrid(np.linspace(-50, 50, 9), [0.0], np.linspace(10, 200, 7)), -1).reshape(-1, 3)
    p[:, 1] = RNG.uniform(-1.0, 1.0, len(p))  # waves
    d = np.linalg.norm(p - eye, axis=-1)
    np.testing.assert_allclose(eye_from_layers(p, d), eye, atol=1e-6)
    assert eye_from_layers(p, d * 1.2) is None  # distances from no single eye
    assert eye_from_layers(p[:3], d[:3]) is None
    p[:, 1] = 2.5  # flat water at y = 2.5: the eye is the one above it
    np.testing.assert_allclose(eye_from_layers(p, np.linalg.norm(p - eye, axis=-1)), eye, atol=1e-6)


def test_incidence_bands_from_capture_layers(tmp_path):
    eye = np.array([0.0, 10.0, 0.0])
    x, z = np.meshgrid(np.linspace(-30, 30, 16), np.linspace(5, 80, 12))
    P = np.stack([x, np.zeros_like(x), z], -1).astype(np.float32)
    N = np.broadcast_to(np.array([0.0, 1.0, 0.0], np.float32), P.shape).copy()
    dist = np.linalg.norm(P - eye, axis=-1).astype(np.float32)
    P[0], N[0], dist[0] = 0.0, 0.0, 0.0  # the first row misses the water (sky): in no band
    ref = np.full(P.shape, 0.3, np.float32)
    write_exr(tmp_path / "ref.exr", {"RGB": ref, "P": P, "N": N, "distance": dist})
    write_exr(tmp_path / "t.exr", {"RGB": ref + np.float32(0.01)})
    r = _run(tmp_path / "t.exr", tmp_path / "ref.exr", "--out", tmp_path / "o", "--tolerance", "mae=0.02",
             "--tolerance", "ciede2000_mean=5")
    assert r.exit_code == 0, r.output
    rec = json.loads((tmp_path / "o" / "metrics.json").read_text())
    ang = np.degrees(np.arccos(10.0 / dist[1:]))  # flat water: cos theta = eye height / distance
    for row in (b for b in rec["bands"] if b["quantity"] == "incidence_deg"):
        hi_ok = ang <= row["hi"] if row["hi"] == 90.0 else ang < row["hi"]
        assert row["pixels"] == int(((ang >= row["lo"]) & hi_ok).sum())
    for q in ("incidence_deg", "distance_m"):
        assert sum(b["pixels"] for b in rec["bands"] if b["quantity"] == q) == 11 * 16


def test_bad_variance_and_all_nan(images):
    ref = read_exr(images / "ref.exr").rgb
    write_exr(images / "negvar.exr", {"RGB": ref, "variance": np.full(ref.shape, -1.0, np.float32)})
    r = _run(images / "close.exr", images / "negvar.exr", "--out", images / "o")
    assert r.exit_code == 4 and "negvar.exr: variance: 2880 negative values" in r.stderr  # 960 px x 3
    write_exr(images / "allnan.exr", {"RGB": np.full(ref.shape, np.nan, np.float32)})
    r = _run(images / "allnan.exr", images / "ref.exr", "--out", images / "o2")
    assert r.exit_code == 1 and "nonfinite_pixels = 960" in r.stdout
    rec = json.loads((images / "o2" / "metrics.json").read_text())
    assert rec["metrics"]["mae"] is None  # nothing finite to measure: None, never NaN
    write_exr(images / "grey.exr", {"RGB": ref[..., :1].repeat(3, -1)})
    r = _run(images / "grey.exr", images / "ref.exr", "--out", images / "o3", "--json")
    assert json.loads(r.stdout)["metrics"]["mae"] > 0


def test_failure_while_writing_leaves_no_partial_file(images, monkeypatch):
    import realtime.exr as exr

    real_replace = os.replace

    def failing_replace(src, dst):
        if str(dst).endswith("report.html"):
            raise OSError(28, "No space left on device")
        return real_replace(src, dst)

    monkeypatch.setattr(exr.os, "replace", failing_replace)
    out = images / "w"
    r = _run(images / "close.exr", images / "ref.exr", "--out", out)
    assert r.exit_code == 4 and f"{out}/report.html: cannot write: No space left on device" in r.stderr
    assert not out.exists()  # the report is one unit: nothing of the failed run is left
    assert not [p.name for p in images.iterdir() if p.name.startswith(".")]  # nor its temporary folder


def _scene_with_sky(tmp_path, sky):
    write_exr(tmp_path / "sky.exr", {"RGB": sky})
    p = tmp_path / "s.toml"
    p.write_text('[camera]\neye = [0.0, 5.0, 0.0]\ntarget = [-14.0, 0.5, 22.0]\n'
                 '[environment]\nfile = "sky.exr"\n[waves]\nstrategy = "sines"\n')
    return p


@pytest.mark.gl
@pytest.mark.mitsuba
@pytest.mark.parametrize("bad", [np.nan, np.inf, -np.inf])
def test_scene_mode_nonfinite_sky_exit_4_one_line(tmp_path, bad):
    sky = np.ones((16, 32, 3), np.float32)
    sky[5, 7, 1] = bad
    scene = _scene_with_sky(tmp_path, sky)
    r = _run(scene, "--experiments", "control", "--size", "32x18", "--spp", "2", "--out", tmp_path / "o")
    assert r.exit_code == 4, r.stderr
    lines = [ln for ln in r.stderr.splitlines() if ln.startswith("ocean-ref: error:")]
    assert len(lines) == 1 and "sky.exr" in lines[0] and "NaN or infinite" in lines[0]
    assert "Traceback" not in r.stderr and not (tmp_path / "o" / "metrics.json").exists()


@pytest.mark.gl
@pytest.mark.mitsuba
def test_scene_mode_negative_sky_pixels_are_clipped_with_a_note(tmp_path):
    sky = np.full((16, 32, 3), 0.5, np.float32)
    sky[3, 4] = -2.0
    scene = _scene_with_sky(tmp_path, sky)
    r = _run(scene, "--experiments", "control", "--size", "32x18", "--spp", "2", "--out", tmp_path / "o")
    assert r.exit_code in (0, 1), r.stderr  # judged, not crashed
    assert "3 negative channel values (min -2) clipped to 0" in r.stderr
    m = json.loads((tmp_path / "o" / "metrics.json").read_text())
    assert m["control"] and np.isfinite(m["experiments"]["control"]["comparisons"][0]["metrics"]["mae"])


@pytest.mark.gl
@pytest.mark.mitsuba
def test_scene_mode_one_sample_is_a_usage_error(tmp_path):
    r = _run(ROOT / "scenes" / "calm.toml", "--spp", "1", "--out", tmp_path / "o")
    assert r.exit_code == 2 and "at least 2 samples per pixel" in r.stderr
    assert not (tmp_path / "o").exists()


def test_price_intervals_are_the_stated_rule_of_the_stored_prices():
    """Every [compare.<scene>.<experiment>] bound is the two-sided interval of tolerances.toml's rule
    applied to the prices stored in the scene's baseline (no bound loosened by hand), every stored price
    lies inside it, and a stored price that halves or doubles leaves it (the CIEDE2000 interval bites
    even where the path-traced MAE spreads widely between seeds). Reads files only: no rendering."""
    tol = load_tolerances()
    seen = 0
    for f in sorted(rc.BASELINE_DIR.glob("*.json")):
        data = json.loads(f.read_text())
        scene = data["metadata"]["scene"]
        assert data["seed_spread"]["seeds"] == list(rc.SPREAD_SEEDS), f
        for exp in data["headline"]:
            if exp == "control":
                continue
            bounds = tol.bounds(scene, exp)
            for k in rc.JUDGED:
                prices = rc.measured_prices(data, exp, k)
                b = bounds[k]
                assert b.two_sided and b.value == rc.price_interval(prices), (scene, exp, k, b.value)
                assert all(b.passes(p) for p in prices), (scene, exp, k)
            for factor in (0.5, 2.0):
                for i in range(len(rc.measured_prices(data, exp, rc.JUDGED[0]))):
                    moved = {k: factor * rc.measured_prices(data, exp, k)[i] for k in rc.JUDGED}
                    if not any(moved.values()):  # a price of exactly 0 (reflection on a flat sea):
                        moved = dict.fromkeys(rc.JUDGED, 1e-9)  # [0, 0] fails any price at all
                    assert tol.check(moved, scene, exp), (scene, exp, factor, moved)
            seen += 1
    assert seen == 6 * len(rc.scene_files())
