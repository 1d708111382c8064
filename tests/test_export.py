"""``ocean-ref export``: the folder renders the twin's image, its meshes re-load equal, bad input fails.

Round trip bounds: ``tolerances.toml [export.round_trip]`` (with ``[golden.reference]``'s t-test bounds).
"""

from __future__ import annotations

import json
import os
import shutil
import struct
import subprocess
import sys
import tomllib
from pathlib import Path

import numpy as np
import pytest
from scipy import stats

pytestmark = pytest.mark.mitsuba
ROOT = Path(__file__).resolve().parents[1]
TOML = tomllib.loads((ROOT / "tolerances.toml").read_text())
TOL, TTEST = TOML["export"]["round_trip"], TOML["golden"]["reference"]
SIZE = "x".join(str(int(v)) for v in TOL["size"])
PASSES = 16
STORM = ROOT / "scenes" / "storm.toml"  # fog and foam
GP = ROOT / "scenes" / "gerstner_perlin.toml"
# the second round-trip scene also covers a rotated sky with a sun disk added and the water-body medium
GP_SETS = ["environment.rotation=30", 'reference.deep_model="medium"', "sun.radiance=20000"]


def ocean_ref(*args):
    """The CLI in this process (one Mitsuba import for all tests); stdout and stderr apart."""
    from typer.testing import CliRunner

    from ocean_ref.cli import app

    return CliRunner().invoke(app, [str(a) for a in args])


def _sets(sets):
    return [x for s in sets for x in ("--set", s)]


def _frame(scene, sets=(), t=1.0):
    from realtime.ocean import build_frame
    from realtime.scene import load_scene

    w, h = (int(v) for v in TOL["size"])
    return build_frame(load_scene(scene, list(sets)), t=t, size=(w, h))


def _export(tmp_path, scene, sets=(), *extra, name="export"):
    out = tmp_path / name
    r = ocean_ref("export", scene, "--out", out, "--time", 1, "--size", SIZE, *_sets(sets), *extra)
    assert r.exit_code == 0, r.stderr
    assert r.stdout.strip() == str(out)
    return out


@pytest.fixture(scope="module")
def mi():
    from ocean_ref.twin import foam_bsdf
    from ocean_ref.variant import set_variant

    m, _, _ = set_variant("auto")
    foam_bsdf.register(m)
    return m


@pytest.fixture(scope="module")
def storm_export(tmp_path_factory):
    """storm exported, then moved elsewhere (relative paths only), and its Frame."""
    tmp = tmp_path_factory.mktemp("storm")
    out = _export(tmp, STORM)
    moved = tmp_path_factory.mktemp("moved") / "storm-copy"
    shutil.move(out, moved)
    return moved, _frame(STORM)


@pytest.fixture(scope="module")
def storm_reference(storm_export):
    return _twin_reference(storm_export[1])


def _passes(mi, scene, seed0: int):
    from ocean_ref.twin.render import combine_passes, pass_plan

    plan = pass_plan(int(TOL["spp"]), PASSES)
    means = [np.array(mi.render(scene, seed=seed0 + k, spp=n), np.float32)[..., :3]
             for k, n in enumerate(plan)]
    return combine_passes(means, plan)


def _judge(twin_ref, rgb, var):
    """Per-pixel Welch t-tests (Sidak) and the image-mean z of file - twin; (t-test result, z, z_max)."""
    from ocean_ref.twin.stats import welch_t_test

    r = welch_t_test(rgb, var, PASSES - 1, twin_ref.rgb, twin_ref.variance, twin_ref.dof,
                     level=float(TTEST["significance_level"]),
                     variance_floor=float(TTEST["variance_floor_per_sample"]) / int(TOL["spp"]))
    d = rgb.astype(np.float64) - twin_ref.rgb
    z = d.mean() / np.sqrt((var.astype(np.float64) + twin_ref.variance).sum() / d.size ** 2)
    z_max = stats.norm.isf(float(TOL["mean_significance_level"]) / 2)
    return r, float(z), float(z_max)


def _twin_reference(frame):
    from ocean_ref.twin import render_reference

    ref = render_reference(frame, "physical", spp=int(TOL["spp"]), seed=0, passes=PASSES, progress=False)
    assert ref.dof == PASSES - 1
    return ref


@pytest.mark.parametrize("case", ["storm", "gerstner_perlin"])
def test_loaded_file_renders_the_twins_image(mi, storm_export, storm_reference, tmp_path, case):
    if case == "storm":
        (folder, frame), ref = storm_export, storm_reference
    else:
        folder, frame = _export(tmp_path, GP, GP_SETS), _frame(GP, GP_SETS)
        ref = _twin_reference(frame)
    meta = json.loads((folder / "metadata.json").read_text())
    assert meta["scene_digest"] == frame.scene.digest() and meta["time"] == frame.time == 1.0
    scene = mi.load_file(str(folder / "scene.xml"))
    from ocean_ref.twin.scene import camera_to_world

    # the writer turns the camera matrix into a lookat; read back to float32 rounding
    np.testing.assert_allclose(np.array(mi.traverse(scene)["sensor.to_world"].matrix).reshape(4, 4),
                               np.array(camera_to_world(mi, frame.camera).matrix), rtol=0, atol=1e-6)
    rgb, var = _passes(mi, scene, seed0=1000)  # independent of the twin's seeds 0..15
    r, z, z_max = _judge(ref, rgb, var)
    assert r.passed, f"{case}: {r.failures} of {r.count} t-tests fail (p_min {r.p_min:.3g} <= {r.alpha:.3g})"
    assert r.mean_t2 <= float(TTEST["mean_t2_max"]) * r.expected_t2, r
    assert abs(z) <= z_max, f"{case}: image-mean difference z = {z:.2f}, bound {z_max:.2f}"


def test_round_trip_detects_a_small_change(mi, storm_export, storm_reference):
    """Not vacuous: the exported storm with a 3 % dimmer deep-water emitter fails the same bounds."""
    folder, ref = storm_export[0], storm_reference
    scene = mi.load_file(str(folder / "scene.xml"))
    p = mi.traverse(scene)
    key = "floor.emitter.radiance.value"
    p[key] = p[key] * 0.97
    p.update()
    r, z, z_max = _judge(ref, *_passes(mi, scene, seed0=1000))
    assert not (r.passed and r.mean_t2 <= float(TTEST["mean_t2_max"]) * r.expected_t2 and abs(z) <= z_max), \
        (r, z)


def _read_binary_ply(path: Path) -> dict[str, np.ndarray]:
    """A binary little-endian PLY of float vertex properties and uchar/int face lists, read with numpy."""
    raw = path.read_bytes()
    end = raw.index(b"end_header\n") + len(b"end_header\n")
    header = raw[:end].decode("ascii").splitlines()
    assert header[:2] == ["ply", "format binary_little_endian 1.0"], header[:2]
    counts, props, element = {}, {"vertex": [], "face": []}, None
    for line in header:
        w = line.split()
        if w[0] == "element":
            element, counts[w[1]] = w[1], int(w[2])
        elif w[0] == "property":
            props[element].append(w[1:])
    assert all(p[0] == "float" for p in props["vertex"]) and props["face"] == [["list", "uchar", "int",
                                                                                 "vertex_indices"]]
    names = [p[1] for p in props["vertex"]]
    nv, nf = counts["vertex"], counts["face"]
    v = np.frombuffer(raw, "<f4", nv * len(names), end).reshape(nv, len(names))
    f = np.frombuffer(raw, np.dtype([("n", "u1"), ("i", "<i4", 3)]), nf, end + v.nbytes)
    assert (f["n"] == 3).all() and end + v.nbytes + f.nbytes == len(raw)
    return {"names": names, "vertex": v, "faces": f["i"]}


def test_ply_holds_and_reloads_the_frames_mesh(mi, storm_export):
    folder, frame = storm_export
    from ocean_ref.twin.physical import foam_vertex_weight

    ply = _read_binary_ply(folder / "meshes" / "ocean.ply")
    assert ply["names"] == ["x", "y", "z", "nx", "ny", "nz", "s", "t", "foam_0"]
    v = ply["vertex"]
    # the file holds the Frame's float32 arrays bit for bit
    np.testing.assert_array_equal(v[:, :3], frame.positions)
    np.testing.assert_array_equal(v[:, 3:6], frame.normals)
    np.testing.assert_array_equal(v[:, 6:8], frame.uvs)
    np.testing.assert_array_equal(v[:, 8], foam_vertex_weight(frame))
    np.testing.assert_array_equal(ply["faces"], frame.indices)
    # and Mitsuba's loader gives them back (normals renormalised in float32: within 2 ulp of 1)
    p = mi.traverse(mi.load_dict({"type": "ply", "filename": str(folder / "meshes" / "ocean.ply")}))
    np.testing.assert_array_equal(np.array(p["vertex_positions"]).reshape(-1, 3), frame.positions)
    np.testing.assert_array_equal(np.array(p["faces"]).reshape(-1, 3), frame.indices)
    np.testing.assert_array_equal(np.array(p["vertex_texcoords"]).reshape(-1, 2), frame.uvs)
    np.testing.assert_array_equal(np.array(p["vertex_foam"]), foam_vertex_weight(frame))
    n = np.array(p["vertex_normals"]).reshape(-1, 3)
    assert np.abs(n - frame.normals).max() <= 2 * np.finfo(np.float32).eps
    # the floor: the Frame's triangulation at one height, face normals as in memory (no vertex normals)
    floor = _read_binary_ply(folder / "meshes" / "floor.ply")
    assert floor["names"] == ["x", "y", "z"]
    np.testing.assert_array_equal(floor["vertex"][:, [0, 2]], frame.positions[:, [0, 2]])
    assert np.ptp(floor["vertex"][:, 1]) == 0 and floor["vertex"][0, 1] < frame.positions[:, 1].min()


def test_glb_loads_in_trimesh_with_equal_values(storm_export):
    trimesh = pytest.importorskip("trimesh")
    folder, frame = storm_export
    from ocean_ref.twin.physical import foam_vertex_weight

    glb = folder / "meshes" / "ocean.glb"
    raw = glb.read_bytes()
    magic, version, length = struct.unpack_from("<III", raw)
    assert (magic, version, length) == (0x46546C67, 2, len(raw))
    js_len, js_type = struct.unpack_from("<II", raw, 12)
    bin_len, bin_type = struct.unpack_from("<II", raw, 20 + js_len)
    assert (js_type, bin_type) == (0x4E4F534A, 0x004E4942) and js_len % 4 == 0 and bin_len % 4 == 0
    assert 28 + js_len + bin_len == len(raw)
    doc = json.loads(raw[20:20 + js_len])
    assert doc["asset"]["version"] == "2.0"
    acc = doc["accessors"][doc["meshes"][0]["primitives"][0]["attributes"]["POSITION"]]
    np.testing.assert_array_equal(acc["min"], frame.positions.min(0))
    np.testing.assert_array_equal(acc["max"], frame.positions.max(0))

    scene = trimesh.load(glb, process=False, maintain_order=True)
    (m,) = scene.geometry.values()
    assert len(m.vertices) == len(frame.positions) and len(m.faces) == len(frame.indices)
    np.testing.assert_array_equal(m.vertices, frame.positions)
    np.testing.assert_array_equal(m.faces, frame.indices)
    np.testing.assert_array_equal(m.vertex_normals, frame.normals)
    # trimesh moves glTF's UV origin (first image row) to OpenGL's: v -> 1 - v
    np.testing.assert_array_equal(m.visual.uv, np.stack([frame.uvs[:, 0], 1.0 - frame.uvs[:, 1]], -1))
    np.testing.assert_array_equal(m.vertex_attributes["_FOAM"].ravel(), foam_vertex_weight(frame))


def test_scene_xml_names_files_by_relative_paths_and_metadata_matches(storm_export):
    import xml.etree.ElementTree as ET

    folder, frame = storm_export
    root = ET.parse(folder / "scene.xml").getroot()
    files = [e.get("value") for e in root.iter("string") if e.get("name") == "filename"]
    assert sorted(files) == ["meshes/floor.ply", "meshes/ocean.ply", "textures/foam_texture.exr",
                             "textures/sky.exr"]
    assert all(not os.path.isabs(f) and (folder / f).is_file() for f in files)
    # the sky's sun separated into its emitter sphere (reference.separate_sun, realtime/sun.py)
    assert {c.get("id") for c in root if c.tag == "shape"} == {"ocean", "floor", "fogball", "sun"}
    meta = json.loads((folder / "metadata.json").read_text())
    import hashlib

    listed = set(meta["files"])
    on_disk = {str(p.relative_to(folder)) for p in folder.rglob("*") if p.is_file()} - {"metadata.json"}
    assert listed == on_disk
    for f, info in meta["files"].items():
        assert hashlib.sha256((folder / f).read_bytes()).hexdigest() == info["sha256"]
    assert (meta["kind"], meta["mode"], meta["strategy"], meta["spp"]) == \
        ("ocean-ref-export", "physical", "gerstner", frame.scene.reference.spp)
    assert meta["python_plugins"] == ["foamblend"] and meta["versions"]["mitsuba"] == "3.9.1"
    assert meta["mesh"] == {"vertices": len(frame.positions), "triangles": len(frame.indices),
                            "attributes": ["vertex_foam"]}
    readme = (folder / "README.md").read_text()
    assert "foam_bsdf.register(mi)" in readme and "mi.load_file('scene.xml')" in readme


def _plain_mitsuba(folder: Path, out: Path) -> subprocess.CompletedProcess:
    """Mitsuba's own command-line renderer (its ``mitsuba`` entry point) on ``folder/scene.xml``, in a
    process that never imports ocean-ref; scalar_rgb needs no libLLVM."""
    code = "import sys; from mitsuba.cli import _main; sys.argv[0] = 'mitsuba'; sys.exit(_main())"
    return subprocess.run([sys.executable, "-c", code, "-m", "scalar_rgb", "-o", str(out), "scene.xml"],
                          cwd=folder, capture_output=True, text=True, timeout=300, check=False)


def test_matched_geometry_is_the_twins_geometry_and_loads_in_plain_mitsuba(mi, tmp_path):
    from ocean_ref.twin.scene import GeometryScene

    folder = _export(tmp_path, GP, (), "--mode", "matched-geometry", "--spp", 2)
    frame = _frame(GP)
    meta = json.loads((folder / "metadata.json").read_text())
    assert meta["mode"] == "matched-geometry" and meta["python_plugins"] == []
    assert sorted(meta["files"]) == ["README.md", "meshes/ocean.glb", "meshes/ocean.ply", "scene.xml",
                                     "textures/sky.exr"]
    # the pixel-centre rays of the file's sensor hit the same triangles as the twin's GeometryScene
    scene = mi.load_file(str(folder / "scene.xml"))
    hits = GeometryScene(mi, frame).hits()
    H, W = hits.shape
    yy, xx = np.mgrid[0:H, 0:W]
    pos = mi.Point2f(((xx + 0.5) / W).ravel().astype(np.float32), ((yy + 0.5) / H).ravel().astype(np.float32))
    ray, _ = scene.sensors()[0].sample_ray(0.0, 0.5, pos, mi.Point2f(0.5, 0.5))
    pi = scene.ray_intersect_preliminary(ray)
    mask = np.array(pi.is_valid()).reshape(H, W)
    np.testing.assert_array_equal(mask, hits.mask)
    np.testing.assert_array_equal(np.array(pi.prim_index).reshape(H, W)[mask], hits.prim)
    _renders_in_plain_mitsuba(mi, folder, tmp_path / "plain.exr", (H, W))


def _renders_in_plain_mitsuba(mi, folder: Path, out: Path, shape) -> None:
    r = _plain_mitsuba(folder, out)
    assert r.returncode == 0, r.stderr[-2000:]
    img = np.array(mi.Bitmap(str(out)))
    assert img.shape[:2] == shape and np.isfinite(img).all() and img.mean() > 0


def test_physical_without_foam_has_builtin_plugins_only(mi, tmp_path):
    """Bump-mapped GerstnerPerlin, foam off: built-in plugins only; Mitsuba's executable renders it."""
    folder = _export(tmp_path, GP, ['shading.foam="off"'], "--spp", 2)
    meta = json.loads((folder / "metadata.json").read_text())
    assert meta["python_plugins"] == [] and "foamblend" not in (folder / "scene.xml").read_text()
    assert 'type="normalmap"' in (folder / "scene.xml").read_text()
    _renders_in_plain_mitsuba(mi, folder, tmp_path / "plain.exr", tuple(int(v) for v in TOL["size"][::-1]))


def test_reexport_replaces_an_earlier_export(tmp_path):
    out = _export(tmp_path, GP, (), "--mode", "matched-geometry", "--spp", 2)
    first = json.loads((out / "metadata.json").read_text())
    (out / "stale.txt").write_text("from the first export")
    _export(tmp_path, STORM, (), "--spp", 3)
    meta = json.loads((out / "metadata.json").read_text())
    assert (meta["scene"], meta["spp"], first["scene"]) == ("storm", 3, "gerstner_perlin")
    assert not (out / "stale.txt").exists()
    assert sorted(p.name for p in tmp_path.iterdir()) == ["export"]  # no temporary siblings left


def _one_line(r, code: int, text: str):
    assert r.exit_code == code, (r.exit_code, r.stderr)
    assert text in r.stderr and len(r.stderr.strip().splitlines()) == 1 and "Traceback" not in r.stderr
    assert r.stdout == ""


def test_bad_input_gives_one_line_and_the_documented_code(tmp_path):
    _one_line(ocean_ref("export", tmp_path / "nope.toml", "--out", tmp_path / "x"), 2, "scene file not found")
    assert not (tmp_path / "x").exists()
    _one_line(ocean_ref("export", GP, "--out", tmp_path / "x", "--mode", "matched"), 2,
              "--mode 'matched' is unknown; allowed: physical | matched-geometry")
    _one_line(ocean_ref("export", GP, "--out", tmp_path / "x", "--spp", 0), 2, "--spp must be >= 1")
    _one_line(ocean_ref("export", GP, "--out", tmp_path / "x", "--set", "shading.fog=thick"), 2,
              "'shading.fog'")
    blocker = tmp_path / "file"
    blocker.write_text("keep")
    _one_line(ocean_ref("export", GP, "--out", blocker, "--size", "16x9"), 4, "exists and is not a folder")
    _one_line(ocean_ref("export", GP, "--out", blocker / "x", "--size", "16x9"), 4, "cannot write here")
    mine = tmp_path / "mine"
    mine.mkdir()
    (mine / "notes.txt").write_text("keep")
    _one_line(ocean_ref("export", GP, "--out", mine, "--size", "16x9"), 4, "is not an ocean-ref export")
    assert blocker.read_text() == "keep" and [p.name for p in mine.iterdir()] == ["notes.txt"]
    assert sorted(p.name for p in tmp_path.iterdir()) == ["file", "mine"]


def test_a_failed_export_leaves_nothing(tmp_path, monkeypatch):
    from ocean_ref.export import gltf

    def broken(*a, **k):
        raise OSError(28, "No space left on device")

    monkeypatch.setattr(gltf, "glb_bytes", broken)
    r = ocean_ref("export", GP, "--out", tmp_path / "out", "--size", "16x9")
    _one_line(r, 4, "No space left on device")
    assert list(tmp_path.iterdir()) == []
