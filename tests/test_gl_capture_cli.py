"""``ocean-ref capture`` end to end, and the supersampling of ``realtime.capture``."""

from __future__ import annotations

import dataclasses
import subprocess
import sys

import numpy as np
import pytest

CLI = "import sys; from ocean_ref.cli import main; sys.argv[0] = 'ocean-ref'; main()"


def run(*args, cwd):
    return subprocess.run([sys.executable, "-c", CLI, *args], capture_output=True, text=True, timeout=300,
                          cwd=cwd)


@pytest.fixture(scope="module")
def gl(shared_gl):
    return shared_gl


@pytest.mark.gl
def test_capture_writes_exr_png_layers_and_metadata(gl, repo_root, tmp_path):
    from realtime.exr import read_exr
    from realtime.scene import load_scene

    out = tmp_path / "sub" / "frame.exr"
    p = run("capture", "scenes/sines.toml", "--out", str(out), "--size", "160x90", "--time", "2.5",
            "--set", "shading.fog=off", cwd=repo_root)
    assert p.returncode == 0, p.stderr
    assert p.stdout.split() == [str(out), str(out.with_suffix(".png"))]  # paths on stdout, nothing else
    assert "capture: sines" in p.stderr
    img = read_exr(out)
    assert set(img.layers) == {"RGB", "P", "N", "foam", "fresnel", "fog", "distance", "mask"}
    assert img.layers["RGB"].shape == (90, 160, 3) and img.layers["foam"].shape == (90, 160)
    m = img.metadata
    sc = load_scene(repo_root / "scenes/sines.toml", ["shading.fog=off"])
    assert m["scene_digest"] == sc.digest() and m["scene"]["shading"]["fog"] == "off"
    assert m["time"] == 2.5 and m["strategy"] == "sines" and m["size"] == [160, 90]
    assert "llvmpipe" in m["gl_renderer"] or m["gl_renderer"]
    assert m["versions"]["numpy"] == np.__version__
    # fog off: the fog factor is 1 on every water pixel; layers are 0 on the sky
    water = img.layers["mask"] == 1
    assert water.mean() > 0.2 and np.all(img.layers["fog"][water] == 1)
    assert np.all(img.layers["distance"][~water] == 0)
    from PIL import Image

    assert Image.open(out.with_suffix(".png")).size == (160, 90)


@pytest.mark.parametrize("size", ["160", "0x90", "160x9000"])
def test_bad_size_exits_2(repo_root, tmp_path, size):
    p = run("capture", "scenes/sines.toml", "--out", str(tmp_path / "x.exr"), "--size", size, cwd=repo_root)
    assert p.returncode == 2, (p.stdout, p.stderr)
    assert p.stderr.strip().startswith("ocean-ref: error: --size") and "Traceback" not in p.stderr
    assert not (tmp_path / "x.exr").exists()


@pytest.mark.gl
def test_capture_with_the_cube_map_route(gl, repo_root, tmp_path):
    from realtime.exr import read_exr

    out = tmp_path / "cube.exr"
    p = run("capture", "scenes/calm.toml", "--out", str(out), "--size", "64x36", "--env-lookup", "cube",
            cwd=repo_root)
    assert p.returncode == 0, p.stderr
    img = read_exr(out)
    assert img.metadata["env_lookup"] == "cube" and img.layers["RGB"].shape == (36, 64, 3)
    sky = img.layers["mask"] == 0
    assert sky.any() and img.layers["RGB"][sky].mean() > 0.05


def test_bad_strategy_time_and_set_exit_2(repo_root, tmp_path):
    p = run("capture", "scenes/sines.toml", "--out", str(tmp_path / "x.exr"), "--env-lookup", "sphere",
            cwd=repo_root)
    assert p.returncode == 2 and "--env-lookup" in p.stderr
    p = run("capture", "scenes/sines.toml", "--out", str(tmp_path / "x.exr"), "--time", "-1", cwd=repo_root)
    assert p.returncode == 2 and "--time" in p.stderr
    p = run("capture", "scenes/sines.toml", "--out", str(tmp_path / "x.exr"), "--strategy", "tsunami",
            cwd=repo_root)
    assert p.returncode == 2 and "tsunami" in p.stderr
    p = run("capture", "scenes/sines.toml", "--out", str(tmp_path / "x.exr"), "--set", "shading.fog=thick",
            cwd=repo_root)
    assert p.returncode == 2 and "shading.fog" in p.stderr


@pytest.mark.gl
def test_supersampling_is_the_box_mean_of_the_fine_render(gl):
    from realtime.capture import capture
    from realtime.envmap import smooth_env
    from realtime.gl.synthetic import grid_frame
    from realtime.scene import scene_from_dict

    sc = scene_from_dict({"camera": {"eye": [0.0, 6.0, 0.0], "target": [-14.0, 1.0, 22.0],
                                     "resolution": [40, 24]}})
    frame = grid_frame(sc, n=33, extent=300.0, centre=(-14.0, 22.0), environment=smooth_env())
    k = 3
    fine = gl.render(dataclasses.replace(frame, camera=frame.camera.with_(width=120, height=72)))
    ss = capture(frame, supersample=k, renderer=gl)
    blocks = lambda a: a.reshape(24, k, 40, k, *a.shape[2:])
    assert np.allclose(ss.rgb, blocks(fine.rgb).mean(axis=(1, 3)), atol=1e-6)
    cover = blocks(fine.layers["mask"]).mean(axis=(1, 3))
    assert np.allclose(ss.layers["mask"], cover)
    # geometry layers average over the water samples only: a silhouette pixel's P lies on the water
    part = (cover > 0) & (cover < 1)
    assert part.any()  # the view has silhouette pixels (the mesh's far edge)
    d = blocks(fine.layers["distance"]).sum(axis=(1, 3)) / np.maximum(blocks(fine.layers["mask"]).sum(
        axis=(1, 3)), 1)
    assert np.allclose(ss.layers["distance"], np.where(cover > 0, d, 0), rtol=1e-6)
    assert np.all(ss.layers["distance"][part] > 0)
    assert np.all(ss.layers["P"][cover == 0] == 0)
