"""EXR I/O: named layers and metadata round-trip bit-exactly; writes are atomic."""

from __future__ import annotations

import os

import numpy as np
import pytest

from realtime.errors import ImageIOError
from realtime.exr import read_exr, tonemap_srgb, write_exr, write_png


def test_round_trip_layers_and_metadata(tmp_path):
    rng = np.random.default_rng(1)
    layers = {"RGB": rng.normal(size=(9, 16, 3)).astype(np.float32) * 100,
              "P": rng.normal(size=(9, 16, 3)).astype(np.float32),
              "foam": rng.random((9, 16)).astype(np.float32),
              "variance": rng.random((9, 16, 3)).astype(np.float32)}
    meta = {"scene": "calm", "spp": 64, "nested": {"a": [1, 2]}}
    write_exr(tmp_path / "a.exr", layers, meta)
    img = read_exr(tmp_path / "a.exr")
    assert set(img.layers) == set(layers)
    for k, v in layers.items():
        np.testing.assert_array_equal(img.layers[k], v)
    assert img.metadata == meta


def test_write_is_atomic_on_error(tmp_path):
    target = tmp_path / "x.exr"
    with pytest.raises(ImageIOError, match="layer P is"):
        write_exr(target, {"RGB": np.zeros((4, 4, 3)), "P": np.zeros((5, 4, 3))})
    assert not target.exists() and os.listdir(tmp_path) == []


def test_unwritable_folder(tmp_path):
    ro = tmp_path / "ro"
    ro.mkdir()
    ro.chmod(0o500)
    try:
        if os.access(ro, os.W_OK):  # root ignores permission bits: use a path below a file instead
            blocker = tmp_path / "file"
            blocker.write_text("x")
            target = blocker / "out.exr"
        else:
            target = ro / "out.exr"
        with pytest.raises(ImageIOError, match="cannot write"):
            write_exr(target, {"RGB": np.zeros((4, 4, 3))})
    finally:
        ro.chmod(0o700)


def test_tonemap_srgb_known_values(tmp_path):
    x = np.array([[[0.0, 0.0031308, 0.5], [1.0, 2.0, np.nan]]], np.float32)
    out = tonemap_srgb(x)
    # sRGB OETF: 0 -> 0, 0.0031308 -> 0.04045 -> 10, 0.5 -> 0.7354 -> 188, >= 1 -> 255, NaN -> 0
    assert out.tolist() == [[[0, 10, 188], [255, 255, 0]]]
    write_png(tmp_path / "p.png", out)
    assert (tmp_path / "p.png").read_bytes()[:4] == b"\x89PNG"


def test_outputs_get_ordinary_permissions(tmp_path):
    old = os.umask(0o022)
    try:
        write_exr(tmp_path / "a.exr", {"RGB": np.zeros((2, 2, 3))})
    finally:
        os.umask(old)
    assert (tmp_path / "a.exr").stat().st_mode & 0o777 == 0o644


def test_rgb_of_an_rgba_file(tmp_path):
    a = np.random.default_rng(0).random((3, 4, 4)).astype(np.float32)
    write_exr(tmp_path / "a.exr", {"RGBA": a})
    np.testing.assert_array_equal(read_exr(tmp_path / "a.exr").rgb, a[..., :3])
