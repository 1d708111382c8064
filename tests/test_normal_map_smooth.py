"""The smooth normal-map variant (waves.normal_map_feature > 1): tiles, is smooth in space and time."""

from __future__ import annotations

import numpy as np

from realtime.noise import perlin3, tile_blend
from realtime.waves.normal_map import ROTATION, normal_map, smooth_height_map

S, F = 64, 8.0


def test_period_is_exact():
    j = np.arange(S)
    np.testing.assert_allclose(smooth_height_map(S, 0.7, F, np.full(S, S), j),
                               smooth_height_map(S, 0.7, F, np.zeros(S), j), atol=1e-6)
    np.testing.assert_allclose(smooth_height_map(S, 0.7, F, j, np.full(S, S)),
                               smooth_height_map(S, 0.7, F, j, np.zeros(S)), atol=1e-6)


def test_equals_float64_perlin_formula():
    i, j = np.meshgrid(np.arange(S, dtype=float), np.arange(S, dtype=float), indexing="ij")
    c, s = np.cos(ROTATION), np.sin(ROTATION)

    def n(a, b):
        return perlin3((a * c - b * s) / F, (a * s + b * c) / F, 0.7)

    want = tile_blend(n(i, j), n(i - S, j), n(i - S, j - S), n(i, j - S), i, j, S, S)
    np.testing.assert_allclose(smooth_height_map(S, 0.7, F), want, atol=2e-5)
    np.testing.assert_allclose(smooth_height_map(S, 0.7, F, i.astype(int), j.astype(int)), want, atol=2e-5)


def test_smooth_in_time_unlike_the_thesis_map():
    a, b = normal_map(S, 1.0, F, 0.3), normal_map(S, 1.0025, F, 0.3)
    assert np.abs(a - b).max() < 1e-2  # 2.5 ms later: almost the same bumps
    ta, tb = normal_map(S, 1.0), normal_map(S, 1.0025)
    assert np.abs(ta - tb).mean() > 0.05  # the thesis' map: a new noise layer every millisecond


def test_unit_normals_and_wraparound_continuity():
    m = normal_map(S, 2.0, F, 0.3)
    n = m * 2 - 1
    np.testing.assert_allclose(np.linalg.norm(n, axis=-1), 1.0, atol=1e-6)
    # neighbours across the wrap differ no more than interior neighbours do (it tiles seamlessly)
    assert np.abs(m[0] - m[-1]).max() <= 1.5 * np.abs(np.diff(m, axis=0)).max()
    assert np.abs(m[:, 0] - m[:, -1]).max() <= 1.5 * np.abs(np.diff(m, axis=1)).max()
