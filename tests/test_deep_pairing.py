"""The deep experiment pairs its two physical renders by common random numbers.

The constant-colour side (``deep_model = emitter``) is rendered through a clear water medium by
``volpath``, like the medium side, so that pass k of both consumes the same random numbers up to the
surface: the sun's mirror images on the smooth water, drawn alike on both sides, cancel in the
difference. The clear medium must not change the emitter render's expectation. Mitsuba at 64x36."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

ROOT = Path(__file__).resolve().parents[1]
SMALL = (64, 36)


@pytest.mark.gl
@pytest.mark.mitsuba
@pytest.mark.parametrize("seed", [0, 1])
def test_clear_water_pairs_the_deep_renders(seed):
    from ocean_ref.experiments.base import Renders, paired_variance, water_mask, with_base
    from realtime.scene import load_scene

    sc = load_scene(ROOT / "scenes" / "gerstner_perlin.toml", [f"reference.seed={seed}"])
    r = Renders(sc, SMALL, float(sc.time.t), 32, progress=False)
    path = r.reference("physical", **with_base(reference__deep_model="emitter"))
    clear = r.reference("physical", clear_water=True, **with_base(reference__deep_model="emitter"))
    medium = r.reference("physical", **with_base(reference__deep_model="medium"))
    assert path.metadata["passes"] == clear.metadata["passes"] == 16
    w = water_mask(path, clear, medium)

    # the same expectation: a paired t-test of the passes' water means (the image mean's spread holds
    # the glints' heavy tail), and the per-pixel differences centred on 0 in units of their sigma
    d = np.stack([np.asarray(c, np.float64)[w].mean() - np.asarray(p, np.float64)[w].mean()
                  for c, p in zip(clear.pass_means, path.pass_means, strict=True)])
    t = d.mean() / (d.std(ddof=1) / np.sqrt(d.size))
    assert abs(t) < 4.0, t
    v = paired_variance(clear.pass_means, path.pass_means, path.pass_counts)[w]
    dd = (np.asarray(clear.rgb, np.float64) - np.asarray(path.rgb, np.float64))[w]
    z = dd[v > 0] / np.sqrt(v[v > 0])
    assert abs(z.mean()) < 4.0 * np.sqrt(15 / 13 / z.size), z.mean()

    # and the pairing: the paired variance of clear-emitter - medium is far below that of
    # path-emitter - medium, whose random numbers part at the first surface (measured 15x, 7e5x and
    # 2e6x at seeds 1, 0 and 2: it depends on the mirrored sun samples that happen to be drawn)
    v_path = paired_variance(path.pass_means, medium.pass_means, path.pass_counts)[w].sum()
    v_clear = paired_variance(clear.pass_means, medium.pass_means, path.pass_counts)[w].sum()
    assert v_path > 4.0 * v_clear, (v_path, v_clear)
