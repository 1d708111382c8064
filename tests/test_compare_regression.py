"""Regression of ``ocean-ref compare`` on every shipped scene against tolerances.toml and stored baselines.

A small compare (160x90, 8 spp, every experiment; see :mod:`tests.regen_compare`) per scene file:

1. every experiment's headline metrics lie within the ``[compare.*]`` bounds of ``tolerances.toml``
   (``[compare.default]`` for the control, ``[compare.<scene>.<experiment>]`` two-sided intervals
   with reasons for the priced shortcuts: a price that halves fails as one that doubles does);
2. the control is below its ``mae`` bound (1e-3) on every scene (the two renderers are aligned);
3. where the run is reproducible (same Mitsuba variant, GL renderer and CPU kind as the stored baseline), the
   metrics equal the baseline ``tests/references/compare/<scene>.json`` to ``BASELINE_RTOL``.

Baselines change only through ``python -m tests.regen_compare``.
"""

from __future__ import annotations

import json

import pytest

from ocean_ref.tolerances import load_tolerances
from tests import regen_compare as rc

pytestmark = [pytest.mark.slow, pytest.mark.gl, pytest.mark.mitsuba]

SCENES = rc.scene_files()


@pytest.fixture(scope="module")
def env():
    return rc.environment()


@pytest.mark.parametrize("path", SCENES, ids=[p.stem for p in SCENES])
def test_compare_within_tolerance_and_baseline(path, tmp_path, env):
    res = rc.run_small(path, tmp_path)
    head = rc.headline(res.metrics)
    assert list(head) == ["control", "fresnel", "deep", "foam", "fog", "specular", "reflection"]

    # 1. tolerances.toml: no violation; the bounds of the priced shortcuts come from reasoned overrides
    tol = load_tolerances()
    assert res.violations == [], "\n".join(res.violations)
    for exp in head:
        if exp != "control":
            assert (path.stem, exp) in tol.overrides, f"no [compare.{path.stem}.{exp}] in tolerances.toml"
            assert tol.overrides[(path.stem, exp)].reason

    # 2. the control: both renderers see the same world
    assert head["control"]["mae"] < tol.bounds(path.stem, "control")["mae"].upper
    assert res.trustworthy
    # each priced shortcut costs more than the alignment error (else the experiment measures nothing)
    for exp in ("fresnel", "deep", "fog", "specular"):
        assert head[exp]["mae"] > head["control"]["mae"], exp
    # the inter-reflections cost something wherever the waves occlude a reflection; a flat sea (the
    # thesis' start) has none, and there the two sides are the same samples (a price of exactly 0)
    n = res.metrics["experiments"]["reflection"]["numbers"]
    if n["occluded_pixels"] + n["into_surface_pixels"]:
        assert head["reflection"]["mae"] > head["control"]["mae"], n
    else:
        assert n["shortcut_pixels"] == 0 and head["reflection"]["mae"] == 0.0, n

    # 3. the stored baseline
    base_file = rc.BASELINE_DIR / f"{path.stem}.json"
    assert base_file.is_file(), f"missing baseline {base_file}: run python -m tests.regen_compare"
    base = json.loads(base_file.read_text())
    meta = base["metadata"]
    assert meta["size"] == list(rc.SIZE) and meta["spp"] == rc.SPP
    made, here = ((m.get("variant"), m.get("gl_renderer"), m.get("cpu")) for m in (meta, env))
    if made != here:
        pytest.skip(f"baseline made with {' / '.join(map(str, made))}, this run uses "
                    f"{' / '.join(map(str, here))}: only the tolerance bounds apply")
    changed = meta["scene_digest"] != res.metrics["scene_digest"]
    hint = (f" (and {path.name} or the scene schema changed since the baseline: digest "
            f"{meta['scene_digest']} -> {res.metrics['scene_digest']})" if changed else "")
    for exp, m in base["headline"].items():
        for k in rc.JUDGED:
            assert head[exp][k] == pytest.approx(m[k], rel=rc.BASELINE_RTOL, abs=1e-12), (
                f"{exp} {k} differs from the stored baseline{hint}; if the change is intended, "
                f"regenerate: python -m tests.regen_compare {path.stem}")

