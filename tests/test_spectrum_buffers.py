"""The spectral ocean's per-frame buffers (realtime/waves/spectrum.py): reused only where that
changes no answer."""

from __future__ import annotations

import numpy as np

from realtime.scene import Waves
from realtime.waves import make_strategy

WAVES = Waves(strategy="spectrum", fft_size=64, tile_sizes=(300.0, 48.0, 8.0))


def fresh(t):
    s = make_strategy("spectrum", WAVES)
    return s.fields(t).copy()


def test_fields_of_an_earlier_time_that_someone_holds_are_never_overwritten():
    s = make_strategy("spectrum", WAVES)
    held = s.fields(1.0)  # a view of the buffer of t = 1
    kept = held.copy()
    for t in (2.0, 3.0, 4.0):
        np.testing.assert_array_equal(s.fields(t), fresh(t))  # the reused buffer: the same fields
    np.testing.assert_array_equal(held, kept)
    assert not np.array_equal(held, s.fields(4.0))  # (the times differ: the check can fail)
    v1 = s.velocity_fields(1.0)
    v1c = v1.copy()
    s.velocity_fields(2.0)
    np.testing.assert_array_equal(v1, v1c)


def test_weights_follow_the_rest_points():
    """The weights of unchanged rest points are reused; new points (a moving camera) get new ones:
    every surface equals a fresh strategy's, bit for bit."""
    s = make_strategy("spectrum", WAVES)
    rng = np.random.default_rng(5)
    x, z = rng.uniform(-200, 200, (2, 5000)).astype(np.float32)
    for t, (xa, za) in ((1.0, (x, z)), (1.0, (x, z)), (1.5, (x + np.float32(0.5), z)), (1.5, (x, z)),
                        (2.0, (x.copy(), z.copy()))):
        a = s.surface(xa, za, t)
        b = make_strategy("spectrum", WAVES).surface(xa, za, t)
        for f in ("positions", "normals", "tangents", "binormals", "jacobian"):
            np.testing.assert_array_equal(getattr(a, f), getattr(b, f))
    xa = x.copy()
    s.surface(xa, z, 2.0)
    xa[7] += np.float32(3.0)  # the caller changes its array in place: a different grid
    np.testing.assert_array_equal(s.surface(xa, z, 2.0).positions,
                                  make_strategy("spectrum", WAVES).surface(xa, z, 2.0).positions)
