"""Physical-mode regression against the stored references, variance-aware (bounds: tolerances.toml)."""

from __future__ import annotations

import numpy as np
import pytest

from ocean_ref.twin import render_reference
from ocean_ref.twin.stats import welch_t_test
from realtime.exr import read_exr
from tests import regen_reference as regen

pytestmark = [pytest.mark.mitsuba, pytest.mark.slow]
TOL = regen.settings()


def _compare(ref, stored, floor_scale: float = 1.0):
    spp = int(TOL["spp"])
    return welch_t_test(ref.rgb, ref.variance, ref.dof, stored.rgb, stored.layers["variance"],
                        stored.metadata["dof"], level=float(TOL["significance_level"]),
                        variance_floor=floor_scale * float(TOL["variance_floor_per_sample"]) / spp)


@pytest.mark.parametrize("name", list(regen.CASES))
def test_physical_matches_stored_reference(name):
    stored = read_exr(regen.OUT / f"{name}.exr")
    fr = regen.case_frame(name)
    assert stored.metadata["scene_digest"] == fr.scene.digest(), \
        "the case's scene changed: regenerate with python -m tests.regen_reference (and say why)"
    assert stored.metadata["seed"] == regen.REF_SEED and stored.metadata["spp"] == TOL["spp"]
    ref = render_reference(fr, "physical", progress=False)  # seed = scene.reference.seed = 0
    assert ref.seed != regen.REF_SEED and ref.rgb.shape == stored.rgb.shape
    np.testing.assert_array_equal(ref.layers["mask"], stored.layers["mask"])
    r = _compare(ref, stored)
    assert r.passed, f"{name}: {r.failures} of {r.count} tests fail (p_min {r.p_min:.3g} <= {r.alpha:.3g})"
    assert r.mean_t2 <= float(TOL["mean_t2_max"]) * r.expected_t2, r


def test_regression_detects_a_small_change():
    """Not vacuous: a 3 % darker deep-water emitter is caught by the same bounds."""
    name = "swell_emitter"
    stored = read_exr(regen.OUT / f"{name}.exr")
    fr = regen.case_frame(name)
    darker = fr.with_scene(fr.scene.with_values(water__deep_colour=[0.32 * 0.97, 0.39 * 0.97, 0.56 * 0.97]))
    ref = render_reference(darker, "physical", progress=False)
    r = _compare(ref, stored)
    assert not (r.passed and r.mean_t2 <= float(TOL["mean_t2_max"]) * r.expected_t2), r
