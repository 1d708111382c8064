"""Golden-image regression of the real-time renderer: a 160x90 capture of every shipped scene against
its stored reference (tests/references/realtime/), judged by the ``[golden.realtime]`` rule of
tolerances.toml (see tests/regen_realtime.py: ``judge``). On failure the test, reference and diff
images go to out/golden-failures/realtime/<scene>/. A scene whose digest differs from the reference's
(it was edited, or the schema gained a key) is still judged by its pixels, with a warning to regenerate."""

from __future__ import annotations

import warnings

import pytest

from tests import regen_realtime as golden

pytestmark = pytest.mark.gl


@pytest.fixture(scope="module")
def gl(shared_gl):
    return shared_gl


@pytest.mark.parametrize("scene_file", golden.scene_files(), ids=lambda p: p.stem)
def test_capture_matches_the_stored_reference(gl, scene_file):
    from realtime.exr import read_exr

    ref_path = golden.REF_DIR / f"{scene_file.stem}.exr"
    assert ref_path.is_file(), (f"no reference for {scene_file.name}: create it with "
                                f"`python -m tests.regen_realtime {scene_file.stem}`")
    ref = read_exr(ref_path)
    sc, frame, res = golden.render_scene(scene_file)
    changed = ""
    if ref.metadata.get("scene_digest") != sc.digest():
        # e.g. a new schema key with a default: the scene's description changed, maybe not its pixels
        changed = (f"{scene_file.name} changed since its reference was made (digest "
                   f"{ref.metadata.get('scene_digest')} -> {sc.digest()}); if intended, regenerate: "
                   f"python -m tests.regen_realtime {scene_file.stem}")
        warnings.warn(changed, stacklevel=1)
    b = golden.bounds(scene_file.stem)
    ok, stats = golden.judge(res.rgb, res.layers["mask"], ref.layers["RGB"], ref.layers["mask"], b)
    if not ok:
        where = golden.write_failure(scene_file.stem, res.rgb, ref.layers["RGB"])
        pytest.fail(f"{scene_file.stem}: {stats} outside {b}; images in {where}" + (f"; {changed}" if changed
                                                                                     else ""))
    # the picture has both sky and water (a black or empty capture would be a regression too)
    water = res.layers["mask"] > 0.5
    assert 0.2 < water.mean() < 0.9
    assert res.rgb[~water].mean() > 0.05 and res.rgb[water].mean() > 0.01


def test_judge_rule_on_known_differences():
    import numpy as np

    b = golden.Bounds(mean_abs=0.01, p99=0.1, mask_mismatch=0.01)
    ref = np.zeros((10, 100, 3))
    mask = np.zeros((10, 100))
    test = ref.copy()
    test[0, :5] = 0.5  # 5 of 1000 pixels off by 0.5: mean 0.0025, p99 = 0 -> passes
    ok, s = golden.judge(test, mask, ref, mask, b)
    assert ok and s["mean_abs"] == pytest.approx(0.0025) and s["p99"] == 0 and s["max"] == 0.5
    test[0, :20] = 0.5  # 2 % of the pixels: the 99th percentile is 0.5 -> fails
    ok, s = golden.judge(test, mask, ref, mask, b)
    assert not ok and s["p99"] == pytest.approx(0.5)
    m2 = mask.copy()
    m2[:, :2] = 1  # 2 % of the coverage differs -> fails
    ok, s = golden.judge(ref, m2, ref, mask, b)
    assert not ok and s["mask_mismatch"] == pytest.approx(0.02)


def test_bounds_overrides_need_a_reason(tmp_path):
    t = tmp_path / "tol.toml"
    t.write_text("[golden.realtime]\nmean_abs = 1e-3\np99 = 1e-2\nmask_mismatch = 1e-3\n"
                 "[golden.realtime.storm]\np99 = 5e-2\nreason = \"spray\"\n"
                 "[golden.realtime.calm]\np99 = 1.0\n")
    assert golden.bounds("sines", t) == golden.Bounds(1e-3, 1e-2, 1e-3, "")
    assert golden.bounds("storm", t) == golden.Bounds(1e-3, 5e-2, 1e-3, "spray")
    with pytest.raises(ValueError, match=r"\[golden\.realtime\.calm\] overrides a bound without a reason"):
        golden.bounds("calm", t)
    # the shipped file states every default bound
    assert golden.bounds("sines") == golden.Bounds(2e-3, 2e-2, 3e-3, "")
